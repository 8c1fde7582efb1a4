//! What the fuzz targets share: the input written to a file (zedi's readers map files), and a
//! reader driven through the whole stream.

use std::path::{Path, PathBuf};

use zedi::io::Source;
use zedi::stream::{for_each_chunk, StreamOptions};

/// A folder of this process for the current input (tmpfs when there is one: a write per case).
///
/// Also silences the panic hook: the targets run under `afl::fuzz_nohook!`, so a panic that
/// zedi catches and turns into an error (its stream guard does, around decoders) is not a
/// finding; one that escapes still aborts, and is.
pub fn scratch() -> PathBuf {
    std::panic::set_hook(Box::new(|_| {}));
    let base = if Path::new("/dev/shm").is_dir() {
        PathBuf::from("/dev/shm")
    } else {
        std::env::temp_dir()
    };
    let dir = base.join(format!("zedi-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch folder");
    dir
}

/// Writes `bytes` to `dir/name` and returns the path.
pub fn put(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, bytes).expect("write the case");
    path
}

/// Opens `path` as zedi does (detection by content) and streams every point ([`stream_all`]).
pub fn read_all(path: &Path, chunk: usize) {
    if let Ok(source) = zedi::io::open(path) {
        stream_all(source.as_ref(), chunk);
    }
}

/// Streams every point of `source` in chunks of `chunk` points, with one decoding thread (the
/// stream then decodes on this one); checks what a reader promises of a chunk. Errors are fine;
/// a panic, an abort or a hang is a finding.
pub fn stream_all(source: &dyn Source, chunk: usize) {
    let mut opts = StreamOptions::with_threads(1);
    opts.chunk_points = chunk.max(1);
    let declared = source.meta().declared_points;
    let mut seen = 0u64;
    let laz = source.meta().format == zedi::io::Format::Laz;
    let outcome = for_each_chunk(source, &opts, |c| {
        assert_eq!(c.x.len(), c.y.len());
        assert_eq!(c.x.len(), c.z.len());
        assert!(c.len() <= opts.chunk_points);
        seen += c.len() as u64;
        Ok(())
    });
    // The stream turns a decoder's panic into this error. In zedi's own decoders that is a bug;
    // the laz crate asserts on corrupt compressed data, which only the guard can turn into an
    // error (tests/fuzz.rs holds the same rule).
    if let Err(e) = outcome {
        let msg = e.to_string();
        assert!(
            laz || !msg.contains("decoding failed"),
            "a decoder panicked: {msg}"
        );
    }
    if let Some(n) = declared {
        assert!(seen <= n, "{seen} points delivered, {n} declared");
    }
}

/// When `source` is COPC, streams it within the middle quarter of its header's extent (x, y):
/// the bounded reader's node selection, node decoding and region test. Errors are fine.
pub fn read_copc_within(source: &dyn Source, chunk: usize) {
    use zedi::io::copc::{within, Region};
    let Some(b) = source.meta().las_header.as_ref().map(|h| h.bounds()) else {
        return;
    };
    let (hx, hy) = ((b.max.x - b.min.x) / 4.0, (b.max.y - b.min.y) / 4.0);
    let (cx, cy) = ((b.min.x + b.max.x) / 2.0, (b.min.y + b.max.y) / 2.0);
    let region = Region::xy([cx - hx, cy - hy, cx + hx, cy + hy]);
    let Ok(Some(bounded)) = within(source, region) else {
        return;
    };
    let mut opts = StreamOptions::with_threads(1);
    opts.chunk_points = chunk.max(1);
    let _ = for_each_chunk(&bounded, &opts, |c| {
        assert!(c.len() <= opts.chunk_points);
        assert!((0..c.len()).all(|i| region.contains(c.absolute(i))));
        Ok(())
    });
}

//! What the fuzz targets share: the input written to a file (zedi's readers map files), and a
//! reader driven through the whole stream.

use std::path::{Path, PathBuf};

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

/// Opens `path` as zedi does (detection by content) and streams every point, in chunks of
/// `chunk` points; checks what a reader promises of a chunk. Errors are fine; a panic, an abort
/// or a hang is a finding.
pub fn read_all(path: &Path, chunk: usize) {
    let Ok(source) = zedi::io::open(path) else {
        return;
    };
    let mut opts = StreamOptions::with_threads(1);
    opts.chunk_points = chunk.max(1);
    let declared = source.meta().declared_points;
    let mut seen = 0u64;
    let laz = source.meta().format == zedi::io::Format::Laz;
    let outcome = for_each_chunk(source.as_ref(), &opts, |c| {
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

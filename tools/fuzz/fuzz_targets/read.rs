//! Feeds arbitrary bytes to format detection and every reader, through the whole stream. Any
//! outcome but a panic (or a hang) is fine. The first byte picks a name hint, so detection by
//! content is exercised under misleading extensions too.
#![no_main]

use libfuzzer_sys::fuzz_target;
use zedi::stream::{for_each_chunk, StreamOptions};

fuzz_target!(|data: &[u8]| {
    let Some((&pick, bytes)) = data.split_first() else { return };
    let name = ["f.ply", "f.las", "f.laz", "f.xyz"][usize::from(pick) % 4];
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join(name);
    std::fs::write(&path, bytes).expect("write input");
    if let Ok(source) = zedi::io::open(&path) {
        let mut opts = StreamOptions::with_threads(2);
        opts.chunk_points = 1 + usize::from(pick);
        let _ = for_each_chunk(source.as_ref(), &opts, |c| {
            assert_eq!(c.x.len(), c.y.len());
            assert_eq!(c.x.len(), c.z.len());
            Ok(())
        });
    }
});

//! The elevation drawing (a PNG) of an `[image]` profile: decoding, its silhouette and the
//! tiers made from it.
use std::path::Path;

const PROFILE: &str = "[image]\npath = \"d.png\"\nheight_m = 24.0\nsections = [{ to_m = 10.0, shape = \"square\" }, { to_m = 24.0, shape = \"circle\" }]\n";

fn main() {
    let dir = zedi_fuzz::scratch();
    afl::fuzz_nohook!(|data: &[u8]| {
        zedi_fuzz::put(&dir, "d.png", data);
        if let Ok(p) = zedi::profile::Profile::parse(PROFILE, Path::new("p.toml"), &dir) {
            assert!(p.volume() > 0.0 && p.height() > 0.0);
        }
    });
}

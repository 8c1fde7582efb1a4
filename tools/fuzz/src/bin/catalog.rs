//! The survey catalog (sites.toml): parsing and every check of a site, its area and its
//! parameters; a loaded site's area is then queried as routing does.
use std::path::Path;

fn main() {
    let dir = zedi_fuzz::scratch();
    // A reference a fuzzed catalog can name.
    zedi_fuzz::put(&dir, "p.toml", b"");
    afl::fuzz_nohook!(|data: &[u8]| {
        let Ok(text) = std::str::from_utf8(data) else {
            return;
        };
        let Ok(c) = zedi::survey::Catalog::parse(text, Path::new("sites.toml"), &dir) else {
            return;
        };
        for s in &c.sites {
            assert!(zedi::survey::check_id(&s.id).is_ok(), "{}", s.id);
            let b = s.area.bbox();
            assert!(b.iter().all(|v| v.is_finite()), "{b:?}");
            let _ = s.area.contains((b[0] + b[2]) / 2.0, (b[1] + b[3]) / 2.0);
        }
    });
}

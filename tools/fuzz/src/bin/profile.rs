//! The reference profile (tiers or an elevation drawing): parsing, validation, and what the
//! pipeline asks of a valid one (volume, widths, sections, the drawing its TOML for the content key).
use std::path::Path;

fn main() {
    let dir = zedi_fuzz::scratch();
    afl::fuzz_nohook!(|data: &[u8]| {
        let Ok(text) = std::str::from_utf8(data) else {
            return;
        };
        let Ok(p) = zedi::profile::Profile::parse(text, Path::new("p.toml"), &dir) else {
            return;
        };
        let (v, h, w) = (p.volume(), p.height(), p.max_width());
        assert!(v.is_finite() && v > 0.0, "volume {v}");
        assert!(
            h.is_finite() && h > 0.0 && w.is_finite(),
            "height {h}, width {w}"
        );
        let _ = p.section_at(h / 2.0);
        let _ = p.to_toml();
    });
}

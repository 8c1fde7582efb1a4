//! PLY: ascii and binary headers and bodies, through detection and the whole stream.
fn main() {
    let dir = zedi_fuzz::scratch();
    afl::fuzz_nohook!(|data: &[u8]| {
        let Some((&pick, bytes)) = data.split_first() else {
            return;
        };
        let path = zedi_fuzz::put(&dir, "f.ply", bytes);
        zedi_fuzz::read_all(&path, 1 + usize::from(pick));
    });
}

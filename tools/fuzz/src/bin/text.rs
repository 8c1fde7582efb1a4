//! XYZ, PTS and PTX text: the first byte picks the name the file goes by (detection is by
//! content, so a misleading extension is exercised too) and the chunk size.
fn main() {
    let dir = zedi_fuzz::scratch();
    afl::fuzz_nohook!(|data: &[u8]| {
        let Some((&pick, bytes)) = data.split_first() else {
            return;
        };
        let name = ["f.xyz", "f.pts", "f.ptx", "f.txt"][usize::from(pick & 3)];
        let path = zedi_fuzz::put(&dir, name, bytes);
        zedi_fuzz::read_all(&path, 1 + usize::from(pick >> 2));
    });
}

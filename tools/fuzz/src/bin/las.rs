//! LAS and LAZ: the header, VLRs, EVLRs, the chunk table and the records, through the stream;
//! COPC also through a bounded read (its hierarchy, its nodes).
fn main() {
    let dir = zedi_fuzz::scratch();
    afl::fuzz_nohook!(|data: &[u8]| {
        let Some((&pick, bytes)) = data.split_first() else {
            return;
        };
        let name = if pick & 1 == 0 { "f.las" } else { "f.laz" };
        let path = zedi_fuzz::put(&dir, name, bytes);
        zedi_fuzz::read_all(&path, 1 + usize::from(pick >> 1));
        zedi_fuzz::read_copc_within(&path, 1 + usize::from(pick >> 1));
    });
}

//! E57: the header, the XML and every scan's points, through the stream. The first byte picks
//! the chunk size and whether the page checksums are recomputed after the fuzzer's edits (else
//! almost every case would stop at the first page's CRC).
fn main() {
    let dir = zedi_fuzz::scratch();
    afl::fuzz_nohook!(|data: &[u8]| {
        let Some((&pick, bytes)) = data.split_first() else {
            return;
        };
        let mut bytes = bytes.to_vec();
        if pick & 1 == 0 {
            zedi::io::e57::seal_pages(&mut bytes);
        }
        let path = zedi_fuzz::put(&dir, "f.e57", &bytes);
        zedi_fuzz::read_all(&path, 1 + usize::from(pick >> 1));
    });
}

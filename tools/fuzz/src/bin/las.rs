//! Uncompressed LAS: the header, VLRs, EVLRs and the records, through the stream. An input the
//! reader opens as LAZ stops there (its header, VLRs and chunk table were read): the `laz`
//! target decodes those. The laz crate builds its arithmetic models for every chunk it starts,
//! under instrumentation 20–40 ms a case, so a target that also decoded them would run about
//! 30 cases a second, where this one runs thousands.
fn main() {
    let dir = zedi_fuzz::scratch();
    afl::fuzz_nohook!(|data: &[u8]| {
        let Some((&pick, bytes)) = data.split_first() else {
            return;
        };
        let path = zedi_fuzz::put(&dir, "f.las", bytes);
        let Ok(source) = zedi::io::open(&path) else {
            return;
        };
        if source.meta().format == zedi::io::Format::Laz {
            return;
        }
        zedi_fuzz::stream_all(source.as_ref(), 1 + usize::from(pick));
    });
}

//! LAZ and COPC: the LASzip VLR, the chunk table and the compressed records, through the
//! stream; COPC also through a bounded read (its hierarchy, its nodes). The first byte picks
//! the name `.las`/`.laz` (detection is by content) and the chunk size.
fn main() {
    // The laz crate decompresses its chunks under `rayon::join`. Called from outside a pool,
    // that hands the work to a worker of the global pool (one thread a core) and waits, once per
    // decompression call, so a case ran on two threads. A global pool whose one worker is this
    // thread keeps it on this one, as the stream of one decoding thread does (the CPU time of a
    // case is the same either way).
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .use_current_thread()
        .build_global()
        .expect("a global pool of this thread");
    let dir = zedi_fuzz::scratch();
    afl::fuzz_nohook!(|data: &[u8]| {
        // The laz crate's recursion on corrupt GPS times: exit 1, as `zedi` exits (lib.rs).
        zedi_fuzz::reject_stack_overflow();
        let Some((&pick, bytes)) = data.split_first() else {
            return;
        };
        let name = if pick & 1 == 0 { "f.las" } else { "f.laz" };
        let path = zedi_fuzz::put(&dir, name, bytes);
        // Both reads from one opening: a second would check and sample the same bytes again.
        let Ok(source) = zedi::io::open(&path) else {
            return;
        };
        zedi_fuzz::stream_all(source.as_ref(), 1 + usize::from(pick >> 1));
        zedi_fuzz::read_copc_within(source.as_ref(), 1 + usize::from(pick >> 1));
    });
}

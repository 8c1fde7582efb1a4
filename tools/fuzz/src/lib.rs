//! What the fuzz targets share: the input written to a file (zedi's readers map files), a
//! reader driven through the whole stream, and a stack overflow handled as zedi's binary
//! handles it.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use zedi::io::Source;
use zedi::stream::{for_each_chunk, StreamOptions};

/// A folder of this process for the current input (tmpfs when there is one: a write per case).
///
/// Also silences the panic hook: the targets run under `afl::fuzz_nohook!`, so a panic that
/// zedi catches and turns into an error (its stream guard does, around decoders) is not a
/// finding; one that escapes still aborts, and is.
pub fn scratch() -> PathBuf {
    std::panic::set_hook(Box::new(|_| {}));
    let base = if Path::new("/dev/shm").is_dir() {
        PathBuf::from("/dev/shm")
    } else {
        std::env::temp_dir()
    };
    let dir = base.join(format!("zedi-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch folder");
    dir
}

/// Writes `bytes` to `dir/name` and returns the path.
pub fn put(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, bytes).expect("write the case");
    path
}

/// Opens `path` as zedi does (detection by content) and streams every point ([`stream_all`]).
pub fn read_all(path: &Path, chunk: usize) {
    if let Ok(source) = zedi::io::open(path) {
        stream_all(source.as_ref(), chunk);
    }
}

/// Streams every point of `source` in chunks of `chunk` points, with one decoding thread (the
/// stream then decodes on this one); checks what a reader promises of a chunk. Errors are fine;
/// a panic, an abort or a hang is a finding.
pub fn stream_all(source: &dyn Source, chunk: usize) {
    let mut opts = StreamOptions::with_threads(1);
    opts.chunk_points = chunk.max(1);
    let declared = source.meta().declared_points;
    let mut seen = 0u64;
    let laz = source.meta().format == zedi::io::Format::Laz;
    let outcome = for_each_chunk(source, &opts, |c| {
        assert_eq!(c.x.len(), c.y.len());
        assert_eq!(c.x.len(), c.z.len());
        assert!(c.len() <= opts.chunk_points);
        seen += c.len() as u64;
        Ok(())
    });
    // The stream turns a decoder's panic into this error. In zedi's own decoders that is a bug;
    // the laz crate asserts on corrupt compressed data, which only the guard can turn into an
    // error (tests/fuzz.rs holds the same rule).
    if let Err(e) = outcome {
        let msg = e.to_string();
        assert!(
            laz || !msg.contains("decoding failed"),
            "a decoder panicked: {msg}"
        );
    }
    if let Some(n) = declared {
        assert!(seen <= n, "{seen} points delivered, {n} declared");
    }
}

/// When `source` is COPC, streams it within the middle quarter of its header's extent (x, y):
/// the bounded reader's node selection, node decoding and region test. Errors are fine.
pub fn read_copc_within(source: &dyn Source, chunk: usize) {
    use zedi::io::copc::{within, Region};
    let Some(b) = source.meta().las_header.as_ref().map(|h| h.bounds()) else {
        return;
    };
    let (hx, hy) = ((b.max.x - b.min.x) / 4.0, (b.max.y - b.min.y) / 4.0);
    let (cx, cy) = ((b.min.x + b.max.x) / 2.0, (b.min.y + b.max.y) / 2.0);
    let region = Region::xy([cx - hx, cy - hy, cx + hx, cy + hy]);
    let Ok(Some(bounded)) = within(source, region) else {
        return;
    };
    let mut opts = StreamOptions::with_threads(1);
    opts.chunk_points = chunk.max(1);
    let _ = for_each_chunk(&bounded, &opts, |c| {
        assert!(c.len() <= opts.chunk_points);
        assert!((0..c.len()).all(|i| region.contains(c.absolute(i))));
        Ok(())
    });
}

/// The lowest address of the guarded thread's stack, and the page size; 0 until
/// [`reject_stack_overflow`] has run.
static STACK_LOW: AtomicUsize = AtomicUsize::new(0);
static PAGE: AtomicUsize = AtomicUsize::new(0);

/// Whether a fault at `addr` is the overrun of a stack whose lowest address is `low`: it lies in
/// the page below it. That is the range Rust's std reports as "has overflowed its stack" for
/// the main thread (where the kernel stops growing the stack at its rlimit) and a spawned
/// thread's guard page; the recursion, its frames far smaller than a page, faults there.
/// Anything else (a null pointer, a wild or freed one, the stack's own pages) is not.
pub fn is_stack_overflow(addr: usize, low: usize, page: usize) -> bool {
    low.checked_sub(page)
        .is_some_and(|bottom| (bottom..low).contains(&addr))
}

/// From now on a stack overflow of the calling thread ends the process with `_exit(1)`, as
/// zedi's binary ends it: one line, exit 1 (`io::guard`, its SIGSEGV handler). The laz crate's
/// GPS-time decoder recurses once per symbol of corrupt data, without end; std's handler then
/// aborts, which AFL counts as a crash, though zedi itself handles the case. Any other SIGSEGV
/// resets to the default action and returns, so the fault recurs and kills the process as it
/// did (SIGBUS, aborts and panics are left alone): a wild access is still a finding. So is an
/// overflow of another thread's stack (it now dies by SIGSEGV rather than std's abort).
///
/// Called from the fuzzed closure, once per process: under `fuzz_nohook!` the forkserver forks
/// in the closure's caller, and each child runs cases on the thread that forked. A signal's
/// action and the thread's alternate stack survive `fork`, but this records the stack and sets
/// the handler where the cases run, whatever came before.
pub fn reject_stack_overflow() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    // SAFETY: plain libc calls on zeroed plain data; the handler only loads atomics and calls
    // the async-signal-safe `_exit` and `sigaction`.
    ONCE.call_once(|| unsafe {
        let mut attr: libc::pthread_attr_t = std::mem::zeroed();
        assert_eq!(libc::pthread_getattr_np(libc::pthread_self(), &mut attr), 0);
        let (mut addr, mut size) = (std::ptr::null_mut(), 0);
        assert_eq!(libc::pthread_attr_getstack(&attr, &mut addr, &mut size), 0);
        libc::pthread_attr_destroy(&mut attr);
        let page = libc::sysconf(libc::_SC_PAGESIZE) as usize;
        // Rounded up to a page, as std rounds it.
        STACK_LOW.store((addr as usize).next_multiple_of(page), Ordering::SeqCst);
        PAGE.store(page, Ordering::SeqCst);
        // The handler runs on the alternate signal stack (the thread's own is used up). std
        // makes one for the main thread when it installs its handler; make one if there is none.
        let mut old: libc::stack_t = std::mem::zeroed();
        libc::sigaltstack(std::ptr::null(), &mut old);
        if old.ss_flags & libc::SS_DISABLE != 0 {
            let size = libc::SIGSTKSZ.max(64 << 10);
            let alt = libc::stack_t {
                ss_sp: Box::leak(vec![0u8; size].into_boxed_slice())
                    .as_mut_ptr()
                    .cast(),
                ss_flags: 0,
                ss_size: size,
            };
            assert_eq!(libc::sigaltstack(&alt, std::ptr::null_mut()), 0);
        }
        let mut action: libc::sigaction = std::mem::zeroed();
        action.sa_sigaction = on_sigsegv as *const () as usize;
        action.sa_flags = libc::SA_SIGINFO | libc::SA_ONSTACK;
        libc::sigemptyset(&mut action.sa_mask);
        assert_eq!(
            libc::sigaction(libc::SIGSEGV, &action, std::ptr::null_mut()),
            0
        );
    });
}

extern "C" fn on_sigsegv(sig: libc::c_int, info: *mut libc::siginfo_t, _: *mut libc::c_void) {
    // SAFETY: the kernel passes a valid siginfo_t to an SA_SIGINFO handler.
    let addr = unsafe { (*info).si_addr() } as usize;
    let (low, page) = (
        STACK_LOW.load(Ordering::SeqCst),
        PAGE.load(Ordering::SeqCst),
    );
    // SAFETY: async-signal-safe calls on zeroed plain data.
    unsafe {
        if is_stack_overflow(addr, low, page) {
            libc::_exit(1);
        }
        let mut action: libc::sigaction = std::mem::zeroed();
        action.sa_sigaction = libc::SIG_DFL;
        libc::sigaction(sig, &action, std::ptr::null_mut());
    }
}

#[cfg(test)]
mod tests {
    use super::is_stack_overflow;

    #[test]
    fn only_the_page_below_the_stack_is_an_overflow() {
        let (low, page) = (0x7ffd_0000_0000, 4096);
        assert!(is_stack_overflow(low - 1, low, page));
        assert!(is_stack_overflow(low - 8, low, page));
        assert!(is_stack_overflow(low - page, low, page));
        assert!(!is_stack_overflow(low - page - 1, low, page));
        assert!(!is_stack_overflow(low, low, page)); // the stack's own lowest byte
        assert!(!is_stack_overflow(low + 100, low, page));
        assert!(!is_stack_overflow(0, low, page)); // a null pointer
        assert!(!is_stack_overflow(16, low, page));
        assert!(!is_stack_overflow(0x5555_0000_1000, low, page)); // the heap's side
        assert!(!is_stack_overflow(low - 8, 0, page)); // not set up: nothing is
        assert!(!is_stack_overflow(0, page / 2, page)); // a low end near 0 does not take in null
    }
}

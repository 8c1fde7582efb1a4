//! `zedi_fuzz::reject_stack_overflow` is narrow: an overrun of the main thread's stack exits 1,
//! every other fault still dies by its signal. Each case runs in a child process (this binary
//! again) on its main thread, as a fuzz case runs; `harness = false` keeps libtest's threads out.

use std::os::unix::process::ExitStatusExt;
use std::process::Command;

const CASE: &str = "ZEDI_FUZZ_GUARD_CASE";

fn recurse(n: u64) -> u64 {
    // A frame the optimiser keeps (the laz crate's recursion is of small frames too).
    let a = std::hint::black_box([n; 8]);
    if std::hint::black_box(a[1]) == u64::MAX {
        return 0;
    }
    recurse(a[2] + 1) + a[3]
}

fn run(case: &str) {
    zedi_fuzz::reject_stack_overflow();
    let page = 4096;
    // SAFETY: none; each of these is meant to fault (or abort).
    unsafe {
        match case {
            "overflow" => println!("{}", recurse(0)),
            "null" => std::ptr::write_volatile(std::ptr::null_mut::<u64>(), 1),
            "unmapped" => {
                let p = libc::mmap(
                    std::ptr::null_mut(),
                    page,
                    libc::PROT_NONE,
                    libc::MAP_PRIVATE | libc::MAP_ANONYMOUS,
                    -1,
                    0,
                );
                assert_ne!(p, libc::MAP_FAILED);
                std::ptr::write_volatile(p.cast::<u64>(), 1);
            }
            // Below the stack, past the page the guard takes for an overrun.
            "below the stack" => {
                let mut attr: libc::pthread_attr_t = std::mem::zeroed();
                libc::pthread_getattr_np(libc::pthread_self(), &mut attr);
                let (mut addr, mut size) = (std::ptr::null_mut(), 0);
                libc::pthread_attr_getstack(&attr, &mut addr, &mut size);
                let p = (addr as usize).next_multiple_of(page) - 3 * page;
                std::ptr::write_volatile(p as *mut u64, 1);
            }
            "abort" => std::process::abort(),
            _ => unreachable!(),
        }
    }
}

fn main() {
    if let Ok(case) = std::env::var(CASE) {
        run(&case);
        return;
    }
    let exe = std::env::current_exe().unwrap();
    for (case, code, signal) in [
        ("overflow", Some(1), None),
        ("null", None, Some(libc::SIGSEGV)),
        ("unmapped", None, Some(libc::SIGSEGV)),
        ("below the stack", None, Some(libc::SIGSEGV)),
        ("abort", None, Some(libc::SIGABRT)),
    ] {
        let out = Command::new(&exe).env(CASE, case).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        println!("{case}: {:?} {}", out.status, stderr.trim());
        assert_eq!(
            (out.status.code(), out.status.signal()),
            (code, signal),
            "{case}"
        );
        assert!(!stderr.contains("overflowed"), "{case}: {stderr}");
    }
    println!("stack_guard: 5 cases ok");
}

//! The process's peak resident memory, for reports and benchmarks.

/// Peak resident set size of this process so far, in bytes, where the platform tells it.
pub fn peak_rss_bytes() -> Option<u64> {
    #[cfg(unix)]
    {
        let mut usage = std::mem::MaybeUninit::<libc::rusage>::zeroed();
        // SAFETY: getrusage writes a plain struct into the pointer it is given; on failure it
        // returns non-zero and we report nothing.
        #[allow(unsafe_code)]
        let (rc, usage) = unsafe {
            let rc = libc::getrusage(libc::RUSAGE_SELF, usage.as_mut_ptr());
            (rc, usage.assume_init())
        };
        if rc != 0 {
            return None;
        }
        let max = u64::try_from(usage.ru_maxrss).ok()?;
        // Linux reports KiB, macOS bytes.
        if cfg!(target_os = "macos") {
            Some(max)
        } else {
            Some(max * 1024)
        }
    }
    #[cfg(not(unix))]
    {
        None
    }
}

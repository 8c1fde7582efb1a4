//! What keeps a run from harming the files around it: the identities of the files it reads (no
//! output may replace one), the partial files and folders to remove when it stops early (an
//! error, SIGINT, SIGTERM), and the stale partial files of runs killed before.
//!
//! Files are compared by device and inode, through symlinks: a hard link, a symlink or a path
//! spelled differently is still the same file.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

use crate::error::{Error, Result};

/// A file's identity: device and inode (Unix), else its canonical path.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FileId(Id);

#[cfg(unix)]
type Id = (u64, u64);
#[cfg(not(unix))]
type Id = PathBuf;

impl FileId {
    /// The identity of the file `path` names (following symlinks), or `None` when there is none.
    pub fn of(path: &Path) -> Option<FileId> {
        #[cfg(unix)]
        {
            use std::os::unix::fs::MetadataExt;
            let m = std::fs::metadata(path).ok()?;
            Some(FileId((m.dev(), m.ino())))
        }
        #[cfg(not(unix))]
        {
            std::fs::canonicalize(path).ok().map(FileId)
        }
    }
}

/// The files this process reads, with the path each was given by.
static INPUTS: Mutex<Vec<(FileId, PathBuf)>> = Mutex::new(Vec::new());

/// Records `path` as an input of this process: no output may replace it.
pub fn note_input(path: &Path) {
    if let Some(id) = FileId::of(path) {
        let mut inputs = INPUTS.lock().unwrap_or_else(|e| e.into_inner());
        // An entry of the same identity is an earlier path of this file, or of a removed file
        // whose inode this one reuses: the new path replaces it.
        inputs.retain(|(i, _)| *i != id);
        inputs.push((id, path.to_path_buf()));
    }
}

/// The input `path` is (the path it was read by), if it is one. An input whose path no longer
/// names it (removed, as the survey's spill files are, or replaced) is none: its inode may have
/// been reused by the very file being written.
pub fn input_at(path: &Path) -> Option<PathBuf> {
    let id = FileId::of(path)?;
    let inputs = INPUTS.lock().unwrap_or_else(|e| e.into_inner());
    inputs
        .iter()
        .find(|(i, p)| *i == id && FileId::of(p).as_ref() == Some(i))
        .map(|(_, p)| p.clone())
}

/// Fails when writing `path` would replace a file this process reads.
pub fn check_output(path: &Path) -> Result<()> {
    match input_at(path) {
        None => Ok(()),
        Some(input) if input == path => Err(Error::output(
            path,
            "it is an input of this command; zedi never writes over a file it reads",
        )),
        Some(input) => Err(Error::output(
            path,
            format!(
                "it is the same file as the input {}; zedi never writes over a file it reads",
                input.display()
            ),
        )),
    }
}

/// Something to remove if the process stops before it is done.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Leftover {
    /// A file.
    File(PathBuf),
    /// A folder and everything in it.
    Tree(PathBuf),
    /// A folder, only if it is empty.
    EmptyDir(PathBuf),
}

static LEFTOVERS: Mutex<Vec<Leftover>> = Mutex::new(Vec::new());

fn register(l: Leftover) {
    LEFTOVERS.lock().unwrap_or_else(|e| e.into_inner()).push(l);
}

fn unregister(l: &Leftover) {
    let mut all = LEFTOVERS.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(i) = all.iter().rposition(|x| x == l) {
        all.swap_remove(i);
    }
}

fn remove(l: &Leftover) {
    let _ = match l {
        Leftover::File(p) => std::fs::remove_file(p),
        Leftover::Tree(p) => std::fs::remove_dir_all(p),
        Leftover::EmptyDir(p) => std::fs::remove_dir(p),
    };
}

/// Removes its path when dropped (an error path) or when the process is stopped by SIGINT or
/// SIGTERM, unless [`Cleanup::keep`] was called.
#[derive(Debug)]
#[must_use]
pub struct Cleanup(Option<Leftover>);

impl Cleanup {
    /// A file to remove.
    pub fn file(path: &Path) -> Cleanup {
        Cleanup::new(Leftover::File(path.into()))
    }

    /// A folder to remove with everything in it.
    pub fn tree(path: &Path) -> Cleanup {
        Cleanup::new(Leftover::Tree(path.into()))
    }

    /// A folder to remove if it is still empty.
    pub fn empty_dir(path: &Path) -> Cleanup {
        Cleanup::new(Leftover::EmptyDir(path.into()))
    }

    /// The folder `dir` and every missing parent of it, created; those created here are removed
    /// again when they are left empty (a run that failed leaves no empty output folder).
    pub fn create_dir_all(dir: &Path) -> std::io::Result<Vec<Cleanup>> {
        let mut missing = Vec::new();
        let mut d = Some(dir);
        while let Some(p) = d.filter(|p| !p.as_os_str().is_empty() && !p.exists()) {
            missing.push(p.to_path_buf());
            d = p.parent();
        }
        std::fs::create_dir_all(dir)?;
        // Registered outermost first (a signal removes the newest first) and returned innermost
        // first (dropped in order): either way a folder goes before its parent.
        let mut created: Vec<Cleanup> = missing
            .iter()
            .rev()
            .map(|p| Cleanup::empty_dir(p))
            .collect();
        created.reverse();
        Ok(created)
    }

    fn new(l: Leftover) -> Cleanup {
        register(l.clone());
        Cleanup(Some(l))
    }

    /// The path is kept: the work it held is complete.
    pub fn keep(mut self) {
        if let Some(l) = self.0.take() {
            unregister(&l);
        }
    }
}

impl Drop for Cleanup {
    fn drop(&mut self) {
        if let Some(l) = self.0.take() {
            unregister(&l);
            remove(&l);
        }
    }
}

/// Removes every registered leftover, newest first (files before the folders holding them).
pub fn remove_leftovers() {
    let all = std::mem::take(&mut *LEFTOVERS.lock().unwrap_or_else(|e| e.into_inner()));
    all.iter().rev().for_each(remove);
}

/// The mapped input files: start address, length, path.
static MAPS: Mutex<Vec<(usize, usize, PathBuf)>> = Mutex::new(Vec::new());

/// The address of a SIGBUS fault (a mapped file that shrank), 0 when none.
static BUS_ADDR: AtomicUsize = AtomicUsize::new(0);

/// Set by a SIGSEGV: a decoder overran its stack (the laz crate's GPS-time decoder recurses once
/// per symbol of corrupt data, without end) or faulted.
static SEGV: AtomicBool = AtomicBool::new(false);

/// Set by the signal thread before it removes the leftovers: from then on the process ends with
/// its exit code, not with an error the removal caused in a worker (a spill file gone).
static STOPPING: AtomicBool = AtomicBool::new(false);

/// Whether a stop signal is being handled. The command's own outcome must then wait for the
/// signal thread's exit ([`wait_if_stopping`]).
fn stopping() -> bool {
    STOPPING.load(Ordering::SeqCst)
}

/// Waits for the signal thread to end the process when a stop signal is being handled (it
/// exits within the leftovers' removal); returns at once otherwise.
pub fn wait_if_stopping() {
    while stopping() {
        std::thread::park_timeout(std::time::Duration::from_secs(1));
    }
}

/// Records the map of `path` at `start..start + len`, so that a fault in it can name the file.
pub fn note_map(start: usize, len: usize, path: &Path) {
    let mut maps = MAPS.lock().unwrap_or_else(|e| e.into_inner());
    maps.push((start, len, path.to_path_buf()));
}

/// Forgets the map at `start` (unmapped).
pub fn forget_map(start: usize) {
    let mut maps = MAPS.lock().unwrap_or_else(|e| e.into_inner());
    maps.retain(|m| m.0 != start);
}

/// The mapped file holding `addr`, or the only one mapped.
fn mapped_file(addr: usize) -> Option<PathBuf> {
    let maps = MAPS.lock().unwrap_or_else(|e| e.into_inner());
    maps.iter()
        .find(|(s, n, _)| (*s..s + n).contains(&addr))
        .or(maps.first().filter(|_| maps.len() == 1))
        .map(|m| m.2.clone())
}

/// SIGBUS: a mapped file shrank under the reader (truncated or rewritten in place). The handler
/// only notes the address and hands over to the signal thread (a SIGTERM with the address set),
/// which names the file, removes the leftovers and exits with 1; the faulting thread waits for
/// that (returning would fault again).
#[cfg(unix)]
#[allow(unsafe_code)]
extern "C" fn on_sigbus(_: libc::c_int, info: *mut libc::siginfo_t, _: *mut libc::c_void) {
    // SAFETY: `info` is the kernel's siginfo for this signal; the atomic store is
    // async-signal-safe.
    let addr = unsafe { (*info).si_addr() } as usize;
    BUS_ADDR.store(addr.max(1), Ordering::SeqCst);
    hand_over();
}

/// Ends a fault handler: wakes the signal thread (a SIGTERM with the fault noted), which ends the
/// process, and waits for it (returning would fault again).
#[cfg(unix)]
#[allow(unsafe_code)]
fn hand_over() -> ! {
    // SAFETY: kill, getpid and pause are async-signal-safe.
    unsafe {
        libc::kill(libc::getpid(), libc::SIGTERM);
        loop {
            libc::pause();
        }
    }
}

/// SIGSEGV: a thread overran its stack or faulted. Handed over as SIGBUS is, on the thread's
/// alternate signal stack (the standard library gives every thread one): the signal thread
/// names the input, removes the leftovers and exits with 1, instead of an abort that leaves
/// them.
#[cfg(unix)]
extern "C" fn on_sigsegv(_: libc::c_int, _: *mut libc::siginfo_t, _: *mut libc::c_void) {
    SEGV.store(true, Ordering::SeqCst);
    hand_over();
}

/// Makes SIGINT and SIGTERM remove every registered leftover, then end the process with
/// 128 + the signal's number (130, 143); and a SIGBUS in a mapped input (the file shrank while
/// read) a one-line error naming the file, exit 1, leftovers removed too. Call it before any
/// thread starts: it blocks SIGINT and SIGTERM in the calling thread (threads started later
/// inherit that) and waits for them on a thread of its own, where the cleanup may take locks and
/// allocate.
#[cfg(unix)]
#[allow(unsafe_code)]
pub fn handle_stop_signals() {
    // SAFETY: sigset_t is plain data initialised by sigemptyset; pthread_sigmask and sigwait
    // only read it.
    unsafe {
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        libc::sigaddset(&mut set, libc::SIGINT);
        libc::sigaddset(&mut set, libc::SIGTERM);
        if libc::pthread_sigmask(libc::SIG_BLOCK, &set, std::ptr::null_mut()) != 0 {
            return;
        }
        let set = set;
        let spawned = std::thread::Builder::new()
            .name("zedi-signals".into())
            .spawn(move || {
                let mut sig: libc::c_int = 0;
                if libc::sigwait(&set, &mut sig) == 0 {
                    STOPPING.store(true, Ordering::SeqCst);
                    remove_leftovers();
                    // The last words go on a line of their own, not after the progress line.
                    crate::stream::progress::end();
                    let addr = BUS_ADDR.load(Ordering::SeqCst);
                    let fault = if addr != 0 {
                        Some("the file shrank while zedi read it (truncated or rewritten in place by another program)")
                    } else if SEGV.load(Ordering::SeqCst) {
                        Some("reading it overran a decoder's stack or faulted (corrupt compressed data: the laz crate's GPS-time decoder recurses without end on some)")
                    } else {
                        None
                    };
                    if let Some(what) = fault {
                        let file = mapped_file(addr)
                            .map_or("an input".to_string(), |p| p.display().to_string());
                        eprintln!("zedi: {file}: {what}; partial outputs removed");
                        libc::_exit(1);
                    }
                    let name = if sig == libc::SIGINT {
                        "SIGINT"
                    } else {
                        "SIGTERM"
                    };
                    eprintln!("zedi: stopped by {name}; partial outputs removed");
                    libc::_exit(128 + sig);
                }
            });
        if spawned.is_err() {
            libc::pthread_sigmask(libc::SIG_UNBLOCK, &set, std::ptr::null_mut());
            return;
        }
        for (sig, handler, flags) in [
            (libc::SIGBUS, on_sigbus as *const () as usize, 0),
            (
                libc::SIGSEGV,
                on_sigsegv as *const () as usize,
                libc::SA_ONSTACK,
            ),
        ] {
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = handler;
            action.sa_flags = libc::SA_SIGINFO | flags;
            libc::sigemptyset(&mut action.sa_mask);
            libc::sigaction(sig, &action, std::ptr::null_mut());
        }
    }
}

/// Not Unix: the default handling.
#[cfg(not(unix))]
pub fn handle_stop_signals() {}

/// The prefix and suffix of zedi's temporary output files.
pub const PART_PREFIX: &str = ".zedi-";
/// See [`PART_PREFIX`].
pub const PART_SUFFIX: &str = ".part";

/// Holds an advisory lock on a partial file (or folder, opened as a file) while it is written,
/// so that [`sweep_parts`] in another process knows it is live.
pub fn hold_part(f: &std::fs::File) {
    // Failure only means no lock: the file is then protected by its age alone.
    let _ = f.try_lock();
}

/// Removes the partial files and folders of zedi's own naming (`.zedi-*.part`: outputs being
/// written, spills, the cleaning's tiles and kept log) in `dir` that no live run holds: those of
/// runs killed before (kill -9, a crash, a power cut). One is left alone while it is locked or
/// younger than two seconds (a writer that created it and has yet to lock it). Returns the bytes
/// removed.
pub fn sweep_parts(dir: &Path) -> u64 {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    let mut freed = 0;
    for e in entries.flatten() {
        let name = e.file_name();
        let Some(name) = name.to_str() else { continue };
        if !(name.starts_with(PART_PREFIX) && name.ends_with(PART_SUFFIX)) {
            continue;
        }
        let path = e.path();
        let Ok(m) = std::fs::symlink_metadata(&path) else {
            continue;
        };
        let old = m
            .modified()
            .ok()
            .and_then(|t| t.elapsed().ok())
            .is_some_and(|age| age.as_secs() >= 2);
        if !old || !unheld(&path) {
            continue;
        }
        if m.is_file() && std::fs::remove_file(&path).is_ok() {
            freed += m.len();
        } else if m.is_dir() {
            let bytes = tree_bytes(&path);
            if std::fs::remove_dir_all(&path).is_ok() {
                freed += bytes;
            }
        }
    }
    freed
}

/// Bytes of the files directly in the folder `dir` (zedi's part folders hold no others).
fn tree_bytes(dir: &Path) -> u64 {
    std::fs::read_dir(dir).map_or(0, |entries| {
        entries
            .flatten()
            .filter_map(|e| e.metadata().ok())
            .filter(|m| m.is_file())
            .map(|m| m.len())
            .sum()
    })
}

/// True when no process holds the lock of [`hold_part`] on `path`.
fn unheld(path: &Path) -> bool {
    // Closing the file releases the lock taken here.
    std::fs::File::open(path).is_ok_and(|f| f.try_lock().is_ok())
}

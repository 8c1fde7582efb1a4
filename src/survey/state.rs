//! What a survey folder remembers between runs: `state.json` (per site, the content key of the
//! inputs its result was computed from, and the result), and the lock `.lock` that keeps two runs
//! out of one folder.
//!
//! The content key is FNV-1a (64 bit) over, in order: a format tag and zedi's version; each
//! mosaic's canonical path, size and modification time (its identity: hashing the bytes of
//! gigabytes of mosaic every night would cost a pass); the site's catalog entry (as canonical
//! JSON); the reference file's bytes and the profile parsed from it (which covers an elevation
//! image the file names); and the run parameters that the figures depend on (canonical JSON,
//! [`crate::pipeline::figure_parameters`]: not the memory budget, tiles or threads, which
//! change how the work is done, not its result; an entry records the budget when its lattice
//! had to be coarsened to fit it, [`Entry::memory_bound`]). FNV-1a is not
//! cryptographic: it detects change, it does not resist forgery, which a catalog does not need.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::io::write::write_file_atomic;

/// FNV-1a, 64 bit: stable across platforms and versions (unlike `std`'s hasher).
#[derive(Debug, Clone, Copy)]
pub struct Fnv(u64);

impl Default for Fnv {
    fn default() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv {
    /// Hashes `bytes`, preceded by their length so that field boundaries count.
    pub fn field(&mut self, bytes: &[u8]) -> &mut Self {
        self.raw(&(bytes.len() as u64).to_le_bytes());
        self.raw(bytes)
    }

    fn raw(&mut self, bytes: &[u8]) -> &mut Self {
        for b in bytes {
            self.0 ^= u64::from(*b);
            self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
        }
        self
    }

    /// The hash so far.
    pub fn finish(&self) -> u64 {
        self.0
    }

    /// The hash of one string.
    pub fn of(s: &str) -> u64 {
        Fnv::default().field(s.as_bytes()).finish()
    }
}

/// The identity of a mosaic file: canonical path, size, modification time.
pub fn mosaic_identity(path: &Path) -> Result<String> {
    let canon = std::fs::canonicalize(path).map_err(|e| Error::io(path, e))?;
    let m = std::fs::metadata(&canon).map_err(|e| Error::io(path, e))?;
    let mtime = m
        .modified()
        .ok()
        .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
        .map_or(0, |d| d.as_nanos());
    Ok(format!("{}\0{}\0{}", canon.display(), m.len(), mtime))
}

/// One site's result as the summary shows it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SiteResult {
    /// The site.
    pub id: String,
    /// `ok` or `failed`.
    pub status: String,
    /// The damage figure, % (null when failed).
    pub damage_percent: Option<f64>,
    /// Its uncertainty interval.
    pub damage_percent_interval: Option<[f64; 2]>,
    /// Remaining volume, m³.
    pub volume_m3: Option<f64>,
    /// The reference's volume, m³.
    pub reference_volume_m3: Option<f64>,
    /// The site's report.json, relative to the survey folder.
    pub report: Option<String>,
    /// Why it failed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// Seconds its measurement took.
    pub seconds: f64,
}

/// One site in `state.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Entry {
    /// Content key of the inputs the result was computed from, hex.
    pub key: String,
    /// The result.
    pub result: SiteResult,
    /// The memory budget, bytes, that the result's lattice was coarsened to fit (the one case
    /// where `--memory`, left out of the key, changes the figures): a run with another budget
    /// measures the site again. `None`: the figures do not depend on the budget.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub memory_bound: Option<u64>,
}

impl Entry {
    /// Whether this entry is the result of a run with `key` under the budget `memory_bytes`.
    pub fn is_current(&self, key: &str, memory_bytes: u64) -> bool {
        self.key == key
            && self.result.status != "failed"
            && self.memory_bound.is_none_or(|m| m == memory_bytes)
    }
}

/// `state.json`.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct State {
    /// Format version.
    pub version: u32,
    /// Per site id.
    pub sites: BTreeMap<String, Entry>,
    /// Bounding boxes of mosaics seen, by identity hash (hex): for the top view of runs that
    /// read no mosaic.
    #[serde(default)]
    pub mosaic_bounds: BTreeMap<String, [f64; 4]>,
}

impl State {
    /// The state in `dir`, or an empty one when there is none. An unreadable state is an
    /// error rather than silently recomputing everything.
    pub fn load(dir: &Path) -> Result<State> {
        let path = dir.join("state.json");
        match std::fs::read(&path) {
            Ok(bytes) => State::parse(&bytes, &path),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(State {
                version: 1,
                ..State::default()
            }),
            Err(e) => Err(Error::io(&path, e)),
        }
    }

    /// Parses and checks the bytes of a `state.json` (`path` names it in errors): every site id
    /// is one a catalog accepts ([`super::check_id`]: a plain folder name) and is the id of its
    /// result, whose report is `<id>/report.json` or none; every key is 16 hex digits; every
    /// mosaic's box is finite with min ≤ max. The ids of state.json only select entries for the
    /// catalog's sites, and its results go into summary.json, so a state that no run of zedi
    /// wrote is refused rather than passed on.
    pub fn parse(bytes: &[u8], path: &Path) -> Result<State> {
        let bad = |msg: String| {
            Error::malformed(path, format!("{msg}; remove it to recompute every site"))
        };
        let state: State = serde_json::from_slice(bytes).map_err(|e| bad(e.to_string()))?;
        for (id, e) in &state.sites {
            super::check_id(id).map_err(|m| bad(format!("site {m}")))?;
            if e.result.id != *id {
                return Err(bad(format!(
                    "site '{id}' holds the result of another site ('{}')",
                    e.result.id.escape_debug()
                )));
            }
            check_report(&e.result).map_err(&bad)?;
            if !is_key(&e.key) {
                return Err(bad(format!(
                    "site '{id}': key '{}' is not 16 hex digits",
                    e.key.escape_debug()
                )));
            }
        }
        for (k, b) in &state.mosaic_bounds {
            if !is_key(k) || !valid_box(b) {
                return Err(bad(format!(
                    "mosaic '{}': not 16 hex digits with a box of finite numbers, min ≤ max",
                    k.escape_debug()
                )));
            }
        }
        Ok(state)
    }

    /// Writes the state atomically.
    pub fn save(&self, dir: &Path) -> Result<()> {
        let json = serde_json::to_string_pretty(self).expect("invariant: the state serialises");
        write_file_atomic(&dir.join("state.json"), (json + "\n").as_bytes())
    }
}

/// Whether `key` is a content key as [`super::content_key`] writes it: 16 lowercase hex digits.
fn is_key(key: &str) -> bool {
    key.len() == 16
        && key
            .bytes()
            .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b))
}

/// Whether `b` is a box `[xmin, ymin, xmax, ymax]` of finite numbers, min ≤ max.
pub fn valid_box(b: &[f64; 4]) -> bool {
    b.iter().all(|v| v.is_finite()) && b[0] <= b[2] && b[1] <= b[3]
}

/// Checks a result read back (state.json, a shard's summary.json): its report, when it has one,
/// is `<id>/report.json`, as the survey writes it (it becomes a link in index.html, and
/// survey-merge copies the report beside it).
pub fn check_report(r: &SiteResult) -> std::result::Result<(), String> {
    match &r.report {
        Some(rep) if *rep != format!("{}/report.json", r.id) => Err(format!(
            "site '{}': report '{}' is not '{}/report.json'",
            r.id,
            rep.escape_debug(),
            r.id
        )),
        _ => Ok(()),
    }
}

/// The pid a lock file's text names (`None`: not a pid, as in a lock just created).
pub fn lock_owner(text: &str) -> Option<u32> {
    text.trim().parse::<u32>().ok()
}

/// The lock on a survey folder: `.lock`, created exclusively, holding the owner's pid; removed
/// when dropped. A lock whose pid is no longer running (a run killed with -9, a crashed machine)
/// is stale and taken over.
#[derive(Debug)]
pub struct Lock {
    path: PathBuf,
    /// Removes the lock on SIGINT and SIGTERM too.
    _cleanup: crate::io::guard::Cleanup,
}

/// What happened when locking.
#[derive(Debug)]
pub enum Locked {
    /// The lock is ours; `stale` holds the pid of a dead owner whose lock was taken over.
    Acquired {
        /// The lock.
        lock: Lock,
        /// A dead owner's pid.
        stale: Option<u32>,
    },
    /// Another live process holds it.
    Busy {
        /// Its pid.
        pid: u32,
    },
}

impl Lock {
    /// Tries to lock `dir`.
    pub fn acquire(dir: &Path) -> Result<Locked> {
        let path = dir.join(".lock");
        let mut stale = None;
        // Two rounds: the second after removing a stale lock.
        for _ in 0..2 {
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path)
            {
                Ok(mut f) => {
                    writeln!(f, "{}", std::process::id()).map_err(|e| Error::io(&path, e))?;
                    f.sync_all().map_err(|e| Error::io(&path, e))?;
                    return Ok(Locked::Acquired {
                        lock: Lock {
                            _cleanup: crate::io::guard::Cleanup::file(&path),
                            path,
                        },
                        stale,
                    });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let text = std::fs::read_to_string(&path).unwrap_or_default();
                    let pid = lock_owner(&text);
                    match pid {
                        Some(pid) if alive(pid) => return Ok(Locked::Busy { pid }),
                        // Just created, its pid not yet written: busy, not stale (pid 0 says
                        // "not known yet").
                        None if young(&path) => return Ok(Locked::Busy { pid: 0 }),
                        _ => {
                            // Re-read just before removing, so that a lock another run took
                            // over in the meantime is not removed (a small window remains;
                            // docs/cron.md).
                            if std::fs::read_to_string(&path).unwrap_or_default() == text {
                                let _ = std::fs::remove_file(&path);
                            }
                            stale = Some(pid.unwrap_or(0));
                        }
                    }
                }
                Err(e) => return Err(Error::io(&path, e)),
            }
        }
        let pid = std::fs::read_to_string(&path)
            .ok()
            .and_then(|t| lock_owner(&t))
            .unwrap_or(0);
        Ok(Locked::Busy { pid })
    }
}

impl Drop for Lock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// True when `path` was modified in the last few seconds.
fn young(path: &Path) -> bool {
    std::fs::metadata(path)
        .and_then(|m| m.modified())
        .ok()
        .and_then(|t| t.elapsed().ok())
        .is_some_and(|age| age.as_secs() < 5)
}

/// True when a process `pid` exists. Linux: /proc/PID; elsewhere `kill -0`.
fn alive(pid: u32) -> bool {
    if pid == 0 {
        return false;
    }
    if Path::new("/proc/self").exists() {
        return Path::new(&format!("/proc/{pid}")).exists();
    }
    std::process::Command::new("kill")
        .args(["-0", &pid.to_string()])
        .stderr(std::process::Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv_matches_the_reference_vectors() {
        // FNV-1a 64 of "" and "a" (the published test vectors), without the length prefix.
        assert_eq!(Fnv::default().finish(), 0xcbf2_9ce4_8422_2325);
        assert_eq!(Fnv::default().raw(b"a").finish(), 0xaf63_dc4c_8601_ec8c);
        assert_ne!(
            Fnv::default().field(b"ab").field(b"c").finish(),
            Fnv::default().field(b"a").field(b"bc").finish()
        );
    }

    #[test]
    fn lock_is_exclusive_and_stale_locks_are_taken_over() {
        let dir = tempfile::tempdir().unwrap();
        let Locked::Acquired { lock, stale: None } = Lock::acquire(dir.path()).unwrap() else {
            panic!("first lock");
        };
        assert!(matches!(
            Lock::acquire(dir.path()).unwrap(),
            Locked::Busy { pid } if pid == std::process::id()
        ));
        drop(lock);
        assert!(!dir.path().join(".lock").exists());
        // A pid that cannot be running (above Linux's pid_max).
        std::fs::write(dir.path().join(".lock"), "99999999\n").unwrap();
        let Locked::Acquired { stale, .. } = Lock::acquire(dir.path()).unwrap() else {
            panic!("stale lock not taken over");
        };
        assert_eq!(stale, Some(99_999_999));
    }
}

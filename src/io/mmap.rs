//! Memory-mapped input files: with the signal handling of [`super::guard`], the only `unsafe` in
//! zedi.
//!
//! Readers decode straight from the map, and tell it which byte ranges they are done with so the
//! kernel can drop those pages: mapped pages count towards resident memory, and without this a
//! scan of a 700 MB file would hold 700 MB.

#![allow(unsafe_code)]

use std::fs::File;
use std::io::{self, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::error::{Error, Result};

/// Pages are released in runs of at least this many bytes: fewer system calls, same bound.
pub const RELEASE_STEP: usize = 8 << 20;

/// A read-only memory map of a whole file.
#[derive(Debug)]
pub struct Map {
    path: PathBuf,
    map: memmap2::Mmap,
}

impl Map {
    /// Maps `path` read-only. Fails with a clear error for directories, empty and unreadable
    /// files.
    pub fn open(path: &Path) -> Result<Map> {
        let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
        if !meta.is_file() {
            return Err(Error::NotAFile { path: path.into() });
        }
        if meta.len() == 0 {
            return Err(Error::Empty { path: path.into() });
        }
        let file = File::open(path).map_err(|e| Error::io(path, e))?;
        // SAFETY: the map is read-only and private. zedi never writes its inputs; if another
        // process truncates or rewrites the file while it is mapped, reads may see the new bytes
        // or fault. That is the documented price of mapping (ripgrep makes the same trade), and
        // it is why the library exposes mapping only through this type.
        let map = unsafe { memmap2::Mmap::map(&file) }.map_err(|e| Error::io(path, e))?;
        #[cfg(unix)]
        {
            // A hint only: a failure changes nothing but speed.
            let _ = map.advise(memmap2::Advice::Sequential);
        }
        super::guard::note_map(map.as_ptr() as usize, map.len(), path);
        Ok(Map {
            path: path.into(),
            map,
        })
    }

    /// The file's path, for error messages.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The whole file.
    pub fn bytes(&self) -> &[u8] {
        &self.map
    }

    /// Tells the kernel that the bytes `start..end` will not be read again soon, so their pages
    /// can leave resident memory. Only whole pages inside the range are released; reading them
    /// again later is still correct (they are read back from the file).
    pub fn release(&self, start: usize, end: usize) {
        #[cfg(unix)]
        {
            const PAGE: usize = 4096;
            let lo = start.div_ceil(PAGE) * PAGE;
            let hi = end.min(self.map.len()) / PAGE * PAGE;
            if hi > lo {
                // SAFETY: DONTNEED on a read-only, file-backed private mapping that is never
                // written only drops clean pages; a later access reloads them from the file, so
                // no slice handed out by `bytes()` can observe different contents.
                let _ = unsafe {
                    self.map
                        .unchecked_advise_range(memmap2::UncheckedAdvice::DontNeed, lo, hi - lo)
                };
            }
        }
        #[cfg(not(unix))]
        {
            let _ = (start, end);
        }
    }
}

impl Drop for Map {
    fn drop(&mut self) {
        super::guard::forget_map(self.map.as_ptr() as usize);
    }
}

/// A `Read + Seek` view of a shared map that releases pages behind its cursor, for decoders (the
/// `las` crate's LAZ reader) that want an owned reader.
#[derive(Debug, Clone)]
pub struct MapCursor {
    map: Arc<Map>,
    pos: usize,
    released: usize,
}

impl MapCursor {
    /// A cursor at the start of `map`.
    pub fn new(map: Arc<Map>) -> MapCursor {
        MapCursor {
            map,
            pos: 0,
            released: 0,
        }
    }
}

impl Read for MapCursor {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let bytes = self.map.bytes();
        let start = self.pos.min(bytes.len());
        let n = buf.len().min(bytes.len() - start);
        buf[..n].copy_from_slice(&bytes[start..start + n]);
        self.pos = start + n;
        if self.pos >= self.released + RELEASE_STEP {
            self.map.release(self.released, self.pos);
            self.released = self.pos;
        }
        Ok(n)
    }
}

impl Seek for MapCursor {
    fn seek(&mut self, to: SeekFrom) -> io::Result<u64> {
        let len = self.map.bytes().len() as i128;
        let target = match to {
            SeekFrom::Start(p) => i128::from(p),
            SeekFrom::End(d) => len + i128::from(d),
            SeekFrom::Current(d) => self.pos as i128 + i128::from(d),
        };
        if target < 0 {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                "seek before start",
            ));
        }
        self.pos = usize::try_from(target).unwrap_or(usize::MAX);
        // Seeking back (the LAZ chunk table is read first) means pages may be needed again.
        self.released = self.released.min(self.pos);
        Ok(self.pos as u64)
    }
}

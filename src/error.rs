//! The library's one error type. Every variant names the file it is about, so that the binary can
//! print it as a single line: `zedi: <path>: <what is wrong>`.

use std::io;
use std::path::PathBuf;

/// Result alias used across the library.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Everything that can go wrong reading, streaming or writing a point cloud.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The operating system refused an operation on the file.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file concerned.
        path: PathBuf,
        /// What the operating system said.
        #[source]
        source: io::Error,
    },
    /// The path names a directory or another non-regular file.
    #[error("{}: not a regular file", path.display())]
    NotAFile {
        /// The path given.
        path: PathBuf,
    },
    /// The file holds no bytes at all.
    #[error("{}: the file is empty", path.display())]
    Empty {
        /// The file concerned.
        path: PathBuf,
    },
    /// The content is none of the formats zedi reads.
    #[error("{}: unrecognised format: {reason}", path.display())]
    UnknownFormat {
        /// The file concerned.
        path: PathBuf,
        /// What was seen instead.
        reason: String,
    },
    /// The content claims a format but breaks its rules (a bad header, a bad record).
    #[error("{}: {msg}", path.display())]
    Malformed {
        /// The file concerned.
        path: PathBuf,
        /// What is wrong, in words a user can act on.
        msg: String,
    },
    /// The file ends before the data its header declares.
    #[error("{}: truncated: the header declares {expected} {what} but the file holds only {actual}", path.display())]
    Truncated {
        /// The file concerned.
        path: PathBuf,
        /// What is counted ("points", "bytes").
        what: &'static str,
        /// What the header declares.
        expected: u64,
        /// What is actually there.
        actual: u64,
    },
    /// A coordinate is NaN or infinite and the policy is to reject such points.
    #[error("{}: point {index} has a non-finite coordinate (NaN or infinity); use --nonfinite skip to drop such points", path.display())]
    NonFinite {
        /// The file concerned.
        path: PathBuf,
        /// Index of the first offending point in the file.
        index: u64,
    },
    /// The cloud holds no valid point.
    #[error("{}: the cloud holds no valid point", path.display())]
    NoPoints {
        /// The file concerned.
        path: PathBuf,
    },
    /// Parameters that cannot work together (a damage the monument cannot have, say).
    #[error("{0}")]
    Invalid(String),
    /// An output cannot be written as asked.
    #[error("{}: cannot write: {msg}", path.display())]
    Output {
        /// The output file.
        path: PathBuf,
        /// Why not.
        msg: String,
    },
}

impl Error {
    /// Shorthand for [`Error::Malformed`].
    pub fn malformed(path: impl Into<PathBuf>, msg: impl Into<String>) -> Self {
        Error::Malformed {
            path: path.into(),
            msg: msg.into(),
        }
    }

    /// Shorthand for [`Error::Io`].
    pub fn io(path: impl Into<PathBuf>, source: io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }

    /// Shorthand for [`Error::Output`].
    pub fn output(path: impl Into<PathBuf>, msg: impl Into<String>) -> Self {
        Error::Output {
            path: path.into(),
            msg: msg.into(),
        }
    }
}

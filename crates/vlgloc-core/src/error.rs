//! Library error type. Every variant names where the problem is (a file, a feature, a
//! field or a line) and what is wrong, so the CLI and the server can show it unchanged.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The file could not be read or written at all.
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The content of a file (or of an in-memory document named like one) is malformed.
    /// `location` is a file name, optionally followed by a feature, field or line.
    #[error("{location}: {detail}")]
    Format { location: String, detail: String },
    /// Inputs that are well formed but cannot be used together (e.g. 2 detection lists
    /// for a 3-camera rig).
    #[error("{0}")]
    Invalid(String),
}

impl Error {
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }

    pub fn format(location: impl Into<String>, detail: impl Into<String>) -> Self {
        Error::Format {
            location: location.into(),
            detail: detail.into(),
        }
    }

    pub fn invalid(detail: impl Into<String>) -> Self {
        Error::Invalid(detail.into())
    }
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

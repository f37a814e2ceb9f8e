//! The one error type of Weld.
//!
//! Every fallible function returns [`Result`]. Messages name what is wrong and where
//! (file, option, value); the command line prints them on one line and exits with
//! status 2.

use std::path::PathBuf;

/// Everything that can go wrong while loading, rendering or writing.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A command-line option or its value is invalid.
    #[error("{0}")]
    Usage(String),
    /// A scene name, flag or file is invalid.
    #[error("{0}")]
    Scene(String),
    /// A scene file is malformed or uses something unsupported: where, and what.
    #[error("{}:{line}:{column}: {message}", file.display())]
    Parse {
        file: PathBuf,
        line: u32,
        column: u32,
        message: String,
    },
    /// Reading or writing a file failed.
    #[error("{path}: {message}")]
    Io { path: PathBuf, message: String },
    /// An image could not be encoded or decoded.
    #[error("{path}: {message}")]
    Image { path: PathBuf, message: String },
}

impl Error {
    pub fn usage(msg: impl Into<String>) -> Error {
        Error::Usage(msg.into())
    }

    pub fn scene(msg: impl Into<String>) -> Error {
        Error::Scene(msg.into())
    }

    pub fn io(path: impl Into<PathBuf>, err: impl std::fmt::Display) -> Error {
        Error::Io {
            path: path.into(),
            message: err.to_string(),
        }
    }

    pub fn image(path: impl Into<PathBuf>, err: impl std::fmt::Display) -> Error {
        Error::Image {
            path: path.into(),
            message: err.to_string(),
        }
    }
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

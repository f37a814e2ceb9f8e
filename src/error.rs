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

/// Most characters of a user-supplied value that an error message quotes.
pub const QUOTE_CHARS: usize = 40;

/// A user-supplied value as error messages quote it: on one line (control characters
/// shown as escapes) and cut to [`QUOTE_CHARS`] characters, with the full length said
/// when it was cut, so that a hostile 60 MB attribute never ends up on the terminal.
pub fn quote(value: &str) -> String {
    let mut out = String::new();
    for (chars, c) in value.chars().enumerate() {
        if chars == QUOTE_CHARS {
            out.push_str(&format!("... ({} bytes)", value.len()));
            return out;
        }
        if c.is_control() {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    out
}

/// A number as error messages show it: as Rust prints it when that is short, else in
/// scientific notation (`1e38`, never 39 digits).
pub fn number<T: std::fmt::Display + std::fmt::LowerExp>(v: T) -> String {
    let plain = v.to_string();
    if plain.len() <= 16 {
        plain
    } else {
        format!("{v:e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_shown_short() {
        assert_eq!(number(0.5f32), "0.5");
        assert_eq!(number(-3e38f32), "-3e38");
        assert_eq!(number(f64::MAX), "1.7976931348623157e308");
        assert_eq!(number(f32::INFINITY), "inf");
    }

    #[test]
    fn quote_keeps_short_values_and_cuts_long_ones_to_one_line() {
        assert_eq!(quote("0.5"), "0.5");
        assert_eq!(quote("a\nb"), "a\\nb");
        let long = "x".repeat(60_000_000);
        let q = quote(&long);
        assert!(q.len() < 80, "{}", q.len());
        assert!(q.ends_with("(60000000 bytes)"), "{q}");
        assert!(!q.contains('\n'));
    }
}

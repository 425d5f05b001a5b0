//! The library's error type: every error names the file and, where known, the
//! line, the field or the flag, and says why. Owns: [`Error`] and [`Result`].
//! The binary wraps these in `anyhow` for its messages; the library does not.

use std::path::{Path, PathBuf};

/// An error of the library.
#[non_exhaustive]
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A scene's input (the file and the line or field).
    #[error(transparent)]
    Scene(#[from] crate::scene::SceneError),
    /// A file or folder that could not be read, written, made or inspected.
    #[error("{}: {what}: {error}", path.display())]
    Io { path: PathBuf, what: &'static str, error: std::io::Error },
    /// A file refused for its kind or content: an output that is not a regular
    /// file, an image with NaN pixels, a record file's bad line (`path:line`).
    #[error("{}: {msg}", path.display())]
    File { path: PathBuf, msg: String },
    /// A line of a file refused (a record file's).
    #[error("{}:{line}: {msg}", path.display())]
    Line { path: PathBuf, line: usize, msg: String },
    /// A command-line flag whose value is refused.
    #[error("{flag}: {msg}")]
    Flag { flag: String, msg: String },
    /// Images that cannot be compared or merged: sizes differ, non-finite pixels,
    /// a black reference.
    #[error("{0}")]
    Images(String),
    /// A plot that could not be drawn.
    #[error("plot: {0}")]
    Plot(String),
    /// An error with what was being done (an option's name, the files compared).
    #[error("{what}: {cause}")]
    Context { what: String, cause: Box<Error> },
}

/// The library's result.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    pub fn io(path: &Path, what: &'static str, error: std::io::Error) -> Self {
        Error::Io { path: path.to_path_buf(), what, error }
    }

    pub fn file(path: &Path, msg: impl Into<String>) -> Self {
        Error::File { path: path.to_path_buf(), msg: msg.into() }
    }

    pub fn flag(flag: impl Into<String>, msg: impl Into<String>) -> Self {
        Error::Flag { flag: flag.into(), msg: msg.into() }
    }

    /// This error, said to have happened while doing `what`.
    pub fn within(self, what: impl Into<String>) -> Self {
        Error::Context { what: what.into(), cause: Box::new(self) }
    }
}

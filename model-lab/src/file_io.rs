//! The one error for a file the lab could not read or write, naming the file.

use std::path::{Path, PathBuf};

/// A file that could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum FileIoError {
    /// The file could not be opened or read.
    #[error("{file}: cannot read: {source}")]
    Read {
        /// The file.
        file: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file could not be written.
    #[error("{file}: cannot write: {source}")]
    Write {
        /// The file.
        file: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
}

impl FileIoError {
    /// A read failure of `file`, for `map_err`.
    pub fn read(file: &Path) -> impl FnOnce(std::io::Error) -> Self + '_ {
        move |source| Self::Read { file: file.to_path_buf(), source }
    }

    /// A write failure of `file`, for `map_err`.
    pub fn write(file: &Path) -> impl FnOnce(std::io::Error) -> Self + '_ {
        move |source| Self::Write { file: file.to_path_buf(), source }
    }
}

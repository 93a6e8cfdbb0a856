//! The draw crate's error type.

use std::path::PathBuf;

/// What went wrong while drawing or writing a picture.
#[derive(Debug, thiserror::Error)]
pub enum DrawError {
    /// A size or setting given by the caller is out of range.
    #[error("bad parameter {name}: {message}")]
    Param {
        /// The parameter's name.
        name: &'static str,
        /// What is wrong with it.
        message: String,
    },
    /// A picture file could not be written.
    // The OS error is part of the message (not a `source`), so that printing the error
    // chain does not say it twice.
    #[error("{path}: {os_error}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS (or the encoder) said.
        os_error: std::io::Error,
    },
}

impl DrawError {
    pub(crate) fn io(path: &std::path::Path, os_error: std::io::Error) -> DrawError {
        DrawError::Io {
            path: path.to_path_buf(),
            os_error,
        }
    }
}

/// `Result` with [`DrawError`].
pub type Result<T> = std::result::Result<T, DrawError>;

//! One error type for the crate: every variant says what was wrong and where.

use std::path::PathBuf;

/// Errors from building, loading, importing or querying vessel trees.
#[derive(Debug, thiserror::Error)]
pub enum AnatomyError {
    /// A file could not be read or written.
    // The OS error is part of the message (not a `source`), so that printing the error
    // chain does not say it twice.
    #[error("{path}: {os_error}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        os_error: std::io::Error,
    },
    /// A file was read but its content is wrong; `location` names the line, field or element.
    #[error("{path}: {location}: {message}")]
    Format {
        /// The file.
        path: PathBuf,
        /// Where in the file (e.g. "line 12", "markups[0].controlPoints[3].position").
        location: String,
        /// What is wrong.
        message: String,
    },
    /// A tree or case is structurally invalid (not tied to a file).
    #[error("invalid vessel tree: {0}")]
    Invalid(String),
    /// A named case or branch does not exist.
    #[error("unknown {kind} '{name}'{hint}")]
    Unknown {
        /// What kind of thing was looked up ("case", "branch").
        kind: &'static str,
        /// The name asked for.
        name: String,
        /// Extra help, e.g. the list of valid names (starts with ": " when present).
        hint: String,
    },
    /// Parameters given by the user are out of range.
    #[error("bad parameter {name}: {message}")]
    Param {
        /// The parameter's name.
        name: &'static str,
        /// What is wrong with it.
        message: String,
    },
}

impl AnatomyError {
    /// Shorthand for a [`AnatomyError::Format`] error.
    pub fn format(
        path: impl Into<PathBuf>,
        location: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        AnatomyError::Format {
            path: path.into(),
            location: location.into(),
            message: message.into(),
        }
    }

    /// Shorthand for an [`AnatomyError::Io`] error.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        AnatomyError::Io {
            path: path.into(),
            os_error: source,
        }
    }
}

/// Result alias for this crate.
pub type Result<T, E = AnatomyError> = std::result::Result<T, E>;

//! One error type for the crate: every variant says what was wrong and where.
//!
//! A failure *inside* an episode (the simulator failing on a step) is not an error: it
//! truncates the episode and is flagged in [`crate::StepInfo`]. These errors are for
//! misuse (bad parameters, bad actions, stepping a finished episode) and for files.

use std::path::PathBuf;

/// Errors from building or driving an environment, or reading and writing its files.
#[derive(Debug, thiserror::Error)]
pub enum EnvError {
    /// A parameter is out of range or inconsistent.
    #[error("bad parameter {name}: {message}")]
    Param {
        /// The parameter's name (as in the config file).
        name: &'static str,
        /// What is wrong with it.
        message: String,
    },
    /// An action had the wrong length or a non-finite element.
    #[error("bad action: {0}")]
    Action(String),
    /// `step` was called before the first `reset`.
    #[error("step called before reset")]
    NotReset,
    /// `step` was called after the episode had terminated or been truncated.
    #[error("step called after the episode ended (terminated or truncated); call reset")]
    EpisodeOver,
    /// The reward kind needs a learned reward model (R2, R3, R5, R6) and none was given.
    #[error(
        "reward {0} needs a learned reward model: set irl_models = {{right = \"…\", left = \"…\"}} \
         in the env config (models from `endonav irl train`)"
    )]
    MissingRewardModel(&'static str),
    /// The simulator could not start an episode.
    #[error("simulator failed to reset for case '{case}': {message}")]
    SimReset {
        /// The case being set up.
        case: String,
        /// What the simulator said.
        message: String,
    },
    /// A case cannot host the task (no insertion, no targets on a configured side, ...).
    #[error("case '{case}': {message}")]
    Case {
        /// The case's name.
        case: String,
        /// What is missing.
        message: String,
    },
    /// An anatomy operation failed (loading a case, ...).
    #[error(transparent)]
    Anatomy(#[from] anatomy::AnatomyError),
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        #[source]
        source: std::io::Error,
    },
    /// A file was read but its content is wrong; `location` names the line or field.
    #[error("{path}: {location}: {message}")]
    Format {
        /// The file.
        path: PathBuf,
        /// Where in the file (e.g. "line 12").
        location: String,
        /// What is wrong.
        message: String,
    },
}

impl EnvError {
    /// Shorthand for an [`EnvError::Param`] error.
    pub fn param(name: &'static str, message: impl Into<String>) -> Self {
        EnvError::Param {
            name,
            message: message.into(),
        }
    }

    /// Shorthand for an [`EnvError::Io`] error.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        EnvError::Io {
            path: path.into(),
            source,
        }
    }

    /// Shorthand for an [`EnvError::Format`] error.
    pub fn format(
        path: impl Into<PathBuf>,
        location: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        EnvError::Format {
            path: path.into(),
            location: location.into(),
            message: message.into(),
        }
    }
}

/// Result alias for this crate.
pub type Result<T, E = EnvError> = std::result::Result<T, E>;

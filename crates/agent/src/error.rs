//! The agent crate's error type: every failure names the file or quantity and the problem.

use std::path::PathBuf;

/// Errors from configuration, checkpoints, the environment and tensor shapes.
#[derive(Debug, thiserror::Error)]
pub enum AgentError {
    /// A configuration file could not be parsed or holds an invalid value.
    #[error("config {path}: {problem}")]
    Config {
        /// The file (or `<string>` for in-memory text).
        path: PathBuf,
        /// What is wrong, with the field name.
        problem: String,
    },
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// A checkpoint is missing a part, is corrupt or does not match the configuration.
    #[error("checkpoint: {0}")]
    Checkpoint(String),
    /// Data of the wrong size (observation, action, episode).
    #[error("shape: {0}")]
    Shape(String),
    /// The environment failed in `reset` or `step`.
    #[error("environment: {0}")]
    Env(#[source] crate::task::EnvError),
    /// Training was stopped by the caller (Ctrl-C); a checkpoint was written.
    #[error("interrupted")]
    Interrupted,
}

impl AgentError {
    /// Wraps an I/O error with the path it concerns.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }
}

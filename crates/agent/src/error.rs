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
    /// A run's cases or settings changed since it was made (its `provenance.toml`); the
    /// front end's override flag runs it anyway.
    #[error("{run} ran on other cases or settings than it would now:\n  - {}", changes.join("\n  - "))]
    ProvenanceChanged {
        /// The run folder (or checkpoint in it).
        run: PathBuf,
        /// Each change, naming the case or settings and the old and new hash.
        changes: Vec<String>,
    },
    /// A worker thread (rollout or evaluation) panicked: a bug, not bad input.
    #[error("the {thread} thread panicked: {message}")]
    WorkerPanicked {
        /// Which thread.
        thread: &'static str,
        /// The panic's message, when it carried one.
        message: String,
    },
}

impl AgentError {
    /// The error of a joined thread that panicked with `payload`.
    pub(crate) fn panicked(thread: &'static str, payload: Box<dyn std::any::Any + Send>) -> Self {
        let message = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "(no message)".into());
        Self::WorkerPanicked { thread, message }
    }

    /// Wraps an I/O error with the path it concerns.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }
}

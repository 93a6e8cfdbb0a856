//! The viewer's error type: what went wrong, and where (file, field, address).

use std::path::{Path, PathBuf};

/// Errors of the viewer library. Errors caused by one client's messages never end the
/// server: the session answers them with an error frame and goes on.
#[derive(Debug, thiserror::Error)]
pub enum ViewerError {
    /// A setting of the server is invalid.
    #[error("{name}: {message}")]
    Config {
        /// Which setting.
        name: &'static str,
        /// What is wrong with it.
        message: String,
    },
    /// Binding or serving the socket failed.
    #[error("cannot listen on {addr}: {message}")]
    Listen {
        /// The address.
        addr: String,
        /// The operating system's message.
        message: String,
    },
    /// A file or folder could not be read or written.
    #[error("{}: {message}", path.display())]
    Io {
        /// The path.
        path: PathBuf,
        /// What failed.
        message: String,
    },
    /// A client named a path outside the folders the server was given, or a bad path.
    #[error("path '{path}': {message}")]
    Path {
        /// The path as the client gave it.
        path: String,
        /// Why it is refused.
        message: String,
    },
    /// A client request is well-formed but cannot be honoured (unknown controller, case
    /// index out of range, …).
    #[error("{0}")]
    Request(String),
    /// The navigation task refused something (bad case, failed reset, …).
    #[error(transparent)]
    Env(#[from] env::EnvError),
    /// A checkpoint could not be loaded.
    #[error("checkpoint: {0}")]
    Agent(#[from] agent::AgentError),
    /// Drawing the lumen failed.
    #[error("picture: {0}")]
    Picture(#[from] anatomy::AnatomyError),
}

impl ViewerError {
    pub(crate) fn io(path: &Path, e: impl std::fmt::Display) -> Self {
        ViewerError::Io {
            path: path.to_path_buf(),
            message: e.to_string(),
        }
    }

    pub(crate) fn request(message: impl Into<String>) -> Self {
        ViewerError::Request(message.into())
    }
}

/// The viewer's result type.
pub type Result<T, E = ViewerError> = std::result::Result<T, E>;

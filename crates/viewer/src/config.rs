//! `ViewerConfig`: what the server offers and where it may read and write.
//!
//! Why a struct checked once: the security rules (loopback unless told otherwise, two
//! folders and nothing else on disk, message limits) are decided here, before a socket is
//! opened, so no request handler has to re-decide them.

use std::net::{IpAddr, Ipv4Addr};
use std::path::PathBuf;

use env::EnvParams;

use crate::error::{Result, ViewerError};

/// The default port of `endonav serve`.
pub const DEFAULT_PORT: u16 = 8017;

/// Per-connection limits on client messages.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Largest client message the server parses, bytes; a larger one gets an error frame.
    /// Default: 16 KiB (the largest legitimate message is a replay request with a path).
    pub max_message_bytes: usize,
    /// Largest WebSocket message the transport accepts at all, bytes; a larger one closes
    /// that connection (status 1009). Default: 1 MiB.
    pub max_transport_bytes: usize,
    /// Sustained client messages per second (token bucket refill). Default: 50.
    pub messages_per_s: f64,
    /// Burst of client messages allowed above the sustained rate. Default: 100.
    pub burst: f64,
    /// Simultaneous WebSocket clients; more are refused with an error frame. Default: 8.
    pub max_clients: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_message_bytes: 16 * 1024,
            max_transport_bytes: 1024 * 1024,
            messages_per_s: 50.0,
            burst: 100.0,
            max_clients: 8,
        }
    }
}

/// Everything `endonav serve` is started with.
#[derive(Clone, Debug)]
pub struct ViewerConfig {
    /// Address to listen on. Default: 127.0.0.1 (this machine only).
    pub bind: IpAddr,
    /// Port; 0 picks a free one. Default: [`DEFAULT_PORT`].
    pub port: u16,
    /// Permit an address other than loopback (the page then serves anyone who can reach
    /// the port). Default: false.
    pub allow_remote: bool,
    /// The task every episode runs (speeds, control rate, step limit, reward, physics, …).
    /// Its `cases` are replaced by [`ViewerConfig::cases`].
    pub task: EnvParams,
    /// The cases the page offers, in picker order: built-in names or case files.
    pub cases: Vec<String>,
    /// The case selected when the page opens (index into `cases`).
    pub initial_case: usize,
    /// The folder the server reads runs (checkpoints), episode files (`eval
    /// --episodes-out`) and demonstration sets from. Nothing outside it (and outside
    /// `record_dir`) is read on a client's request.
    pub runs_dir: PathBuf,
    /// The folder keyboard demonstrations are written into (one new set per page session).
    pub record_dir: PathBuf,
    /// Client message limits.
    pub limits: Limits,
}

impl ViewerConfig {
    /// A loopback server on the default port over the built-in cases, reading `runs_dir`
    /// and recording into `runs_dir/keyboard-demos`.
    pub fn new(task: EnvParams, runs_dir: impl Into<PathBuf>) -> Self {
        let runs_dir = runs_dir.into();
        ViewerConfig {
            bind: IpAddr::V4(Ipv4Addr::LOCALHOST),
            port: DEFAULT_PORT,
            allow_remote: false,
            task,
            cases: anatomy::BUILTIN_NAMES
                .iter()
                .map(|s| s.to_string())
                .collect(),
            initial_case: 0,
            record_dir: runs_dir.join("keyboard-demos"),
            runs_dir,
            limits: Limits::default(),
        }
    }

    /// True when the server would listen beyond this machine.
    pub fn is_remote(&self) -> bool {
        !self.bind.is_loopback()
    }

    /// Check the settings: a non-loopback address needs `allow_remote`, the cases and
    /// limits must make sense, and the task must validate.
    pub fn validate(&self) -> Result<()> {
        if self.is_remote() && !self.allow_remote {
            return Err(ViewerError::Config {
                name: "bind",
                message: format!(
                    "{} is not a loopback address: anyone who can reach it could drive the \
                     simulator and write demonstrations; pass the explicit flag \
                     (`--allow-remote`) to serve beyond this machine",
                    self.bind
                ),
            });
        }
        if self.cases.is_empty() {
            return Err(ViewerError::Config {
                name: "cases",
                message: "needs at least one case".into(),
            });
        }
        if self.initial_case >= self.cases.len() {
            return Err(ViewerError::Config {
                name: "initial_case",
                message: format!(
                    "{} is beyond the {} cases",
                    self.initial_case,
                    self.cases.len()
                ),
            });
        }
        let l = &self.limits;
        if l.max_message_bytes == 0
            || l.max_transport_bytes < l.max_message_bytes
            || !(l.messages_per_s.is_finite() && l.messages_per_s > 0.0)
            || !(l.burst.is_finite() && l.burst >= 1.0)
            || l.max_clients == 0
        {
            return Err(ViewerError::Config {
                name: "limits",
                message: format!("inconsistent message limits {l:?}"),
            });
        }
        let mut task = self.task.clone();
        task.cases = self.cases.clone();
        task.validate()?;
        Ok(())
    }

    /// The task the sessions run: [`ViewerConfig::task`] over the offered cases.
    pub fn session_task(&self) -> EnvParams {
        EnvParams {
            cases: self.cases.clone(),
            ..self.task.clone()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn remote_addresses_need_the_explicit_flag() {
        let mut c = ViewerConfig::new(EnvParams::default(), "runs");
        c.validate().unwrap();
        assert!(!c.is_remote());
        c.bind = "0.0.0.0".parse().unwrap();
        let e = c.validate().unwrap_err().to_string();
        assert!(e.contains("--allow-remote"), "{e}");
        c.allow_remote = true;
        c.validate().unwrap();
        c.bind = "::1".parse().unwrap();
        c.allow_remote = false;
        c.validate().unwrap();
    }

    #[test]
    fn bad_cases_and_limits_are_refused() {
        let mut c = ViewerConfig::new(EnvParams::default(), "runs");
        c.initial_case = c.cases.len();
        assert!(c.validate().is_err());
        let mut c = ViewerConfig::new(EnvParams::default(), "runs");
        c.limits.messages_per_s = 0.0;
        assert!(c.validate().is_err());
        let mut c = ViewerConfig::new(EnvParams::default(), "runs");
        c.cases.clear();
        assert!(c.validate().is_err());
    }
}

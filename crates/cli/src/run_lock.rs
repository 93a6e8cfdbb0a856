//! One writer per run folder: `endonav train` and `endonav experiment run` hold an exclusive
//! lock on `<run folder>.lock` (a sibling, so it outlives the folder's staging and removal)
//! for as long as they write the run.
//!
//! Why: a run retried elsewhere (a Ray trial after its worker was lost, a second terminal on
//! the same folder) must never interleave its writes with an earlier writer that is still
//! alive. The lock is the operating system's advisory file lock (`flock` on Unix,
//! `LockFileEx` on Windows), which the kernel releases when its holder exits in any way, a
//! SIGKILL included; so a stale lock cannot outlive its process. On NFS, Linux clients map it
//! to a POSIX lock that the server releases when the client's lease expires. The file's text
//! names the holder (pid, host, start time) for the refusal message.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

/// Held for as long as a run folder is written; dropping it releases the lock.
#[derive(Debug)]
pub struct RunLock {
    _file: File,
}

/// Exit status of a command refused because another live process holds the run's lock
/// (`EX_TEMPFAIL`: try again once that process is gone; `python -m endonav.ray` waits on it).
pub const LOCKED_EXIT: u8 = 75;

/// Marker in the refusal message (tests and `endonav.ray` look for it).
pub const LOCKED_MESSAGE: &str = "is being written by another process";

/// The lock file of a run folder: `runs/x/` → `runs/x.lock`.
pub fn lock_path(run_dir: &Path) -> PathBuf {
    let dir: PathBuf = run_dir.components().collect();
    let mut name = dir.as_os_str().to_owned();
    name.push(".lock");
    PathBuf::from(name)
}

/// A refusal because of a live lock, so `main` can exit with [`LOCKED_EXIT`].
#[derive(Debug)]
pub struct Locked(pub String);

impl std::fmt::Display for Locked {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Locked {}

impl RunLock {
    /// Takes the lock of `run_dir` (the folder need not exist yet) or refuses with the
    /// holder's identity if a live process holds it.
    pub fn acquire(run_dir: &Path) -> Result<RunLock> {
        let path = lock_path(run_dir);
        if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(parent)
                .with_context(|| format!("creating {}", parent.display()))?;
        }
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .with_context(|| format!("opening the lock file {}", path.display()))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                let mut holder = String::new();
                let _ = file.read_to_string(&mut holder);
                let holder = holder.trim();
                let holder = if holder.is_empty() {
                    "an unknown process".to_owned()
                } else {
                    holder.to_owned()
                };
                return Err(Locked(format!(
                    "{} {LOCKED_MESSAGE} ({holder}; lock file {}): wait for it to finish or stop it, then retry",
                    run_dir.display(),
                    path.display()
                ))
                .into());
            }
            Err(TryLockError::Error(e)) => {
                bail!("locking {}: {e}", path.display())
            }
        }
        let stamp = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs())
            .unwrap_or(0);
        let owner = format!(
            "pid {} on host {} since unix time {stamp} s\n",
            std::process::id(),
            host_name()
        );
        let write = (|| -> std::io::Result<()> {
            file.set_len(0)?;
            file.seek(SeekFrom::Start(0))?;
            file.write_all(owner.as_bytes())?;
            file.flush()
        })();
        write.with_context(|| format!("writing {}", path.display()))?;
        Ok(RunLock { _file: file })
    }
}

/// This machine's name, for the holder line (best effort, no dependency).
fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .or_else(|| std::env::var("COMPUTERNAME").ok())
        .map(|s| s.trim().to_owned())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "unknown".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_writer_is_refused_until_the_first_releases() {
        let dir = std::env::temp_dir().join(format!("endonav-lock-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let run = dir.join("runs").join("r1-seed0");
        let first = RunLock::acquire(&run).unwrap();
        assert!(dir.join("runs").join("r1-seed0.lock").exists());
        let err = RunLock::acquire(&run).unwrap_err();
        assert!(err.downcast_ref::<Locked>().is_some(), "{err:#}");
        let msg = err.to_string();
        assert!(msg.contains(LOCKED_MESSAGE), "{msg}");
        assert!(
            msg.contains(&format!("pid {}", std::process::id())),
            "{msg}"
        );
        drop(first);
        let again = RunLock::acquire(&run).unwrap();
        drop(again);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_lock_is_a_sibling_whatever_the_trailing_separator() {
        assert_eq!(
            lock_path(Path::new("runs/x/")),
            PathBuf::from("runs/x.lock")
        );
        assert_eq!(lock_path(Path::new("runs/x")), PathBuf::from("runs/x.lock"));
    }
}

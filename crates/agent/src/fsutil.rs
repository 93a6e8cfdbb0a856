//! Crash-safe file writes for run folders: a file is either its old or its new content, never
//! a mix, whatever moment the process is killed at.
//!
//! How: the bytes go to `<file>.tmp` in the same folder, are flushed to disk (`fsync`), and the
//! temporary file is renamed over the target (atomic within one file system); the folder is
//! then synced so the rename itself survives a power cut. `metrics.csv`/`progress.csv` are
//! appended line by line instead (a killed append leaves at most one partial last line, which
//! `--resume` drops; see `logbook::truncate_rows`).

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::AgentError;

/// The temporary sibling a crash-safe write goes through (`<file>.tmp`).
pub(crate) fn tmp_path(path: &Path) -> PathBuf {
    PathBuf::from(format!("{}.tmp", path.display()))
}

/// Writes `bytes` to `path` crash-safely (see the module doc).
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), AgentError> {
    let tmp = tmp_path(path);
    let write = || -> std::io::Result<()> {
        let mut f = fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()
    };
    write().map_err(|e| AgentError::io(&tmp, e))?;
    commit(&tmp, path)
}

/// Renames a fully written and synced `tmp` over `path`, then syncs the folder.
pub(crate) fn commit(tmp: &Path, path: &Path) -> Result<(), AgentError> {
    fs::rename(tmp, path).map_err(|e| AgentError::io(path, e))?;
    sync_dir(path.parent().unwrap_or(Path::new(".")));
    Ok(())
}

/// Best effort: a folder's entries to disk (not supported on every platform or file system;
/// the rename is atomic for readers either way).
pub(crate) fn sync_dir(dir: &Path) {
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    if let Ok(d) = fs::File::open(dir) {
        let _ = d.sync_all();
    }
}

//! The two folders the server may touch, and what it finds in them.
//!
//! Why a jail: a client names files by paths *relative to a root* (`runs` or `record`);
//! [`resolve`] refuses absolute paths, `..`, and anything whose real location (after
//! following symbolic links) lies outside that root, so no message can make the server read
//! or write elsewhere. [`scan`] lists what the page can open: checkpoints (a folder with
//! `checkpoint.bin` inside a run that has `env.toml`), demonstration sets (a folder with
//! `manifest.json` of the demonstration format) and episode files (`eval --episodes-out`).

use std::fs;
use std::io::{BufRead, BufReader};
use std::path::{Component, Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{Result, ViewerError};

/// Which of the two folders a client path is relative to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Root {
    /// `--runs`: runs, episode files, demonstration sets (read only).
    Runs,
    /// Where keyboard demonstrations are recorded (read and written).
    Record,
}

/// Longest client path accepted, bytes.
pub const MAX_PATH_BYTES: usize = 512;

/// How deep [`scan`] looks below a root, and how many entries it visits at most.
const SCAN_DEPTH: usize = 4;
const SCAN_ENTRIES: usize = 5000;

/// The real path of `rel` inside `root`, which must exist. Refused: empty, absolute or
/// over-long paths, `..` or `.` components, and anything that resolves outside `root`.
pub fn resolve(root: &Path, rel: &str) -> Result<PathBuf> {
    let refuse = |m: &str| ViewerError::Path {
        path: rel.chars().take(80).collect(),
        message: m.into(),
    };
    if rel.is_empty() {
        return Err(refuse("empty"));
    }
    if rel.len() > MAX_PATH_BYTES {
        return Err(refuse("too long"));
    }
    if rel.contains('\0') {
        return Err(refuse("contains a NUL byte"));
    }
    let p = Path::new(rel);
    // `Path::components` drops inner `.` and empty segments (`a/./b`, `a//b`), so the
    // segments are checked as written too: one spelling per file.
    let plain_segments = rel
        .split(['/', '\\'])
        .all(|s| !s.is_empty() && s != "." && s != "..");
    if !plain_segments || !p.components().all(|c| matches!(c, Component::Normal(_))) {
        return Err(refuse(
            "must be relative to the folder, without `..` or `.` components",
        ));
    }
    let root = fs::canonicalize(root).map_err(|e| ViewerError::io(root, e))?;
    let full = fs::canonicalize(root.join(p)).map_err(|_| refuse("does not exist"))?;
    if !full.starts_with(&root) {
        return Err(refuse("lies outside the server's folders"));
    }
    Ok(full)
}

/// What [`scan`] found.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Listing {
    /// Checkpoint folders whose policy can be watched.
    pub checkpoints: Vec<Entry>,
    /// Demonstration sets.
    pub demonstrations: Vec<Entry>,
    /// Episode files of `endonav eval --episodes-out`.
    pub episode_files: Vec<Entry>,
}

/// One thing a client can open.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Entry {
    /// The folder it is in.
    pub root: Root,
    /// Its path relative to that folder (`/`-separated).
    pub path: String,
    /// Number of episodes (demonstrations, episode files), or 0.
    pub episodes: usize,
}

/// One line of an `eval --episodes-out` file, as far as the viewer needs it.
#[derive(Clone, Debug, Deserialize)]
pub struct EpisodeLine {
    /// Who ran it: `expert`, `random`, `push`, or `sac` (a checkpoint's policy).
    pub controller: String,
    /// The case's name.
    pub case: String,
    /// Where the case came from (built-in name or file path).
    #[serde(default)]
    pub source: String,
    /// The episode's number within its case.
    pub episode: usize,
    /// The episode's seed (the controller's randomness derives from it).
    pub seed: u64,
    /// The episode (case index of the evaluation, side, target, rotations, scaling).
    pub spec: env::EpisodeSpec,
    /// Its metrics as recorded.
    pub metrics: serde_json::Value,
}

/// Read line `k` (0-based, blank lines skipped) of an episode file, and how many it holds.
pub fn read_episode_line(path: &Path, k: usize) -> Result<(EpisodeLine, usize)> {
    let f = fs::File::open(path).map_err(|e| ViewerError::io(path, e))?;
    let mut found = None;
    let mut n = 0;
    for (i, line) in BufReader::new(f).lines().enumerate() {
        let line = line.map_err(|e| ViewerError::io(path, e))?;
        if line.trim().is_empty() {
            continue;
        }
        if n == k {
            let ep: EpisodeLine = serde_json::from_str(&line).map_err(|e| ViewerError::Io {
                path: path.to_path_buf(),
                message: format!("line {}: not an `eval --episodes-out` line: {e}", i + 1),
            })?;
            found = Some(ep);
        }
        n += 1;
    }
    let ep = found.ok_or_else(|| {
        ViewerError::request(format!(
            "{} holds {n} episodes; episode {k} does not exist",
            path.display()
        ))
    })?;
    Ok((ep, n))
}

/// List what the page can open under `root` (the folder `root_path`). A missing folder
/// lists nothing.
pub fn scan(root: Root, root_path: &Path, out: &mut Listing) {
    let Ok(base) = fs::canonicalize(root_path) else {
        return;
    };
    let mut visited = 0;
    walk(root, &base, &base, 0, &mut visited, out);
    for v in [
        &mut out.checkpoints,
        &mut out.demonstrations,
        &mut out.episode_files,
    ] {
        v.sort_by(|a, b| (a.root as u8, &a.path).cmp(&(b.root as u8, &b.path)));
    }
}

fn rel_string(base: &Path, p: &Path) -> Option<String> {
    let rel = p.strip_prefix(base).ok()?;
    let parts: Vec<&str> = rel
        .components()
        .map(|c| c.as_os_str().to_str())
        .collect::<Option<_>>()?;
    if parts.is_empty() {
        Some(".".into())
    } else {
        Some(parts.join("/"))
    }
}

fn walk(root: Root, base: &Path, dir: &Path, depth: usize, visited: &mut usize, out: &mut Listing) {
    let Ok(rd) = fs::read_dir(dir) else { return };
    let mut entries: Vec<PathBuf> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
    entries.sort();
    let manifest = dir.join(env::MANIFEST_FILE);
    if manifest.is_file() {
        if let Some(n) = demo_set_episodes(&manifest) {
            if let Some(path) = rel_string(base, dir) {
                out.demonstrations.push(Entry {
                    root,
                    path,
                    episodes: n,
                });
            }
            return; // a demonstration set's episode files are not listed on their own
        }
    }
    if dir.join("checkpoint.bin").is_file() && agent::run_file(dir, "env.toml").is_some() {
        if let Some(path) = rel_string(base, dir) {
            out.checkpoints.push(Entry {
                root,
                path,
                episodes: 0,
            });
        }
    }
    for p in entries {
        *visited += 1;
        if *visited > SCAN_ENTRIES {
            return;
        }
        // Never follow links out of the folder.
        let Ok(real) = fs::canonicalize(&p) else {
            continue;
        };
        if !real.starts_with(base) {
            continue;
        }
        if real.is_dir() {
            if depth < SCAN_DEPTH {
                walk(root, base, &real, depth + 1, visited, out);
            }
        } else if real.extension().is_some_and(|e| e == "jsonl") {
            if let Some(n) = episode_file_lines(&real) {
                if let Some(path) = rel_string(base, &real) {
                    out.episode_files.push(Entry {
                        root,
                        path,
                        episodes: n,
                    });
                }
            }
        }
    }
}

fn demo_set_episodes(manifest: &Path) -> Option<usize> {
    #[derive(Deserialize)]
    struct Head {
        format: String,
        episodes: Vec<serde_json::Value>,
    }
    let text = fs::read_to_string(manifest).ok()?;
    let h: Head = serde_json::from_str(&text).ok()?;
    (h.format == env::DEMO_FORMAT).then_some(h.episodes.len())
}

/// The number of episodes of an `eval --episodes-out` file, if `path` is one (its first
/// line parses as one).
fn episode_file_lines(path: &Path) -> Option<usize> {
    let f = fs::File::open(path).ok()?;
    let mut lines = BufReader::new(f).lines();
    let first = lines.next()?.ok()?;
    serde_json::from_str::<EpisodeLine>(&first).ok()?;
    Some(
        1 + lines
            .filter(|l| l.as_ref().is_ok_and(|l| !l.trim().is_empty()))
            .count(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("endonav-viewer-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn paths_outside_the_root_are_refused() {
        let root = tmp("jail");
        let outside = tmp("jail-outside");
        fs::create_dir_all(root.join("a/b")).unwrap();
        fs::write(root.join("a/b/x.jsonl"), "{}").unwrap();
        fs::write(outside.join("secret.txt"), "no").unwrap();
        assert!(resolve(&root, "a/b/x.jsonl").is_ok());
        for bad in [
            "",
            "/etc/passwd",
            "../jail-outside/secret.txt",
            "a/../../x",
            "./a",
            "a/./b",
            "a//b/x.jsonl",
            "a/b/",
            "missing",
        ] {
            assert!(resolve(&root, bad).is_err(), "{bad:?} was accepted");
        }
        #[cfg(unix)]
        {
            std::os::unix::fs::symlink(&outside, root.join("link")).unwrap();
            let e = resolve(&root, "link/secret.txt").unwrap_err().to_string();
            assert!(e.contains("outside"), "{e}");
        }
        assert!(resolve(&root, &"a/".repeat(300)).is_err());
        let _ = fs::remove_dir_all(&root);
        let _ = fs::remove_dir_all(&outside);
    }

    #[test]
    fn scan_finds_sets_and_episode_files_only() {
        let root = tmp("scan");
        let spec = serde_json::json!({"case_index":0,"side":"right","target_index":1,
            "catheter_rotation_rad":0.5,"guidewire_rotation_rad":1.0,"height_scale":1.0,"width_scale":1.0});
        let line = serde_json::json!({"controller":"expert","case":"vasc01","case_key":"vasc01",
            "source":"vasc01","episode":0,"seed":7,"spec":spec,"metrics":{}});
        fs::create_dir_all(root.join("eval")).unwrap();
        fs::write(root.join("eval/eps.jsonl"), format!("{line}\n{line}\n\n")).unwrap();
        fs::write(root.join("eval/other.jsonl"), "{\"x\": 1}\n").unwrap();
        env::DemoWriter::create(root.join("demos/set1"), &env::EnvParams::default()).unwrap();
        let mut l = Listing::default();
        scan(Root::Runs, &root, &mut l);
        assert_eq!(l.episode_files.len(), 1, "{l:?}");
        assert_eq!(l.episode_files[0].path, "eval/eps.jsonl");
        assert_eq!(l.episode_files[0].episodes, 2);
        assert_eq!(l.demonstrations.len(), 1);
        assert_eq!(l.demonstrations[0].path, "demos/set1");
        assert!(l.checkpoints.is_empty());
        let (ep, n) = read_episode_line(&root.join("eval/eps.jsonl"), 1).unwrap();
        assert_eq!((ep.seed, n), (7, 2));
        assert!(read_episode_line(&root.join("eval/eps.jsonl"), 2).is_err());
        let _ = fs::remove_dir_all(&root);
    }
}

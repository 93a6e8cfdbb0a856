//! Demonstrations on disk: a directory with `manifest.json` and one JSON-lines file per
//! episode (format in `docs/demonstrations.md`).
//!
//! Why this format: the IRL stage and Python tools read it without this crate; JSON lines
//! stream (a tele-operator's episode can be appended step by step) and stay readable with
//! `head`; the manifest holds the resolved task parameters so a reader knows exactly which
//! task produced the data. Floats are written in shortest round-trip form and read back bit
//! for bit.

use std::fs;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};

use anatomy::Side;
use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::episode::EpisodeSpec;
use crate::error::{EnvError, Result};
use crate::metrics::EpisodeMetrics;
use crate::params::EnvParams;
use crate::reward::RewardTerms;

/// The `format` string in every manifest.
pub const DEMO_FORMAT: &str = "endonav-demonstrations";
/// The format version written. Readers accept versions 1 and 2 (version 2 added each
/// episode's `spec` and each step's `wrong_branch`; a version-1 file reads with them `None`).
pub const DEMO_FORMAT_VERSION: u32 = 2;
/// The oldest format version readers accept.
pub const DEMO_FORMAT_MIN_VERSION: u32 = 1;
/// The manifest's file name.
pub const MANIFEST_FILE: &str = "manifest.json";

/// One line of an episode file: the state after step `t` (t = 0 is the state at reset).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DemoStep {
    /// Step index: 0 at reset, then 1, 2, …
    pub t: usize,
    /// The normalised action that led to this state (`null` at t = 0).
    pub action: Option<[f64; 4]>,
    /// The observation the agent sees in this state (30 values, see the crate docs).
    pub obs: Vec<f32>,
    /// Catheter tracking points, mm, world frame (tip first).
    pub catheter_mm: [DVec3; 3],
    /// Guidewire tracking points, mm, world frame (tip first).
    pub guidewire_mm: [DVec3; 3],
    /// Catheter tracking points in the image plane, mm.
    pub catheter_2d_mm: [[f64; 2]; 3],
    /// Guidewire tracking points in the image plane, mm.
    pub guidewire_2d_mm: [[f64; 2]; 3],
    /// The target, mm, world frame.
    pub target_mm: DVec3,
    /// The target in the image plane, mm.
    pub target_2d_mm: [f64; 2],
    /// Guidewire tip force reading, N (end of step, or max over the step per `force_sample`).
    pub tip_force_n: f64,
    /// Largest guidewire tip force over the step's substeps, N.
    pub tip_force_max_n: f64,
    /// The step's largest unbalanced nodal force, N (`StepInfo::residual_n`; absent in
    /// older files). Above [`crate::UNCONVERGED_RESIDUAL_N`] the force readings are not
    /// device forces.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub residual_n: Option<f64>,
    /// Shortest centerline distance from the guidewire tip to the target, mm.
    pub path_length_mm: f64,
    /// The guidewire tip is in a branch off the route to the target (`StepInfo::wrong_branch`;
    /// version 2, `None` in version-1 files).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wrong_branch: Option<bool>,
    /// The step's reward and its parts (`null` at t = 0).
    pub reward: Option<RewardTerms>,
    /// The target was reached on this step.
    pub terminated: bool,
    /// The episode was cut off on this step.
    pub truncated: bool,
}

/// One episode's entry in the manifest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DemoEpisodeMeta {
    /// The episode file, relative to the manifest.
    pub file: String,
    /// The case's name.
    pub case: String,
    /// Side of start and target.
    pub side: Side,
    /// Target index among the side's ten.
    pub target_index: usize,
    /// The seed given to reset, if any.
    pub seed: Option<u64>,
    /// The whole episode definition (case index, side, target, initial rotations, scaling),
    /// so the episode can be started again exactly (version 2, `None` in version-1 files).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spec: Option<EpisodeSpec>,
    /// Who produced it ("expert", "keyboard", …).
    pub controller: String,
    /// Number of steps (lines − 1).
    pub steps: usize,
    /// The target was reached.
    pub success: bool,
    /// The episode's metrics.
    pub metrics: EpisodeMetrics,
}

/// The manifest: what task produced the demonstrations and which episodes there are.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DemoManifest {
    /// Always [`DEMO_FORMAT`].
    pub format: String,
    /// [`DEMO_FORMAT_VERSION`].
    pub version: u32,
    /// The task's resolved parameters.
    pub env: EnvParams,
    /// The episodes, in recording order.
    pub episodes: Vec<DemoEpisodeMeta>,
}

/// One episode read back.
#[derive(Clone, Debug, PartialEq)]
pub struct DemoEpisode {
    /// Its manifest entry.
    pub meta: DemoEpisodeMeta,
    /// Its steps (t = 0 first).
    pub steps: Vec<DemoStep>,
}

/// A demonstration set read back.
#[derive(Clone, Debug, PartialEq)]
pub struct Demonstrations {
    /// The manifest.
    pub manifest: DemoManifest,
    /// The episodes.
    pub episodes: Vec<DemoEpisode>,
}

fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = path.with_extension("tmp");
    let mut f = fs::File::create(&tmp).map_err(|e| EnvError::io(&tmp, e))?;
    f.write_all(bytes).map_err(|e| EnvError::io(&tmp, e))?;
    f.sync_all().map_err(|e| EnvError::io(&tmp, e))?;
    fs::rename(&tmp, path).map_err(|e| EnvError::io(path, e))
}

/// Writes a demonstration directory, one whole episode at a time. The manifest is rewritten
/// (atomically) after every episode, so an interrupted recording leaves a readable set.
#[derive(Debug)]
pub struct DemoWriter {
    dir: PathBuf,
    manifest: DemoManifest,
}

impl DemoWriter {
    /// Create `dir` (and parents) for a new set; refuses a directory that already holds a
    /// manifest.
    pub fn create(dir: impl AsRef<Path>, env: &EnvParams) -> Result<Self> {
        let dir = dir.as_ref().to_path_buf();
        fs::create_dir_all(&dir).map_err(|e| EnvError::io(&dir, e))?;
        let m = dir.join(MANIFEST_FILE);
        if m.exists() {
            return Err(EnvError::format(
                &m,
                "file",
                "already exists: write demonstrations to a new directory",
            ));
        }
        let w = DemoWriter {
            dir,
            manifest: DemoManifest {
                format: DEMO_FORMAT.into(),
                version: DEMO_FORMAT_VERSION,
                env: env.clone(),
                episodes: Vec::new(),
            },
        };
        w.write_manifest()?;
        Ok(w)
    }

    fn write_manifest(&self) -> Result<()> {
        let text = serde_json::to_string_pretty(&self.manifest).expect("manifest serialises");
        write_atomic(&self.dir.join(MANIFEST_FILE), text.as_bytes())
    }

    /// Write one episode (its `file` field is assigned here) and update the manifest.
    pub fn write_episode(&mut self, mut meta: DemoEpisodeMeta, steps: &[DemoStep]) -> Result<()> {
        if steps.first().map(|s| s.t) != Some(0) {
            return Err(EnvError::param(
                "steps",
                "an episode starts with its reset state (t = 0)",
            ));
        }
        meta.file = format!("episode_{:04}.jsonl", self.manifest.episodes.len());
        meta.steps = steps.len() - 1;
        let mut text = String::new();
        for s in steps {
            text.push_str(&serde_json::to_string(s).expect("a step serialises"));
            text.push('\n');
        }
        write_atomic(&self.dir.join(&meta.file), text.as_bytes())?;
        self.manifest.episodes.push(meta);
        self.write_manifest()
    }

    /// The manifest so far.
    pub fn manifest(&self) -> &DemoManifest {
        &self.manifest
    }
}

/// Read a demonstration directory, checking the format, the version, and that every step
/// line parses and the step indices run 0, 1, 2, …
pub fn read_demonstrations(dir: impl AsRef<Path>) -> Result<Demonstrations> {
    let dir = dir.as_ref();
    let mpath = dir.join(MANIFEST_FILE);
    let text = fs::read_to_string(&mpath).map_err(|e| EnvError::io(&mpath, e))?;
    let manifest: DemoManifest = serde_json::from_str(&text).map_err(|e| {
        EnvError::format(
            &mpath,
            format!("line {}, column {}", e.line(), e.column()),
            e.to_string(),
        )
    })?;
    if manifest.format != DEMO_FORMAT
        || !(DEMO_FORMAT_MIN_VERSION..=DEMO_FORMAT_VERSION).contains(&manifest.version)
    {
        return Err(EnvError::format(
            &mpath,
            "format/version",
            format!(
                "expected {DEMO_FORMAT} version {DEMO_FORMAT_MIN_VERSION}–{DEMO_FORMAT_VERSION}, \
                 found {} version {}",
                manifest.format, manifest.version
            ),
        ));
    }
    let mut episodes = Vec::with_capacity(manifest.episodes.len());
    for (k, meta) in manifest.episodes.iter().enumerate() {
        // An episode file is a plain name inside the set's folder: a manifest must not make
        // the reader open files elsewhere (`../x`, `/etc/x`) (found by fuzz_readers:
        // demo-manifest). Errors about it name the manifest and the entry.
        let field = format!("episodes[{k}].file");
        let plain = Path::new(&meta.file)
            .file_name()
            .is_some_and(|f| f == meta.file.as_str());
        if !plain {
            return Err(EnvError::format(
                &mpath,
                field,
                format!("'{}' is not a file name in this folder", meta.file),
            ));
        }
        let path = dir.join(&meta.file);
        let f = fs::File::open(&path).map_err(|e| {
            EnvError::format(
                &mpath,
                &field,
                format!("cannot open {}: {e}", path.display()),
            )
        })?;
        let mut steps = Vec::new();
        for (i, line) in BufReader::new(f).lines().enumerate() {
            let line = line.map_err(|e| EnvError::io(&path, e))?;
            if line.trim().is_empty() {
                continue;
            }
            let s: DemoStep = serde_json::from_str(&line)
                .map_err(|e| EnvError::format(&path, format!("line {}", i + 1), e.to_string()))?;
            if s.t != steps.len() {
                return Err(EnvError::format(
                    &path,
                    format!("line {}", i + 1),
                    format!("step index {} where {} was expected", s.t, steps.len()),
                ));
            }
            steps.push(s);
        }
        if steps.len() != meta.steps + 1 {
            return Err(EnvError::format(
                &path,
                "file",
                format!(
                    "{} lines but the manifest says {} steps (+ the reset line)",
                    steps.len(),
                    meta.steps
                ),
            ));
        }
        episodes.push(DemoEpisode {
            meta: meta.clone(),
            steps,
        });
    }
    Ok(Demonstrations { manifest, episodes })
}

/// Tip force statistics of a demonstration set: readings after each step (t ≥ 1) that
/// converged (residual at most [`crate::UNCONVERGED_RESIDUAL_N`], or not recorded).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TipForceStats {
    /// Number of step readings.
    pub samples: usize,
    /// Mean, N.
    pub mean_n: f64,
    /// Median, N.
    pub median_n: f64,
    /// 95th percentile (nearest rank), N.
    pub p95_n: f64,
    /// 99th percentile (nearest rank), N.
    pub p99_n: f64,
    /// Largest, N.
    pub max_n: f64,
    /// Steps left out because they ended unconverged.
    #[serde(default)]
    pub unconverged_steps: usize,
    /// Largest reading of any step, the unconverged ones included, N.
    #[serde(default)]
    pub max_all_n: f64,
}

/// Tip force statistics over all steps of all episodes (`None` without steps).
pub fn tip_force_stats(d: &Demonstrations) -> Option<TipForceStats> {
    let all = || d.episodes.iter().flat_map(|e| e.steps.iter().skip(1));
    let converged = |s: &&DemoStep| {
        s.residual_n
            .is_none_or(|r| r <= crate::UNCONVERGED_RESIDUAL_N)
    };
    let mut f: Vec<f64> = all().filter(converged).map(|s| s.tip_force_n).collect();
    let max_all_n = all().map(|s| s.tip_force_n).fold(0.0, f64::max);
    let unconverged_steps = all().count() - f.len();
    if f.is_empty() {
        return None;
    }
    f.sort_by(f64::total_cmp);
    let rank = |q: f64| f[((q * f.len() as f64).ceil() as usize).clamp(1, f.len()) - 1];
    Some(TipForceStats {
        samples: f.len(),
        mean_n: f.iter().sum::<f64>() / f.len() as f64,
        median_n: rank(0.5),
        p95_n: rank(0.95),
        p99_n: rank(0.99),
        max_n: *f.last().unwrap(),
        unconverged_steps,
        max_all_n,
    })
}

/// The force threshold the paper's way: just above the demonstrations' largest tip force.
/// The paper saw at most 0.80 N and chose 0.85 N, a margin of 1/16 of the maximum; we use the
/// same relative margin: `max × 17/16` (`None` without steps). The maximum is over the
/// converged steps ([`tip_force_stats`]): an unconverged step's reading is not a force the
/// demonstrator applied.
pub fn force_threshold_from_demonstrations(d: &Demonstrations) -> Option<f64> {
    tip_force_stats(d).map(|s| s.max_n * 17.0 / 16.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::EpisodeRecorder;

    fn step(t: usize, f: f64) -> DemoStep {
        let p = |k: f64| DVec3::new(0.1 * k, -1.0 / 3.0, 7.0 + k);
        DemoStep {
            t,
            action: (t > 0).then_some([0.5, -1.0 / 3.0, 1.0, 1e-17]),
            obs: (0..30).map(|i| i as f32 / 7.0).collect(),
            catheter_mm: [p(0.0), p(1.0), p(2.0)],
            guidewire_mm: [p(3.0), p(4.0), p(5.0)],
            catheter_2d_mm: [[0.1, 0.2], [0.3, 0.4], [0.5, 0.6]],
            guidewire_2d_mm: [[1.0 / 3.0, 2.0], [3.0, 4.0], [5.0, 6.0]],
            target_mm: DVec3::new(1.0, 2.0, std::f64::consts::PI),
            target_2d_mm: [1.0, std::f64::consts::PI],
            tip_force_n: f,
            tip_force_max_n: f * 1.5,
            residual_n: Some(1e-4),
            path_length_mm: 100.0 - t as f64 * 5.333_333_333_333_333,
            wrong_branch: Some(t == 2),
            reward: (t > 0).then_some(RewardTerms {
                dense: -0.004_666_666_666_666_667,
                learned: None,
                force_penalty: 0.0,
                total: -0.004_666_666_666_666_667,
            }),
            terminated: false,
            truncated: t == 3,
        }
    }

    fn meta(controller: &str) -> DemoEpisodeMeta {
        DemoEpisodeMeta {
            file: String::new(),
            case: "vasc01".into(),
            side: Side::Left,
            target_index: 3,
            seed: Some(42),
            spec: Some(EpisodeSpec {
                case_index: 0,
                side: Side::Left,
                target_index: 3,
                catheter_rotation_rad: 0.1,
                guidewire_rotation_rad: 1.0 / 3.0,
                height_scale: 1.0,
                width_scale: 1.1,
            }),
            controller: controller.into(),
            steps: 0,
            success: false,
            metrics: EpisodeRecorder::new(7.5, 100.0, DVec3::ZERO).finish(false, None),
        }
    }

    fn tmpdir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("endonav-env-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn demonstrations_round_trip_bit_for_bit() {
        let dir = tmpdir("demo-rt");
        let params = EnvParams::experiment1_train("vasc01");
        let mut w = DemoWriter::create(&dir, &params).unwrap();
        let a: Vec<DemoStep> = (0..4).map(|t| step(t, 0.1 * t as f64)).collect();
        let b: Vec<DemoStep> = (0..2).map(|t| step(t, 0.7 + t as f64 / 3.0)).collect();
        w.write_episode(meta("expert"), &a).unwrap();
        w.write_episode(meta("keyboard"), &b).unwrap();
        let d = read_demonstrations(&dir).unwrap();
        assert_eq!(d.manifest.env, params);
        assert_eq!(d.episodes.len(), 2);
        assert_eq!(d.episodes[0].meta.file, "episode_0000.jsonl");
        assert_eq!(d.episodes[0].meta.steps, 3);
        assert_eq!(d.episodes[1].meta.controller, "keyboard");
        assert_eq!(d.episodes[0].steps, a); // exact equality of every float
        assert_eq!(d.episodes[1].steps, b);
        // A second writer refuses to clobber the set.
        assert!(DemoWriter::create(&dir, &params).is_err());
        let _ = fs::remove_dir_all(&dir);
    }

    #[test]
    fn version_1_sets_still_read() {
        // A version-1 set: no episode spec, no wrong-branch flags.
        let dir = tmpdir("demo-v1");
        let mut w = DemoWriter::create(&dir, &EnvParams::default()).unwrap();
        let mut a: Vec<DemoStep> = (0..3).map(|t| step(t, 0.2)).collect();
        for s in &mut a {
            s.wrong_branch = None;
        }
        let mut m = meta("keyboard");
        m.spec = None;
        w.write_episode(m, &a).unwrap();
        let mpath = dir.join(MANIFEST_FILE);
        let text = fs::read_to_string(&mpath).unwrap();
        assert!(!text.contains("\"spec\""));
        let ep = fs::read_to_string(dir.join("episode_0000.jsonl")).unwrap();
        assert!(!ep.contains("wrong_branch"));
        fs::write(&mpath, text.replace("\"version\": 2", "\"version\": 1")).unwrap();
        let d = read_demonstrations(&dir).unwrap();
        assert_eq!(d.manifest.version, 1);
        assert_eq!(d.episodes[0].meta.spec, None);
        assert_eq!(d.episodes[0].steps, a);
        fs::write(&mpath, text.replace("\"version\": 2", "\"version\": 3")).unwrap();
        let msg = read_demonstrations(&dir).unwrap_err().to_string();
        assert!(msg.contains("version 3"), "{msg}");
        let _ = fs::remove_dir_all(&dir);
    }

    #[test]
    fn damaged_files_are_reported_with_file_and_line() {
        let dir = tmpdir("demo-bad");
        let mut w = DemoWriter::create(&dir, &EnvParams::default()).unwrap();
        let a: Vec<DemoStep> = (0..3).map(|t| step(t, 0.2)).collect();
        w.write_episode(meta("expert"), &a).unwrap();
        let ep = dir.join("episode_0000.jsonl");
        let text = fs::read_to_string(&ep).unwrap();
        let mut lines: Vec<&str> = text.lines().collect();
        lines[2] = "{\"t\": 2, \"oops\": true}";
        fs::write(&ep, lines.join("\n")).unwrap();
        let msg = read_demonstrations(&dir).unwrap_err().to_string();
        assert!(
            msg.contains("episode_0000.jsonl") && msg.contains("line 3"),
            "{msg}"
        );
        // Steps out of order.
        lines[2] = lines[1];
        fs::write(&ep, lines.join("\n")).unwrap();
        let msg = read_demonstrations(&dir).unwrap_err().to_string();
        assert!(msg.contains("step index 1 where 2"), "{msg}");
        // Missing reset line is refused on write.
        assert!(w.write_episode(meta("expert"), &a[1..]).is_err());
        let _ = fs::remove_dir_all(&dir);
    }

    #[test]
    fn force_statistics_and_threshold_by_hand() {
        let dir = tmpdir("demo-force");
        let mut w = DemoWriter::create(&dir, &EnvParams::default()).unwrap();
        // Readings after the reset line: 0.1, 0.2, 0.3 and 0.8 N (the reset line's 9 N is ignored).
        let mut a: Vec<DemoStep> = (0..4).map(|t| step(t, 0.1 * t as f64)).collect();
        a[0].tip_force_n = 9.0;
        let b = vec![step(0, 0.0), step(1, 0.8)];
        w.write_episode(meta("expert"), &a).unwrap();
        w.write_episode(meta("expert"), &b).unwrap();
        let d = read_demonstrations(&dir).unwrap();
        let s = tip_force_stats(&d).unwrap();
        assert_eq!(s.samples, 4);
        assert!((s.mean_n - 0.35).abs() < 1e-12);
        assert!((s.median_n - 0.2).abs() < 1e-12);
        assert!((s.max_n - 0.8).abs() < 1e-12);
        // The paper's case: a maximum of 0.80 N gives 0.85 N.
        assert!((force_threshold_from_demonstrations(&d).unwrap() - 0.85).abs() < 1e-12);
        assert_eq!(s.unconverged_steps, 0);
        // An unconverged step's 5 N reading is left out of the rule (counted apart); a
        // step without a recorded residual (older files) counts as converged.
        let dir2 = tmpdir("demo-force-unconverged");
        let mut w = DemoWriter::create(&dir2, &EnvParams::default()).unwrap();
        let mut c = vec![step(0, 0.0), step(1, 5.0), step(2, 0.6)];
        c[1].residual_n = Some(0.5);
        c[2].residual_n = None;
        w.write_episode(meta("expert"), &a).unwrap();
        w.write_episode(meta("expert"), &c).unwrap();
        let d = read_demonstrations(&dir2).unwrap();
        let s = tip_force_stats(&d).unwrap();
        assert_eq!((s.samples, s.unconverged_steps), (4, 1));
        assert!((s.max_n - 0.6).abs() < 1e-12 && (s.max_all_n - 5.0).abs() < 1e-12);
        assert!((force_threshold_from_demonstrations(&d).unwrap() - 0.6375).abs() < 1e-12);
        let _ = fs::remove_dir_all(&dir);
        let _ = fs::remove_dir_all(&dir2);
    }
}

//! What every connection shares: the configuration, the loaded cases, rendered scenes and
//! loaded policies (each computed once, on first use).

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, AtomicUsize};
use std::sync::{Arc, Mutex};

use env::evaluation::{BASELINES, CONTROLLERS};
use env::{CaseSet, EnvParams};

use crate::config::ViewerConfig;
use crate::error::{Result, ViewerError};
use crate::files::{self, Listing, Root};
use crate::protocol::{CaseInfo, KeyInfo, ServerMsg, PROTOCOL_VERSION};
use crate::scene::{render_scene, Scene};
use crate::teleop::{Key, DEFAULT_RAMP_S};

/// Most scenes kept in memory (one per case; the built-ins are twelve).
const MAX_SCENES: usize = 64;

/// A checkpoint's policy and the evaluation task it was trained for.
pub(crate) struct Policy {
    /// The run's evaluation task over the offered cases.
    pub params: EnvParams,
    /// The deterministic policy.
    pub snapshot: agent::PolicySnapshot,
}

/// State shared by all connections.
pub(crate) struct Shared {
    pub config: ViewerConfig,
    /// The task over the offered cases.
    pub task: EnvParams,
    pub cases: Arc<CaseSet>,
    scenes: Mutex<HashMap<usize, Arc<Scene>>>,
    policies: Mutex<HashMap<PathBuf, Arc<Policy>>>,
    pub clients: AtomicUsize,
    pub next_session: AtomicU64,
}

impl Shared {
    /// Load the offered cases and check that the task runs on them.
    pub fn new(config: ViewerConfig) -> Result<Self> {
        config.validate()?;
        let task = config.session_task();
        let cases = Arc::new(CaseSet::load(&task.cases)?);
        // The task must accept every case (a side with an insertion and its targets).
        env::evaluation::make_env(&task, &cases)?;
        Ok(Shared {
            config,
            task,
            cases,
            scenes: Mutex::new(HashMap::new()),
            policies: Mutex::new(HashMap::new()),
            clients: AtomicUsize::new(0),
            next_session: AtomicU64::new(1),
        })
    }

    /// The scene of case `index`, rendered on first use.
    pub fn scene(&self, index: usize) -> Result<Arc<Scene>> {
        if let Some(s) = self
            .scenes
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .get(&index)
        {
            return Ok(s.clone());
        }
        let cd = self
            .cases
            .get(index)
            .ok_or_else(|| ViewerError::request(format!("no case {index}")))?;
        let key = self.cases.key(index).unwrap_or_default();
        let scene = Arc::new(render_scene(index, key, &cd.case)?);
        let mut map = self.scenes.lock().unwrap_or_else(|p| p.into_inner());
        if map.len() >= MAX_SCENES {
            map.clear();
        }
        map.insert(index, scene.clone());
        Ok(scene)
    }

    /// A scene already rendered (what the HTTP handler serves without rendering).
    pub fn rendered_scene(&self, index: usize) -> Option<Arc<Scene>> {
        self.scenes
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .get(&index)
            .cloned()
    }

    /// The folder of `root`.
    pub fn root_dir(&self, root: Root) -> &std::path::Path {
        match root {
            Root::Runs => &self.config.runs_dir,
            Root::Record => &self.config.record_dir,
        }
    }

    /// The policy of checkpoint folder `rel` (runs-relative), loaded on first use.
    pub fn policy(&self, rel: &str) -> Result<Arc<Policy>> {
        let dir = files::resolve(&self.config.runs_dir, rel)?;
        if let Some(p) = self
            .policies
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .get(&dir)
        {
            return Ok(p.clone());
        }
        let spec = agent::EnvSpec::load_near(&dir)?;
        if spec.is_toy() {
            return Err(ViewerError::request(format!(
                "{rel} is a toy-task run, not the navigation task"
            )));
        }
        let (_, eval) = spec.nav_params()?;
        let (_, snapshot) = agent::load_policy(&dir)?;
        // Fail now, not at the first step, if the policy does not fit the task.
        agent::PolicyController::new(snapshot.clone(), "policy")?;
        let params = EnvParams {
            cases: self.task.cases.clone(),
            ..eval
        };
        params.validate()?;
        let p = Arc::new(Policy { params, snapshot });
        self.policies
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .insert(dir, p.clone());
        Ok(p)
    }

    /// What the page can open now.
    pub fn listing(&self) -> Listing {
        let mut l = Listing::default();
        files::scan(Root::Runs, &self.config.runs_dir, &mut l);
        // The record folder usually lies inside the runs folder: list it once, as `record`.
        let rec = std::fs::canonicalize(&self.config.record_dir).ok();
        let runs = std::fs::canonicalize(&self.config.runs_dir).ok();
        if let (Some(rec), Some(runs)) = (&rec, &runs) {
            if let Ok(inside) = rec.strip_prefix(runs) {
                let prefix = inside.to_string_lossy().replace('\\', "/");
                let under = |e: &files::Entry| {
                    !prefix.is_empty()
                        && (e.path == prefix || e.path.starts_with(&format!("{prefix}/")))
                };
                l.demonstrations.retain(|e| !under(e));
                l.episode_files.retain(|e| !under(e));
            }
        }
        files::scan(Root::Record, &self.config.record_dir, &mut l);
        l
    }

    /// The first message of every connection.
    pub fn welcome(&self) -> ServerMsg {
        let cases = (0..self.cases.len())
            .filter_map(|i| {
                let cd = self.cases.get(i)?;
                let sides = cd.case.navigable_sides();
                let targets = sides
                    .iter()
                    .map(|s| cd.case.targets_on(*s).len())
                    .min()
                    .unwrap_or(0);
                Some(CaseInfo {
                    index: i,
                    key: self.cases.key(i).unwrap_or_default().to_string(),
                    name: cd.case.name.clone(),
                    source: self.cases.sources()[i].clone(),
                    sides,
                    targets,
                })
            })
            .collect();
        ServerMsg::Welcome {
            protocol: PROTOCOL_VERSION,
            cases,
            initial_case: self.config.initial_case,
            controllers: CONTROLLERS.iter().map(|s| s.to_string()).collect(),
            baselines: BASELINES.iter().map(|s| s.to_string()).collect(),
            keys: Key::ALL
                .iter()
                .map(|k| {
                    let (label, action) = k.legend();
                    KeyInfo {
                        key: *k,
                        label,
                        action,
                    }
                })
                .collect(),
            ramp_s: DEFAULT_RAMP_S,
            task_toml: self.task.to_toml(),
            dt_s: self.task.dt_s(),
            max_steps: self.task.max_steps,
            success_radius_mm: self.task.success_radius_mm,
            force_threshold_n: self.task.force_threshold_n,
            record_dir: self.config.record_dir.display().to_string(),
            runs_dir: self.config.runs_dir.display().to_string(),
            max_message_bytes: self.config.limits.max_message_bytes,
        }
    }
}

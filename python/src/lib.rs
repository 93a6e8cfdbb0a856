//! `_endonav`: the Python extension module behind the `endonav` Gymnasium package.
//!
//! Why a thin `#[pyclass]` core: the task (observations, rewards, termination, metrics)
//! and the physics live in the `env` and `physics` crates; this module only moves values
//! across the language boundary, so Python and Rust users run the very same environment.
//! The `gymnasium.Env` subclass (spaces, seeding, `render_mode`) is plain Python in
//! `endonav/env.py` over [`Core`]. The physics step releases the GIL (`py.detach`), so
//! environments in several Python threads step in parallel. Every Rust error becomes a
//! Python exception (see `convert`); nothing here panics on user input.
#![warn(missing_docs)]

mod convert;
mod params;
mod render;

use std::sync::Arc;
use std::time::Instant;

use env::evaluation::make_env;
use env::{
    derive_seed, CaseSet, Controller, Env, EnvParams, Expert, PhysicsSim, ACTION_LEN,
    CONTROLLER_SEED_STREAM, OBS_LEN,
};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyTuple;
use rand::{RngExt, SeedableRng};

use crate::convert::{env_err, value_err, EndonavError};

/// The navigation environment, driven from Python (use `endonav.CerebralMTEnv`, or
/// `gymnasium.make("endonav/CerebralMT-v0")`, rather than this class directly).
#[pyclass(module = "endonav._endonav")]
pub struct Core {
    env: Env<PhysicsSim>,
    cases: Arc<CaseSet>,
    expert: Expert,
    /// The expert's action for the step count it was computed at (calling
    /// `expert_action` twice before a step returns the same action).
    expert_cache: Option<(usize, [f64; ACTION_LEN])>,
    episodes: u64,
    background: Option<render::Background>,
    trail: render::Trail,
}

impl Core {
    /// After a reset: restart the expert and the render trail, convert the results.
    fn started<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
        obs: &[f32],
        info: &env::ResetInfo,
    ) -> PyResult<Bound<'py, PyTuple>> {
        self.expert.reset(derive_seed(
            seed.unwrap_or(self.episodes),
            CONTROLLER_SEED_STREAM,
        ));
        self.episodes += 1;
        self.expert_cache = None;
        self.trail = render::Trail::default();
        self.record_tip();
        let info = convert::reset_info(py, info)?;
        PyTuple::new(py, [obs_array(py, obs).into_any(), info.into_any()])
    }

    fn record_tip(&mut self) {
        if let Some(s) = self.env.snapshot() {
            self.trail.tips_mm.push(s.guidewire_tip_mm());
            self.trail
                .forces_n
                .push(env::tip_force_reading(s, self.env.params().force_sample));
        }
    }
}

fn obs_array<'py>(py: Python<'py>, obs: &[f32]) -> Bound<'py, PyArray1<f32>> {
    PyArray1::from_slice(py, obs)
}

#[pymethods]
impl Core {
    /// A new environment. `config_toml`: the text of an env TOML file (as read by
    /// `endonav`'s CLI) or `None` for the defaults; `overrides_json`: a JSON object of
    /// `EnvParams` fields (same names and units as the TOML keys) applied on top. Cases
    /// are built-in names (`vasc01` …) or case JSON paths; they are loaded here, so a bad
    /// case raises now. Rewards R2, R3, R5 and R6 need a learned reward model per side
    /// (`irl_models`, files written by `endonav irl train`), also loaded here: a missing or
    /// bad model raises now.
    #[new]
    #[pyo3(signature = (config_toml=None, overrides_json="{}"))]
    fn new(py: Python<'_>, config_toml: Option<&str>, overrides_json: &str) -> PyResult<Self> {
        let p = params::build_params(config_toml, overrides_json).map_err(value_err)?;
        if p.reward.needs_model() && p.irl_models.is_empty() {
            return Err(value_err(
                env::EnvError::MissingRewardModel(p.reward.name()).to_string(),
            ));
        }
        let (env, cases) = py
            .detach(|| {
                let cases = Arc::new(CaseSet::load(&p.cases)?);
                Ok::<_, env::EnvError>((make_env(&p, &cases)?, cases))
            })
            .map_err(env_err)?;
        Ok(Core {
            env,
            cases,
            expert: Expert::default(),
            expert_cache: None,
            episodes: 0,
            background: None,
            trail: render::Trail::default(),
        })
    }

    /// Start an episode. With `seed`, the env's random stream restarts from it (the same
    /// seed gives the same episode bit for bit); without, it continues. Returns
    /// `(obs, info)`: obs a float32 array of shape (30,), info a dict (case, side,
    /// target_index, seed, rotations in rad, scales, target/insertion points in mm, ...).
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> PyResult<Bound<'py, PyTuple>> {
        let env = &mut self.env;
        let (obs, info) = py.detach(|| env.reset(seed)).map_err(env_err)?;
        self.started(py, seed, &obs, &info)
    }

    /// Start the episode given by `spec_json`, a JSON `EpisodeSpec` (case_index, side,
    /// target_index, catheter_rotation_rad, guidewire_rotation_rad, height_scale,
    /// width_scale), for systematic evaluation; the random stream is untouched. Returns
    /// `(obs, info)` as `reset`.
    fn reset_to<'py>(&mut self, py: Python<'py>, spec_json: &str) -> PyResult<Bound<'py, PyTuple>> {
        let spec: env::EpisodeSpec = serde_json::from_str(spec_json)
            .map_err(|e| value_err(format!("bad episode spec: {e}")))?;
        let env = &mut self.env;
        let (obs, info) = py.detach(|| env.reset_to(spec)).map_err(env_err)?;
        self.started(py, None, &obs, &info)
    }

    /// One control step (1/7.5 s by default) with a normalised action: a float64 array of
    /// shape (4,) (catheter translation, catheter rotation, guidewire translation,
    /// guidewire rotation; elements clipped to [−1, 1]; NaN or ±inf raise). Returns
    /// `(obs, reward, terminated, truncated, info)`; info holds the paper's metrics for the
    /// step (success, tip_force_n in N, path_length_mm, wrong_branch, truncation_reason,
    /// ...) and, when the episode ends, `episode_metrics`. The GIL is released while the
    /// physics runs.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: PyReadonlyArrayDyn<'py, f64>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        if action.ndim() != 1 || action.len() != ACTION_LEN {
            return Err(value_err(format!(
                "bad action: expected shape ({ACTION_LEN},), got {:?}",
                action.shape()
            )));
        }
        let mut a = [0.0; ACTION_LEN];
        for (i, x) in a.iter_mut().enumerate() {
            *x = *action
                .get(&[i][..])
                .ok_or_else(|| value_err(format!("bad action: no element {i}")))?;
        }
        let env = &mut self.env;
        let out = py.detach(|| env.step(&a)).map_err(env_err)?;
        self.record_tip();
        let ended = self.env.episode_metrics().zip(self.env.reset_info());
        let info = convert::step_info(py, &out.info, ended)?;
        PyTuple::new(
            py,
            [
                obs_array(py, &out.obs).into_any(),
                out.reward.into_pyobject(py)?.into_any(),
                pyo3::types::PyBool::new(py, out.terminated)
                    .to_owned()
                    .into_any(),
                pyo3::types::PyBool::new(py, out.truncated)
                    .to_owned()
                    .into_any(),
                info.into_any(),
            ],
        )
    }

    /// The scripted expert's action for the current state (float64, shape (4,)). The
    /// expert reads privileged state (route, 3D device shape) and keeps its own state over
    /// the episode: call it once per step, before each `step`, to follow it (calling it
    /// again before the next step returns the same action).
    fn expert_action<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let step = self.env.steps();
        if let Some((s, a)) = self.expert_cache {
            if s == step {
                return Ok(PyArray1::from_slice(py, &a));
            }
        }
        let input = self
            .env
            .controller_input()
            .ok_or_else(|| pyo3::exceptions::PyRuntimeError::new_err("call reset first"))?;
        let a = self.expert.act(&input);
        self.expert_cache = Some((step, a));
        Ok(PyArray1::from_slice(py, &a))
    }

    /// The fluoroscopy-like view (lumen in the env's projection, devices, target, tip
    /// trajectory coloured by tip force) as a uint8 array of shape (height, width, 3).
    #[pyo3(signature = (width_px=640))]
    fn render<'py>(&mut self, py: Python<'py>, width_px: u32) -> PyResult<Bound<'py, PyAny>> {
        let min = anatomy::render::MIN_PANEL_WIDTH_PX;
        if !(min..=4096).contains(&width_px) {
            return Err(value_err(format!(
                "render width must be {min}–4096 px (at least {min} px per panel), is {width_px}"
            )));
        }
        let Core {
            env,
            background,
            trail,
            ..
        } = self;
        let (h, w, bytes) = py
            .detach(|| render::frame(env, background, trail, width_px))
            .map_err(pyo3::exceptions::PyRuntimeError::new_err)?;
        let arr = PyArray1::from_vec(py, bytes);
        Ok(arr.reshape([h, w, 3])?.into_any())
    }

    /// The finished episode's metrics as a dict (with its `case` and unique `case_key`), or
    /// None while it runs.
    fn episode_metrics<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.env
            .episode_metrics()
            .zip(self.env.reset_info())
            .map(|(m, r)| convert::episode_metrics(py, m, r))
            .transpose()
    }

    /// The parameters in use, as a dict (the TOML keys and units).
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        convert::to_py(py, self.env.params())
    }

    /// The parameters in use as TOML text (save it next to results).
    fn params_toml(&self) -> String {
        self.env.params().to_toml()
    }

    /// Steps taken in the current episode.
    fn steps(&self) -> usize {
        self.env.steps()
    }

    /// Lower and upper bounds of the observation space (float32 lists of length 30).
    fn observation_bounds(&self) -> (Vec<f32>, Vec<f32>) {
        let s = self.env.observation_space();
        (s.low, s.high)
    }

    /// Lower and upper bounds of the action space (float32 lists of length 4).
    fn action_bounds(&self) -> (Vec<f32>, Vec<f32>) {
        let s = self.env.action_space();
        (s.low, s.high)
    }

    /// One whole episode of the scripted expert run inside Rust (`env::run_episode`, as
    /// `endonav eval` and `endonav demo record` do) on a fresh env with the same parameters,
    /// drawn from `seed`, GIL released; returns its metrics dict. This env is untouched.
    fn expert_episode<'py>(&self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, PyAny>> {
        let p = self.env.params().clone();
        let cases = self.cases.clone();
        let log = py
            .detach(|| {
                let mut e = make_env(&p, &cases)?;
                env::run_episode(&mut e, &mut Expert::default(), None, seed)
            })
            .map_err(env_err)?;
        convert::episode_metrics(py, &log.metrics, &log.reset)
    }

    /// The evaluation protocol of `endonav eval` on this env's task and cases: `episodes`
    /// episodes per case from the schedule of base seed `seed` (sides alternate, targets
    /// cycle, rotations from each episode's seed), run by the named scripted `controller`
    /// (`expert`, `random`, `push`, `wire-lead`) and, with `baselines`, by the baselines on
    /// the same episodes; in parallel in Rust, GIL released. Returns the report `endonav eval
    /// --json` prints, as a dict: `overall`, `per_case` (by case key: the name, or
    /// `name#k` when cases share a name), `cases` (key, name, source), `baselines`, ...
    #[pyo3(signature = (controller="expert", episodes=10, seed=0, baselines=false))]
    fn evaluate<'py>(
        &self,
        py: Python<'py>,
        controller: &str,
        episodes: usize,
        seed: u64,
        baselines: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        use env::evaluation::{make_controller, report_json, run_schedule, EvalReport, BASELINES};
        if episodes == 0 {
            return Err(value_err("episodes must be >= 1"));
        }
        let mut names = vec![controller.to_string()];
        if baselines {
            names.extend(
                BASELINES
                    .iter()
                    .filter(|b| **b != controller)
                    .map(|b| b.to_string()),
            );
        }
        let p = self.env.params().clone();
        let cases = self.cases.clone();
        let report = py
            .detach(|| {
                let mut reports = Vec::new();
                for name in &names {
                    let make = || make_controller(name);
                    let runs = run_schedule(&make, &p, &cases, episodes, seed, false)?;
                    reports.push(EvalReport::new(name, &cases, &runs));
                }
                Ok::<_, env::EnvError>(report_json(&reports, &cases, episodes, seed, &p))
            })
            .map_err(env_err)?;
        convert::json_to_py(py, &report)
    }

    /// Rust-only speed reference: a fresh env with the same parameters takes `steps` steps
    /// without leaving Rust, with the GIL released, resetting when an episode ends (the
    /// first reset with `seed`). `policy`: `"random"` (uniform actions, SAC's heat-up) or
    /// `"expert"` (the scripted expert, so the devices get deployed). Returns (seconds,
    /// episodes ended).
    #[pyo3(signature = (steps, seed=0, policy="random"))]
    fn bench_rust(
        &self,
        py: Python<'_>,
        steps: usize,
        seed: u64,
        policy: &str,
    ) -> PyResult<(f64, usize)> {
        let use_expert = match policy {
            "random" => false,
            "expert" => true,
            other => {
                return Err(value_err(format!(
                    "policy must be 'random' or 'expert', is '{other}'"
                )))
            }
        };
        let p = self.env.params().clone();
        let cases = self.cases.clone();
        py.detach(|| {
            let mut e = make_env(&p, &cases)?;
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let mut expert = Expert::default();
            e.reset(Some(seed))?;
            expert.reset(seed);
            let mut episodes = 0;
            let start = Instant::now();
            for _ in 0..steps {
                let a: [f64; ACTION_LEN] = if use_expert {
                    let input = e.controller_input().ok_or(env::EnvError::NotReset)?;
                    expert.act(&input)
                } else {
                    std::array::from_fn(|_| rng.random_range(-1.0..=1.0))
                };
                if e.step(&a)?.done() {
                    episodes += 1;
                    e.reset(None)?;
                    expert.reset(seed + episodes as u64);
                }
            }
            Ok((start.elapsed().as_secs_f64(), episodes))
        })
        .map_err(env_err)
    }
}

/// The observation layout: a list of (index, name, unit, normalisation) per element.
#[pyfunction]
fn observation_layout() -> Vec<(usize, String, &'static str, &'static str)> {
    env::observation_layout()
        .into_iter()
        .map(|f| (f.index, f.name, f.unit, f.normalisation))
        .collect()
}

/// A case (a built-in name such as `vasc01`, or a case file) as case-file JSON text
/// (docs/case-format.md): to save a built-in case, edit it, or load it back as a file.
#[pyfunction]
fn case_json(name_or_path: &str) -> PyResult<String> {
    env::load_case(name_or_path)
        .map(|c| c.to_json())
        .map_err(env_err)
}

/// The default env parameters as a dict (paper defaults).
#[pyfunction]
fn default_params(py: Python<'_>) -> PyResult<Bound<'_, PyAny>> {
    convert::to_py(py, &EnvParams::default())
}

/// The module.
#[pymodule]
fn _endonav(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Core>()?;
    m.add("EndonavError", m.py().get_type::<EndonavError>())?;
    m.add_function(wrap_pyfunction!(observation_layout, m)?)?;
    m.add_function(wrap_pyfunction!(default_params, m)?)?;
    m.add_function(wrap_pyfunction!(case_json, m)?)?;
    m.add("OBS_LEN", OBS_LEN)?;
    m.add("ACTION_LEN", ACTION_LEN)?;
    m.add("BUILTIN_CASES", anatomy::BUILTIN_NAMES.to_vec())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}

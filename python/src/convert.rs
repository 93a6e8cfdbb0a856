//! Conversions between the env's Rust values and plain Python values.
//!
//! Why one place: every value that crosses into Python (infos, metrics, parameters) becomes
//! plain Python (`bool`, `int`, `float`, `str`, `None`, `list`, `dict`), so Gymnasium's
//! checker, SB3's Monitor and `json.dumps` all accept it; and every Rust error becomes a
//! Python exception with the Rust message, never an abort.

use env::{EnvError, EpisodeMetrics, ResetInfo, StepInfo, TruncationReason};
use pyo3::exceptions::{PyOSError, PyRuntimeError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use pyo3::IntoPyObjectExt;
use serde_json::Value;

pyo3::create_exception!(
    _endonav,
    EndonavError,
    pyo3::exceptions::PyValueError,
    "A bad parameter, case, case file or action given to the endonav environment (a ValueError)."
);

/// The Python exception for an env error: `NotReset`/`EpisodeOver` are `RuntimeError`
/// (misuse of the call order), file-system errors `OSError`, everything else (bad
/// parameters, cases, case files, actions) [`EndonavError`], a `ValueError`.
pub fn env_err(e: EnvError) -> PyErr {
    let msg = e.to_string();
    match e {
        EnvError::NotReset | EnvError::EpisodeOver => PyRuntimeError::new_err(msg),
        EnvError::Io { .. } => PyOSError::new_err(msg),
        _ => EndonavError::new_err(msg),
    }
}

/// An [`EndonavError`] with `msg`.
pub fn value_err(msg: impl Into<String>) -> PyErr {
    EndonavError::new_err(msg.into())
}

/// A JSON value as plain Python (null → None, numbers → int or float, arrays → list,
/// objects → dict).
pub fn json_to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    match v {
        Value::Null => Ok(py.None().into_bound(py)),
        Value::Bool(b) => b.into_bound_py_any(py),
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                i.into_bound_py_any(py)
            } else if let Some(u) = n.as_u64() {
                u.into_bound_py_any(py)
            } else {
                n.as_f64().unwrap_or(f64::NAN).into_bound_py_any(py)
            }
        }
        Value::String(s) => s.into_bound_py_any(py),
        Value::Array(a) => {
            let list = PyList::empty(py);
            for x in a {
                list.append(json_to_py(py, x)?)?;
            }
            Ok(list.into_any())
        }
        Value::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, json_to_py(py, x)?)?;
            }
            Ok(d.into_any())
        }
    }
}

/// A serialisable Rust value as plain Python.
pub fn to_py<'py, T: serde::Serialize>(py: Python<'py>, v: &T) -> PyResult<Bound<'py, PyAny>> {
    let json = serde_json::to_value(v)
        .map_err(|e| PyRuntimeError::new_err(format!("cannot convert to Python: {e}")))?;
    json_to_py(py, &json)
}

/// A truncation reason as one short string: `max_steps`, `vessel_end_guidewire`,
/// `vessel_end_catheter` or `sim_error`.
pub fn truncation_name(t: Option<TruncationReason>) -> Option<&'static str> {
    t.map(|t| match t {
        TruncationReason::MaxSteps => "max_steps",
        TruncationReason::VesselEnd {
            device: env::Device::Guidewire,
        } => "vessel_end_guidewire",
        TruncationReason::VesselEnd {
            device: env::Device::Catheter,
        } => "vessel_end_catheter",
        TruncationReason::SimError => "sim_error",
    })
}

/// The step info as a dict of plain values (units in the key names: mm, N); the keys are
/// listed in docs/metrics.md.
pub fn step_info<'py>(
    py: Python<'py>,
    info: &StepInfo,
    metrics: Option<(&EpisodeMetrics, &ResetInfo)>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("step", info.step)?;
    d.set_item("success", info.success)?;
    d.set_item("tip_force_n", info.tip_force_n)?;
    d.set_item("tip_force_max_n", info.tip_force_max_n)?;
    d.set_item("catheter_tip_force_n", info.catheter_tip_force_n)?;
    d.set_item("catheter_tip_force_max_n", info.catheter_tip_force_max_n)?;
    d.set_item("leading_device", to_py(py, &info.leading_device)?)?;
    d.set_item("lead_tip_force_n", info.lead_tip_force_n)?;
    d.set_item("lead_tip_force_max_n", info.lead_tip_force_max_n)?;
    d.set_item("residual_n", info.residual_n)?;
    d.set_item("path_length_mm", info.path_length_mm)?;
    d.set_item("distance_to_target_mm", info.distance_to_target_mm)?;
    d.set_item("wrong_branch", info.wrong_branch)?;
    d.set_item("wrong_branch_entered", info.wrong_branch_entered)?;
    d.set_item("truncation_reason", truncation_name(info.truncation))?;
    d.set_item("sim_error", info.sim_error.as_deref())?;
    d.set_item("reward_dense", info.reward_terms.dense)?;
    d.set_item("reward_force_penalty", info.reward_terms.force_penalty)?;
    d.set_item("reward_learned", info.reward_terms.learned)?;
    if let Some((m, r)) = metrics {
        d.set_item("episode_metrics", episode_metrics(py, m, r)?)?;
    }
    Ok(d)
}

/// The finished episode's metrics as a dict (the paper's metrics; `truncation` as in
/// [`truncation_name`]), with the episode's `case` (name) and `case_key` (unique among the
/// env's cases), so per-case tables built from them never merge two cases.
pub fn episode_metrics<'py>(
    py: Python<'py>,
    m: &EpisodeMetrics,
    reset: &ResetInfo,
) -> PyResult<Bound<'py, PyAny>> {
    let mut v = serde_json::to_value(m)
        .map_err(|e| PyRuntimeError::new_err(format!("cannot convert metrics: {e}")))?;
    if let Value::Object(o) = &mut v {
        o.insert("case".into(), Value::String(reset.case.clone()));
        o.insert("case_key".into(), Value::String(reset.case_key.clone()));
        o.insert(
            "truncation".into(),
            truncation_name(m.truncation).map_or(Value::Null, |s| Value::String(s.into())),
        );
    }
    json_to_py(py, &v)
}

/// The reset info as a dict: case (its name), case_key (its unique key among the env's
/// cases, `env::case_keys`), side, target index, seed, rotations (rad), scales,
/// target and insertion points (mm, world frame, as `[x, y, z]` lists), initial path length.
pub fn reset_info<'py>(py: Python<'py>, r: &ResetInfo) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let s = &r.spec;
    d.set_item("case", &r.case)?;
    d.set_item("case_key", &r.case_key)?;
    d.set_item("case_index", s.case_index)?;
    d.set_item("side", to_py(py, &s.side)?)?;
    d.set_item("target_index", s.target_index)?;
    d.set_item("seed", r.seed)?;
    d.set_item("catheter_rotation_rad", s.catheter_rotation_rad)?;
    d.set_item("guidewire_rotation_rad", s.guidewire_rotation_rad)?;
    d.set_item("height_scale", s.height_scale)?;
    d.set_item("width_scale", s.width_scale)?;
    d.set_item("target_mm", r.target_mm.to_array().to_vec())?;
    d.set_item("target_2d_mm", r.target_2d_mm.to_vec())?;
    d.set_item("insertion_mm", r.insertion_mm.to_array().to_vec())?;
    d.set_item("initial_path_length_mm", r.initial_path_length_mm)?;
    Ok(d)
}

//! Learned (IRL) reward models evaluated without a deep-learning dependency: the exported
//! weights of a reward network `r_θ(observation)` and its forward pass, for R2, R3, R5, R6.
//!
//! Why here and dependency-free: the agent crate trains the network with burn; the env and
//! the Python package only need its value per observation, so the trained weights go to a
//! plain JSON file (format in `docs/irl.md`) and this module evaluates them: standardise and
//! mask the input, dense layers with ReLU between them, and a bounded output
//! `r = bound·tanh(z)`. One query is a few thousand multiply-adds (microseconds), far below
//! a physics step.

use std::fs;
use std::path::{Path, PathBuf};

use anatomy::Side;
use serde::{Deserialize, Serialize};

use crate::error::{EnvError, Result};
use crate::observation::OBS_LEN;
use crate::reward::RewardModel;

/// The `format` string of every reward-model file.
pub const IRL_MODEL_FORMAT: &str = "endonav-irl-reward";
/// The model-file version written; readers accept this version.
pub const IRL_MODEL_VERSION: u32 = 1;
/// The model file inside a model directory (`endonav irl train --out DIR` writes it).
pub const IRL_MODEL_FILE: &str = "model.json";

/// One fully connected layer: `y = x·W + b`, `W` row-major `[inputs][outputs]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DenseLayer {
    /// Input width.
    pub inputs: usize,
    /// Output width.
    pub outputs: usize,
    /// Weights, `inputs × outputs` values, row `i` = the weights leaving input `i`.
    pub weight: Vec<f32>,
    /// Biases, `outputs` values.
    pub bias: Vec<f32>,
}

/// Where a model came from (informational; not used by the forward pass).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IrlModelInfo {
    /// What it was trained on (e.g. the demonstration directory).
    pub trained_on: String,
    /// Demonstrations used.
    pub demonstrations: usize,
    /// Background (sampler) trajectories used.
    pub background: usize,
    /// Gradient iterations.
    pub iterations: u64,
    /// Temperature α of the MaxEnt distribution it was fitted under.
    pub alpha: f64,
    /// The trainer's resolved configuration (TOML text).
    pub config: String,
}

/// A reward network as plain arrays: `r(x) = bound·tanh(MLP(mask ⊙ (x − mean)·scale))`, ReLU
/// between the dense layers, none after the last (which has one output).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IrlRewardNet {
    /// Always [`IRL_MODEL_FORMAT`].
    pub format: String,
    /// [`IRL_MODEL_VERSION`].
    pub version: u32,
    /// The side it rewards (RICA/LICA model), `None` for a model of another task.
    pub side: Option<Side>,
    /// Input length (30 for the navigation observation).
    pub input_len: usize,
    /// Per-input offset subtracted first (the training states' mean).
    pub input_mean: Vec<f32>,
    /// Per-input factor applied next (1 / the training states' standard deviation).
    pub input_scale: Vec<f32>,
    /// Inputs the network sees; masked ones are replaced by 0 after standardising (the
    /// navigation models mask the previous-action slots by default, see `docs/irl.md`).
    pub input_mask: Vec<bool>,
    /// The dense layers, first to last; the last has one output.
    pub layers: Vec<DenseLayer>,
    /// Output bound: `r ∈ (−bound, bound)`.
    pub output_bound: f32,
    /// Provenance.
    #[serde(default)]
    pub info: IrlModelInfo,
}

impl IrlRewardNet {
    /// Check sizes, finiteness and the format header; `path` names the file in errors.
    pub fn validate(&self, path: &Path) -> Result<()> {
        let bad = |field: &str, msg: String| Err(EnvError::format(path, field.to_string(), msg));
        if self.format != IRL_MODEL_FORMAT || self.version != IRL_MODEL_VERSION {
            return bad(
                "format/version",
                format!(
                    "expected {IRL_MODEL_FORMAT} version {IRL_MODEL_VERSION}, found {} version {}",
                    self.format, self.version
                ),
            );
        }
        let n = self.input_len;
        if n == 0 {
            return bad("input_len", "must be ≥ 1".into());
        }
        for (name, len) in [
            ("input_mean", self.input_mean.len()),
            ("input_scale", self.input_scale.len()),
            ("input_mask", self.input_mask.len()),
        ] {
            if len != n {
                return bad(name, format!("has {len} values, input_len is {n}"));
            }
        }
        if let Some(i) = self
            .input_mean
            .iter()
            .chain(&self.input_scale)
            .position(|v| !v.is_finite())
        {
            return bad("input_mean/input_scale", format!("value {i} is not finite"));
        }
        if self.layers.is_empty() {
            return bad("layers", "needs at least one layer".into());
        }
        let mut width = n;
        for (k, l) in self.layers.iter().enumerate() {
            let field = format!("layers[{k}]");
            if l.inputs != width {
                return bad(
                    &field,
                    format!("takes {} inputs, the previous width is {width}", l.inputs),
                );
            }
            if l.outputs == 0 {
                return bad(&field, "has no outputs".into());
            }
            if l.weight.len() != l.inputs * l.outputs || l.bias.len() != l.outputs {
                return bad(
                    &field,
                    format!(
                        "{}×{} needs {} weights and {} biases, has {} and {}",
                        l.inputs,
                        l.outputs,
                        l.inputs * l.outputs,
                        l.outputs,
                        l.weight.len(),
                        l.bias.len()
                    ),
                );
            }
            if l.weight.iter().chain(&l.bias).any(|v| !v.is_finite()) {
                return bad(&field, "holds a non-finite value".into());
            }
            width = l.outputs;
        }
        if width != 1 {
            return bad(
                "layers",
                format!("the last layer has {width} outputs, not 1"),
            );
        }
        if !(self.output_bound.is_finite() && self.output_bound > 0.0) {
            return bad(
                "output_bound",
                format!("must be finite and > 0, is {}", self.output_bound),
            );
        }
        Ok(())
    }

    /// Read and validate a model: a model file, or a directory holding [`IRL_MODEL_FILE`].
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = model_file(path.as_ref());
        let text = fs::read_to_string(&path).map_err(|e| EnvError::io(&path, e))?;
        let net: IrlRewardNet = serde_json::from_str(&text).map_err(|e| {
            EnvError::format(
                &path,
                format!("line {}, column {}", e.line(), e.column()),
                e.to_string(),
            )
        })?;
        net.validate(&path)?;
        Ok(net)
    }

    /// Write the model as JSON (atomically: temporary file, then rename).
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let text = serde_json::to_string(self).expect("a reward network serialises");
        let tmp = path.with_extension("tmp");
        fs::write(&tmp, text).map_err(|e| EnvError::io(&tmp, e))?;
        fs::rename(&tmp, path).map_err(|e| EnvError::io(path, e))
    }

    /// The widest layer (the scratch size of [`IrlRewardNet::forward`]).
    fn max_width(&self) -> usize {
        self.layers
            .iter()
            .map(|l| l.outputs)
            .chain([self.input_len])
            .max()
            .unwrap_or(1)
    }

    /// The reward for one input of `input_len` values (a shorter or longer input is read up
    /// to `input_len`, missing values as 0; [`IrlRewardModel`] checks lengths up front).
    pub fn forward(&self, x: &[f32]) -> f32 {
        let w = self.max_width();
        // Two scratch rows on the stack for the usual sizes, on the heap beyond.
        let mut stack = [0.0f32; 2 * 512];
        let mut heap = Vec::new();
        let buf: &mut [f32] = if 2 * w <= stack.len() {
            &mut stack[..2 * w]
        } else {
            heap.resize(2 * w, 0.0);
            &mut heap
        };
        let (mut cur, mut next) = buf.split_at_mut(w);
        for (i, c) in cur[..self.input_len].iter_mut().enumerate() {
            let v = x.get(i).copied().unwrap_or(0.0);
            *c = if self.input_mask[i] {
                (v - self.input_mean[i]) * self.input_scale[i]
            } else {
                0.0
            };
        }
        let last = self.layers.len() - 1;
        for (k, l) in self.layers.iter().enumerate() {
            let out = &mut next[..l.outputs];
            out.copy_from_slice(&l.bias);
            for (i, &xi) in cur[..l.inputs].iter().enumerate() {
                if xi != 0.0 {
                    let row = &l.weight[i * l.outputs..(i + 1) * l.outputs];
                    for (o, &wij) in out.iter_mut().zip(row) {
                        *o += xi * wij;
                    }
                }
            }
            if k < last {
                for o in out.iter_mut() {
                    *o = o.max(0.0);
                }
            }
            std::mem::swap(&mut cur, &mut next);
        }
        self.output_bound * cur[0].tanh()
    }
}

fn model_file(path: &Path) -> PathBuf {
    if path.is_dir() {
        path.join(IRL_MODEL_FILE)
    } else {
        path.to_path_buf()
    }
}

/// Which reward model each side uses (`irl_models = {right = "...", left = "..."}` in an env
/// TOML file): paths to model files or to model directories (holding `model.json`), relative
/// to the working directory. Default: none.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IrlModelPaths {
    /// The right-side (RICA → RMCA) model.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub right: Option<String>,
    /// The left-side (LICA → LMCA) model.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub left: Option<String>,
}

impl IrlModelPaths {
    /// True when no side has a model.
    pub fn is_empty(&self) -> bool {
        self.right.is_none() && self.left.is_none()
    }

    /// The path of `side`'s model.
    pub fn get(&self, side: Side) -> Option<&str> {
        match side {
            Side::Right => self.right.as_deref(),
            Side::Left => self.left.as_deref(),
        }
    }
}

/// The paper's R2 source: one reward network per side, the ipsilateral one queried with the
/// observation after each step.
#[derive(Clone, Debug, Default)]
pub struct IrlRewardModel {
    right: Option<IrlRewardNet>,
    left: Option<IrlRewardNet>,
}

impl IrlRewardModel {
    /// A model from networks already in memory (each must take the 30-value observation).
    pub fn new(right: Option<IrlRewardNet>, left: Option<IrlRewardNet>) -> Result<Self> {
        for (side, net) in [(Side::Right, &right), (Side::Left, &left)] {
            if let Some(n) = net {
                if n.input_len != OBS_LEN {
                    return Err(EnvError::param(
                        "irl_models",
                        format!(
                            "the {side:?} model takes {} inputs, the observation has {OBS_LEN}",
                            n.input_len
                        ),
                    ));
                }
                if n.side.is_some_and(|s| s != side) {
                    return Err(EnvError::param(
                        "irl_models",
                        format!(
                            "the model given for the {side:?} side was trained for the {:?} side",
                            n.side.expect("checked")
                        ),
                    ));
                }
            }
        }
        Ok(IrlRewardModel { right, left })
    }

    /// Load the configured models; `sides` must each have one.
    pub fn load(paths: &IrlModelPaths, sides: &[Side]) -> Result<Self> {
        let mut nets = [None, None];
        for (k, side) in [Side::Right, Side::Left].into_iter().enumerate() {
            if let Some(p) = paths.get(side) {
                nets[k] = Some(IrlRewardNet::load(p)?);
            }
        }
        let [right, left] = nets;
        let model = IrlRewardModel::new(right, left)?;
        if let Some(s) = sides.iter().find(|&&s| model.net(s).is_none()) {
            return Err(EnvError::param(
                "irl_models",
                format!(
                    "no reward model for the {} side (set irl_models.{}), which the task uses",
                    s.letter(),
                    match s {
                        Side::Right => "right",
                        Side::Left => "left",
                    }
                ),
            ));
        }
        Ok(model)
    }

    /// The network of `side`.
    pub fn net(&self, side: Side) -> Option<&IrlRewardNet> {
        match side {
            Side::Right => self.right.as_ref(),
            Side::Left => self.left.as_ref(),
        }
    }
}

impl RewardModel for IrlRewardModel {
    /// The side's network at `obs`; 0 for a side without a model (never reached through
    /// [`crate::Env`], which refuses a task side without one).
    fn reward(&self, side: Side, obs: &[f32]) -> f64 {
        self.net(side).map_or(0.0, |n| f64::from(n.forward(obs)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 2 inputs → 2 hidden → 1, with weights chosen so every step can be done by hand.
    fn tiny() -> IrlRewardNet {
        IrlRewardNet {
            format: IRL_MODEL_FORMAT.into(),
            version: IRL_MODEL_VERSION,
            side: None,
            input_len: 2,
            input_mean: vec![1.0, 0.0],
            input_scale: vec![2.0, 1.0],
            input_mask: vec![true, true],
            layers: vec![
                DenseLayer {
                    inputs: 2,
                    outputs: 2,
                    // h0 = x0 − x1, h1 = −x0 + 0.5·x1
                    weight: vec![1.0, -1.0, -1.0, 0.5],
                    bias: vec![0.0, 0.25],
                },
                DenseLayer {
                    inputs: 2,
                    outputs: 1,
                    weight: vec![0.5, 2.0],
                    bias: vec![-0.1],
                },
            ],
            output_bound: 3.0,
            info: IrlModelInfo::default(),
        }
    }

    #[test]
    fn forward_by_hand() {
        let n = tiny();
        n.validate(Path::new("tiny")).unwrap();
        // x = (2, 1): standardised (2, 1); h = relu(2 − 1, −2 + 0.5 + 0.25) = (1, 0);
        // z = 0.5 − 0.1 = 0.4; r = 3·tanh(0.4).
        let r = n.forward(&[2.0, 1.0]);
        assert!((r - 3.0 * 0.4f32.tanh()).abs() < 1e-6, "{r}");
        // x = (0, 2): standardised (−2, 2); h = relu(−4, 2 + 1 + 0.25) = (0, 3.25);
        // z = 6.5 − 0.1 = 6.4.
        let r = n.forward(&[0.0, 2.0]);
        assert!((r - 3.0 * 6.4f32.tanh()).abs() < 1e-6, "{r}");
        // Masking input 1 replaces it by 0: x = (2, ·) → (2, 0); h = (2, 0); z = 0.9.
        let mut m = n.clone();
        m.input_mask[1] = false;
        let r = m.forward(&[2.0, 123.0]);
        assert!((r - 3.0 * 0.9f32.tanh()).abs() < 1e-6, "{r}");
    }

    #[test]
    fn bad_models_are_refused_with_the_field() {
        let p = Path::new("m.json");
        let mut n = tiny();
        n.layers[1].weight.pop();
        let msg = n.validate(p).unwrap_err().to_string();
        assert!(msg.contains("layers[1]"), "{msg}");
        let mut n = tiny();
        n.layers[0].inputs = 3;
        n.layers[0].weight = vec![0.0; 6];
        assert!(n.validate(p).unwrap_err().to_string().contains("layers[0]"));
        let mut n = tiny();
        n.input_scale[0] = f32::NAN;
        assert!(n.validate(p).is_err());
        let mut n = tiny();
        n.version = 99;
        assert!(n.validate(p).unwrap_err().to_string().contains("version"));
        let mut n = tiny();
        n.layers[1].outputs = 2;
        n.layers[1].weight = vec![0.0; 4];
        n.layers[1].bias = vec![0.0; 2];
        assert!(n.validate(p).unwrap_err().to_string().contains("not 1"));
        // A 2-input model is not an observation model.
        assert!(IrlRewardModel::new(Some(tiny()), None).is_err());
    }

    #[test]
    fn save_load_round_trip_and_directory_paths() {
        let dir = std::env::temp_dir().join(format!("endonav-irl-model-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        let n = tiny();
        n.save(dir.join(IRL_MODEL_FILE)).unwrap();
        assert_eq!(IrlRewardNet::load(&dir).unwrap(), n);
        assert_eq!(IrlRewardNet::load(dir.join(IRL_MODEL_FILE)).unwrap(), n);
        fs::write(dir.join("broken.json"), "{\"format\": 3").unwrap();
        let msg = IrlRewardNet::load(dir.join("broken.json"))
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("broken.json") && msg.contains("line 1"),
            "{msg}"
        );
        let missing = IrlModelPaths {
            right: Some(dir.join("none.json").display().to_string()),
            left: None,
        };
        assert!(IrlRewardModel::load(&missing, &[Side::Right]).is_err());
        let _ = fs::remove_dir_all(&dir);
    }
}

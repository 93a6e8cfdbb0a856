//! Checkpoint files: a small named-section container, written atomically, and the policy
//! files of `best/` ([`save_policy`], [`load_policy`]). The trainer's resumable checkpoint is
//! in `resume.rs`.
//!
//! Why one file: a checkpoint has several parts (networks, optimiser states, replay, counters,
//! RNG states) that must change together. They are written into `checkpoint.bin.tmp` and
//! renamed over `checkpoint.bin` in one step, so a crash leaves either the old or the new
//! checkpoint, never a mix. Network and optimiser sections hold burn's own record bytes
//! (burnpack); the rest is JSON (scalars) or little-endian binary (arrays, exact f32 bits).

use std::collections::BTreeMap;
use std::fs;
use std::io::{BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};

use burn::module::Module;
use burn::store::ModuleRecord;
use burn::tensor::Bytes;
use env::MetricsSummary;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::config::{Compute, SacConfig};
use crate::error::AgentError;
use crate::nets::Actor;
use crate::policy::PolicySnapshot;
use crate::sac::Learner;

const MAGIC: &[u8; 8] = b"ENCKPT01";

/// Named byte sections of a checkpoint.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Bundle {
    /// Section name → bytes.
    pub sections: BTreeMap<String, Vec<u8>>,
}

impl Bundle {
    /// Adds (or replaces) a section.
    pub fn put(&mut self, name: &str, bytes: Vec<u8>) {
        self.sections.insert(name.to_string(), bytes);
    }

    /// A section's bytes, or an error naming it.
    pub fn get(&self, name: &str) -> Result<&[u8], AgentError> {
        self.sections
            .get(name)
            .map(Vec::as_slice)
            .ok_or_else(|| AgentError::Checkpoint(format!("missing section `{name}`")))
    }

    /// Writes the bundle to `path` atomically (temporary file, fsync, rename).
    pub fn write_atomic(&self, path: &Path) -> Result<(), AgentError> {
        let tmp = PathBuf::from(format!("{}.tmp", path.display()));
        let file = fs::File::create(&tmp).map_err(|e| AgentError::io(&tmp, e))?;
        let mut w = BufWriter::new(file);
        let mut write = || -> std::io::Result<()> {
            w.write_all(MAGIC)?;
            w.write_all(&(self.sections.len() as u64).to_le_bytes())?;
            for (name, bytes) in &self.sections {
                w.write_all(&(name.len() as u64).to_le_bytes())?;
                w.write_all(name.as_bytes())?;
                w.write_all(&(bytes.len() as u64).to_le_bytes())?;
                w.write_all(bytes)?;
            }
            w.flush()?;
            w.get_ref().sync_all()
        };
        write().map_err(|e| AgentError::io(&tmp, e))?;
        fs::rename(&tmp, path).map_err(|e| AgentError::io(path, e))
    }

    /// Reads a bundle written by [`Bundle::write_atomic`].
    pub fn read(path: &Path) -> Result<Self, AgentError> {
        let file = fs::File::open(path).map_err(|e| AgentError::io(path, e))?;
        let mut r = BufReader::new(file);
        let bad = |what: &str| AgentError::Checkpoint(format!("{}: {what}", path.display()));
        let mut magic = [0u8; 8];
        r.read_exact(&mut magic).map_err(|_| bad("too short"))?;
        if &magic != MAGIC {
            return Err(bad("not an endonav checkpoint (bad magic)"));
        }
        let u64_of = |r: &mut BufReader<fs::File>| -> Result<u64, AgentError> {
            let mut b = [0u8; 8];
            r.read_exact(&mut b).map_err(|_| bad("truncated"))?;
            Ok(u64::from_le_bytes(b))
        };
        let n = u64_of(&mut r)?;
        let mut bundle = Bundle::default();
        for _ in 0..n {
            let len = u64_of(&mut r)? as usize;
            if len > 4096 {
                return Err(bad("corrupt section name"));
            }
            let mut name = vec![0u8; len];
            r.read_exact(&mut name).map_err(|_| bad("truncated"))?;
            let name = String::from_utf8(name).map_err(|_| bad("section name is not UTF-8"))?;
            let len = u64_of(&mut r)? as usize;
            let mut bytes = Vec::new();
            (&mut r)
                .take(len as u64)
                .read_to_end(&mut bytes)
                .map_err(|_| bad("truncated"))?;
            if bytes.len() != len {
                return Err(bad(&format!("section `{name}` truncated")));
            }
            bundle.sections.insert(name, bytes);
        }
        Ok(bundle)
    }
}

/// The full state of a ChaCha8 generator, as text-safe fields.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct RngState {
    /// The 32 seed bytes, hex.
    pub seed: String,
    /// Stream number.
    pub stream: u64,
    /// Position in the stream (in 32-bit words), decimal (it is a u128).
    pub word_pos: String,
}

impl RngState {
    /// Captures `rng`.
    pub fn of(rng: &ChaCha8Rng) -> Self {
        Self {
            seed: rng.get_seed().iter().map(|b| format!("{b:02x}")).collect(),
            stream: rng.get_stream(),
            word_pos: rng.get_word_pos().to_string(),
        }
    }

    /// Rebuilds the generator.
    pub fn restore(&self) -> Result<ChaCha8Rng, AgentError> {
        use rand::SeedableRng;
        let bad = || AgentError::Checkpoint("corrupt RNG state".into());
        if self.seed.len() != 64 {
            return Err(bad());
        }
        let mut seed = [0u8; 32];
        for (i, s) in seed.iter_mut().enumerate() {
            *s = u8::from_str_radix(&self.seed[2 * i..2 * i + 2], 16).map_err(|_| bad())?;
        }
        let mut rng = ChaCha8Rng::from_seed(seed);
        rng.set_stream(self.stream);
        rng.set_word_pos(self.word_pos.parse().map_err(|_| bad())?);
        Ok(rng)
    }
}

/// Little-endian f32 arrays ↔ bytes.
pub fn f32s_to_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// Inverse of [`f32s_to_bytes`].
pub fn bytes_to_f32s(bytes: &[u8]) -> Result<Vec<f32>, AgentError> {
    if !bytes.len().is_multiple_of(4) {
        return Err(AgentError::Checkpoint("float array of odd length".into()));
    }
    Ok(bytes
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect())
}

/// burn's record bytes of a module.
pub(crate) fn record_bytes<M: Module>(m: &M) -> Result<Vec<u8>, AgentError> {
    m.clone()
        .into_record()
        .into_bytes()
        .map(|b| b.to_vec())
        .map_err(|e| AgentError::Checkpoint(format!("cannot serialise network: {e}")))
}

/// `m` with the weights of `bytes` (from [`record_bytes`]); `what` names it in errors.
pub(crate) fn load_module<M: Module>(m: M, bytes: &[u8], what: &str) -> Result<M, AgentError> {
    let record = ModuleRecord::from_bytes(Bytes::from_bytes_vec(bytes.to_vec()))
        .map_err(|e| AgentError::Checkpoint(format!("{what}: {e}")))?;
    m.try_load_record(record)
        .map_err(|e| AgentError::Checkpoint(format!("{what}: {e}")))
}

/// Writes `dir/config.toml` and `dir/checkpoint.bin` holding only the policy (for
/// evaluation), with the exploration steps and the evaluation summary that made it the best.
pub fn save_policy(
    dir: &Path,
    config: &SacConfig,
    actor: &Actor,
    steps: u64,
    eval: &MetricsSummary,
) -> Result<(), AgentError> {
    fs::create_dir_all(dir).map_err(|e| AgentError::io(dir, e))?;
    let mut b = Bundle::default();
    b.put("config.toml", config.to_toml().into_bytes());
    b.put("actor", record_bytes(actor)?);
    let [od, four_h] = actor.lstm.w_x.dims();
    let ad = actor
        .head
        .layers
        .last()
        .map_or(0, |l| l.weight.dims()[1] / 2);
    let info = serde_json::json!({ "exploration_steps": steps, "eval": eval, "obs_dim": od, "action_dim": ad, "lstm_units": four_h / 4 });
    b.put(
        "info.json",
        serde_json::to_vec_pretty(&info).unwrap_or_default(),
    );
    b.write_atomic(&dir.join("checkpoint.bin"))?;
    let p = dir.join("config.toml");
    fs::write(&p, config.to_toml()).map_err(|e| AgentError::io(&p, e))
}

/// Loads the policy of a checkpoint folder (`best/`, `checkpoint/`, or a run folder, which
/// means its `checkpoint/`), with the configuration it was trained with.
pub fn load_policy(path: &Path) -> Result<(SacConfig, PolicySnapshot), AgentError> {
    let mut file = path.join("checkpoint.bin");
    if !file.exists() && path.join("checkpoint").join("checkpoint.bin").exists() {
        file = path.join("checkpoint").join("checkpoint.bin");
    }
    let b = Bundle::read(&file)?;
    let config = SacConfig::from_toml_str(&String::from_utf8_lossy(b.get("config.toml")?), &file)?;
    let info: serde_json::Value = serde_json::from_slice(b.get("info.json")?)
        .map_err(|e| AgentError::Checkpoint(format!("info.json: {e}")))?;
    let dim = |k: &str| {
        info[k]
            .as_u64()
            .map(|v| v as usize)
            .ok_or_else(|| AgentError::Checkpoint(format!("info.json lacks {k}")))
    };
    let learner_cfg = SacConfig {
        compute: Compute::Cpu,
        ..config.clone()
    };
    let fresh = Learner::new(&learner_cfg, dim("obs_dim")?, dim("action_dim")?)?;
    let actor = load_module(fresh.actor, b.get("actor")?, "actor")?;
    Ok((config, PolicySnapshot::from_actor(&actor)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    pub(crate) fn temp_dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("endonav-agent-{tag}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn bundle_round_trip_and_corruption() {
        let dir = temp_dir("bundle");
        let p = dir.join("c.bin");
        let mut b = Bundle::default();
        b.put("a", vec![1, 2, 3]);
        b.put("empty", vec![]);
        b.put("big", (0..100_000u32).map(|i| i as u8).collect());
        b.write_atomic(&p).unwrap();
        assert!(!dir.join("c.bin.tmp").exists());
        let back = Bundle::read(&p).unwrap();
        assert_eq!(back, b);
        assert!(back
            .get("missing")
            .unwrap_err()
            .to_string()
            .contains("missing"));
        let bytes = fs::read(&p).unwrap();
        fs::write(&p, &bytes[..bytes.len() - 10]).unwrap();
        assert!(Bundle::read(&p).is_err());
        fs::write(&p, b"garbage!").unwrap();
        assert!(Bundle::read(&p).is_err());
        fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn rng_state_restores_the_exact_stream_position() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        rng.set_stream(3);
        for _ in 0..17 {
            rng.next_u32();
        }
        let state = RngState::of(&rng);
        let json = serde_json::to_string(&state).unwrap();
        let mut back = serde_json::from_str::<RngState>(&json)
            .unwrap()
            .restore()
            .unwrap();
        for _ in 0..100 {
            assert_eq!(rng.next_u64(), back.next_u64());
        }
    }
}

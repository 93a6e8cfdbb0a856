//! Checkpoint files: a small named-section container, written atomically, and the policy
//! files of `best/` ([`save_policy`], [`load_policy`]). The trainer's resumable checkpoint is
//! in `resume.rs`.
//!
//! Why one file: a checkpoint has several parts (networks, optimiser states, replay, counters,
//! RNG states) that must change together. They are written into `checkpoint.bin.tmp`, synced
//! and renamed over `checkpoint.bin` in one step, so a crash leaves either the old or the new
//! checkpoint, never a mix. A CRC-32 of everything before it closes the file (format
//! `ENCKPT02`), so a truncated or bit-flipped checkpoint is refused, never loaded; files of
//! the earlier format `ENCKPT01` (no checksum) still read. Network and optimiser sections hold burn's own record bytes
//! (burnpack); the rest is JSON (scalars) or little-endian binary (arrays, exact f32 bits).

use std::collections::BTreeMap;
use std::fs;
use std::path::Path;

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

const MAGIC: &[u8; 8] = b"ENCKPT02";
/// The format before checksums: read, never written.
const MAGIC_V1: &[u8; 8] = b"ENCKPT01";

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

    /// The file's bytes: magic, section count, (name length, name, length, bytes)…, then the
    /// CRC-32 of all of it (little-endian u32).
    fn encode(&self) -> Vec<u8> {
        let size: usize = self
            .sections
            .iter()
            .map(|(n, b)| 16 + n.len() + b.len())
            .sum();
        let mut out = Vec::with_capacity(20 + size);
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&(self.sections.len() as u64).to_le_bytes());
        for (name, bytes) in &self.sections {
            out.extend_from_slice(&(name.len() as u64).to_le_bytes());
            out.extend_from_slice(name.as_bytes());
            out.extend_from_slice(&(bytes.len() as u64).to_le_bytes());
            out.extend_from_slice(bytes);
        }
        let crc = crc32fast::hash(&out);
        out.extend_from_slice(&crc.to_le_bytes());
        out
    }

    /// Writes the bundle to `path` crash-safely (temporary file, fsync, rename, folder sync).
    pub fn write_atomic(&self, path: &Path) -> Result<(), AgentError> {
        crate::fsutil::write_atomic(path, &self.encode())
    }

    /// Reads a bundle written by [`Bundle::write_atomic`], refusing a file whose checksum,
    /// sizes or magic do not match (the error names the file and what is wrong).
    pub fn read(path: &Path) -> Result<Self, AgentError> {
        let data = fs::read(path).map_err(|e| AgentError::io(path, e))?;
        let bad = |what: &str| AgentError::Checkpoint(format!("{}: {what}", path.display()));
        let body = match data.get(..8) {
            Some(m) if m == MAGIC => {
                if data.len() < 20 {
                    return Err(bad("truncated"));
                }
                let (body, crc) = data.split_at(data.len() - 4);
                let stored = u32::from_le_bytes([crc[0], crc[1], crc[2], crc[3]]);
                if crc32fast::hash(body) != stored {
                    return Err(bad(
                        "checksum mismatch: the file is truncated or corrupted (not loaded)",
                    ));
                }
                body
            }
            Some(m) if m == MAGIC_V1 => &data[..],
            Some(_) => return Err(bad("not an endonav checkpoint (bad magic)")),
            None => return Err(bad("too short")),
        };
        let mut at = 8usize;
        let u64_at = |at: &mut usize| -> Result<u64, AgentError> {
            let b = body.get(*at..*at + 8).ok_or_else(|| bad("truncated"))?;
            *at += 8;
            Ok(u64::from_le_bytes(b.try_into().expect("8 bytes")))
        };
        let n = u64_at(&mut at)?;
        let mut bundle = Bundle::default();
        for _ in 0..n {
            let len = u64_at(&mut at)? as usize;
            if len > 4096 {
                return Err(bad("corrupt section name"));
            }
            let name = body.get(at..at + len).ok_or_else(|| bad("truncated"))?;
            at += len;
            let name =
                String::from_utf8(name.to_vec()).map_err(|_| bad("section name is not UTF-8"))?;
            let len = u64_at(&mut at)?;
            let end = usize::try_from(len)
                .ok()
                .and_then(|l| at.checked_add(l))
                .filter(|&e| e <= body.len())
                .ok_or_else(|| bad(&format!("section `{name}` truncated")))?;
            bundle.sections.insert(name, body[at..end].to_vec());
            at = end;
        }
        if at != body.len() {
            return Err(bad("trailing bytes after the last section"));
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
    crate::fsutil::write_atomic(&dir.join("config.toml"), config.to_toml().as_bytes())
}

/// Loads the policy of a checkpoint folder (`best/`, `checkpoint/`, or a run folder, which
/// means its `checkpoint/`), with the configuration it was trained with.
pub fn load_policy(path: &Path) -> Result<(SacConfig, PolicySnapshot), AgentError> {
    let mut file = path.join("checkpoint.bin");
    if !file.exists() && path.join("checkpoint").join("checkpoint.bin").exists() {
        file = path.join("checkpoint").join("checkpoint.bin");
    }
    let b = Bundle::read(&file)?;
    in_file(&file, policy_of(&b, &file))
}

/// Names `file` in a checkpoint error about one of its sections (which names only the
/// section), so every error of a reader says which file was wrong.
pub(crate) fn in_file<T>(file: &Path, r: Result<T, AgentError>) -> Result<T, AgentError> {
    r.map_err(|e| match e {
        AgentError::Checkpoint(m) if !m.contains(&*file.to_string_lossy()) => {
            AgentError::Checkpoint(format!("{}: {m}", file.display()))
        }
        other => other,
    })
}

fn policy_of(b: &Bundle, file: &Path) -> Result<(SacConfig, PolicySnapshot), AgentError> {
    let config = SacConfig::from_toml_str(&String::from_utf8_lossy(b.get("config.toml")?), file)?;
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

    pub(crate) fn temp_dir(tag: &str) -> std::path::PathBuf {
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
        // A single flipped bit anywhere fails the checksum.
        for at in [9, bytes.len() / 2, bytes.len() - 1] {
            let mut flipped = bytes.clone();
            flipped[at] ^= 0x04;
            fs::write(&p, &flipped).unwrap();
            let e = Bundle::read(&p).unwrap_err().to_string();
            assert!(e.contains("c.bin"), "{e}");
        }
        // The earlier format (no checksum) still reads.
        let mut v1 = bytes[..bytes.len() - 4].to_vec();
        v1[..8].copy_from_slice(MAGIC_V1);
        fs::write(&p, &v1).unwrap();
        assert_eq!(Bundle::read(&p).unwrap(), b);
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

//! The WebSocket protocol: JSON text frames, one object each, tagged by `"type"`.
//!
//! Client → server ([`ClientMsg`]): `watch`, `teleop`, `replay`, `pause`, `step`, `speed`,
//! `keys`, `stop`, `list`. Server → client ([`ServerMsg`]): `welcome` on connecting, then
//! `listing`, `scene` (the lumen picture of a case and how to project onto it), `episode`
//! (an episode starts), `frames` (one or more steps), `end` (outcome, metrics, the file a
//! tele-operated episode was recorded to), `replay` (a whole recorded episode), `status`,
//! and `error` (`code` + `message`) for every refused message. docs/viewer.md has the
//! fields. Unknown fields and types are refused, so a typo is an error frame, not a
//! silently ignored setting.

use anatomy::Side;
use serde::{Deserialize, Serialize};

use crate::files::Root;
use crate::teleop::Key;

/// Version of this protocol, sent in `welcome`.
pub const PROTOCOL_VERSION: u32 = 1;

/// Which episode to run: the evaluation schedule's episode `episode` of case `case`
/// (sides alternate, targets cycle, rotations from the seed: the same episode `endonav
/// eval` runs as that case's episode number `episode`), optionally with another side or
/// target.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpisodePick {
    /// Case index into the offered cases.
    pub case: usize,
    /// Episode number within the case's schedule. Default: 0.
    #[serde(default)]
    pub episode: usize,
    /// Base seed of the schedule. Default: 0 (as `endonav eval`).
    #[serde(default)]
    pub seed: u64,
    /// Replace the schedule's side.
    #[serde(default)]
    pub side: Option<Side>,
    /// Replace the schedule's target (0 = most proximal on the M1).
    #[serde(default)]
    pub target: Option<usize>,
}

/// A client message.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum ClientMsg {
    /// Watch a controller run an episode.
    Watch {
        /// The episode.
        pick: EpisodePick,
        /// A scripted controller (`expert`, `random`, `push`) or `policy`.
        controller: String,
        /// With `policy`: the checkpoint folder, relative to the runs folder.
        #[serde(default)]
        checkpoint: Option<String>,
        /// Playback speed: a multiple of real time; `null` = as fast as the simulator runs.
        #[serde(default = "one")]
        speed: Option<f64>,
    },
    /// Drive both devices by keyboard (real time).
    Teleop {
        /// The episode.
        pick: EpisodePick,
        /// Record finished episodes that failed too (successes are always recorded).
        #[serde(default)]
        keep_failures: bool,
        /// Record at all. Default: true.
        #[serde(default = "yes")]
        record: bool,
    },
    /// Load a recorded episode for replay.
    Replay {
        /// The folder the path is relative to.
        root: Root,
        /// A demonstration set (folder) or an episode file (`eval --episodes-out`).
        path: String,
        /// Which episode of it (0-based).
        #[serde(default)]
        episode: usize,
        /// For episode files run by a policy (`sac`): its checkpoint folder (runs-relative).
        #[serde(default)]
        checkpoint: Option<String>,
    },
    /// Pause or resume the running episode.
    Pause {
        /// Paused?
        paused: bool,
    },
    /// One control step of the running episode (while paused).
    Step,
    /// Change the playback speed of a watched episode (`null`: as fast as possible).
    Speed {
        /// A multiple of real time, in (0, 1000].
        factor: Option<f64>,
    },
    /// The keys now held (tele-operation).
    Keys {
        /// The held keys (at most 8).
        held: Vec<Key>,
    },
    /// End the running episode without recording it.
    Stop,
    /// List the openable files again.
    List,
}

fn one() -> Option<f64> {
    Some(1.0)
}

fn yes() -> bool {
    true
}

/// A projection panel of a scene picture: patient mm → picture px is
/// `x = cx + (p·right − center_mm[0])·px_per_mm`, `y = cy − (p·up − center_mm[1])·px_per_mm`
/// with (cx, cy) the centre of `rect_px`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PanelInfo {
    /// "AP", "lateral", …
    pub name: String,
    /// Image x' axis in patient coordinates (LPS, unit).
    pub right: [f64; 3],
    /// Image y' axis in patient coordinates (LPS, unit).
    pub up: [f64; 3],
    /// Detector point at the panel's centre, mm.
    pub center_mm: [f64; 2],
    /// Scale, px per mm.
    pub px_per_mm: f64,
    /// The panel in the picture: x, y, width, height, px.
    pub rect_px: [f64; 4],
}

/// Where the devices start on one side, and its targets.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SideInfo {
    /// The side.
    pub side: Side,
    /// The insertion point (guide catheter tip), mm.
    pub insertion_mm: [f64; 3],
    /// The ten MCA targets, mm.
    pub targets_mm: Vec<[f64; 3]>,
}

/// A case as the page draws it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SceneInfo {
    /// Case index.
    pub case: usize,
    /// Its report key.
    pub key: String,
    /// Its name.
    pub name: String,
    /// The lumen picture (PNG) URL on this server.
    pub image: String,
    /// Picture size, px.
    pub width_px: u32,
    /// Picture size, px.
    pub height_px: u32,
    /// The panels, left to right (AP, lateral).
    pub panels: Vec<PanelInfo>,
    /// The navigable sides.
    pub sides: Vec<SideInfo>,
}

/// One case of the picker.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CaseInfo {
    /// Index (what `case` fields name).
    pub index: usize,
    /// Report key.
    pub key: String,
    /// Name.
    pub name: String,
    /// Built-in name or file, as given.
    pub source: String,
    /// Sides with an insertion point.
    pub sides: Vec<Side>,
    /// Targets per side.
    pub targets: usize,
}

/// One key of the legend.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct KeyInfo {
    /// Protocol name.
    pub key: Key,
    /// The keyboard key.
    pub label: &'static str,
    /// What it does.
    pub action: &'static str,
}

/// One step of an episode as the page shows it. Device shapes (tip first, `[x, y, z]`
/// flattened, mm, 0.01 mm resolution) may be left out of all but the newest frame of a
/// `frames` batch.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Frame {
    /// Step (0 = reset).
    pub t: usize,
    /// Simulated time, s.
    pub time_s: f64,
    /// Catheter centerline, tip first, flattened xyz, mm.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub catheter_mm: Option<Vec<f64>>,
    /// Guidewire centerline, tip first, flattened xyz, mm.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub guidewire_mm: Option<Vec<f64>>,
    /// Guidewire tip, mm.
    pub tip_mm: [f64; 3],
    /// Guidewire tip force reading, N.
    pub tip_force_n: f64,
    /// Largest guidewire tip force over the step's substeps, N.
    pub tip_force_max_n: f64,
    /// Path length from the guidewire tip to the target along the centerlines, mm.
    pub path_length_mm: f64,
    /// The step's reward (`null` at reset).
    pub reward: Option<f64>,
    /// Sum of rewards so far.
    pub episode_return: f64,
    /// The action that led here (normalised; `null` at reset).
    pub action: Option<[f64; 4]>,
    /// Inserted lengths (catheter, guidewire), mm (`null` in replays of files).
    pub inserted_mm: Option<[f64; 2]>,
    /// Proximal rotations (catheter, guidewire), degrees (`null` in replays of files).
    pub rotation_deg: Option<[f64; 2]>,
    /// The guidewire tip is in a branch off the route.
    pub wrong_branch: bool,
}

/// How an episode ended.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Outcome {
    /// The target was reached.
    pub success: bool,
    /// "success", "time limit", "vessel end (guidewire)", "simulator error: …", "stopped".
    pub reason: String,
    /// The paper's metrics of the episode (absent when stopped early).
    pub metrics: Option<env::EpisodeMetrics>,
}

/// A server message.
#[derive(Clone, Debug, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ServerMsg {
    /// Sent once on connecting.
    Welcome {
        /// [`PROTOCOL_VERSION`].
        protocol: u32,
        /// The picker's cases.
        cases: Vec<CaseInfo>,
        /// The case selected first.
        initial_case: usize,
        /// Scripted controllers (`policy` needs a checkpoint).
        controllers: Vec<String>,
        /// The baselines every controller is compared with.
        baselines: Vec<String>,
        /// The key legend.
        keys: Vec<KeyInfo>,
        /// Seconds from pressing a key to full speed.
        ramp_s: f64,
        /// The task in use, as TOML.
        task_toml: String,
        /// Control step, s.
        dt_s: f64,
        /// Step limit.
        max_steps: usize,
        /// Success radius, mm.
        success_radius_mm: f64,
        /// Force threshold of the reward, N (the colour scale's top).
        force_threshold_n: f64,
        /// Where demonstrations are recorded (as given on the command line).
        record_dir: String,
        /// The runs folder (as given).
        runs_dir: String,
        /// Largest client message, bytes.
        max_message_bytes: usize,
    },
    /// What can be opened.
    Listing(crate::files::Listing),
    /// A case's picture.
    Scene(SceneInfo),
    /// An episode starts.
    Episode {
        /// `watch` or `teleop`.
        mode: &'static str,
        /// Who acts (`expert`, …, `policy:<path>`, `keyboard`).
        controller: String,
        /// Case index.
        case: usize,
        /// Case report key.
        case_key: String,
        /// The episode.
        spec: env::EpisodeSpec,
        /// Episode number in the schedule.
        episode: usize,
        /// The episode's seed.
        seed: u64,
        /// Target, mm.
        target_mm: [f64; 3],
        /// Initial path length, mm.
        initial_path_length_mm: f64,
        /// Speed (multiple of real time; `null` = as fast as possible).
        speed: Option<f64>,
        /// Paused at start.
        paused: bool,
    },
    /// Steps of the running episode.
    Frames {
        /// The frames, oldest first.
        frames: Vec<Frame>,
    },
    /// The running episode ended.
    End {
        /// How.
        outcome: Outcome,
        /// The recorded episode file, relative to the record folder (tele-operation).
        recorded: Option<String>,
        /// Why it was not recorded, when it was not.
        note: Option<String>,
    },
    /// A whole recorded episode.
    Replay {
        /// The folder.
        root: Root,
        /// The file or set.
        path: String,
        /// Which episode.
        episode: usize,
        /// How many the file or set holds.
        episodes: usize,
        /// Who ran it.
        controller: String,
        /// Case index.
        case: usize,
        /// Target, mm.
        target_mm: [f64; 3],
        /// `full` (device shapes re-simulated) or `tracking` (the file's three tracking
        /// points per device).
        shapes: &'static str,
        /// How the replay relates to the file (re-simulated exactly, or not).
        note: String,
        /// Every state, t = 0 first.
        frames: Vec<Frame>,
        /// How it ended.
        outcome: Outcome,
    },
    /// Pause state and speed.
    Status {
        /// Paused?
        paused: bool,
        /// Speed (`null` = as fast as possible).
        speed: Option<f64>,
    },
    /// A refused message or a failed request; the connection stays open.
    Error {
        /// `malformed`, `too_large`, `too_frequent`, `binary`, `bad_request`, `busy`,
        /// `sim_error`, `not_found`.
        code: &'static str,
        /// What was wrong.
        message: String,
    },
}

impl ServerMsg {
    /// An error frame.
    pub fn error(code: &'static str, message: impl Into<String>) -> Self {
        ServerMsg::Error {
            code,
            message: message.into(),
        }
    }

    /// The JSON text.
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).unwrap_or_else(|e| {
            format!("{{\"type\":\"error\",\"code\":\"internal\",\"message\":\"{e}\"}}")
        })
    }
}

/// Parse one client text frame: JSON of a known type with known fields only.
pub fn parse_client(text: &str) -> Result<ClientMsg, String> {
    serde_json::from_str(text).map_err(|e| format!("not a valid message: {e}"))
}

/// Round to 0.01 (mm or degrees): what the page can show, and a third of the JSON.
pub fn round2(x: f64) -> f64 {
    (x * 100.0).round() / 100.0
}

/// A polyline, flattened and rounded to 0.01 mm.
pub fn flat_mm(points: &[glam::DVec3]) -> Vec<f64> {
    points
        .iter()
        .flat_map(|p| [round2(p.x), round2(p.y), round2(p.z)])
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn client_messages_parse_and_typos_are_refused() {
        let m = parse_client(
            r#"{"type":"watch","pick":{"case":2},"controller":"expert","speed":null}"#,
        )
        .unwrap();
        assert_eq!(
            m,
            ClientMsg::Watch {
                pick: EpisodePick {
                    case: 2,
                    ..EpisodePick::default()
                },
                controller: "expert".into(),
                checkpoint: None,
                speed: None
            }
        );
        let m = parse_client(r#"{"type":"watch","pick":{"case":0},"controller":"push"}"#).unwrap();
        assert!(matches!(m, ClientMsg::Watch { speed: Some(s), .. } if s == 1.0));
        let m = parse_client(r#"{"type":"keys","held":["wire_push","cath_rotate_neg"]}"#).unwrap();
        assert_eq!(
            m,
            ClientMsg::Keys {
                held: vec![Key::WirePush, Key::CathRotateNeg]
            }
        );
        assert_eq!(parse_client(r#"{"type":"step"}"#).unwrap(), ClientMsg::Step);
        for bad in [
            "",
            "{",
            "[]",
            r#"{"type":"launch"}"#,
            r#"{"type":"watch","pick":{"case":0},"controller":"expert","sped":2}"#,
            r#"{"type":"watch","pick":{"case":0,"sid":"left"},"controller":"expert"}"#,
            r#"{"type":"keys","held":["jump"]}"#,
            r#"{"type":"pause"}"#,
            r#"{"type":"teleop","pick":{"case":-1}}"#,
            r#"{"type":"replay","root":"etc","path":"x"}"#,
        ] {
            assert!(parse_client(bad).is_err(), "{bad:?} was accepted");
        }
    }

    #[test]
    fn shapes_are_rounded_to_a_hundredth_of_a_millimetre() {
        let v = flat_mm(&[glam::DVec3::new(1.23456, -0.005, 100.0)]);
        assert_eq!(v, vec![1.23, -0.01, 100.0]);
        let text = ServerMsg::error("malformed", "x").to_json();
        assert_eq!(text, r#"{"type":"error","code":"malformed","message":"x"}"#);
    }
}

//! Replays: a recorded episode loaded whole, for the page to play, pause, step and scrub.
//!
//! Two sources, shown as faithfully as each allows:
//! - a **demonstration set** (`demo record`, keyboard recordings): its files hold three
//!   tracking points per device per step (not whole device shapes), so the page shows
//!   those, the tip's path and the recorded forces, path lengths and rewards, unchanged;
//! - an **episode file** (`eval --episodes-out`): each line names the controller, the
//!   episode (side, target, initial rotations) and its seed but holds no trajectory, so
//!   the episode is *re-simulated* with this server's task and the same controller seed
//!   stream as `eval`, which gives whole device shapes; the replay says whether the
//!   re-simulated metrics equal the file's (they do when the task and version match).

use env::{read_demonstrations, CaseSet, DemoStep};

use crate::episode::{self, outcome, Live};
use crate::error::{Result, ViewerError};
use crate::files::{self, Root};
use crate::protocol::{flat_mm, round2, Frame, Outcome, ServerMsg};
use crate::shared::Shared;

/// Load episode `k` of `path` (relative to `root`): the case index it runs on and the
/// `replay` message.
pub(crate) fn load(
    shared: &Shared,
    root: Root,
    path: &str,
    k: usize,
    checkpoint: Option<&str>,
) -> Result<(usize, ServerMsg)> {
    let full = files::resolve(shared.root_dir(root), path)?;
    if full.is_dir() {
        demonstration(shared, root, path, &full, k)
    } else {
        episode_line(shared, root, path, &full, k, checkpoint)
    }
}

/// The offered case named `name`, preferring one whose source is among `sources`.
fn find_case(cases: &CaseSet, name: &str, sources: &[String]) -> Result<usize> {
    let named: Vec<usize> = (0..cases.len())
        .filter(|&i| cases.get(i).is_some_and(|c| c.case.name == name))
        .collect();
    named
        .iter()
        .copied()
        .find(|&i| sources.contains(&cases.sources()[i]))
        .or(named.first().copied())
        .ok_or_else(|| {
            ViewerError::request(format!(
                "the episode ran on case '{name}', which this server does not offer: start \
                 `endonav serve` with `--case <its case file>`"
            ))
        })
}

fn demonstration(
    shared: &Shared,
    root: Root,
    rel: &str,
    dir: &std::path::Path,
    k: usize,
) -> Result<(usize, ServerMsg)> {
    let d = read_demonstrations(dir)?;
    let n = d.episodes.len();
    let ep = d.episodes.get(k).ok_or_else(|| {
        ViewerError::request(format!(
            "{rel} holds {n} episodes; episode {k} does not exist"
        ))
    })?;
    let case = find_case(&shared.cases, &ep.meta.case, &d.manifest.env.cases)?;
    let dt = d.manifest.env.dt_s();
    let mut ret = 0.0;
    let frames = ep
        .steps
        .iter()
        .map(|s| {
            ret += s.reward.map_or(0.0, |r| r.total);
            demo_frame(s, dt, ret)
        })
        .collect();
    let t = ep.steps.first().map(|s| s.target_mm).unwrap_or_default();
    let oc = outcome(&ep.meta.metrics, None);
    Ok((
        case,
        ServerMsg::Replay {
            root,
            path: rel.to_string(),
            episode: k,
            episodes: n,
            controller: ep.meta.controller.clone(),
            case,
            target_mm: [t.x, t.y, t.z],
            shapes: "tracking",
            note: format!(
                "demonstration by {} ({} {} target {}): the file holds three tracking points \
                 per device, shown with the tip's path",
                ep.meta.controller,
                ep.meta.case,
                ep.meta.side.letter(),
                ep.meta.target_index
            ),
            frames,
            outcome: oc,
        },
    ))
}

fn demo_frame(s: &DemoStep, dt: f64, ret: f64) -> Frame {
    let tip = s.guidewire_mm[0];
    Frame {
        t: s.t,
        time_s: s.t as f64 * dt,
        catheter_mm: Some(flat_mm(&s.catheter_mm)),
        guidewire_mm: Some(flat_mm(&s.guidewire_mm)),
        tip_mm: [round2(tip.x), round2(tip.y), round2(tip.z)],
        tip_force_n: s.tip_force_n,
        tip_force_max_n: s.tip_force_max_n,
        path_length_mm: s.path_length_mm,
        reward: s.reward.map(|r| r.total),
        episode_return: ret,
        action: s.action,
        inserted_mm: None,
        rotation_deg: None,
        wrong_branch: false,
    }
}

fn episode_line(
    shared: &Shared,
    root: Root,
    rel: &str,
    file: &std::path::Path,
    k: usize,
    checkpoint: Option<&str>,
) -> Result<(usize, ServerMsg)> {
    let (line, n) = files::read_episode_line(file, k)?;
    let case = find_case(
        &shared.cases,
        &line.case,
        std::slice::from_ref(&line.source),
    )?;
    let (mut ctrl, label, params) = episode::controller(shared, &line.controller, checkpoint)
        .map_err(|e| {
            ViewerError::request(format!(
                "episode {k} of {rel} was run by '{}': {e}",
                line.controller
            ))
        })?;
    let params = params.unwrap_or_else(|| shared.task.clone());
    let mut spec = line.spec;
    spec.case_index = case;
    let mut live: Live =
        episode::start_spec(&params, &shared.cases, spec, line.episode, line.seed)?;
    episode::reset_controller(ctrl.as_mut(), line.seed);
    let mut frames = vec![live.frame(None, None)];
    let sim_error = loop {
        let (a, out) = live.step(Some(ctrl.as_mut()), None)?;
        frames.push(live.frame(Some(a), Some(&out)));
        if out.done() {
            break out.info.sim_error.clone();
        }
    };
    let metrics = live
        .env
        .episode_metrics()
        .cloned()
        .ok_or_else(|| ViewerError::request("a finished episode without metrics"))?;
    let same = serde_json::to_value(&metrics).ok().as_ref() == Some(&line.metrics);
    let note = if same {
        format!(
            "episode {} of {} by {label}, re-simulated: the same metrics as the file",
            line.episode, line.case
        )
    } else {
        format!(
            "episode {} of {} by {label}, re-simulated with this server's task: the metrics \
             differ from the file's (it was made with other task settings or another version)",
            line.episode, line.case
        )
    };
    let t = live.reset.target_mm;
    let oc: Outcome = outcome(&metrics, sim_error.as_deref());
    Ok((
        case,
        ServerMsg::Replay {
            root,
            path: rel.to_string(),
            episode: k,
            episodes: n,
            controller: label,
            case,
            target_mm: [t.x, t.y, t.z],
            shapes: "full",
            note,
            frames,
            outcome: oc,
        },
    ))
}

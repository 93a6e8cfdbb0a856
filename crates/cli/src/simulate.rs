//! `endonav simulate`: run a scripted action sequence (or a simple centreline pilot) through
//! the device simulator and write fluoroscopy-like frames (PNG) and an animated GIF.
//!
//! Why: the mechanics are judged by eye — a person watches the wire and the catheter bend,
//! slide and turn into branches, with the guidewire tip force shown by the colour and size
//! of a disc at its tip.
//!
//! The action file is CSV with a header and one control step (1/7.5 s) per row:
//! `guidewire_translation_mm_s,guidewire_rotation_rad_s,catheter_translation_mm_s,catheter_rotation_rad_s`
//! (lines starting with `#` are comments). `--pilot TARGET` instead steers toward target
//! number TARGET of the insertion side (a greedy centreline follower, see [`Pilot`]) and
//! saves the actions it took as `actions.csv`, so that the run can be replayed.
//! `crates/cli/data/vasc01_right_mca_push_rotate.csv` is such a recording: push and rotate
//! into the right distal M1 of vasc01 (`tests/simulate_replay.rs` replays it).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anatomy::render::{
    draw_lumen, draw_polyline_mm, draw_targets, projected_bounds, LumenStyle, Panel, Projection,
};
use anatomy::{CaseLumen, CenterlineLocation, PathGraph, Side};
use anyhow::{bail, Context};
use draw::{draw_colorbar, save_gif, Canvas, Colormap, Rect, Rgb, TextStyle};
use glam::DVec3;
use physics::{Action, Device, DeviceAction, Insertion, Sim, SimParams, StepOutput};

/// Arguments.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Built-in case name (vasc01 … vasc12) or a case JSON file.
    #[arg(long)]
    pub case: String,
    /// CSV of actions, one control step per row (see the command's doc).
    #[arg(long, required_unless_present = "pilot", conflicts_with = "pilot")]
    pub actions: Option<PathBuf>,
    /// Instead of --actions: steer toward this target number (0-based) of the side.
    #[arg(long)]
    pub pilot: Option<usize>,
    /// Control steps the pilot may take.
    #[arg(long, default_value_t = 200)]
    pub pilot_steps: usize,
    /// Output folder (created): frame_NNNN.png, simulation.gif, summary.json.
    #[arg(long)]
    pub out: PathBuf,
    /// Which insertion: right or left ICA.
    #[arg(long, value_enum, default_value_t = SideArg::Right)]
    pub side: SideArg,
    /// Draw every Nth control step.
    #[arg(long, default_value_t = 1)]
    pub every: usize,
    /// Picture width, px (three panels: AP of the whole case, then AP and lateral zoomed on
    /// the distal devices).
    #[arg(long, default_value_t = 1500)]
    pub width_px: u32,
    /// Half-width of the zoomed views, mm (centred on the final distal devices).
    #[arg(long, default_value_t = 25.0)]
    pub zoom_mm: f64,
    /// Tip force at the top of the colour scale, N (the disc is red and largest there).
    #[arg(long, default_value_t = 0.005)]
    pub force_scale_n: f64,
    /// Initial guidewire rotation, rad.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub wire_rotation_rad: f64,
    /// Skip the PNG frames (write only the GIF).
    #[arg(long)]
    pub gif_only: bool,
    /// Task file whose `[physics]` table sets the mechanics (a `preset` and/or any
    /// `SimParams` field, devices by name or in full, docs/devices.md) and whose
    /// `control_rate_hz`, `max_translation_mm_s`, `max_rotation_deg_s` set the drive; the
    /// defaults (the `paper` preset) otherwise. The same file `train` and `eval` take.
    #[arg(long)]
    pub task: Option<PathBuf>,
    /// Replaced by `--task` (physics settings go in its `[physics]` table).
    #[arg(long, hide = true)]
    pub params: Option<PathBuf>,
}

/// The task of `--task` (its physics and drive), refusing the former `--params`.
pub fn load_task(task: Option<&Path>, params: Option<&Path>) -> anyhow::Result<env::EnvParams> {
    if let Some(p) = params {
        bail!(
            "--params is now --task: put the physics settings of {} under a [physics] table \
             of a task file (docs/task.md)",
            p.display()
        );
    }
    crate::common::read_task(task)
}

/// Which insertion point.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum SideArg {
    /// Right ICA.
    Right,
    /// Left ICA.
    Left,
}

impl From<SideArg> for Side {
    fn from(s: SideArg) -> Side {
        match s {
            SideArg::Right => Side::Right,
            SideArg::Left => Side::Left,
        }
    }
}

/// Read an action CSV (see the module doc).
pub fn read_actions(path: &Path) -> anyhow::Result<Vec<Action>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut out = Vec::new();
    let mut header_seen = false;
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        if !header_seen {
            header_seen = true;
            if line.starts_with("guidewire_translation") {
                continue;
            }
        }
        let v: Vec<f64> = line
            .split(',')
            .map(|f| f.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .with_context(|| format!("{}: line {}: not a row of numbers", path.display(), i + 1))?;
        if v.len() != 4 || v.iter().any(|x| !x.is_finite()) {
            bail!("{}: line {}: need 4 finite numbers (wire mm/s, wire rad/s, catheter mm/s, catheter rad/s), got {}", path.display(), i + 1, v.len());
        }
        out.push(Action {
            guidewire: DeviceAction {
                translation_mm_s: v[0],
                rotation_rad_s: v[1],
            },
            catheter: DeviceAction {
                translation_mm_s: v[2],
                rotation_rad_s: v[3],
            },
        });
    }
    if out.is_empty() {
        bail!("{}: no actions", path.display());
    }
    Ok(out)
}

/// Write actions as CSV (the format [`read_actions`] reads).
pub fn write_actions(path: &Path, actions: &[Action]) -> anyhow::Result<()> {
    let mut s = String::from("guidewire_translation_mm_s,guidewire_rotation_rad_s,catheter_translation_mm_s,catheter_rotation_rad_s\n");
    for a in actions {
        s.push_str(&format!(
            "{},{},{},{}\n",
            a.guidewire.translation_mm_s,
            a.guidewire.rotation_rad_s,
            a.catheter.translation_mm_s,
            a.catheter.rotation_rad_s
        ));
    }
    std::fs::write(path, s).with_context(|| format!("writing {}", path.display()))
}

/// A greedy centreline pilot: turns the shaped guidewire tip toward a point a few mm ahead
/// on the shortest centreline path to the target (proportional control of the base
/// rotation on the angle between the tip's bend and the wanted direction, seen along the
/// shaft), pushes when the tip points roughly that way, pulls back a little when it points
/// away, and keeps the catheter 10–25 mm behind the wire tip. It is a test driver for the
/// mechanics (demo sequences, benchmark deployment), not the paper's expert.
pub struct Pilot {
    path: Vec<DVec3>,
    cum: Vec<f64>,
    target: DVec3,
}

impl Pilot {
    /// Plan the centreline path from the insertion point to `target`.
    pub fn new(
        case: &anatomy::Case,
        lumen: &CaseLumen,
        ins: &anatomy::Insertion,
        target: &anatomy::Target,
    ) -> anyhow::Result<Pilot> {
        let graph = PathGraph::new(&case.tree)?;
        let from = lumen.nearest_centerline(ins.point_mm);
        let to = CenterlineLocation::on_branch(&case.tree, target.branch, target.arc_mm)
            .context("target is not on its branch")?;
        let path = graph
            .shortest_path(&from, &to)
            .context("no centreline path from the insertion to the target")?;
        let mut cum = vec![0.0];
        for w in path.points_mm.windows(2) {
            cum.push(cum.last().unwrap() + w[0].distance(w[1]));
        }
        Ok(Pilot {
            path: path.points_mm,
            cum,
            target: target.point_mm,
        })
    }

    /// Arc length along the path of the point nearest `p`, mm.
    fn arc_of(&self, p: DVec3) -> f64 {
        let mut best = (f64::INFINITY, 0.0);
        for (k, w) in self.path.windows(2).enumerate() {
            let ab = w[1] - w[0];
            let t = if ab.length_squared() > 0.0 {
                ((p - w[0]).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let d = p.distance(w[0] + ab * t);
            if d < best.0 {
                best = (d, self.cum[k] + t * ab.length());
            }
        }
        best.1
    }

    fn point_at(&self, arc: f64) -> DVec3 {
        let arc = arc.clamp(0.0, *self.cum.last().unwrap());
        let k = self
            .cum
            .partition_point(|&c| c <= arc)
            .clamp(1, self.path.len() - 1)
            - 1;
        let span = (self.cum[k + 1] - self.cum[k]).max(1e-12);
        self.path[k].lerp(self.path[k + 1], (arc - self.cum[k]) / span)
    }

    /// Distance from the guidewire tip to the target, mm.
    pub fn distance_to_target(&self, sim: &Sim) -> f64 {
        sim.tip_mm(Device::Guidewire).distance(self.target)
    }

    /// The next action.
    pub fn action(&self, sim: &Sim) -> Action {
        let p = sim.drive();
        let dt = p.control_dt_s;
        let tip = sim.tip_mm(Device::Guidewire);
        let lw = sim.inserted_length_mm(Device::Guidewire);
        let lc = sim.inserted_length_mm(Device::Catheter);
        let back = sim.point_along_from_tip(Device::Guidewire, 2.0);
        let shaft = sim.point_along_from_tip(Device::Guidewire, 6.0);
        let t_tip = (tip - back).normalize_or(sim.base_frame()[0]);
        let t_shaft = (back - shaft).normalize_or(t_tip);
        let ahead = self.point_at(self.arc_of(tip) + 4.0);
        let want = (ahead - tip).normalize_or(t_tip);
        // the angle, about the shaft, from the tip's bend to the wanted direction
        let bend = t_tip - t_shaft * t_tip.dot(t_shaft);
        let side = want - t_shaft * want.dot(t_shaft);
        let phi = if bend.length() > 0.05 && side.length() > 0.05 {
            bend.cross(side).dot(t_shaft).atan2(bend.dot(side))
        } else {
            0.0
        };
        let aligned = t_tip.dot(want);
        let near = tip.distance(self.target) < 3.0;
        let rot = (0.8 * phi / dt).clamp(-p.max_rotation_rad_s, p.max_rotation_rad_s);
        let push = if near {
            0.0
        } else if aligned > 0.8 {
            30.0
        } else if aligned > 0.3 {
            12.0
        } else {
            -6.0
        };
        let gap = lw - lc;
        let cath = if gap > 25.0 {
            30.0
        } else if gap > 10.0 {
            10.0
        } else {
            0.0
        };
        Action {
            guidewire: DeviceAction {
                translation_mm_s: push,
                rotation_rad_s: if near { 0.0 } else { rot },
            },
            catheter: DeviceAction {
                translation_mm_s: cath,
                rotation_rad_s: 0.0,
            },
        }
    }
}

/// Set up a simulator at the case's insertion on `side` with the mechanics `params` and the
/// drive of `task` (its control period and speed limits).
pub fn sim_for(
    case: &anatomy::Case,
    side: Side,
    params: SimParams,
    task: &env::EnvParams,
) -> anyhow::Result<(Sim, anatomy::Insertion)> {
    let ins = *case
        .insertion(side)
        .with_context(|| format!("case '{}' has no insertion on the {side:?} side", case.name))?;
    let drive = env::PhysicsSim::drive_limits(task);
    Ok((Sim::new(params, drive, Insertion::from(&ins))?, ins))
}

/// Run it.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    if args.every == 0 {
        bail!("--every must be ≥ 1");
    }
    if !(args.force_scale_n.is_finite() && args.force_scale_n > 0.0) {
        bail!("--force-scale-n must be > 0");
    }
    let case = crate::common::load_case(&args.case)?;
    let side: Side = args.side.into();
    let lumen = CaseLumen::new(&case)?;
    let task = load_task(args.task.as_deref(), args.params.as_deref())?;
    let (mut sim, ins) = sim_for(&case, side, task.physics, &task)?;
    sim.reset(args.wire_rotation_rad, 0.0);
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;

    let pilot = match args.pilot {
        Some(k) => {
            let targets = case.targets_on(side);
            let t = targets.get(k).with_context(|| {
                format!("target {k} does not exist ({} on this side)", targets.len())
            })?;
            Some(Pilot::new(&case, &lumen, &ins, t)?)
        }
        None => None,
    };
    let scripted = match &args.actions {
        Some(p) => read_actions(p)?,
        None => Vec::new(),
    };
    let n_steps = if pilot.is_some() {
        args.pilot_steps
    } else {
        scripted.len()
    };

    let mut kept: Vec<(usize, StepOutput)> = Vec::new();
    let mut taken = Vec::new();
    let mut tip_path: Vec<DVec3> = Vec::new();
    let mut tip_forces: Vec<f64> = Vec::new();
    let mut max_tip_force: f64 = 0.0;
    let mut rejected = 0;
    let t0 = std::time::Instant::now();
    let mut last: Option<(usize, StepOutput)> = None;
    for i in 0..n_steps {
        let a = match &pilot {
            Some(pl) => {
                if pl.distance_to_target(&sim) < 3.0 {
                    break;
                }
                pl.action(&sim)
            }
            None => match scripted.get(i) {
                Some(a) => *a,
                None => break,
            },
        };
        taken.push(a);
        let out = sim
            .step(&lumen, &a)
            .with_context(|| format!("control step {i}"))?;
        rejected += out.stats.rejected_substeps;
        max_tip_force = max_tip_force.max(out.tip_force_max_n);
        tip_path.push(out.guidewire_tip_mm);
        tip_forces.push(out.tip_force_n.length());
        if i % args.every == 0 {
            kept.push((i, out));
        } else {
            last = Some((i, out));
        }
    }
    if let Some(l) = last {
        if kept.last().is_none_or(|k| k.0 < l.0) {
            kept.push(l);
        }
    }
    let elapsed = t0.elapsed().as_secs_f64();
    let Some((_, final_out)) = kept.last() else {
        bail!("no control step was run");
    };
    let layout = Layout::new(&case, final_out, args.width_px, args.zoom_mm)?;
    let mut frames = Vec::with_capacity(kept.len());
    for (i, out) in &kept {
        let n = *i + 1;
        let frame = layout.frame(
            out,
            &tip_path[..n],
            &tip_forces[..n],
            *i,
            args.force_scale_n,
        );
        if !args.gif_only {
            frame.save_png(args.out.join(format!("frame_{:04}.png", frames.len())))?;
        }
        frames.push(frame);
    }
    let gif = args.out.join("simulation.gif");
    save_gif(
        &gif,
        &frames,
        (1000.0 * sim.drive().control_dt_s * args.every as f64) as u32,
    )?;
    if pilot.is_some() {
        write_actions(&args.out.join("actions.csv"), &taken)?;
    }
    let summary = serde_json::json!({
        "case": case.name,
        "side": format!("{side:?}"),
        "control_steps": taken.len(),
        "frames": frames.len(),
        "guidewire_inserted_mm": sim.inserted_length_mm(Device::Guidewire),
        "catheter_inserted_mm": sim.inserted_length_mm(Device::Catheter),
        "guidewire_tip_mm": sim.tip_mm(Device::Guidewire).to_array(),
        "max_tip_force_n": max_tip_force,
        "max_end_of_step_tip_force_n": tip_forces.iter().copied().fold(0.0, f64::max),
        "rejected_substeps": rejected,
        "distance_to_target_mm": pilot.as_ref().map(|p| p.distance_to_target(&sim)),
        "simulation_wall_s": elapsed,
        "physics": task.physics,
        "drive": sim.drive(),
    });
    std::fs::write(
        args.out.join("summary.json"),
        serde_json::to_string_pretty(&summary)?,
    )?;
    println!(
        "{} control steps, {} frames, max tip force {:.2e} N → {}",
        taken.len(),
        frames.len(),
        max_tip_force,
        gif.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// Where the three panels sit and the lumen drawn once under them.
struct Layout {
    base: Canvas,
    panels: Vec<Panel>,
    text_px: f64,
    header_px: f64,
}

impl Layout {
    /// AP of the whole case (narrow), AP and lateral zoomed on the final distal devices.
    fn new(
        case: &anatomy::Case,
        last: &StepOutput,
        width_px: u32,
        zoom_mm: f64,
    ) -> anyhow::Result<Layout> {
        if !(zoom_mm.is_finite() && zoom_mm > 1.0) {
            bail!("--zoom-mm must be > 1 mm");
        }
        let w = width_px.clamp(600, 4000) as f64;
        let text_px = (w / 110.0).clamp(10.0, 18.0);
        let header_px = (text_px * 3.4).round();
        let full_w = (w * 0.24).round();
        let zoom_w = ((w - full_w) / 2.0).floor();
        let h = (zoom_w + header_px).round();
        let mut base = Canvas::new(w as u32, h as u32, Rgb::WHITE)?;
        // The paper's MCA targets (the other sets would crowd the picture).
        let mca: Vec<anatomy::Target> = case
            .targets
            .iter()
            .filter(|t| t.set == anatomy::TargetSet::Mca)
            .copied()
            .collect();
        let ap = Projection::anterior_posterior();
        let lat = Projection::lateral();
        let (lo, hi) = projected_bounds(&case.tree, &ap);
        let m = 5.0;
        let full = Panel::fit(
            ap,
            [lo[0] - m, lo[1] - m],
            [hi[0] + m, hi[1] + m],
            Rect::from_xywh(0.0, header_px, full_w, h - header_px),
        );
        // zoom centre: the middle of the distal 30 mm of the leading device
        let nodes = &last.nodes_mm;
        let lead = last.guidewire_inserted_mm.max(last.catheter_inserted_mm);
        let distal: Vec<DVec3> = nodes
            .iter()
            .zip(&last.node_arc_mm)
            .filter(|(_, s)| **s >= lead - 30.0)
            .map(|(p, _)| *p)
            .collect();
        let centre = if distal.is_empty() {
            nodes[0]
        } else {
            distal.iter().copied().sum::<DVec3>() / distal.len() as f64
        };
        let zoom = |proj: Projection, x0: f64| {
            let c = proj.project(centre);
            Panel::fit(
                proj,
                [c[0] - zoom_mm, c[1] - zoom_mm],
                [c[0] + zoom_mm, c[1] + zoom_mm],
                Rect::from_xywh(x0, header_px, zoom_w, h - header_px),
            )
        };
        let panels = vec![full, zoom(ap, full_w), zoom(lat, full_w + zoom_w)];
        let style = LumenStyle::default();
        let label = TextStyle::new(text_px, Rgb::from_u8(40, 40, 40)).halo(Rgb::WHITE);
        for (k, panel) in panels.iter().enumerate() {
            base.set_clip(Some(panel.rect));
            draw_lumen(&mut base, panel, &case.tree, &style);
            draw_targets(&mut base, panel, &mca);
            base.set_clip(None);
            let name = ["AP (whole case)", "AP (zoom)", "lateral (zoom)"][k];
            base.text([panel.rect.x0 + 6.0, panel.rect.y0 + 4.0], name, &label);
            if k > 0 {
                base.fill_rect(
                    Rect::from_xywh(panel.rect.x0, header_px, 1.0, h - header_px),
                    Rgb::grey(0.6),
                );
            }
        }
        base.fill_rect(
            Rect::from_xywh(0.0, header_px - 1.0, w, 1.0),
            Rgb::grey(0.6),
        );
        let title = format!("{}: guidewire (black), micro-catheter (orange), guidewire tip force (disc: colour and size)", case.name);
        base.text(
            [8.0, 4.0],
            &title,
            &TextStyle::new(text_px * 1.1, Rgb::from_u8(20, 20, 20)),
        );
        Ok(Layout {
            base,
            panels,
            text_px,
            header_px,
        })
    }

    /// One frame: both devices, the tip path coloured by tip force, the tip force disc, a
    /// status line and the colour scale.
    fn frame(
        &self,
        out: &StepOutput,
        tip_path: &[DVec3],
        tip_forces: &[f64],
        step: usize,
        scale_n: f64,
    ) -> Canvas {
        let mut canvas = self.base.clone();
        let wire_c = Rgb::from_u8(15, 15, 20);
        let cath_c = Rgb::from_u8(240, 130, 20);
        let force = out.tip_force_n.length();
        let t = (force / scale_n).clamp(0.0, 1.0);
        for panel in &self.panels {
            canvas.set_clip(Some(panel.rect));
            if tip_path.len() > 1 {
                let cols: Vec<Rgb> = tip_forces
                    .iter()
                    .map(|f| Colormap::GreenRed.at(f / scale_n))
                    .collect();
                draw_polyline_mm(&mut canvas, panel, tip_path, &cols, 1.2);
            }
            let c_px = panel.mm_to_px(0.57).clamp(3.0, 9.0);
            let w_px = (0.45 * c_px).max(1.4);
            if out.catheter_nodes_mm.len() > 1 {
                draw_polyline_mm(
                    &mut canvas,
                    panel,
                    &out.catheter_nodes_mm,
                    &vec![cath_c; out.catheter_nodes_mm.len()],
                    c_px,
                );
            }
            if out.guidewire_nodes_mm.len() > 1 {
                draw_polyline_mm(
                    &mut canvas,
                    panel,
                    &out.guidewire_nodes_mm,
                    &vec![wire_c; out.guidewire_nodes_mm.len()],
                    w_px,
                );
            }
            let r = (1.2 + 6.0 * t) * (panel.mm_to_px(1.0) / 4.0).clamp(0.6, 2.0);
            canvas.disc(
                panel.to_px(out.guidewire_tip_mm),
                r.max(2.0),
                Colormap::GreenRed.at(t),
            );
            canvas.set_clip(None);
        }
        let text = format!(
            "step {step:>3}   t = {:5.2} s   guidewire {:5.1} mm   catheter {:5.1} mm   tip force {:.2} mN (max in step {:.2} mN)",
            (step + 1) as f64 / 7.5,
            out.guidewire_inserted_mm,
            out.catheter_inserted_mm,
            force * 1e3,
            out.tip_force_max_n * 1e3
        );
        let y = self.header_px * 0.52;
        canvas.text(
            [8.0, y],
            &text,
            &TextStyle::new(self.text_px, Rgb::from_u8(30, 30, 30)),
        );
        let w = canvas.width() as f64;
        let bar = Rect::from_xywh(w - 0.26 * w, y, 0.24 * w, self.text_px * 1.2);
        draw_colorbar(
            &mut canvas,
            bar,
            Colormap::GreenRed,
            0.0,
            scale_n * 1e3,
            "mN",
            &TextStyle::new(self.text_px * 0.9, Rgb::from_u8(30, 30, 30)),
        );
        canvas
    }
}

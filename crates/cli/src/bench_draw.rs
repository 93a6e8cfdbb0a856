//! `endonav bench draw`: how long the pictures take to draw, one thread.
//!
//! Why a command: the figures BENCHMARKS.md records are whole pictures as users get them
//! (`anatomy render`, `eval --render`, a `simulate`/Python frame, a learning curve), not
//! single primitives. Each picture is drawn `--reps` times after one untimed warm-up; the
//! median wall time and the mean thread CPU time (total over the repetitions, robust on a
//! shared machine) are printed.
//!
//! Pictures, all on built-in `vasc01`:
//! - `case`: `render_case` with the defaults (1600 px, AP | lateral, labels, markers).
//! - `episode`: `env::episode_picture` (900 px) of a kinematic (stub) episode up the right ICA.
//! - `frame`: one overlay frame on a cached 900 px background, as `simulate` and the Python
//!   `render()` draw it: a 150-node device, a 200-point force-coloured tip trail, discs, a
//!   ring, a status line and a colour bar.
//! - `curve`: the learning-curve picture (900 × 540 px, 40 evaluations).
//! - `png`: encoding the `case` picture as PNG.
//! - `gif`: encoding 10 `frame` pictures as an animated GIF.
//!
//! `--out DIR` also writes the pictures, to compare them by eye before and after a change.

use std::process::ExitCode;
use std::sync::Arc;
use std::time::Instant;

use anatomy::render::{draw_polyline_mm, draw_trajectory_mm, render_case, RenderOptions};
use anatomy::{builtin_case, Artery, Side};
use anyhow::{bail, Result};
use draw::{draw_colorbar, save_gif, Anchor, Canvas, Colormap, Rect, Rgb, TextStyle};
use env::{run_episode, CaseSet, Env, EnvParams, PushOnly, StubParams, StubSim};
use glam::DVec3;

/// Arguments of `endonav bench draw`.
#[derive(clap::Args, Debug)]
pub struct DrawArgs {
    /// Timed repetitions per picture (after one untimed warm-up).
    #[arg(long, default_value_t = 20)]
    pub reps: usize,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Also write the pictures (case.png, episode.png, frame.png, curve.png) to this folder,
    /// to compare them by eye.
    #[arg(long)]
    pub out: Option<std::path::PathBuf>,
    /// Draw the curve from this run's `metrics.csv` instead of 40 made-up evaluations.
    #[arg(long)]
    pub metrics: Option<std::path::PathBuf>,
}

/// Run `endonav bench draw`.
pub fn run(a: DrawArgs) -> Result<ExitCode> {
    if a.reps == 0 {
        bail!("--reps must be ≥ 1");
    }
    let case = builtin_case("vasc01")?;
    let route: Vec<DVec3> = case
        .tree
        .branches
        .iter()
        .find(|b| b.label.artery == Artery::Ica && b.label.side == Some(Side::Right))
        .map(|b| b.points_mm.clone())
        .unwrap_or_default();
    let params = EnvParams {
        cases: vec!["vasc01".into()],
        ..EnvParams::default()
    };
    let cases = Arc::new(CaseSet::load(&params.cases)?);
    let stub = StubSim::new(StubParams {
        routes_mm: vec![route.clone()],
        ..StubParams::default()
    });
    let mut env = Env::new(params.clone(), cases, stub)?;
    let log = run_episode(&mut env, &mut PushOnly::default(), None, 3)?;
    let one_panel = RenderOptions {
        width_px: 900,
        projections: vec![params.projection.to_projection()],
        markers: false,
        title: Some("vasc01 R target 3".into()),
        ..RenderOptions::default()
    };
    let background = render_case(&case, &one_panel)?;
    let device: Vec<DVec3> = resample(&route, 150);
    let trail: Vec<DVec3> = resample(&route, 200);
    let forces: Vec<f64> = (0..trail.len()).map(|i| 0.002 * (i % 37) as f64).collect();
    let frame = || {
        let mut c = background.canvas.clone();
        let p = background.panels[0];
        let green = Rgb::new(0.1, 0.6, 0.2);
        let t = p.to_px(*route.last().unwrap_or(&DVec3::ZERO));
        c.ring(t, 8.0, 2.0, green);
        c.disc(t, 2.5, green);
        draw_trajectory_mm(
            &mut c,
            &p,
            &trail,
            &forces,
            Colormap::GreenRed,
            0.0,
            0.07,
            1.5,
        );
        let wire = Rgb::new(0.08, 0.08, 0.08);
        draw_polyline_mm(&mut c, &p, &device, &vec![wire; device.len()], 2.0);
        c.disc(p.to_px(device[device.len() - 1]), 2.5, wire);
        c.text(
            [8.0, 8.0],
            "step  57   t =  7.73 s   guidewire 123.4 mm   tip force 12.30 mN",
            &TextStyle::new(12.0, Rgb::grey(0.1)),
        );
        let bar = Rect::from_xywh(600.0, 30.0, 250.0, 12.0);
        let st = TextStyle::new(11.0, Rgb::BLACK).anchor(Anchor::Left);
        draw_colorbar(&mut c, bar, Colormap::GreenRed, 0.0, 70.0, "mN", &st);
        c
    };
    let curve_pts: Vec<(f64, f64)> = match &a.metrics {
        Some(csv) => crate::curve::read_success(csv)?,
        None => (0..40)
            .map(|i| (i as f64 * 5000.0, (i as f64 / 40.0).powf(0.7)))
            .collect(),
    };
    let case_pic = render_case(&case, &RenderOptions::default())?;
    let frames: Vec<Canvas> = (0..10).map(|_| frame()).collect();
    if let Some(out) = &a.out {
        std::fs::create_dir_all(out)?;
        case_pic.canvas.save_png(out.join("case.png"))?;
        env::episode_picture(&case, &params, &log, 900)?.save_png(out.join("episode.png"))?;
        frames[0].save_png(out.join("frame.png"))?;
        crate::curve::picture(&curve_pts, "exp1-vasc01-r1")?.save_png(out.join("curve.png"))?;
    }
    let dir = std::env::temp_dir().join(format!("endonav-bench-draw-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;

    let mut rows: Vec<(&str, String, Timing)> = Vec::new();
    rows.push((
        "case",
        format!(
            "{}×{} px",
            case_pic.canvas.width(),
            case_pic.canvas.height()
        ),
        time(a.reps, || {
            render_case(&case, &RenderOptions::default()).map(|_| ())?;
            Ok(())
        })?,
    ));
    rows.push((
        "episode",
        "900 px wide".into(),
        time(a.reps, || {
            env::episode_picture(&case, &params, &log, 900)?;
            Ok(())
        })?,
    ));
    rows.push((
        "frame",
        format!(
            "{}×{} px",
            background.canvas.width(),
            background.canvas.height()
        ),
        time(a.reps, || {
            std::hint::black_box(frame());
            Ok(())
        })?,
    ));
    rows.push((
        "curve",
        "900×540 px".into(),
        time(a.reps, || {
            std::hint::black_box(crate::curve::picture(&curve_pts, "bench")?);
            Ok(())
        })?,
    ));
    let png = dir.join("case.png");
    rows.push((
        "png",
        "the case picture".into(),
        time(a.reps, || {
            case_pic.canvas.save_png(&png)?;
            Ok(())
        })?,
    ));
    let gif = dir.join("frames.gif");
    rows.push((
        "gif",
        "10 frames".into(),
        time(a.reps.div_ceil(4), || {
            save_gif(&gif, &frames, 133)?;
            Ok(())
        })?,
    ));
    let _ = std::fs::remove_dir_all(&dir);

    if a.json {
        let obj: serde_json::Map<String, serde_json::Value> = rows
            .iter()
            .map(|(name, size, t)| {
                (
                    name.to_string(),
                    serde_json::json!({"size": size, "wall_ms": t.wall_ms, "cpu_ms": t.cpu_ms}),
                )
            })
            .collect();
        println!("{}", serde_json::to_string_pretty(&obj)?);
    } else {
        println!("picture   size            wall ms (median)   thread CPU ms (mean)");
        for (name, size, t) in &rows {
            println!(
                "{name:<9} {size:<15} {:>16.2}   {:>22}",
                t.wall_ms,
                t.cpu_ms.map_or("-".into(), |c| format!("{c:.2}"))
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Median wall time and mean thread CPU time of one call, ms.
struct Timing {
    wall_ms: f64,
    cpu_ms: Option<f64>,
}

fn time(reps: usize, mut f: impl FnMut() -> Result<()>) -> Result<Timing> {
    f()?;
    let mut wall = Vec::with_capacity(reps);
    let c0 = crate::bench::thread_cpu_s();
    for _ in 0..reps {
        let t0 = Instant::now();
        f()?;
        wall.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    // The scheduler's CPU account is only exact over many calls: total / reps.
    let cpu_ms = match (c0, crate::bench::thread_cpu_s()) {
        (Some(a), Some(b)) => Some((b - a) * 1e3 / reps as f64),
        _ => None,
    };
    Ok(Timing {
        wall_ms: median(&mut wall),
        cpu_ms,
    })
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// `n` points evenly spaced by index along a polyline (linear interpolation).
fn resample(pts: &[DVec3], n: usize) -> Vec<DVec3> {
    if pts.len() < 2 {
        return vec![pts.first().copied().unwrap_or(DVec3::ZERO); n.max(1)];
    }
    (0..n)
        .map(|i| {
            let u = i as f64 / (n - 1).max(1) as f64 * (pts.len() - 1) as f64;
            let k = (u.floor() as usize).min(pts.len() - 2);
            pts[k].lerp(pts[k + 1], u - k as f64)
        })
        .collect()
}

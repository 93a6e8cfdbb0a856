//! The experiment report's Fig. 4-style picture: evaluation success against exploration
//! steps, one colour per reward (every seed thin, the mean over seeds thick), and each
//! baseline's success on the same evaluation episodes as a dashed horizontal line, so a
//! reader sees at a glance whether a policy learned anything beyond pushing.

use std::collections::BTreeMap;
use std::path::Path;

use agent::experiment::{Analysis, ExperimentSpec};
use anyhow::{Context, Result};
use draw::{Anchor, Canvas, Rect, Rgb, TextStyle};

/// Reward colours (Okabe–Ito palette, readable with colour-vision deficiencies).
const REWARD_COLOURS: [Rgb; 6] = [
    Rgb::new(0.00, 0.45, 0.70),
    Rgb::new(0.84, 0.37, 0.00),
    Rgb::new(0.00, 0.62, 0.45),
    Rgb::new(0.80, 0.47, 0.65),
    Rgb::new(0.34, 0.71, 0.91),
    Rgb::new(0.90, 0.62, 0.00),
];

/// Baseline line colours (greys of increasing darkness).
const BASELINE_COLOURS: [Rgb; 3] = [Rgb::grey(0.15), Rgb::grey(0.45), Rgb::grey(0.65)];

/// Draws the picture to `out_png` (written through a temporary file and a rename).
pub fn draw_success(spec: &ExperimentSpec, a: &Analysis, out_png: &Path) -> Result<()> {
    let c = picture(spec, a)?;
    let tmp = out_png.with_extension("png.tmp");
    c.save_png(&tmp)?;
    std::fs::rename(&tmp, out_png).with_context(|| format!("writing {}", out_png.display()))?;
    Ok(())
}

/// The picture, 1000 × 600 px.
fn picture(spec: &ExperimentSpec, a: &Analysis) -> Result<Canvas> {
    let (w, h) = (1000u32, 600u32);
    let mut c = Canvas::new(w, h, Rgb::WHITE)?;
    let plot = Rect::from_xywh(90.0, 60.0, f64::from(w) - 280.0, f64::from(h) - 130.0);
    let axis = Rgb::grey(0.2);
    let grid = Rgb::grey(0.88);
    let max_steps = a
        .curves
        .iter()
        .flat_map(|(_, _, pts)| pts.iter().map(|p| p.0 as f64))
        .fold(spec.learner.total_steps as f64, f64::max)
        .max(1.0);
    let to_px = |steps: f64, rate: f64| {
        [
            plot.x0 + plot.width() * steps / max_steps,
            plot.y1 - plot.height() * rate.clamp(0.0, 1.0),
        ]
    };
    for k in 0..=5 {
        let r = k as f64 / 5.0;
        let y = to_px(0.0, r)[1];
        c.line([plot.x0, y], [plot.x1, y], 1.0, grid);
        let style = TextStyle::new(15.0, axis).anchor(Anchor::Right);
        c.text([plot.x0 - 8.0, y], &format!("{:.0} %", r * 100.0), &style);
    }
    for k in 0..=4 {
        let s = max_steps * k as f64 / 4.0;
        let x = to_px(s, 0.0)[0];
        c.line([x, plot.y0], [x, plot.y1], 1.0, grid);
        let style = TextStyle::new(15.0, axis).anchor(Anchor::Top);
        c.text([x, plot.y1 + 8.0], &human(s), &style);
    }
    c.line([plot.x0, plot.y1], [plot.x1, plot.y1], 1.5, axis);
    c.line([plot.x0, plot.y0], [plot.x0, plot.y1], 1.5, axis);

    // baselines: dashed horizontal lines, labelled at the right
    let mut legend_y = plot.y0;
    let legend_x = plot.x1 + 20.0;
    for (i, b) in a.baselines.iter().enumerate() {
        let colour = BASELINE_COLOURS[i % BASELINE_COLOURS.len()];
        let y = to_px(0.0, b.pooled.success_rate)[1];
        dashed(&mut c, [plot.x0, y], [plot.x1, y], 2.0, colour);
        let style = TextStyle::new(14.0, colour).anchor(Anchor::Left);
        dashed(
            &mut c,
            [legend_x, legend_y],
            [legend_x + 30.0, legend_y],
            2.0,
            colour,
        );
        c.text(
            [legend_x + 38.0, legend_y],
            &format!("{} ({:.0} %)", b.label, 100.0 * b.pooled.success_rate),
            &style,
        );
        legend_y += 24.0;
    }
    legend_y += 8.0;

    // rewards: every seed thin, the mean over the seeds evaluated at a step thick
    for (i, &reward) in spec.rewards.iter().enumerate() {
        let colour = REWARD_COLOURS[i % REWARD_COLOURS.len()];
        let light = colour.lerp(Rgb::WHITE, 0.55);
        let mut by_step: BTreeMap<u64, Vec<f64>> = BTreeMap::new();
        for (_, _, pts) in a.curves.iter().filter(|(_, r, _)| *r == reward) {
            let px: Vec<[f64; 2]> = pts.iter().map(|&(s, v)| to_px(s as f64, v)).collect();
            if px.len() > 1 {
                c.polyline(&px, 1.2, light);
            }
            for &(s, v) in pts {
                by_step.entry(s).or_default().push(v);
            }
        }
        if by_step.is_empty() {
            continue;
        }
        let mean: Vec<[f64; 2]> = by_step
            .iter()
            .map(|(&s, v)| to_px(s as f64, v.iter().sum::<f64>() / v.len() as f64))
            .collect();
        if mean.len() > 1 {
            c.polyline(&mean, 3.0, colour);
        }
        for p in &mean {
            c.disc(*p, 3.5, colour);
        }
        c.line(
            [legend_x, legend_y],
            [legend_x + 30.0, legend_y],
            3.0,
            colour,
        );
        let seeds = a.curves.iter().filter(|(_, r, _)| *r == reward).count();
        let style = TextStyle::new(14.0, axis).anchor(Anchor::Left);
        c.text(
            [legend_x + 38.0, legend_y],
            &format!(
                "{} ({seeds} seed{})",
                reward.name(),
                if seeds == 1 { "" } else { "s" }
            ),
            &style,
        );
        legend_y += 24.0;
    }

    let style = TextStyle::new(18.0, axis).anchor(Anchor::Top);
    c.text(
        [f64::from(w) / 2.0, 12.0],
        &format!(
            "{}: evaluation success on {} episodes",
            spec.name, spec.learner.eval_episodes
        ),
        &style,
    );
    let style = TextStyle::new(15.0, axis).anchor(Anchor::Top);
    c.text(
        [plot.center()[0], plot.y1 + 34.0],
        "exploration steps",
        &style,
    );
    let style = TextStyle::new(15.0, axis).anchor(Anchor::Left);
    c.text(
        [8.0, plot.y0 - 22.0],
        "success (deterministic policy)",
        &style,
    );
    Ok(c)
}

/// A dashed line: 10 px dashes, 6 px gaps.
fn dashed(c: &mut Canvas, a: [f64; 2], b: [f64; 2], width_px: f64, colour: Rgb) {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len = dx.hypot(dy);
    if len.is_nan() || len <= 0.0 {
        return;
    }
    let (ux, uy) = (dx / len, dy / len);
    let mut t = 0.0;
    while t < len {
        let e = (t + 10.0).min(len);
        c.line(
            [a[0] + ux * t, a[1] + uy * t],
            [a[0] + ux * e, a[1] + uy * e],
            width_px,
            colour,
        );
        t += 16.0;
    }
}

fn human(v: f64) -> String {
    if v >= 1e6 {
        format!("{:.2}M", v / 1e6)
    } else if v >= 1e3 {
        format!("{:.0}k", v / 1e3)
    } else {
        format!("{v:.0}")
    }
}

//! The learning-curve picture of a run: evaluation success rate (and mean return) against
//! exploration steps, drawn from `metrics.csv` with the `draw` crate.

use std::path::Path;

use anyhow::{Context, Result};
use draw::{Anchor, Canvas, Rect, Rgb, TextStyle};

/// Reads `(exploration_steps, success_rate)` rows from a run's `metrics.csv`.
pub fn read_success(metrics_csv: &Path) -> Result<Vec<(f64, f64)>> {
    let text = std::fs::read_to_string(metrics_csv)
        .with_context(|| format!("reading {}", metrics_csv.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name);
    let (Some(s), Some(r)) = (col("exploration_steps"), col("success_rate")) else {
        anyhow::bail!(
            "{}: no exploration_steps/success_rate columns",
            metrics_csv.display()
        );
    };
    Ok(lines
        .filter_map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            Some((c.get(s)?.parse().ok()?, c.get(r)?.parse().ok()?))
        })
        .collect())
}

/// Draws success rate (%) against exploration steps into a PNG (written atomically).
pub fn draw(points: &[(f64, f64)], title: &str, out_png: &Path) -> Result<()> {
    let c = picture(points, title)?;
    let tmp = out_png.with_extension("png.tmp");
    c.save_png(&tmp)?;
    std::fs::rename(&tmp, out_png).with_context(|| format!("writing {}", out_png.display()))?;
    Ok(())
}

/// The learning-curve picture, 900 × 540 px: success rate (%) against exploration steps.
pub fn picture(points: &[(f64, f64)], title: &str) -> Result<Canvas> {
    let (w, h) = (900u32, 540u32);
    let mut c = Canvas::new(w, h, Rgb::WHITE)?;
    let plot = Rect::from_xywh(90.0, 50.0, f64::from(w) - 130.0, f64::from(h) - 120.0);
    let axis = Rgb::grey(0.2);
    let grid = Rgb::grey(0.88);
    let max_steps = points.iter().map(|p| p.0).fold(1.0, f64::max);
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
    let line = Rgb::new(0.10, 0.35, 0.78);
    let pts: Vec<[f64; 2]> = points.iter().map(|&(s, r)| to_px(s, r)).collect();
    if pts.len() > 1 {
        c.polyline(&pts, 2.5, line);
    }
    for p in &pts {
        c.disc(*p, 4.0, line);
    }
    let style = TextStyle::new(18.0, axis).anchor(Anchor::Top);
    c.text([f64::from(w) / 2.0, 14.0], title, &style);
    let style = TextStyle::new(15.0, axis).anchor(Anchor::Top);
    c.text(
        [plot.center()[0], plot.y1 + 34.0],
        "exploration steps",
        &style,
    );
    let style = TextStyle::new(15.0, axis).anchor(Anchor::Left);
    c.text(
        [8.0, plot.y0 - 24.0],
        "evaluation success (deterministic policy)",
        &style,
    );
    Ok(c)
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

/// Draws a loss curve (loss against iterations, y axis from 0 to the largest loss) into a PNG
/// (written atomically), 900 × 540 px.
pub fn draw_loss(points: &[(f64, f64)], title: &str, y_label: &str, out_png: &Path) -> Result<()> {
    let (w, h) = (900u32, 540u32);
    let mut c = Canvas::new(w, h, Rgb::WHITE)?;
    let plot = Rect::from_xywh(90.0, 50.0, f64::from(w) - 130.0, f64::from(h) - 120.0);
    let axis = Rgb::grey(0.2);
    let grid = Rgb::grey(0.88);
    let max_x = points.iter().map(|p| p.0).fold(1.0, f64::max);
    let max_y = points
        .iter()
        .map(|p| p.1)
        .filter(|v| v.is_finite())
        .fold(1e-12, f64::max);
    let to_px = |x: f64, y: f64| {
        [
            plot.x0 + plot.width() * x / max_x,
            plot.y1 - plot.height() * (y / max_y).clamp(0.0, 1.0),
        ]
    };
    for k in 0..=5 {
        let v = max_y * k as f64 / 5.0;
        let y = to_px(0.0, v)[1];
        c.line([plot.x0, y], [plot.x1, y], 1.0, grid);
        let style = TextStyle::new(15.0, axis).anchor(Anchor::Right);
        c.text([plot.x0 - 8.0, y], &format!("{v:.3}"), &style);
    }
    for k in 0..=4 {
        let s = max_x * k as f64 / 4.0;
        let x = to_px(s, 0.0)[0];
        c.line([x, plot.y0], [x, plot.y1], 1.0, grid);
        let style = TextStyle::new(15.0, axis).anchor(Anchor::Top);
        c.text([x, plot.y1 + 8.0], &human(s), &style);
    }
    c.line([plot.x0, plot.y1], [plot.x1, plot.y1], 1.5, axis);
    c.line([plot.x0, plot.y0], [plot.x0, plot.y1], 1.5, axis);
    let line = Rgb::new(0.78, 0.25, 0.10);
    let pts: Vec<[f64; 2]> = points
        .iter()
        .filter(|p| p.1.is_finite())
        .map(|&(x, y)| to_px(x, y))
        .collect();
    if pts.len() > 1 {
        c.polyline(&pts, 2.0, line);
    }
    let style = TextStyle::new(18.0, axis).anchor(Anchor::Top);
    c.text([f64::from(w) / 2.0, 14.0], title, &style);
    let style = TextStyle::new(15.0, axis).anchor(Anchor::Top);
    c.text([plot.center()[0], plot.y1 + 34.0], "iterations", &style);
    let style = TextStyle::new(15.0, axis).anchor(Anchor::Left);
    c.text([8.0, plot.y0 - 24.0], y_label, &style);
    let tmp = out_png.with_extension("png.tmp");
    c.save_png(&tmp)?;
    std::fs::rename(&tmp, out_png).with_context(|| format!("writing {}", out_png.display()))?;
    Ok(())
}

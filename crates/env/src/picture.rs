//! Episode pictures, like the paper's Fig. 4: the lumen as the fluoroscope sees it, the
//! guidewire tip's trajectory coloured by tip force, start, target and the outcome.
//!
//! Why: a success rate says nothing about *how* an episode went; one look at the path (did
//! it probe the ACA? where did the force peak?) does. Drawn on anatomy's case picture with
//! the `draw` crate, in the env's own projection, so the picture shows exactly what the
//! observation encodes.

use anatomy::render::{draw_insertion, draw_trajectory_mm, render_case, RenderOptions};
use anatomy::Case;
use draw::{draw_colorbar, Anchor, Canvas, Colormap, Rect, Rgb, TextStyle};

use crate::episode::TruncationReason;
use crate::error::Result;
use crate::params::EnvParams;
use crate::rollout::EpisodeLog;

/// The case an episode ran in: `base` scaled as the episode's spec says (augmentation).
pub fn episode_case(base: &Case, log: &EpisodeLog) -> Result<Case> {
    let s = log.reset.spec;
    if (s.height_scale, s.width_scale) == (1.0, 1.0) {
        Ok(base.clone())
    } else {
        Ok(anatomy::scale(base, s.height_scale, s.width_scale)?)
    }
}

/// Draw one episode on `case` (the episode's case, see [`episode_case`]), `width_px` wide.
pub fn episode_picture(
    case: &Case,
    params: &EnvParams,
    log: &EpisodeLog,
    width_px: u32,
) -> Result<Canvas> {
    let m = &log.metrics;
    let spec = log.reset.spec;
    let outcome = if m.success {
        format!("success in {:.1} s", m.procedure_time_s.unwrap_or(0.0))
    } else {
        let why = match m.truncation {
            Some(TruncationReason::MaxSteps) => "time limit",
            Some(TruncationReason::VesselEnd { .. }) => "vessel end",
            Some(TruncationReason::SimError) => "simulator error",
            None => "unfinished",
        };
        format!(
            "failed ({why}), path ratio {:.2}",
            m.path_ratio.unwrap_or(0.0)
        )
    };
    let title = format!(
        "{} {} target {} ({}): {}; {} steps, max tip force {:.3} N{}",
        log.reset.case,
        spec.side.letter(),
        spec.target_index,
        log.controller,
        outcome,
        m.steps,
        m.max_tip_force_n,
        if m.wrong_branch_entered {
            ", wrong branch entered"
        } else {
            ""
        }
    );
    let opts = RenderOptions {
        width_px,
        projections: vec![params.projection.to_projection()],
        branch_labels: true,
        markers: false,
        annotations: true,
        title: Some(title),
        ..RenderOptions::default()
    };
    let fig = render_case(case, &opts)?;
    let mut canvas = fig.canvas;
    let panel = fig.panels[0];
    let k = (panel.rect.width() / 780.0).clamp(0.6, 2.5);

    // Start: the insertion arrow.
    if let Some(ins) = case.insertion(spec.side) {
        draw_insertion(&mut canvas, &panel, ins);
    }
    // Target: the success sphere's outline, and its centre.
    let t = panel.to_px(log.reset.target_mm);
    let ring_px = panel.mm_to_px(params.success_radius_mm).max(4.0 * k);
    canvas.ring(t, ring_px, 2.0 * k, Rgb::new(0.1, 0.6, 0.2));
    canvas.disc(t, 2.5 * k, Rgb::new(0.1, 0.6, 0.2));

    // The tip trajectory, coloured by tip force.
    let tips: Vec<_> = log.steps.iter().map(|s| s.guidewire_mm[0]).collect();
    let forces: Vec<f64> = log.steps.iter().map(|s| s.tip_force_n).collect();
    // Colour scale: 0 to the episode's largest force, at least 1 mN (legible ticks).
    let fmax = forces.iter().copied().fold(0.0, f64::max).max(1e-3);
    draw_trajectory_mm(
        &mut canvas,
        &panel,
        &tips,
        &forces,
        Colormap::GreenRed,
        0.0,
        fmax,
        2.5 * k,
    );
    // The final tip: a disc (success) or a cross (failure).
    if let Some(last) = tips.last() {
        let p = panel.to_px(*last);
        if m.success {
            canvas.disc(p, 3.5 * k, Rgb::new(0.1, 0.6, 0.2));
        } else {
            let d = 5.0 * k;
            let red = Rgb::new(0.8, 0.1, 0.1);
            canvas.line([p[0] - d, p[1] - d], [p[0] + d, p[1] + d], 2.0 * k, red);
            canvas.line([p[0] - d, p[1] + d], [p[0] + d, p[1] - d], 2.0 * k, red);
        }
    }
    // The colour bar for the force.
    if let Some(f) = fig.footers.first() {
        if f.height() > 10.0 && f.width() > 200.0 {
            let text = TextStyle::new(fig.text_px[2], Rgb::BLACK).anchor(Anchor::Left);
            let w = (0.45 * f.width()).min(300.0 * k);
            // The last tick label is centred on the bar's end: leave room for its half.
            let overhang = 0.5 * Canvas::text_size("0.0000", text.size_px).0;
            let rect = Rect::from_xywh(
                f.x1 - w - 10.0 - overhang,
                f.y0 + 0.15 * f.height(),
                w,
                (0.3 * f.height()).min(14.0 * k),
            );
            draw_colorbar(
                &mut canvas,
                rect,
                Colormap::GreenRed,
                0.0,
                fmax,
                "tip force, N",
                &text,
            );
        }
    }
    Ok(canvas)
}

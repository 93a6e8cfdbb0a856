//! `render()`: the fluoroscopy-like view of the running episode as an RGB image.
//!
//! Why here and built from the shared pictures: the lumen is drawn by
//! `anatomy::render_case` in the env's own projection (as `env::episode_picture` does for
//! finished episodes), once per episode and cached; each frame only adds the devices, the
//! target and the tip's trajectory so far with the `draw` crate's primitives. No new renderer.

use anatomy::render::{
    draw_insertion, draw_polyline_mm, draw_trajectory_mm, render_case, Panel, RenderOptions,
};
use draw::{Canvas, Colormap, Rgb};
use env::{EpisodeSpec, PhysicsSim};
use glam::DVec3;

/// The lumen picture of one episode, cached between frames.
pub struct Background {
    spec: EpisodeSpec,
    width_px: u32,
    canvas: Canvas,
    panel: Panel,
}

/// Guidewire tip positions (mm) and tip forces (N) of the running episode, t = 0 first.
#[derive(Default)]
pub struct Trail {
    /// Tip positions, mm.
    pub tips_mm: Vec<DVec3>,
    /// Tip forces, N.
    pub forces_n: Vec<f64>,
}

/// Draw the current state of `env` (an episode must be running) `width_px` wide; returns
/// (height, width, RGB bytes row by row).
pub fn frame(
    env: &env::Env<PhysicsSim>,
    cache: &mut Option<Background>,
    trail: &Trail,
    width_px: u32,
) -> Result<(usize, usize, Vec<u8>), String> {
    let (Some(cd), Some(info), Some(snap)) = (env.case_data(), env.reset_info(), env.snapshot())
    else {
        return Err("render called before reset".into());
    };
    let params = env.params();
    let fresh = matches!(cache, Some(b) if b.spec == info.spec && b.width_px == width_px);
    if !fresh {
        let opts = RenderOptions {
            width_px,
            projections: vec![params.projection.to_projection()],
            branch_labels: true,
            markers: false,
            annotations: true,
            title: Some(format!(
                "{} {} target {}",
                info.case,
                info.spec.side.letter(),
                info.spec.target_index
            )),
            ..RenderOptions::default()
        };
        let fig = render_case(&cd.case, &opts).map_err(|e| e.to_string())?;
        let panel = *fig
            .panels
            .first()
            .ok_or_else(|| "the figure has no panel".to_string())?;
        let mut canvas = fig.canvas;
        if let Some(ins) = cd.case.insertion(info.spec.side) {
            draw_insertion(&mut canvas, &panel, ins);
        }
        *cache = Some(Background {
            spec: info.spec,
            width_px,
            canvas,
            panel,
        });
    }
    let bg = cache
        .as_ref()
        .ok_or_else(|| "no background picture".to_string())?;
    let mut canvas = bg.canvas.clone();
    let panel = bg.panel;
    let k = (panel.rect.width() / 780.0).clamp(0.4, 2.5);

    // Target: the success sphere's outline and its centre.
    let green = Rgb::new(0.1, 0.6, 0.2);
    let t = panel.to_px(info.target_mm);
    canvas.ring(
        t,
        panel.mm_to_px(params.success_radius_mm).max(4.0 * k),
        2.0 * k,
        green,
    );
    canvas.disc(t, 2.5 * k, green);
    // The tip's trajectory so far, coloured by tip force (0 … max(1 mN, largest so far)).
    let fmax = trail.forces_n.iter().copied().fold(1e-3, f64::max);
    draw_trajectory_mm(
        &mut canvas,
        &panel,
        &trail.tips_mm,
        &trail.forces_n,
        Colormap::GreenRed,
        0.0,
        fmax,
        1.5 * k,
    );
    // The devices as the fluoroscope shows them: both whole devices (the catheter's tracked
    // segment where the simulator gives no shape) and tip markers.
    let wire = Rgb::new(0.08, 0.08, 0.08);
    let shape = &snap.guidewire_shape_mm;
    draw_polyline_mm(
        &mut canvas,
        &panel,
        shape,
        &vec![wire; shape.len()],
        2.0 * k,
    );
    let cath = Rgb::new(0.1, 0.25, 0.75);
    let ct = &snap.catheter.tracking_mm;
    let cs: &[DVec3] = if snap.catheter_shape_mm.len() >= 2 {
        &snap.catheter_shape_mm
    } else {
        ct
    };
    draw_polyline_mm(&mut canvas, &panel, cs, &vec![cath; cs.len()], 3.5 * k);
    canvas.disc(panel.to_px(ct[0]), 3.0 * k, cath);
    canvas.disc(panel.to_px(snap.guidewire_tip_mm()), 2.5 * k, wire);

    let (w, h) = (canvas.width() as usize, canvas.height() as usize);
    Ok((h, w, canvas.to_rgb8()))
}

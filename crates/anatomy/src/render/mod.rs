//! Pictures: C-arm projections of the lumen and a small drawing layer to annotate them.
//!
//! Every stage renders what it holds to PNG so that a person can look (anatomy: case
//! projections; physics: device shapes as fluoroscopy-like frames and GIFs; env: tip
//! trajectories coloured by force). The pieces, bottom up:
//!
//! - [`Projection`]: a parallel C-arm view (AP, lateral, LAO/RAO + cranial/caudal), 3D mm →
//!   detector mm, with the radiological display convention documented there.
//! - [`Canvas`]: an RGB buffer with anti-aliased lines, polylines with per-vertex colour,
//!   discs, rings, arrows, convex polygons, text (embedded DejaVu Sans) and collision-aware
//!   label placement; PNG via [`Canvas::save_png`], animated GIF via [`save_gif`].
//! - [`Panel`]: where one projection lands on the canvas (mm → px at a uniform scale), with
//!   [`draw_polyline_mm`], [`draw_scale_bar`] and [`draw_colorbar`] ([`Colormap`]).
//! - [`draw_lumen`]: the vessel tree as an angiogram-like projection ([`LumenStyle`]).
//! - [`render_case`]: the whole two-panel case picture ([`RenderOptions`] → [`Figure`]).
//!
//! **Frames and trajectories.** Render the case once (say with `branch_labels: false` and
//! one projection), then for each frame clone `figure.canvas` and draw on it through
//! `figure.panels[i]`: [`draw_polyline_mm`] for device shapes, [`draw_trajectory_mm`] for a
//! tip path coloured by force, [`draw_colorbar`] into `figure.footers[i]`; write frames
//! with [`save_gif`]. Frames about 800 px wide keep GIF encoding quick.
//!
//! ```
//! use anatomy::render::{Canvas, Colormap, Panel, Projection, Rect, Rgb, draw_polyline_mm};
//! use glam::DVec3;
//! let mut canvas = Canvas::new(200, 100, Rgb::WHITE).unwrap();
//! let panel = Panel::fit(Projection::anterior_posterior(), [-10.0, -5.0], [10.0, 5.0],
//!                        Rect::from_xywh(0.0, 0.0, 200.0, 100.0));
//! let path = [DVec3::new(-8.0, 0.0, 0.0), DVec3::new(8.0, 3.0, 0.0)];
//! let force_n = [0.1, 0.9];
//! let colours: Vec<Rgb> = force_n.iter().map(|f| Colormap::GreenRed.map(*f, 0.0, 1.0)).collect();
//! draw_polyline_mm(&mut canvas, &panel, &path, &colours, 3.0);
//! let left_end = panel.to_px(path[0]);
//! assert_ne!(canvas.pixel(left_end[0] as u32, left_end[1] as u32), Some(Rgb::WHITE));
//! ```

mod canvas;
mod color;
mod figure;
mod lumen;
mod panel;
mod projection;

pub use canvas::{save_gif, Anchor, Canvas, Rect, TextStyle, MAX_CANVAS_AREA_PX, MAX_CANVAS_PX};
pub use color::{Colormap, Rgb};
pub use figure::{
    branch_midpoint_mm, draw_branch_labels, draw_insertion, draw_target_numbers, draw_targets,
    render_case, Figure, RenderOptions, INSERTION_ARROW_MM, MIN_PANEL_WIDTH_PX,
};
pub use lumen::{draw_lumen, LumenStyle};
pub use panel::{
    draw_colorbar, draw_polyline_mm, draw_scale_bar, draw_trajectory_mm, nice_floor,
    projected_bounds, Panel,
};
pub use projection::Projection;

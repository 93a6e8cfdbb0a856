//! Pictures of a case: C-arm projections of the lumen, drawn with the `draw` crate.
//!
//! Every stage renders what it holds to PNG so that a person can look (anatomy: case
//! projections; physics: device shapes as fluoroscopy-like frames and GIFs; env: tip
//! trajectories coloured by force). The general drawing (canvas, text, colour maps and
//! bars, PNG/GIF) lives in `draw`; what is here knows vessels. The pieces, bottom up:
//!
//! - [`Projection`]: a parallel C-arm view (AP, lateral, LAO/RAO + cranial/caudal), 3D mm →
//!   detector mm, with the radiological display convention documented there.
//! - [`Panel`]: where one projection lands on a [`draw::Canvas`] (mm → px at a uniform
//!   scale), with [`draw_polyline_mm`] and [`draw_trajectory_mm`].
//! - [`draw_lumen`]: the vessel tree as an angiogram-like projection ([`LumenStyle`]).
//! - [`render_case`]: the whole two-panel case picture ([`RenderOptions`] → [`Figure`]),
//!   with side colours ([`side_colour`]).
//!
//! **Frames and trajectories.** Render the case once (say with `branch_labels: false` and
//! one projection), then for each frame clone `figure.canvas` and draw on it through
//! `figure.panels[i]`: [`draw_polyline_mm`] for device shapes, [`draw_trajectory_mm`] for a
//! tip path coloured by force, [`draw::draw_colorbar`] into `figure.footers[i]`; write
//! frames with [`draw::save_gif`]. Frames about 800 px wide keep GIF encoding quick.
//!
//! ```
//! use anatomy::render::{draw_polyline_mm, Panel, Projection};
//! use draw::{Canvas, Colormap, Rect, Rgb};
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

mod figure;
mod lumen;
mod panel;
mod projection;

pub use figure::{
    branch_midpoint_mm, draw_branch_labels, draw_insertion, draw_target_numbers, draw_targets,
    render_case, side_colour, Figure, RenderOptions, INSERTION_ARROW_MM, LEFT_SIDE_COLOUR,
    MIDLINE_COLOUR, MIN_PANEL_WIDTH_PX, RIGHT_SIDE_COLOUR,
};
pub use lumen::{draw_lumen, LumenStyle};
pub use panel::{draw_polyline_mm, draw_trajectory_mm, projected_bounds, Panel};
pub use projection::Projection;

impl From<draw::DrawError> for crate::error::AnatomyError {
    fn from(e: draw::DrawError) -> Self {
        match e {
            draw::DrawError::Param { name, message } => {
                crate::error::AnatomyError::Param { name, message }
            }
            draw::DrawError::Io { path, os_error } => {
                crate::error::AnatomyError::Io { path, os_error }
            }
        }
    }
}

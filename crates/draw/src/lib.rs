//! Anti-aliased 2-D drawing for every endonav picture: paths, discs, rings, polylines with
//! per-vertex colour, arrows, text with halos and collision-aware label placement, colour
//! maps and colour bars, PNG and animated GIF output. It knows nothing of vessels or
//! devices; the crates that draw those map their millimetres to pixels themselves
//! (`anatomy::render::Panel`).
//!
//! **Model.** A [`Canvas`] is an opaque RGB picture backed by a tiny-skia pixmap; shapes are
//! tiny-skia paths (anti-aliased, filled by the non-zero rule), text is DejaVu Sans laid out
//! and rasterised by ab_glyph. **Units**: pixels, x to the right and y **down**, fractional
//! coordinates allowed; pixel `(i, j)` covers `[i, i+1) × [j, j+1)`. Colours ([`Rgb`]) are
//! display values in 0–1, blended as stored. **Invariants**: every pixel stays opaque;
//! nothing is drawn outside the clip ([`Canvas::set_clip`]); bad sizes are errors
//! ([`DrawError`]), degenerate shapes (NaN points, zero radius) draw nothing.
//!
//! ```
//! use draw::{draw_colorbar, Anchor, Canvas, Colormap, Rect, Rgb, TextStyle};
//! let mut c = Canvas::new(320, 120, Rgb::WHITE).unwrap();
//! let force_n = [0.0, 0.2, 0.9];
//! let colours: Vec<Rgb> = force_n.iter().map(|f| Colormap::GreenRed.map(*f, 0.0, 1.0)).collect();
//! c.polyline_gradient(&[[20.0, 20.0], [150.0, 60.0], [300.0, 30.0]], &colours, 4.0);
//! c.disc([20.0, 20.0], 5.0, Rgb::grey(0.4));
//! let style = TextStyle::new(12.0, Rgb::BLACK).anchor(Anchor::Left);
//! draw_colorbar(&mut c, Rect::from_xywh(120.0, 80.0, 150.0, 10.0), Colormap::GreenRed,
//!               0.0, 1.0, "tip force, N", &style);
//! assert_ne!(c.pixel(150, 60), Some(Rgb::WHITE));
//! ```

#![warn(missing_docs)]

mod animation;
mod canvas;
mod chart;
mod color;
mod error;
mod geom;
mod text;

pub use animation::save_gif;
pub use canvas::{Canvas, MAX_CANVAS_AREA_PX, MAX_CANVAS_PX};
pub use chart::{draw_colorbar, draw_scale_bar, nice_floor};
pub use color::{Colormap, Rgb};
pub use error::{DrawError, Result};
pub use geom::{Anchor, Rect};
pub use text::TextStyle;

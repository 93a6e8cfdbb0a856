//! Colours and colour maps (for forces, speeds and the like), in display RGB 0–1.

use serde::{Deserialize, Serialize};

/// A display colour, each channel in 0–1 (sRGB-encoded values, blended as they are).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rgb {
    /// Red, 0–1.
    pub r: f32,
    /// Green, 0–1.
    pub g: f32,
    /// Blue, 0–1.
    pub b: f32,
}

impl Rgb {
    /// White.
    pub const WHITE: Rgb = Rgb::new(1.0, 1.0, 1.0);
    /// Black.
    pub const BLACK: Rgb = Rgb::new(0.0, 0.0, 0.0);

    /// A colour from channels in 0–1 (not clamped).
    pub const fn new(r: f32, g: f32, b: f32) -> Rgb {
        Rgb { r, g, b }
    }

    /// A grey level, 0 (black) – 1 (white).
    pub const fn grey(v: f32) -> Rgb {
        Rgb { r: v, g: v, b: v }
    }

    /// A colour from 8-bit channels.
    pub fn from_u8(r: u8, g: u8, b: u8) -> Rgb {
        Rgb::new(r as f32 / 255.0, g as f32 / 255.0, b as f32 / 255.0)
    }

    /// 8-bit channels (clamped, rounded).
    pub fn to_u8(self) -> [u8; 3] {
        let q = |v: f32| (v.clamp(0.0, 1.0) * 255.0 + 0.5) as u8;
        [q(self.r), q(self.g), q(self.b)]
    }

    /// Linear blend: `self` at t = 0, `other` at t = 1.
    pub fn lerp(self, other: Rgb, t: f32) -> Rgb {
        Rgb::new(
            self.r + (other.r - self.r) * t,
            self.g + (other.g - self.g) * t,
            self.b + (other.b - self.b) * t,
        )
    }

    /// Relative luminance-like brightness (Rec. 709 weights on the stored values), 0–1.
    pub fn luma(self) -> f32 {
        0.2126 * self.r + 0.7152 * self.g + 0.0722 * self.b
    }

    /// The colour as tiny-skia's opaque colour.
    pub(crate) fn to_skia(self) -> tiny_skia::Color {
        let c = |v: f32| v.clamp(0.0, 1.0);
        tiny_skia::Color::from_rgba(c(self.r), c(self.g), c(self.b), 1.0)
            .unwrap_or(tiny_skia::Color::BLACK)
    }
}

/// A colour map from a value in 0–1 to a colour.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Colormap {
    /// Matplotlib's viridis (perceptually uniform, colour-blind safe): dark blue → yellow.
    #[default]
    Viridis,
    /// Green → yellow → red, for "safe → dangerous" quantities such as tip force.
    GreenRed,
}

/// [`Colormap::GreenRed`]'s knots.
const GREEN: Rgb = Rgb::new(0.10, 0.62, 0.20);
const YELLOW: Rgb = Rgb::new(0.95, 0.80, 0.10);
const RED: Rgb = Rgb::new(0.85, 0.10, 0.10);

/// Viridis sampled from matplotlib at indices 0, 16, …, 240, 255 of its 256-entry table.
const VIRIDIS: [(f32, [f32; 3]); 17] = [
    (0.0, [0.267004, 0.004874, 0.329415]),
    (16.0, [0.282327, 0.094955, 0.417331]),
    (32.0, [0.278826, 0.175490, 0.483397]),
    (48.0, [0.258965, 0.251537, 0.524736]),
    (64.0, [0.229739, 0.322361, 0.545706]),
    (80.0, [0.199430, 0.387607, 0.554642]),
    (96.0, [0.172719, 0.448791, 0.557885]),
    (112.0, [0.149039, 0.508051, 0.557250]),
    (128.0, [0.127568, 0.566949, 0.550556]),
    (144.0, [0.120638, 0.625828, 0.533488]),
    (160.0, [0.157851, 0.683765, 0.501686]),
    (176.0, [0.246070, 0.738910, 0.452024]),
    (192.0, [0.369214, 0.788888, 0.382914]),
    (208.0, [0.515992, 0.831158, 0.294279]),
    (224.0, [0.678489, 0.863742, 0.189503]),
    (240.0, [0.845561, 0.887322, 0.099702]),
    (255.0, [0.993248, 0.906157, 0.143936]),
];

impl Colormap {
    /// The map's knots `(t, colour)`, t ascending from 0 to 1: the map is linear between
    /// them, so a gradient through these stops draws it exactly.
    pub fn stops(self) -> Vec<(f64, Rgb)> {
        match self {
            Colormap::Viridis => VIRIDIS
                .iter()
                .map(|(x, c)| (f64::from(*x) / 255.0, Rgb::new(c[0], c[1], c[2])))
                .collect(),
            Colormap::GreenRed => vec![(0.0, GREEN), (0.5, YELLOW), (1.0, RED)],
        }
    }

    /// The colour at `t` (clamped to 0–1; NaN maps to 0).
    pub fn at(self, t: f64) -> Rgb {
        let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) } as f32;
        match self {
            Colormap::Viridis => {
                let x = t * 255.0;
                let k = VIRIDIS
                    .windows(2)
                    .position(|w| x <= w[1].0)
                    .unwrap_or(VIRIDIS.len() - 2);
                let (x0, c0) = VIRIDIS[k];
                let (x1, c1) = VIRIDIS[k + 1];
                let u = (x - x0) / (x1 - x0);
                Rgb::new(c0[0], c0[1], c0[2]).lerp(Rgb::new(c1[0], c1[1], c1[2]), u)
            }
            Colormap::GreenRed => {
                if t < 0.5 {
                    GREEN.lerp(YELLOW, t * 2.0)
                } else {
                    YELLOW.lerp(RED, (t - 0.5) * 2.0)
                }
            }
        }
    }

    /// The colour of `value` on the scale `[min, max]` (clamped; a degenerate range maps
    /// everything to the low end).
    pub fn map(self, value: f64, min: f64, max: f64) -> Rgb {
        let span = max - min;
        let t = if span > 0.0 {
            (value - min) / span
        } else {
            0.0
        };
        self.at(t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_hits_its_table_and_clamps() {
        let c = Colormap::Viridis.at(128.0 / 255.0);
        assert!((c.r - 0.127568).abs() < 1e-5 && (c.g - 0.566949).abs() < 1e-5);
        assert_eq!(Colormap::Viridis.at(-3.0), Colormap::Viridis.at(0.0));
        assert_eq!(Colormap::Viridis.at(7.0), Colormap::Viridis.at(1.0));
        assert!((Colormap::Viridis.at(1.0).r - 0.993248).abs() < 1e-6);
        // Viridis brightens monotonically.
        let mut last = -1.0;
        for i in 0..=50 {
            let l = Colormap::Viridis.at(i as f64 / 50.0).luma();
            assert!(l > last, "luma not increasing at {i}");
            last = l;
        }
    }

    #[test]
    fn green_red_goes_from_green_to_red() {
        let lo = Colormap::GreenRed.map(0.0, 0.0, 0.85);
        let hi = Colormap::GreenRed.map(2.0, 0.0, 0.85);
        assert!(lo.g > lo.r && hi.r > hi.g);
        assert_eq!(Colormap::GreenRed.map(5.0, 1.0, 1.0), lo);
    }

    #[test]
    fn stops_reproduce_the_map() {
        for cmap in [Colormap::Viridis, Colormap::GreenRed] {
            let stops = cmap.stops();
            assert_eq!(stops.first().map(|s| s.0), Some(0.0));
            assert_eq!(stops.last().map(|s| s.0), Some(1.0));
            for w in stops.windows(2) {
                let mid = 0.5 * (w[0].0 + w[1].0);
                let want = w[0].1.lerp(w[1].1, 0.5);
                let got = cmap.at(mid);
                assert!((got.r - want.r).abs() < 1e-5 && (got.g - want.g).abs() < 1e-5);
            }
        }
    }
}

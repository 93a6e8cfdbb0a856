//! Chart furniture: round tick values, a colour bar with ticks and a scale bar.

use tiny_skia::{GradientStop, LinearGradient, Paint, PathBuilder, SpreadMode, Transform};

use crate::canvas::Canvas;
use crate::color::{Colormap, Rgb};
use crate::geom::{Anchor, Rect};
use crate::text::TextStyle;

/// A "nice" round number near `x` > 0: 1, 2 or 5 × 10^k, not above `x` (1 for
/// non-positive or non-finite `x`).
pub fn nice_floor(x: f64) -> f64 {
    if !(x > 0.0 && x.is_finite()) {
        return 1.0;
    }
    let p = 10f64.powf(x.log10().floor());
    let m = x / p;
    let f = if m >= 5.0 {
        5.0
    } else if m >= 2.0 {
        2.0
    } else {
        1.0
    };
    f * p
}

/// A scale bar with its left end at `start_px`: the longest nice length (1/2/5 × 10^k mm)
/// that fits in `max_len_px` at `px_per_mm`, labelled ("20 mm") to its right. Returns the
/// occupied box.
pub fn draw_scale_bar(
    canvas: &mut Canvas,
    px_per_mm: f64,
    start_px: [f64; 2],
    max_len_px: f64,
    text: &TextStyle,
) -> Rect {
    let len_mm = nice_floor(max_len_px / px_per_mm);
    let len_px = len_mm * px_per_mm;
    let [x, y] = start_px;
    let th = (text.size_px / 6.0).max(2.0);
    let col = text.colour;
    canvas.fill_rect(Rect::from_xywh(x, y - 0.5 * th, len_px, th), col);
    let tick = 0.5 * text.size_px;
    canvas.fill_rect(Rect::from_xywh(x, y - tick, th * 0.6, 2.0 * tick), col);
    canvas.fill_rect(
        Rect::from_xywh(x + len_px - th * 0.6, y - tick, th * 0.6, 2.0 * tick),
        col,
    );
    let label = if len_mm >= 1.0 {
        format!("{len_mm:.0} mm")
    } else {
        format!("{len_mm} mm")
    };
    let r = canvas.text(
        [x + len_px + 0.6 * text.size_px, y],
        &label,
        &text.anchor(Anchor::Left),
    );
    Rect {
        x0: x,
        y0: (y - tick).min(r.y0),
        x1: r.x1,
        y1: (y + tick).max(r.y1),
    }
}

/// A horizontal colour bar filling `rect` (gradient of `cmap` from `min` at the left to
/// `max` at the right), with a title to its left and 3–6 round tick values below it.
/// Leave about 1.5 text heights under `rect` for the tick labels.
pub fn draw_colorbar(
    canvas: &mut Canvas,
    rect: Rect,
    cmap: Colormap,
    min: f64,
    max: f64,
    title: &str,
    text: &TextStyle,
) {
    // The gradient runs through the map's own knots, so every pixel column shows the map's
    // colour at its centre; the bar's pixels are those whose centres lie in `rect`.
    let stops: Vec<GradientStop> = cmap
        .stops()
        .into_iter()
        .map(|(t, c)| GradientStop::new(t as f32, c.to_skia()))
        .collect();
    let (x0, x1) = (rect.x0.floor(), rect.x1.ceil());
    let shader = LinearGradient::new(
        tiny_skia::Point::from_xy(x0 as f32, 0.0),
        tiny_skia::Point::from_xy(x1 as f32, 0.0),
        stops,
        SpreadMode::Pad,
        Transform::identity(),
    );
    let bar = tiny_skia::Rect::from_ltrb(
        x0 as f32,
        (rect.y0 - 0.5).ceil() as f32,
        x1 as f32,
        (rect.y1 - 0.5).ceil() as f32,
    );
    if let (Some(shader), Some(bar)) = (shader, bar) {
        let paint = Paint {
            shader,
            anti_alias: false,
            ..Paint::default()
        };
        canvas.fill_path(&PathBuilder::from_rect(bar), &paint);
    }
    let outline = Rgb::grey(0.3);
    for (a, b) in [
        ([rect.x0, rect.y0], [rect.x1, rect.y0]),
        ([rect.x1, rect.y0], [rect.x1, rect.y1]),
        ([rect.x1, rect.y1], [rect.x0, rect.y1]),
        ([rect.x0, rect.y1], [rect.x0, rect.y0]),
    ] {
        canvas.line(a, b, 1.0, outline);
    }
    canvas.text(
        [rect.x0 - 0.5 * text.size_px, rect.center()[1]],
        title,
        &text.anchor(Anchor::Right),
    );
    let span = max - min;
    if !(span > 0.0 && span.is_finite()) {
        canvas.text(
            [rect.x0, rect.y1 + 2.0],
            &format!("{min}"),
            &text.anchor(Anchor::Top),
        );
        return;
    }
    let step = nice_floor(span / 3.0);
    let first = (min / step).ceil() * step;
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    let mut v = first;
    while v <= max + 1e-9 * span {
        let x = rect.x0 + (v - min) / span * rect.width();
        canvas.line([x, rect.y1], [x, rect.y1 + 3.0], 1.0, outline);
        canvas.text(
            [x, rect.y1 + 3.0],
            &format!("{v:.decimals$}"),
            &text.anchor(Anchor::Top),
        );
        v += step;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_floor_rounds_down_to_1_2_5() {
        assert_eq!(nice_floor(37.0), 20.0);
        assert_eq!(nice_floor(7.0), 5.0);
        assert_eq!(nice_floor(10.0), 10.0);
        assert_eq!(nice_floor(0.3), 0.2);
        assert_eq!(nice_floor(1.9), 1.0);
        assert_eq!(nice_floor(-2.0), 1.0);
    }

    #[test]
    fn colorbar_runs_from_min_colour_to_max_colour() {
        let mut c = Canvas::new(300, 60, Rgb::WHITE).unwrap();
        let rect = Rect::from_xywh(100.0, 10.0, 150.0, 12.0);
        let st = TextStyle::new(10.0, Rgb::BLACK);
        draw_colorbar(
            &mut c,
            rect,
            Colormap::GreenRed,
            0.0,
            1.0,
            "tip force (N)",
            &st,
        );
        let lo = c.pixel(102, 16).unwrap();
        let mid = c.pixel(175, 16).unwrap();
        let hi = c.pixel(247, 16).unwrap();
        let want = |x: f64| Colormap::GreenRed.at((x + 0.5 - 100.0) / 150.0);
        for (got, want) in [(lo, want(102.0)), (mid, want(175.0)), (hi, want(247.0))] {
            let d = (got.r - want.r)
                .abs()
                .max((got.g - want.g).abs())
                .max((got.b - want.b).abs());
            assert!(d < 0.02, "{got:?} vs {want:?}");
        }
        // The title sits left of the bar, tick labels below it.
        assert!(c.darkness(Rect::from_xywh(0.0, 10.0, 98.0, 12.0)) > 0.01);
        assert!(c.darkness(Rect::from_xywh(95.0, 25.0, 160.0, 14.0)) > 0.01);
    }

    #[test]
    fn scale_bar_is_a_round_length() {
        let mut c = Canvas::new(300, 60, Rgb::WHITE).unwrap();
        // 3 px/mm, at most 100 px: 20 mm = 60 px.
        let r = draw_scale_bar(
            &mut c,
            3.0,
            [10.0, 30.0],
            100.0,
            &TextStyle::new(12.0, Rgb::BLACK),
        );
        assert_eq!(c.pixel(40, 30), Some(Rgb::BLACK));
        assert_eq!(c.pixel(75, 30), Some(Rgb::WHITE), "the bar ends at 70 px");
        assert!(r.x1 > 80.0, "the label follows the bar: {r:?}");
    }
}

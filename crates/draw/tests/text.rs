//! Text lands inside the box the layout reports, halos stay near the glyphs.

use draw::{Anchor, Canvas, Rect, Rgb, TextStyle};

/// The bounding box of the pixels that differ from white, or `None`.
fn ink_box(c: &Canvas) -> Option<Rect> {
    let mut b: Option<Rect> = None;
    for y in 0..c.height() {
        for x in 0..c.width() {
            if c.pixel(x, y) != Some(Rgb::WHITE) {
                let p = Rect::from_xywh(x as f64, y as f64, 1.0, 1.0);
                b = Some(b.map_or(p, |r| Rect {
                    x0: r.x0.min(p.x0),
                    y0: r.y0.min(p.y0),
                    x1: r.x1.max(p.x1),
                    y1: r.y1.max(p.y1),
                }));
            }
        }
    }
    b
}

#[test]
fn text_renders_inside_its_box() {
    for (text, size, anchor) in [
        ("R ICA", 12.0, Anchor::TopLeft),
        ("Lateral (from the patient's left)", 16.0, Anchor::Center),
        ("tip force, N · 0.25 µm ≈ 5°", 10.5, Anchor::Right),
        ("gjpqy|", 30.0, Anchor::BottomLeft),
    ] {
        let mut c = Canvas::new(400, 120, Rgb::WHITE).unwrap();
        let style = TextStyle::new(size, Rgb::BLACK).anchor(anchor);
        let at = [200.3, 60.6];
        let rect = c.text(at, text, &style);
        assert_eq!(rect, Canvas::text_rect(text, at, &style));
        let ink = ink_box(&c).expect("text drew something");
        // Glyphs may overhang their advance box by a fraction of a pixel.
        assert!(
            rect.inflate(1.5).contains_rect(&ink),
            "{text}: ink {ink:?} outside {rect:?}"
        );
        // …and fill most of it: the ink spans most of the advance width and height.
        assert!(
            ink.width() > 0.8 * rect.width(),
            "{text}: {ink:?} vs {rect:?}"
        );
        assert!(
            ink.height() > 0.6 * rect.height(),
            "{text}: {ink:?} vs {rect:?}"
        );
        assert!(c.darkness(rect) > 0.05, "{text}: too little ink");
    }
}

#[test]
fn halo_surrounds_the_glyphs_within_its_radius() {
    let size = 14.0;
    let style = TextStyle::new(size, Rgb::BLACK).halo(Rgb::new(1.0, 0.0, 0.0));
    let mut c = Canvas::new(200, 60, Rgb::WHITE).unwrap();
    let rect = c.text([20.0, 20.0], "L M2 inf", &style);
    let ink = ink_box(&c).unwrap();
    let r = (size / 7.0_f64).max(1.5);
    assert!(
        rect.inflate(r + 1.5).contains_rect(&ink),
        "{ink:?} vs {rect:?}"
    );
    assert!(ink.width() > rect.width() + r, "the halo widens the ink");
    // Just left of the first glyph's stem the halo shows (red, not white or black).
    let y = (rect.center()[1]) as u32;
    let x = (rect.x0 - 0.5 * r).floor() as u32;
    let p = c.pixel(x, y).unwrap();
    assert!(p.r > 0.9 && p.g < 0.6, "halo pixel {p:?}");
    // Glyphs are drawn over the halo: the darkest pixel of the box is near black.
    let darkest = (rect.y0 as u32..rect.y1 as u32)
        .flat_map(|y| (rect.x0 as u32..rect.x1 as u32).map(move |x| (x, y)))
        .map(|(x, y)| c.pixel(x, y).unwrap().r)
        .fold(1.0f32, f32::min);
    assert!(darkest < 0.15, "darkest {darkest}");
}

#[test]
fn text_size_grows_with_text_and_font_size() {
    let (w1, h1) = Canvas::text_size("M1", 12.0);
    let (w2, h2) = Canvas::text_size("M1", 24.0);
    assert!((w2 / w1 - 2.0).abs() < 0.05 && (h2 / h1 - 2.0).abs() < 0.05);
    assert_eq!(Canvas::text_size("", 12.0).0, 0.0);
}

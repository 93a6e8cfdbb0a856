//! Shapes against their exact areas: black shapes on white, coverage summed over pixels
//! (a pixel's darkness is its covered fraction), compared with the geometric area within
//! what anti-aliasing can move it.

use draw::{Canvas, Rect, Rgb};

/// Summed darkness (1 − red channel) over the canvas, px².
fn ink(c: &Canvas) -> f64 {
    let mut s = 0.0;
    for y in 0..c.height() {
        for x in 0..c.width() {
            s += 1.0 - c.pixel(x, y).unwrap().r as f64;
        }
    }
    s
}

fn white(w: u32, h: u32) -> Canvas {
    Canvas::new(w, h, Rgb::WHITE).unwrap()
}

fn assert_close(got: f64, want: f64, rel: f64, what: &str) {
    assert!(
        (got - want).abs() <= rel * want,
        "{what}: {got:.2} px² vs {want:.2} px² (±{:.1} %)",
        rel * 100.0
    );
}

#[test]
fn disc_coverage_matches_its_area() {
    for (r, cx, cy) in [(3.0, 20.0, 20.0), (7.3, 20.4, 19.7), (15.5, 30.25, 29.9)] {
        let mut c = white(64, 64);
        c.disc([cx, cy], r, Rgb::BLACK);
        assert_close(
            ink(&c),
            std::f64::consts::PI * r * r,
            0.01,
            &format!("disc r {r}"),
        );
    }
}

#[test]
fn disc_is_antialiased_and_centred() {
    let mut c = white(40, 40);
    c.disc([20.0, 20.0], 8.0, Rgb::BLACK);
    assert_eq!(c.pixel(20, 20), Some(Rgb::BLACK));
    assert_eq!(c.pixel(2, 2), Some(Rgb::WHITE));
    // Pixels straddling the edge are partly covered, symmetric about the centre.
    let diag = c.pixel(25, 25).unwrap().r; // centre 25.5: 7.8 px away, on the edge
    assert!(diag > 0.05 && diag < 0.95, "edge pixel {diag}");
    let same = |a: (u32, u32), b: (u32, u32)| {
        (c.pixel(a.0, a.1).unwrap().r - c.pixel(b.0, b.1).unwrap().r).abs() <= 2.0 / 255.0
    };
    assert!(same((25, 25), (14, 14)) && same((27, 20), (12, 20)) && same((20, 27), (20, 12)));
    assert!(c.pixel(27, 20).unwrap().r < 0.1 && c.pixel(28, 20).unwrap().r > 0.9);
}

#[test]
fn ring_coverage_matches_the_annulus() {
    let mut c = white(80, 80);
    let (r, w) = (20.0, 3.0);
    c.ring([40.3, 39.8], r, w, Rgb::BLACK);
    let want = std::f64::consts::PI * ((r + 0.5 * w).powi(2) - (r - 0.5 * w).powi(2));
    assert_close(ink(&c), want, 0.005, "ring");
    assert_eq!(c.pixel(40, 40), Some(Rgb::WHITE), "the middle stays empty");
}

#[test]
fn line_coverage_is_a_capsule() {
    let mut c = white(120, 60);
    let (a, b, w) = ([10.3, 12.0], [100.0, 45.7], 4.0);
    c.line(a, b, w, Rgb::BLACK);
    let len = (b[0] - a[0]).hypot(b[1] - a[1]);
    let want = len * w + std::f64::consts::PI * 0.25 * w * w; // round caps
    assert_close(ink(&c), want, 0.01, "line");
}

#[test]
fn polygon_coverage_matches_its_area_in_either_winding() {
    let tri: [[f64; 2]; 3] = [[10.2, 10.0], [60.0, 15.5], [30.0, 50.3]];
    let area = 0.5
        * ((tri[1][0] - tri[0][0]) * (tri[2][1] - tri[0][1])
            - (tri[2][0] - tri[0][0]) * (tri[1][1] - tri[0][1]))
            .abs();
    for pts in [tri.to_vec(), tri.iter().rev().copied().collect()] {
        let mut c = white(70, 60);
        c.polygon(&pts, Rgb::BLACK);
        assert_close(ink(&c), area, 0.005, "triangle");
    }
}

#[test]
fn polyline_joints_are_not_over_painted() {
    // A zigzag whose joints overlap: one stroke, so its ink is the same whether drawn in
    // one colour (a plain stroke) or with per-vertex colours (colour field + coverage).
    let pts = [[10.0, 10.0], [60.0, 40.0], [15.0, 45.0], [70.0, 12.0]];
    let mut solid = white(80, 60);
    solid.polyline(&pts, 5.0, Rgb::BLACK);
    let mut grad = white(80, 60);
    grad.polyline_gradient(&pts, &[Rgb::BLACK, Rgb::grey(0.001)], 5.0);
    let (a, b) = (ink(&solid), ink(&grad));
    assert!((a - b).abs() < 0.005 * a, "solid {a:.1} vs gradient {b:.1}");
}

#[test]
fn polyline_gradient_interpolates_colours() {
    let mut c = white(100, 20);
    let red = Rgb::new(1.0, 0.0, 0.0);
    let blue = Rgb::new(0.0, 0.0, 1.0);
    c.polyline_gradient(&[[10.0, 10.0], [90.0, 10.0]], &[red, blue], 6.0);
    let a = c.pixel(10, 9).unwrap();
    let m = c.pixel(50, 9).unwrap();
    let b = c.pixel(89, 9).unwrap();
    assert!(a.r > 0.95 && a.b < 0.05, "{a:?}");
    assert!(b.b > 0.95 && b.r < 0.05, "{b:?}");
    assert!(
        (m.r - 0.5).abs() < 0.05 && (m.b - 0.5).abs() < 0.05,
        "{m:?}"
    );
}

#[test]
fn clip_limits_every_shape() {
    let mut c = white(40, 40);
    c.set_clip(Some(Rect::from_xywh(0.0, 0.0, 20.0, 40.0)));
    c.line([0.0, 5.0], [40.0, 5.0], 4.0, Rgb::BLACK);
    c.polyline_gradient(
        &[[0.0, 12.0], [40.0, 12.0]],
        &[Rgb::BLACK, Rgb::grey(0.2)],
        4.0,
    );
    c.disc([20.0, 22.0], 5.0, Rgb::BLACK);
    c.fill_rect(Rect::from_xywh(0.0, 30.0, 40.0, 4.0), Rgb::BLACK);
    c.text(
        [15.0, 36.0],
        "clipped",
        &draw::TextStyle::new(8.0, Rgb::BLACK),
    );
    assert_eq!(c.pixel(10, 5), Some(Rgb::BLACK));
    assert!(c.pixel(10, 12).unwrap().r < 0.1);
    for x in 20..40 {
        for y in 0..40 {
            assert_eq!(
                c.pixel(x, y),
                Some(Rgb::WHITE),
                "({x}, {y}) outside the clip"
            );
        }
    }
    c.set_clip(None);
    c.line([0.0, 5.0], [40.0, 5.0], 4.0, Rgb::BLACK);
    assert_eq!(c.pixel(30, 5), Some(Rgb::BLACK));
}

#[test]
fn fill_rect_fills_pixels_whose_centres_are_inside() {
    let mut c = white(10, 10);
    c.fill_rect(Rect::from_xywh(2.4, 3.0, 3.2, 2.0), Rgb::BLACK);
    // Centres 2.5…5.5 on x (columns 2–5), 3.5 and 4.5 on y (rows 3–4).
    for y in 0..10 {
        for x in 0..10 {
            let inside = (2..=5).contains(&x) && (3..=4).contains(&y);
            let want = if inside { Rgb::BLACK } else { Rgb::WHITE };
            assert_eq!(c.pixel(x, y), Some(want), "({x}, {y})");
        }
    }
}

#[test]
fn attenuation_multiplies_and_copies_compose() {
    let mut c = white(4, 4);
    c.attenuate(1, 1, Rgb::grey(0.5), 1.0);
    c.attenuate(1, 1, Rgb::grey(0.5), 1.0);
    let v = c.pixel(1, 1).unwrap().r;
    assert!((v - 0.25).abs() < 0.01, "two layers of 0.5: {v}");
    c.blend(2, 2, Rgb::BLACK, 0.5);
    assert!((c.pixel(2, 2).unwrap().r - 0.5).abs() < 0.01);
    let mut big = white(8, 8);
    big.draw_canvas(&c, 4, 4);
    assert_eq!(big.pixel(5, 5), c.pixel(1, 1));
    assert_eq!(big.pixel(1, 1), Some(Rgb::WHITE));
}

#[test]
fn degenerate_input_draws_nothing_and_does_not_panic() {
    let mut c = white(20, 20);
    c.disc([f64::NAN, 3.0], 4.0, Rgb::BLACK);
    c.disc([10.0, 10.0], -1.0, Rgb::BLACK);
    c.ring([10.0, 10.0], 0.0, 2.0, Rgb::BLACK);
    c.polyline(&[], 3.0, Rgb::BLACK);
    c.polyline(&[[1.0, 1.0], [5.0, 5.0]], f64::NAN, Rgb::BLACK);
    c.polygon(&[[1.0, 1.0], [5.0, 5.0]], Rgb::BLACK);
    c.polygon(&[[1.0, 1.0], [5.0, 5.0], [f64::INFINITY, 2.0]], Rgb::BLACK);
    c.text(
        [f64::NAN, 1.0],
        "x",
        &draw::TextStyle::new(10.0, Rgb::BLACK),
    );
    c.text([1.0, 1.0], "x", &draw::TextStyle::new(-3.0, Rgb::BLACK));
    c.fill_rect(Rect::from_xywh(50.0, 50.0, 3.0, 3.0), Rgb::BLACK);
    c.fill_rect(Rect::from_xywh(5.0, 5.0, f64::NAN, 3.0), Rgb::BLACK);
    assert_eq!(ink(&c), 0.0);
    // A polyline whose points coincide is a round dot of its width.
    c.polyline(&[[10.0, 10.0], [10.0, 10.0]], 6.0, Rgb::BLACK);
    assert_close(ink(&c), std::f64::consts::PI * 9.0, 0.05, "dot");
    // Far outside the canvas: nothing, no panic.
    let mut d = white(20, 20);
    d.line([-1e9, -1e9], [-1e9 + 5.0, -1e9], 2.0, Rgb::BLACK);
    d.arrow([1e7, 5.0], [1e7 + 30.0, 5.0], 2.0, 6.0, Rgb::BLACK);
    assert_eq!(ink(&d), 0.0);
}

#[test]
fn arrow_points_at_its_tip() {
    let mut c = white(60, 30);
    c.arrow([5.0, 15.0], [55.0, 15.0], 2.0, 12.0, Rgb::BLACK);
    assert!(c.pixel(53, 15).unwrap().r < 0.5, "the head reaches the tip");
    assert_eq!(c.pixel(56, 15), Some(Rgb::WHITE), "and stops there");
    assert!(
        c.pixel(47, 12).unwrap().r < 0.5,
        "the head is wider than the shaft"
    );
    assert_eq!(c.pixel(20, 10), Some(Rgb::WHITE), "the shaft is thin");
    assert_eq!(c.pixel(20, 15), Some(Rgb::BLACK));
}

#[test]
fn bad_sizes_are_errors() {
    assert!(Canvas::new(0, 10, Rgb::WHITE).is_err());
    assert!(Canvas::new(10, draw::MAX_CANVAS_PX + 1, Rgb::WHITE).is_err());
    assert!(Canvas::new(draw::MAX_CANVAS_PX, draw::MAX_CANVAS_PX, Rgb::WHITE).is_err());
}

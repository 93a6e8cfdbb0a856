//! The drawing primitives on their own, one thread: what a frame of `simulate` or the
//! Python `render()` is made of. Whole pictures are timed by `endonav bench draw`.
//!
//! Run: `cargo bench -p endonav-draw --bench draw`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use draw::{draw_colorbar, Anchor, Canvas, Colormap, Rect, Rgb, TextStyle};

/// A 200-point wiggly trail across a 900 × 900 px canvas, with per-vertex colours.
fn trail() -> (Vec<[f64; 2]>, Vec<Rgb>) {
    let pts: Vec<[f64; 2]> = (0..200)
        .map(|i| {
            let t = i as f64 / 199.0;
            [100.0 + 700.0 * t, 450.0 + 300.0 * (6.0 * t).sin()]
        })
        .collect();
    let cols = (0..200)
        .map(|i| Colormap::GreenRed.at((i % 37) as f64 / 36.0))
        .collect();
    (pts, cols)
}

fn bench_primitives(c: &mut Criterion) {
    let base = Canvas::new(900, 900, Rgb::WHITE).unwrap();
    let (pts, cols) = trail();
    let mut g = c.benchmark_group("draw");
    g.bench_function("clone_900x900", |b| b.iter(|| black_box(base.clone())));
    g.bench_function("polyline_200_solid", |b| {
        let mut cv = base.clone();
        b.iter(|| cv.polyline(black_box(&pts), 2.0, Rgb::BLACK))
    });
    g.bench_function("polyline_200_gradient", |b| {
        let mut cv = base.clone();
        b.iter(|| cv.polyline_gradient(black_box(&pts), &cols, 2.0))
    });
    g.bench_function("disc_r5", |b| {
        let mut cv = base.clone();
        b.iter(|| cv.disc(black_box([450.3, 450.7]), 5.0, Rgb::BLACK))
    });
    g.bench_function("text_12px_halo", |b| {
        let mut cv = base.clone();
        let st = TextStyle::new(12.0, Rgb::BLACK).halo(Rgb::WHITE);
        b.iter(|| cv.text(black_box([200.0, 200.0]), "L M2 inf · 12.3 mN", &st))
    });
    g.bench_function("colorbar", |b| {
        let mut cv = base.clone();
        let st = TextStyle::new(11.0, Rgb::BLACK).anchor(Anchor::Left);
        let r = Rect::from_xywh(500.0, 30.0, 300.0, 12.0);
        b.iter(|| draw_colorbar(&mut cv, r, Colormap::GreenRed, 0.0, 0.07, "N", &st))
    });
    g.finish();
}

criterion_group!(benches, bench_primitives);
criterion_main!(benches);

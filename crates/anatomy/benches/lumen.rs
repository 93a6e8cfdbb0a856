//! Lumen queries per second (the simulator's hot path) and distance-field lookups.
//!
//! Run: `cargo bench -p endonav-anatomy --bench lumen`. Each benchmark answers a fixed batch
//! of points (throughput = queries), on one thread.

#[path = "../tests/lumen_fixtures/mod.rs"]
mod lumen_fixtures;

use std::hint::black_box;

use anatomy::{
    CenterlineLocation, DistanceField, Lumen, MeshLumen, MeshLumenParams, PathGraph, TubeLumen,
};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use glam::DVec3;
use lumen_fixtures::{near_wall_points, realistic_tree, tube_mesh};

/// Points per batch.
const N: usize = 100_000;

fn bench_tube(c: &mut Criterion) {
    let tree = realistic_tree();
    let lumen = TubeLumen::new(&tree).unwrap();
    let stats = lumen.grid_stats();
    eprintln!(
        "tube: {} primitives, {} cells of {} mm, {:.1} candidates/cell, {} kB",
        lumen.primitive_count(),
        stats.stored_cells,
        stats.cell_mm,
        stats.mean_candidates,
        stats.bytes / 1024
    );
    // Rod nodes are inside or just outside the wall: ±1 mm of it, random order (worst case
    // for caches), and a coherent walk along the ICA (what a rod looks like).
    let random = near_wall_points(&tree, N, 1.0, 1);
    let ica = &tree.branches[0];
    let len = ica.length_mm();
    let walk: Vec<DVec3> = (0..N)
        .map(|k| {
            let s = len * (k % 1000) as f64 / 1000.0;
            let (p, r) = ica.sample(s);
            let a = k as f64 * 0.37;
            p + DVec3::new(a.cos(), a.sin(), 0.0) * (0.9 * r)
        })
        .collect();
    let mut g = c.benchmark_group("lumen");
    g.throughput(Throughput::Elements(N as u64));
    g.bench_function("tube_wall_near_wall_random", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for p in &random {
                let w = lumen.wall(black_box(*p));
                acc += w.signed_distance_mm + w.normal.x;
            }
            acc
        })
    });
    g.bench_function("tube_wall_rod_walk", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for p in &walk {
                let w = lumen.wall(black_box(*p));
                acc += w.signed_distance_mm + w.normal.x;
            }
            acc
        })
    });
    g.bench_function("tube_nearest_centerline_random", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for p in &random {
                acc += lumen.nearest_centerline(black_box(*p)).arc_mm;
            }
            acc
        })
    });

    let graph = PathGraph::new(&tree).unwrap();
    let m1 = &tree.branches[1];
    let target = CenterlineLocation::on_branch(&tree, 1, 0.8 * m1.length_mm()).unwrap();
    let field = DistanceField::to_target(&graph, &target).unwrap();
    let locations: Vec<CenterlineLocation> = random
        .iter()
        .map(|p| lumen.nearest_centerline(*p))
        .collect();
    g.bench_function("distance_field_lookup", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for l in &locations {
                acc += field.distance_mm(black_box(l));
            }
            acc
        })
    });
    g.finish();
}

fn bench_mesh(c: &mut Criterion) {
    // An imported-like wall: the realistic ICA as a closed tube mesh, 24 vertices per ring.
    let tree = realistic_tree();
    let mesh = tube_mesh(&tree.branches[0], 24, false);
    let lumen = MeshLumen::with_params(
        &mesh,
        MeshLumenParams {
            band_mm: 3.0,
            ..MeshLumenParams::default()
        },
    )
    .unwrap();
    let stats = lumen.grid_stats();
    eprintln!(
        "mesh: {} triangles, {} cells of {} mm, {:.1} candidates/cell, {} kB",
        lumen.triangle_count(),
        stats.stored_cells,
        stats.cell_mm,
        stats.mean_candidates,
        stats.bytes / 1024
    );
    let only_ica = anatomy::VesselTree {
        branches: vec![tree.branches[0].clone()],
        joints: vec![],
    };
    let points = near_wall_points(&only_ica, N / 10, 1.0, 2);
    let mut g = c.benchmark_group("lumen");
    g.throughput(Throughput::Elements(points.len() as u64));
    g.bench_function("mesh_wall_near_wall_random", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for p in &points {
                let w = lumen.wall(black_box(*p));
                acc += w.signed_distance_mm + w.normal.x;
            }
            acc
        })
    });
    g.finish();
}

criterion_group!(benches, bench_tube, bench_mesh);
criterion_main!(benches);

//! Lumen queries per second (the simulator's hot path) and distance-field lookups, on the
//! built-in case `vasc01`.
//!
//! Run: `cargo bench -p endonav-anatomy --bench lumen`. Each benchmark answers a fixed batch
//! of points (throughput = queries), on one thread.

#[path = "../tests/lumen_fixtures/mod.rs"]
mod lumen_fixtures;

use std::hint::black_box;

use anatomy::{
    builtin_case, lumen_surface, Artery, CenterlineLocation, DistanceField, Lumen, MeshLumen,
    PathGraph, Side, TubeLumen,
};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use glam::DVec3;
use lumen_fixtures::near_wall_points;

/// Points per batch.
const N: usize = 100_000;

fn bench_tube(c: &mut Criterion) {
    let case = builtin_case("vasc01").unwrap();
    let tree = &case.tree;
    let lumen = TubeLumen::new(tree).unwrap();
    let stats = lumen.grid_stats();
    eprintln!(
        "vasc01 tubes: {} primitives, {} cells of {} mm, {:.1} candidates/cell, {} kB",
        lumen.primitive_count(),
        stats.stored_cells,
        stats.cell_mm,
        stats.mean_candidates,
        stats.bytes / 1024
    );
    // Rod nodes are inside or just outside the wall: ±1 mm of it, in random order over the
    // whole tree (worst case for caches), and a coherent walk up the right ICA at 0.9 of the
    // radius from the centerline (what a rod's nodes look like).
    let random = near_wall_points(tree, N, 1.0, 1);
    let walk = ica_walk(tree, N);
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

    let graph = PathGraph::new(tree).unwrap();
    let target = case.targets[0];
    let target = CenterlineLocation::on_branch(tree, target.branch, target.arc_mm).unwrap();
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
    // An imported-like wall: the whole vasc01 lumen as a closed mesh (marching tetrahedra on
    // 0.4 mm voxels, as `endonav anatomy export` makes), ~360 000 triangles.
    let case = builtin_case("vasc01").unwrap();
    let tree = &case.tree;
    let tube = TubeLumen::new(tree).unwrap();
    let mesh = lumen_surface(&tube, tree.bounds_mm(), 0.4).unwrap();
    let lumen = MeshLumen::new(&mesh).unwrap();
    eprintln!(
        "vasc01 wall mesh: {} triangles, {} hierarchy nodes",
        lumen.triangle_count(),
        lumen.node_count()
    );
    let points = near_wall_points(tree, N / 10, 1.0, 2);
    let walk = ica_walk(tree, N / 10);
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
    g.bench_function("mesh_wall_rod_walk", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for p in &walk {
                let w = lumen.wall(black_box(*p));
                acc += w.signed_distance_mm + w.normal.x;
            }
            acc
        })
    });
    g.finish();
}

/// `n` points walking up the right ICA, 1000 steps per pass, at 0.9 of the radius from the
/// centerline and turning about it (what a rod's nodes look like).
fn ica_walk(tree: &anatomy::VesselTree, n: usize) -> Vec<DVec3> {
    let ica = &tree.branches[tree.find_one(Artery::Ica, Side::Right).unwrap()];
    let len = ica.length_mm();
    (0..n)
        .map(|k| {
            let s = len * (k % 1000) as f64 / 1000.0;
            let (p, r) = ica.sample(s);
            let a = k as f64 * 0.37;
            p + DVec3::new(a.cos(), a.sin(), 0.0) * (0.9 * r)
        })
        .collect()
}

criterion_group!(benches, bench_tube, bench_mesh);
criterion_main!(benches);

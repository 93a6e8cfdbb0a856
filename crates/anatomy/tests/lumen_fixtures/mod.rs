//! Hand-built trees and meshes shared by the lumen and path tests and the lumen benchmark.
#![allow(dead_code)]

use anatomy::{Artery, Branch, BranchEnd, Joint, Label, Side, TriMesh, VesselTree};
use glam::DVec3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A branch from points and radii.
pub fn branch(name: &str, artery: Artery, points_mm: Vec<DVec3>, radii_mm: Vec<f64>) -> Branch {
    Branch {
        name: name.into(),
        label: Label::new(artery, Side::Right),
        points_mm,
        radii_mm,
        segments: vec![],
    }
}

/// A realistic right anterior circulation, ~400 points, radii 1–3 mm:
/// - 0 "R ICA": 230 points (~0.6 mm apart), a curved siphon-like path upward, radius 3.0 → 2.0;
/// - 1 "R M1": from the ICA end, tapered (1.6 → 1.0) and curving laterally, 110 points;
/// - 2 "R A1": from the ICA end (the Y split), medial and up, 1.2 → 1.0, 50 points;
/// - 3 "R PComm": a side branch leaving mid-ICA (point 190), radius 0.8, 20 points.
pub fn realistic_tree() -> VesselTree {
    let n_ica = 230;
    let mut ica_p = Vec::new();
    let mut ica_r = Vec::new();
    for k in 0..n_ica {
        let t = k as f64 / (n_ica - 1) as f64;
        let z = 110.0 * t;
        // A siphon: an S-bend in the y–z plane plus a gentle lateral drift.
        let y = 8.0 * (std::f64::consts::PI * 2.0 * t).sin() * t;
        let x = 3.0 * t * t;
        ica_p.push(DVec3::new(x, y, z));
        ica_r.push(3.0 - 1.0 * t);
    }
    let top = *ica_p.last().unwrap();
    let n_m1 = 110;
    let mut m1_p = Vec::new();
    let mut m1_r = Vec::new();
    for k in 0..n_m1 {
        let t = k as f64 / (n_m1 - 1) as f64;
        // Lateral (+x for the patient's left; here just "outward"), bending upward: a quarter
        // circle of radius 30 mm followed by its tangent.
        let phi = 0.9 * t;
        m1_p.push(top + DVec3::new(30.0 * phi.sin(), -2.0 * t, 30.0 * (1.0 - phi.cos())));
        m1_r.push(1.6 - 0.6 * t);
    }
    let n_a1 = 50;
    let mut a1_p = Vec::new();
    let mut a1_r = Vec::new();
    for k in 0..n_a1 {
        let t = k as f64 / (n_a1 - 1) as f64;
        a1_p.push(top + DVec3::new(-14.0 * t, -6.0 * t, 10.0 * t * t + 4.0 * t));
        a1_r.push(1.2 - 0.2 * t);
    }
    let host = 190;
    let base = ica_p[host];
    let n_pc = 20;
    let pc_p: Vec<DVec3> = (0..n_pc)
        .map(|k| {
            let t = k as f64 / (n_pc - 1) as f64;
            base + DVec3::new(2.0 * t, 12.0 * t, 1.0 * t)
        })
        .collect();
    VesselTree {
        branches: vec![
            branch("R ICA", Artery::Ica, ica_p, ica_r),
            branch("R M1", Artery::M1, m1_p, m1_r),
            branch("R A1", Artery::A1, a1_p, a1_r),
            branch("R PComm", Artery::PComm, pc_p, vec![0.8; n_pc]),
        ],
        joints: vec![
            Joint {
                branch: 1,
                end: BranchEnd::Start,
                host: 0,
                host_point: n_ica - 1,
            },
            Joint {
                branch: 2,
                end: BranchEnd::Start,
                host: 0,
                host_point: n_ica - 1,
            },
            Joint {
                branch: 3,
                end: BranchEnd::Start,
                host: 0,
                host_point: host,
            },
        ],
    }
}

/// `n` random points within ±`band_mm` of the tube surface of `tree`: a random branch (by
/// length), arc length, and direction; a third of them around the joints' host points.
pub fn near_wall_points(tree: &VesselTree, n: usize, band_mm: f64, seed: u64) -> Vec<DVec3> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let lengths: Vec<f64> = tree.branches.iter().map(|b| b.length_mm()).collect();
    let total: f64 = lengths.iter().sum();
    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        let dir = random_unit(&mut rng);
        if !tree.joints.is_empty() && out.len() % 3 == 0 {
            let j = tree.joints[rng.random_range(0..tree.joints.len())];
            let h = &tree.branches[j.host];
            let c = h.points_mm[j.host_point];
            let r = h.radii_mm[j.host_point];
            out.push(c + dir * (r + rng.random_range(-band_mm..band_mm)));
            continue;
        }
        let mut pick = rng.random_range(0.0..total);
        let mut bi = 0;
        while bi + 1 < lengths.len() && pick > lengths[bi] {
            pick -= lengths[bi];
            bi += 1;
        }
        let b = &tree.branches[bi];
        let s = rng.random_range(0.0..lengths[bi]);
        let (c, r) = b.sample(s);
        out.push(c + dir * (r + rng.random_range(-band_mm..band_mm)));
    }
    out
}

/// A uniformly random unit vector.
pub fn random_unit(rng: &mut ChaCha8Rng) -> DVec3 {
    loop {
        let v = DVec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let l = v.length();
        if l > 0.1 && l <= 1.0 {
            return v / l;
        }
    }
}

/// An icosphere of radius `r_mm` about `c`, subdivided `levels` times, outward-oriented.
pub fn icosphere(c: DVec3, r_mm: f64, levels: usize) -> TriMesh {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut v: Vec<DVec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| DVec3::new(x, y, z).normalize())
    .collect();
    let mut f: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..levels {
        let mut mid = std::collections::HashMap::new();
        let mut next = Vec::new();
        let mut midpoint = |a: u32, b: u32, v: &mut Vec<DVec3>| -> u32 {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                v.push(((v[a as usize] + v[b as usize]) * 0.5).normalize());
                (v.len() - 1) as u32
            })
        };
        for [a, b, cc] in f {
            let ab = midpoint(a, b, &mut v);
            let bc = midpoint(b, cc, &mut v);
            let ca = midpoint(cc, a, &mut v);
            next.extend([[a, ab, ca], [b, bc, ab], [cc, ca, bc], [ab, bc, ca]]);
        }
        f = next;
    }
    // Make every face outward (the base table mixes orientations in some listings).
    for tri in &mut f {
        let (a, b, cc) = (v[tri[0] as usize], v[tri[1] as usize], v[tri[2] as usize]);
        if (b - a).cross(cc - a).dot(a + b + cc) < 0.0 {
            tri.swap(1, 2);
        }
    }
    TriMesh {
        vertices_mm: v.into_iter().map(|p| c + p * r_mm).collect(),
        triangles: f,
    }
}

/// A closed tube mesh around one branch: `ring` vertices per centerline point on a
/// rotation-minimising frame, outward triangles, and flat caps (fans to the end centres)
/// unless `open`.
pub fn tube_mesh(b: &Branch, ring: usize, open: bool) -> TriMesh {
    let p = &b.points_mm;
    let n = p.len();
    let tangent = |k: usize| -> DVec3 {
        let (a, c) = (p[k.saturating_sub(1)], p[(k + 1).min(n - 1)]);
        (c - a).normalize()
    };
    let mut t_prev = tangent(0);
    let mut u = t_prev.any_orthonormal_vector();
    let mut verts = Vec::new();
    for (k, (c, r)) in p.iter().zip(&b.radii_mm).enumerate() {
        let t = tangent(k);
        // Rotate u by the rotation taking t_prev to t (parallel transport).
        let axis = t_prev.cross(t);
        let s = axis.length();
        if s > 1e-12 {
            let angle = s.atan2(t_prev.dot(t));
            u = glam::DQuat::from_axis_angle(axis / s, angle) * u;
        }
        u = (u - t * u.dot(t)).normalize();
        let w = t.cross(u);
        for j in 0..ring {
            let phi = 2.0 * std::f64::consts::PI * j as f64 / ring as f64;
            verts.push(*c + (u * phi.cos() + w * phi.sin()) * *r);
        }
        t_prev = t;
    }
    let mut tris = Vec::new();
    let id = |k: usize, j: usize| (k * ring + j % ring) as u32;
    for k in 0..n - 1 {
        for j in 0..ring {
            // Ring order is counter-clockwise about +t, so (k,j),(k,j+1),(k+1,j+1) faces out.
            tris.push([id(k, j), id(k, j + 1), id(k + 1, j + 1)]);
            tris.push([id(k, j), id(k + 1, j + 1), id(k + 1, j)]);
        }
    }
    if !open {
        let c0 = verts.len() as u32;
        verts.push(p[0]);
        let c1 = verts.len() as u32;
        verts.push(p[n - 1]);
        for j in 0..ring {
            tris.push([c0, id(0, j + 1), id(0, j)]);
            tris.push([c1, id(n - 1, j), id(n - 1, j + 1)]);
        }
    }
    let mesh = TriMesh {
        vertices_mm: verts,
        triangles: tris,
    };
    // Sanity: outward orientation means positive signed volume.
    let vol: f64 = mesh
        .triangles
        .iter()
        .map(|t| {
            let (a, b, c) = (
                mesh.vertices_mm[t[0] as usize],
                mesh.vertices_mm[t[1] as usize],
                mesh.vertices_mm[t[2] as usize],
            );
            a.dot(b.cross(c)) / 6.0
        })
        .sum();
    assert!(open || vol > 0.0, "tube mesh is inside out");
    mesh
}

//! Branch selection at a literature ICA terminus: the ICA (radius 1.45 mm) ends in the M1
//! (radius 1.25 mm) leaving at 44° and the A1 (radius 0.95 mm) at 100° to its axis, on
//! opposite sides in one plane (ICA–MCA 43.7 ± 9.4°, total bifurcation 143.7 ± 10.7°,
//! Acta Neurochir, doi 10.1007/s00701-005-0682-4; radii from the ICA/MCA/ACA diameters
//! 2.9/2.5/1.9 mm there). With the wire leading the catheter by 10 mm and its tip turned
//! toward a branch, pushing both devices enters that branch, from small offsets of the
//! insertion point.

use anatomy::{Artery, Branch, BranchEnd, Joint, Label, Lumen, Side, TubeLumen, VesselTree};
use glam::DVec3;
use physics::{Action, Device, DeviceAction, DriveLimits, Insertion, Sim, SimParams};

const ICA_R: f64 = 1.45;
const M1_R: f64 = 1.25;
const A1_R: f64 = 0.95;
const M1_ANGLE_DEG: f64 = 44.0;
const A1_ANGLE_DEG: f64 = 100.0;
/// The insertion point lies this far proximal of the terminus on the ICA, mm.
const INSERTION_MM: f64 = 30.0;

/// Unit direction at `deg` from the ICA axis (+z) toward +x (negative: toward −x).
fn at_angle(deg: f64) -> DVec3 {
    let a = deg.to_radians();
    DVec3::new(a.sin(), 0.0, a.cos())
}

fn m1_dir() -> DVec3 {
    at_angle(M1_ANGLE_DEG)
}

fn a1_dir() -> DVec3 {
    at_angle(-A1_ANGLE_DEG)
}

/// A straight branch from `from` along `dir`, points every 1 mm.
fn branch(name: &str, artery: Artery, from: DVec3, dir: DVec3, length: f64, r: f64) -> Branch {
    let n = length.round() as usize;
    Branch {
        name: name.into(),
        label: Label::new(artery, Side::Right),
        points_mm: (0..=n).map(|k| from + dir * k as f64).collect(),
        radii_mm: vec![r; n + 1],
        segments: Vec::new(),
    }
}

/// The terminus at the origin, the ICA along +z up to it (x–z plane: M1 toward +x, A1
/// toward −x).
fn terminus() -> VesselTree {
    let ica = branch("ICA", Artery::Ica, DVec3::Z * -60.0, DVec3::Z, 60.0, ICA_R);
    let last = ica.points_mm.len() - 1;
    let tree = VesselTree {
        branches: vec![
            ica,
            branch("M1", Artery::M1, DVec3::ZERO, m1_dir(), 22.0, M1_R),
            branch("A1", Artery::A1, DVec3::ZERO, a1_dir(), 14.0, A1_R),
        ],
        joints: [1, 2]
            .map(|b| Joint {
                branch: b,
                end: BranchEnd::Start,
                host: 0,
                host_point: last,
            })
            .to_vec(),
    };
    tree.validate().expect("valid terminus");
    tree
}

/// Which branch a point is in: "M1" or "A1" when it lies inside that branch's tube at least
/// 3 mm from the terminus, "ICA" when inside the ICA below the terminus, else "junction".
fn where_is(p: DVec3) -> &'static str {
    let inside = |dir: DVec3, r: f64| {
        let along = p.dot(dir);
        along >= 3.0 && (p - dir * along).length() < r
    };
    if inside(m1_dir(), M1_R) {
        "M1"
    } else if inside(a1_dir(), A1_R) {
        "A1"
    } else if p.z < -1.0 {
        "ICA"
    } else {
        "junction"
    }
}

/// One trial: insertion offset laterally by `offset_mm`, both devices turned so that their
/// tips bend toward `toward` (in the x–z plane), the wire advanced 10 mm, then both pushed
/// until the wire tip is 12 mm beyond the terminus (arc length). Returns where the wire tip
/// ends.
fn trial(p: SimParams, lumen: &TubeLumen, offset_mm: DVec3, toward: DVec3) -> &'static str {
    let ins = Insertion {
        point_mm: DVec3::Z * -INSERTION_MM + offset_mm,
        direction: DVec3::Z,
    };
    let mut sim = Sim::new(p, DriveLimits::default(), ins).expect("valid set-up");
    let [_, u, v] = sim.base_frame();
    let aim = toward.dot(v).atan2(toward.dot(u));
    sim.reset(aim, aim);
    let push = |v: f64| DeviceAction {
        translation_mm_s: v,
        rotation_rad_s: 0.0,
    };
    let dt = sim.drive().control_dt_s;
    // the wire 10 mm ahead: 3 steps at 25 mm/s
    for _ in 0..3 {
        sim.step(
            lumen,
            &Action {
                guidewire: push(10.0 / (3.0 * dt)),
                catheter: push(0.0),
            },
        )
        .expect("wire ahead");
    }
    // then both together
    let goal = INSERTION_MM + 12.0;
    for _ in 0..40 {
        if sim.inserted_length_mm(Device::Guidewire) >= goal {
            break;
        }
        let both = push(25.0);
        sim.step(
            lumen,
            &Action {
                guidewire: both,
                catheter: both,
            },
        )
        .expect("pushing the pair");
    }
    // every node stayed in the lumen (its surface, at least the wire's, within 0.1 mm)
    let r_wire = p.guidewire.outer_radius_mm();
    for x in sim.nodes_mm() {
        assert!(lumen.wall(*x).signed_distance_mm + r_wire <= 0.1);
    }
    where_is(sim.tip_mm(Device::Guidewire))
}

/// The 16 start offsets: 8 directions at 0.15 and 0.3 mm from the ICA axis.
fn offsets() -> Vec<DVec3> {
    let mut v = Vec::new();
    for r in [0.15, 0.3] {
        for k in 0..8 {
            let a = k as f64 * std::f64::consts::FRAC_PI_4;
            v.push(DVec3::new(a.cos(), a.sin(), 0.0) * r);
        }
    }
    v
}

/// Share of the 16 trials aimed at `toward` whose wire tip ends in `want`.
fn success(p: SimParams, toward: DVec3, want: &str) -> f64 {
    let lumen = TubeLumen::new(&terminus()).expect("lumen");
    let mut hits = 0;
    let mut seen = Vec::new();
    for off in offsets() {
        let got = trial(p, &lumen, off, toward);
        hits += usize::from(got == want);
        seen.push(got);
    }
    let share = hits as f64 / 16.0;
    eprintln!("terminus, aimed at {want}: {hits}/16 entered it ({seen:?})");
    share
}

fn params() -> SimParams {
    let mut p = SimParams::default();
    p.solver.timings = false;
    p
}

#[test]
fn aimed_at_the_a1_the_leading_wire_enters_the_a1() {
    // the A1 leaves toward −x
    assert!(success(params(), -DVec3::X, "A1") >= 0.9);
}

#[test]
fn aimed_at_the_m1_the_leading_wire_enters_the_m1() {
    assert!(success(params(), DVec3::X, "M1") >= 0.9);
}

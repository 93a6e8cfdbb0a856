//! The internal carotid artery: landmarks, the shape knob, and the tortuosity solve.
//!
//! Built in a side-local frame (ℓ, y, z): ℓ is the distance from the midline (lateral
//! positive), y and z are LPS (posterior, superior). The caller mirrors ℓ onto ±x.

use glam::DVec3;

use super::curves::{catmull_rom, cumulative, perpendicular, resample, smoothstep};
use super::{Draw, GeneratorParams, SideDraws, SiphonShape};
use crate::error::{AnatomyError, Result};
use crate::morphometry::tortuosity;
use crate::tree::{IcaSegment, SegmentMark};

/// Smallest ICA tortuosity the generator accepts as a request.
pub const MIN_TORTUOSITY: f64 = 1.02;
/// Largest ICA tortuosity the generator accepts as a request.
pub const MAX_TORTUOSITY: f64 = 2.5;

/// Range of the shape knob: below 0.3 the siphon is barely there; above 4 the cervical coil
/// (18 mm) is as large as any reported.
const KNOB_MIN: f64 = 0.3;
const KNOB_MAX: f64 = 5.0;
/// Cervical coil amplitude per unit of knob above 1, mm.
const COIL_MM_PER_KNOB: f64 = 5.0;
/// How much deeper the petrous and siphon curves get as the knob goes from 1 to 2.
const SIPHON_GAIN_ABOVE_ONE: f64 = 0.25;
/// Dense sampling step of the natural course, mm.
const DENSE_STEP_MM: f64 = 0.25;
/// The last part of the ICA that keeps its natural shape whatever the knob (the
/// supraclinoid segment, so the terminus geometry is stable): weight ramps over
/// [S − END_KEEP_FROM, S − END_KEEP_TO] of the natural length S.
const END_KEEP_FROM_MM: f64 = 20.0;
const END_KEEP_TO_MM: f64 = 8.0;

/// Siphon landmark templates (dy, dz) in mm relative to the clinoid point (C6 start),
/// ordered from distal (just below the clinoid) to proximal (toward the petrous apex).
fn siphon_template(shape: SiphonShape) -> &'static [(f64, f64)] {
    match shape {
        SiphonShape::U => &[
            (-5.0, -2.5),
            (-6.5, -6.0),
            (-4.0, -9.5),
            (2.0, -10.5),
            (8.0, -10.0),
            (12.0, -12.0),
            (12.5, -17.0),
        ],
        SiphonShape::V => &[
            (-4.5, -3.0),
            (-5.5, -6.5),
            (0.0, -10.0),
            (6.0, -13.0),
            (10.0, -16.0),
            (11.5, -19.0),
        ],
        SiphonShape::C => &[
            (-5.5, -2.0),
            (-8.0, -6.0),
            (-6.5, -11.0),
            (-1.0, -14.0),
            (5.0, -15.0),
            (10.0, -16.5),
            (12.0, -19.0),
        ],
        SiphonShape::S => &[
            (-5.0, -2.5),
            (-6.5, -6.5),
            (-3.0, -9.5),
            (2.0, -8.5),
            (6.0, -10.5),
            (7.0, -15.0),
            (10.0, -18.5),
            (12.5, -19.5),
        ],
    }
}

/// Random draws for one ICA (side-local frame, mm).
#[derive(Clone, Debug)]
pub(crate) struct IcaDraws {
    terminus: DVec3,
    supraclinoid_dir: DVec3,
    supraclinoid_len: f64,
    siphon_scale: f64,
    siphon_jitter: [(f64, f64); 8],
    lacerum_ell: f64,
    lacerum_dy: f64,
    lacerum_dz: f64,
    petrous_h_len: f64,
    petrous_h_dir: DVec3,
    petrous_v_len: f64,
    cervical_len: f64,
    origin_dl: f64,
    origin_dy: f64,
    cervical_jitter: [(f64, f64); 2],
    coil_phase: f64,
    coil_turns: f64,
    coil_right_handed: bool,
}

impl IcaDraws {
    pub(crate) fn draw(d: &mut Draw, params: &GeneratorParams) -> Self {
        let terminus = DVec3::new(
            d.normal(13.0, 1.0, 11.0, 15.0),
            d.normal(0.0, 1.5, -3.0, 3.0),
            d.normal(0.0, 1.0, -2.0, 2.0),
        );
        let supraclinoid_dir = DVec3::new(
            d.normal(0.3, 0.08, 0.1, 0.5),
            d.normal(0.35, 0.1, 0.1, 0.6),
            0.88,
        )
        .normalize();
        let supraclinoid_len = d.normal(12.0, 2.0, 9.0, 16.0);
        let siphon_scale = d.normal(1.0, 0.1, 0.8, 1.2);
        let mut siphon_jitter = [(0.0, 0.0); 8];
        for j in &mut siphon_jitter {
            *j = (d.normal(0.0, 0.5, -1.0, 1.0), d.normal(0.0, 0.5, -1.0, 1.0));
        }
        let lacerum_ell = d.normal(12.5, 1.0, 10.5, 14.5);
        let lacerum_dy = d.normal(13.0, 1.5, 10.0, 16.0);
        let lacerum_dz = d.normal(-22.0, 2.0, -26.0, -19.0);
        let petrous_h_len = d.normal(20.0, 2.5, 15.0, 25.0);
        let petrous_h_dir = DVec3::new(
            0.65 + d.normal(0.0, 0.08, -0.15, 0.15),
            0.72 + d.normal(0.0, 0.08, -0.15, 0.15),
            -0.2 + d.normal(0.0, 0.05, -0.1, 0.1),
        )
        .normalize();
        let petrous_v_len = d.normal(12.0, 2.0, 8.0, 16.0);
        let mean = params.cervical_length_mm;
        let cervical_len = d.normal(mean, 10.0, mean - 20.0, mean + 25.0);
        let origin_dl = d.normal(-2.0, 2.0, -6.0, 2.0);
        let origin_dy = d.normal(-4.0, 3.0, -10.0, 2.0);
        let mut cervical_jitter = [(0.0, 0.0); 2];
        for j in &mut cervical_jitter {
            *j = (d.normal(0.0, 2.0, -4.0, 4.0), d.normal(0.0, 2.0, -4.0, 4.0));
        }
        IcaDraws {
            terminus,
            supraclinoid_dir,
            supraclinoid_len,
            siphon_scale,
            siphon_jitter,
            lacerum_ell,
            lacerum_dy,
            lacerum_dz,
            petrous_h_len,
            petrous_h_dir,
            petrous_v_len,
            cervical_len,
            origin_dl,
            origin_dy,
            cervical_jitter,
            coil_phase: d.uniform(0.0, std::f64::consts::TAU),
            coil_turns: d.uniform(1.0, 1.5),
            coil_right_handed: d.chance(0.5),
        }
    }
}

/// The natural course and everything the knob needs, precomputed.
struct Natural {
    /// Dense natural centerline, side-local frame, mm.
    points: Vec<DVec3>,
    /// Straight origin–terminus line at the same arc-length fractions.
    chord: Vec<DVec3>,
    /// Weight in [0, 1] that keeps the natural shape near the terminus.
    keep: Vec<f64>,
    /// Unit-amplitude cervical coil offset at each point.
    coil: Vec<DVec3>,
    /// Dense indices where the petrous, cavernous and supraclinoid segments start.
    marks: [usize; 3],
}

fn natural(a: &IcaDraws, shape: SiphonShape) -> Natural {
    let t = a.terminus;
    let c6 = t - a.supraclinoid_dir * a.supraclinoid_len;
    let la = DVec3::new(a.lacerum_ell, c6.y + a.lacerum_dy, c6.z + a.lacerum_dz);
    let template = siphon_template(shape);
    let n = template.len();
    let siphon: Vec<DVec3> = template
        .iter()
        .enumerate()
        .map(|(i, (dy, dz))| {
            let f = (i + 1) as f64 / (n + 1) as f64;
            let ell = c6.x + 0.5 + f * (la.x - c6.x - 0.5);
            let (jy, jz) = a.siphon_jitter[i];
            DVec3::new(
                ell,
                c6.y + a.siphon_scale * dy + jy,
                c6.z + a.siphon_scale * dz + jz,
            )
        })
        .collect();
    let gp = la + a.petrous_h_dir * a.petrous_h_len;
    let sb = gp + DVec3::new(0.5, 1.0, -a.petrous_v_len);
    let o = sb + DVec3::new(a.origin_dl, a.origin_dy, -0.99 * a.cervical_len);
    let cj = a.cervical_jitter;
    let c1 = sb + (o - sb) * (2.0 / 3.0) + DVec3::new(cj[0].0, cj[0].1, 0.0);
    let c2 = sb + (o - sb) * (1.0 / 3.0) + DVec3::new(cj[1].0, cj[1].1, 0.0);

    let mut ctrl = vec![o - (c1 - o).normalize() * 10.0, o, c1, c2, sb, gp, la];
    ctrl.extend(siphon.iter().rev());
    ctrl.push(c6);
    ctrl.push(t);
    ctrl.push(t + a.supraclinoid_dir * 10.0);
    let (points, cmarks) = catmull_rom(&ctrl, DENSE_STEP_MM);
    // cmarks[k] is the dense index of ctrl[k + 1]: o=0, c1, c2, sb=3, gp, la=5, …, c6.
    let marks = [cmarks[3], cmarks[5], cmarks[cmarks.len() - 2]];

    let cum = cumulative(&points);
    let total = *cum.last().unwrap();
    let (p0, p1) = (points[0], *points.last().unwrap());
    let chord = cum.iter().map(|s| p0.lerp(p1, s / total)).collect();
    let keep = cum
        .iter()
        .map(|s| smoothstep((s - (total - END_KEEP_FROM_MM)) / (END_KEEP_FROM_MM - END_KEEP_TO_MM)))
        .collect();
    // Helical coil around the cervical axis over [25 mm, skull base − 8 mm].
    let axis = (sb - o).normalize();
    let e1 = perpendicular(DVec3::X, axis);
    let e2 = axis.cross(e1) * if a.coil_right_handed { 1.0 } else { -1.0 };
    let (sa, sbm) = (25.0, cum[marks[0]] - 8.0);
    let coil = cum
        .iter()
        .map(|s| {
            if sbm <= sa || *s <= sa || *s >= sbm {
                return DVec3::ZERO;
            }
            let v = (s - sa) / (sbm - sa);
            let env = (std::f64::consts::PI * v).sin().powi(2);
            let ph = std::f64::consts::TAU * a.coil_turns * v + a.coil_phase;
            (e1 * ph.cos() + e2 * ph.sin()) * env
        })
        .collect();
    Natural {
        points,
        chord,
        keep,
        coil,
        marks,
    }
}

/// Scale of the landmarks' offsets from the chord at knob `k`: `k` up to 1, then up to
/// [`SIPHON_GAIN_ABOVE_ONE`] more between knob 1 and 2.
fn offset_scale(k: f64) -> f64 {
    if k <= 1.0 {
        k
    } else {
        1.0 + SIPHON_GAIN_ABOVE_ONE * (k - 1.0).min(1.0)
    }
}

/// The dense ICA for knob `k`.
fn shaped(nat: &Natural, k: f64) -> Vec<DVec3> {
    let w = offset_scale(k);
    let amp = (k - 1.0).max(0.0) * COIL_MM_PER_KNOB;
    nat.points
        .iter()
        .zip(&nat.chord)
        .zip(&nat.keep)
        .zip(&nat.coil)
        .map(|(((p, c), e), coil)| *c + (*p - *c) * (w + (1.0 - w) * e) + *coil * amp)
        .collect()
}

/// An ICA built for one side (side-local frame).
pub(crate) struct BuiltIca {
    pub points: Vec<DVec3>,
    pub radii: Vec<f64>,
    pub segments: Vec<SegmentMark>,
    /// Point spacing used, mm.
    pub spacing_mm: f64,
    pub knob: f64,
    pub target_tortuosity: f64,
}

fn tortuosity_at(nat: &Natural, k: f64, spacing: f64) -> f64 {
    let (pts, _) = resample(&shaped(nat, k), spacing, 2);
    tortuosity(&pts).unwrap_or(f64::INFINITY)
}

/// Solve the knob for `target` by a bracketing scan and bisection. Returns the knob, or the
/// reachable range when the target lies outside it.
fn solve_knob(nat: &Natural, target: f64, spacing: f64) -> std::result::Result<f64, (f64, f64)> {
    let mut ks: Vec<f64> = (0..=7).map(|i| KNOB_MIN + 0.1 * i as f64).collect();
    ks.extend((1..=16).map(|i| 1.0 + 0.25 * i as f64));
    let ts: Vec<f64> = ks.iter().map(|k| tortuosity_at(nat, *k, spacing)).collect();
    let lo = ts.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = ts.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let Some(i) = (0..ks.len() - 1).find(|&i| ts[i] <= target && target <= ts[i + 1]) else {
        return Err((ts[0].min(lo), hi));
    };
    let (mut a, mut b) = (ks[i], ks[i + 1]);
    for _ in 0..60 {
        let m = 0.5 * (a + b);
        let tm = tortuosity_at(nat, m, spacing);
        if (tm - target).abs() < 1e-6 || b - a < 1e-9 {
            return Ok(m);
        }
        if tm < target {
            a = m;
        } else {
            b = m;
        }
    }
    Ok(0.5 * (a + b))
}

/// Build one ICA: solve the knob for the side's target tortuosity, resample, set radii and
/// segment marks.
pub(crate) fn build_ica(
    sd: &SideDraws,
    params: &GeneratorParams,
    spacing: f64,
) -> Result<BuiltIca> {
    let nat = natural(&sd.ica, sd.siphon_shape);
    let knob = match solve_knob(&nat, sd.target_tortuosity, spacing) {
        Ok(k) => k,
        Err((lo, hi)) if !sd.target_is_asked => {
            // A drawn (not asked) target outside this anatomy's range: take the nearest end.
            if sd.target_tortuosity < lo {
                KNOB_MIN
            } else {
                solve_knob(&nat, hi - 1e-9, spacing).unwrap_or(KNOB_MAX)
            }
        }
        Err((lo, hi)) => {
            return Err(AnatomyError::Param {
                name: "ica_tortuosity",
                message: format!(
                    "{}ICA tortuosity {} is unreachable for this seed's anatomy \
                     (reachable: {lo:.3} to {hi:.3}); try another seed or target",
                    sd.side.letter(),
                    sd.target_tortuosity
                ),
            })
        }
    };
    let dense = shaped(&nat, knob);
    let cum = cumulative(&dense);
    let (points, h) = resample(&dense, spacing, 2);
    let n = points.len();
    let idx = |j: usize| ((cum[j] / h).round() as usize).min(n - 2);
    let segments = vec![
        SegmentMark {
            segment: IcaSegment::Cervical,
            start_point: 0,
        },
        SegmentMark {
            segment: IcaSegment::Petrous,
            start_point: idx(nat.marks[0]),
        },
        SegmentMark {
            segment: IcaSegment::Cavernous,
            start_point: idx(nat.marks[1]),
        },
        SegmentMark {
            segment: IcaSegment::Supraclinoid,
            start_point: idx(nat.marks[2]),
        },
    ];
    // Radii: r0 at the origin easing to r_cav at the cavernous start, then a linear taper
    // to the MCA radius at the terminus (so the M1 continues without a step).
    let len = h * (n - 1) as f64;
    let s_cav = h * segments[2].start_point as f64;
    let (r0, r_end) = (sd.ica_radius_mm, sd.mca_radius_mm);
    let r_cav =
        (r_end + params.ica_taper_mm_per_mm * (len - s_cav)).clamp(r0.min(r_end), r0.max(r_end));
    let radii = (0..n)
        .map(|i| {
            let s = h * i as f64;
            if i + 1 == n {
                r_end
            } else if s <= s_cav {
                r0 + (r_cav - r0) * smoothstep(s / s_cav)
            } else {
                r_cav + (r_end - r_cav) * (s - s_cav) / (len - s_cav)
            }
        })
        .collect();
    let target_tortuosity = tortuosity(&points).unwrap_or(f64::NAN);
    Ok(BuiltIca {
        points,
        radii,
        segments,
        spacing_mm: h,
        knob,
        target_tortuosity: if sd.target_is_asked {
            sd.target_tortuosity
        } else {
            target_tortuosity
        },
    })
}

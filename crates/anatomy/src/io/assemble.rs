//! Assembling imported curves into one vessel tree.
//!
//! *Why:* real centerlines come as loose curves: one Slicer markup per vessel drawn by
//! hand, or VMTK centerlines that each run from the same inlet to one outlet and so repeat
//! the shared trunk. The simulator needs one graph with joints, without duplicate tubes.
//!
//! Stages, in order (each a function below):
//! 1. **Trim overlaps**: points of a curve that lie along an already-read curve (closer to
//!    its centerline than `overlap_fraction` × its radius) are cut from the curve's start
//!    and end, keeping one shared point; a curve that lies wholly along others is dropped.
//! 2. **Join ends**: a curve end inside another curve's lumen (distance to its polyline ≤
//!    radius there + `join_tolerance_mm`) joins it at the nearest host point (a point is
//!    inserted when the nearest location is mid-segment and more than a quarter radius from
//!    existing points). Candidates go best-first (smallest distance/radius, starts before
//!    ends, wider hosts first); a join that would only repeat a junction already made is
//!    skipped.
//! 3. **Split at shared trunks**: where a trimmed overlap (at least a diameter long) ends
//!    mid-host, the host is split there, giving VMTK's branch-split layout (trunk ending at
//!    the bifurcation, two children starting there).
//! 4. **Label** from the side file; 5. **connectivity** (error, or keep the ICA's part when
//!    allowed); 6. **orient**: ICAs run from their inferior (lower z) end, and children are
//!    reversed so that they start at their joint where that is unambiguous; 7. **merge**
//!    a labelled branch with its single same-labelled continuation (an ICA split into two
//!    pieces becomes one ICA again); 8. **order** the branches from the ICA outward.
//!
//! Why one file (≈ 960 lines without tests, over the workspace's ~700): the eight stages
//! share the private working types `Piece` and `J` and mutate them in sequence; split into
//! modules they would need those types and their invariants made crate-visible, and the
//! order of the stages, which is the algorithm, would no longer read top to bottom.

use std::collections::VecDeque;
use std::path::PathBuf;

use glam::DVec3;

use super::spec::{parse_label, BranchSelector, ImportSpec};
use super::Curve;
use crate::error::{AnatomyError, Result};
use crate::tree::{Artery, Branch, BranchEnd, Joint, Label, Side, VesselTree};

/// How a joint came about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JoinKind {
    /// A curve end lay inside the host's lumen.
    EndInLumen,
    /// A curve ran along the host (shared VMTK trunk) and was trimmed to where it leaves.
    SharedTrunk,
    /// The host was split at a bifurcation; this joins its two parts.
    Split,
}

/// One joint made by the importer.
#[derive(Clone, Debug, PartialEq)]
pub struct JoinRecord {
    /// The attached branch (final name).
    pub child: String,
    /// Which of its ends.
    pub end: BranchEnd,
    /// The host branch (final name).
    pub host: String,
    /// Host point index (in the final tree).
    pub host_point: usize,
    /// Distance from the child's end to the host centerline when joined, mm.
    pub gap_mm: f64,
    /// Host lumen radius there, mm.
    pub host_radius_mm: f64,
    /// How it came about.
    pub kind: JoinKind,
}

/// A branch end that is joined to nothing (an inlet, an outlet, or a failed join).
#[derive(Clone, Debug, PartialEq)]
pub struct Unjoined {
    /// Branch (final name) or, for a dropped piece, its name.
    pub branch: String,
    /// Which end.
    pub end: BranchEnd,
    /// The nearest other branch, if any.
    pub nearest: Option<String>,
    /// How far the end lies outside that branch's lumen, mm (∞ without another branch).
    pub gap_mm: f64,
}

/// What the importer did: joints made, free ends, curves dropped or trimmed, labels.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ImportReport {
    /// Every joint in the result.
    pub joins: Vec<JoinRecord>,
    /// Branch ends joined to nothing (inlets and outlets are normal here; check the rest).
    pub unjoined: Vec<Unjoined>,
    /// Curves or pieces left out, with the reason.
    pub dropped: Vec<String>,
    /// Curves trimmed where they ran along another curve, with the point counts.
    pub trimmed: Vec<String>,
    /// (branch name, label) for every labelled branch.
    pub labels: Vec<(String, String)>,
    /// Anything else worth a look.
    pub warnings: Vec<String>,
}

#[derive(Clone, Debug)]
struct Piece {
    name: String,
    curve: String,
    source: PathBuf,
    points: Vec<DVec3>,
    radii: Vec<f64>,
    /// Holds the source curve's last point.
    distal: bool,
    label: Option<Label>,
    alive: bool,
}

#[derive(Clone, Copy, Debug)]
struct J {
    child: usize,
    end: BranchEnd,
    host: usize,
    host_point: usize,
    kind: JoinKind,
    gap_mm: f64,
    host_r: f64,
}

#[derive(Clone, Copy, Debug)]
struct Near {
    seg: usize,
    t: f64,
    dist: f64,
    radius: f64,
}

/// Nearest location on a polyline (≥ 1 point) to `p`.
fn nearest(points: &[DVec3], radii: &[f64], p: DVec3) -> Near {
    let mut best = Near {
        seg: 0,
        t: 0.0,
        dist: p.distance(points[0]),
        radius: radii[0],
    };
    for i in 1..points.len() {
        let (a, b) = (points[i - 1], points[i]);
        let ab = b - a;
        let l2 = ab.length_squared();
        let t = if l2 > 0.0 {
            ((p - a).dot(ab) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let d = p.distance(a + t * ab);
        if d < best.dist {
            best = Near {
                seg: i - 1,
                t,
                dist: d,
                radius: radii[i - 1] + t * (radii[i] - radii[i - 1]),
            };
        }
    }
    best
}

fn end_index(n: usize, end: BranchEnd) -> usize {
    match end {
        BranchEnd::Start => 0,
        BranchEnd::End => n - 1,
    }
}

fn flip(end: BranchEnd) -> BranchEnd {
    match end {
        BranchEnd::Start => BranchEnd::End,
        BranchEnd::End => BranchEnd::Start,
    }
}

struct Uf(Vec<usize>);
impl Uf {
    fn new(n: usize) -> Self {
        Uf((0..n).collect())
    }
    fn find(&mut self, x: usize) -> usize {
        let mut r = x;
        while self.0[r] != r {
            r = self.0[r];
        }
        let mut y = x;
        while self.0[y] != r {
            let n = self.0[y];
            self.0[y] = r;
            y = n;
        }
        r
    }
    fn union(&mut self, a: usize, b: usize) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            self.0[ra.max(rb)] = ra.min(rb);
        }
    }
}

/// Assemble curves into one connected [`VesselTree`], guided by `spec` (labels, tolerances).
///
/// See the module documentation for the stages. Errors: no curves, an invalid spec, a
/// selector in the spec that matches nothing, or curves that cannot be joined into one
/// graph (naming them and how far each end is from the nearest lumen) unless
/// `spec.allow_disconnected`, in which case only the part holding the ICA is kept and the
/// rest is listed in [`ImportReport::dropped`].
pub fn assemble(curves: Vec<Curve>, spec: &ImportSpec) -> Result<(VesselTree, ImportReport)> {
    spec.check()?;
    if curves.is_empty() {
        return Err(AnatomyError::Invalid("no curves to assemble".into()));
    }
    let mut report = ImportReport::default();
    let curves = unique_names(curves, &mut report);
    let (mut pieces, overlap_ends) = trim_overlaps(curves, spec.overlap_fraction, &mut report);
    let mut joints = join_ends(&mut pieces, &overlap_ends, spec.join_tolerance_mm);
    split_at_trunks(&mut pieces, &mut joints);
    apply_labels(&mut pieces, spec, &mut report)?;
    let roots = keep_connected(&mut pieces, &mut joints, spec, &mut report)?;
    orient(&mut pieces, &mut joints, &roots);
    rehost_at_junctions(&mut joints);
    merge_same_label(&mut pieces, &mut joints);
    let tree = build_tree(&pieces, &joints, &roots, &mut report);
    tree.validate()?;
    Ok((tree, report))
}

fn unique_names(mut curves: Vec<Curve>, report: &mut ImportReport) -> Vec<Curve> {
    let mut seen = std::collections::HashSet::new();
    for c in &mut curves {
        if !seen.insert(c.name.clone()) {
            let mut k = 2;
            while seen.contains(&format!("{}#{k}", c.name)) {
                k += 1;
            }
            let new = format!("{}#{k}", c.name);
            report.warnings.push(format!(
                "two curves are named '{}'; the one from {} is called '{new}'",
                c.name,
                c.source.display()
            ));
            seen.insert(new.clone());
            c.name = new;
        }
    }
    curves
}

/// Stage 1. Returns the pieces and the (piece, end) pairs made by trimming a long overlap.
fn trim_overlaps(
    curves: Vec<Curve>,
    fraction: f64,
    report: &mut ImportReport,
) -> (Vec<Piece>, Vec<(usize, BranchEnd)>) {
    let mut pieces: Vec<Piece> = Vec::new();
    let mut overlap_ends = Vec::new();
    for c in curves {
        let n = c.points_mm.len();
        let host_of = |p: DVec3| -> Option<f64> {
            pieces.iter().find_map(|q| {
                let nr = nearest(&q.points, &q.radii, p);
                (nr.dist <= fraction * nr.radius).then_some(nr.radius)
            })
        };
        let shared: Vec<Option<f64>> = c.points_mm.iter().map(|&p| host_of(p)).collect();
        if shared.iter().all(Option::is_some) {
            report.dropped.push(format!(
                "curve '{}' ({}): lies wholly along curves read before it (duplicate)",
                c.name,
                c.source.display()
            ));
            continue;
        }
        let k = shared.iter().take_while(|s| s.is_some()).count();
        let m = shared.iter().rev().take_while(|s| s.is_some()).count();
        let start = k.saturating_sub(1);
        let stop = n - m.saturating_sub(1);
        // A long overlap (≥ a host diameter) is a shared trunk; a point or two inside the
        // host is just a hand-drawn curve starting inside it.
        let overlap_len = |range: std::ops::Range<usize>| -> f64 {
            c.points_mm[range]
                .windows(2)
                .map(|w| w[0].distance(w[1]))
                .sum()
        };
        let idx = pieces.len();
        if k >= 2 {
            let r = shared[start].unwrap_or(0.0);
            if overlap_len(0..k) >= 2.0 * r {
                overlap_ends.push((idx, BranchEnd::Start));
            }
        }
        if m >= 2 {
            let r = shared[stop - 1].unwrap_or(0.0);
            if overlap_len(n - m..n) >= 2.0 * r {
                overlap_ends.push((idx, BranchEnd::End));
            }
        }
        if start > 0 || stop < n {
            report.trimmed.push(format!(
                "curve '{}': {} points from its start and {} from its end lie along earlier curves and were cut",
                c.name, start, n - stop
            ));
        }
        pieces.push(Piece {
            name: c.name.clone(),
            curve: c.name,
            source: c.source,
            points: c.points_mm[start..stop].to_vec(),
            radii: c.radii_mm[start..stop].to_vec(),
            distal: true,
            label: None,
            alive: true,
        });
    }
    (pieces, overlap_ends)
}

/// Where on `host` to attach a child end at `p`: an existing point, or one inserted.
fn attach_point(pieces: &mut [Piece], joints: &mut [J], host: usize, p: DVec3) -> (usize, Near) {
    let h = &pieces[host];
    let nr = nearest(&h.points, &h.radii, p);
    let (a, b) = (
        h.points[nr.seg],
        h.points
            .get(nr.seg + 1)
            .copied()
            .unwrap_or(h.points[nr.seg]),
    );
    let seg_len = a.distance(b);
    let along = nr.t * seg_len;
    let snap = (0.25 * nr.radius).max(1e-3);
    if along <= snap || seg_len <= 2.0 * snap {
        let idx = if along <= seg_len - along {
            nr.seg
        } else {
            nr.seg + 1
        };
        return (idx.min(h.points.len() - 1), nr);
    }
    if seg_len - along <= snap {
        return (nr.seg + 1, nr);
    }
    let at = nr.seg + 1;
    let point = a.lerp(b, nr.t);
    let h = &mut pieces[host];
    h.points.insert(at, point);
    h.radii.insert(at, nr.radius);
    for j in joints.iter_mut() {
        if j.host == host && j.host_point >= at {
            j.host_point += 1;
        }
    }
    (at, nr)
}

/// Stage 2.
fn join_ends(pieces: &mut [Piece], overlap_ends: &[(usize, BranchEnd)], tol: f64) -> Vec<J> {
    struct Cand {
        score: f64,
        child: usize,
        end: BranchEnd,
        host: usize,
        host_r: f64,
    }
    let mut cands = Vec::new();
    for i in 0..pieces.len() {
        for end in [BranchEnd::Start, BranchEnd::End] {
            let p = pieces[i].points[end_index(pieces[i].points.len(), end)];
            let mut best: Option<Cand> = None;
            for (q, host) in pieces.iter().enumerate() {
                if q == i {
                    continue;
                }
                let nr = nearest(&host.points, &host.radii, p);
                if nr.dist <= nr.radius + tol {
                    let score = nr.dist / nr.radius;
                    if best.as_ref().is_none_or(|b| score < b.score) {
                        best = Some(Cand {
                            score,
                            child: i,
                            end,
                            host: q,
                            host_r: nr.radius,
                        });
                    }
                }
            }
            cands.extend(best);
        }
    }
    cands.sort_by(|a, b| {
        a.score
            .total_cmp(&b.score)
            .then((a.end == BranchEnd::End).cmp(&(b.end == BranchEnd::End)))
            .then(b.host_r.total_cmp(&a.host_r))
            .then(a.child.cmp(&b.child))
    });
    let mut joints: Vec<J> = Vec::new();
    let mut uf = Uf::new(pieces.len());
    for c in cands {
        let p = pieces[c.child].points[end_index(pieces[c.child].points.len(), c.end)];
        if uf.find(c.child) == uf.find(c.host) {
            // Already connected: skip if this would only repeat a junction made nearby.
            let repeats = joints.iter().any(|j| {
                let touches =
                    [j.child, j.host].contains(&c.child) || [j.child, j.host].contains(&c.host);
                touches && pieces[j.host].points[j.host_point].distance(p) <= c.host_r + j.host_r
            });
            if repeats {
                continue;
            }
        }
        let (host_point, nr) = attach_point(pieces, &mut joints, c.host, p);
        let kind = if overlap_ends.contains(&(c.child, c.end)) {
            JoinKind::SharedTrunk
        } else {
            JoinKind::EndInLumen
        };
        joints.push(J {
            child: c.child,
            end: c.end,
            host: c.host,
            host_point,
            kind,
            gap_mm: nr.dist,
            host_r: nr.radius,
        });
        uf.union(c.child, c.host);
    }
    joints
}

/// Stage 3: split hosts where a shared trunk ends mid-host.
fn split_at_trunks(pieces: &mut Vec<Piece>, joints: &mut Vec<J>) {
    let n_orig = pieces.len();
    for host in 0..n_orig {
        let n = pieces[host].points.len();
        let mut cuts: Vec<usize> = joints
            .iter()
            .filter(|j| j.host == host && j.kind == JoinKind::SharedTrunk)
            .map(|j| j.host_point)
            .filter(|&k| k > 0 && k + 1 < n)
            .collect();
        cuts.sort_unstable();
        cuts.dedup();
        if cuts.is_empty() {
            continue;
        }
        let base = pieces[host].clone();
        let mut bounds = vec![0];
        bounds.extend(&cuts);
        bounds.push(n - 1);
        let parts = bounds.len() - 1;
        // Part p covers points bounds[p]..=bounds[p+1]; part 0 stays at index `host`.
        let mut ids = vec![host];
        for p in 0..parts {
            let piece = Piece {
                name: format!("{}.{}", base.name, p + 1),
                points: base.points[bounds[p]..=bounds[p + 1]].to_vec(),
                radii: base.radii[bounds[p]..=bounds[p + 1]].to_vec(),
                distal: base.distal && p + 1 == parts,
                ..base.clone()
            };
            if p == 0 {
                pieces[host] = piece;
            } else {
                ids.push(pieces.len());
                pieces.push(piece);
            }
        }
        for j in joints.iter_mut() {
            if j.host == host {
                // A point on a cut belongs to the part that ends there.
                let p = (0..parts)
                    .find(|&p| j.host_point <= bounds[p + 1])
                    .unwrap_or(parts - 1);
                j.host = ids[p];
                j.host_point -= bounds[p];
            }
            if j.child == host && j.end == BranchEnd::End {
                j.child = ids[parts - 1];
            }
        }
        for p in 1..parts {
            joints.push(J {
                child: ids[p],
                end: BranchEnd::Start,
                host: ids[p - 1],
                host_point: bounds[p] - bounds[p - 1],
                kind: JoinKind::Split,
                gap_mm: 0.0,
                host_r: base.radii[bounds[p]],
            });
        }
    }
}

/// Stage 4.
fn apply_labels(pieces: &mut [Piece], spec: &ImportSpec, report: &mut ImportReport) -> Result<()> {
    let origin = spec.origin();
    for (k, cs) in spec.curves.iter().enumerate() {
        let loc = format!("curve[{k}]");
        let sel = cs
            .selector()
            .map_err(|m| AnatomyError::format(&origin, &loc, m))?;
        let label = parse_label(&cs.label)
            .map_err(|m| AnatomyError::format(&origin, format!("{loc}.label"), m))?;
        let chosen: Vec<usize> = match &sel {
            BranchSelector::Curve(name) => (0..pieces.len())
                .filter(|&i| pieces[i].curve == *name && pieces[i].distal)
                .collect(),
            BranchSelector::File(f) => (0..pieces.len())
                .filter(|&i| {
                    pieces[i].distal
                        && pieces[i].source.file_name().and_then(|s| s.to_str()) == Some(f.as_str())
                })
                .collect(),
            BranchSelector::Branch(b) => (0..pieces.len())
                .filter(|&i| pieces[i].name == *b)
                .collect(),
            BranchSelector::Near(p) => {
                let best = (0..pieces.len())
                    .map(|i| (i, nearest(&pieces[i].points, &pieces[i].radii, *p)))
                    .min_by(|a, b| a.1.dist.total_cmp(&b.1.dist));
                match best {
                    Some((i, nr)) if nr.dist <= 2.0 * nr.radius + 2.0 => vec![i],
                    Some((i, nr)) => {
                        return Err(AnatomyError::format(
                            &origin,
                            format!("{loc}.near_mm"),
                            format!(
                                "no branch passes near ({}, {}, {}); the nearest, '{}', is {:.1} mm away",
                                p.x, p.y, p.z, pieces[i].name, nr.dist
                            ),
                        ))
                    }
                    None => vec![],
                }
            }
        };
        if chosen.is_empty() {
            let names: Vec<&str> = pieces.iter().map(|p| p.name.as_str()).collect();
            return Err(AnatomyError::format(
                &origin,
                &loc,
                format!("{sel:?} matches no branch (branches: {})", names.join(", ")),
            ));
        }
        for i in chosen {
            if let Some(old) = pieces[i].label {
                if old != label {
                    report.warnings.push(format!(
                        "branch '{}' labelled twice: '{}' replaces '{}'",
                        pieces[i].name,
                        label.display(),
                        old.display()
                    ));
                }
            }
            pieces[i].label = Some(label);
        }
    }
    Ok(())
}

/// Stage 5. Returns the roots (ICAs, right first, or the widest piece).
fn keep_connected(
    pieces: &mut [Piece],
    joints: &mut Vec<J>,
    spec: &ImportSpec,
    report: &mut ImportReport,
) -> Result<Vec<usize>> {
    let mut uf = Uf::new(pieces.len());
    for j in joints.iter() {
        uf.union(j.child, j.host);
    }
    let icas: Vec<usize> = Side::BOTH
        .iter()
        .flat_map(|s| {
            (0..pieces.len())
                .filter(|&i| pieces[i].label == Some(Label::new(Artery::Ica, *s)))
                .collect::<Vec<_>>()
        })
        .collect();
    let main = match icas.first() {
        Some(&i) => uf.find(i),
        None => {
            let mut total = vec![0.0; pieces.len()];
            for (i, p) in pieces.iter().enumerate() {
                total[uf.find(i)] += p
                    .points
                    .windows(2)
                    .map(|w| w[0].distance(w[1]))
                    .sum::<f64>();
            }
            (0..pieces.len())
                .max_by(|a, b| total[*a].total_cmp(&total[*b]).then(b.cmp(a)))
                .map(|i| uf.find(i))
                .unwrap_or(0)
        }
    };
    let lost: Vec<usize> = (0..pieces.len()).filter(|&i| uf.find(i) != main).collect();
    if !lost.is_empty() {
        let describe = |i: usize| {
            let p = &pieces[i];
            let ends: Vec<String> = [BranchEnd::Start, BranchEnd::End]
                .into_iter()
                .map(|e| {
                    let pt = p.points[end_index(p.points.len(), e)];
                    let best = (0..pieces.len())
                        .filter(|&q| uf_find_const(&uf, q) == main)
                        .map(|q| (q, nearest(&pieces[q].points, &pieces[q].radii, pt)))
                        .min_by(|a, b| (a.1.dist - a.1.radius).total_cmp(&(b.1.dist - b.1.radius)));
                    match best {
                        Some((q, nr)) => format!(
                            "its {} is {:.1} mm outside '{}'",
                            if e == BranchEnd::Start {
                                "start"
                            } else {
                                "end"
                            },
                            nr.dist - nr.radius,
                            pieces[q].name
                        ),
                        None => String::new(),
                    }
                })
                .collect();
            format!("'{}' ({}): {}", p.name, p.source.display(), ends.join(", "))
        };
        let lines: Vec<String> = lost.iter().map(|&i| describe(i)).collect();
        if !spec.allow_disconnected {
            let first = &pieces[lost[0]];
            return Err(AnatomyError::format(
                &first.source,
                format!("curve '{}'", first.curve),
                format!(
                    "the curves do not form one tree; {} could not be joined (no end lies inside another curve's lumen, tolerance {} mm): {}. \
                     Fix the curves, raise join_tolerance_mm, or set allow_disconnected = true in the side file",
                    if lost.len() == 1 { "this curve".to_string() } else { format!("{} pieces", lost.len()) },
                    spec.join_tolerance_mm,
                    lines.join("; ")
                ),
            ));
        }
        for l in lines {
            report
                .dropped
                .push(format!("not connected to the main tree: {l}"));
        }
        for &i in &lost {
            pieces[i].alive = false;
        }
        joints.retain(|j| pieces[j.child].alive && pieces[j.host].alive);
    }
    // One root per side: the ICA piece with the lowest (most inferior) end.
    let low_z = |i: usize| {
        let p = &pieces[i].points;
        p[0].z.min(p[p.len() - 1].z)
    };
    let roots: Vec<usize> = Side::BOTH
        .iter()
        .filter_map(|s| {
            icas.iter()
                .copied()
                .filter(|&i| pieces[i].alive && pieces[i].label.and_then(|l| l.side) == Some(*s))
                .min_by(|&a, &b| low_z(a).total_cmp(&low_z(b)).then(a.cmp(&b)))
        })
        .collect();
    if !roots.is_empty() {
        return Ok(roots);
    }
    let widest = (0..pieces.len())
        .filter(|&i| pieces[i].alive)
        .max_by(|&a, &b| {
            let mean =
                |i: usize| pieces[i].radii.iter().sum::<f64>() / pieces[i].radii.len() as f64;
            mean(a).total_cmp(&mean(b)).then(b.cmp(&a))
        })
        .unwrap_or(0);
    Ok(vec![widest])
}

fn uf_find_const(uf: &Uf, x: usize) -> usize {
    let mut r = x;
    while uf.0[r] != r {
        r = uf.0[r];
    }
    r
}

fn reverse(pieces: &mut [Piece], joints: &mut [J], v: usize) {
    let n = pieces[v].points.len();
    pieces[v].points.reverse();
    pieces[v].radii.reverse();
    for j in joints.iter_mut() {
        if j.host == v {
            j.host_point = n - 1 - j.host_point;
        }
        if j.child == v {
            j.end = flip(j.end);
        }
    }
}

/// Stage 6.
fn orient(pieces: &mut [Piece], joints: &mut [J], roots: &[usize]) {
    let mut fixed = vec![false; pieces.len()];
    for &r in roots {
        let p = &pieces[r];
        let is_ica = p.label.is_some_and(|l| l.artery == Artery::Ica);
        if is_ica && p.points[0].z > p.points[p.points.len() - 1].z {
            reverse(pieces, joints, r);
        }
        fixed[r] = true;
    }
    let mut seen = vec![false; pieces.len()];
    let mut queue: VecDeque<usize> = VecDeque::new();
    for &r in roots {
        seen[r] = true;
        queue.push_back(r);
    }
    while let Some(u) = queue.pop_front() {
        for ji in 0..joints.len() {
            let j = joints[ji];
            let v = if j.host == u {
                j.child
            } else if j.child == u {
                j.host
            } else {
                continue;
            };
            if seen[v] || !pieces[v].alive {
                continue;
            }
            seen[v] = true;
            queue.push_back(v);
            if fixed[v] {
                continue;
            }
            if j.child == v {
                // v attaches to u: make it start there.
                if j.end == BranchEnd::End {
                    reverse(pieces, joints, v);
                }
            } else {
                // u's end attaches to v at one of v's ends: re-express as v starting on u.
                let nv = pieces[v].points.len();
                if j.host_point == 0 || j.host_point == nv - 1 {
                    if j.host_point == nv - 1 {
                        reverse(pieces, joints, v);
                    }
                    let nu = pieces[u].points.len();
                    let j2 = &mut joints[ji];
                    j2.host_point = end_index(nu, j2.end);
                    j2.child = v;
                    j2.end = BranchEnd::Start;
                    j2.host = u;
                }
            }
        }
    }
}

/// After orienting: a joint at a child's first point is really at its parent's junction
/// (a split may have left it on the wrong side of the cut); move it to the parent.
fn rehost_at_junctions(joints: &mut [J]) {
    for _ in 0..joints.len() {
        let mut changed = false;
        for k in 0..joints.len() {
            let j = joints[k];
            if j.host_point != 0 {
                continue;
            }
            let parent = joints
                .iter()
                .find(|p| p.child == j.host && p.end == BranchEnd::Start && p.host != j.child)
                .copied();
            if let Some(p) = parent {
                joints[k].host = p.host;
                joints[k].host_point = p.host_point;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
}

/// Stage 7.
fn merge_same_label(pieces: &mut [Piece], joints: &mut Vec<J>) {
    loop {
        let mut merged = false;
        for a in 0..pieces.len() {
            if !pieces[a].alive || pieces[a].label.is_none() {
                continue;
            }
            let last = pieces[a].points.len() - 1;
            let conts: Vec<usize> = (0..joints.len())
                .filter(|&k| {
                    let j = joints[k];
                    j.host == a
                        && j.host_point == last
                        && j.end == BranchEnd::Start
                        && j.child != a
                        && pieces[j.child].alive
                        && pieces[j.child].label == pieces[a].label
                })
                .collect();
            if conts.len() != 1 {
                continue;
            }
            let k = conts[0];
            let b = joints[k].child;
            joints.remove(k);
            let skip = usize::from(pieces[b].points[0].distance(pieces[a].points[last]) < 1e-6);
            let old_len = pieces[a].points.len();
            let (bp, br) = (pieces[b].points.clone(), pieces[b].radii.clone());
            pieces[a].points.extend_from_slice(&bp[skip..]);
            pieces[a].radii.extend_from_slice(&br[skip..]);
            pieces[a].distal |= pieces[b].distal;
            pieces[b].alive = false;
            for j in joints.iter_mut() {
                if j.host == b {
                    j.host = a;
                    // b's point i is a's point old_len + i - skip (its dropped first point is a's last).
                    j.host_point = if j.host_point < skip {
                        last
                    } else {
                        old_len + j.host_point - skip
                    };
                }
                if j.child == b {
                    j.child = a;
                }
            }
            merged = true;
        }
        if !merged {
            break;
        }
    }
    joints.retain(|j| j.child != j.host);
}

/// Stage 8.
fn build_tree(
    pieces: &[Piece],
    joints: &[J],
    roots: &[usize],
    report: &mut ImportReport,
) -> VesselTree {
    // Breadth-first order from the roots, so branch 0 is the (right) ICA.
    let mut order = Vec::new();
    let mut seen = vec![false; pieces.len()];
    let mut queue: VecDeque<usize> = VecDeque::new();
    for &r in roots {
        if pieces[r].alive && !seen[r] {
            seen[r] = true;
            queue.push_back(r);
        }
    }
    if queue.is_empty() {
        if let Some(first) = pieces.iter().position(|p| p.alive) {
            seen[first] = true;
            queue.push_back(first);
        }
    }
    while let Some(u) = queue.pop_front() {
        order.push(u);
        for j in joints {
            let v = if j.host == u {
                j.child
            } else if j.child == u {
                j.host
            } else {
                continue;
            };
            if !seen[v] && pieces[v].alive {
                seen[v] = true;
                queue.push_back(v);
            }
        }
    }
    let mut new_id = vec![usize::MAX; pieces.len()];
    for (k, &i) in order.iter().enumerate() {
        new_id[i] = k;
    }
    let mut names = std::collections::HashSet::new();
    let mut branches = Vec::with_capacity(order.len());
    for &i in &order {
        let p = &pieces[i];
        let base = match p.label {
            Some(l) if l.artery != Artery::Other => l.display(),
            _ => p.name.clone(),
        };
        let mut name = base.clone();
        let mut k = 2;
        while !names.insert(name.clone()) {
            name = format!("{base} {k}");
            k += 1;
        }
        if let Some(l) = p.label {
            report.labels.push((name.clone(), l.display()));
        }
        branches.push(Branch {
            name,
            label: p.label.unwrap_or(Label {
                artery: Artery::Other,
                side: None,
            }),
            points_mm: p.points.clone(),
            radii_mm: p.radii.clone(),
            segments: Vec::new(),
        });
    }
    let mut tree_joints = Vec::new();
    for j in joints {
        if new_id[j.child] == usize::MAX || new_id[j.host] == usize::MAX {
            continue;
        }
        let joint = Joint {
            branch: new_id[j.child],
            end: j.end,
            host: new_id[j.host],
            host_point: j.host_point,
        };
        report.joins.push(JoinRecord {
            child: branches[joint.branch].name.clone(),
            end: j.end,
            host: branches[joint.host].name.clone(),
            host_point: j.host_point,
            gap_mm: j.gap_mm,
            host_radius_mm: j.host_r,
            kind: j.kind,
        });
        tree_joints.push(joint);
    }
    // Free ends.
    for (bi, b) in branches.iter().enumerate() {
        for end in [BranchEnd::Start, BranchEnd::End] {
            let idx = end_index(b.points_mm.len(), end);
            let joined = tree_joints
                .iter()
                .any(|j| (j.branch == bi && j.end == end) || (j.host == bi && j.host_point == idx));
            if joined {
                continue;
            }
            let p = b.points_mm[idx];
            let best = (0..branches.len())
                .filter(|&q| q != bi)
                .map(|q| (q, nearest(&branches[q].points_mm, &branches[q].radii_mm, p)))
                .min_by(|a, b| (a.1.dist - a.1.radius).total_cmp(&(b.1.dist - b.1.radius)));
            report.unjoined.push(Unjoined {
                branch: b.name.clone(),
                end,
                nearest: best.map(|(q, _)| branches[q].name.clone()),
                gap_mm: best.map_or(f64::INFINITY, |(_, nr)| nr.dist - nr.radius),
            });
        }
    }
    VesselTree {
        branches,
        joints: tree_joints,
    }
}

//! Where a point is on the centerlines, and how far it is from the target along them.
//!
//! Why the env needs this: R1's path length, the wrong-branch flag and the dead-end
//! truncation are all questions about the centerline graph, asked once per step for the
//! guidewire (and catheter) tip. [`Centerlines`] is built once per case; a [`Course`] is
//! built once per episode (distance fields to the target and to the route, the route from
//! the insertion point, the branches leaving it).
//!
//! All graph work is anatomy's: the wall and nearest-centerline queries are its
//! [`CaseLumen`] (grid-indexed, O(1)), the route is [`PathGraph::shortest_path`], the
//! per-step path length and the distance off the route are [`DistanceField`]s (O(1)), and
//! the dead ends are [`PathGraph::free_ends`]. The env's tests check them against a
//! brute-force reference of their own.

use anatomy::{
    BranchEnd, BranchId, Case, CaseLumen, CenterlineLocation, DistanceField, Insertion, Lumen,
    PathGraph, Target, VesselTree, WallSample,
};
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// A case's lumen and centerline graph, indexed for wall, nearest-point and path queries.
#[derive(Clone, Debug)]
pub struct Centerlines {
    lumen: CaseLumen,
    graph: PathGraph,
    tree: VesselTree,
    free_ends: Vec<(BranchId, BranchEnd)>,
}

impl Centerlines {
    /// Index a (validated) case.
    pub fn new(case: &Case) -> crate::Result<Self> {
        let lumen = CaseLumen::new(case)?;
        let graph = PathGraph::new(&case.tree)?;
        let free_ends = graph.free_ends();
        Ok(Centerlines {
            lumen,
            graph,
            tree: case.tree.clone(),
            free_ends,
        })
    }

    /// The lumen (wall queries for the simulator).
    pub fn lumen(&self) -> &CaseLumen {
        &self.lumen
    }

    /// The centerline graph (shortest paths, distance fields).
    pub fn graph(&self) -> &PathGraph {
        &self.graph
    }

    /// The vessel tree the centerlines were indexed from.
    pub fn tree(&self) -> &VesselTree {
        &self.tree
    }

    fn length_mm(&self, b: BranchId) -> f64 {
        self.graph.branch_length_mm(b).unwrap_or(0.0)
    }

    /// The location at arc length `arc_mm` along branch `b` (clamped to the branch). A
    /// missing branch or a non-finite arc gives the start of branch 0.
    fn at_arc(&self, b: BranchId, arc_mm: f64) -> CenterlineLocation {
        self.graph
            .location(b, arc_mm)
            .or_else(|| self.graph.location(0, 0.0))
            .expect("a validated case has a branch 0")
    }

    /// The nearest centerline location to `p_mm` (over all branches; grid-indexed). A
    /// non-finite `p_mm` gives the start of branch 0 with a NaN distance.
    pub fn nearest(&self, p_mm: DVec3) -> CenterlineLocation {
        let l = self.lumen.nearest_centerline(p_mm);
        if l.arc_mm.is_finite() {
            return l;
        }
        CenterlineLocation {
            distance_mm: f64::NAN,
            ..self.at_arc(0, 0.0)
        }
    }
}

impl Lumen for Centerlines {
    fn wall(&self, p_mm: DVec3) -> WallSample {
        self.lumen.wall(p_mm)
    }
}

/// A branch that leaves the route: where its ostium is and which way it leaves.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SideBranch {
    /// The branch off the route.
    pub branch: BranchId,
    /// Its ostium (the route's centerline point it leaves from), mm.
    pub ostium_mm: DVec3,
    /// Unit direction from the ostium into the branch (over its first 2 mm).
    pub direction: DVec3,
    /// Arc length along the route (from the insertion point) of the ostium, mm.
    pub route_arc_mm: f64,
}

/// One episode's geometry: shortest centerline distances to the target, the route from the
/// insertion point, and which branches are off that route.
#[derive(Clone, Debug)]
pub struct Course {
    target: CenterlineLocation,
    field: DistanceField,
    from_route: DistanceField,
    on_route: Vec<bool>,
    route_mm: Vec<DVec3>,
    route_branches: Vec<BranchId>,
    /// Free ends other than the one behind the guide catheter, with their branch's length, mm.
    dead_ends: Vec<(BranchId, BranchEnd, f64)>,
    side_branches: Vec<SideBranch>,
}

impl Course {
    /// Build the course from `insertion` to `target` in `cl`.
    pub fn new(cl: &Centerlines, insertion: &Insertion, target: &Target) -> Self {
        let graph = &cl.graph;
        let tl = cl.at_arc(target.branch, target.arc_mm);
        let field =
            DistanceField::to_target(graph, &tl).expect("a location from at_arc is on the tree");

        // The route: the shortest centerline path from the insertion location to the target.
        let il = cl.at_arc(insertion.branch, insertion.arc_mm);
        let (route_mm, route_branches) = match graph.shortest_path(&il, &tl) {
            Some(p) => (p.points_mm, p.branches),
            // Not connected (a validated case is): the route is the two ends.
            None => (vec![il.point_mm, tl.point_mm], vec![il.branch, tl.branch]),
        };

        let mut on_route = vec![false; cl.tree.branches.len()];
        for &b in &route_branches {
            on_route[b] = true;
        }
        let from_route = DistanceField::to_branches(graph, &route_branches)
            .expect("the route's branches are on the tree");

        // The end of the insertion branch behind the guide catheter is not a dead end.
        let tangent = graph.direction(&il).unwrap_or(insertion.direction);
        let behind = if tangent.dot(insertion.direction) >= 0.0 {
            BranchEnd::Start
        } else {
            BranchEnd::End
        };
        let dead_ends = cl
            .free_ends
            .iter()
            .copied()
            .filter(|&(b, e)| !(b == il.branch && e == behind))
            .map(|(b, e)| (b, e, cl.length_mm(b)))
            .collect();

        // Branches leaving the route at a joint (host on the route, child off it), ordered
        // along the route.
        let route_arcs: Vec<f64> = std::iter::once(0.0)
            .chain(route_mm.windows(2).scan(0.0, |acc, w| {
                *acc += w[0].distance(w[1]);
                Some(*acc)
            }))
            .collect();
        let tree = &cl.tree;
        let mut side_branches: Vec<SideBranch> = tree
            .joints
            .iter()
            .filter(|j| on_route[j.host] && !on_route[j.branch])
            .filter_map(|j| {
                let (child, g) = (j.branch, &tree.branches[j.branch]);
                let ostium = tree.branches[j.host].points_mm[j.host_point];
                let (start, away) = match j.end {
                    BranchEnd::Start => (g.points_mm[0], cl.at_arc(child, 2.0).point_mm),
                    BranchEnd::End => (
                        *g.points_mm.last()?,
                        cl.at_arc(child, cl.length_mm(child) - 2.0).point_mm,
                    ),
                };
                let direction = (away - start).try_normalize()?;
                let k = (0..route_mm.len())
                    .min_by(|&a, &b| {
                        route_mm[a]
                            .distance_squared(ostium)
                            .total_cmp(&route_mm[b].distance_squared(ostium))
                    })
                    .unwrap_or(0);
                Some(SideBranch {
                    branch: child,
                    ostium_mm: ostium,
                    direction,
                    route_arc_mm: route_arcs[k],
                })
            })
            .collect();
        side_branches.sort_by(|a, b| a.route_arc_mm.total_cmp(&b.route_arc_mm));

        Course {
            target: tl,
            field,
            from_route,
            on_route,
            route_mm,
            route_branches,
            dead_ends,
            side_branches,
        }
    }

    /// The branches that leave the route at a joint, ordered along the route (privileged:
    /// for the scripted expert).
    pub fn side_branches(&self) -> &[SideBranch] {
        &self.side_branches
    }

    /// Shortest distance along the centerlines from `loc` to the target, mm (anatomy's
    /// distance field: O(1)).
    pub fn path_length_mm(&self, loc: &CenterlineLocation) -> f64 {
        self.field.distance_mm(loc)
    }

    /// Shortest distance along the centerlines from `loc` to the nearest branch of the
    /// route, mm (0 on the route; O(1)).
    pub fn distance_off_route_mm(&self, loc: &CenterlineLocation) -> f64 {
        self.from_route.distance_mm(loc)
    }

    /// True when `loc` is on a branch off the route, at least `margin_mm` (along the
    /// centerlines) from the route.
    pub fn in_wrong_branch(&self, loc: &CenterlineLocation, margin_mm: f64) -> bool {
        !self.on_route.get(loc.branch).copied().unwrap_or(false)
            && self.distance_off_route_mm(loc) >= margin_mm
    }

    /// True when `loc` is within `margin_mm` (arc length) of a vessel end with no
    /// continuation (excluding the end behind the guide catheter).
    pub fn at_dead_end(&self, loc: &CenterlineLocation, margin_mm: f64) -> bool {
        self.dead_ends.iter().any(|&(b, e, length_mm)| {
            b == loc.branch
                && match e {
                    BranchEnd::Start => loc.arc_mm <= margin_mm,
                    BranchEnd::End => length_mm - loc.arc_mm <= margin_mm,
                }
        })
    }

    /// The route from the insertion point to the target along the centerlines, mm.
    pub fn route_mm(&self) -> &[DVec3] {
        &self.route_mm
    }

    /// The branches the route passes through, in order.
    pub fn route_branches(&self) -> &[BranchId] {
        &self.route_branches
    }

    /// The target's centerline location.
    pub fn target(&self) -> &CenterlineLocation {
        &self.target
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use anatomy::{Artery, Branch, Joint, Label, Provenance, Side, VesselTree};

    /// A hand-made T junction: a straight ICA up the z axis (0 → 100 mm), an M1 going +x
    /// (40 mm) and an A1 going −x (30 mm) from its top; an ophthalmic side branch leaves the
    /// ICA at z = 60 toward −y (10 mm). Radii 2 mm (ICA), 1.5 mm (others).
    pub(crate) fn t_tree() -> VesselTree {
        let line = |a: DVec3, b: DVec3, n: usize| -> Vec<DVec3> {
            (0..=n).map(|i| a.lerp(b, i as f64 / n as f64)).collect()
        };
        let branch = |name: &str, artery, pts: Vec<DVec3>, r: f64| Branch {
            name: name.into(),
            label: Label::new(artery, Side::Left),
            radii_mm: vec![r; pts.len()],
            points_mm: pts,
            segments: Vec::new(),
        };
        let top = DVec3::new(0.0, 0.0, 100.0);
        VesselTree {
            branches: vec![
                branch("L ICA", Artery::Ica, line(DVec3::ZERO, top, 50), 2.0),
                branch(
                    "L M1",
                    Artery::M1,
                    line(top, top + DVec3::new(40.0, 0.0, 0.0), 20),
                    1.5,
                ),
                branch(
                    "L A1",
                    Artery::A1,
                    line(top, top + DVec3::new(-30.0, 0.0, 0.0), 15),
                    1.5,
                ),
                branch(
                    "L OphA",
                    Artery::Ophthalmic,
                    line(DVec3::new(0.0, 0.0, 60.0), DVec3::new(0.0, -10.0, 60.0), 5),
                    1.0,
                ),
            ],
            joints: vec![
                Joint {
                    branch: 1,
                    end: BranchEnd::Start,
                    host: 0,
                    host_point: 50,
                },
                Joint {
                    branch: 2,
                    end: BranchEnd::Start,
                    host: 0,
                    host_point: 50,
                },
                Joint {
                    branch: 3,
                    end: BranchEnd::Start,
                    host: 0,
                    host_point: 30,
                },
            ],
        }
    }

    fn t_case() -> Case {
        Case {
            format_version: anatomy::CASE_FORMAT_VERSION,
            name: "t".into(),
            provenance: Provenance::default(),
            tree: t_tree(),
            insertions: vec![t_insertion()],
            targets: vec![t_target(25.0)],
            wall_mesh: None,
        }
    }

    pub(crate) fn t_insertion() -> Insertion {
        Insertion {
            side: Side::Left,
            point_mm: DVec3::new(0.0, 0.0, 20.0),
            direction: DVec3::Z,
            branch: 0,
            arc_mm: 20.0,
        }
    }

    pub(crate) fn t_target(arc_mm: f64) -> Target {
        Target {
            side: Side::Left,
            set: anatomy::TargetSet::Mca,
            point_mm: DVec3::new(arc_mm, 0.0, 100.0),
            branch: 1,
            arc_mm,
        }
    }

    #[test]
    fn nearest_and_lumen_are_exact_on_straight_tubes() {
        let cl = Centerlines::new(&t_case()).unwrap();
        let loc = cl.nearest(DVec3::new(0.5, 0.3, 37.3));
        assert_eq!(loc.branch, 0);
        assert!((loc.arc_mm - 37.3).abs() < 1e-9);
        assert!((loc.distance_mm - (0.25f64 + 0.09).sqrt()).abs() < 1e-9);
        let w = cl.wall(DVec3::new(3.0, 0.0, 37.0));
        assert!((w.signed_distance_mm - 1.0).abs() < 1e-9);
        assert!((w.normal - DVec3::X).length() < 1e-9);
        assert!(cl.wall(DVec3::new(0.0, 0.0, 50.0)).signed_distance_mm < -1.9);
    }

    #[test]
    fn path_lengths_route_and_branch_flags_by_hand() {
        let cl = Centerlines::new(&t_case()).unwrap();
        let course = Course::new(&cl, &t_insertion(), &t_target(25.0));
        // From the insertion point: 80 mm up the ICA + 25 mm along the M1.
        let at = |p: DVec3| course.path_length_mm(&cl.nearest(p));
        assert!((at(DVec3::new(0.0, 0.0, 20.0)) - 105.0).abs() < 1e-9);
        assert!((at(DVec3::new(0.0, 0.0, 97.5)) - 27.5).abs() < 1e-9);
        assert!((at(DVec3::new(10.0, 0.0, 100.0)) - 15.0).abs() < 1e-9);
        assert!((at(DVec3::new(25.0, 0.0, 100.0))).abs() < 1e-9);
        assert!((at(DVec3::new(33.0, 0.0, 100.0)) - 8.0).abs() < 1e-9);
        // In the A1, 12 mm from the terminus: back 12 mm, then 25 mm.
        assert!((at(DVec3::new(-12.0, 0.0, 100.0)) - 37.0).abs() < 1e-9);
        // Same segment as the target (segment 12 of the M1, 24–26 mm).
        assert!((at(DVec3::new(25.5, 0.0, 100.0)) - 0.5).abs() < 1e-9);
        // Off the route: along the ophthalmic from its ostium, along the A1 from the terminus.
        assert!(
            (course.distance_off_route_mm(&cl.nearest(DVec3::new(0.0, -6.0, 60.0))) - 6.0).abs()
                < 1e-9
        );
        assert!(
            (course.distance_off_route_mm(&cl.nearest(DVec3::new(-7.0, 0.0, 100.2))) - 7.0).abs()
                < 1e-9
        );
        assert_eq!(
            course.distance_off_route_mm(&cl.nearest(DVec3::new(0.0, 0.3, 41.0))),
            0.0
        );

        assert_eq!(course.route_branches(), &[0, 1]);
        // Off the route: the ophthalmic at 40 mm along the route (z = 60) toward −y, and the
        // A1 at the terminus (80 mm) toward −x.
        let sb = course.side_branches();
        assert_eq!(sb.len(), 2);
        assert_eq!((sb[0].branch, sb[1].branch), (3, 2));
        assert!(
            (sb[0].route_arc_mm - 40.0).abs() < 1e-9 && (sb[1].route_arc_mm - 80.0).abs() < 1e-9
        );
        assert!((sb[0].direction + DVec3::Y).length() < 1e-9);
        assert!((sb[1].direction + DVec3::X).length() < 1e-9);
        assert_eq!(sb[1].ostium_mm, DVec3::new(0.0, 0.0, 100.0));
        let r = course.route_mm();
        assert_eq!(r[0], DVec3::new(0.0, 0.0, 20.0));
        assert_eq!(*r.last().unwrap(), DVec3::new(25.0, 0.0, 100.0));
        let len: f64 = r.windows(2).map(|w| w[0].distance(w[1])).sum();
        assert!((len - 105.0).abs() < 1e-9);

        let wrong = |p: DVec3| course.in_wrong_branch(&cl.nearest(p), 3.0);
        assert!(!wrong(DVec3::new(0.0, 0.0, 99.0)));
        assert!(!wrong(DVec3::new(-2.0, 0.0, 100.0))); // in the A1 but within the margin
        assert!(wrong(DVec3::new(-4.0, 0.0, 100.0)));
        assert!(wrong(DVec3::new(0.0, -5.0, 60.0))); // ophthalmic
        assert!(!wrong(DVec3::new(30.0, 0.0, 100.0))); // M1 beyond the target is on-route

        let dead = |p: DVec3| course.at_dead_end(&cl.nearest(p), 1.0);
        assert!(dead(DVec3::new(-29.5, 0.0, 100.0)));
        assert!(dead(DVec3::new(-35.0, 0.0, 100.0)));
        assert!(!dead(DVec3::new(-28.0, 0.0, 100.0)));
        assert!(dead(DVec3::new(0.0, -9.5, 60.0)));
        assert!(dead(DVec3::new(39.5, 0.0, 100.0)));
        // The ICA origin is behind the guide catheter: not a dead end.
        assert!(!dead(DVec3::new(0.0, 0.0, 0.5)));
    }
}

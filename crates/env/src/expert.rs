//! The scripted expert: a careful operator with privileged knowledge.
//!
//! Why: it proves the task is solvable in our physics and anatomy, and it records the
//! demonstrations the IRL stage learns from (the paper used a human at a keyboard). It
//! knows what an operator reads off a roadmap, and more: the centerline route to the
//! target and the guidewire's 3D shape. It works the way operators describe the
//! micro-catheter/micro-wire technique:
//!
//! 1. **Advance as a pair.** In open stretches the catheter and the wire advance together,
//!    the wire's curved tip just inside the catheter, so the stiffer, straight pair follows
//!    the vessel and does not catch on small ostia.
//! 2. **Lead with the wire when the pair is stuck.** When the pair stops making progress
//!    or its tip slips into a branch off the route, the expert pulls both back a few
//!    millimetres and advances the wire alone, its curved tip aimed along the route
//!    (into the route's turn, or back toward the centerline where side branches open);
//!    the catheter waits, then follows once the wire is well past the obstacle.
//! 3. **Retry with a new orientation.** When the wire itself stalls or enters a wrong
//!    branch, it is pulled back and turned by a further step before the next try, so
//!    successive tries sweep the tip's orientation.

use glam::DVec3;

use crate::action::{
    Action, CATHETER_ROTATION, CATHETER_TRANSLATION, GUIDEWIRE_ROTATION, GUIDEWIRE_TRANSLATION,
};
use crate::controller::{Controller, ControllerInput};
use crate::course::SideBranch;

/// Settings of the scripted expert.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExpertParams {
    /// Wire tip ahead of the catheter tip while the pair advances together, mm (≤ 0: the
    /// wire tip inside the catheter). Default: 0.
    pub pair_gap_mm: f64,
    /// While steering, the wire tip is kept at least this far out of the catheter (its
    /// curved tip free), mm. Default: 4.
    pub tip_out_mm: f64,
    /// While steering, the catheter follows this far behind the wire tip, mm. Default: 8.
    pub lead_mm: f64,
    /// The wire leads until its tip is this far (along the route) past where the pair got
    /// stuck, mm. Default: 10.
    pub lead_past_mm: f64,
    /// The route's direction is read this far ahead of the tip, mm. Default: 6.
    pub lookahead_mm: f64,
    /// While steering, the bend is aimed where the route turns by more than this over the
    /// look-ahead (|Δ unit tangent|, ≈ the turn angle in rad); elsewhere it is aimed at the
    /// centerline 4 mm ahead when the tip is off it. Default: 0.2.
    pub turn_threshold: f64,
    /// Wire push speed while steering with its aim within `aim_tolerance_rad`, normalised.
    /// Default: 1 (slower pushing spends the 200-step budget: on vasc07 the expert timed out
    /// in half its episodes at 0.6).
    pub steer_push: f64,
    /// Wire push speed while steering with a worse aim, normalised. Default: 0.6.
    pub slow_push: f64,
    /// Aim error that counts as aimed, rad. Default: 0.6.
    pub aim_tolerance_rad: f64,
    /// Pushing steps of the pair without path progress that count as stuck. Default: 30
    /// (the pair usually gets through slack and friction by pushing on).
    pub pair_stall_steps: usize,
    /// Pushing steps of the pair without path progress that count as stuck when its tip
    /// sits in a side branch's ostium. Default: 5.
    pub ostium_stall_steps: usize,
    /// Pushing steps of the leading wire without path progress that count as stuck.
    /// Default: 4.
    pub stall_steps: usize,
    /// Least path progress over `stall_steps` that counts as progress, mm. Default: 1.
    pub stall_progress_mm: f64,
    /// How far to pull back when stuck, mm. Default: 6.
    pub backoff_mm: f64,
    /// Wire retries from one catheter position before the pair backs off further.
    /// Default: 5.
    pub wire_tries: usize,
    /// Extra wire rotation before each retry of the wire, rad. Default: 1.2 (≈ 70°).
    pub retry_turn_rad: f64,
    /// While steering, the wire tip counts as in a branch off the route beyond this
    /// margin, mm. Default: 2 (smaller margins flag the tip at every ostium it brushes).
    pub wrong_branch_margin_mm: f64,
    /// The pair counts as in a branch off the route beyond this margin, mm (larger: at an
    /// ostium the nearest centerline is often the side branch's while the tip is still in
    /// the main lumen). Default: 2.5.
    pub pair_wrong_margin_mm: f64,
    /// Tip force above which the wire stops pushing, N. Default: infinite (off).
    pub force_limit_n: f64,
    /// A leading wire that stalls with its tip within this margin of the route is supported
    /// (the catheter advanced over it) before it is pulled back, mm. Default: 1.
    pub support_margin_mm: f64,
    /// Most steps the catheter advances for one support, steps. Default: 6.
    pub support_steps: usize,
    /// While steering, the bend is also aimed away from the ostia of side branches that
    /// leave the route from this far behind the tip to `lookahead_mm` ahead, mm. Default: 2.
    pub avoid_behind_mm: f64,
    /// Weight of aiming away from those ostia against aiming along the route (1: equal;
    /// 0: off). Default: 1.
    pub avoid_weight: f64,
    /// Least speed of a positioning move of the wire (pushing its tip out, pulling it back),
    /// normalised: the drive's friction may hold a device under smaller commands.
    /// Default: 0.5.
    pub min_move: f64,
    /// Most steps a positioning move of the wire takes before the expert goes on, steps.
    /// Default: 4 (on vasc07 such moves waited 40–60 steps for the last 0.1 mm).
    pub move_steps: usize,
    /// While the pair advances, the catheter's shaped tip (and the wire inside it) is turned
    /// so that the pair's bend points along the route (into its turn, away from ostia), as
    /// an operator steers a pre-shaped micro-catheter. Default: true (the `paper` devices'
    /// catheter has a J tip, which carries most of the pair's curvature; with a straight
    /// catheter the bend is too small to read and nothing turns).
    pub pair_aim: bool,
    /// Times a stalled or misdirected pair is pulled back and pushed again as a pair (its
    /// bend turned a further `retry_turn_rad` each time) before the wire leads. Default: 2
    /// (in ≥ 100° siphon loops a leading wire alone stalls where the pair gets through).
    pub pair_tries: usize,
    /// Aim errors below this are not corrected, rad (hysteresis against the aim swinging
    /// from step to step). Default: 0.25 (≈ 14°).
    pub aim_deadband_rad: f64,
    /// Weight of the previous step's wanted bend direction in the new one (0: none; the
    /// wanted direction is smoothed over steps near side branches). Default: 0.6.
    pub aim_smoothing: f64,
    /// Least lateral bend of a tip (sine of the angle between its last 0.5 mm and its shaft
    /// 4–6 mm back) for its orientation to be read; below it the tip is held, not turned.
    /// Default: 0.1 (≈ 6°; a bend straightened by the wall points nowhere readable).
    pub min_bend: f64,
    /// While the pair's tip is in the carotid siphon (the ICA's cavernous and clinoid
    /// segments), a pair that stops making progress is not pulled back: it keeps pushing
    /// (only a tip in a side branch beyond `pair_wrong_margin_mm` backs off). Default: true
    /// (on the hard set, hard01/05/10/15/20 × 8 episodes, stall back-offs in ≥ 100° loops
    /// ended 20 of 40 episodes as siphon stalls; pushing on passes the loop, as push-only
    /// does).
    pub push_through_siphon: bool,
    /// A tip whose nearest centerline is a side branch with its ostium more than this far
    /// ahead of the tip's point on the route is not in that branch, mm (it would have had to
    /// pass the ostium). Default: 3.
    pub ostium_ahead_mm: f64,
}

impl Default for ExpertParams {
    fn default() -> Self {
        ExpertParams {
            pair_gap_mm: 0.0,
            tip_out_mm: 4.0,
            lead_mm: 8.0,
            lead_past_mm: 10.0,
            lookahead_mm: 6.0,
            turn_threshold: 0.2,
            steer_push: 1.0,
            slow_push: 0.6,
            aim_tolerance_rad: 0.6,
            pair_stall_steps: 30,
            ostium_stall_steps: 5,
            stall_steps: 4,
            stall_progress_mm: 1.0,
            backoff_mm: 6.0,
            retry_turn_rad: 1.2,
            wire_tries: 5,
            wrong_branch_margin_mm: 2.0,
            pair_wrong_margin_mm: 2.5,
            force_limit_n: f64::INFINITY,
            support_margin_mm: 1.0,
            support_steps: 6,
            avoid_behind_mm: 2.0,
            avoid_weight: 1.0,
            min_move: 0.5,
            move_steps: 4,
            pair_aim: true,
            pair_tries: 2,
            aim_deadband_rad: 0.25,
            aim_smoothing: 0.6,
            min_bend: 0.1,
            push_through_siphon: true,
            ostium_ahead_mm: 3.0,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Mode {
    /// Both devices advance together.
    Pair,
    /// Both devices pull back until the catheter tip is on the route at least `backoff_mm`
    /// before `stuck_s` (by position: pulling first takes up slack), at most to
    /// `min_cath_mm` inserted; then the pair pushes again (`then_pair`, its bend turned a
    /// further step) or the wire is pushed out of the catheter and steers.
    PairBackOff {
        stuck_s: f64,
        min_cath_mm: f64,
        then_pair: bool,
    },
    /// The wire pushes its curved tip out of the catheter, then steers.
    TipOut { until_s: f64, steps: usize },
    /// The wire leads, aimed, until its tip passes route arc `until_s`.
    Steer { until_s: f64 },
    /// The wire alone pulls back to this inserted length, then steers again (each retry aims
    /// a further `retry_turn_rad` around the shaft).
    WireBackOff {
        wire_mm: f64,
        until_s: f64,
        steps: usize,
    },
    /// The wire stalled on the route: it holds while the catheter advances over it (to
    /// `tip_out_mm` behind its tip) for support, then the wire steers on. `steps` counts
    /// the steps spent (the catheter may not get there).
    Support { until_s: f64, steps: usize },
}

/// The scripted expert controller.
#[derive(Clone, Debug)]
pub struct Expert {
    params: ExpertParams,
    mode: Mode,
    history_mm: Vec<f64>,
    last_push: f64,
    wire_tries: usize,
    pair_tries: usize,
    /// The smoothed wanted bend directions (world frame) of the wire and of the pair.
    wire_want: Option<DVec3>,
    pair_want: Option<DVec3>,
}

impl Expert {
    /// An expert with the given settings.
    pub fn new(params: ExpertParams) -> Self {
        Expert {
            params,
            mode: Mode::Pair,
            history_mm: Vec::new(),
            last_push: 0.0,
            wire_tries: 0,
            pair_tries: 0,
            wire_want: None,
            pair_want: None,
        }
    }
}

impl Expert {
    /// The name of what the expert is doing now (`pair`, `pair-back-off`, `tip-out`, `steer`,
    /// `wire-back-off`): for traces and tests.
    pub fn phase(&self) -> &'static str {
        match self.mode {
            Mode::Pair => "pair",
            Mode::PairBackOff { .. } => "pair-back-off",
            Mode::TipOut { .. } => "tip-out",
            Mode::Steer { .. } => "steer",
            Mode::WireBackOff { .. } => "wire-back-off",
            Mode::Support { .. } => "support",
        }
    }
}

impl Default for Expert {
    fn default() -> Self {
        Expert::new(ExpertParams::default())
    }
}

/// Arc length of the point of `route` nearest `p`, and the route's total length, mm.
/// Public for diagnostics (crates/env/examples/siphon_trace.rs) that place states on a route.
pub fn project_on_route(route: &[DVec3], p: DVec3) -> (f64, f64) {
    let mut best = (f64::INFINITY, 0.0);
    let mut acc = 0.0;
    for w in route.windows(2) {
        let ab = w[1] - w[0];
        let len = ab.length();
        if len <= 0.0 {
            continue;
        }
        let t = ((p - w[0]).dot(ab) / (len * len)).clamp(0.0, 1.0);
        let d = p.distance_squared(w[0] + t * ab);
        if d < best.0 {
            best = (d, acc + t * len);
        }
        acc += len;
    }
    (best.1, acc)
}

/// The point at arc length `s` along a polyline (clamped to it); the origin for an empty one.
pub fn point_at(poly: &[DVec3], s: f64) -> DVec3 {
    let mut acc = 0.0;
    for w in poly.windows(2) {
        let len = w[0].distance(w[1]);
        if len > 0.0 && acc + len >= s {
            return w[0].lerp(w[1], ((s - acc) / len).clamp(0.0, 1.0));
        }
        acc += len;
    }
    *poly.last().unwrap_or(&DVec3::ZERO)
}

/// The part of `v` perpendicular to the unit vector `axis`.
fn lateral(v: DVec3, axis: DVec3) -> DVec3 {
    v - v.dot(axis) * axis
}

/// Signed angle that turns `from` onto `to` about `axis` (perpendicular parts), rad.
fn signed_angle(from: DVec3, to: DVec3, axis: DVec3) -> Option<f64> {
    let a = lateral(from, axis).try_normalize()?;
    let b = lateral(to, axis).try_normalize()?;
    Some(a.cross(b).dot(axis).atan2(a.dot(b)))
}

/// Where a shaped tip is on the route, for aiming its bend.
struct AimContext<'a> {
    route: &'a [DVec3],
    branches: &'a [SideBranch],
    tip_mm: DVec3,
    s_tip_mm: f64,
}

/// The rotation about the shaft (rad, signed, not yet wrapped) that turns the bend of a
/// shaped tip onto where it should point: into the route's turn ahead when it turns, else
/// toward the centerline 4 mm ahead, in both cases also away from the ostia of side branches
/// just ahead. `shape` is the device's centreline, tip first, mm. `smooth` holds the wanted
/// direction of the last step (world frame), blended in by `aim_smoothing`. `None` when the
/// tip's bend cannot be read (straightened) or nothing is wanted.
fn aim_error(
    p: &ExpertParams,
    shape: &[DVec3],
    at: &AimContext<'_>,
    smooth: &mut Option<DVec3>,
) -> Option<f64> {
    if shape.len() < 2 {
        return None;
    }
    let tip_dir = (shape[0] - point_at(shape, 0.5)).try_normalize()?;
    let sd = (point_at(shape, 4.0) - point_at(shape, 6.0)).try_normalize()?;
    if lateral(tip_dir, sd).length() < p.min_bend {
        return None;
    }
    let route = at.route;
    let s_tip = at.s_tip_mm;
    let tangent = |s: f64| (point_at(route, s + 1.0) - point_at(route, s - 1.0)).try_normalize();
    let turn = match (tangent(s_tip + p.lookahead_mm), tangent(s_tip)) {
        (Some(x), Some(y)) => x - y,
        _ => DVec3::ZERO,
    };
    let lt = lateral(turn, sd);
    let centre = lateral(point_at(route, s_tip + 4.0) - at.tip_mm, sd);
    let base = if lt.length() > p.turn_threshold {
        lt.try_normalize()
    } else if centre.length() > 0.3 {
        centre.try_normalize()
    } else {
        None
    };
    // Away from the ostia of side branches just ahead of the tip.
    let away: DVec3 = at
        .branches
        .iter()
        .filter(|b| {
            b.route_arc_mm > s_tip - p.avoid_behind_mm && b.route_arc_mm < s_tip + p.lookahead_mm
        })
        .filter_map(|b| lateral(b.direction, sd).try_normalize())
        .fold(DVec3::ZERO, |acc, d| acc - d);
    let away = away.try_normalize().map(|v| p.avoid_weight * v);
    let want = match (base, away) {
        (Some(b), Some(v)) => (b + v).try_normalize(),
        (b, v) => b.or(v),
    };
    let Some(want) = want else {
        *smooth = None;
        return None;
    };
    let want = match *smooth {
        Some(prev) => (p.aim_smoothing * prev + (1.0 - p.aim_smoothing) * want)
            .try_normalize()
            .unwrap_or(want),
        None => want,
    };
    *smooth = Some(want);
    signed_angle(tip_dir, want, sd)
}

/// True when `branch` leaves the route at an ostium more than `margin_mm` ahead of route arc
/// `s_tip_mm` (a tip that has not got there cannot be in it), mm. Branches that do not leave
/// the route itself (sub-branches of a side branch) are never ahead.
fn ostium_ahead(branches: &[SideBranch], branch: usize, s_tip_mm: f64, margin_mm: f64) -> bool {
    branches
        .iter()
        .any(|b| b.branch == branch && b.route_arc_mm > s_tip_mm + margin_mm)
}

/// `x` wrapped to (−π, π], rad.
fn wrap_angle(x: f64) -> f64 {
    x - std::f64::consts::TAU * (x / std::f64::consts::TAU).round()
}

impl Controller for Expert {
    fn name(&self) -> &str {
        "expert"
    }

    fn reset(&mut self, _seed: u64) {
        self.mode = Mode::Pair;
        self.history_mm.clear();
        self.last_push = 0.0;
        self.wire_tries = 0;
        self.pair_tries = 0;
        self.wire_want = None;
        self.pair_want = None;
    }

    fn act(&mut self, input: &ControllerInput<'_>) -> Action {
        let p = self.params;
        let snap = input.snapshot;
        let wire = &snap.guidewire;
        let tip = wire.tip_mm();
        let dt = input.params.dt_s();
        let step_mm = input.params.max_translation_mm_s * dt;
        let rot_step_rad = input.params.max_rotation_rad_s() * dt;
        let route = input.course.route_mm();
        let cl = input.centerlines;
        let loc = cl.nearest(tip);
        let path_mm = input.course.path_length_mm(&loc);

        // Progress is judged only over steps that pushed the wire.
        if self.last_push > 0.1 {
            self.history_mm.push(path_mm);
        }
        let n = self.history_mm.len();
        let stalled_for =
            |k: usize| n > k && self.history_mm[n - 1 - k] - path_mm < p.stall_progress_mm;
        let stalled = stalled_for(p.stall_steps);
        let (s_tip, s_end) = project_on_route(route, tip);
        // In a branch off the route beyond margin `m`; a side branch whose ostium lies
        // ahead of the tip (along the route) does not count: in tight loops a side branch
        // running beside the route is often the nearest centerline while the tip is still
        // in the route's lumen before that ostium.
        let wrong_by = |m: f64| {
            input.course.in_wrong_branch(&loc, m)
                && !ostium_ahead(
                    input.course.side_branches(),
                    loc.branch,
                    s_tip,
                    p.ostium_ahead_mm,
                )
        };
        let wire_in = wire.inserted_mm;
        let cath_in = snap.catheter.inserted_mm;
        // Speed (normalised) that moves a device from `now` to `want` in one step.
        let toward = |want: f64, now: f64| ((want - now) / step_mm).clamp(-1.0, 1.0);
        // Do not push the wire beyond the route's end.
        let room = ((s_end - s_tip).max(0.0) / step_mm + 0.2).min(1.0);

        let mut a = [0.0; 4];
        match self.mode {
            Mode::Pair => {
                // Stuck in a side branch's ostium: the tip's nearest centerline is off the
                // route (however slightly) and the pair has stopped.
                let siphon = p.push_through_siphon && crate::episode::in_siphon(cl.tree(), &loc);
                let jammed = !siphon && wrong_by(0.0) && stalled_for(p.ostium_stall_steps);
                let stuck = !siphon && stalled_for(p.pair_stall_steps);
                if wrong_by(p.pair_wrong_margin_mm) || jammed || stuck {
                    // Pull back (releasing the load the rod has stored), then push again as
                    // a pair with the bend turned on, or, after `pair_tries`, lead with the
                    // wire.
                    let then_pair = self.pair_tries < p.pair_tries;
                    self.pair_tries += 1;
                    self.mode = Mode::PairBackOff {
                        stuck_s: s_tip,
                        min_cath_mm: (cath_in - 4.0 * p.backoff_mm).max(0.0),
                        then_pair,
                    };
                    self.history_mm.clear();
                    a[CATHETER_TRANSLATION] = -1.0;
                    a[GUIDEWIRE_TRANSLATION] = -1.0;
                } else {
                    a[GUIDEWIRE_TRANSLATION] = room;
                    a[CATHETER_TRANSLATION] = toward(
                        wire_in + a[GUIDEWIRE_TRANSLATION] * step_mm - p.pair_gap_mm,
                        cath_in,
                    );
                    if p.pair_aim {
                        // Steer the pair with the catheter's shaped tip; the wire inside
                        // turns with it (its own bend adds to the pair's).
                        let s_cath = project_on_route(route, snap.catheter.tip_mm()).0;
                        let at = AimContext {
                            route,
                            branches: input.course.side_branches(),
                            tip_mm: snap.catheter.tip_mm(),
                            s_tip_mm: s_cath,
                        };
                        let offset = self.pair_tries as f64 * p.retry_turn_rad;
                        let err = aim_error(&p, &snap.catheter_shape_mm, &at, &mut self.pair_want)
                            .map(|e| wrap_angle(e + offset));
                        if let Some(err) = err.filter(|e| e.abs() > p.aim_deadband_rad) {
                            let r = (err / rot_step_rad).clamp(-1.0, 1.0);
                            a[CATHETER_ROTATION] = r;
                            a[GUIDEWIRE_ROTATION] = r;
                        }
                    }
                }
            }
            Mode::PairBackOff {
                stuck_s,
                min_cath_mm,
                then_pair,
            } => {
                let cath_tip = snap.catheter.tip_mm();
                let (s_cath, _) = project_on_route(route, cath_tip);
                let cath_off = input.course.in_wrong_branch(&cl.nearest(cath_tip), 0.0);
                if (cath_off || s_cath > stuck_s - p.backoff_mm) && cath_in > min_cath_mm {
                    a[CATHETER_TRANSLATION] = -1.0;
                    // The wire comes back with the catheter, its tip just inside.
                    a[GUIDEWIRE_TRANSLATION] = toward(cath_in - step_mm, wire_in).min(0.0);
                } else if then_pair {
                    self.mode = Mode::Pair;
                    self.pair_want = None;
                    self.history_mm.clear();
                } else {
                    self.mode = Mode::TipOut {
                        until_s: stuck_s + p.lead_past_mm,
                        steps: 0,
                    };
                    self.history_mm.clear();
                }
            }
            Mode::TipOut { until_s, steps } => {
                // Small commands may not move a device held by friction: push at least
                // `min_move` and give up waiting after `move_steps`.
                if wire_in < cath_in + p.tip_out_mm - 0.3 && steps < p.move_steps {
                    self.mode = Mode::TipOut {
                        until_s,
                        steps: steps + 1,
                    };
                    a[GUIDEWIRE_TRANSLATION] =
                        toward(cath_in + p.tip_out_mm, wire_in).max(p.min_move);
                } else {
                    self.mode = Mode::Steer { until_s };
                    self.history_mm.clear();
                }
            }
            Mode::Steer { until_s } => {
                let wrong = wrong_by(p.wrong_branch_margin_mm);
                if s_tip > until_s && !wrong {
                    // Past the obstacle: the catheter catches up, then the pair goes on.
                    if cath_in >= wire_in - p.pair_gap_mm - 0.5 {
                        self.mode = Mode::Pair;
                        self.wire_tries = 0;
                        self.pair_tries = 0;
                        self.pair_want = None;
                        self.history_mm.clear();
                    }
                    a[CATHETER_TRANSLATION] = toward(wire_in - p.pair_gap_mm, cath_in);
                } else if stalled
                    && !wrong_by(p.support_margin_mm)
                    && cath_in < wire_in - p.tip_out_mm - 1.0
                {
                    // Stalled on the route with the catheter far behind: bring the catheter
                    // up over the wire for support instead of giving up ground.
                    self.mode = Mode::Support { until_s, steps: 0 };
                    self.history_mm.clear();
                    a[CATHETER_TRANSLATION] = toward(wire_in - p.tip_out_mm, cath_in).max(0.0);
                } else if (wrong || stalled) && self.wire_tries >= p.wire_tries {
                    // The wire keeps failing from here: back the pair off further.
                    self.wire_tries = 0;
                    self.mode = Mode::PairBackOff {
                        stuck_s: until_s - p.lead_past_mm,
                        min_cath_mm: (cath_in - 2.0 * p.backoff_mm).max(0.0),
                        then_pair: false,
                    };
                    self.history_mm.clear();
                } else if wrong || stalled {
                    // Pull the wire back; out of a wrong branch it may go into the catheter,
                    // otherwise its curved tip stays out.
                    self.wire_tries += 1;
                    let floor = if wrong {
                        cath_in - 1.0
                    } else {
                        (cath_in + p.tip_out_mm).min(wire_in)
                    };
                    let wire_mm = (wire_in - p.backoff_mm).max(floor).max(0.0);
                    self.mode = Mode::WireBackOff {
                        wire_mm,
                        until_s,
                        steps: 0,
                    };
                    self.history_mm.clear();
                    a[GUIDEWIRE_TRANSLATION] = toward(wire_mm, wire_in).min(0.0);
                } else {
                    // Aim the bend: into the route's turn ahead, else at the centerline;
                    // each retry from here aims a further step around the shaft.
                    let shape = if snap.guidewire_shape_mm.len() >= 2 {
                        snap.guidewire_shape_mm.as_slice()
                    } else {
                        &wire.tracking_mm[..]
                    };
                    let at = AimContext {
                        route,
                        branches: input.course.side_branches(),
                        tip_mm: tip,
                        s_tip_mm: s_tip,
                    };
                    let offset = self.wire_tries as f64 * p.retry_turn_rad;
                    let aim_error = aim_error(&p, shape, &at, &mut self.wire_want)
                        .map(|e| wrap_angle(e + offset));
                    let push = match aim_error {
                        Some(err) => {
                            if err.abs() > p.aim_deadband_rad {
                                a[GUIDEWIRE_ROTATION] = (err / rot_step_rad).clamp(-1.0, 1.0);
                            }
                            if err.abs() <= p.aim_tolerance_rad {
                                p.steer_push
                            } else {
                                p.slow_push
                            }
                        }
                        None => p.steer_push,
                    };
                    let push = if snap.tip_force_n > p.force_limit_n {
                        0.0
                    } else {
                        push
                    };
                    a[GUIDEWIRE_TRANSLATION] = push.min(room);
                    // The catheter follows the leading wire at `lead_mm` (never pulling back),
                    // supporting it without covering its curved tip.
                    a[CATHETER_TRANSLATION] = toward(wire_in - p.lead_mm, cath_in).max(0.0);
                }
            }
            Mode::Support { until_s, steps } => {
                let want = wire_in - p.tip_out_mm;
                if cath_in >= want - 0.3 || steps >= p.support_steps {
                    self.mode = Mode::Steer { until_s };
                    self.history_mm.clear();
                } else {
                    self.mode = Mode::Support {
                        until_s,
                        steps: steps + 1,
                    };
                    a[CATHETER_TRANSLATION] = toward(want, cath_in).max(0.0);
                }
            }
            Mode::WireBackOff {
                wire_mm,
                until_s,
                steps,
            } => {
                if wire_in > wire_mm + 0.3 && steps < p.move_steps {
                    self.mode = Mode::WireBackOff {
                        wire_mm,
                        until_s,
                        steps: steps + 1,
                    };
                    a[GUIDEWIRE_TRANSLATION] = toward(wire_mm, wire_in).min(-p.min_move);
                } else {
                    self.mode = Mode::TipOut { until_s, steps: 0 };
                }
            }
        }
        self.last_push = a[GUIDEWIRE_TRANSLATION];
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A straight route along +z that turns toward +x from z = 20 mm (a quarter circle of
    /// radius 5 mm), 1 mm spacing.
    fn turning_route() -> Vec<DVec3> {
        let mut r: Vec<DVec3> = (0..=20).map(|k| DVec3::new(0.0, 0.0, k as f64)).collect();
        for k in 1..=8 {
            let a = k as f64 / 8.0 * std::f64::consts::FRAC_PI_2;
            r.push(DVec3::new(5.0 - 5.0 * a.cos(), 0.0, 20.0 + 5.0 * a.sin()));
        }
        r
    }

    /// A device along +z ending at z = `tip_z`, its last 2 mm bent toward `bend` (unit, ⊥ z)
    /// by `angle` rad; tip first.
    fn bent_shape(tip_z: f64, bend: DVec3, angle: f64) -> Vec<DVec3> {
        let knee = DVec3::new(0.0, 0.0, tip_z - 2.0);
        let tip = knee + 2.0 * (angle.cos() * DVec3::Z + angle.sin() * bend);
        let mut s = vec![tip, knee];
        s.extend((1..=10).map(|k| knee - DVec3::Z * k as f64));
        s
    }

    fn ctx(route: &[DVec3], tip: DVec3) -> AimContext<'_> {
        AimContext {
            route,
            branches: &[],
            tip_mm: tip,
            s_tip_mm: project_on_route(route, tip).0,
        }
    }

    #[test]
    fn the_bend_is_aimed_into_the_routes_turn() {
        let p = ExpertParams {
            aim_smoothing: 0.0,
            ..ExpertParams::default()
        };
        let route = turning_route();
        // tip 2 mm before the turn, bent toward +y: the turn is toward +x, a quarter turn
        // about +z the negative way (from +y to +x)
        let shape = bent_shape(18.0, DVec3::Y, 0.5);
        let err = aim_error(&p, &shape, &ctx(&route, shape[0]), &mut None).unwrap();
        assert!(
            (err + std::f64::consts::FRAC_PI_2).abs() < 0.1,
            "aim error {err} rad, want −π/2"
        );
        // bent toward +x already: nothing to turn
        let shape = bent_shape(18.0, DVec3::X, 0.5);
        let err = aim_error(&p, &shape, &ctx(&route, shape[0]), &mut None).unwrap();
        assert!(err.abs() < 0.1, "aim error {err} rad, want 0");
    }

    #[test]
    fn a_straightened_tip_is_not_turned() {
        let p = ExpertParams::default();
        let route = turning_route();
        // bent by 3° only (sin 3° < min_bend): its orientation cannot be read
        let shape = bent_shape(18.0, DVec3::Y, 0.05);
        let mut smooth = None;
        assert_eq!(
            aim_error(&p, &shape, &ctx(&route, shape[0]), &mut smooth),
            None
        );
        let shape = bent_shape(18.0, DVec3::Y, 0.5);
        assert!(aim_error(&p, &shape, &ctx(&route, shape[0]), &mut smooth).is_some());
    }

    #[test]
    fn the_wanted_direction_is_smoothed_over_steps() {
        let p = ExpertParams::default();
        let route = turning_route();
        let shape = bent_shape(18.0, DVec3::Y, 0.5);
        // last step wanted −y; now the route wants +x: the blend lies between them, so the
        // error is not the quarter turn a fresh aim asks for (it keeps part of the old aim)
        let mut smooth = Some(-DVec3::Y);
        let err = aim_error(&p, &shape, &ctx(&route, shape[0]), &mut smooth).unwrap();
        let fresh = aim_error(&p, &shape, &ctx(&route, shape[0]), &mut None).unwrap();
        assert!(
            err.abs() > fresh.abs() + 0.2,
            "smoothed {err}, fresh {fresh}"
        );
        assert!(smooth.is_some_and(|w| w.x > 0.0 && w.y < 0.0), "{smooth:?}");
        // without smoothing the memory plays no part
        let q = ExpertParams {
            aim_smoothing: 0.0,
            ..p
        };
        let e0 = aim_error(&q, &shape, &ctx(&route, shape[0]), &mut Some(-DVec3::Y)).unwrap();
        assert!((e0 - fresh).abs() < 1e-9);
    }

    #[test]
    fn a_side_branch_ahead_of_the_tip_is_not_where_the_tip_is() {
        let b = |branch, arc| SideBranch {
            branch,
            ostium_mm: DVec3::ZERO,
            direction: DVec3::X,
            route_arc_mm: arc,
        };
        let branches = [b(4, 150.0), b(5, 160.0)];
        assert!(ostium_ahead(&branches, 5, 150.0, 3.0));
        assert!(!ostium_ahead(&branches, 5, 158.0, 3.0));
        assert!(!ostium_ahead(&branches, 4, 150.0, 3.0));
        // not a side branch of the route (e.g. a sub-branch): never ahead
        assert!(!ostium_ahead(&branches, 9, 0.0, 3.0));
    }

    #[test]
    fn wrap_angle_maps_into_one_turn() {
        use std::f64::consts::PI;
        assert!((wrap_angle(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
        assert!((wrap_angle(-3.0 * PI / 2.0) - PI / 2.0).abs() < 1e-12);
        assert!((wrap_angle(0.3) - 0.3).abs() < 1e-12);
    }
}

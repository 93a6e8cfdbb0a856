//! Diagnostics: trace a controller per step on scheduled eval episodes with the rod's
//! mechanics (base push force, solver convergence, wall forces, where the tip stands).
//! Usage: `siphon_trace CONTROLLER CASE SEED K[,K..] [summary]`; CONTROLLER is `expert`,
//! `push` or `wire-lead`. With `summary` only one line per episode is printed.
use anatomy::Lumen;
use env::*;
use std::sync::Arc;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let ctrl = a[1].clone();
    let case = a[2].clone();
    let seed: u64 = a[3].parse().unwrap();
    let ks: Vec<usize> = a[4].split(',').map(|s| s.parse().unwrap()).collect();
    let summary = a.get(5).is_some_and(|s| s == "summary");
    let mut p = EnvParams {
        cases: vec![case.clone()],
        ..EnvParams::default()
    };
    // Experiments (not defaults): JAM_N overrides the solver's jam residual, N.
    if let Some(v) = std::env::var("JAM_N").ok().and_then(|v| v.parse().ok()) {
        p.physics.solver.jam_residual_n = v;
    }
    let cases = Arc::new(CaseSet::load(&p.cases).unwrap());
    for k in ks {
        let ep = evaluation::scheduled_episode(&p, &cases, seed, 0, k).unwrap();
        let mut env = evaluation::make_env(&p, &cases).unwrap();
        env.reset_to(ep.spec).unwrap();
        let mut c = evaluation::make_controller(&ctrl).unwrap();
        c.reset(derive_seed(ep.seed, CONTROLLER_SEED_STREAM));
        let mut ex = Expert::default();
        ex.reset(derive_seed(ep.seed, CONTROLLER_SEED_STREAM));
        let is_expert = ctrl == "expert";
        if !summary {
            println!("== {ctrl} {case} k{k} {:?}", ep.spec);
        }
        let cd = cases.get(0).unwrap().clone();
        if !summary {
            let course = env.course().unwrap();
            let route = course.route_mm();
            for b in course.side_branches() {
                println!(
                    "side branch {} at route arc {:.1} mm",
                    cd.case.tree.branches[b.branch].name, b.route_arc_mm
                );
            }
            // the route's turn over 10 mm, every 5 mm of route arc
            let len: f64 = route.windows(2).map(|w| w[0].distance(w[1])).sum();
            let at = |s: f64| env::point_at(route, s);
            let mut line = String::from("turn/10mm (deg) from arc 100:");
            let mut s0 = 100.0;
            while s0 + 11.0 < len {
                let t0 = (at(s0 + 0.5) - at(s0 - 0.5)).normalize();
                let t1 = (at(s0 + 10.5) - at(s0 + 9.5)).normalize();
                line += &format!(
                    " {:.0}@{:.0}",
                    t0.dot(t1).clamp(-1.0, 1.0).acos().to_degrees(),
                    s0
                );
                s0 += 5.0;
            }
            println!("{line} (route {len:.0} mm)");
        }
        let mut held = 0usize;
        let mut pushes = 0usize;
        let mut unconv = 0usize;
        loop {
            let phase = ex.phase();
            let (act, before_w, before_c) = {
                let inp = env.controller_input().unwrap();
                let act = if is_expert { ex.act(&inp) } else { c.act(&inp) };
                (
                    act,
                    inp.snapshot.guidewire.inserted_mm,
                    inp.snapshot.catheter.inserted_mm,
                )
            };
            let out = env.step(&act).unwrap();
            let s = env.snapshot().unwrap();
            let ps = env.simulator();
            let st = ps.last_stats().copied().unwrap_or_default();
            let sim = ps.sim().unwrap();
            let push_n = sim.base_force_n().dot(sim.base_frame()[0]);
            let dw = s.guidewire.inserted_mm - before_w;
            let dc = s.catheter.inserted_mm - before_c;
            let cmd_w = act[GUIDEWIRE_TRANSLATION] * p.max_translation_mm_s * p.dt_s();
            if cmd_w > 0.5 {
                pushes += 1;
                if dw < 0.5 * cmd_w {
                    held += 1;
                }
            }
            if st.converged_substeps < st.substeps {
                unconv += 1;
            }
            if !summary {
                let loc = cd.centerlines.nearest(s.guidewire.tip_mm());
                let cl = cd.centerlines.nearest(s.catheter.tip_mm());
                let f = sim.contact_force_n();
                let fsum: f64 = f.iter().map(|v| v.length()).sum();
                let (kmax, fmax) = f
                    .iter()
                    .enumerate()
                    .map(|(i, v)| (i, v.length()))
                    .fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
                let s_max = sim.node_arc_mm().get(kmax).copied().unwrap_or(0.0);
                let course = env.course().unwrap();
                println!(
                    "t{:3} {:13} w{:6.1}({:+.2}/{:+.2}) c{:6.1}({:+.2}) path{:6.1} wtip {} {:.0}{} ctip {} {:.0} push{:6.1}mN res{:7.2}mN conv{}/{} rej{} pen{:.3} nc{:3} Fsum{:6.1}mN Fmax{:5.1}mN@{:.0}mm tipF{:5.1} rot{:+.2} crot{:+.2}",
                    env.steps(),
                    phase,
                    s.guidewire.inserted_mm, dw, cmd_w, s.catheter.inserted_mm, dc,
                    course.path_length_mm(&loc),
                    cd.case.tree.branches[loc.branch].name, loc.arc_mm,
                    if in_siphon(&cd.case.tree, &loc) { "S" } else { "" },
                    cd.case.tree.branches[cl.branch].name, cl.arc_mm,
                    push_n * 1e3, st.residual_n * 1e3, st.converged_substeps, st.substeps,
                    st.rejected_substeps, st.penetration_mm, st.contacts,
                    fsum * 1e3, fmax * 1e3, s_max, s.tip_force_n * 1e3, act[GUIDEWIRE_ROTATION], act[CATHETER_ROTATION],
                );
            }
            if out.done() && !summary {
                // where the rod stores its length: per 10 mm of rod arc, route arc reached and
                // wall clearance
                let sim = env.simulator().sim().unwrap();
                let course = env.course().unwrap();
                let route = course.route_mm();
                let (x, sa) = (sim.nodes_mm(), sim.node_arc_mm());
                let mut next = 0.0;
                for (k, p) in x.iter().enumerate() {
                    if sa[k] + 1e-9 >= next {
                        let ra = env::project_on_route(route, *p).0;
                        let w = cd.centerlines.wall(*p).signed_distance_mm;
                        println!(
                            "  rod s {:6.1} route arc {:6.1} slack {:+5.1} wall {:+.2} F {:.1} mN",
                            sa[k],
                            ra,
                            sa[k] - ra,
                            w,
                            sim.contact_force_n()[k].length() * 1e3
                        );
                        next += 10.0;
                    }
                }
            }
            if out.done() {
                let m = env.episode_metrics().unwrap();
                println!(
                    "done {ctrl} {case} k{k} success={} steps {} failure {:?} held {held}/{pushes} unconverged {unconv}",
                    out.terminated, m.steps, m.failure
                );
                break;
            }
        }
    }
}

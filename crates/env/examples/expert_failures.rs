//! Runs the scripted expert on fixed episode specs (N per case, sides alternating, initial wire
//! rotations spread) with the real physics and lists where each failed episode ended.
//! Usage: `cargo run --release -p endonav-env --example expert_failures -- [N] [case,case]`.
use anatomy::Side;
use env::*;
use rayon::prelude::*;
use std::sync::Arc;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let n: usize = a.get(1).and_then(|s| s.parse().ok()).unwrap_or(4);
    let names: Vec<String> = match a.get(2) {
        Some(l) => l.split(',').map(|s| s.to_string()).collect(),
        None => anatomy::BUILTIN_NAMES
            .iter()
            .map(|s| s.to_string())
            .collect(),
    };
    let p = EnvParams {
        cases: names.clone(),
        ..EnvParams::default()
    };
    let cases = Arc::new(CaseSet::load(&p.cases).unwrap());
    let jobs: Vec<(usize, usize)> = (0..names.len())
        .flat_map(|c| (0..n).map(move |k| (c, k)))
        .collect();
    let res: Vec<_> = jobs
        .par_iter()
        .map(|&(c, k)| {
            let side = if k % 2 == 0 { Side::Right } else { Side::Left };
            let spec = EpisodeSpec {
                case_index: c,
                side,
                target_index: (k * 3) % 10,
                catheter_rotation_rad: 0.0,
                guidewire_rotation_rad: k as f64 * 1.7,
                height_scale: 1.0,
                width_scale: 1.0,
            };
            let sim = PhysicsSim::new(physics::SimParams::default(), &p).unwrap();
            let mut e = Env::new(p.clone(), cases.clone(), sim).unwrap();
            let log = run_episode(&mut e, &mut Expert::default(), Some(spec), k as u64).unwrap();
            let cd = cases.get(c).unwrap();
            let last = log.steps.last().unwrap();
            let loc = cd.centerlines.nearest(last.guidewire_mm[0]);
            let cl = cd.centerlines.nearest(last.catheter_mm[0]);
            (
                c,
                k,
                log.metrics.success,
                log.metrics.steps,
                format!(
                    "{} {:.0}",
                    cd.case.tree.branches[loc.branch].name, loc.arc_mm
                ),
                format!("{} {:.0}", cd.case.tree.branches[cl.branch].name, cl.arc_mm),
                log.metrics.final_path_length_mm,
            )
        })
        .collect();
    let ok = res.iter().filter(|r| r.2).count();
    println!("success {ok}/{}", res.len());
    for r in &res {
        if !r.2 {
            println!(
                "{} k{} steps {} wire at {} cath at {} path left {:.1}",
                names[r.0], r.1, r.3, r.4, r.5, r.6
            );
        }
    }
}

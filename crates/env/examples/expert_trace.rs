//! Scratch: trace the expert per step on scheduled eval episodes.
//! Usage: expert_trace CASE SEED K[,K..]
use env::*;
use std::sync::Arc;
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let case = a[1].clone();
    let seed: u64 = a[2].parse().unwrap();
    let ks: Vec<usize> = a[3].split(',').map(|s| s.parse().unwrap()).collect();
    let p = EnvParams {
        cases: vec![case.clone()],
        ..EnvParams::default()
    };
    let cases = Arc::new(CaseSet::load(&p.cases).unwrap());
    for k in ks {
        let ep = evaluation::scheduled_episode(&p, &cases, seed, 0, k).unwrap();
        let mut env = evaluation::make_env(&p, &cases).unwrap();
        env.reset_to(ep.spec).unwrap();
        let mut ex = Expert::default();
        ex.reset(derive_seed(ep.seed, CONTROLLER_SEED_STREAM));
        println!("== {case} k{k} {:?}", ep.spec);
        let cd = cases.get(0).unwrap();
        loop {
            let (act, line) = {
                let inp = env.controller_input().unwrap();
                let ph = ex.phase();
                let act = ex.act(&inp);
                let s = inp.snapshot;
                let loc = cd.centerlines.nearest(s.guidewire.tip_mm());
                let cl = cd.centerlines.nearest(s.catheter.tip_mm());
                (act, format!("t{:3} {:14} w{:6.1} c{:6.1} path{:6.1} wtip {} {:.0} ctip {} {:.0} wrong{} act [{:.2} {:.2} {:.2} {:.2}] F{:.1}",
                    inp.step, ph, s.guidewire.inserted_mm, s.catheter.inserted_mm,
                    inp.course.path_length_mm(&loc),
                    cd.case.tree.branches[loc.branch].name, loc.arc_mm,
                    cd.case.tree.branches[cl.branch].name, cl.arc_mm,
                    inp.course.in_wrong_branch(&loc, 2.0) as u8,
                    act[0], act[1], act[2], act[3], s.tip_force_n*1e3))
            };
            println!("{line}");
            let out = env.step(&act).unwrap();
            if out.done() {
                println!("done success={} {:?}", out.terminated, out.info.truncation);
                break;
            }
        }
    }
}

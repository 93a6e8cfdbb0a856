//! Tuning aid for the scripted expert: success per case for `ExpertParams` overrides, on the
//! same seeded episodes for every setting (random side, target and rotations per seed).
//! Usage: `cargo run --release -p endonav-env --example expert_sweep -- N case,case [key=value ...]`
//! with keys lead, tipout, past, look, turn, push, slow, aim, pss, oss, ss, prog, back, tries,
//! rturn, wm, pwm, gap (see `ExpertParams`).
use env::*;
use rayon::prelude::*;
use std::sync::Arc;
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let n: usize = a[1].parse().unwrap();
    let names: Vec<String> = a[2].split(',').map(|s| s.to_string()).collect();
    let mut ep = ExpertParams::default();
    for kv in &a[3..] {
        let (k, v) = kv.split_once('=').unwrap();
        let f: f64 = v.parse().unwrap();
        match k {
            "lead" => ep.lead_mm = f,
            "tipout" => ep.tip_out_mm = f,
            "past" => ep.lead_past_mm = f,
            "look" => ep.lookahead_mm = f,
            "turn" => ep.turn_threshold = f,
            "push" => ep.steer_push = f,
            "slow" => ep.slow_push = f,
            "aim" => ep.aim_tolerance_rad = f,
            "pss" => ep.pair_stall_steps = f as usize,
            "oss" => ep.ostium_stall_steps = f as usize,
            "ss" => ep.stall_steps = f as usize,
            "prog" => ep.stall_progress_mm = f,
            "back" => ep.backoff_mm = f,
            "tries" => ep.wire_tries = f as usize,
            "rturn" => ep.retry_turn_rad = f,
            "wm" => ep.wrong_branch_margin_mm = f,
            "pwm" => ep.pair_wrong_margin_mm = f,
            "gap" => ep.pair_gap_mm = f,
            _ => panic!("unknown key {k}"),
        }
    }
    let jobs: Vec<(usize, usize)> = (0..names.len())
        .flat_map(|c| (0..n).map(move |k| (c, k)))
        .collect();
    let res: Vec<(usize, bool, usize)> = jobs
        .par_iter()
        .map(|&(c, k)| {
            let p = EnvParams {
                cases: vec![names[c].clone()],
                ..EnvParams::default()
            };
            let cases = Arc::new(CaseSet::load(&p.cases).unwrap());
            let sim = PhysicsSim::new(physics::SimParams::default(), &p).unwrap();
            let mut e = Env::new(p.clone(), cases.clone(), sim).unwrap();
            let seed = derive_seed(1234, (c * 1000 + k) as u64);
            let log = run_episode(&mut e, &mut Expert::new(ep), None, seed).unwrap();
            (c, log.metrics.success, log.metrics.steps)
        })
        .collect();
    let mut line = String::new();
    let mut tot = 0;
    for (c, name) in names.iter().enumerate() {
        let r: Vec<_> = res.iter().filter(|r| r.0 == c).collect();
        let ok = r.iter().filter(|r| r.1).count();
        tot += ok;
        let st: f64 = r.iter().filter(|r| r.1).map(|r| r.2 as f64).sum::<f64>() / ok.max(1) as f64;
        line += &format!("{} {}/{} ({:.0} st)  ", name, ok, r.len(), st);
    }
    println!("{:?} total {tot}/{} | {line}", &a[3..], res.len());
}

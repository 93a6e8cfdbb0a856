//! Tuning aid for the scripted expert: success per case for `ExpertParams` overrides, on
//! `eval`'s scheduled episodes (seed 0, episodes 0..N of each case: the same episodes as
//! `endonav eval --seed 0 --episodes N`), with the failure classes (wrong branch / siphon
//! stall / time-out / other).
//! Usage: `cargo build --workspace --release --example expert_sweep`, then
//! `target/release/examples/expert_sweep N case,case [key=value ...]` with keys lead, tipout,
//! past, look, turn, push, slow, aim, pss, oss, ss, prog, back, tries, rturn, wm, pwm, gap,
//! paim, ptries, dead, smooth, bend, siphon, ahead, seed (see `ExpertParams`).
use env::*;
use rayon::prelude::*;
use std::sync::Arc;
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let n: usize = a[1].parse().unwrap();
    let names: Vec<String> = a[2].split(',').map(|s| s.to_string()).collect();
    let mut ep = ExpertParams::default();
    let mut seed0 = 0u64;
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
            "paim" => ep.pair_aim = f != 0.0,
            "ptries" => ep.pair_tries = f as usize,
            "dead" => ep.aim_deadband_rad = f,
            "smooth" => ep.aim_smoothing = f,
            "bend" => ep.min_bend = f,
            "seed" => seed0 = f as u64,
            "siphon" => ep.push_through_siphon = f != 0.0,
            "ahead" => ep.ostium_ahead_mm = f,
            _ => panic!("unknown key {k}"),
        }
    }
    let jobs: Vec<(usize, usize)> = (0..names.len())
        .flat_map(|c| (0..n).map(move |k| (c, k)))
        .collect();
    let res: Vec<(usize, bool, usize, Option<FailureClass>)> = jobs
        .par_iter()
        .map(|&(c, k)| {
            let p = EnvParams {
                cases: vec![names[c].clone()],
                ..EnvParams::default()
            };
            let cases = Arc::new(CaseSet::load(&p.cases).unwrap());
            let sch = evaluation::scheduled_episode(&p, &cases, seed0, 0, k).unwrap();
            let mut e = evaluation::make_env(&p, &cases).unwrap();
            e.reset_to(sch.spec).unwrap();
            let mut ex = Expert::new(ep);
            ex.reset(derive_seed(sch.seed, CONTROLLER_SEED_STREAM));
            loop {
                let act = ex.act(&e.controller_input().unwrap());
                if e.step(&act).unwrap().done() {
                    break;
                }
            }
            let m = e.episode_metrics().unwrap();
            (c, m.success, m.steps, m.failure)
        })
        .collect();
    let mut line = String::new();
    let mut tot = 0;
    for (c, name) in names.iter().enumerate() {
        let r: Vec<_> = res.iter().filter(|r| r.0 == c).collect();
        let ok = r.iter().filter(|r| r.1).count();
        tot += ok;
        let st: f64 = r.iter().filter(|r| r.1).map(|r| r.2 as f64).sum::<f64>() / ok.max(1) as f64;
        let count = |f: FailureClass| r.iter().filter(|r| r.3 == Some(f)).count();
        let (w, s, t) = (
            count(FailureClass::WrongBranch),
            count(FailureClass::SiphonStall),
            count(FailureClass::TimeOut),
        );
        line += &format!(
            "{} {}/{} ({:.0} st; {w}/{s}/{t}/{})  ",
            name,
            ok,
            r.len(),
            st,
            r.len() - ok - w - s - t
        );
    }
    println!("{:?} total {tot}/{} | {line}", &a[3..], res.len());
}

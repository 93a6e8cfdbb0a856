//! Scratch: the eval schedule for the expert only, per case success and failing k's.
//! Usage: expert_eval CASES EPISODES SEED
use env::*;
use std::sync::Arc;
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let names: Vec<String> = a[1].split(',').map(|s| s.to_string()).collect();
    let n: usize = a[2].parse().unwrap();
    let seed: u64 = a[3].parse().unwrap();
    let p = EnvParams {
        cases: names.clone(),
        ..EnvParams::default()
    };
    let cases = Arc::new(CaseSet::load(&p.cases).unwrap());
    let mut ep = ExpertParams::default();
    for kv in &a[4..] {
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
            "mm" => ep.min_move = f,
            "ms" => ep.move_steps = f as usize,
            "sm" => ep.support_margin_mm = f,
            "sst" => ep.support_steps = f as usize,
            "ab" => ep.avoid_behind_mm = f,
            "aw" => ep.avoid_weight = f,
            _ => panic!("unknown key {k}"),
        }
    }
    let runs = evaluation::run_schedule(
        &|| Ok(Box::new(Expert::new(ep)) as Box<dyn Controller>),
        &p,
        &cases,
        n,
        seed,
        false,
    )
    .unwrap();
    let mut tot = 0;
    for c in 0..cases.len() {
        let r: Vec<_> = runs.iter().filter(|r| r.episode.case_index == c).collect();
        let ok = r.iter().filter(|r| r.metrics.success).count();
        tot += ok;
        let fails: Vec<String> = r
            .iter()
            .filter(|r| !r.metrics.success)
            .map(|r| format!("{}:{:?}", r.episode.k, r.metrics.failure))
            .collect();
        println!(
            "{:10} {:5.1}% fail k: {}",
            cases.keys()[c],
            100.0 * ok as f64 / r.len() as f64,
            fails.join(",")
        );
    }
    println!("overall {:.1}%", 100.0 * tot as f64 / runs.len() as f64);
}

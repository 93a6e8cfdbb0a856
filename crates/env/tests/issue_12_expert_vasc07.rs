//! Issue 12, item 6: the scripted expert on vasc07, where it timed out in half its
//! episodes (50 % on 40 evaluation episodes, below push-only's 55 %): the wire reached the
//! M1 and was pulled back as "stalled", steering pushes were slow, and positioning moves
//! waited tens of steps for the last 0.1 mm. These are evaluation episodes (the schedule of
//! `endonav eval --seed 0`) that all four timed out before the fix.

use std::sync::Arc;

use env::evaluation::{make_controller, make_env, scheduled_episode};
use env::{run_episode, CaseSet, EnvParams};

fn successes(controller: &str, ks: &[usize]) -> usize {
    let params = EnvParams {
        cases: vec!["vasc07".into()],
        ..EnvParams::default()
    };
    let cases = Arc::new(CaseSet::load(&params.cases).unwrap());
    let mut env = make_env(&params, &cases).unwrap();
    ks.iter()
        .filter(|&&k| {
            let ep = scheduled_episode(&params, &cases, 0, 0, k).unwrap();
            let mut c = make_controller(controller).unwrap();
            let log = run_episode(&mut env, c.as_mut(), Some(ep.spec), ep.seed).unwrap();
            log.metrics.success
        })
        .count()
}

#[test]
fn expert_reaches_targets_it_used_to_time_out_on() {
    let ok = successes("expert", &[3, 4, 9, 11]);
    assert!(ok >= 3, "expert reached {ok}/4 of the former time-outs");
}

#[test]
fn expert_is_not_worse_than_push_only_on_vasc07() {
    let ks: Vec<usize> = (0..8).collect();
    let expert = successes("expert", &ks);
    let push = successes("push", &ks);
    assert!(expert >= push, "expert {expert}/8, push-only {push}/8");
}

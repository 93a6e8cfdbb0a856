use std::sync::Arc;
use anatomy::Side;
use env::*;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let case = a.get(1).cloned().unwrap_or("vasc06".into());
    let side = if a.get(2).map(|s| s.as_str()) == Some("L") { Side::Left } else { Side::Right };
    let target: usize = a.get(3).and_then(|s| s.parse().ok()).unwrap_or(0);
    let ctrl = a.get(4).cloned().unwrap_or("expert".into());
    let p = EnvParams { cases: vec![case.clone()], ..EnvParams::default() };
    let cases = Arc::new(CaseSet::load(&p.cases).unwrap());
    let sim = PhysicsSim::new(physics::SimParams::default(), &p).unwrap();
    let mut e = Env::new(p.clone(), cases, sim).unwrap();
    let rot: f64 = a.get(5).and_then(|s| s.parse().ok()).unwrap_or(1.0);
    if rot < 0.0 {
        for k in 0..12 {
            let r = k as f64 * 0.5236;
            let spec = EpisodeSpec { case_index: 0, side, target_index: target, catheter_rotation_rad: 0.3, guidewire_rotation_rad: r, height_scale: 1.0, width_scale: 1.0 };
            let mut c: Box<dyn Controller> = match ctrl.as_str() { "push" => Box::new(PushOnly::default()), _ => Box::new(Expert::default()) };
            let log = run_episode(&mut e, c.as_mut(), Some(spec), 0).unwrap();
            println!("rot {r:.2}: success {} steps {} final path {:.1} trunc {:?}", log.metrics.success, log.metrics.steps, log.metrics.final_path_length_mm, log.metrics.truncation);
        }
        return;
    }
    let crot: f64 = a.get(6).and_then(|s| s.parse().ok()).unwrap_or(0.3);
    let spec = EpisodeSpec { case_index: 0, side, target_index: target, catheter_rotation_rad: crot, guidewire_rotation_rad: rot, height_scale: 1.0, width_scale: 1.0 };
    e.reset_to(spec).unwrap();
    let mut c: Box<dyn Controller> = match ctrl.as_str() { "push" => Box::new(PushOnly::default()), _ => Box::new(Expert::default()) };
    c.reset(0);
    loop {
        let act = {
            let cd = e.case_data().unwrap();
            let inp = ControllerInput { obs: e.last_observation().unwrap(), snapshot: e.snapshot().unwrap(), course: e.course().unwrap(), centerlines: &cd.centerlines, params: e.params(), step: e.steps() };
            c.act(&inp)
        };
        let o = e.step(&act).unwrap();
        let s = e.snapshot().unwrap();
        let cd = e.case_data().unwrap();
        let loc = cd.centerlines.nearest(s.guidewire_tip_mm());
        let cl = cd.centerlines.nearest(s.catheter.tip_mm());
        println!("t{:3} a [{:+.2} {:+.2} {:+.2} {:+.2}] wire {:6.1} cath {:6.1} rot {:+6.2} path {:6.1} br {} {:5.1} d {:.2} | cath br {} {:5.1} | F {:.4} wrong {}",
            o.info.step, act[0], act[1], act[2], act[3], s.guidewire.inserted_mm, s.catheter.inserted_mm, s.guidewire.rotation_rad, o.info.path_length_mm,
            cd.case.tree.branches[loc.branch].name, loc.arc_mm, loc.distance_mm, cd.case.tree.branches[cl.branch].name, cl.arc_mm, o.info.tip_force_n, o.info.wrong_branch);
        if o.done() { println!("{:?} {:?}", o.info.truncation, o.info.success); break; }
    }
}

//! Target rule on the built-in cases: how many of the paper's placement (ten points on the
//! M1 from a quarter of its length) and of the current placement touch another lumen, and
//! where the current targets lie.
//!
//! `cargo build --workspace --release --example target_rule && target/release/examples/target_rule`

use anatomy::{
    builtin_case, check_targets, Artery, Case, Side, Target, TargetRule, TargetSet, BUILTIN_NAMES,
    TARGETS_PER_SIDE,
};

/// The placement before the rule: ten points on the M1 from a quarter of its length.
fn quarter_targets(case: &Case) -> Vec<Target> {
    let mut out = Vec::new();
    for side in Side::BOTH {
        let Some(b) = case.tree.find_one(Artery::M1, side) else {
            continue;
        };
        let br = &case.tree.branches[b];
        let len = br.length_mm();
        for i in 0..TARGETS_PER_SIDE {
            let arc_mm = len * (0.25 + 0.75 * i as f64 / (TARGETS_PER_SIDE - 1) as f64);
            out.push(Target {
                side,
                set: TargetSet::Mca,
                point_mm: br.sample(arc_mm).0,
                branch: b,
                arc_mm,
            });
        }
    }
    out
}

fn main() {
    if let Some(a) = std::env::args().nth(1) {
        let side = if std::env::args().nth(2).as_deref() == Some("L") {
            Side::Left
        } else {
            Side::Right
        };
        let set: TargetSet = std::env::args().nth(3).unwrap().parse().unwrap();
        debug(&a, side, set);
        return;
    }
    let (mut old1, mut old7, mut new1, mut new7, mut n_old) = (0, 0, 0, 0, 0);
    for name in BUILTIN_NAMES {
        let case = builtin_case(name).unwrap();
        let mut old = case.clone();
        old.targets = quarter_targets(&case);
        n_old += old.targets.len();
        let o1 = check_targets(&old, &TargetRule::unaugmented());
        let o7 = check_targets(&old, &TargetRule::default());
        let n1 = check_targets(&case, &TargetRule::unaugmented());
        let n7 = check_targets(&case, &TargetRule::default());
        old1 += o1.len();
        old7 += o7.len();
        new1 += n1.len();
        new7 += n7.len();
        let mut hit: Vec<String> = o1
            .iter()
            .map(|v| case.tree.branches[v.branch].name.clone())
            .collect();
        hit.sort();
        hit.dedup();
        print!(
            "{name}: before {} (x0.7: {}) [{}]; after {}/{}",
            o1.len(),
            o7.len(),
            hit.join(","),
            n1.len(),
            n7.len()
        );
        for side in Side::BOTH {
            for set in TargetSet::ALL {
                let t = case.targets_in(side, set);
                if t.is_empty() {
                    print!(" | {}{} none", side.letter(), set);
                    continue;
                }
                let names: Vec<&str> = {
                    let mut v: Vec<&str> = t
                        .iter()
                        .map(|x| case.tree.branches[x.branch].name.as_str())
                        .collect();
                    v.dedup();
                    v
                };
                print!(
                    " | {}{} {} [{:.1}..{:.1}] {}",
                    side.letter(),
                    set,
                    t.len(),
                    t[0].arc_mm,
                    t[t.len() - 1].arc_mm,
                    names.join(">")
                );
            }
        }
        println!();
    }
    println!("before: {old1}/{n_old} violate (unaugmented), {old7} at the 0.7 corner; after: {new1} / {new7}");
}

/// `target_rule CASE R|L SET`: the nearest other lumen along the set's first branch, per mm.
fn debug(name: &str, side: Side, set: TargetSet) {
    let case = builtin_case(name).unwrap();
    let own = set.own_branches(&case.tree, side);
    let b = case
        .targets_in(side, set)
        .first()
        .map(|t| t.branch)
        .unwrap();
    let br = &case.tree.branches[b];
    let mut arc = 0.0;
    while arc < br.length_mm() {
        let mut c = case.clone();
        c.targets = vec![Target {
            side,
            set,
            point_mm: br.sample(arc).0,
            branch: b,
            arc_mm: arc,
        }];
        let v1 = check_targets(
            &c,
            &TargetRule {
                radius_mm: 100.0,
                min_scale: 1.0,
            },
        );
        let v7 = check_targets(
            &c,
            &TargetRule {
                radius_mm: 100.0,
                min_scale: 0.7,
            },
        );
        println!(
            "{arc:5.1} {:?} {} {:.2} {:.2}",
            own,
            case.tree.branches[v1[0].branch].name,
            v1[0].wall_distance_mm,
            v7[0].wall_distance_mm
        );
        arc += 1.0;
    }
}

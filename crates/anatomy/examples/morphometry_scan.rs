//! Morphometry of the built-ins and of generated cases, summarised as distributions (mean ±
//! SD [min, max]): the take-off angles, siphon bends, terminus radius ratio and M1 length
//! that `anatomy::morphometry` measures, to compare with the literature in docs/anatomy.md.
//!
//! `cargo run -p endonav-anatomy --release --example morphometry_scan [-- -v]`; `SEEDS=N`
//! sets how many generator seeds (default 60) are summarised; `-v` prints every side.

use anatomy::*;

/// Reads one measure of a side.
type Measure = fn(&SideMorphometry) -> Option<f64>;
fn summary(label: &str, ms: &[SideMorphometry]) {
    let f: [(&str, Measure); 10] = [
        ("mca3", |s| s.mca_takeoff_3mm_deg),
        ("mca5", |s| s.mca_takeoff_5mm_deg),
        ("mca10", |s| s.ica_mca_angle_deg),
        ("aca3", |s| s.aca_takeoff_3mm_deg),
        ("aca5", |s| s.aca_takeoff_5mm_deg),
        ("bif", |s| s.mca_aca_angle_deg),
        ("turn10", |s| s.max_turn_10mm_deg),
        ("c4", |s| s.c4_bend_deg),
        ("c5", |s| s.c5_bend_deg),
        ("ratio", |s| s.terminus_radius_ratio),
    ];
    println!("== {label}");
    for (n, g) in f {
        if let Some(d) = Distribution::of(ms.iter().filter_map(g)) {
            println!(
                "{n:7} {:7.2} ± {:6.2} [{:7.2}, {:7.2}] n {}",
                d.mean, d.sd, d.min, d.max, d.n
            );
        }
    }
    let m1 = Distribution::of(ms.iter().filter_map(|s| s.m1_length_mm)).unwrap();
    println!(
        "m1      {:7.2} ± {:6.2} [{:7.2}, {:7.2}]",
        m1.mean, m1.sd, m1.min, m1.max
    );
    let loops = ms
        .iter()
        .filter(|s| s.max_turn_10mm_deg.unwrap_or(0.0) >= 100.0)
        .count();
    println!("loops>=100: {loops} of {}", ms.len());
    if let Some(t) = Distribution::of(ms.iter().filter_map(|s| s.ica_tortuosity)) {
        println!(
            "tort    {:7.3} ± {:6.3} [{:7.3}, {:7.3}]",
            t.mean, t.sd, t.min, t.max
        );
    }
}
fn main() {
    let verbose = std::env::args().any(|a| a == "-v");
    let mut ms = Vec::new();
    for n in BUILTIN_NAMES {
        let c = match builtin_case(n) {
            Ok(c) => c,
            Err(e) => {
                println!("{n}: {e}");
                continue;
            }
        };
        for s in Side::BOTH {
            let b = &c.tree.branches[c.ica(s).unwrap()];
            let arcs = b.arc_lengths_mm();
            let cav = b
                .segments
                .iter()
                .find(|m| m.segment == IcaSegment::Cavernous)
                .unwrap()
                .start_point;
            if verbose {
                println!(
                    "{n} {s:?} cav->term {:.1} mm, ica {:.1}",
                    arcs.last().unwrap() - arcs[cav],
                    arcs.last().unwrap()
                );
            }
        }
        let m = morphometry(&c);
        for s in Side::BOTH {
            let sm = m.side(s);
            if verbose {
                println!("{n} {:?} tort {:.3} mca3 {:5.1} mca5 {:5.1} aca3 {:5.1} turn {:5.1} c4 {:5.1} c5 {:5.1} ratio {:.2} m1 {:.1}", s,
                sm.ica_tortuosity.unwrap(), sm.mca_takeoff_3mm_deg.unwrap(), sm.mca_takeoff_5mm_deg.unwrap(), sm.aca_takeoff_3mm_deg.unwrap(),
                sm.max_turn_10mm_deg.unwrap(), sm.c4_bend_deg.unwrap_or(f64::NAN), sm.c5_bend_deg.unwrap_or(f64::NAN), sm.terminus_radius_ratio.unwrap(), sm.m1_length_mm.unwrap());
            }
            ms.push(sm);
        }
    }
    summary("builtins", &ms);
    let n: u64 = std::env::var("SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(60);
    let mut gs = Vec::new();
    let mut fails = 0;
    let mut min_gap = f64::INFINITY;
    // `SIPHON=drawn` scans the drawn siphon model.
    let params = GeneratorParams {
        siphon_model: if std::env::var("SIPHON").is_ok_and(|v| v == "drawn") {
            SiphonModel::Drawn
        } else {
            SiphonModel::Landmarks
        },
        ..GeneratorParams::default()
    };
    for seed in 0..n {
        match generate(&params, seed) {
            Ok(c) => {
                let m = morphometry(&c);
                for s in Side::BOTH {
                    gs.push(m.side(s));
                    let gap = self_clearance(&c.tree.branches[c.ica(s).unwrap()]).unwrap();
                    if gap.gap_mm < min_gap {
                        min_gap = gap.gap_mm;
                    }
                }
            }
            Err(e) => {
                fails += 1;
                println!("seed {seed}: {e}");
            }
        }
    }
    summary(&format!("generated {n} (fails {fails})"), &gs);
    println!("generated: smallest ICA self-clearance {min_gap:.2} mm");
    let mut hs = Vec::new();
    for n in HARD_NAMES {
        let c = match builtin_case(n) {
            Ok(c) => c,
            Err(e) => {
                println!("{n}: {e}");
                continue;
            }
        };
        let m = morphometry(&c);
        for s in Side::BOTH {
            let sm = m.side(s);
            if verbose {
                println!(
                    "{n} {s:?} tort {:.3} turn {:5.1} c4 {:5.1} c5 {:5.1} m1 {:.1}",
                    sm.ica_tortuosity.unwrap(),
                    sm.max_turn_10mm_deg.unwrap(),
                    sm.c4_bend_deg.unwrap_or(f64::NAN),
                    sm.c5_bend_deg.unwrap_or(f64::NAN),
                    sm.m1_length_mm.unwrap()
                );
            }
            hs.push(sm);
        }
    }
    summary("hard", &hs);
}

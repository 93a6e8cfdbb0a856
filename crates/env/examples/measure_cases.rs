//! Prints, per built-in case and side, the initial path length, the route's branches and
//! the target's image offset from the insertion point (used to choose `position_scale_mm`).
use anatomy::{builtin_case, scale, Side, BUILTIN_NAMES};
use env::{Centerlines, Course, ProjectionParams};

fn main() {
    let proj = ProjectionParams::anterior_posterior();
    let mut worst: f64 = 0.0;
    for name in BUILTIN_NAMES {
        let base = builtin_case(name).unwrap();
        for (h, w) in [(1.0, 1.0), (1.3, 1.3), (0.7, 0.7), (1.3, 0.7), (0.7, 1.3)] {
            let case = scale(&base, h, w).unwrap();
            let cl = Centerlines::new(&case).unwrap();
            for side in Side::BOTH {
                let ins = case.insertion(side).unwrap();
                let o = proj.project(ins.point_mm);
                let mut line = format!("{name} {h}/{w} {}:", side.letter());
                for t in case.targets_on(side) {
                    let c = Course::new(&cl, ins, t);
                    let q = proj.project(t.point_mm);
                    let d = [(q[0] - o[0]).abs(), (q[1] - o[1]).abs()];
                    worst = worst.max(d[0]).max(d[1]);
                    let l = c.path_length_mm(&cl.nearest(ins.point_mm));
                    line += &format!(" {:.0}({:.0},{:.0})", l, q[0] - o[0], q[1] - o[1]);
                }
                if h == 1.0 && w == 1.0 {
                    let c = Course::new(&cl, ins, case.targets_on(side)[9]);
                    let names: Vec<_> = c
                        .route_branches()
                        .iter()
                        .map(|&b| case.tree.branches[b].name.clone())
                        .collect();
                    line += &format!(" route {names:?}");
                }
                println!("{line}");
            }
        }
    }
    println!(
        "largest |offset| of a target from the insertion point in the AP image: {worst:.1} mm"
    );
}

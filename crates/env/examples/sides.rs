use anatomy::Side;
use env::*;
fn main() {
    let name = std::env::args().nth(1).unwrap_or("vasc01".into());
    let case = anatomy::builtin_case(&name).unwrap();
    let cl = Centerlines::new(&case).unwrap();
    for side in Side::BOTH {
        let ins = case.insertion(side).unwrap();
        let c = Course::new(&cl, ins, case.targets_on(side)[0]);
        let total: f64 = c.route_mm().windows(2).map(|w| w[0].distance(w[1])).sum();
        print!("{side:?}: route {total:.0} mm, ICA len {:.0}, insertion arc {:.0};", case.tree.branches[ins.branch].length_mm(), ins.arc_mm);
        for sb in c.side_branches() { let b = &case.tree.branches[sb.branch]; print!(" {} @{:.0} (r {:.2})", b.name, sb.route_arc_mm, b.radii_mm[0]); }
        println!();
        // ICA radius near the end
        let ica = &case.tree.branches[ins.branch];
        let n = ica.radii_mm.len();
        println!("   ICA radius last points: {:?}", &ica.radii_mm[n.saturating_sub(40)..].iter().step_by(5).map(|r| (r*100.0).round()/100.0).collect::<Vec<_>>());
    }
}

//! The example in docs/case-format.md loads, validates and means what the text says.

use anatomy::{Artery, BranchEnd, Case, Side};

fn doc_example() -> String {
    let doc = include_str!("../../../docs/case-format.md");
    let start = doc.find("```json\n").expect("the doc has a json block") + 8;
    let len = doc[start..].find("```").expect("the json block ends");
    doc[start..start + len].to_string()
}

#[test]
fn case_format_example_loads_and_is_consistent() {
    let case = Case::from_json(&doc_example(), "docs/case-format.md".as_ref()).unwrap();
    assert_eq!(case.name, "toy");
    let t = &case.tree;
    assert_eq!(t.branches[0].label.artery, Artery::Ica);
    assert_eq!(t.branches[1].label.side, Some(Side::Right));
    assert_eq!(t.joints[0].end, BranchEnd::Start);
    // The joint's end points coincide, as the text says.
    assert_eq!(t.branches[1].points_mm[0], t.branches[0].points_mm[2]);
    // Insertion and target lie at their arc lengths (to the 6 decimals written).
    let ins = case.insertion(Side::Right).unwrap();
    assert!(
        t.branches[ins.branch]
            .sample(ins.arc_mm)
            .0
            .distance(ins.point_mm)
            < 1e-5
    );
    let tg = case.targets_on(Side::Right)[0];
    assert!(
        t.branches[tg.branch]
            .sample(tg.arc_mm)
            .0
            .distance(tg.point_mm)
            < 1e-5
    );
    // And it survives a save/load round trip unchanged.
    assert_eq!(
        Case::from_json(&case.to_json(), "again".as_ref()).unwrap(),
        case
    );
}

#[test]
fn unknown_fields_and_bad_values_name_the_problem() {
    let text = doc_example().replace("\"targets\"", "\"targetz\"");
    let err = Case::from_json(&text, "bad.json".as_ref())
        .unwrap_err()
        .to_string();
    assert!(err.contains("bad.json") && err.contains("targetz"), "{err}");
    let text = doc_example().replace("[2.5, 2.2, 1.6]", "[2.5, -2.2, 1.6]");
    let err = Case::from_json(&text, "neg.json".as_ref())
        .unwrap_err()
        .to_string();
    assert!(err.contains("neg.json") && err.contains("radius"), "{err}");
}

//! C-arm projection conventions: known points land where the module doc says.

use anatomy::render::Projection;
use glam::DVec3;

fn close(a: [f64; 2], b: [f64; 2]) -> bool {
    (a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9
}

const POINTS: [DVec3; 5] = [
    DVec3::new(10.0, 0.0, 0.0),
    DVec3::new(0.0, 7.0, 0.0),
    DVec3::new(0.0, 0.0, -4.0),
    DVec3::new(-3.0, 5.0, 11.0),
    DVec3::new(12.5, -8.0, 40.0),
];

#[test]
fn ap_keeps_x_and_z_with_patient_right_on_the_viewers_left() {
    let ap = Projection::anterior_posterior();
    for p in POINTS {
        assert!(close(ap.project(p), [p.x, p.z]), "{p}");
    }
    // Patient right (−x) is on the left of the image (smaller x').
    let right = ap.project(DVec3::new(-30.0, 0.0, 0.0));
    let left = ap.project(DVec3::new(30.0, 0.0, 0.0));
    assert!(right[0] < left[0]);
    assert_eq!(ap.edge_letters(), ["R", "L", "S", "I"]);
    // The viewer looks from anterior to posterior.
    assert!((ap.view_dir() - DVec3::Y).length() < 1e-12);
}

#[test]
fn lateral_keeps_y_and_z_with_the_face_on_the_left() {
    let lat = Projection::lateral();
    for p in POINTS {
        assert!(close(lat.project(p), [p.y, p.z]), "{p}");
    }
    assert_eq!(lat.edge_letters(), ["A", "P", "S", "I"]);
    // Seen from the patient's left: looking along −x.
    assert!((lat.view_dir() + DVec3::X).length() < 1e-12);
    // Points differing only in x coincide.
    assert!(close(
        lat.project(DVec3::new(-20.0, 3.0, 4.0)),
        lat.project(DVec3::new(20.0, 3.0, 4.0))
    ));
}

#[test]
fn c_arm_zero_is_ap_and_lao_90_is_lateral() {
    let c0 = Projection::c_arm(0.0, 0.0);
    let c90 = Projection::c_arm(90f64.to_radians(), 0.0);
    let rao90 = Projection::c_arm(-90f64.to_radians(), 0.0);
    for p in POINTS {
        assert!(close(
            c0.project(p),
            Projection::anterior_posterior().project(p)
        ));
        assert!(close(c90.project(p), Projection::lateral().project(p)));
        // The right lateral mirrors the left one horizontally.
        assert!(close(rao90.project(p), [-p.y, p.z]));
    }
    assert_eq!(c0, Projection::anterior_posterior());
}

#[test]
fn lao_and_cranial_rotate_as_documented() {
    // LAO 30°: the image x' axis turns from +x toward +y.
    let a = 30f64.to_radians();
    let lao = Projection::c_arm(a, 0.0);
    let q = lao.project(DVec3::new(1.0, 0.0, 0.0));
    assert!((q[0] - a.cos()).abs() < 1e-12 && q[1].abs() < 1e-12);
    let q = lao.project(DVec3::new(0.0, 1.0, 0.0));
    assert!((q[0] - a.sin()).abs() < 1e-12);
    // Cranial 20°: the detector tilts toward the head, so it looks caudally: a point
    // anterior to the origin (−y, toward the viewer) moves down in the image, one
    // posterior moves up; x' is untouched.
    let c = 20f64.to_radians();
    let cra = Projection::c_arm(0.0, c);
    let front = cra.project(DVec3::new(0.0, -10.0, 0.0));
    let back = cra.project(DVec3::new(0.0, 10.0, 0.0));
    assert!((front[1] + 10.0 * c.sin()).abs() < 1e-12, "{front:?}");
    assert!((back[1] - 10.0 * c.sin()).abs() < 1e-12);
    assert!(close(cra.project(DVec3::new(5.0, 0.0, 0.0)), [5.0, 0.0]));
    // The detector (opposite the view direction) has a +z component.
    assert!(-cra.view_dir().z > 0.0);
    // Heights shrink by cos(c).
    assert!((cra.project(DVec3::new(0.0, 0.0, 10.0))[1] - 10.0 * c.cos()).abs() < 1e-12);
}

#[test]
fn projection_preserves_in_plane_distances() {
    // Parallel projection: a segment perpendicular to the view keeps its length.
    let p = Projection::c_arm(0.7, -0.3);
    let (r, u, _) = p.axes();
    let a = DVec3::new(3.0, -2.0, 9.0);
    let b = a + r * 4.0 + u * 3.0;
    let (qa, qb) = (p.project(a), p.project(b));
    assert!(((qb[0] - qa[0]).hypot(qb[1] - qa[1]) - 5.0).abs() < 1e-12);
    // Depth grows away from the viewer.
    assert!(p.depth_mm(a + p.view_dir()) > p.depth_mm(a));
}

#[test]
fn serde_round_trip() {
    let p = Projection::c_arm(0.25, -0.5);
    let s = serde_json::to_string(&p).unwrap();
    let back: Projection = serde_json::from_str(&s).unwrap();
    assert_eq!(p, back);
    assert!(serde_json::from_str::<Projection>(r#"{"lao_rad":0,"cranial_rad":0,"x":1}"#).is_err());
}

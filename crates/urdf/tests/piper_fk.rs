//! Forward kinematics of the Piper twin against the official AgileX URDF and the golden values
//! of `shared/reference/piper.md` §3.

mod common;

use common::{Rng, random_arm_q, reference_arm, reference_with_gripper, twin};
use nalgebra::{Isometry3, UnitQuaternion, Vector3};

fn errors(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    let pos_mm = (a.translation.vector - b.translation.vector).norm() * 1e3;
    let ang_deg = a.rotation.angle_to(&b.rotation).to_degrees();
    (pos_mm, ang_deg)
}

#[test]
fn flange_matches_official_urdf_at_2000_random_configurations() {
    let ours = twin();
    let reference = reference_arm();
    let mut rng = Rng::new(0x5EED_F1A7);
    let n = 2000;
    let (mut max_pos, mut max_ang) = (0.0f64, 0.0f64);
    for _ in 0..n {
        let q = random_arm_q(&mut rng, &ours);
        let a = ours.forward_kinematics(&q)["link6"];
        let b = reference.forward_kinematics(&q)["link6"];
        let (p, r) = errors(&a, &b);
        max_pos = max_pos.max(p);
        max_ang = max_ang.max(r);
    }
    println!("flange FK vs official over {n} configs: max {max_pos:.3e} mm, {max_ang:.3e} deg");
    assert!(max_pos <= 1.0, "position error {max_pos} mm");
    assert!(max_ang <= 0.1, "orientation error {max_ang} deg");
}

#[test]
fn gripper_frames_match_official_xacro() {
    let ours = twin();
    let reference = reference_with_gripper();
    let mut rng = Rng::new(7);
    let (mut max_pos, mut max_ang) = (0.0f64, 0.0f64);
    for _ in 0..500 {
        let mut q = random_arm_q(&mut rng, &ours);
        let finger = q
            .iter()
            .find(|(n, _)| n == "gripper_joint1")
            .map(|(_, v)| *v)
            .unwrap();
        // The official file has no mimic tag: drive finger 2 explicitly.
        q.push(("gripper_joint2".to_string(), -finger));
        let a = ours.forward_kinematics(&q);
        let b = reference.forward_kinematics(&q);
        for link in ["gripper_base", "gripper_link1", "gripper_link2"] {
            let (p, r) = errors(&a[link], &b[link]);
            max_pos = max_pos.max(p);
            max_ang = max_ang.max(r);
        }
    }
    assert!(
        max_pos <= 1e-6 && max_ang <= 1e-6,
        "{max_pos} mm {max_ang} deg"
    );
}

#[test]
fn golden_flange_poses_from_reference_notes() {
    // (q, flange xyz mm, rpy deg static XYZ) from shared/reference/piper.md §3 (S1 URDF column).
    let cases: [([f64; 6], [f64; 3], [f64; 3]); 5] = [
        ([0.0; 6], [56.14, 0.00, 213.18], [0.0, 85.000, 0.0]),
        (
            [0.0, 1.57, -1.3485, 0.0, 0.0, 0.0],
            [379.97, 0.00, 381.40],
            [180.0, 82.309, 180.0],
        ),
        (
            [0.5, 1.0, -1.0, 0.3, -0.4, 0.8],
            [187.85, 90.72, 466.19],
            [60.885, 22.079, 99.416],
        ),
        (
            [-1.2, 2.0, -2.0, -1.0, 1.0, -1.5],
            [104.06, -445.58, 370.52],
            [-133.844, -54.136, -171.641],
        ),
        (
            [2.0, 0.3, -0.3, 1.5, 0.6, 2.0],
            [-73.54, 37.36, 289.98],
            [-84.19, -71.487, 53.38],
        ),
    ];
    let ours = twin();
    for (q, xyz, rpy) in cases {
        let named: Vec<(String, f64)> = (0..6).map(|i| (format!("joint{}", i + 1), q[i])).collect();
        let pose = ours.forward_kinematics(&named)["link6"];
        let p = pose.translation.vector * 1e3;
        let expected = Vector3::from(xyz);
        assert!(
            (p - expected).norm() < 0.02,
            "q={q:?}: flange {p:?} mm, expected {expected:?}"
        );
        let r = UnitQuaternion::from_euler_angles(
            rpy[0].to_radians(),
            rpy[1].to_radians(),
            rpy[2].to_radians(),
        );
        let ang = pose.rotation.angle_to(&r).to_degrees();
        assert!(ang < 0.01, "q={q:?}: orientation off by {ang} deg");
    }
}

#[test]
fn frame_origins_at_zero_from_reference_notes() {
    let fk = twin().forward_kinematics(&[("joint1", 0.0)]);
    let expected = [
        ("link1", [0.0, 0.0, 0.123]),
        ("link2", [0.0, 0.0, 0.123]),
        ("link3", [-0.28241, 0.0, 0.16158]),
        ("link4", [-0.03453, 0.0, 0.20534]),
        ("link5", [-0.03453, 0.0, 0.20534]),
        ("link6", [0.05614, 0.0, 0.21318]),
    ];
    for (link, xyz) in expected {
        let d = (fk[link].translation.vector - Vector3::from(xyz)).norm();
        assert!(d < 2e-5, "{link}: off by {d} m");
    }
}

#[test]
fn twin_conventions() {
    let ours = twin();
    assert_eq!(
        ours.actuated_joints(),
        [
            "joint1",
            "joint2",
            "joint3",
            "joint4",
            "joint5",
            "joint6",
            "gripper_joint1"
        ]
    );
    let arm_mass: f64 = (1..=6)
        .map(|i| {
            ours.link(&format!("link{i}"))
                .unwrap()
                .inertial
                .as_ref()
                .unwrap()
                .mass
        })
        .sum();
    // 3.14 kg: the official link1..link6 masses (piper.md §4.1), not an approximation of pi.
    let official_arm_mass = 0.71 + 1.16 + 0.5 + 0.38 + 0.383 + 0.007;
    assert!(
        (arm_mass - official_arm_mass).abs() < 1e-9,
        "arm mass {arm_mass}"
    );
    assert!((arm_mass * 100.0).round() == 314.0);
    let gripper_mass: f64 = ["gripper_base", "gripper_link1", "gripper_link2"]
        .iter()
        .map(|l| ours.link(l).unwrap().inertial.as_ref().unwrap().mass)
        .sum();
    assert!((gripper_mass - 0.5).abs() < 1e-9);
    assert!(ours.link("grasp_site").unwrap().inertial.is_none());
    assert!(ours.link("camera_mount").unwrap().inertial.is_none());

    // Fingers: opening = 2 q; finger 2 mirrors finger 1; grasp site midway between the pads.
    let q = 0.02;
    let fk = ours.forward_kinematics(&[("gripper_joint1", q)]);
    let l6 = fk["link6"];
    let f1 = l6.inverse() * fk["gripper_link1"];
    let f2 = l6.inverse() * fk["gripper_link2"];
    assert!((f1.translation.vector - Vector3::new(0.0, -q, 0.1358)).norm() < 1e-7);
    assert!((f2.translation.vector - Vector3::new(0.0, q, 0.1358)).norm() < 1e-7);
    let grasp = l6.inverse() * fk["grasp_site"];
    let pad1 = f1 * nalgebra::Point3::new(0.0, -0.030, 0.0025);
    let pad2 = f2 * nalgebra::Point3::new(0.0, -0.030, 0.0025);
    let mid = nalgebra::center(&pad1, &pad2);
    assert!((grasp.translation.vector - mid.coords).norm() < 1e-7);
    assert!(grasp.rotation.angle() < 1e-12);

    // Camera: looks along its -z, tilted 0.3 rad from the approach axis towards the fingers.
    let cam = l6.inverse() * fk["camera_mount"];
    let view = cam.rotation * -Vector3::z();
    assert!((view - Vector3::new(0.3f64.sin(), 0.0, 0.3f64.cos())).norm() < 1e-6);
    let up = cam.rotation * Vector3::y();
    assert!(
        up.x < -0.9,
        "image up points away from the gripper axis: {up:?}"
    );
}

/// piper_sdk's modified (Craig) DH table with `dh_is_offset = 1` (piper.md §3):
/// T_i = RotX(alpha_i) TransX(a_i) RotZ(theta_i + q_i) TransZ(d_i), lengths in mm.
fn sdk_dh_flange(q: &[f64; 6]) -> Isometry3<f64> {
    let table: [(f64, f64, f64, f64); 6] = [
        (0.0, 0.0, 0.0, 123.0),
        (
            0.0,
            -std::f64::consts::FRAC_PI_2,
            (-172.22f64).to_radians(),
            0.0,
        ),
        (285.03, 0.0, (-102.78f64).to_radians(), 0.0),
        (-21.98, std::f64::consts::FRAC_PI_2, 0.0, 250.75),
        (0.0, -std::f64::consts::FRAC_PI_2, 0.0, 0.0),
        (0.0, std::f64::consts::FRAC_PI_2, 0.0, 91.0),
    ];
    let mut t = Isometry3::identity();
    for (i, (a, alpha, theta, d)) in table.into_iter().enumerate() {
        let rx = Isometry3::rotation(Vector3::x() * alpha);
        let tx = Isometry3::translation(a * 1e-3, 0.0, 0.0);
        let rz = Isometry3::rotation(Vector3::z() * (theta + q[i]));
        let tz = Isometry3::translation(0.0, 0.0, d * 1e-3);
        t = t * rx * tx * rz * tz;
    }
    t
}

#[test]
fn flange_matches_sdk_dh_table() {
    // An independent parameterisation: the URDF carries a 0.088 mm x-offset in joint6's origin
    // that the DH table does not (piper.md §3 reports 0.088 mm, 0.0000 deg).
    let ours = twin();
    let mut rng = Rng::new(2024);
    let (mut max_pos, mut max_ang) = (0.0f64, 0.0f64);
    for _ in 0..1000 {
        let q = random_arm_q(&mut rng, &ours);
        let arm: [f64; 6] = std::array::from_fn(|i| q[i].1);
        let (p, r) = errors(&ours.forward_kinematics(&q)["link6"], &sdk_dh_flange(&arm));
        max_pos = max_pos.max(p);
        max_ang = max_ang.max(r);
    }
    println!("flange FK vs SDK DH over 1000 configs: max {max_pos:.4} mm, {max_ang:.2e} deg");
    assert!(max_pos <= 0.1, "{max_pos} mm");
    assert!(max_ang <= 0.01, "{max_ang} deg");
}

//! Finds arm joint angles that put the grasp site at a point (base frame, x > 0, y = 0)
//! pointing straight down with the fingers closing along y. With joint1 = joint4 = joint6 = 0
//! the approach pitch is 85 deg + (q2 + q3 + q5) (see assets/robots/piper/README.md), so
//! straight down needs q2 + q3 + q5 = 95 deg; this grid-searches q2 and q5 under that
//! constraint. Used to choose the scenes' `initial_joints`.
//! Usage: ik_pose URDF X Z [TILT_DEG] (approach tilted forward by TILT_DEG from vertical)
use nalgebra::Vector3;
use phaselora_urdf::RobotDescription;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let d = RobotDescription::from_file(&a[1]).expect("urdf");
    let target = Vector3::new(
        a[2].parse::<f64>().unwrap(),
        0.0,
        a[3].parse::<f64>().unwrap(),
    );
    let names: Vec<&str> = d
        .actuated_joints()
        .into_iter()
        .filter(|n| n.starts_with("joint"))
        .collect();
    let lim = |k: usize| d.joint(names[k]).unwrap().limits;
    let (l2, l3, l5) = (lim(1), lim(2), lim(4));
    let tilt: f64 = a.get(4).map(|s| s.parse().unwrap()).unwrap_or(0.0);
    let sum = (95.0 - tilt).to_radians();
    let mut best = (f64::INFINITY, [0.0; 6], Vector3::zeros());
    let mut q2 = l2.lower;
    while q2 <= l2.upper {
        let mut q5 = l5.lower;
        while q5 <= l5.upper {
            let q3 = sum - q2 - q5;
            if q3 >= l3.lower && q3 <= l3.upper {
                let q = [0.0, q2, q3, 0.0, q5, 0.0];
                let qv: Vec<(&str, f64)> = names.iter().copied().zip(q).collect();
                let p = d.link_pose(&qv[..], "grasp_site").unwrap();
                let e = (p.translation.vector - target).norm();
                if e < best.0 {
                    best = (e, q, p.rotation * Vector3::z());
                }
            }
            q5 += 0.002;
        }
        q2 += 0.002;
    }
    let q = best.1.map(|v| (v * 1e4).round() / 1e4);
    println!(
        "initial_joints = {q:?}  # position error {:.4} m, approach axis {:?}",
        best.0,
        best.2.as_slice()
    );
}

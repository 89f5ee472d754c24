//! Prints the OSC tracking error over time after one goal-setting action.
use phaselora_gym::Env;
use phaselora_sim::TabletopEnv;
fn main() {
    let mut env = TabletopEnv::from_file("scenes/piper_red_cube.toml").unwrap();
    env.reset(Some(0), None).unwrap();
    env.step(&[0.6, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0]).unwrap();
    let w = env.world_mut().unwrap();
    let (g, _) = w.osc().goal().unwrap();
    let (mine, rapier) = w.mass_matrix_check();
    println!("mine {mine:.4} rapier {rapier:.4}");
    for k in 0..10 {
        w.hold(125);
        let p = w.robot().site_pose(w.bodies()).translation;
        println!(
            "t={:.2}s err = ({:.2}, {:.2}, {:.2}) mm",
            0.05 + 0.25 * (k + 1) as f64,
            (p.x as f64 - g.x) * 1e3,
            (p.y as f64 - g.y) * 1e3,
            (p.z as f64 - g.z) * 1e3
        );
    }
}
#[allow(dead_code)]
fn unused() {}

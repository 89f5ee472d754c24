//! Prints the initial state of a scene and how the grasp site moves under zero actions.
use phaselora_gym::Env;
use phaselora_sim::TabletopEnv;

fn main() {
    let path = std::env::args()
        .nth(1)
        .unwrap_or("scenes/libero_spatial_0.toml".into());
    let mut env = TabletopEnv::from_file(&path).expect("scene");
    if std::env::var("DYN").is_ok() {
        let scene = std::sync::Arc::new(phaselora_sim::Scene::load(&path).unwrap());
        let desc = phaselora_urdf::RobotDescription::from_file(&scene.urdf_path).unwrap();
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
        let w = phaselora_sim::World::new(scene, &desc, &mut rng).unwrap();
        let d = w.debug_dynamics();
        println!("{d}");
    }
    let t0 = std::time::Instant::now();
    let (obs, _) = env.reset(Some(0), None).expect("reset");
    println!("reset {:?}", t0.elapsed());
    println!(
        "q {:?}\nsite {:?} quat {:?} fingers {:?}",
        obs.joint_positions,
        obs.grasp_site_position,
        obs.grasp_site_quaternion,
        obs.finger_positions
    );
    for o in &obs.objects {
        println!("{} {:?}", o.name, o.position);
    }
    let w = env.world().unwrap();
    let site = w.robot().site_pose(w.bodies());
    println!(
        "site x-axis {:?} y {:?} z {:?}",
        site.rotation * rapier3d::math::Vector::X,
        site.rotation * rapier3d::math::Vector::Y,
        site.rotation * rapier3d::math::Vector::Z
    );
    let t0 = std::time::Instant::now();
    let mut last = obs;
    for i in 0..200 {
        let s = env.step(&[0.0; 7]).expect("step");
        if i % 40 == 0 {
            println!(
                "t{i} site {:?} fingers {:?} q {:?}",
                s.obs.grasp_site_position, s.obs.finger_positions, s.obs.joint_positions
            );
        }
        last = s.obs;
    }
    println!(
        "200 steps {:?}; final site {:?}",
        t0.elapsed(),
        last.grasp_site_position
    );
    let t0 = std::time::Instant::now();
    for i in 0..40 {
        let a = [0.0, 0.0, -0.3, 0.0, 0.0, 0.0, 1.0];
        let s = env.step(&a).expect("step");
        if i % 10 == 0 {
            println!(
                "down t{i} site {:?} fingers {:?}",
                s.obs.grasp_site_position, s.obs.finger_positions
            );
        }
    }
    println!("{:?}", t0.elapsed());
}

//! `World::contact_stats` on a live scene: resting objects touch the table, settle asleep.

use phaselora_gym::Env;
use phaselora_sim::TabletopEnv;

#[test]
fn resting_objects_touch_the_table_and_fall_asleep() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/libero_spatial_0.toml");
    let mut env = TabletopEnv::from_file(path).expect("scene loads");
    env.reset(Some(0), None).expect("reset");
    let hold = [0.0f32; 7];
    env.step(&hold).unwrap();
    let w = env.world().unwrap();
    let first = w.contact_stats();
    let objects = w.objects().len();
    assert!(objects > 0);
    assert!(
        first.dynamic > objects,
        "{first:?}: objects and robot links are dynamic"
    );
    assert!(first.touching <= first.pairs, "{first:?}");
    // Every object rests on something: at least one touching pair and solver contact each.
    assert!(first.touching >= objects, "{first:?}");
    assert!(first.solver_contacts >= objects, "{first:?}");
    // 3 s of holding still: the objects (not the robot, which never sleeps) go to sleep.
    for _ in 0..60 {
        env.step(&hold).unwrap();
    }
    let later = env.world().unwrap().contact_stats();
    assert!(later.asleep >= objects, "{later:?}");
    assert!(
        later.asleep < later.dynamic,
        "{later:?}: robot links stay awake"
    );
}

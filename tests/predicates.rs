//! LIBERO's goal predicates on a live world: On (object, region), In, Open/Close (drawer),
//! TurnOn/TurnOff (knob), each checked true and false.

mod common;
use common::*;
use phaselora_sim::rapier3d::math::{Pose, Vector};
use phaselora_sim::scene::PredicateSpec;

fn p(predicate: &str, args: &[&str]) -> PredicateSpec {
    PredicateSpec {
        predicate: predicate.into(),
        args: args.iter().map(|s| s.to_string()).collect(),
    }
}

#[test]
fn on_object_and_on_region() {
    let (mut env, _) = env("tests/data/predicates.toml", 0);
    let w = env.world_mut().unwrap();
    let top = 0.90;
    assert!(!w.predicate_holds(&p("on", &["cube", "plate"])));
    assert!(!w.predicate_holds(&p("on", &["cube", "target_region"])));
    // Drop the cube onto the plate (centred) and let it settle.
    w.set_object_pose(
        "cube",
        Pose::from_translation(Vector::new(0.0, 0.1, top + 0.025)),
    );
    w.hold(250);
    assert!(
        w.predicate_holds(&p("on", &["cube", "plate"])),
        "cube should be on the plate"
    );
    assert!(
        !w.predicate_holds(&p("on", &["plate", "cube"])),
        "On is not symmetric"
    );
    // Off-centre by 4 cm on the plate: still touching, but beyond LIBERO's 3 cm xy tolerance.
    w.set_object_pose(
        "cube",
        Pose::from_translation(Vector::new(0.04, 0.1, top + 0.025)),
    );
    w.hold(250);
    assert!(!w.predicate_holds(&p("on", &["cube", "plate"])));
    // Into the table region.
    w.set_object_pose(
        "cube",
        Pose::from_translation(Vector::new(-0.15, -0.25, top + 0.002)),
    );
    w.hold(100);
    assert!(w.predicate_holds(&p("on", &["cube", "target_region"])));
    assert!(!w.predicate_holds(&p("on", &["plate", "target_region"])));
    // LIBERO's site window: up to 10 cm above the site counts (table regions need no
    // contact), 15 cm above does not.
    w.set_object_pose(
        "cube",
        Pose::from_translation(Vector::new(-0.15, -0.25, top + 0.05)),
    );
    assert!(w.predicate_holds(&p("on", &["cube", "target_region"])));
    w.set_object_pose(
        "cube",
        Pose::from_translation(Vector::new(-0.15, -0.25, top + 0.15)),
    );
    assert!(!w.predicate_holds(&p("on", &["cube", "target_region"])));
}

#[test]
fn in_region_and_in_object() {
    let (mut env, _) = env("tests/data/predicates.toml", 0);
    let w = env.world_mut().unwrap();
    let top = 0.90;
    assert!(!w.predicate_holds(&p("in", &["cube", "target_region"])));
    w.set_object_pose(
        "cube",
        Pose::from_translation(Vector::new(-0.15, -0.25, top + 0.002)),
    );
    w.hold(100);
    assert!(w.predicate_holds(&p("in", &["cube", "target_region"])));
    // Put the cube into the bowl.
    w.set_object_pose(
        "cube",
        Pose::from_translation(Vector::new(-0.15, 0.25, top + 0.02)),
    );
    w.hold(250);
    assert!(
        w.predicate_holds(&p("in", &["cube", "bowl"])),
        "cube should be in the bowl"
    );
    assert!(!w.predicate_holds(&p("in", &["plate", "bowl"])));
}

#[test]
fn drawer_open_and_close() {
    let (mut env, _) = env("tests/data/predicates.toml", 0);
    let w = env.world_mut().unwrap();
    assert!(w.articulation_position("cabinet").unwrap().abs() < 1e-3);
    assert!(w.predicate_holds(&p("close", &["cabinet"])));
    assert!(!w.predicate_holds(&p("open", &["cabinet"])));
    // Pull with 40 N for 1 s against 50 N s/m of damping: the drawer runs to its stop.
    w.push_articulation("cabinet", 40.0, 500);
    let x = w.articulation_position("cabinet").unwrap();
    assert!(x > 0.14 && x < 0.165, "drawer opening {x}");
    assert!(w.predicate_holds(&p("open", &["cabinet"])));
    assert!(!w.predicate_holds(&p("close", &["cabinet"])));
    assert!(w.success(), "the scene's goal is open(cabinet)");
    w.push_articulation("cabinet", -40.0, 500);
    let x = w.articulation_position("cabinet").unwrap();
    assert!(
        w.predicate_holds(&p("close", &["cabinet"])),
        "drawer opening {x}"
    );
}

#[test]
fn knob_turn_on_and_off() {
    let (mut env, _) = env("tests/data/predicates.toml", 0);
    let w = env.world_mut().unwrap();
    assert!(!w.predicate_holds(&p("turn_on", &["stove"])));
    // 0.2 N m for 0.5 s against the knob's damping.
    w.push_articulation("stove", 0.2, 250);
    let a = w.articulation_position("stove").unwrap();
    assert!(a >= 0.5, "knob angle {a}");
    assert!(w.predicate_holds(&p("turn_on", &["stove"])));
    assert!(!w.predicate_holds(&p("turn_off", &["stove"])));
    w.push_articulation("stove", -0.2, 500);
    assert!(
        w.predicate_holds(&p("turn_off", &["stove"])),
        "angle {}",
        w.articulation_position("stove").unwrap()
    );
}

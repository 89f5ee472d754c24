//! Bad scene files and bad actions give clear errors naming file, line, field and reason;
//! nothing panics and a rejected action leaves the state untouched.

mod common;
use common::*;
use phaselora_gym::Env;
use phaselora_sim::{Scene, SceneError, SimError};
use std::path::Path;

const GOOD: &str = include_str!("data/grasp_cube.toml");

fn load(text: &str) -> Result<Scene, SceneError> {
    Scene::from_str(text, Path::new("tests/data/bad.toml"))
}

fn invalid(text: &str) -> (Option<usize>, String, String) {
    match load(text) {
        Err(SceneError::Invalid {
            line,
            field,
            reason,
            path,
        }) => {
            assert_eq!(path, Path::new("tests/data/bad.toml"));
            (line, field, reason)
        }
        other => panic!("expected an invalid-scene error, got {other:?}"),
    }
}

#[test]
fn the_base_scene_is_valid() {
    load(GOOD).expect("valid");
}

#[test]
fn unknown_field_is_named_with_its_line() {
    let text = GOOD.replace("mass = 0.05", "mass = 0.05\nmas = 0.1");
    let (line, _, reason) = invalid(&text);
    assert!(
        reason.contains("unknown field") && reason.contains("mas"),
        "{reason}"
    );
    let expected = text.lines().position(|l| l.starts_with("mas =")).unwrap() + 1;
    assert_eq!(line, Some(expected));
}

#[test]
fn unknown_object_in_a_predicate() {
    let text = GOOD.replace(
        "args = [\"cube\", \"spot\"]",
        "args = [\"sphere\", \"spot\"]",
    );
    let (line, field, reason) = invalid(&text);
    assert_eq!(field, "goal[0].args[0]");
    assert!(reason.contains("unknown object \"sphere\""), "{reason}");
    let expected = text.lines().position(|l| l.contains("\"sphere\"")).unwrap() + 1;
    assert_eq!(line, Some(expected));
    let msg = load(&text).unwrap_err().to_string();
    assert!(
        msg.starts_with(&format!(
            "tests/data/bad.toml:{expected}: field `goal[0].args[0]`"
        )),
        "{msg}"
    );
}

#[test]
fn overlapping_impossible_regions() {
    let text = format!(
        "{GOOD}\n[[objects]]\nname = \"cube2\"\nshape = {{ type = \"box\", size = [0.04, 0.04, 0.04] }}\nmass = 0.05\ncolor = [0.1, 0.1, 0.9]\n\n[[init]]\nobject = \"cube2\"\nregion = \"spot\"\n"
    );
    let (_, field, reason) = invalid(&text);
    assert_eq!(field, "init");
    assert!(
        reason.contains("always overlap") && reason.contains("cube2"),
        "{reason}"
    );
}

#[test]
fn non_finite_numbers() {
    for (from, to, field) in [
        ("mass = 0.05", "mass = nan", "objects[0].mass[0]"),
        (
            "top_height = 0.75",
            "top_height = inf",
            "table.top_height[0]",
        ),
        (
            "base_position = [-0.30, 0.0, 0.75]",
            "base_position = [-0.30, -inf, 0.75]",
            "robot.base_position[1]",
        ),
    ] {
        let (line, f, reason) = invalid(&GOOD.replace(from, to));
        assert_eq!(f, field);
        assert!(reason.contains("finite"), "{reason}");
        assert!(line.is_some(), "{field}: line should be located");
    }
}

#[test]
fn other_semantic_errors() {
    for (from, to, needle) in [
        (
            "region = \"spot\"",
            "region = \"nowhere\"",
            "unknown region",
        ),
        (
            "predicate = \"on\"",
            "predicate = \"under\"",
            "unknown predicate",
        ),
        (
            "rect = [-0.02, 0.0, -0.02, 0.0]",
            "rect = [0.5, 0.0, 0.6, 0.0]",
            "beyond the table",
        ),
        ("mass = 0.05", "mass = -1.0", "positive"),
        (
            "max_episode_steps = 400",
            "max_episode_steps = 0",
            "at least 1",
        ),
    ] {
        let (_, _, reason) = invalid(&GOOD.replace(from, to));
        assert!(reason.contains(needle), "{to}: {reason}");
    }
    // Syntax errors are located too.
    let (line, _, _) = invalid(&GOOD.replace("mass = 0.05", "mass = = 0.05"));
    assert!(line.is_some());
}

#[test]
fn missing_files_name_the_path() {
    let err = Scene::load("tests/data/does_not_exist.toml").unwrap_err();
    assert!(err.to_string().contains("does_not_exist.toml"), "{err}");
    let text = GOOD.replace(
        "../../assets/robots/piper/piper.urdf",
        "../../assets/robots/nope.urdf",
    );
    let scene = Scene::from_str(&text, &repo("tests/data/bad.toml")).unwrap();
    match phaselora_sim::TabletopEnv::new(std::sync::Arc::new(scene)) {
        Err(SimError::Urdf { path, .. }) => assert!(path.ends_with("nope.urdf")),
        Err(e) => panic!("expected a URDF error, got {e}"),
        Ok(_) => panic!("expected a URDF error"),
    }
}

#[test]
fn bad_actions_are_rejected_and_leave_the_state_untouched() {
    let (mut env, _) = env("scenes/piper_red_cube.toml", 0);
    env.step(&[0.1; 7]).unwrap();
    let before = env.world().unwrap().state_hash();
    for bad in [
        vec![0.0; 6],
        vec![0.0; 8],
        vec![0.0, f32::NAN, 0.0, 0.0, 0.0, 0.0, 0.0],
        vec![f32::INFINITY; 7],
    ] {
        match env.step(&bad) {
            Err(SimError::InvalidAction { reason }) => assert!(!reason.is_empty()),
            other => panic!(
                "{bad:?} should be rejected, got {:?}",
                other.map(|s| s.reward)
            ),
        }
        assert_eq!(
            env.world().unwrap().state_hash(),
            before,
            "a rejected action changed the state"
        );
    }
    // Out-of-range actions are clipped and reported, not rejected.
    let s = env.step(&[5.0, 0.0, 0.0, 0.0, 0.0, 0.0, -3.0]).unwrap();
    assert_eq!(
        s.info.get("action_clipped").and_then(|v| v.as_bool()),
        Some(true)
    );
}

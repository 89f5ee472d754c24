//! The LIBERO importer end to end: regenerating every scene changes nothing, and every
//! generated scene parses and validates.

use phaselora_sim::Scene;
use std::path::Path;

#[test]
fn regenerating_the_libero_scenes_changes_nothing() {
    let generated = phaselora::libero_scenes::generate(Path::new("assets/libero")).expect("import");
    assert_eq!(generated.len(), 130, "LIBERO has 130 tasks");
    // Regenerate into a temp folder and compare bytes with the committed scenes.
    let tmp = std::env::temp_dir().join(format!("libero_regen_{}", std::process::id()));
    for g in &generated {
        let p = tmp.join(&g.path);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(&p, &g.text).unwrap();
        let fresh = std::fs::read(&p).unwrap();
        let committed = std::fs::read(Path::new("scenes/libero").join(&g.path))
            .unwrap_or_else(|e| panic!("{}: {e} (run import_libero)", g.path.display()));
        assert!(
            fresh == committed,
            "{} differs from a fresh import",
            g.path.display()
        );
    }
    std::fs::remove_dir_all(&tmp).ok();
    // And a second generation is identical to the first.
    let again = phaselora::libero_scenes::generate(Path::new("assets/libero")).unwrap();
    assert!(generated.iter().zip(&again).all(|(a, b)| a.text == b.text));
}

#[test]
fn every_libero_scene_validates_and_names_its_task() {
    for suite in phaselora_libero::SUITES {
        let dir = Path::new("scenes/libero").join(suite);
        let mut n = 0;
        for id in 0.. {
            let Ok(path) =
                phaselora::libero_scenes::scene_path(Path::new("scenes/libero"), suite, id)
            else {
                break;
            };
            let scene = Scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(scene.spec.suite, suite);
            assert!(!scene.spec.instruction.is_empty() && !scene.spec.goal.is_empty());
            n += 1;
        }
        let expected = if suite == "libero_90" { 90 } else { 10 };
        assert_eq!(n, expected, "{}", dir.display());
    }
}

#[test]
fn rollout_lists_tasks_and_replays_by_name() {
    let exe = env!("CARGO_BIN_EXE_rollout");
    let out = std::process::Command::new(exe)
        .arg("--list-tasks")
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 130);
    assert_eq!(
        lines[3],
        "libero_spatial\t3\tpick up the black bowl on the cookie box and place it on the plate"
    );
    // Two actions after LIBERO's 10 wait steps: 12 JSON lines with LIBERO's fields.
    let actions = std::env::temp_dir().join(format!("replay_{}.json", std::process::id()));
    std::fs::write(
        &actions,
        "[[0, 0, 0.5, 0, 0, 0, -1], [0, 0, 0.5, 0, 0, 0, 1]]",
    )
    .unwrap();
    let out = std::process::Command::new(exe)
        .args([
            "--suite",
            "libero_goal",
            "--task",
            "2",
            "--init-state",
            "4",
            "--replay",
        ])
        .arg(&actions)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<serde_json::Value> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 12);
    let last = &lines[11];
    assert_eq!(last["joint_pos"].as_array().unwrap().len(), 7);
    assert_eq!(last["gripper_qpos"].as_array().unwrap().len(), 2);
    assert_eq!(last["eef_quat_xyzw"].as_array().unwrap().len(), 4);
    assert!(last["objects"]["wine_bottle_1"]["pos"].is_array());
    // The arm rose: two steps of +0.5 (goals 2.5 cm above the current pose).
    let z = |l: &serde_json::Value| l["eef_pos"][2].as_f64().unwrap();
    assert!(
        z(last) > z(&lines[9]) + 0.005,
        "{} -> {}",
        z(&lines[9]),
        z(last)
    );
    // Bad actions are refused with a clear error.
    std::fs::write(&actions, "[[0, 0, 0.5]]").unwrap();
    let out = std::process::Command::new(exe)
        .args(["--suite", "libero_goal", "--task", "2", "--replay"])
        .arg(&actions)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("action 0 has 3 entries"));
    std::fs::remove_file(&actions).ok();
}

//! `rollout --rerun` end to end with the scripted expert: the `.rrd` reads back with one row per
//! control step, values equal the per-step records, the footer is written, also after Ctrl-C.

mod common;
use common::repo;
use phaselora::records;
use phaselora_viz::{paths, read_rrd};
use std::process::Command;

fn out_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("phaselora_rollout_{}_{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn scripted_rollout_recording_matches_its_records() {
    let d = out_dir("scripted");
    let (rrd, jsonl) = (d.join("out.rrd"), d.join("out.jsonl"));
    let status = Command::new(env!("CARGO_BIN_EXE_rollout"))
        .current_dir(repo(""))
        .args([
            "--scene",
            "scenes/piper_red_cube.toml",
            "--episodes",
            "2",
            "--seed",
            "3",
        ])
        .arg("--rerun")
        .arg(&rrd)
        .arg("--records")
        .arg(&jsonl)
        .status()
        .unwrap();
    assert!(status.success());
    let (meta, steps) = records::read(&jsonl).unwrap();
    assert_eq!(meta.adapter, "scripted");
    assert!(steps.len() > 20);
    let s = read_rrd(&rrd).unwrap();
    assert!(s.complete && s.has_blueprint);
    let n = steps.len();
    assert_eq!(s.rows(paths::ACTION, paths::STEP), n);
    assert_eq!(s.rows(paths::GRIPPER_OPENING, paths::STEP), n);
    assert_eq!(s.rows(paths::EE, paths::STEP), n);
    // The 3D scene: every collider, named by what it belongs to, posed at every step.
    for shape in ["table/0", "objects/red_cube/0", "objects/yellow_plate/0"] {
        let p = paths::shape(shape);
        assert_eq!(s.rows(&p, paths::STEP), n, "{p}");
        assert_eq!(s.entity(&p).unwrap().static_rows, 1, "{p} has no mesh");
    }
    let links = s
        .entities
        .iter()
        .filter(|(k, e)| k.starts_with("/world/robot/") && e.static_rows == 1)
        .count();
    assert!(links >= 6, "{links} robot link shapes");
    // Camera images at every step (the scene declares agentview and wrist).
    assert_eq!(s.rows(&paths::camera("agentview"), paths::STEP), n);
    assert_eq!(s.rows(&paths::camera("wrist"), paths::STEP), n);
    // The expert's policy parts are absent.
    assert!(s.entity(paths::DT_MEDIAN).is_none() && s.entity(paths::P_HAT).is_none());
    // The gripper command round-trips, step by step (global step = index in the records).
    let cmd = &s.entity(paths::GRIPPER_COMMAND).unwrap().scalars;
    for (i, r) in steps.iter().enumerate() {
        assert_eq!(cmd[&(i as i64)], vec![r.gripper as f64], "step {i}");
    }
    // Every simulator event is in the text log; the expert's grasp is one of them.
    let events: usize = steps.iter().map(|r| r.events.len()).sum();
    assert!(
        steps
            .iter()
            .any(|r| r.events.iter().any(|e| e.starts_with("grasp:")))
    );
    assert_eq!(s.rows(paths::EVENT_LOG, paths::STEP), events + 2);
    assert!(s.rows(&paths::lane("phase"), paths::STEP) >= 2 * 5);
    std::fs::remove_dir_all(&d).ok();
}

#[cfg(unix)]
#[test]
fn ctrl_c_finalises_the_recording() {
    let d = out_dir("ctrlc");
    let (rrd, jsonl) = (d.join("out.rrd"), d.join("out.jsonl"));
    let mut child = Command::new(env!("CARGO_BIN_EXE_rollout"))
        .current_dir(repo(""))
        .args(["--scene", "scenes/piper_red_cube.toml", "--episodes", "200"])
        .arg("--rerun")
        .arg(&rrd)
        .arg("--records")
        .arg(&jsonl)
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait for the first finished episode line, then interrupt.
    use std::io::BufRead;
    let mut lines = std::io::BufReader::new(child.stdout.take().unwrap()).lines();
    loop {
        let l = lines.next().expect("rollout ended early").unwrap();
        if l.starts_with("episode") {
            break;
        }
    }
    // SAFETY: sending SIGINT to our own child process.
    unsafe {
        libc::kill(child.id() as libc::pid_t, libc::SIGINT);
    }
    let status = child.wait().unwrap();
    assert!(!status.success(), "an interrupted rollout reports failure");
    let s = read_rrd(&rrd).unwrap();
    assert!(s.complete, "no footer after Ctrl-C");
    let (_, steps) = records::read(&jsonl).unwrap();
    assert_eq!(s.rows(paths::ACTION, paths::STEP), steps.len());
    assert!(steps.len() < 200 * 50, "it stopped early");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn an_error_after_the_recording_opened_still_finalises_it() {
    let d = out_dir("error");
    let rrd = d.join("out.rrd");
    // The records file cannot be created: rollout fails after the recorder was opened.
    let out = Command::new(env!("CARGO_BIN_EXE_rollout"))
        .current_dir(repo(""))
        .args(["--scene", "scenes/piper_red_cube.toml", "--episodes", "1"])
        .arg("--rerun")
        .arg(&rrd)
        .arg("--records")
        .arg(d.join("no/such/dir/out.jsonl"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("records file"), "{err}");
    let s = read_rrd(&rrd).unwrap();
    assert!(s.complete && s.has_blueprint, "no footer after an error");
    std::fs::remove_dir_all(&d).ok();
}

/// Runs one seed-100 episode of `scenes/libero_spatial_0.toml` with `policy`, writing
/// `d/out.rrd` and `d/out.jsonl`; returns their paths.
fn record_policy(d: &std::path::Path, policy: &str) -> (std::path::PathBuf, std::path::PathBuf) {
    let (rrd, jsonl) = (d.join("out.rrd"), d.join("out.jsonl"));
    let status = Command::new(env!("CARGO_BIN_EXE_rollout"))
        .current_dir(repo(""))
        .args([
            "--scene",
            "scenes/libero_spatial_0.toml",
            "--episodes",
            "1",
            "--seed",
            "100",
            "--policy",
            policy,
        ])
        .arg("--rerun")
        .arg(&rrd)
        .arg("--records")
        .arg(&jsonl)
        .stdout(std::process::Stdio::null())
        .status()
        .unwrap();
    assert!(status.success(), "rollout with {policy}");
    (rrd, jsonl)
}

/// A PhaseLoRA policy (the committed fine-tune of runs/update_direction): every policy part is
/// in the recording and equals the records: P̂ per query, d_t per adapted layer and its median
/// from the second query on, the heatmap, camera images at every step.
#[test]
fn phaselora_rollout_recording_matches_its_records() {
    let d = out_dir("phaselora");
    let (rrd, jsonl) = record_policy(&d, "runs/update_direction/ft_PhaseLoRA/checkpoint");
    let (meta, steps) = records::read(&jsonl).unwrap();
    assert_eq!(meta.adapter, "phaselora");
    assert_eq!(meta.layers.len(), 28, "4 expert layers x 7 projections");
    let s = read_rrd(&rrd).unwrap();
    assert!(s.complete && s.has_blueprint);
    let n = steps.len();
    let queries: Vec<(usize, &records::StepRecord)> = steps
        .iter()
        .enumerate()
        .filter(|(_, r)| r.query_step)
        .collect();
    assert!(queries.len() >= 5, "{} queries", queries.len());
    assert_eq!(s.rows(&paths::camera("agentview"), paths::STEP), n);
    assert_eq!(s.rows(paths::P_HAT, paths::QUERY), queries.len());
    assert_eq!(s.rows(paths::DT_MEDIAN, paths::QUERY), queries.len() - 1);
    assert_eq!(s.rows(paths::DT_HEATMAP, paths::QUERY), queries.len() - 1);
    for l in &meta.layers {
        assert_eq!(
            s.rows(&paths::dt_layer(l), paths::QUERY),
            queries.len() - 1,
            "{l}"
        );
    }
    let p_hat = &s.entity(paths::P_HAT).unwrap().scalars;
    let last_layer = &s
        .entity(&paths::dt_layer(&meta.layers[27]))
        .unwrap()
        .scalars;
    let median = &s.entity(paths::DT_MEDIAN).unwrap().scalars;
    let mut moved = false;
    for (i, r) in &queries {
        let t = *i as i64;
        assert_eq!(p_hat[&t], vec![r.p_hat.unwrap() as f64], "step {i}");
        if let Some(dt) = &r.d_t {
            assert_eq!(last_layer[&t], vec![dt[27] as f64], "step {i}");
            let want = phaselora::analysis::median(dt).unwrap();
            assert!((median[&t][0] - want).abs() < 1e-6, "step {i}");
            moved |= want > 1e-6;
        } else {
            assert!(!median.contains_key(&t));
        }
    }
    assert!(moved, "PhaseLoRA's update direction moves between queries");
    std::fs::remove_dir_all(&d).ok();
}

/// A static adapter (issue 11's LoRA fine-tune): d_t is logged as 0 from the second query on,
/// the note says why, no per-layer series exist, and the records hold an empty d_t.
#[test]
fn static_lora_policy_logs_zero_d_t_and_says_so() {
    let d = out_dir("lora");
    let (rrd, jsonl) = record_policy(&d, "runs/learned/ft_lora_spatial/checkpoint");
    let (meta, steps) = records::read(&jsonl).unwrap();
    assert_eq!(meta.adapter, "lora");
    assert!(meta.layers.is_empty());
    let queries = steps.iter().filter(|r| r.query_step).count();
    assert!(
        steps
            .iter()
            .filter(|r| r.query_step)
            .skip(1)
            .all(|r| r.d_t == Some(vec![]))
    );
    let s = read_rrd(&rrd).unwrap();
    assert!(s.complete);
    // LoRA has no router: no descriptors, only the zero d_t on both timelines.
    assert!(s.entity(paths::P_HAT).is_none());
    assert_eq!(s.rows(paths::DT_MEDIAN, paths::QUERY), queries - 1);
    let median = &s.entity(paths::DT_MEDIAN).unwrap().scalars;
    assert_eq!(median.len(), queries - 1);
    assert!(median.values().all(|v| v == &vec![0.0]));
    assert!(!s.entities.keys().any(|k| k.starts_with("/dt/layers/")));
    assert_eq!(s.entity(paths::NOTE).unwrap().static_rows, 1);
    std::fs::remove_dir_all(&d).ok();
}

/// `--rerun-spawn` without a `rerun` binary on PATH is a clear error, not a panic.
#[test]
fn spawning_without_a_viewer_binary_is_a_clear_error() {
    let out = Command::new(env!("CARGO_BIN_EXE_rollout"))
        .current_dir(repo(""))
        .env("PATH", "/nonexistent")
        .args([
            "--scene",
            "scenes/piper_red_cube.toml",
            "--episodes",
            "1",
            "--rerun-spawn",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(err.contains("rerun"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

//! The `eval` binary resumes: a rerun with the same output folder skips finished episodes,
//! drops a torn last line (a killed run) and runs only what is missing; episodes in flight on
//! several sub-envs give the records of the one-at-a-time run.

use std::io::Write;
use std::process::Command;

fn eval(out: &std::path::Path, trials: &str) {
    eval_with(out, "libero_object", "0", trials, "1");
}

fn eval_with(out: &std::path::Path, suite: &str, tasks: &str, trials: &str, envs: &str) {
    let st = Command::new(env!("CARGO_BIN_EXE_eval"))
        .args([
            "--suite",
            suite,
            "--tasks",
            tasks,
            "--trials-per-task",
            trials,
        ])
        .args(["--envs", envs])
        .arg("--out")
        .arg(out)
        .status()
        .expect("eval runs");
    assert!(st.success());
}

/// Episode records keyed by (task, init state, seed), without the wall-clock field.
fn records(out: &std::path::Path) -> Vec<(String, serde_json::Value)> {
    let text = std::fs::read_to_string(out.join("episodes.jsonl")).unwrap();
    let mut v: Vec<(String, serde_json::Value)> = text
        .lines()
        .map(|l| {
            let mut r: serde_json::Value = serde_json::from_str(l).unwrap();
            r.as_object_mut().unwrap().remove("seconds");
            let key = format!("{} {} {}", r["task"], r["init_state"], r["seed"]);
            (key, r)
        })
        .collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v
}

#[test]
fn episodes_on_parallel_sub_envs_match_the_serial_run() {
    // Two tasks x two init states on three sub-envs (a sub-env switches task mid-run) against
    // one sub-env: the same records, field for field.
    let base = std::env::temp_dir().join(format!("eval_parallel_{}", std::process::id()));
    let (serial, parallel) = (base.join("serial"), base.join("parallel"));
    let _ = std::fs::remove_dir_all(&base);
    eval_with(&serial, "libero_spatial", "1,3", "2", "1");
    eval_with(&parallel, "libero_spatial", "1,3", "2", "3");
    let (a, b) = (records(&serial), records(&parallel));
    assert_eq!(a.len(), 4);
    assert_eq!(a, b);
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn a_rerun_skips_done_episodes_and_repairs_a_torn_line() {
    let out = std::env::temp_dir().join(format!("eval_resume_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    eval(&out, "1");
    let log = out.join("episodes.jsonl");
    let first = std::fs::read_to_string(&log).unwrap();
    assert_eq!(first.lines().count(), 1);
    // A killed writer leaves a partial record behind.
    let mut f = std::fs::OpenOptions::new().append(true).open(&log).unwrap();
    write!(f, "{{\"task\": 0, \"init_state\": 1, \"se").unwrap();
    drop(f);
    eval(&out, "2");
    let text = std::fs::read_to_string(&log).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 2, "{text}");
    assert_eq!(
        lines[0],
        first.trim_end(),
        "the finished episode is kept as it was"
    );
    let second: serde_json::Value = serde_json::from_str(lines[1]).unwrap();
    assert_eq!(second["init_state"], 1);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["tasks"][0]["episodes"], 2);
    assert!(out.join("summary.md").exists());
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn seeded_layouts_reset_from_the_seed_and_do_not_mix_with_init_states() {
    let out = std::env::temp_dir().join(format!("eval_layouts_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let run = |extra: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_eval"))
            .args([
                "--suite",
                "libero_90",
                "--tasks",
                "0",
                "--trials-per-task",
                "2",
            ])
            .args(["--seeds", "7"])
            .args(extra)
            .arg("--out")
            .arg(&out)
            .output()
            .expect("eval runs")
    };
    assert!(run(&["--seeded-layouts"]).status.success());
    let recs = records(&out);
    let seeds: Vec<u64> = recs
        .iter()
        .map(|(_, r)| r["reset_seed"].as_u64().unwrap())
        .collect();
    assert_eq!(seeds, [7, 8]);
    assert!(recs.iter().all(|(_, r)| r["layout"] == "seeded"));
    let first_positions = |r: &serde_json::Value| r["diagnostics"]["closest_approach"].clone();
    assert_ne!(
        first_positions(&recs[0].1),
        first_positions(&recs[1].1),
        "two seeds, two layouts"
    );
    let mixed = run(&[]);
    assert!(!mixed.status.success());
    let err = String::from_utf8_lossy(&mixed.stderr);
    assert!(err.contains("use another --out"), "{err}");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn replay_of_init_state_zero_reproduces_the_experts_episode_there() {
    // `--policy replay` replays the expert's demonstration from init state 0 blindly: on init
    // state 0 itself it must be that very episode (same success, same step count), elsewhere
    // it is open loop.
    let base = std::env::temp_dir().join(format!("eval_replay_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    let run = |policy: &str, out: &std::path::Path| {
        let st = Command::new(env!("CARGO_BIN_EXE_eval"))
            .args([
                "--suite",
                "libero_spatial",
                "--tasks",
                "1",
                "--trials-per-task",
                "2",
            ])
            .args(["--policy", policy])
            .arg("--out")
            .arg(out)
            .status()
            .expect("eval runs");
        assert!(st.success());
        records(out)
    };
    let expert = run("expert", &base.join("expert"));
    let replay = run("replay", &base.join("replay"));
    assert_eq!(expert[0].1["success"], replay[0].1["success"]);
    assert_eq!(expert[0].1["steps"], replay[0].1["steps"]);
    assert_eq!(expert[0].1["diagnostics"], replay[0].1["diagnostics"]);
    assert!(
        replay[1].1["replay_source"]
            .as_str()
            .unwrap()
            .contains("init state 0")
    );
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn a_camera_policy_on_parallel_sub_envs_matches_the_serial_run() {
    // The committed round-6 LoRA checkpoint (two cameras) on Piper task 0: cameras rendered on
    // demand for the sub-envs that infer, chunks batched; the same records as one at a time.
    let base = std::env::temp_dir().join(format!("eval_policy_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    let ckpt = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/runs/learned/r6/ft_lora/checkpoint"
    );
    let run = |envs: &str, out: &std::path::Path| {
        Command::new(env!("CARGO_BIN_EXE_eval"))
            .args([
                "--suite",
                "piper_real",
                "--tasks",
                "0",
                "--trials-per-task",
                "2",
            ])
            .args(["--scenes", concat!(env!("CARGO_MANIFEST_DIR"), "/scenes")])
            .args(["--policy", ckpt, "--envs", envs])
            .arg("--out")
            .arg(out)
            .output()
            .expect("eval runs")
    };
    let serial = run("1", &base.join("serial"));
    if !serial.status.success() {
        let err = String::from_utf8_lossy(&serial.stderr);
        assert!(err.contains("Vulkan"), "{err}");
        eprintln!("SKIPPED: no Vulkan driver for the cameras");
        return;
    }
    assert!(run("2", &base.join("parallel")).status.success());
    let (a, b) = (
        records(&base.join("serial")),
        records(&base.join("parallel")),
    );
    assert_eq!(a.len(), 2);
    assert_eq!(a, b);
    let _ = std::fs::remove_dir_all(&base);
}

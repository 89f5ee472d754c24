//! The `eval` binary resumes: a rerun with the same output folder skips finished episodes,
//! drops a torn last line (a killed run) and runs only what is missing.

use std::io::Write;
use std::process::Command;

fn eval(out: &std::path::Path, trials: &str) {
    let st = Command::new(env!("CARGO_BIN_EXE_eval"))
        .args([
            "--suite",
            "libero_object",
            "--tasks",
            "0",
            "--trials-per-task",
            trials,
        ])
        .arg("--out")
        .arg(out)
        .status()
        .expect("eval runs");
    assert!(st.success());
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

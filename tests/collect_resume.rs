//! `collect --suite` resumes: killed between committing an episode and logging it, a rerun
//! neither loses nor duplicates an episode, and seeds are never reused.

use phaselora_policy::dataset::EpisodeDataset;
use std::collections::BTreeSet;
use std::process::Command;

fn collect(out: &std::path::Path, per_task: &str) {
    let st = Command::new(env!("CARGO_BIN_EXE_collect"))
        .args([
            // LIBERO-Spatial task 0 (`--tasks 1`: the first task), which the expert solves
            // 9/10 from the fixed states.
            "--suite",
            "libero_spatial",
            "--tasks",
            "1",
            "--max-attempts",
            "6",
        ])
        .args(["--per-task", per_task])
        .arg("--out")
        .arg(out)
        .status()
        .expect("collect runs");
    assert!(st.success());
}

fn progress(out: &std::path::Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(out.join("collect_progress.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

#[test]
fn a_killed_collect_resumes_without_losing_or_duplicating_episodes() {
    let out = std::env::temp_dir().join(format!("collect_resume_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    collect(&out, "1");
    let lines = progress(&out);
    assert_eq!(lines.iter().filter(|l| l["kept"] == true).count(), 1);
    assert_eq!(EpisodeDataset::open(&out).unwrap().episodes.len(), 1);
    // Kill after the commit, before the log line: drop the last (kept) line.
    let text = std::fs::read_to_string(out.join("collect_progress.jsonl")).unwrap();
    let kept_lines: Vec<&str> = text.lines().collect();
    let body = kept_lines[..kept_lines.len() - 1].join("\n");
    std::fs::write(
        out.join("collect_progress.jsonl"),
        if body.is_empty() { body } else { body + "\n" },
    )
    .unwrap();
    // Rerun asking for the same count: the recovered episode counts, nothing new is added.
    collect(&out, "1");
    assert_eq!(EpisodeDataset::open(&out).unwrap().episodes.len(), 1);
    let lines = progress(&out);
    assert_eq!(lines.iter().filter(|l| l["kept"] == true).count(), 1);
    // Ask for more: seeds continue, every kept line has exactly one episode.
    collect(&out, "2");
    let lines = progress(&out);
    let seeds: Vec<u64> = lines.iter().map(|l| l["seed"].as_u64().unwrap()).collect();
    let distinct: BTreeSet<u64> = seeds.iter().copied().collect();
    assert_eq!(distinct.len(), seeds.len(), "a seed was reused: {seeds:?}");
    let kept = lines.iter().filter(|l| l["kept"] == true).count();
    let ds = EpisodeDataset::open(&out).unwrap();
    assert_eq!(ds.episodes.len(), kept);
    assert!(ds.episodes.iter().all(|e| e.header.success));
    // The summary counts every run into the folder.
    let summary = summary(&out);
    assert_eq!(summary["kept"].as_u64(), Some(kept as u64));
    assert_eq!(summary["attempts"].as_u64(), Some(lines.len() as u64));
    let _ = std::fs::remove_dir_all(&out);
}

fn summary(out: &std::path::Path) -> serde_json::Value {
    let text = std::fs::read_to_string(out.join("collect_summary.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

#[test]
fn the_piper_suite_collects_its_four_tasks_from_their_own_scenes() {
    let out = std::env::temp_dir().join(format!("collect_piper_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    // No `--scenes-root`: piper_real's default is `scenes/`.
    let st = Command::new(env!("CARGO_BIN_EXE_collect"))
        .args([
            "--suite",
            "piper_real",
            "--per-task",
            "1",
            "--max-attempts",
            "3",
        ])
        .arg("--out")
        .arg(&out)
        .status()
        .expect("collect runs");
    assert!(st.success());
    let ds = EpisodeDataset::open(&out).unwrap();
    let tasks: BTreeSet<String> = ds
        .episodes
        .iter()
        .map(|e| e.header.meta.task_id.clone())
        .collect();
    assert_eq!(tasks.len(), 4, "{tasks:?}");
    assert!(ds.episodes.iter().all(|e| e.header.success));
    let s = summary(&out);
    assert_eq!(s["suite"], "piper_real");
    assert_eq!(s["tasks"].as_array().map(Vec::len), Some(4));
    assert_eq!(s["kept"].as_u64(), Some(ds.episodes.len() as u64));
    let _ = std::fs::remove_dir_all(&out);
}

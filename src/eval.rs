//! LIBERO's evaluation protocol as the `eval` binary runs it: episode records appended to a
//! JSONL file (crash-safe: one line per finished episode, flushed; a torn last line is ignored
//! and rewritten on resume), and summaries per task and suite (mean +- std of the success
//! rate over seeds) as JSON and Markdown.

use anyhow::{Context, Result};
use serde_json::{Value, json};
use std::collections::{BTreeMap, BTreeSet};
use std::io::Write;
use std::path::{Path, PathBuf};

/// openpi's `num_steps_wait`.
pub const WAIT_STEPS: usize = 10;
/// openpi's `LIBERO_DUMMY_ACTION`, applied during the wait steps.
pub const DUMMY_ACTION: [f32; 7] = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0];

/// LIBERO's per-suite step limits (openpi `examples/libero/main.py`).
pub fn step_limit(suite: &str) -> Option<u32> {
    Some(match suite {
        "libero_spatial" => 220,
        "libero_object" => 280,
        "libero_goal" => 300,
        "libero_10" => 520,
        "libero_90" => 400,
        // The Piper tasks: the scenes' own episode length.
        "piper_real" => 250,
        _ => return None,
    })
}

/// Identity of one episode: `(task id, init state, seed)`.
pub type EpisodeKey = (usize, usize, u64);

/// The JSONL file of finished episodes.
pub struct EpisodeLog {
    path: PathBuf,
    records: Vec<Value>,
}

fn key_of(v: &Value) -> Option<EpisodeKey> {
    Some((
        v.get("task")?.as_u64()? as usize,
        v.get("init_state")?.as_u64()? as usize,
        v.get("seed")?.as_u64()?,
    ))
}

impl EpisodeLog {
    /// Opens (or creates) `dir/episodes.jsonl`; a torn last line (a killed run) is dropped
    /// and the file rewritten without it.
    pub fn open(dir: &Path) -> Result<Self> {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let path = dir.join("episodes.jsonl");
        let mut records = Vec::new();
        let mut torn = false;
        // The good lines' text, kept verbatim when the file is repaired (a parse and
        // re-serialisation would not round-trip every float digit).
        let mut kept = String::new();
        if path.exists() {
            let text = std::fs::read_to_string(&path)
                .with_context(|| format!("reading {}", path.display()))?;
            for (i, line) in text.lines().enumerate() {
                if line.trim().is_empty() {
                    continue;
                }
                match serde_json::from_str::<Value>(line) {
                    Ok(v) if key_of(&v).is_some() => {
                        records.push(v);
                        kept.push_str(line);
                        kept.push('\n');
                    }
                    _ => {
                        eprintln!(
                            "{}:{}: dropping an unreadable (torn) record",
                            path.display(),
                            i + 1
                        );
                        torn = true;
                    }
                }
            }
            if torn || !text.is_empty() && !text.ends_with('\n') {
                let tmp = path.with_extension("jsonl.tmp");
                std::fs::write(&tmp, &kept)?;
                std::fs::rename(&tmp, &path)?;
            }
        }
        Ok(Self { path, records })
    }

    /// Keys of the finished episodes.
    pub fn done(&self) -> BTreeSet<EpisodeKey> {
        self.records.iter().filter_map(key_of).collect()
    }

    /// Appends one record (one line, flushed and synced).
    pub fn append(&mut self, record: Value) -> Result<()> {
        let mut f = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&self.path)
            .with_context(|| format!("opening {}", self.path.display()))?;
        writeln!(f, "{record}")?;
        f.sync_data()?;
        self.records.push(record);
        Ok(())
    }

    /// Every record.
    pub fn records(&self) -> &[Value] {
        &self.records
    }
}

fn mean_std(v: &[f64]) -> (f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let m = v.iter().sum::<f64>() / v.len() as f64;
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64;
    (m, var.sqrt())
}

/// Why a failed episode of the expert missed, from its last phase and diagnostics (a coarse
/// label for the tables; `None` for successes and for policies).
pub fn failure_reason(r: &Value) -> Option<&'static str> {
    if r["success"].as_bool().unwrap_or(false) {
        return None;
    }
    let last = r["expert_last"].as_str()?;
    let d = &r["diagnostics"];
    let phase = last.rsplit(' ').next().unwrap_or("");
    let lift = d["max_lift"].as_f64().unwrap_or(0.0);
    let closed = !d["first_close_step"].is_null();
    let blocked = d["blocked_descent_steps"].as_u64().unwrap_or(0);
    Some(match phase {
        "Unsupported" => "no skill for the step",
        "Pull" => "pulling the drawer, not open in time",
        "Push" => "pushing, not there in time",
        "Turn" => "turning, not there in time",
        "Retreat" | "Release" => "released off the target (slid or rolled)",
        "Carry" | "Lower" | "Lift" => "holding it, not placed in time",
        _ if blocked > 50 => "hand blocked on the way down (collision)",
        _ if !closed => "never got to close on the object",
        _ if lift < 0.03 => "grasp failed (not lifted)",
        _ => "lost the object, re-grasping",
    })
}

/// Per seed: successes, episodes, steps.
type SeedTally = BTreeMap<u64, (u32, u32, u64)>;

/// Summary of records: per task, the success rate per seed, its mean and (population) std
/// over seeds, episodes and mean steps; per suite the mean over tasks of each seed's rate.
/// `missing` lists tasks that were not run and why.
pub fn summarize(records: &[Value], missing: &BTreeMap<usize, (String, String)>) -> Value {
    // task -> seed -> (successes, episodes, steps)
    let mut by: BTreeMap<usize, (String, SeedTally)> = BTreeMap::new();
    for r in records {
        let Some((task, _, seed)) = key_of(r) else {
            continue;
        };
        let name = r["instruction"].as_str().unwrap_or("").to_owned();
        let e = by.entry(task).or_insert((name, BTreeMap::new()));
        let s = e.1.entry(seed).or_default();
        s.0 += r["success"].as_bool().unwrap_or(false) as u32;
        s.1 += 1;
        s.2 += r["steps"].as_u64().unwrap_or(0);
    }
    let mut why: BTreeMap<usize, BTreeMap<&'static str, u32>> = BTreeMap::new();
    for r in records {
        if let (Some((task, _, _)), Some(w)) = (key_of(r), failure_reason(r)) {
            *why.entry(task).or_default().entry(w).or_default() += 1;
        }
    }
    let mut tasks = Vec::new();
    let mut suite_seed: BTreeMap<u64, Vec<f64>> = BTreeMap::new();
    for (task, (instruction, seeds)) in &by {
        let rates: Vec<f64> = seeds
            .values()
            .map(|s| s.0 as f64 / s.1.max(1) as f64)
            .collect();
        for (seed, s) in seeds {
            suite_seed
                .entry(*seed)
                .or_default()
                .push(s.0 as f64 / s.1.max(1) as f64);
        }
        let (m, sd) = mean_std(&rates);
        let episodes: u32 = seeds.values().map(|s| s.1).sum();
        let successes: u32 = seeds.values().map(|s| s.0).sum();
        let steps: u64 = seeds.values().map(|s| s.2).sum();
        tasks.push(json!({
            "task": task, "instruction": instruction, "episodes": episodes,
            "successes": successes, "success_mean": m, "success_std": sd,
            "per_seed": seeds.iter().map(|(k, s)| json!({"seed": k, "successes": s.0, "episodes": s.1})).collect::<Vec<_>>(),
            "mean_steps": steps as f64 / episodes.max(1) as f64,
            "misses": why.get(task).map(|m| {
                let mut v: Vec<(&str, u32)> = m.iter().map(|(k, n)| (*k, *n)).collect();
                v.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(b.0)));
                v.iter().map(|(k, n)| json!({"reason": k, "episodes": n})).collect::<Vec<_>>()
            }).unwrap_or_default(),
        }));
    }
    let seed_means: Vec<f64> = suite_seed
        .values()
        .map(|v| v.iter().sum::<f64>() / v.len() as f64)
        .collect();
    let (m, sd) = mean_std(&seed_means);
    json!({
        "tasks": tasks,
        "missing": missing.iter().map(|(t, (i, why))| json!({"task": t, "instruction": i, "reason": why})).collect::<Vec<_>>(),
        "suite_success_mean": m,
        "suite_success_std": sd,
        "note": "the suite mean is over the tasks that ran; missing tasks are listed, not counted",
    })
}

/// The summary as a Markdown table.
pub fn markdown(title: &str, summary: &Value) -> String {
    let mut s = format!(
        "# {title}\n\n| task | instruction | episodes | success (mean ± std over seeds) | mean steps | misses (why) |\n|---:|---|---:|---:|---:|---|\n"
    );
    let pct = |v: &Value| v.as_f64().map(|x| 100.0 * x).unwrap_or(f64::NAN);
    let mut rows: Vec<(u64, String)> = Vec::new();
    for t in summary["tasks"].as_array().into_iter().flatten() {
        rows.push((
            t["task"].as_u64().unwrap_or(0),
            format!(
                "| {} | {} | {} | {:.1} ± {:.1} % ({}/{}) | {:.0} | {} |\n",
                t["task"],
                t["instruction"].as_str().unwrap_or(""),
                t["episodes"],
                pct(&t["success_mean"]),
                pct(&t["success_std"]),
                t["successes"],
                t["episodes"],
                t["mean_steps"].as_f64().unwrap_or(f64::NAN),
                t["misses"]
                    .as_array()
                    .into_iter()
                    .flatten()
                    .map(|m| format!("{} × {}", m["episodes"], m["reason"].as_str().unwrap_or("")))
                    .collect::<Vec<_>>()
                    .join("; ")
            ),
        ));
    }
    for t in summary["missing"].as_array().into_iter().flatten() {
        rows.push((
            t["task"].as_u64().unwrap_or(0),
            format!(
                "| {} | {} | 0 | not run: {} | | |\n",
                t["task"],
                t["instruction"].as_str().unwrap_or(""),
                t["reason"].as_str().unwrap_or("")
            ),
        ));
    }
    rows.sort_by_key(|r| r.0);
    for (_, r) in rows {
        s.push_str(&r);
    }
    s.push_str(&format!(
        "\nSuite (tasks that ran): {:.1} ± {:.1} %\n",
        pct(&summary["suite_success_mean"]),
        pct(&summary["suite_success_std"])
    ));
    s
}

/// Writes `path` through a temporary file and a rename.
pub fn write_atomic(path: &Path, body: &str) -> Result<()> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, body).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("renaming to {}", path.display()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn torn_last_line_is_dropped_and_done_keys_survive() {
        let dir = std::env::temp_dir().join(format!("eval_log_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut log = EpisodeLog::open(&dir).expect("open");
        log.append(json!({"task": 1, "init_state": 2, "seed": 0, "success": true, "steps": 10}))
            .expect("append");
        // A killed writer leaves half a line.
        let p = dir.join("episodes.jsonl");
        let mut f = std::fs::OpenOptions::new()
            .append(true)
            .open(&p)
            .expect("f");
        write!(f, "{{\"task\": 1, \"init_st").expect("w");
        drop(f);
        let log = EpisodeLog::open(&dir).expect("reopen");
        assert_eq!(log.done().into_iter().collect::<Vec<_>>(), vec![(1, 2, 0)]);
        let text = std::fs::read_to_string(&p).expect("read");
        assert_eq!(text.lines().count(), 1);
        let s = summarize(log.records(), &BTreeMap::new());
        assert_eq!(s["tasks"][0]["successes"], 1);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn summary_means_and_stds_over_seeds() {
        let r = |seed: u64, k: usize, ok: bool| json!({"task": 0, "init_state": k, "seed": seed, "success": ok, "steps": 5});
        let recs = vec![r(0, 0, true), r(0, 1, true), r(1, 0, true), r(1, 1, false)];
        let s = summarize(&recs, &BTreeMap::new());
        assert!((s["tasks"][0]["success_mean"].as_f64().unwrap() - 0.75).abs() < 1e-12);
        assert!((s["tasks"][0]["success_std"].as_f64().unwrap() - 0.25).abs() < 1e-12);
        let md = markdown("t", &s);
        assert!(md.contains("75.0 ± 25.0 % (3/4)"), "{md}");
    }

    #[test]
    fn misses_are_labelled_from_the_last_phase_and_diagnostics() {
        let r = |ok: bool, last: &str, d: Value| json!({"task": 0, "init_state": 0, "seed": 0, "success": ok, "steps": 9, "expert_last": last, "diagnostics": d});
        let none = json!({"max_lift": 0.0, "first_close_step": null, "blocked_descent_steps": 0});
        assert_eq!(
            failure_reason(&r(true, "step 0 Retreat", none.clone())),
            None
        );
        assert_eq!(
            failure_reason(&r(false, "step 0 Retreat", none.clone())),
            Some("released off the target (slid or rolled)")
        );
        let blocked =
            json!({"max_lift": 0.0, "first_close_step": null, "blocked_descent_steps": 80});
        assert_eq!(
            failure_reason(&r(false, "step 1 Descend", blocked.clone())),
            Some("hand blocked on the way down (collision)")
        );
        // Policies have no expert phase: no label.
        assert_eq!(failure_reason(&json!({"success": false})), None);
        let s = summarize(&[r(false, "step 1 Descend", blocked)], &BTreeMap::new());
        assert_eq!(s["tasks"][0]["misses"][0]["episodes"], 1);
        assert!(markdown("t", &s).contains("1 × hand blocked"));
    }
}

//! `collect --suite`: goal-driven expert demonstrations for every task of a LIBERO suite, kept
//! only when successful, resumable.
//!
//! Seeds are tried in order (`seed`, `seed + 1`, ...) per task until `per_task` successful
//! episodes exist. Every attempt is appended to `collect_progress.jsonl` in the dataset folder
//! (`{"task": name, "seed": s, "kept": bool}`) right after its episode folder is committed
//! (the dataset writer renames a finished temp folder atomically). A killed run therefore
//! leaves at most one committed episode whose progress line is missing; on resume that case is
//! detected (more kept episodes of the task in the dataset than kept lines) and the line is
//! written, so nothing is lost or duplicated; an episode in flight is simply redone.

use crate::demo::to_policy_images;
use crate::libero_scenes::scene_path;
use anyhow::{Context, Result};
use phaselora_gym::Env;
use phaselora_policy::dataset::{EpisodeDataset, EpisodeMeta, EpisodeWriter, StepRecord};
use phaselora_sim::TabletopEnv;
use phaselora_sim::expert::GoalExpert;
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

/// The suite name of the paper's four Piper tasks (`scenes/piper_real/`).
pub const PIPER_SUITE: &str = "piper_real";

/// What a suite collection did.
#[derive(Debug, Default, Clone, PartialEq, Eq)]
pub struct CollectReport {
    /// Episodes recorded and kept in this run.
    pub kept: u32,
    /// Failed episodes dropped in this run.
    pub dropped: u32,
    /// Tasks skipped because the expert has no skill for their goal (name, reason).
    pub skipped: Vec<(String, String)>,
    /// Per task, over this run and the earlier runs into the same folder.
    pub tasks: Vec<TaskTally>,
}

/// Kept episodes and attempts of one task, all runs into the dataset folder together.
#[derive(Debug, Default, Clone, PartialEq, Eq)]
pub struct TaskTally {
    /// Task (scene) name.
    pub task: String,
    /// Successful episodes in the dataset.
    pub kept: u32,
    /// Episodes played (kept + dropped).
    pub attempts: u32,
}

/// Options of [`collect_suite`].
#[derive(Clone)]
pub struct SuiteOptions<'a> {
    /// Scenes root (`scenes/libero`).
    pub scenes: &'a Path,
    /// Suite name.
    pub suite: &'a str,
    /// Successful episodes wanted per task.
    pub per_task: u32,
    /// First seed.
    pub seed: u64,
    /// Attempts per task at most (stops a task the expert cannot solve).
    pub max_attempts: u32,
    /// Only the first `tasks` tasks (tests); `None`: all.
    pub tasks: Option<usize>,
    /// Expert action noise (0: off).
    pub noise: f32,
    /// Camera renderer (both cameras into the episodes); `None`: no images.
    pub renderer: Option<crate::demo::Renderers>,
}

fn progress(out: &Path) -> Result<Vec<Value>> {
    let path = out.join("collect_progress.jsonl");
    if !path.exists() {
        return Ok(Vec::new());
    }
    let text = std::fs::read_to_string(&path)?;
    Ok(text
        .lines()
        .filter_map(|l| serde_json::from_str::<Value>(l).ok())
        .collect())
}

fn append(out: &Path, v: Value) -> Result<()> {
    let path = out.join("collect_progress.jsonl");
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&path)
        .with_context(|| format!("opening {}", path.display()))?;
    writeln!(f, "{v}")?;
    f.sync_data()?;
    Ok(())
}

/// Collects (or resumes collecting) a suite into the dataset folder `out`.
pub fn collect_suite(out: &Path, o: &SuiteOptions<'_>) -> Result<CollectReport> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let n = std::fs::read_dir(o.scenes.join(o.suite))
        .with_context(|| format!("{}", o.scenes.join(o.suite).display()))?
        .filter(|e| {
            e.as_ref()
                .is_ok_and(|e| e.path().extension().is_some_and(|x| x == "toml"))
        })
        .count();
    let n = o.tasks.map_or(n, |t| t.min(n));
    // Kept episodes per task in the dataset itself.
    let mut in_dataset: BTreeMap<String, u32> = BTreeMap::new();
    if out.join("collect_progress.jsonl").exists() {
        let ds = EpisodeDataset::open(out)?;
        for e in &ds.episodes {
            *in_dataset.entry(e.header.meta.task_id.clone()).or_default() += 1;
        }
    }
    let lines = progress(out)?;
    let mut report = CollectReport::default();
    let bar = indicatif::ProgressBar::new(n as u64 * o.per_task as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} kept episodes, {elapsed} elapsed, ETA {eta} {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    for id in 0..n {
        let path = scene_path(o.scenes, o.suite, id)?;
        let mut env = TabletopEnv::from_file(&path)?;
        if let Some(r) = &o.renderer {
            env.set_renderer(r.boxed());
        }
        let scene = env.scene().clone();
        let name = scene.spec.name.clone();
        if let Err(e) = GoalExpert::for_scene(&scene.spec) {
            report.skipped.push((name, e.to_string()));
            bar.inc(o.per_task as u64);
            continue;
        }
        let mine: Vec<&Value> = lines
            .iter()
            .filter(|l| l["task"] == name.as_str())
            .collect();
        let mut attempts = mine.len() as u32;
        let mut kept = mine.iter().filter(|l| l["kept"] == true).count() as u32;
        let have = in_dataset.get(&name).copied().unwrap_or(0);
        if have > kept {
            // Killed between committing an episode and logging it: that attempt was kept.
            append(
                out,
                json!({"task": name, "seed": o.seed + attempts as u64, "kept": true, "recovered": true}),
            )?;
            attempts += 1;
            kept += 1;
        }
        bar.set_message(name.clone());
        bar.inc(kept.min(o.per_task) as u64);
        while kept < o.per_task && attempts < o.max_attempts {
            let seed = o.seed + attempts as u64;
            let (mut obs, _) = env.reset(Some(seed), None)?;
            let mut expert = GoalExpert::for_scene(&scene.spec)?.with_noise(o.noise, seed);
            let limit = scene.spec.max_episode_steps;
            let mut steps = Vec::new();
            let mut success = false;
            for _ in 0..limit {
                let action = expert.act(env.world().expect("reset"));
                let step = env.step(&action)?;
                steps.push(StepRecord {
                    images: to_policy_images(std::mem::take(&mut obs.images)),
                    state: obs.state_vector(),
                    action,
                    gripper: action[6],
                });
                obs = step.obs;
                if step.terminated {
                    success = true;
                    break;
                }
            }
            attempts += 1;
            if success {
                let meta = EpisodeMeta {
                    instruction: scene.spec.instruction.clone(),
                    task_id: name.clone(),
                    suite: scene.spec.suite.clone(),
                };
                let mut w = EpisodeWriter::create(out, meta)?;
                for s in steps {
                    w.push_step(s)?;
                }
                w.finish(true)?;
                kept += 1;
                report.kept += 1;
                bar.inc(1);
            } else {
                report.dropped += 1;
            }
            append(out, json!({"task": name, "seed": seed, "kept": success}))?;
        }
        // A task the expert cannot fill within `max_attempts` leaves its share of the bar.
        bar.inc(o.per_task.saturating_sub(kept) as u64);
        report.tasks.push(TaskTally {
            task: name,
            kept,
            attempts,
        });
    }
    bar.finish_and_clear();
    write_summary(out, o, &report)?;
    Ok(report)
}

/// `collect_summary.json` in the dataset folder: per task, kept episodes and attempts over all
/// runs into the folder (written to a temp file, then renamed).
fn write_summary(out: &Path, o: &SuiteOptions<'_>, report: &CollectReport) -> Result<()> {
    let tasks: Vec<Value> = report
        .tasks
        .iter()
        .map(|t| json!({"task": t.task, "kept": t.kept, "attempts": t.attempts, "dropped": t.attempts - t.kept}))
        .collect();
    let skipped: Vec<Value> = report
        .skipped
        .iter()
        .map(|(t, why)| json!({"task": t, "reason": why}))
        .collect();
    let v = json!({
        "suite": o.suite,
        "per_task": o.per_task,
        "first_seed": o.seed,
        "max_attempts": o.max_attempts,
        "noise": o.noise,
        "images": o.renderer.is_some(),
        "kept": report.tasks.iter().map(|t| t.kept).sum::<u32>(),
        "attempts": report.tasks.iter().map(|t| t.attempts).sum::<u32>(),
        "tasks": tasks,
        "skipped": skipped,
    });
    let path = out.join("collect_summary.json");
    let tmp = out.join("collect_summary.json.tmp");
    std::fs::write(&tmp, serde_json::to_string_pretty(&v)? + "\n")
        .with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, &path).with_context(|| format!("renaming to {}", path.display()))?;
    Ok(())
}

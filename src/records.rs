//! Per-step rollout records (JSONL), written by `rollout --records` and read by `analyze`.
//!
//! The first line of a file is a [`RunMeta`] (`"type": "meta"`); every other line is one
//! control step ([`StepRecord`], `"type": "step"`).

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};

/// What the file is about.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunMeta {
    /// Label of the policy in tables (default: its adapter kind, or `scripted`).
    pub label: String,
    /// Suite the scene belongs to (`spatial`, `object`, `goal`, `10`, or the scene name).
    pub suite: String,
    /// Scene name.
    pub scene: String,
    /// Checkpoint folder, if a policy ran.
    pub policy: Option<String>,
    /// Adapter kind (`phaselora`, `scalar_gate`, `lora`...), `none`, or `scripted`.
    pub adapter: String,
    /// Names of the descriptor-dependent layers, in the order of [`StepRecord::d_t`].
    pub layers: Vec<String>,
    /// Actions executed per policy query.
    pub execute_steps: usize,
}

/// One control step.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct StepRecord {
    /// Episode index within the run.
    pub episode: u32,
    /// Episode seed.
    pub seed: u64,
    /// Control step within the episode (0-based).
    pub step: u32,
    /// Index within the episode of the policy query whose chunk supplied this step's action.
    pub query: Option<u32>,
    /// Whether that query was issued at this step.
    pub query_step: bool,
    /// P̂ of the query issued at this step.
    pub p_hat: Option<f32>,
    /// Ê of the query issued at this step.
    pub e_hat: Option<f32>,
    /// d_t per layer of the query issued at this step against the previous query (absent at
    /// the first query; empty for static adapters, whose d_t is 0).
    pub d_t: Option<Vec<f32>>,
    /// Commanded gripper action.
    pub gripper: f32,
    /// Simulator events of the step (`grasp:obj`, `release:obj`, `place:obj@target`,
    /// `gripper_close`, `gripper_open`...).
    pub events: Vec<String>,
    /// Goal reached after the step.
    pub success: bool,
}

#[derive(Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
enum Line {
    Meta(RunMeta),
    Step(StepRecord),
}

/// A JSONL writer that writes to `PATH.tmp` and renames on [`RecordWriter::finish`].
pub struct RecordWriter {
    out: std::io::BufWriter<std::fs::File>,
    tmp: PathBuf,
    path: PathBuf,
}

impl RecordWriter {
    /// Creates the file and writes the meta line.
    pub fn create(path: &Path, meta: &RunMeta) -> Result<Self> {
        let tmp = path.with_extension("jsonl.tmp");
        let f = std::fs::File::create(&tmp)
            .with_context(|| format!("creating records file {}", tmp.display()))?;
        let mut w = Self {
            out: std::io::BufWriter::new(f),
            tmp,
            path: path.to_owned(),
        };
        w.line(&Line::Meta(meta.clone()))?;
        Ok(w)
    }

    fn line(&mut self, l: &Line) -> Result<()> {
        serde_json::to_writer(&mut self.out, l)?;
        self.out.write_all(b"\n")?;
        Ok(())
    }

    /// Appends a step.
    pub fn step(&mut self, r: &StepRecord) -> Result<()> {
        self.line(&Line::Step(r.clone()))
    }

    /// Flushes and moves the file into place.
    pub fn finish(mut self) -> Result<()> {
        self.out.flush()?;
        std::fs::rename(&self.tmp, &self.path)
            .with_context(|| format!("renaming {} into place", self.tmp.display()))
    }
}

/// Reads a records file: its meta line and steps, in order.
pub fn read(path: &Path) -> Result<(RunMeta, Vec<StepRecord>)> {
    let f = std::fs::File::open(path)
        .with_context(|| format!("opening records file {}", path.display()))?;
    let mut meta = None;
    let mut steps = Vec::new();
    for (i, line) in std::io::BufReader::new(f).lines().enumerate() {
        let line = line.with_context(|| format!("{}: reading line {}", path.display(), i + 1))?;
        if line.trim().is_empty() {
            continue;
        }
        let l: Line = serde_json::from_str(&line).with_context(|| {
            format!(
                "{} line {}: not a meta or step record",
                path.display(),
                i + 1
            )
        })?;
        match l {
            Line::Meta(m) if meta.is_none() && steps.is_empty() => meta = Some(m),
            Line::Meta(_) => bail!("{} line {}: a second meta record", path.display(), i + 1),
            Line::Step(s) => {
                if meta.is_none() {
                    bail!(
                        "{} line {}: step before the meta record",
                        path.display(),
                        i + 1
                    );
                }
                steps.push(s);
            }
        }
    }
    let meta = meta.with_context(|| format!("{}: empty records file", path.display()))?;
    Ok((meta, steps))
}

/// The suite of a scene name: `libero_spatial_3` -> `spatial`, `libero_10_2` -> `10`, other
/// names stay as they are.
pub fn suite_of(scene: &str) -> String {
    let Some(rest) = scene.strip_prefix("libero_") else {
        return scene.to_owned();
    };
    let mut parts: Vec<&str> = rest.split('_').collect();
    if parts.len() > 1
        && parts
            .last()
            .is_some_and(|p| p.chars().all(|c| c.is_ascii_digit()))
    {
        parts.pop();
    }
    parts.join("_")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn suites_from_scene_names() {
        assert_eq!(suite_of("libero_spatial_0"), "spatial");
        assert_eq!(suite_of("libero_10_3"), "10");
        assert_eq!(suite_of("libero_object_12"), "object");
        assert_eq!(suite_of("piper_red_cube"), "piper_red_cube");
    }

    #[test]
    fn records_round_trip_and_bad_lines_name_the_line() {
        let dir = std::env::temp_dir().join(format!("phaselora_records_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("r.jsonl");
        let meta = RunMeta {
            label: "phaselora".into(),
            suite: "spatial".into(),
            scene: "libero_spatial_0".into(),
            policy: None,
            adapter: "phaselora".into(),
            layers: vec!["layer_00.q".into()],
            execute_steps: 5,
        };
        let step = StepRecord {
            episode: 1,
            query: Some(0),
            query_step: true,
            p_hat: Some(0.5),
            d_t: Some(vec![0.25]),
            events: vec!["gripper_close".into()],
            ..StepRecord::default()
        };
        let mut w = RecordWriter::create(&path, &meta).unwrap();
        w.step(&step).unwrap();
        w.finish().unwrap();
        let (m, s) = read(&path).unwrap();
        assert_eq!(m, meta);
        assert_eq!(s, vec![step]);
        std::fs::write(&path, "{\"type\":\"step\"}\n").unwrap();
        let e = format!("{:#}", read(&path).unwrap_err());
        assert!(e.contains("line 1"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }
}

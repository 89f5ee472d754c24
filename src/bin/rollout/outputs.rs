//! The optional outputs of `rollout`: a Rerun recording and per-step JSONL records.

use crate::args::Args;
use anyhow::Result;
use phaselora::records::{RecordWriter, RunMeta, suite_of};
use phaselora_viz::{DirectionInfo, Recorder, RecordingOptions, Sink};

/// What the rollout writes besides its stdout report.
pub struct Outputs {
    pub recorder: Option<Recorder>,
    pub records: Option<RecordWriter>,
}

/// What the outputs need to know about the actor.
pub struct ActorMeta {
    pub direction: DirectionInfo,
    pub adapter: String,
    pub layers: Vec<String>,
    pub execute_steps: usize,
}

impl Outputs {
    /// Opens the sinks the arguments ask for.
    pub fn open(
        args: &Args,
        scene: &phaselora_sim::Scene,
        who: &str,
        meta: ActorMeta,
    ) -> Result<Self> {
        let sink = match (&args.rerun, args.rerun_spawn, &args.rerun_connect) {
            (Some(p), _, _) => Some(Sink::File(p.clone())),
            (None, true, _) => Some(Sink::Spawn),
            (None, false, Some(url)) => Some(Sink::Connect(url.clone())),
            _ => None,
        };
        let recorder = match &sink {
            Some(s) => Some(Recorder::new(
                &RecordingOptions {
                    application_id: "phaselora_rollout".into(),
                    recording_name: format!("{} with the {who}", scene.spec.name),
                    cameras: scene.spec.cameras.iter().map(|c| c.name.clone()).collect(),
                    direction: meta.direction,
                },
                s,
            )?),
            None => None,
        };
        let records = match &args.records {
            Some(path) => Some(RecordWriter::create(
                path,
                &RunMeta {
                    label: args.label.clone().unwrap_or_else(|| meta.adapter.clone()),
                    suite: args
                        .records_suite
                        .clone()
                        .or_else(|| args.suite.clone())
                        .unwrap_or_else(|| suite_of(&scene.spec.name)),
                    scene: scene.spec.name.clone(),
                    policy: args.policy.as_ref().map(|p| p.display().to_string()),
                    adapter: meta.adapter,
                    layers: meta.layers,
                    execute_steps: meta.execute_steps,
                },
            )?),
            None => None,
        };
        Ok(Self { recorder, records })
    }

    /// Writes the recording's footer and flushes the records (also after an error).
    pub fn finish(&mut self) -> Result<()> {
        if let Some(r) = self.recorder.take() {
            r.finish()?;
        }
        if let Some(r) = self.records.take() {
            r.finish()?;
        }
        Ok(())
    }
}

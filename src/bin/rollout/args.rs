//! Command-line arguments of `rollout`.

use clap::Parser;
use std::path::PathBuf;

/// Roll out a tabletop scene with the scripted expert, an open-loop replay or a trained policy.
///
/// Each episode resets the scene with seed `seed + episode` (object placements are sampled
/// from the scene's init regions; with `--init-state K` episode e starts from the scene's fixed
/// initial state K + e instead, LIBERO's `set_init_state`, preceded by LIBERO's 10 wait steps),
/// then drives the scene's robot with 7-D OSC_POSE delta actions until the goal holds (success)
/// or the scene's step limit is reached. With `--policy`, the policy predicts 10-action chunks
/// and the first 5 of each are executed (openpi's `replan_steps`); its router descriptors P̂, Ê
/// are reported per episode.
///
/// Recording: `--rerun out.rrd` writes a Rerun recording (cameras, 3D scene, action, gripper,
/// P̂/Ê, per-layer update-direction distance d_t, simulator events; the viewer layout follows
/// the paper's Fig. 3); `--rerun-spawn` streams to a viewer started from the `rerun` binary on
/// PATH; `--rerun-connect URL` to a running one. `--records out.jsonl` writes one JSON line per
/// control step for `analyze`. Ctrl-C stops at the next step and finalises both files.
#[derive(Parser, Debug)]
#[command(version, about, long_about = None)]
pub struct Args {
    /// Scene file (TOML, see scenes/README.md); default scenes/libero_spatial_0.toml.
    #[arg(long, conflicts_with_all = ["suite", "task"])]
    pub scene: Option<PathBuf>,
    /// LIBERO suite (libero_spatial, libero_object, libero_goal, libero_10, libero_90), with
    /// `--task`: runs scenes/libero/<suite>/<task>_*.toml.
    #[arg(long, requires = "task")]
    pub suite: Option<String>,
    /// Task id within `--suite` (LIBERO's order).
    #[arg(long, requires = "suite")]
    pub task: Option<usize>,
    /// Print every LIBERO task (suite, id, instruction) and exit.
    #[arg(long)]
    pub list_tasks: bool,
    /// Start episode e from the scene's fixed initial state K + e (LIBERO scenes: 50 states).
    #[arg(long)]
    pub init_state: Option<usize>,
    /// Replay a JSON list of 7-D actions after LIBERO's 10 wait steps, printing one JSON line
    /// per step (action, joints, fingers, robot0_eef_pos / robot0_eef_quat, object poses).
    #[arg(long)]
    pub replay: Option<PathBuf>,
    /// Number of episodes.
    #[arg(long, default_value_t = 5)]
    pub episodes: u32,
    /// Seed of the first episode.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// A checkpoint folder written by `train pretrain`/`train finetune`; default: the scripted expert.
    #[arg(long)]
    pub policy: Option<PathBuf>,
    /// Device for the policy (`cpu`, or `cuda`/`wgpu` when built with those features).
    #[arg(long, default_value = "cpu")]
    pub device: String,
    /// Print one JSON object per episode instead of a table (with per-episode diagnostics:
    /// max lift, gripper flips, closest approach, final distances, orientation drift, hover share).
    #[arg(long)]
    pub json: bool,
    /// Serve the policy with P̂, Ê ~ U(0, 1) per chunk instead of its router (the public code's
    /// eval-time random-descriptor variant; PhaseLoRA-family or scalar-gate checkpoints). The
    /// JSON output's `descriptors` field labels the variant.
    #[arg(long)]
    pub random_eval_descriptors: bool,
    /// Open-loop replay instead of the expert: the actions of one recorded episode (a seed of
    /// the expert on this scene, or a dataset episode folder) applied blindly to every episode.
    #[arg(long, value_name = "SEED|EPISODE_DIR", conflicts_with = "policy")]
    pub replay_demo: Option<String>,
    /// Scale of the policy's initial flow noise per chunk (1 = sampling, as the paper; 0 =
    /// every chunk starts from the same point).
    #[arg(long, default_value_t = 1.0)]
    pub noise_scale: f32,
    /// Temporal ensembling of chunks (ACT, Zhao et al. 2023), off by default (the paper executes
    /// the first 5 actions of each chunk, no ensembling): query the policy at every step and
    /// execute the weighted mean of every live chunk's prediction for this step, weight
    /// `exp(-M * i)` for the i-th oldest chunk (ACT: M = 0.01 with 100-step chunks). Costs one
    /// inference per step instead of one per 5.
    #[arg(long, value_name = "M")]
    pub temporal_ensemble: Option<f32>,
    /// Write a Rerun recording to this `.rrd` file.
    #[arg(long, value_name = "OUT.rrd")]
    pub rerun: Option<PathBuf>,
    /// Stream the recording to a Rerun viewer spawned from the `rerun` binary on PATH.
    #[arg(long, conflicts_with_all = ["rerun", "rerun_connect"])]
    pub rerun_spawn: bool,
    /// Stream the recording to a running viewer (e.g. `rerun+http://127.0.0.1:9876/proxy`).
    #[arg(long, value_name = "URL", conflicts_with = "rerun")]
    pub rerun_connect: Option<String>,
    /// Write per-step records (JSONL: step, query, per-layer d_t, P̂, Ê, events) for `analyze`.
    #[arg(long, value_name = "OUT.jsonl")]
    pub records: Option<PathBuf>,
    /// Label of this policy in the records (default: its adapter kind, or `scripted`).
    #[arg(long)]
    pub label: Option<String>,
    /// Suite of the scene in the records (default: `--suite`, else from the scene name,
    /// `libero_spatial_0` -> `spatial`).
    #[arg(long)]
    pub records_suite: Option<String>,
}

impl Args {
    /// True when any Rerun sink is requested.
    pub fn recording(&self) -> bool {
        self.rerun.is_some() || self.rerun_spawn || self.rerun_connect.is_some()
    }
}

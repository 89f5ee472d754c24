//! `bench_sim --expert`: episodes per minute of the goal-driven expert on LIBERO-Spatial with
//! LIBERO's protocol (reset to a fixed initial state, 10 wait steps, then the expert every
//! step until the goal holds or the 220-step limit), one env on one thread, no cameras.
//! Each run plays the same episodes (every task x `--expert-states` initial states); the
//! median over `--runs` runs is reported, with the success count (identical in every run:
//! the simulation is deterministic).

use crate::{Args, median};
use anyhow::{Context, Result};
use phaselora::eval::{DUMMY_ACTION, WAIT_STEPS, step_limit};
use phaselora::libero_scenes::scene_path;
use phaselora_gym::{Env, Info, InfoValue};
use phaselora_sim::TabletopEnv;
use phaselora_sim::expert::GoalExpert;
use std::path::Path;
use std::time::Instant;

const SUITE: &str = "libero_spatial";

/// One run: every task x `states` initial states; returns (episodes, successes, control
/// steps, seconds).
fn run_once(scenes: &Path, states: usize) -> Result<(usize, usize, u64, f64)> {
    let limit = step_limit(SUITE).context("step limit")?;
    let (mut episodes, mut successes, mut steps) = (0, 0, 0u64);
    let t = Instant::now();
    for task in 0..10 {
        let path = scene_path(scenes, SUITE, task)?;
        let mut env = TabletopEnv::from_file(&path)?;
        let spec = env.scene().spec.clone();
        for k in 0..states {
            let mut opts = Info::new();
            opts.insert("init_state".into(), InfoValue::Int(k as i64));
            env.reset(Some(0), Some(&opts))?;
            for _ in 0..WAIT_STEPS {
                env.step(&DUMMY_ACTION)?;
            }
            let mut expert = GoalExpert::for_scene(&spec)?;
            for _ in 0..limit {
                let a = expert.act(env.world().context("reset")?);
                steps += 1;
                if env.step(&a)?.terminated {
                    successes += 1;
                    break;
                }
            }
            episodes += 1;
        }
    }
    Ok((episodes, successes, steps, t.elapsed().as_secs_f64()))
}

pub(crate) fn bench(args: &Args) -> Result<()> {
    let mut per_min = Vec::new();
    let mut steps_per_s = Vec::new();
    let mut last = (0, 0);
    for run in 0..args.runs {
        let (n, ok, steps, secs) = run_once(&args.libero_scenes, args.expert_states)?;
        per_min.push(n as f64 * 60.0 / secs);
        steps_per_s.push(steps as f64 / secs);
        last = (n, ok);
        eprintln!(
            "run {run}: {n} episodes ({ok} successes, {steps} expert steps) in {secs:.1} s: {:.1} episodes/min",
            per_min[run]
        );
    }
    let (e, s) = (median(per_min), median(steps_per_s));
    println!(
        "expert on {SUITE}: {} episodes per run ({} successes), {} runs, median {e:.1} episodes/min, {s:.1} control steps/s",
        last.0, last.1, args.runs
    );
    println!(
        "{}",
        serde_json::json!({
            "bench": "expert", "suite": SUITE, "runs": args.runs,
            "episodes_per_run": last.0, "successes": last.1,
            "episodes_per_minute": e, "control_steps_per_s": s
        })
    );
    Ok(())
}

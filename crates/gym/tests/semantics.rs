//! Gymnasium semantics of the wrappers and the vector env, on a tiny deterministic toy env.

use phaselora_gym::wrappers::{ClipAction, TimeLimit};
use phaselora_gym::{AutoresetMode, BoxSpace, Env, Info, InfoValue, Space, Step, VecEnv};
use rand::{Rng, SeedableRng, rngs::StdRng};

/// A 1-D random walk: the state moves by the action plus seeded noise; terminated once |x| > 3.
#[derive(Clone)]
struct Walk {
    x: f64,
    rng: StdRng,
    action_space: Space,
    obs_space: Space,
}

#[derive(Debug, thiserror::Error)]
#[error("bad action")]
struct BadAction;

impl Walk {
    fn new() -> Self {
        Self {
            x: 0.0,
            rng: StdRng::seed_from_u64(0),
            action_space: Space::Box(BoxSpace::uniform(-1.0, 1.0, vec![1]).unwrap()),
            obs_space: Space::Box(
                BoxSpace::uniform(f32::NEG_INFINITY, f32::INFINITY, vec![1]).unwrap(),
            ),
        }
    }
}

impl Env for Walk {
    type Obs = f64;
    type Error = BadAction;
    fn reset(&mut self, seed: Option<u64>, _: Option<&Info>) -> Result<(f64, Info), BadAction> {
        if let Some(s) = seed {
            self.rng = StdRng::seed_from_u64(s);
        }
        self.x = self.rng.random_range(-0.5..0.5);
        Ok((self.x, Info::new()))
    }
    fn step(&mut self, action: &[f32]) -> Result<Step<f64>, BadAction> {
        if !action[0].is_finite() {
            return Err(BadAction);
        }
        self.x += action[0] as f64 + self.rng.random_range(-0.1..0.1);
        let mut info = Info::new();
        info.insert("action".into(), InfoValue::Float(action[0] as f64));
        Ok(Step {
            obs: self.x,
            reward: -self.x.abs(),
            terminated: self.x.abs() > 3.0,
            truncated: false,
            info,
        })
    }
    fn action_space(&self) -> &Space {
        &self.action_space
    }
    fn observation_space(&self) -> &Space {
        &self.obs_space
    }
}

#[test]
fn same_seed_same_episode_and_none_continues_the_generator() {
    let mut a = Walk::new();
    let mut b = Walk::new();
    let (oa, _) = a.reset(Some(5), None).unwrap();
    let (ob, _) = b.reset(Some(5), None).unwrap();
    assert_eq!(oa.to_bits(), ob.to_bits());
    let (oa2, _) = a.reset(None, None).unwrap();
    assert_ne!(
        oa.to_bits(),
        oa2.to_bits(),
        "reset(None) must continue, not re-seed"
    );
    let (ob2, _) = b.reset(None, None).unwrap();
    assert_eq!(oa2.to_bits(), ob2.to_bits());
}

#[test]
fn time_limit_truncates_on_the_last_step_only() {
    let mut env = TimeLimit::new(Walk::new(), 3);
    env.reset(Some(0), None).unwrap();
    assert!(!env.step(&[0.0]).unwrap().truncated);
    assert!(!env.step(&[0.0]).unwrap().truncated);
    let last = env.step(&[0.0]).unwrap();
    assert!(last.truncated && !last.terminated);
    env.reset(None, None).unwrap();
    assert_eq!(env.elapsed_steps(), 0);
    assert!(!env.step(&[0.0]).unwrap().truncated);
}

#[test]
fn clip_action_clips_and_reports() {
    let mut env = ClipAction::new(Walk::new());
    env.reset(Some(0), None).unwrap();
    let s = env.step(&[5.0]).unwrap();
    assert_eq!(s.info["action"], InfoValue::Float(1.0));
    assert_eq!(s.info["action_clipped"], InfoValue::Bool(true));
    let s = env.step(&[0.25]).unwrap();
    assert_eq!(s.info["action_clipped"], InfoValue::Bool(false));
    assert!(
        env.step(&[f32::NAN]).is_err(),
        "non-finite actions reach the env's own check"
    );
}

fn run_vec(threads: usize, mode: AutoresetMode) -> Vec<u64> {
    let envs = (0..5).map(|_| TimeLimit::new(Walk::new(), 7)).collect();
    let mut v = VecEnv::new(envs, threads, mode).unwrap();
    let (obs, _) = v.reset(Some(11)).unwrap();
    let mut trace: Vec<u64> = obs.iter().map(|o| o.to_bits()).collect();
    for t in 0..40 {
        let actions: Vec<Vec<f32>> = (0..5)
            .map(|i| vec![((t * 7 + i * 3) % 5) as f32 * 0.5 - 1.0])
            .collect();
        let s = v.step(&actions).unwrap();
        trace.extend(s.obs.iter().map(|o| o.to_bits()));
        trace.extend(s.rewards.iter().map(|r| r.to_bits()));
        trace.extend(s.terminated.iter().chain(&s.truncated).map(|&b| b as u64));
    }
    trace
}

#[test]
fn vec_env_is_identical_for_any_thread_count() {
    for mode in [AutoresetMode::NextStep, AutoresetMode::SameStep] {
        assert_eq!(run_vec(1, mode), run_vec(2, mode));
        assert_eq!(run_vec(1, mode), run_vec(3, mode));
    }
}

#[test]
fn next_step_autoreset_ignores_the_action_after_an_episode_ends() {
    let envs = vec![TimeLimit::new(Walk::new(), 2)];
    let mut v = VecEnv::new(envs, 1, AutoresetMode::NextStep).unwrap();
    v.reset(Some(1)).unwrap();
    assert!(!v.step(&[vec![0.0]]).unwrap().truncated[0]);
    let end = v.step(&[vec![0.0]]).unwrap();
    assert!(end.truncated[0]);
    // The next step resets: reward 0, flags false, and the (invalid) action is not applied.
    let reset = v.step(&[vec![f32::NAN]]).unwrap();
    assert_eq!(reset.rewards[0], 0.0);
    assert!(!reset.truncated[0] && !reset.terminated[0]);
    assert!(!reset.infos[0].contains_key("action"));
}

#[test]
fn same_step_autoreset_returns_the_final_observation() {
    let envs = vec![TimeLimit::new(Walk::new(), 2)];
    let mut v = VecEnv::new(envs, 1, AutoresetMode::SameStep).unwrap();
    v.reset(Some(1)).unwrap();
    let first = v.step(&[vec![0.5]]).unwrap();
    assert!(first.final_obs[0].is_none());
    let end = v.step(&[vec![0.5]]).unwrap();
    assert!(end.truncated[0]);
    let final_obs = end.final_obs[0].expect("final observation");
    assert_ne!(final_obs.to_bits(), end.obs[0].to_bits());
    assert!(
        end.obs[0].abs() <= 0.5,
        "obs is the new episode's first observation"
    );
}

#[test]
fn vec_env_rejects_wrong_action_count_and_names_failing_env() {
    let mut v = VecEnv::new(vec![Walk::new(), Walk::new()], 1, AutoresetMode::NextStep).unwrap();
    v.reset(Some(0)).unwrap();
    assert!(matches!(
        v.step(&[vec![0.0]]),
        Err(phaselora_gym::VecEnvError::ActionCount {
            expected: 2,
            got: 1
        })
    ));
    match v.step(&[vec![0.0], vec![f32::NAN]]) {
        Err(phaselora_gym::VecEnvError::Env { index: 1, .. }) => {}
        other => panic!("expected env 1 to fail, got {:?}", other.map(|s| s.obs)),
    }
}

#[test]
fn masked_steps_touch_only_the_given_envs_and_match_single_envs() {
    // Sub-env i, reset with seed 10 + i and stepped only on the steps where it gets an action,
    // must follow exactly the trajectory of a lone env driven the same way, for any thread count.
    let schedule = |i: usize, t: usize| !(t + i).is_multiple_of(3);
    let run = |threads: usize| {
        let mut v = VecEnv::new(vec![Walk::new(); 3], threads, AutoresetMode::NextStep).unwrap();
        for i in 0..3 {
            v.reset_at(i, Some(10 + i as u64), None).unwrap();
        }
        let mut obs = vec![Vec::new(); 3];
        for t in 0..12 {
            let actions: Vec<Option<Vec<f32>>> = (0..3)
                .map(|i| schedule(i, t).then(|| vec![0.1 * i as f32 - 0.05]))
                .collect();
            let steps = v.step_masked(&actions).unwrap();
            for (i, s) in steps.into_iter().enumerate() {
                assert_eq!(s.is_some(), schedule(i, t), "env {i} step {t}");
                if let Some(s) = s {
                    obs[i].push(s.obs.to_bits());
                }
            }
        }
        obs
    };
    let one = run(1);
    assert_eq!(one, run(3), "thread count changed a trajectory");
    for (i, got) in one.iter().enumerate() {
        let mut e = Walk::new();
        e.reset(Some(10 + i as u64), None).unwrap();
        let want: Vec<u64> = (0..12)
            .filter(|&t| schedule(i, t))
            .map(|_| e.step(&[0.1 * i as f32 - 0.05]).unwrap().obs.to_bits())
            .collect();
        assert_eq!(got, &want, "env {i}");
    }
    let mut v = VecEnv::new(vec![Walk::new(); 2], 1, AutoresetMode::NextStep).unwrap();
    assert!(matches!(
        v.reset_at(2, None, None),
        Err(phaselora_gym::VecEnvError::Index { index: 2, len: 2 })
    ));
    assert!(matches!(
        v.step_masked(&[None]),
        Err(phaselora_gym::VecEnvError::ActionCount { .. })
    ));
    v.reset_at(0, Some(0), None).unwrap();
    match v.step_masked(&[None, Some(vec![f32::NAN])]) {
        Err(phaselora_gym::VecEnvError::Env { index: 1, .. }) => {}
        other => panic!("expected env 1 to fail, got {:?}", other.is_ok()),
    }
}

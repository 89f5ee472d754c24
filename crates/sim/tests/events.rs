//! Grasp / release / place events from simulator contacts, checked against the scripted expert,
//! whose gripper closes in its `Close` phase and opens in its `Release` phase.

use phaselora_gym::{Env, Info};
use phaselora_sim::scripted::{Phase, PickPlace};
use phaselora_sim::{Observation, TabletopEnv};

fn env(scene: &str, seed: u64) -> (TabletopEnv, Observation) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(scene);
    let mut env = TabletopEnv::from_file(path).expect("scene loads");
    let (obs, _) = env.reset(Some(seed), None).expect("reset");
    (env, obs)
}

/// One step of a scripted episode: the expert's phase when it chose the action, the commanded
/// gripper, and the labels the env reported.
struct Rec {
    phase: Phase,
    gripper: f32,
    events: Vec<String>,
    held: String,
    info: Info,
}

/// Runs the expert through Retreat (past the goal's `terminated`, which may come before the
/// release) and `extra` more steps.
fn scripted(scene: &str, seed: u64, extra: usize) -> Vec<Rec> {
    let (mut env, mut obs) = env(scene, seed);
    let mut expert = PickPlace::for_scene(&env.scene().spec).unwrap();
    let mut out = Vec::new();
    let mut after = 0;
    while out.len() < 400 && after < extra {
        let a = expert.act(&obs);
        // The phase of this action (`phase()` reports the last action's).
        let phase = expert.phase();
        let s = env.step(&a).unwrap();
        obs = s.obs;
        let text = |k: &str| match s.info.get(k) {
            Some(phaselora_gym::InfoValue::Text(t)) => t.clone(),
            other => panic!("info[{k}] missing or not text: {other:?}"),
        };
        let events = text("events")
            .split_whitespace()
            .map(str::to_owned)
            .collect();
        let held = text("held_object");
        if expert.phase() == Phase::Retreat {
            after += 1;
        }
        out.push(Rec {
            phase,
            gripper: a[6],
            events,
            held,
            info: s.info,
        });
    }
    out
}

fn steps_with(recs: &[Rec], prefix: &str) -> Vec<usize> {
    recs.iter()
        .enumerate()
        .filter(|(_, r)| r.events.iter().any(|e| e.starts_with(prefix)))
        .map(|(i, _)| i)
        .collect()
}

#[test]
fn scripted_pick_place_gives_one_grasp_release_place_in_the_right_phases() {
    for (scene, object, target) in [
        (
            "scenes/libero_spatial_0.toml",
            "akita_black_bowl_1",
            "plate_1",
        ),
        ("scenes/piper_red_cube.toml", "", ""),
    ] {
        for seed in [0u64, 1] {
            let recs = scripted(scene, seed, 40);
            let close_cmd: Vec<usize> = (1..recs.len())
                .filter(|&i| recs[i].gripper > 0.0 && recs[i - 1].gripper <= 0.0)
                .collect();
            let open_cmd: Vec<usize> = (1..recs.len())
                .filter(|&i| recs[i].gripper < 0.0 && recs[i - 1].gripper >= 0.0)
                .collect();
            assert_eq!(close_cmd.len(), 1, "{scene} seed {seed}");
            assert_eq!(open_cmd.len(), 1, "{scene} seed {seed}");
            // Gripper-command transitions are exactly the expert's.
            assert_eq!(steps_with(&recs, "gripper_close"), close_cmd);
            assert_eq!(steps_with(&recs, "gripper_open"), open_cmd);
            assert_eq!(recs[close_cmd[0]].phase, Phase::Close);
            assert_eq!(recs[open_cmd[0]].phase, Phase::Release);

            let grasp = steps_with(&recs, "grasp:");
            let release = steps_with(&recs, "release:");
            let place = steps_with(&recs, "place:");
            assert_eq!(grasp.len(), 1, "{scene} seed {seed}: grasps at {grasp:?}");
            assert_eq!(
                release.len(),
                1,
                "{scene} seed {seed}: releases at {release:?}"
            );
            assert_eq!(place.len(), 1, "{scene} seed {seed}: places at {place:?}");
            assert!(steps_with(&recs, "drop:").is_empty());
            let (g, r, p) = (grasp[0], release[0], place[0]);
            // The grasp needs the fingers closed and the object off the table: after the close
            // command, during Close or early Lift.
            assert!(g > close_cmd[0], "{scene} seed {seed}: grasp {g}");
            assert!(
                matches!(recs[g].phase, Phase::Close | Phase::Lift),
                "{scene} seed {seed}: grasp in {:?}",
                recs[g].phase
            );
            // Release after the open command, while the fingers open: the command needs 8 steps
            // for its full swing, and the squeezed fingers keep contact until the commanded
            // opening passes the object's width (13 steps measured on libero_spatial_0).
            assert!(
                r >= open_cmd[0] && r <= open_cmd[0] + 16,
                "{scene} seed {seed}: release {r}, open command {}, place {p}, grasp {g}, phases around: {:?}",
                open_cmd[0],
                recs[r.saturating_sub(3)..(r + 3).min(recs.len())]
                    .iter()
                    .map(|x| (x.phase, x.gripper, x.events.clone()))
                    .collect::<Vec<_>>()
            );
            assert!(p >= r, "place {p} before release {r}");
            // Held in between, not outside.
            assert!(recs[g..r].iter().all(|x| !x.held.is_empty()));
            assert!(recs[..g].iter().all(|x| x.held.is_empty()));
            assert!(recs[r..].iter().all(|x| x.held.is_empty()));
            if !object.is_empty() {
                assert_eq!(recs[g].events, vec![format!("grasp:{object}")]);
                assert!(
                    recs[p].events.contains(&format!("place:{object}@{target}")),
                    "{:?}",
                    recs[p].events
                );
            }
            // The flags agree with the text.
            let flag = |i: usize, k: &str| recs[i].info.get(k).and_then(|v| v.as_bool());
            assert_eq!(flag(g, "event_grasp"), Some(true));
            assert_eq!(flag(r, "event_release"), Some(true));
            assert_eq!(flag(p, "event_place"), Some(true));
            assert_eq!(flag(0, "event_grasp"), Some(false));
        }
    }
}

#[test]
fn closing_on_air_is_no_grasp_and_lifting_nothing_is_no_release() {
    let (mut env, _) = env("scenes/libero_spatial_0.toml", 0);
    let mut kinds = Vec::new();
    for i in 0..40 {
        let g = if i < 20 { 1.0 } else { -1.0 };
        let s = env.step(&[0.0, 0.0, 0.3, 0.0, 0.0, 0.0, g]).unwrap();
        if let Some(phaselora_gym::InfoValue::Text(t)) = s.info.get("events") {
            kinds.extend(t.split_whitespace().map(str::to_owned));
        }
    }
    assert_eq!(kinds, vec!["gripper_close", "gripper_open"]);
}

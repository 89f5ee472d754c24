//! A synthetic rollout recorded to an `.rrd`, read back with the decoder and ChunkStore: the
//! entity paths exist, row counts match the steps and queries, values round-trip, the footer
//! and the blueprint are there.

use phaselora_viz::{
    DirectionInfo, MeshData, Pose, QueryData, Recorder, RecordingOptions, Sink, StepData, paths,
    read_rrd,
};

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("phaselora_viz_{}_{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join("out.rrd")
}

fn cube(name: &str) -> MeshData {
    MeshData {
        name: name.to_owned(),
        vertices: vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        triangles: vec![[0, 1, 2]],
        color: [1.0, 0.0, 0.0],
    }
}

/// 2 episodes x 12 steps, a query every 5 steps (3 per episode), 2 layers.
fn record(path: &std::path::Path, direction: DirectionInfo) -> (usize, usize) {
    let layers = match &direction {
        DirectionInfo::Layers { layers, .. } => layers.len(),
        _ => 0,
    };
    let mut r = Recorder::new(
        &RecordingOptions {
            application_id: "test".into(),
            recording_name: "synthetic".into(),
            cameras: vec!["agentview".into()],
            direction,
        },
        &Sink::File(path.to_owned()),
    )
    .unwrap();
    r.log_scene(&[cube("table/0"), cube("objects/cube/0")])
        .unwrap();
    let image = vec![7u8; 4 * 3 * 3];
    let (mut steps, mut queries) = (0, 0);
    for ep in 0..2u32 {
        r.begin_episode(ep, 100 + ep as u64).unwrap();
        for s in 0..12 {
            if s % 5 == 0 {
                let d: Vec<f32> = (0..layers).map(|l| 0.01 * (s + l) as f32).collect();
                r.log_query(&QueryData {
                    p_hat: Some(0.25),
                    e_hat: Some(0.5),
                    d_t: (s > 0).then_some(d.as_slice()),
                })
                .unwrap();
                queries += 1;
            }
            let poses = [Pose {
                translation: [s as f32, 0.0, 0.0],
                rotation: [0.0, 0.0, 0.0, 1.0],
            }; 2];
            let events = if s == 3 {
                vec!["gripper_close".to_owned(), "grasp:cube".to_owned()]
            } else {
                vec![]
            };
            r.log_step(&StepData {
                images: vec![("agentview", 4, 3, &image)],
                poses: &poses,
                action: [0.1, 0.2, 0.3, 0.0, 0.0, 0.0, s as f32 / 10.0],
                ee: Some(poses[0]),
                gripper_internal: 0.5,
                gripper_opening: 0.02,
                events: &events,
                held: (s > 3).then_some("cube"),
                phase: None,
            })
            .unwrap();
            steps += 1;
        }
    }
    r.finish().unwrap();
    (steps, queries)
}

#[test]
fn phaselora_recording_reads_back() {
    let path = tmp("phase");
    let layers = vec!["layer_00.q".to_owned(), "layer_00.v".to_owned()];
    let (steps, queries) = record(
        &path,
        DirectionInfo::Layers {
            adapter: "phaselora".into(),
            layers: layers.clone(),
        },
    );
    let s = read_rrd(&path).unwrap();
    assert!(s.complete, "no footer");
    assert!(s.has_blueprint);
    assert_eq!(steps, 24);
    assert_eq!(queries, 6);
    assert_eq!(s.rows(paths::ACTION, paths::STEP), steps);
    assert_eq!(s.rows(&paths::camera("agentview"), paths::STEP), steps);
    let cube_path = paths::shape("objects/cube/0");
    assert_eq!(cube_path, "world/objects/cube/0");
    assert_eq!(s.rows(&cube_path, paths::STEP), steps);
    assert_eq!(s.entity(&cube_path).unwrap().static_rows, 1);
    assert_eq!(s.rows(paths::EE, paths::STEP), steps);
    // Policy rows carry both timelines; step rows only `step`.
    assert_eq!(s.rows(paths::P_HAT, paths::QUERY), queries);
    assert_eq!(s.rows(paths::P_HAT, paths::STEP), queries);
    assert_eq!(s.rows(paths::ACTION, paths::QUERY), 0);
    // d_t from the second query of each episode on.
    for l in &layers {
        assert_eq!(s.rows(&paths::dt_layer(l), paths::QUERY), queries - 2);
    }
    assert_eq!(s.rows(paths::DT_MEDIAN, paths::QUERY), queries - 2);
    assert_eq!(s.rows(paths::DT_HEATMAP, paths::QUERY), queries - 2);
    // Values round-trip: the action at step 13 (episode 1, s = 1), d_t of layer 1 at step 10
    // (episode 0, s = 10: 0.01 * 11), the median (0.01 * 10.5).
    let action = &s.entity(paths::ACTION).unwrap().scalars[&13];
    assert_eq!(action.len(), 7);
    assert!((action[6] - 0.1).abs() < 1e-6, "{action:?}");
    let d = &s.entity(&paths::dt_layer(&layers[1])).unwrap().scalars[&10];
    assert!((d[0] - 0.11).abs() < 1e-6, "{d:?}");
    let m = &s.entity(paths::DT_MEDIAN).unwrap().scalars[&10];
    assert!((m[0] - 0.105).abs() < 1e-6, "{m:?}");
    // Events: text log (2 per episode + the episode starts), markers, lanes.
    assert_eq!(s.rows(paths::EVENT_LOG, paths::STEP), 2 * 2 + 2);
    assert_eq!(s.rows(&paths::dt_event("grasp"), paths::STEP), 2);
    assert_eq!(s.rows(&paths::lane("gripper"), paths::STEP), 2);
    // held: "nothing held" at each episode start, "holding cube" at s = 4, back at the next start.
    assert_eq!(s.rows(&paths::lane("held"), paths::STEP), 2 + 2);
    std::fs::remove_file(&path).ok();
}

#[test]
fn static_adapter_logs_zero_and_scripted_logs_no_policy_parts() {
    let path = tmp("static");
    let (_, queries) = record(
        &path,
        DirectionInfo::Static {
            adapter: "lora".into(),
        },
    );
    let s = read_rrd(&path).unwrap();
    assert_eq!(s.rows(paths::DT_MEDIAN, paths::QUERY), queries - 2);
    assert!(
        s.entity(paths::DT_MEDIAN)
            .unwrap()
            .scalars
            .values()
            .all(|v| v == &vec![0.0])
    );
    assert!(s.entity(paths::NOTE).is_some());
    std::fs::remove_file(&path).ok();

    let path = tmp("scripted");
    record(&path, DirectionInfo::NoPolicy);
    let s = read_rrd(&path).unwrap();
    assert!(s.complete);
    assert!(s.entity(paths::DT_MEDIAN).is_none());
    assert!(s.entity(&paths::dt_event("grasp")).is_none());
    assert_eq!(s.rows(paths::ACTION, paths::STEP), 24);
    std::fs::remove_file(&path).ok();
}

#[test]
fn dropping_without_finish_still_writes_the_footer_and_bad_data_is_an_error() {
    let path = tmp("drop");
    {
        let mut r = Recorder::new(
            &RecordingOptions {
                application_id: "test".into(),
                recording_name: "dropped".into(),
                cameras: vec![],
                direction: DirectionInfo::NoPolicy,
            },
            &Sink::File(path.clone()),
        )
        .unwrap();
        let dup = r
            .log_scene(&[cube("table/0"), cube("table/0")])
            .unwrap_err();
        assert!(dup.to_string().contains("world/table/0"), "{dup}");
        r.begin_episode(0, 0).unwrap();
        let err = r
            .log_step(&StepData {
                images: vec![("agentview", 4, 4, &[0u8; 5])],
                ..StepData::default()
            })
            .unwrap_err();
        assert!(err.to_string().contains("agentview"), "{err}");
        // Dropped here, as on an error path.
    }
    let s = read_rrd(&path).unwrap();
    assert!(s.complete);
    std::fs::remove_file(&path).ok();
}

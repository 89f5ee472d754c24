//! A synthetic demonstration generator, so pretraining and fine-tuning run end to end without
//! the simulator.
//!
//! Scene: a dark `size × size` image with a red and a blue square at random places and a white
//! cursor (the "end effector"). The instruction names the goal colour; the action moves the
//! cursor towards that square: `xyz = clip(gain · (goal − cursor))`, a small instruction-dependent
//! rotation, and the gripper closes (+1) once the cursor is within `0.08` of the goal. Every
//! action is a deterministic function of the image and the instruction.

use super::format::{EpisodeMeta, EpisodeWriter, RgbImage, StepRecord};
use crate::error::Result;
use crate::util::rng::SeededRng;
use std::path::Path;

/// Parameters of the synthetic dataset.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct SynthConfig {
    /// Number of episodes.
    pub episodes: usize,
    /// Steps per episode.
    pub steps: usize,
    /// Image side in pixels.
    pub image_size: u32,
    /// Camera names (each renders the same scene; names containing `wrist` get a zoomed view).
    pub cameras: Vec<String>,
    /// Seed.
    pub seed: u64,
    /// Suite name written into each episode.
    pub suite: String,
}

impl Default for SynthConfig {
    fn default() -> Self {
        Self {
            episodes: 16,
            steps: 40,
            image_size: 32,
            cameras: vec!["base".into(), "wrist".into()],
            seed: 0,
            suite: "synthetic".into(),
        }
    }
}

const COLOURS: [(&str, [u8; 3]); 2] = [("red", [230, 40, 40]), ("blue", [40, 60, 230])];

fn draw_square(img: &mut [u8], size: u32, cx: f32, cy: f32, half: f32, rgb: [u8; 3]) {
    let s = size as f32;
    for y in 0..size {
        for x in 0..size {
            let (px, py) = ((x as f32 + 0.5) / s, (y as f32 + 0.5) / s);
            if (px - cx).abs() <= half && (py - cy).abs() <= half {
                let i = ((y * size + x) * 3) as usize;
                img[i..i + 3].copy_from_slice(&rgb);
            }
        }
    }
}

/// Renders the scene; `zoom` > 1 magnifies around the cursor (wrist-like view).
fn render(size: u32, squares: &[(f32, f32, [u8; 3])], cursor: (f32, f32), zoom: f32) -> RgbImage {
    let mut data = vec![20u8; (size * size * 3) as usize];
    let map = |x: f32, y: f32| {
        if zoom == 1.0 {
            (x, y)
        } else {
            ((x - cursor.0) * zoom + 0.5, (y - cursor.1) * zoom + 0.5)
        }
    };
    for &(x, y, c) in squares {
        let (mx, my) = map(x, y);
        draw_square(&mut data, size, mx, my, 0.09 * zoom, c);
    }
    let (mx, my) = map(cursor.0, cursor.1);
    draw_square(
        &mut data,
        size,
        mx,
        my,
        0.04 * zoom.min(2.0),
        [250, 250, 250],
    );
    RgbImage {
        width: size,
        height: size,
        data,
    }
}

/// The scripted expert action for a cursor and goal.
pub fn expert_action(cursor: (f32, f32), goal: (f32, f32), goal_index: usize) -> [f32; 7] {
    let dx = (2.5 * (goal.0 - cursor.0)).clamp(-0.3, 0.3);
    let dy = (2.5 * (goal.1 - cursor.1)).clamp(-0.3, 0.3);
    let near = ((goal.0 - cursor.0).powi(2) + (goal.1 - cursor.1).powi(2)).sqrt() < 0.08;
    let rot = if goal_index == 0 { 0.1 } else { -0.1 };
    [dx, dy, 0.0, rot, 0.0, 0.0, if near { 1.0 } else { -1.0 }]
}

/// Writes `cfg.episodes` synthetic episodes into `dir`; returns the episode folders.
pub fn generate(dir: impl AsRef<Path>, cfg: &SynthConfig) -> Result<Vec<std::path::PathBuf>> {
    let mut rng = SeededRng::new(cfg.seed);
    let mut out = Vec::new();
    for _ in 0..cfg.episodes {
        let goal_index = rng.below(2);
        let mut squares = Vec::new();
        for (_, rgb) in COLOURS.iter() {
            squares.push((
                rng.uniform_range(0.15, 0.85),
                rng.uniform_range(0.15, 0.85),
                *rgb,
            ));
        }
        let goal = (squares[goal_index].0, squares[goal_index].1);
        let mut cursor = (rng.uniform_range(0.1, 0.9), rng.uniform_range(0.1, 0.9));
        let meta = EpisodeMeta {
            instruction: format!("move to the {} square", COLOURS[goal_index].0),
            task_id: format!("reach_{}", COLOURS[goal_index].0),
            suite: cfg.suite.clone(),
        };
        let mut w = EpisodeWriter::create(&dir, meta)?;
        let mut success = false;
        for _ in 0..cfg.steps {
            let action = expert_action(cursor, goal, goal_index);
            let images = cfg
                .cameras
                .iter()
                .map(|n| {
                    let zoom = if n.contains("wrist") { 2.0 } else { 1.0 };
                    (n.clone(), render(cfg.image_size, &squares, cursor, zoom))
                })
                .collect();
            w.push_step(StepRecord {
                images,
                state: vec![cursor.0, cursor.1, action[6]],
                action,
                gripper: action[6],
            })?;
            success |= action[6] > 0.0;
            cursor.0 = (cursor.0 + 0.25 * action[0]).clamp(0.0, 1.0);
            cursor.1 = (cursor.1 + 0.25 * action[1]).clamp(0.0, 1.0);
        }
        out.push(w.finish(success)?);
    }
    Ok(out)
}

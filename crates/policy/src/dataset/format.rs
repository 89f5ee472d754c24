//! On-disk episode format, version 1, and its crash-safe writer.
//!
//! A dataset is a folder of episode folders `ep_000000`, `ep_000001`, … Each holds
//! `episode.json` ([`EpisodeHeader`]) and `steps.bin`: `num_steps` fixed-size little-endian
//! records, each `state (state_dim × f32) | action (7 × f32) | gripper (f32) | images`, the images
//! raw RGB8 row-major in the camera order of the header. An episode is written into a hidden
//! `.tmp-…` folder and renamed into place by [`EpisodeWriter::finish`], so a crash never leaves a
//! partly written episode where readers look.

use crate::error::{PolicyError, Result};
use serde::{Deserialize, Serialize};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Version of the episode format written by this crate.
pub const FORMAT_VERSION: u32 = 1;
/// Value of [`EpisodeHeader::format`].
pub const FORMAT_NAME: &str = "phaselora-episode";

/// An RGB8 image, row-major, 3 bytes per pixel.
#[derive(Clone, Debug, PartialEq)]
pub struct RgbImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height * 3` bytes.
    pub data: Vec<u8>,
}

/// One control step of a demonstration.
#[derive(Clone, Debug, PartialEq)]
pub struct StepRecord {
    /// Named camera views, same names and sizes at every step of an episode.
    pub images: Vec<(String, RgbImage)>,
    /// Proprioceptive state (any fixed length per episode).
    pub state: Vec<f32>,
    /// 7-D action `[dx, dy, dz, drx, dry, drz, gripper]` as executed.
    pub action: [f32; 7],
    /// Gripper command `g_t` (−1 open … +1 close); used by the weak targets (normally `action[6]`).
    pub gripper: f32,
}

/// Per-episode metadata given when an episode is created.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct EpisodeMeta {
    /// Language instruction.
    pub instruction: String,
    /// Task identifier (e.g. `spatial/3`).
    pub task_id: String,
    /// Suite name (may be empty).
    #[serde(default)]
    pub suite: String,
}

/// A camera of an episode.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct CameraInfo {
    /// Camera name (views whose name contains `wrist` are not crop-augmented).
    pub name: String,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
}

/// Contents of `episode.json`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct EpisodeHeader {
    /// Always [`FORMAT_NAME`].
    pub format: String,
    /// Format version ([`FORMAT_VERSION`]).
    pub version: u32,
    /// Metadata given at creation.
    #[serde(flatten)]
    pub meta: EpisodeMeta,
    /// Whether the demonstration succeeded.
    pub success: bool,
    /// Number of step records in `steps.bin`.
    pub num_steps: usize,
    /// Length of the state vector.
    pub state_dim: usize,
    /// Cameras in record order.
    pub cameras: Vec<CameraInfo>,
}

impl EpisodeHeader {
    /// Bytes of one step record.
    pub fn step_bytes(&self) -> usize {
        4 * (self.state_dim + 8)
            + self
                .cameras
                .iter()
                .map(|c| c.width as usize * c.height as usize * 3)
                .sum::<usize>()
    }
}

/// Writes one episode; nothing is visible to readers until [`finish`](Self::finish).
pub struct EpisodeWriter {
    root: PathBuf,
    tmp: PathBuf,
    meta: EpisodeMeta,
    out: Option<BufWriter<std::fs::File>>,
    cameras: Option<Vec<CameraInfo>>,
    state_dim: usize,
    num_steps: usize,
}

impl EpisodeWriter {
    /// Starts an episode in dataset folder `dir` (created if missing).
    pub fn create(dir: impl AsRef<Path>, meta: EpisodeMeta) -> Result<Self> {
        let root = dir.as_ref().to_path_buf();
        std::fs::create_dir_all(&root).map_err(|e| PolicyError::io(&root, e))?;
        let tmp = crate::util::fsutil::temp_sibling(&root.join("episode"));
        std::fs::create_dir(&tmp).map_err(|e| PolicyError::io(&tmp, e))?;
        let file = tmp.join("steps.bin");
        let f = std::fs::File::create(&file).map_err(|e| PolicyError::io(&file, e))?;
        Ok(Self {
            root,
            tmp,
            meta,
            out: Some(BufWriter::new(f)),
            cameras: None,
            state_dim: 0,
            num_steps: 0,
        })
    }

    /// Appends a step. The first step fixes the cameras and state length of the episode.
    pub fn push_step(&mut self, step: StepRecord) -> Result<()> {
        let cams: Vec<CameraInfo> = step
            .images
            .iter()
            .map(|(n, im)| CameraInfo {
                name: n.clone(),
                width: im.width,
                height: im.height,
            })
            .collect();
        for (n, im) in &step.images {
            if im.data.len() != im.width as usize * im.height as usize * 3 {
                return Err(PolicyError::dataset(
                    &self.tmp,
                    format!(
                        "step {}: image `{n}` has {} bytes, expected {}x{}x3",
                        self.num_steps,
                        im.data.len(),
                        im.width,
                        im.height
                    ),
                ));
            }
        }
        match &self.cameras {
            None => {
                self.cameras = Some(cams);
                self.state_dim = step.state.len();
            }
            Some(c) => {
                if *c != cams || step.state.len() != self.state_dim {
                    return Err(PolicyError::dataset(
                        &self.tmp,
                        format!(
                            "step {}: cameras or state length differ from step 0",
                            self.num_steps
                        ),
                    ));
                }
            }
        }
        let path = self.tmp.join("steps.bin");
        let out = self.out.as_mut().expect("writer open until finish");
        let mut buf = Vec::with_capacity(4 * (step.state.len() + 8));
        for v in step
            .state
            .iter()
            .chain(step.action.iter())
            .chain([step.gripper].iter())
        {
            buf.extend_from_slice(&v.to_le_bytes());
        }
        out.write_all(&buf).map_err(|e| PolicyError::io(&path, e))?;
        for (_, im) in &step.images {
            out.write_all(&im.data)
                .map_err(|e| PolicyError::io(&path, e))?;
        }
        self.num_steps += 1;
        Ok(())
    }

    /// Number of steps pushed so far.
    pub fn len(&self) -> usize {
        self.num_steps
    }

    /// Whether no step was pushed yet.
    pub fn is_empty(&self) -> bool {
        self.num_steps == 0
    }

    /// Commits the episode atomically and returns its final folder.
    pub fn finish(mut self, success: bool) -> Result<PathBuf> {
        let path = self.tmp.join("steps.bin");
        let out = self.out.take().expect("writer open until finish");
        let f = out
            .into_inner()
            .map_err(|e| PolicyError::io(&path, e.into_error()))?;
        f.sync_all().map_err(|e| PolicyError::io(&path, e))?;
        let header = EpisodeHeader {
            format: FORMAT_NAME.into(),
            version: FORMAT_VERSION,
            meta: self.meta.clone(),
            success,
            num_steps: self.num_steps,
            state_dim: self.state_dim,
            cameras: self.cameras.clone().unwrap_or_default(),
        };
        crate::util::fsutil::write_json_atomic(&self.tmp.join("episode.json"), &header)?;
        // Allocate the next free index; a concurrent writer that wins the name makes rename fail
        // (non-empty target), and we move on to the next index.
        let mut index = next_episode_index(&self.root)?;
        loop {
            let target = self.root.join(format!("ep_{index:06}"));
            if !target.exists() {
                match std::fs::rename(&self.tmp, &target) {
                    Ok(()) => return Ok(target),
                    Err(e) if target.exists() => {
                        let _ = e;
                    }
                    Err(e) => return Err(PolicyError::io(&target, e)),
                }
            }
            index += 1;
        }
    }
}

impl Drop for EpisodeWriter {
    fn drop(&mut self) {
        // An unfinished episode is abandoned: remove its hidden temp folder.
        if self.out.is_some() {
            self.out = None;
            let _ = std::fs::remove_dir_all(&self.tmp);
        }
    }
}

/// Index after the largest `ep_NNNNNN` in `root`.
fn next_episode_index(root: &Path) -> Result<usize> {
    let mut next = 0;
    for entry in std::fs::read_dir(root).map_err(|e| PolicyError::io(root, e))? {
        let entry = entry.map_err(|e| PolicyError::io(root, e))?;
        if let Some(i) = entry
            .file_name()
            .to_str()
            .and_then(|n| n.strip_prefix("ep_"))
            .and_then(|n| n.parse::<usize>().ok())
        {
            next = next.max(i + 1);
        }
    }
    Ok(next)
}

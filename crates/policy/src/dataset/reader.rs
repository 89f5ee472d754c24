//! Lazy reader and validator of episode datasets (format in [`super::format`]).

use super::format::{EpisodeHeader, FORMAT_NAME, FORMAT_VERSION, RgbImage, StepRecord};
use crate::error::{PolicyError, Result};
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

/// One committed episode: its folder and parsed header.
#[derive(Clone, Debug)]
pub struct EpisodeInfo {
    /// Episode folder.
    pub dir: PathBuf,
    /// Parsed `episode.json`.
    pub header: EpisodeHeader,
}

/// The low-dimensional part of an episode (no images), read in one pass.
#[derive(Clone, Debug)]
pub struct EpisodeSignals {
    /// Executed actions.
    pub actions: Vec<[f32; 7]>,
    /// Gripper commands.
    pub gripper: Vec<f32>,
    /// States.
    pub states: Vec<Vec<f32>>,
}

/// A dataset opened lazily: headers are parsed at open, step records are read on demand.
#[derive(Clone, Debug)]
pub struct EpisodeDataset {
    /// Dataset folder.
    pub root: PathBuf,
    /// Committed episodes, sorted by folder name.
    pub episodes: Vec<EpisodeInfo>,
    /// Hidden temp folders of unfinished writers (ignored).
    pub ignored_temp: Vec<PathBuf>,
}

fn read_header(dir: &Path) -> Result<EpisodeHeader> {
    let path = dir.join("episode.json");
    let header: EpisodeHeader = crate::util::fsutil::read_json(&path)?;
    if header.format != FORMAT_NAME {
        return Err(PolicyError::dataset(
            &path,
            format!(
                "field `format` is `{}`, expected `{FORMAT_NAME}`",
                header.format
            ),
        ));
    }
    if header.version != FORMAT_VERSION {
        return Err(PolicyError::dataset(
            &path,
            format!(
                "field `version` is {}, this reader supports {FORMAT_VERSION}",
                header.version
            ),
        ));
    }
    let bin = dir.join("steps.bin");
    let len = std::fs::metadata(&bin)
        .map_err(|e| PolicyError::io(&bin, e))?
        .len() as usize;
    let want = header.num_steps * header.step_bytes();
    if len != want {
        return Err(PolicyError::dataset(
            &bin,
            format!(
                "{len} bytes, but {} steps of {} bytes need {want} (truncated or corrupt)",
                header.num_steps,
                header.step_bytes()
            ),
        ));
    }
    Ok(header)
}

impl EpisodeDataset {
    /// Opens a dataset folder, parsing every `episode.json` and checking `steps.bin` sizes.
    pub fn open(root: impl AsRef<Path>) -> Result<Self> {
        let root = root.as_ref().to_path_buf();
        let mut names = Vec::new();
        let mut ignored_temp = Vec::new();
        for entry in std::fs::read_dir(&root).map_err(|e| PolicyError::io(&root, e))? {
            let entry = entry.map_err(|e| PolicyError::io(&root, e))?;
            let name = entry.file_name().to_string_lossy().into_owned();
            if name.starts_with(".tmp-") {
                ignored_temp.push(entry.path());
            } else if name.starts_with("ep_") && entry.path().is_dir() {
                names.push(name);
            }
        }
        names.sort();
        let mut episodes = Vec::with_capacity(names.len());
        for n in names {
            let dir = root.join(&n);
            let header = read_header(&dir)?;
            episodes.push(EpisodeInfo { dir, header });
        }
        if episodes.is_empty() {
            return Err(PolicyError::dataset(
                &root,
                "no committed episode (ep_*) found",
            ));
        }
        Ok(Self {
            root,
            episodes,
            ignored_temp,
        })
    }

    /// Total number of steps.
    pub fn num_steps(&self) -> usize {
        self.episodes.iter().map(|e| e.header.num_steps).sum()
    }

    fn read_raw(&self, ep: usize, t: usize, with_images: bool) -> Result<Vec<u8>> {
        let info = &self.episodes[ep];
        let h = &info.header;
        if t >= h.num_steps {
            return Err(PolicyError::dataset(
                &info.dir,
                format!("step {t} out of range ({} steps)", h.num_steps),
            ));
        }
        let path = info.dir.join("steps.bin");
        let mut f = std::fs::File::open(&path).map_err(|e| PolicyError::io(&path, e))?;
        let size = h.step_bytes();
        let len = if with_images {
            size
        } else {
            4 * (h.state_dim + 8)
        };
        f.seek(SeekFrom::Start((t * size) as u64))
            .map_err(|e| PolicyError::io(&path, e))?;
        let mut buf = vec![0u8; len];
        f.read_exact(&mut buf)
            .map_err(|e| PolicyError::io(&path, e))?;
        Ok(buf)
    }

    /// Reads step `t` of episode `ep`, images included.
    pub fn read_step(&self, ep: usize, t: usize) -> Result<StepRecord> {
        let buf = self.read_raw(ep, t, true)?;
        let h = &self.episodes[ep].header;
        let (state, action, gripper) = decode_low_dim(&buf, h.state_dim);
        let mut off = 4 * (h.state_dim + 8);
        let mut images = Vec::with_capacity(h.cameras.len());
        for c in &h.cameras {
            let n = c.width as usize * c.height as usize * 3;
            images.push((
                c.name.clone(),
                RgbImage {
                    width: c.width,
                    height: c.height,
                    data: buf[off..off + n].to_vec(),
                },
            ));
            off += n;
        }
        Ok(StepRecord {
            images,
            state,
            action,
            gripper,
        })
    }

    /// Reads actions, gripper commands and states of a whole episode (no images).
    pub fn read_signals(&self, ep: usize) -> Result<EpisodeSignals> {
        let info = &self.episodes[ep];
        let h = &info.header;
        let path = info.dir.join("steps.bin");
        let bytes = std::fs::read(&path).map_err(|e| PolicyError::io(&path, e))?;
        let size = h.step_bytes();
        let mut s = EpisodeSignals {
            actions: Vec::with_capacity(h.num_steps),
            gripper: Vec::with_capacity(h.num_steps),
            states: Vec::with_capacity(h.num_steps),
        };
        for t in 0..h.num_steps {
            let (state, action, gripper) = decode_low_dim(&bytes[t * size..], h.state_dim);
            s.actions.push(action);
            s.gripper.push(gripper);
            s.states.push(state);
        }
        Ok(s)
    }
}

fn decode_low_dim(buf: &[u8], state_dim: usize) -> (Vec<f32>, [f32; 7], f32) {
    let f =
        |i: usize| f32::from_le_bytes([buf[4 * i], buf[4 * i + 1], buf[4 * i + 2], buf[4 * i + 3]]);
    let state = (0..state_dim).map(f).collect();
    let mut action = [0.0; 7];
    for (k, a) in action.iter_mut().enumerate() {
        *a = f(state_dim + k);
    }
    (state, action, f(state_dim + 7))
}

/// Summary returned by [`validate`].
#[derive(Clone, Debug, serde::Serialize)]
pub struct ValidationReport {
    /// Committed episodes.
    pub episodes: usize,
    /// Total steps.
    pub steps: usize,
    /// Successful episodes.
    pub successes: usize,
    /// Distinct task ids.
    pub tasks: Vec<String>,
    /// Camera layout of the first episode.
    pub cameras: Vec<String>,
    /// Unfinished temp folders that readers ignore.
    pub ignored_temp: usize,
    /// Problems found (empty = valid).
    pub problems: Vec<String>,
}

/// Validates a dataset: headers, sizes, finite values, consistent layout across episodes.
pub fn validate(root: impl AsRef<Path>) -> Result<ValidationReport> {
    let ds = EpisodeDataset::open(root)?;
    let mut problems = Vec::new();
    let first = &ds.episodes[0].header;
    let mut tasks: Vec<String> = Vec::new();
    for (i, ep) in ds.episodes.iter().enumerate() {
        let h = &ep.header;
        if !tasks.contains(&h.meta.task_id) {
            tasks.push(h.meta.task_id.clone());
        }
        if h.cameras != first.cameras || h.state_dim != first.state_dim {
            problems.push(format!(
                "{}: camera layout or state_dim differs from the first episode",
                ep.dir.display()
            ));
        }
        if h.num_steps == 0 {
            problems.push(format!("{}: no steps", ep.dir.display()));
        }
        let sig = ds.read_signals(i)?;
        for (t, a) in sig.actions.iter().enumerate() {
            if a.iter().any(|v| !v.is_finite())
                || !sig.gripper[t].is_finite()
                || sig.states[t].iter().any(|v| !v.is_finite())
            {
                problems.push(format!(
                    "{}: step {t} has a non-finite value",
                    ep.dir.display()
                ));
                break;
            }
        }
    }
    tasks.sort();
    Ok(ValidationReport {
        episodes: ds.episodes.len(),
        steps: ds.num_steps(),
        successes: ds.episodes.iter().filter(|e| e.header.success).count(),
        tasks,
        cameras: first
            .cameras
            .iter()
            .map(|c| format!("{} {}x{}", c.name, c.width, c.height))
            .collect(),
        ignored_temp: ds.ignored_temp.len(),
        problems,
    })
}

//! The rollout recorder: one [`Recorder`] per rollout, fed one [`StepData`] per control step and
//! one [`QueryData`] per policy query.
//!
//! Timelines: `step` (global control step, continuing across episodes) on every row, and
//! `query` (global policy-query index) on the rows of policy queries. The `.rrd` footer is
//! written when the recorder is finished or dropped (also while unwinding from an error).

use crate::error::VizError;
use rerun::{RecordingStream, RecordingStreamBuilder};
use std::path::PathBuf;

/// Entity paths and timeline names.
pub mod paths {
    /// Control-step timeline.
    pub const STEP: &str = "step";
    /// Policy-query timeline.
    pub const QUERY: &str = "query";
    /// 7-D action, one series per entry.
    pub const ACTION: &str = "action";
    /// End-effector (grasp site) frame in the 3D scene.
    pub const EE: &str = "world/ee";
    /// End-effector position, three series.
    pub const EE_POSITION: &str = "ee/position";
    /// Commanded gripper action.
    pub const GRIPPER_COMMAND: &str = "gripper/command";
    /// The simulator's rate-limited internal gripper command.
    pub const GRIPPER_INTERNAL: &str = "gripper/internal";
    /// Finger opening (m).
    pub const GRIPPER_OPENING: &str = "gripper/opening";
    /// Router descriptor P̂.
    pub const P_HAT: &str = "descriptors/p_hat";
    /// Router descriptor Ê.
    pub const E_HAT: &str = "descriptors/e_hat";
    /// Across-layer median of d_t.
    pub const DT_MEDIAN: &str = "dt/median";
    /// Layers x queries d_t of the current episode.
    pub const DT_HEATMAP: &str = "heatmap/d_t";
    /// Text log of events and episode starts.
    pub const EVENT_LOG: &str = "events/log";
    /// Text document explaining what d_t means for this policy.
    pub const NOTE: &str = "policy/note";

    /// Camera image.
    pub fn camera(name: &str) -> String {
        format!("camera/{name}")
    }
    /// d_t of one adapted layer (`layer_02.q` -> `dt/layers/layer_02_q`).
    pub fn dt_layer(layer: &str) -> String {
        let clean: String = layer
            .chars()
            .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
            .collect();
        format!("dt/layers/{clean}")
    }
    /// Event markers of one kind in the d_t plot.
    pub fn dt_event(kind: &str) -> String {
        format!("dt/events/{kind}")
    }
    /// A state lane (`gripper`, `held`, `phase`).
    pub fn lane(name: &str) -> String {
        format!("events/lanes/{name}")
    }
    /// One collider mesh of the 3D scene.
    pub fn shape(i: usize) -> String {
        format!("world/shapes/{i:03}")
    }
}

/// Where the recording goes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Sink {
    /// An `.rrd` file.
    File(PathBuf),
    /// A viewer spawned from the `rerun` binary on PATH.
    Spawn,
    /// A running viewer's gRPC URL (`rerun+http://127.0.0.1:9876/proxy`).
    Connect(String),
}

/// What d_t is for this policy.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum DirectionInfo {
    /// A descriptor-conditioned adapter: the adapted layers' names, in order.
    Layers {
        /// Adapter kind (`phaselora`, `scalar_gate`...).
        adapter: String,
        /// Layer names.
        layers: Vec<String>,
    },
    /// A static adapter (or none): ΔW does not depend on the query, so d_t = 0.
    Static {
        /// Adapter kind, or `none`.
        adapter: String,
    },
    /// No learned policy (the scripted expert): nothing policy-related is logged.
    NoPolicy,
}

/// Options of a recording.
#[derive(Debug, Clone)]
pub struct RecordingOptions {
    /// Rerun application id.
    pub application_id: String,
    /// Recording name shown in the viewer.
    pub recording_name: String,
    /// Camera names (for the blueprint).
    pub cameras: Vec<String>,
    /// What d_t is.
    pub direction: DirectionInfo,
}

/// A rigid pose: translation and unit quaternion `[x, y, z, w]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Translation (m).
    pub translation: [f32; 3],
    /// Rotation quaternion `[x, y, z, w]`.
    pub rotation: [f32; 4],
}

/// One collider as a triangle mesh in its local frame.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshData {
    /// Vertices.
    pub vertices: Vec<[f32; 3]>,
    /// Counter-clockwise triangles.
    pub triangles: Vec<[u32; 3]>,
    /// Linear RGB colour in [0, 1].
    pub color: [f32; 3],
}

/// What one control step logs.
#[derive(Debug, Clone, Default)]
pub struct StepData<'a> {
    /// Camera images `(name, width, height, RGB8 bytes)`.
    pub images: Vec<(&'a str, u32, u32, &'a [u8])>,
    /// World pose of every shape given to [`Recorder::log_scene`], same order.
    pub poses: &'a [Pose],
    /// The executed action.
    pub action: [f32; 7],
    /// End-effector pose after the step.
    pub ee: Option<Pose>,
    /// The simulator's internal gripper command.
    pub gripper_internal: f32,
    /// Finger opening (m).
    pub gripper_opening: f32,
    /// Event labels of the step (`grasp:bowl`, `gripper_close`...).
    pub events: &'a [String],
    /// Held object after the step.
    pub held: Option<&'a str>,
    /// The scripted expert's phase, if any.
    pub phase: Option<&'a str>,
}

/// What one policy query logs.
#[derive(Debug, Clone, Copy, Default)]
pub struct QueryData<'a> {
    /// P̂.
    pub p_hat: Option<f32>,
    /// Ê.
    pub e_hat: Option<f32>,
    /// d_t per adapted layer against the previous query of the episode (`None` at its first).
    pub d_t: Option<&'a [f32]>,
}

/// A live recording.
pub struct Recorder {
    rec: Option<RecordingStream>,
    direction: DirectionInfo,
    step: i64,
    query: i64,
    /// Queries logged in the current episode.
    episode_queries: usize,
    shapes: usize,
    /// d_t columns of the current episode (one per query after the first).
    heat: Vec<Vec<f32>>,
    last_phase: Option<String>,
    last_held: Option<String>,
}

fn log_err(entity: &str) -> impl FnOnce(rerun::RecordingStreamError) -> VizError + '_ {
    move |source| VizError::Log {
        entity: entity.to_owned(),
        source,
    }
}

/// Median of a non-empty slice (mean of the middle two for even lengths); NaN when empty.
pub(crate) fn median(v: &[f32]) -> f32 {
    let mut s: Vec<f32> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if s.is_empty() {
        return f32::NAN;
    }
    s.sort_by(f32::total_cmp);
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

const ACTION_NAMES: [&str; 7] = ["dx", "dy", "dz", "drx", "dry", "drz", "gripper"];

impl Recorder {
    /// Opens the sink, sends the Fig. 3 blueprint and the static styling.
    pub fn new(opts: &RecordingOptions, sink: &Sink) -> Result<Self, VizError> {
        let builder = RecordingStreamBuilder::new(rerun::ApplicationId::new_or_unknown(opts.application_id.clone()))
            .recording_name(opts.recording_name.clone())
            .send_properties(false)
            .with_blueprint(crate::blueprint::fig3_blueprint(opts));
        let (what, res) = match sink {
            Sink::File(p) => (format!("file {}", p.display()), builder.save(p)),
            Sink::Spawn => (
                "viewer (is a `rerun` binary on PATH?)".to_owned(),
                builder.spawn(),
            ),
            Sink::Connect(url) => (
                format!("connection to {url}"),
                builder.connect_grpc_opts(url),
            ),
        };
        let rec = res.map_err(|source| VizError::Open { sink: what, source })?;
        let mut r = Self {
            rec: Some(rec),
            direction: opts.direction.clone(),
            step: 0,
            query: 0,
            episode_queries: 0,
            shapes: 0,
            heat: Vec::new(),
            last_phase: None,
            last_held: None,
        };
        r.log_styles()?;
        Ok(r)
    }

    fn rec(&self) -> &RecordingStream {
        self.rec.as_ref().expect("present until finish")
    }

    fn log_styles(&mut self) -> Result<(), VizError> {
        let rec = self.rec();
        rec.log_static(
            paths::ACTION,
            &rerun::SeriesLines::new().with_names(ACTION_NAMES),
        )
        .map_err(log_err(paths::ACTION))?;
        rec.log_static(
            paths::EE_POSITION,
            &rerun::SeriesLines::new().with_names(["x", "y", "z"]),
        )
        .map_err(log_err(paths::EE_POSITION))?;
        for (i, (name, width)) in [
            (paths::GRIPPER_COMMAND, 2.0f32),
            (paths::GRIPPER_INTERNAL, 1.0),
            (paths::GRIPPER_OPENING, 1.0),
        ]
        .into_iter()
        .enumerate()
        {
            let label = name.rsplit('/').next().unwrap_or(name);
            rec.log_static(
                name,
                &rerun::SeriesLines::new()
                    .with_names([label])
                    .with_widths([width])
                    .with_colors([[[40, 40, 40], [30, 120, 200], [220, 120, 30]][i]]),
            )
            .map_err(log_err(name))?;
        }
        let note = match &self.direction {
            DirectionInfo::Layers { adapter, layers } => format!(
                "Adapter `{adapter}`: d_t = 1 - <ΔW_t, ΔW_t-1>_F / (|ΔW_t|_F |ΔW_t-1|_F) per \
                 adapted action-expert layer ({} layers), between adjacent policy queries \
                 (ΔW changes only when a new chunk is predicted). `dt/median` is the \
                 across-layer median, the paper's timestep score.",
                layers.len()
            ),
            DirectionInfo::Static { adapter } => format!(
                "Adapter `{adapter}` is static: ΔW does not depend on the query, so d_t = 0 \
                 at every query (logged as `dt/median` = 0)."
            ),
            DirectionInfo::NoPolicy => {
                "The scripted expert: no policy, no descriptors and no d_t; \
                 everything else (cameras, scene, actions, events) is logged."
                    .to_owned()
            }
        };
        rec.log_static(paths::NOTE, &rerun::TextDocument::new(note))
            .map_err(log_err(paths::NOTE))?;
        if let DirectionInfo::Layers { layers, .. } = &self.direction {
            for l in layers {
                let p = paths::dt_layer(l);
                rec.log_static(
                    p.as_str(),
                    &rerun::SeriesLines::new()
                        .with_names([l.as_str()])
                        .with_widths([1.0f32]),
                )
                .map_err(log_err(&p))?;
            }
        }
        if self.direction != DirectionInfo::NoPolicy {
            rec.log_static(
                paths::DT_MEDIAN,
                &rerun::SeriesLines::new()
                    .with_names(["median"])
                    .with_widths([3.5f32])
                    .with_colors([[0, 0, 0]]),
            )
            .map_err(log_err(paths::DT_MEDIAN))?;
            for (kind, color, marker) in [
                ("grasp", [20, 160, 60], rerun::components::MarkerShape::Up),
                (
                    "release",
                    [200, 40, 40],
                    rerun::components::MarkerShape::Down,
                ),
                (
                    "place",
                    [40, 80, 220],
                    rerun::components::MarkerShape::Diamond,
                ),
                (
                    "drop",
                    [120, 120, 120],
                    rerun::components::MarkerShape::Cross,
                ),
                (
                    "gripper_close",
                    [20, 160, 60],
                    rerun::components::MarkerShape::Circle,
                ),
                (
                    "gripper_open",
                    [200, 40, 40],
                    rerun::components::MarkerShape::Circle,
                ),
            ] {
                let p = paths::dt_event(kind);
                rec.log_static(
                    p.as_str(),
                    &rerun::SeriesPoints::new()
                        .with_names([kind])
                        .with_colors([color])
                        .with_markers([marker])
                        .with_marker_sizes([6.0f32]),
                )
                .map_err(log_err(&p))?;
            }
        }
        Ok(())
    }

    /// Logs the colliders' meshes once (static, in their local frames); [`StepData::poses`]
    /// then places them.
    pub fn log_scene(&mut self, shapes: &[MeshData]) -> Result<(), VizError> {
        let rec = self.rec();
        for (i, m) in shapes.iter().enumerate() {
            let p = paths::shape(i);
            let c = m.color.map(|x| (x.clamp(0.0, 1.0) * 255.0).round() as u8);
            rec.log_static(
                p.as_str(),
                &rerun::Mesh3D::new(m.vertices.iter().copied())
                    .with_triangle_indices(m.triangles.iter().copied())
                    .with_albedo_factor(rerun::Rgba32::from_rgb(c[0], c[1], c[2])),
            )
            .map_err(log_err(&p))?;
        }
        rec.log_static(paths::EE, &rerun::TransformAxes3D::new(0.05f32))
            .map_err(log_err(paths::EE))?;
        self.shapes = shapes.len();
        Ok(())
    }

    /// Marks an episode start (text log entry; the heatmap and lanes restart).
    pub fn begin_episode(&mut self, episode: u32, seed: u64) -> Result<(), VizError> {
        self.heat.clear();
        self.episode_queries = 0;
        self.last_phase = None;
        self.last_held = None;
        let rec = self.rec();
        rec.disable_timeline(paths::QUERY);
        rec.set_time_sequence(paths::STEP, self.step);
        rec.log(
            paths::EVENT_LOG,
            &rerun::TextLog::new(format!("episode {episode} (seed {seed}) starts"))
                .with_level(rerun::TextLogLevel::DEBUG),
        )
        .map_err(log_err(paths::EVENT_LOG))?;
        rec.log(
            paths::lane("held").as_str(),
            &rerun::StateChange::single("nothing held"),
        )
        .map_err(log_err("events/lanes/held"))?;
        Ok(())
    }

    /// Logs a policy query issued at the current step (call before that step's
    /// [`Recorder::log_step`]).
    pub fn log_query(&mut self, q: &QueryData) -> Result<(), VizError> {
        let step = self.step;
        let query = self.query;
        self.query += 1;
        let earlier = self.episode_queries;
        self.episode_queries += 1;
        let direction = self.direction.clone();
        let rec = self.rec();
        rec.set_time_sequence(paths::STEP, step);
        rec.set_time_sequence(paths::QUERY, query);
        if let Some(p) = q.p_hat {
            rec.log(paths::P_HAT, &rerun::Scalars::single(p as f64))
                .map_err(log_err(paths::P_HAT))?;
        }
        if let Some(e) = q.e_hat {
            rec.log(paths::E_HAT, &rerun::Scalars::single(e as f64))
                .map_err(log_err(paths::E_HAT))?;
        }
        let column = match (&direction, q.d_t) {
            (DirectionInfo::Layers { layers, .. }, Some(d)) => {
                if d.len() != layers.len() {
                    return Err(VizError::Data(format!(
                        "d_t has {} values for {} layers",
                        d.len(),
                        layers.len()
                    )));
                }
                for (l, v) in layers.iter().zip(d) {
                    let p = paths::dt_layer(l);
                    rec.log(p.as_str(), &rerun::Scalars::single(*v as f64))
                        .map_err(log_err(&p))?;
                }
                Some(d.to_vec())
            }
            (DirectionInfo::Static { .. }, _) if earlier > 0 => Some(vec![0.0]),
            _ => None,
        };
        if let Some(col) = column {
            rec.log(
                paths::DT_MEDIAN,
                &rerun::Scalars::single(median(&col) as f64),
            )
            .map_err(log_err(paths::DT_MEDIAN))?;
            self.heat.push(col);
            self.log_heatmap()?;
        }
        self.rec().disable_timeline(paths::QUERY);
        Ok(())
    }

    fn log_heatmap(&self) -> Result<(), VizError> {
        let layers = self.heat[0].len();
        let cols = self.heat.len();
        // Row-major [layer, query].
        let mut data = vec![0f32; layers * cols];
        for (q, col) in self.heat.iter().enumerate() {
            for (l, v) in col.iter().enumerate() {
                data[l * cols + q] = *v;
            }
        }
        let tensor = rerun::Tensor::new(rerun::TensorData::new(
            vec![layers as u64, cols as u64],
            rerun::TensorBuffer::F32(data.into()),
        ))
        .with_dim_names(["layer", "query"]);
        self.rec()
            .log(paths::DT_HEATMAP, &tensor)
            .map_err(log_err(paths::DT_HEATMAP))
    }

    /// Logs one control step and advances the step counter.
    pub fn log_step(&mut self, s: &StepData) -> Result<(), VizError> {
        let step = self.step;
        self.step += 1;
        let rec = self.rec.as_ref().expect("present until finish");
        rec.disable_timeline(paths::QUERY);
        rec.set_time_sequence(paths::STEP, step);
        for (name, w, h, bytes) in &s.images {
            let p = paths::camera(name);
            if bytes.len() != (*w as usize) * (*h as usize) * 3 {
                return Err(VizError::Data(format!(
                    "camera {name}: {} bytes for a {w} x {h} RGB image",
                    bytes.len()
                )));
            }
            rec.log(
                p.as_str(),
                &rerun::Image::from_rgb24(bytes.to_vec(), [*w, *h]),
            )
            .map_err(log_err(&p))?;
        }
        if !s.poses.is_empty() && s.poses.len() != self.shapes {
            return Err(VizError::Data(format!(
                "{} poses for {} scene shapes",
                s.poses.len(),
                self.shapes
            )));
        }
        for (i, pose) in s.poses.iter().enumerate() {
            let p = paths::shape(i);
            rec.log(p.as_str(), &transform(pose)).map_err(log_err(&p))?;
        }
        rec.log(
            paths::ACTION,
            &rerun::Scalars::new(s.action.iter().map(|&a| a as f64)),
        )
        .map_err(log_err(paths::ACTION))?;
        if let Some(ee) = &s.ee {
            rec.log(paths::EE, &transform(ee))
                .map_err(log_err(paths::EE))?;
            rec.log(
                paths::EE_POSITION,
                &rerun::Scalars::new(ee.translation.iter().map(|&a| a as f64)),
            )
            .map_err(log_err(paths::EE_POSITION))?;
        }
        for (p, v) in [
            (paths::GRIPPER_COMMAND, s.action[6]),
            (paths::GRIPPER_INTERNAL, s.gripper_internal),
            (paths::GRIPPER_OPENING, s.gripper_opening),
        ] {
            rec.log(p, &rerun::Scalars::single(v as f64))
                .map_err(log_err(p))?;
        }
        for label in s.events {
            let kind = label.split(':').next().unwrap_or(label);
            rec.log(
                paths::EVENT_LOG,
                &rerun::TextLog::new(format!("step {step}: {label}"))
                    .with_level(rerun::TextLogLevel::INFO),
            )
            .map_err(log_err(paths::EVENT_LOG))?;
            if self.direction != DirectionInfo::NoPolicy {
                let p = paths::dt_event(kind);
                rec.log(p.as_str(), &rerun::Scalars::single(0.0))
                    .map_err(log_err(&p))?;
            }
            let lane = match kind {
                "gripper_close" => Some("closing"),
                "gripper_open" => Some("opening"),
                _ => None,
            };
            if let Some(state) = lane {
                let p = paths::lane("gripper");
                rec.log(p.as_str(), &rerun::StateChange::single(state))
                    .map_err(log_err(&p))?;
            }
        }
        let held = s.held.map(str::to_owned);
        if held != self.last_held {
            let p = paths::lane("held");
            let state = match &held {
                Some(h) => format!("holding {h}"),
                None => "nothing held".to_owned(),
            };
            rec.log(p.as_str(), &rerun::StateChange::single(state))
                .map_err(log_err(&p))?;
            self.last_held = held;
        }
        let phase = s.phase.map(str::to_owned);
        if phase.is_some() && phase != self.last_phase {
            let p = paths::lane("phase");
            rec.log(
                p.as_str(),
                &rerun::StateChange::single(phase.clone().unwrap_or_default()),
            )
            .map_err(log_err(&p))?;
            self.last_phase = phase;
        }
        Ok(())
    }

    /// Control steps logged so far.
    pub fn steps(&self) -> i64 {
        self.step
    }

    /// Flushes and closes the sink (for a file: writes the footer).
    pub fn finish(mut self) -> Result<(), VizError> {
        let rec = self.rec.take().expect("present until finish");
        rec.flush_blocking()
            .map_err(|e| VizError::Flush(e.to_string()))?;
        drop(rec);
        Ok(())
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        if let Some(rec) = self.rec.take() {
            // Dropping the stream ends the file sink's writer thread, which writes the footer.
            rec.flush_blocking().ok();
        }
    }
}

fn transform(p: &Pose) -> rerun::Transform3D {
    rerun::Transform3D::from_translation_rotation(
        p.translation,
        rerun::Quaternion::from_xyzw(p.rotation),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_odd_even_and_nan() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        assert_eq!(median(&[f32::NAN, 1.0]), 1.0);
        assert!(median(&[]).is_nan());
    }

    #[test]
    fn layer_paths_are_clean() {
        assert_eq!(paths::dt_layer("layer_02.q"), "dt/layers/layer_02_q");
    }
}

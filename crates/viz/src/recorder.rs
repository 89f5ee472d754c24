//! The rollout recorder: one [`Recorder`] per rollout, fed one [`StepData`] per control step and
//! one [`QueryData`] per policy query.
//!
//! Timelines: `step` (global control step, continuing across episodes) on every row, and
//! `query` (global policy-query index) on the rows of policy queries. The `.rrd` footer is
//! written when the recorder is finished or dropped (also while unwinding from an error).

use crate::data::{DirectionInfo, MeshData, Pose, QueryData, RecordingOptions, Sink, StepData};
use crate::error::VizError;
use crate::paths;
use rerun::{RecordingStream, RecordingStreamBuilder};

/// A live recording.
pub struct Recorder {
    rec: Option<RecordingStream>,
    direction: DirectionInfo,
    step: i64,
    query: i64,
    /// Queries logged in the current episode.
    episode_queries: usize,
    /// Entity paths of the scene's shapes, in [`StepData::poses`] order.
    shapes: Vec<String>,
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
        let app = rerun::ApplicationId::try_new(opts.application_id.clone()).map_err(|_| {
            VizError::Data(format!("invalid application id {:?}", opts.application_id))
        })?;
        let builder = RecordingStreamBuilder::new(app)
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
            shapes: Vec::new(),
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
        let mut names = Vec::with_capacity(shapes.len());
        for m in shapes {
            let p = paths::shape(&m.name);
            if names.contains(&p) {
                return Err(VizError::Data(format!("two scene shapes named {p}")));
            }
            let c = m.color.map(|x| (x.clamp(0.0, 1.0) * 255.0).round() as u8);
            rec.log_static(
                p.as_str(),
                &rerun::Mesh3D::new(m.vertices.iter().copied())
                    .with_triangle_indices(m.triangles.iter().copied())
                    .with_albedo_factor(rerun::Rgba32::from_rgb(c[0], c[1], c[2])),
            )
            .map_err(log_err(&p))?;
            names.push(p);
        }
        rec.log_static(paths::EE, &rerun::TransformAxes3D::new(0.05f32))
            .map_err(log_err(paths::EE))?;
        self.shapes = names;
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
        if !s.poses.is_empty() && s.poses.len() != self.shapes.len() {
            return Err(VizError::Data(format!(
                "{} poses for {} scene shapes",
                s.poses.len(),
                self.shapes.len()
            )));
        }
        for (p, pose) in self.shapes.iter().zip(s.poses) {
            rec.log(p.as_str(), &transform(pose)).map_err(log_err(p))?;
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

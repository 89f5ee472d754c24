//! Per-episode diagnostics of a rollout: how far an episode got, not only whether it succeeded.
//!
//! Fed one observation and action per control step by `rollout` (expert, policy or open-loop
//! replay alike), [`EpisodeDiagnostics`] keeps running extrema and counts, and
//! [`EpisodeDiagnostics::summary`] turns them into a JSON object:
//!
//! | field | meaning |
//! |---|---|
//! | `max_lift` | highest rise of the object above its height at reset (m) |
//! | `gripper_flips` | sign changes of the commanded gripper action |
//! | `first_close_step` | first step with a closing gripper action (null: never closed) |
//! | `closest_approach` | smallest grasp-site-to-object distance (m) |
//! | `final_site_object` | site-to-object distance at the last step (m) |
//! | `final_object_target_xy` | horizontal object-to-destination distance at the end (m) |
//! | `max_orientation_drift` | largest rotation of the site away from its reset orientation (rad) |
//! | `hover_share` | share of steps with the gripper open, the object not lifted and the site nearly still (< 1 mm per step) |
//! | `blocked_descent_steps` | steps commanding down (dz < -0.1) while the site moves down < 0.5 mm |
//! | `mean_abs_rot_action` | mean |drx|, |dry|, |drz| of the commanded actions |

use phaselora_sim::Observation;
use serde_json::{Value, json};

/// Running diagnostics of one episode.
#[derive(Debug, Clone)]
pub struct EpisodeDiagnostics {
    object: String,
    target: Option<String>,
    start_object_z: Option<f32>,
    start_quat: [f32; 4],
    last_site: [f32; 3],
    last_gripper: Option<f32>,
    steps: u32,
    max_lift: f32,
    flips: u32,
    first_close: Option<u32>,
    closest: f32,
    final_site_object: f32,
    final_object_target_xy: f32,
    max_drift: f32,
    hover: u32,
    blocked: u32,
    rot_sum: [f64; 3],
}

fn dist(a: [f32; 3], b: [f32; 3]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Angle (rad) of the rotation between two unit quaternions `[x, y, z, w]`.
pub fn quat_angle(a: [f32; 4], b: [f32; 4]) -> f32 {
    let d = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]).abs();
    2.0 * d.min(1.0).acos()
}

impl EpisodeDiagnostics {
    /// Starts an episode at its reset observation; `object` / `target` name the goal's
    /// arguments (`On(object, target)`).
    pub fn new(object: &str, target: Option<&str>, reset: &Observation) -> Self {
        Self {
            object: object.to_owned(),
            target: target.map(str::to_owned),
            start_object_z: reset.object(object).map(|o| o.position[2]),
            start_quat: reset.grasp_site_quaternion,
            last_site: reset.grasp_site_position,
            last_gripper: None,
            steps: 0,
            max_lift: 0.0,
            flips: 0,
            first_close: None,
            closest: f32::INFINITY,
            final_site_object: f32::NAN,
            final_object_target_xy: f32::NAN,
            max_drift: 0.0,
            hover: 0,
            blocked: 0,
            rot_sum: [0.0; 3],
        }
    }

    /// Starts an episode of `scene`'s first `on(A, B)` goal (without one, the first object).
    pub fn for_scene(scene: &phaselora_sim::scene::SceneFile, reset: &Observation) -> Self {
        let goal = scene.goal.iter().find(|g| g.predicate == "on");
        let object = goal
            .and_then(|g| g.args.first())
            .or_else(|| scene.objects.first().map(|o| &o.name))
            .map(String::as_str)
            .unwrap_or("");
        let target = goal.and_then(|g| g.args.get(1)).map(String::as_str);
        Self::new(object, target, reset)
    }

    /// Records the action taken at `before` and the observation `after` it.
    pub fn record(&mut self, before: &Observation, action: &[f32; 7], after: &Observation) {
        let g = action[6];
        if let Some(last) = self.last_gripper
            && (last > 0.0) != (g > 0.0)
        {
            self.flips += 1;
        }
        if g > 0.0 && self.first_close.is_none() {
            self.first_close = Some(self.steps);
        }
        self.last_gripper = Some(g);
        for (s, a) in self.rot_sum.iter_mut().zip(&action[3..6]) {
            *s += a.abs() as f64;
        }
        let site0 = before.grasp_site_position;
        let site = after.grasp_site_position;
        let lift = match (self.start_object_z, after.object(&self.object)) {
            (Some(z0), Some(o)) => o.position[2] - z0,
            _ => 0.0,
        };
        self.max_lift = self.max_lift.max(lift);
        if let Some(o) = after.object(&self.object) {
            let d = dist(site, o.position);
            self.closest = self.closest.min(d);
            self.final_site_object = d;
            if let Some(t) = self.target.as_ref().and_then(|t| after.object(t)) {
                self.final_object_target_xy =
                    (o.position[0] - t.position[0]).hypot(o.position[1] - t.position[1]);
            }
        }
        self.max_drift = self
            .max_drift
            .max(quat_angle(self.start_quat, after.grasp_site_quaternion));
        let moved = dist(site, site0);
        if g <= 0.0 && lift < 0.01 && moved < 0.001 {
            self.hover += 1;
        }
        if action[2] < -0.1 && site0[2] - site[2] < 0.0005 {
            self.blocked += 1;
        }
        self.last_site = site;
        self.steps += 1;
    }

    /// The diagnostics as a JSON object (fields in the module docs).
    pub fn summary(&self) -> Value {
        let n = self.steps.max(1) as f64;
        let r = |v: f32| {
            if v.is_finite() {
                json!((v as f64 * 1e4).round() / 1e4)
            } else {
                Value::Null
            }
        };
        json!({
            "max_lift": r(self.max_lift),
            "gripper_flips": self.flips,
            "first_close_step": self.first_close,
            "closest_approach": r(self.closest),
            "final_site_object": r(self.final_site_object),
            "final_object_target_xy": r(self.final_object_target_xy),
            "max_orientation_drift": r(self.max_drift),
            "hover_share": r((self.hover as f64 / n) as f32),
            "blocked_descent_steps": self.blocked,
            "mean_abs_rot_action": self.rot_sum.iter().map(|s| r((s / n) as f32)).collect::<Vec<_>>(),
        })
    }
}

//! A scene's optional `[physics]` table: solver and sleep settings that trade exactness of
//! contacts for speed. Every field is optional and, when absent, keeps what a scene without
//! the table gets (Rapier's defaults and `world::SOLVER_ITERATIONS`), so hand-written scenes
//! simulate exactly as before. The LIBERO importer writes the table into every imported scene
//! (crates/sim/README.md, "Simulation cost", says what each setting costs and changes).

use super::checks::{Issue, issue};
use serde::Deserialize;

/// `[physics]`: speed settings of a scene.
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PhysicsSpec {
    /// Rapier solver substeps per 2 ms physics step (default `world::SOLVER_ITERATIONS`, 2).
    /// Each substep recomputes the robot's multibody mass matrix and solves every constraint.
    #[serde(default)]
    pub solver_iterations: Option<usize>,
    /// Contact prediction distance (m; default Rapier's 0.02): pairs whose bounding boxes come
    /// closer than this get contact manifolds, and their solver contacts start this early.
    #[serde(default)]
    pub prediction_distance: Option<f32>,
    /// How long (s) an object or fixture part must stay below Rapier's sleep threshold
    /// (farthest point slower than 5 cm/s) before it sleeps (default Rapier's 0.5).
    #[serde(default)]
    pub sleep_after: Option<f32>,
    /// Wake, after every physics step, every body with a collider whose bounding box comes
    /// within the prediction distance of a robot collider's (default false: only Rapier's own
    /// wake rules; `world/physics.rs`).
    #[serde(default)]
    pub wake_near_robot: bool,
    /// Rapier's contact recycling (m; default Rapier's 0.05): a contact pair whose relative
    /// pose drifted less than this since its last full update keeps its contact points,
    /// normals and anchors; 0 turns recycling off. With the default a released carton stayed
    /// glued to the opened fingers (its frozen contacts from the closed grasp, the fingers
    /// having opened by less than 5 cm).
    #[serde(default)]
    pub contact_recycle_distance: Option<f32>,
}

impl PhysicsSpec {
    pub(crate) fn validate(&self) -> Result<(), Issue> {
        let sec = "[physics]";
        if let Some(n) = self.solver_iterations
            && !(1..=8).contains(&n)
        {
            return Err(issue(
                "physics.solver_iterations",
                format!("must lie in 1..=8, got {n}"),
                sec,
                Some("solver_iterations"),
            ));
        }
        if let Some(d) = self.prediction_distance
            && !(d.is_finite() && d > 0.0 && d <= 0.1)
        {
            return Err(issue(
                "physics.prediction_distance",
                format!("must lie in (0, 0.1] m, got {d}"),
                sec,
                Some("prediction_distance"),
            ));
        }
        if let Some(t) = self.sleep_after
            && !(t.is_finite() && t > 0.0)
        {
            return Err(issue(
                "physics.sleep_after",
                format!("must be a positive number of seconds, got {t}"),
                sec,
                Some("sleep_after"),
            ));
        }
        if let Some(d) = self.contact_recycle_distance
            && !(d.is_finite() && (0.0..=0.1).contains(&d))
        {
            return Err(issue(
                "physics.contact_recycle_distance",
                format!("must lie in [0, 0.1] m, got {d}"),
                sec,
                Some("contact_recycle_distance"),
            ));
        }
        Ok(())
    }
}

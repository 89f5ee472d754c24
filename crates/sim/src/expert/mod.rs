//! A goal-driven expert for every LIBERO-style task: [`plan`] turns the goal conjunction into
//! skills, [`GoalExpert::act`] executes the first skill whose predicate does not hold yet.
//!
//! **Markovian**: the action is a function of the scene state at this step (robot state, the
//! gripper's rate-limited command, object and fixture poses); the plan is re-read from the
//! predicates every step, and there is no integral term, timer or remembered phase. The only
//! cached quantities are constants of the scene (object geometry from the scene file, and the
//! site's approach axis at the first observation, which every episode starts from).
//! Orientation is smooth feedback: the approach axis is turned back to its reference
//! direction and the fingers are turned across an object's narrow side, with real non-zero
//! rotation actions.
//!
//! Skills: pick (top-down; hollow objects by their rim, fingers across the wall; boxes with
//! the fingers across their narrow side), place on (object, table region, fixture site) and
//! place in (basket, bowl; drawer and microwave sites are targets like any site). Opening,
//! closing and turning fixtures are **not implemented yet**: [`GoalExpert::for_scene`]
//! returns [`ExpertError::NoSkill`] for such goals.
//!
//! Optional seeded noise ([`GoalExpert::with_noise`]): Gaussian noise of a given standard
//! deviation added to the six arm entries of every action (clipped to [-1, 1]), from the
//! expert's own ChaCha8 stream; off by default (reference runs).

pub mod geometry;
pub mod pick_place;
pub mod plan;

use crate::env::observe_state;
use crate::scene::{ClosingAxis, SceneFile};
use crate::scripted::{closing_axis_yaw, downward_axis, rotation_columns, tilt_error};
use crate::world::World;
use geometry::{ObjectGeometry, bounds, rotate};
pub use pick_place::Phase;
use pick_place::PlaceTarget;
pub use plan::{Destination, PlanError, PlanStep, Skill};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use std::collections::BTreeMap;

/// Why the expert cannot run a scene.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExpertError {
    /// No plan.
    #[error(transparent)]
    Plan(#[from] PlanError),
    /// A skill the expert does not have yet.
    #[error("no {skill} skill yet (goal {goal})")]
    NoSkill {
        /// The skill.
        skill: String,
        /// The goal predicate.
        goal: String,
    },
}

const GAIN: f32 = 1.0 / 0.05;
const ROT_UNIT: f32 = 0.5;

/// The goal-driven expert.
#[derive(Debug, Clone)]
pub struct GoalExpert {
    plan: Vec<PlanStep>,
    geometry: BTreeMap<String, ObjectGeometry>,
    closing_axis: ClosingAxis,
    min_grasp_height: f32,
    reference_axis: Option<((usize, f32), [f32; 3])>,
    noise: Option<(Normal<f32>, ChaCha8Rng)>,
    last: Option<(usize, Phase)>,
    last_target: Option<[f32; 4]>,
}

impl GoalExpert {
    /// The expert for a scene, or why there is none.
    pub fn for_scene(scene: &SceneFile) -> Result<Self, ExpertError> {
        let plan = plan::plan(scene)?;
        if let Some(s) = plan
            .iter()
            .find(|s| matches!(s.skill, Skill::Articulate { .. }))
        {
            return Err(ExpertError::NoSkill {
                skill: s.goal.predicate.clone(),
                goal: format!("{}({})", s.goal.predicate, s.goal.args.join(", ")),
            });
        }
        // Putting something into a fixture (drawer, microwave) needs it open first.
        for s in &plan {
            if let Skill::PickPlace {
                destination: Destination::Site(site),
                inside: true,
                ..
            } = &s.skill
                && scene
                    .sites
                    .iter()
                    .any(|x| &x.name == site && scene.fixtures.iter().any(|f| f.name == x.owner))
            {
                return Err(ExpertError::NoSkill {
                    skill: "open (implied: the site is inside a fixture)".into(),
                    goal: format!("{}({})", s.goal.predicate, s.goal.args.join(", ")),
                });
            }
        }
        let geometry = scene
            .objects
            .iter()
            .map(|o| (o.name.clone(), ObjectGeometry::of(o)))
            .collect();
        Ok(Self {
            plan,
            geometry,
            closing_axis: scene.robot.profile.expert.closing_axis,
            min_grasp_height: scene.robot.profile.expert.min_grasp_height,
            reference_axis: None,
            noise: None,
            last: None,
            last_target: None,
        })
    }

    /// Adds seeded Gaussian action noise (standard deviation in action units; 0 turns it off).
    pub fn with_noise(mut self, std: f32, seed: u64) -> Self {
        self.noise = (std > 0.0)
            .then(|| Normal::new(0.0, std).ok())
            .flatten()
            .map(|n| (n, ChaCha8Rng::seed_from_u64(seed)));
        self
    }

    /// The plan.
    pub fn plan(&self) -> &[PlanStep] {
        &self.plan
    }

    /// The plan step and phase of the last action (`None` before the first or once done).
    pub fn last(&self) -> Option<(usize, Phase)> {
        self.last
    }

    /// The last place target: x, y, release bottom, carry bottom (debugging).
    pub fn last_target(&self) -> Option<[f32; 4]> {
        self.last_target
    }

    /// The object the current step moves (for diagnostics), the first one if none.
    pub fn object_of_interest(&self) -> Option<&str> {
        let i = self.last.map(|l| l.0).unwrap_or(0);
        self.plan.get(i).map(|s| match &s.skill {
            Skill::PickPlace { object, .. } => object.as_str(),
            Skill::Articulate { target, .. } => target.as_str(),
        })
    }

    /// The next action for the world's current state.
    pub fn act(&mut self, world: &World) -> [f32; 7] {
        let obs = observe_state(world);
        let q = obs.grasp_site_quaternion;
        let (axis, reference) = *self.reference_axis.get_or_insert_with(|| {
            let axis = downward_axis(q);
            let c = rotation_columns(q)[axis.0];
            (axis, [axis.1 * c[0], axis.1 * c[1], axis.1 * c[2]])
        });
        let [tx, ty] = tilt_error(q, axis, reference);
        let step = self
            .plan
            .iter()
            .position(|s| !world.predicate_holds(&s.goal));
        let Some(i) = step else {
            self.last = None;
            return self.finish([0.0, 0.0, 0.0, tx, ty, 0.0, -1.0], false);
        };
        let Skill::PickPlace {
            object,
            destination,
            inside,
        } = &self.plan[i].skill
        else {
            self.last = None;
            return self.finish([0.0, 0.0, 0.0, tx, ty, 0.0, -1.0], false);
        };
        let Some(pose) = obs.object(object) else {
            return [0.0; 7];
        };
        let closing_yaw = closing_axis_yaw(q, self.closing_axis);
        let closing_dir = [closing_yaw.cos(), closing_yaw.sin()];
        let g = &self.geometry[object];
        let obstacles: Vec<([f32; 3], [f32; 3])> = obs
            .objects
            .iter()
            .filter(|o| &o.name != object)
            .filter_map(|o| {
                self.geometry
                    .get(&o.name)
                    .map(|g| g.world_bounds(o.position, o.quaternion))
            })
            .collect();
        let hand = pick_place::Hand {
            site: obs.grasp_site_position,
            closing_dir,
            closing_yaw,
            min_grasp_height: self.min_grasp_height,
        };
        let view = pick_place::view(g, pose.position, pose.quaternion, &hand, &obstacles);
        let Some(target) = self.place_target(world, &obs, destination, *inside, &view) else {
            return [0.0; 7];
        };
        self.last_target = Some([
            target.xy[0],
            target.xy[1],
            target.release_bottom,
            target.carry_bottom,
        ]);
        let speed = world.robot().finger_speed(world.multibody_joints());
        let (phase, goal, gripper) = pick_place::decide(&obs, speed, &view, &target);
        self.last = Some((i, phase));
        let drz = match phase {
            Phase::Approach | Phase::Descend => view.yaw_error,
            _ => 0.0,
        };
        let site = obs.grasp_site_position;
        let c = |v: f32| (v * GAIN).clamp(-1.0, 1.0);
        let r = |v: f32| (v / ROT_UNIT).clamp(-1.0, 1.0);
        self.finish(
            [
                c(goal[0] - site[0]),
                c(goal[1] - site[1]),
                c(goal[2] - site[2]),
                r(tx),
                r(ty),
                r(drz),
                gripper,
            ],
            true,
        )
    }

    fn finish(&mut self, mut a: [f32; 7], noisy: bool) -> [f32; 7] {
        if let (true, Some((n, rng))) = (noisy, self.noise.as_mut()) {
            for v in a.iter_mut().take(6) {
                *v = (*v + n.sample(rng)).clamp(-1.0, 1.0);
            }
        }
        a
    }

    fn place_target(
        &self,
        world: &World,
        obs: &crate::obs::Observation,
        destination: &Destination,
        inside: bool,
        held: &pick_place::ObjectView,
    ) -> Option<PlaceTarget> {
        let spec = &world.scene().spec;
        let table = spec.table.top_height;
        let height = held.hi[2] - held.lo[2];
        let (xy, surface, tolerance) = match destination {
            Destination::Object(name) => {
                let p = obs.object(name)?;
                let (lo, hi) = self.geometry[name].world_bounds(p.position, p.quaternion);
                let xy = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
                let r = 0.25 * ((hi[0] - lo[0]) + (hi[1] - lo[1]));
                let surface = if inside { hi[2] + 0.01 } else { hi[2] };
                (xy, surface, (0.5 * r).clamp(0.01, 0.02))
            }
            Destination::Region(name) => {
                let r = spec.regions.iter().find(|r| &r.name == name)?;
                let xy = [0.5 * (r.rect[0] + r.rect[2]), 0.5 * (r.rect[1] + r.rect[3])];
                let half = 0.5 * (r.rect[2] - r.rect[0]).min(r.rect[3] - r.rect[1]);
                (
                    xy,
                    r.site_z.unwrap_or(table),
                    (0.5 * half).clamp(0.005, 0.02),
                )
            }
            Destination::Site(name) => {
                let s = spec.sites.iter().find(|s| &s.name == name)?;
                let pose = world.site_pose(s)?;
                let qr = pose.rotation;
                let q = [qr.x, qr.y, qr.z, qr.w];
                let t = pose.translation;
                let h = s.half_size;
                let corners = (0..8).map(|k| {
                    let v = [
                        if k & 1 == 0 { -h[0] } else { h[0] },
                        if k & 2 == 0 { -h[1] } else { h[1] },
                        if k & 4 == 0 { -h[2] } else { h[2] },
                    ];
                    let r = rotate(q, v);
                    [r[0] + t.x, r[1] + t.y, r[2] + t.z]
                });
                let (lo, hi) = bounds(corners);
                let xy = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
                let half = 0.5 * (hi[0] - lo[0]).min(hi[1] - lo[1]);
                // A thin site is a surface; a deep one on an object (basket) is dropped
                // into from above its top; a deep one on a fixture (drawer, microwave) is
                // entered low.
                let on_object = spec.objects.iter().any(|o| o.name == s.owner);
                let surface = if hi[2] - lo[2] < 0.04 || on_object {
                    hi[2]
                } else {
                    lo[2] + 0.02
                };
                (xy, surface, (0.5 * half).clamp(0.005, 0.02))
            }
            Destination::Fixture(name) => {
                let f = world.fixtures().iter().find(|f| &f.name == name)?;
                let (lo, hi) = bounds(
                    f.colliders
                        .iter()
                        .filter_map(|c| world.colliders().get(*c))
                        .flat_map(|c| {
                            let a = c.compute_aabb();
                            [
                                [a.mins.x, a.mins.y, a.mins.z],
                                [a.maxs.x, a.maxs.y, a.maxs.z],
                            ]
                        }),
                );
                ([0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])], hi[2], 0.02)
            }
        };
        let release_bottom = surface + 0.01;
        let carry_bottom = (release_bottom + 0.06).max(table + 0.10) + 0.2 * height.min(0.1);
        Some(PlaceTarget {
            xy,
            release_bottom,
            carry_bottom,
            tolerance,
        })
    }
}

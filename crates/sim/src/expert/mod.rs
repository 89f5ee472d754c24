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
//! rotation actions. Position actions are proportional to the error with a boost on small
//! errors (`BOOST`, capped at `BOOST_CAP`) against the steady error the integral-free OSC
//! leaves under joint friction and load.
//!
//! Skills: pick (top-down; hollow objects by their rim, fingers across the wall; boxes with
//! the fingers across their narrow side, the grasp moved along the long side when the palm
//! above it would sit on a taller neighbour: [`palm`]), place on (object, table region, fixture site),
//! place in (basket, bowl, caddy, drawer, microwave: sites are targets like any site), open a
//! drawer (grasp its handle bar from the front, the hand turned horizontal, and pull:
//! [`front_grasp`]; a hand turned that way backs out and turns back before the next skill),
//! close a drawer (push its handle), turn a knob or close a door (push the part's outermost
//! point along its arc: [`articulate`], [`contact_skills`]) and push an object to a table
//! region. An open hand about to move across with its finger tips next to a fixture goes up
//! first. Pulling a door open has no skill:
//! [`GoalExpert::for_scene`] returns [`ExpertError::NoSkill`] for such goals, and an implied
//! one reports [`Phase::Unsupported`] at run time.
//!
//! Optional seeded noise ([`GoalExpert::with_noise`]): Gaussian noise of a given standard
//! deviation added to the six arm entries of every action (clipped to [-1, 1]), from the
//! expert's own ChaCha8 stream; off by default (reference runs).

pub mod articulate;
pub mod clearance;
pub mod contact_skills;
pub mod front_grasp;
pub mod geometry;
pub mod handled;
pub mod make_room;
pub mod palm;
pub mod pick_place;
pub mod plan;
pub mod reach;
mod targets;

use crate::env::observe_state;
use crate::obs::Observation;
use crate::scene::{ClosingAxis, SceneFile};
use crate::scripted::{closing_axis_yaw, downward_axis, rotation_columns, tilt_error};
use crate::world::World;
use contact_skills::{Command, HandState};
use geometry::ObjectGeometry;
pub use pick_place::Phase;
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
/// Extra proportional gain on small position errors: the goal is commanded past the target by
/// `BOOST` times the error, the extra offset saturating at `BOOST_CAP` (m). The OSC has no
/// integral term, so a constant unmodelled force (joint friction, a held object's weight)
/// leaves a steady error `e0`; commanding `(1 + BOOST) e` shrinks it to `e0 / (1 + BOOST)`.
/// A function of the current error only (Markovian).
const BOOST: f32 = 2.0;
const BOOST_CAP: f32 = 0.01;
/// The horizontal boost while the open hand lines up over a tight grasp (approach, descend).
const FINE_BOOST: f32 = 5.0;
/// Horizontal clearance of the open fingers below which a grasp is tight (m): cans and boxes
/// nearly as wide as the open hand, not rims (a bowl's wall leaves about 3 cm).
const TIGHT: f32 = 0.012;
const ROT_UNIT: f32 = 0.5;
/// Tilt of the approach axis from its reference (rad) above which the hand is turned away
/// from its top-down pose (after a front grasp): near a fixture it first backs out along its
/// approach axis, open, then turns back (the palm's far end would sweep into the fixture).
const BACK_OFF_TILT: f32 = 0.6;
/// Distance of the site from the nearest fixture collider within which a turned hand backs
/// out first (m).
const BACK_OFF_CLEAR: f32 = 0.06;
/// An open hand approaching its grasp goes straight up first while its finger tips are
/// within `FIXTURE_UP_CLEAR` of a fixture collider and its goal is more than `FIXTURE_UP_XY`
/// away horizontally (m).
const FIXTURE_UP_CLEAR: f32 = 0.025;
const FIXTURE_UP_XY: f32 = 0.04;

/// The goal-driven expert.
#[derive(Debug, Clone)]
pub struct GoalExpert {
    plan: Vec<PlanStep>,
    geometry: BTreeMap<String, ObjectGeometry>,
    handled: BTreeMap<String, handled::Handled>,
    closing_axis: ClosingAxis,
    min_grasp_height: f32,
    fingertip_reach: f32,
    far_reach: f32,
    reference_axis: Option<((usize, f32), [f32; 3])>,
    noise: Option<(Normal<f32>, ChaCha8Rng)>,
    last: Option<(usize, Phase)>,
    last_target: Option<[f32; 4]>,
}

impl GoalExpert {
    /// The expert for a scene, or why there is none.
    pub fn for_scene(scene: &SceneFile) -> Result<Self, ExpertError> {
        let plan = plan::plan(scene)?;
        // Pulling a door open needs a handle grasp (no skill): refuse explicit goals.
        for s in &plan {
            if let Skill::Articulate { target, predicate } = &s.skill
                && predicate == "open"
                && s.unless.is_none()
                && articulate::is_door(scene, target)
            {
                return Err(ExpertError::NoSkill {
                    skill: "open a door (pull by its handle)".into(),
                    goal: format!("{}({})", s.goal.predicate, s.goal.args.join(", ")),
                });
            }
        }
        let geometry = scene
            .objects
            .iter()
            .map(|o| (o.name.clone(), ObjectGeometry::of(o)))
            .collect();
        let handled = (scene.objects.iter())
            .filter_map(|o| Some((o.name.clone(), handled::Handled::of(o)?)))
            .collect();
        Ok(Self {
            plan,
            geometry,
            handled,
            closing_axis: scene.robot.profile.expert.closing_axis,
            min_grasp_height: scene.robot.profile.expert.min_grasp_height,
            fingertip_reach: scene.robot.profile.expert.fingertip_reach,
            far_reach: scene.robot.profile.expert.far_reach,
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

    /// The last place target: x, y, release bottom, carry bottom; for a drawer, its handle's
    /// centre and the joint position (debugging).
    pub fn last_target(&self) -> Option<[f32; 4]> {
        self.last_target
    }

    /// The object the current step moves (for diagnostics), the first one if none.
    pub fn object_of_interest(&self) -> Option<&str> {
        let i = self.last.map(|l| l.0).unwrap_or(0);
        self.plan.get(i).map(|s| match &s.skill {
            Skill::PickPlace { object, .. } | Skill::Push { object, .. } => object.as_str(),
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
        let frame = rotation_columns(q);
        let holds = |g: &crate::scene::PredicateSpec| {
            if g.predicate == make_room::PREDICATE {
                make_room::holds(world, &obs, &self.geometry, g)
            } else {
                world.predicate_holds(g)
            }
        };
        let step = self
            .plan
            .iter()
            .position(|s| !holds(&s.goal) && !s.unless.as_ref().is_some_and(holds));
        let Some(i) = step else {
            self.last = None;
            return self.finish([0.0, 0.0, 0.0, tx, ty, 0.0, -1.0], false);
        };
        let closing_yaw = closing_axis_yaw(q, self.closing_axis);
        let hand = HandState {
            site: obs.grasp_site_position,
            opening: obs.finger_positions.first().copied().unwrap_or(0.0).abs(),
            command: obs.gripper_command,
            settled: obs
                .joint_velocities
                .iter()
                .fold(0.0f32, |m, v| m.max(v.abs()))
                < 0.05,
            fingers_moving: world.robot().finger_speed(world.multibody_joints()) > 0.01,
            closing_yaw,
            open_opening: world.gripper_opening_at(-1.0),
        };
        let skill = self.plan[i].skill.clone();
        let cmd = match &skill {
            Skill::PickPlace {
                object,
                destination,
                inside,
            } => self
                .pick_place(world, &obs, &hand, object, destination, *inside)
                .map(|(c, t)| (c, t, None)),
            Skill::Articulate { target, predicate } => self
                .articulate(world, &hand, &frame, axis, predicate, target)
                .map(|(c, r)| (c, false, r)),
            Skill::Push { object, region } => self
                .push(world, &obs, &hand, object, region)
                .map(|c| (c, false, None)),
        };
        let Some((mut cmd, tight, mut rotation)) = cmd else {
            self.last = Some((i, Phase::Unsupported));
            return self.finish([0.0, 0.0, 0.0, tx, ty, 0.0, 0.0], false);
        };
        // Turned away from top-down (after a front grasp): near a fixture, back out along the
        // approach axis, open; clear of it, turn back in place (a little up) before the skill
        // moves on (turning while moving sweeps the palm into what it just left).
        let c = frame[axis.0];
        let a = [axis.1 * c[0], axis.1 * c[1], axis.1 * c[2]];
        let tilted =
            a[0] * reference[0] + a[1] * reference[1] + a[2] * reference[2] < BACK_OFF_TILT.cos();
        if rotation.is_none() && tilted {
            let s = obs.grasp_site_position;
            let near = clearance::fixture_distance(world, s, 0.1) < BACK_OFF_CLEAR;
            let n = a[0].hypot(a[1]).max(1e-6);
            let (goal, r) = if near {
                (
                    [s[0] - 0.05 * a[0] / n, s[1] - 0.05 * a[1] / n, s[2]],
                    [0.0; 3],
                )
            } else {
                ([s[0], s[1], s[2] + 0.02], [tx, ty, 0.0])
            };
            cmd = Command {
                phase: Phase::Approach,
                goal,
                gripper: -1.0,
                yaw_error: 0.0,
            };
            rotation = Some(r);
        } else if rotation.is_none()
            && cmd.phase == Phase::Approach
            && matches!(skill, Skill::PickPlace { .. })
            && obs.gripper_command < -0.99
        {
            // The open hand about to move across with its finger tips next to a fixture (a
            // drawer it just opened): straight up first, not across through the fixture.
            let s = obs.grasp_site_position;
            let r = self.fingertip_reach;
            let tip = [s[0] + r * a[0], s[1] + r * a[1], s[2] + r * a[2]];
            let across = (cmd.goal[0] - s[0]).hypot(cmd.goal[1] - s[1]);
            if across > FIXTURE_UP_XY
                && clearance::fixture_distance(world, tip, 0.1) < FIXTURE_UP_CLEAR
            {
                cmd.goal = [s[0], s[1], s[2] + 0.05];
            } else if across > FIXTURE_UP_XY
                && cmd.goal[2] < s[2] - 0.01
                && clearance::fixture_on_the_way(world, s, cmd.goal)
            {
                // Going down across: the hand and the wrist above it would sweep into a
                // fixture beside the way (a cabinet's top corner): across at this height
                // first, down once over the goal.
                cmd.goal[2] = s[2];
            }
        }
        self.last = Some((i, cmd.phase));
        let site = obs.grasp_site_position;
        let c = |v: f32, boost: f32| {
            ((v + (boost * v).clamp(-BOOST_CAP, BOOST_CAP)) * GAIN).clamp(-1.0, 1.0)
        };
        // Lining up the open hand over a tight grasp: a stiffer horizontal boost (a can nearly
        // as wide as the open hand leaves 3-4 mm, about the steady error of the plain boost).
        let lining_up = tight && matches!(cmd.phase, Phase::Approach | Phase::Descend);
        let bxy = if lining_up { FINE_BOOST } else { BOOST };
        let r = |v: f32| (v / ROT_UNIT).clamp(-1.0, 1.0);
        let [rx, ry, rz] = rotation.unwrap_or([tx, ty, cmd.yaw_error]);
        self.finish(
            [
                c(cmd.goal[0] - site[0], bxy),
                c(cmd.goal[1] - site[1], bxy),
                c(cmd.goal[2] - site[2], BOOST),
                r(rx),
                r(ry),
                r(rz),
                cmd.gripper,
            ],
            cmd.phase != Phase::Unsupported,
        )
    }

    fn pick_place(
        &mut self,
        world: &World,
        obs: &Observation,
        hand: &HandState,
        object: &str,
        destination: &Destination,
        inside: bool,
    ) -> Option<(Command, bool)> {
        let pose = obs.object(object)?;
        let closing_dir = [hand.closing_yaw.cos(), hand.closing_yaw.sin()];
        let g = &self.geometry[object];
        let obstacles = self.obstacles(obs, object);
        let mut h = pick_place::Hand {
            site: obs.grasp_site_position,
            closing_dir,
            closing_yaw: hand.closing_yaw,
            min_grasp_height: self.min_grasp_height,
            reach: hand.open_opening,
            fingertip_reach: self.fingertip_reach,
            near_base: None,
        };
        let free = |p: [f32; 3]| clearance::fixture_distance(world, p, 0.1);
        let mut view = pick_place::view(g, pose.position, pose.quaternion, &h, &obstacles, &free);
        let base = world.scene().spec.robot.base_position;
        if let Some(p) = self.handled.get(object) {
            let closing = obs.gripper_command >= 0.0;
            p.adjust(
                &mut view,
                (pose.position, pose.quaternion),
                &h,
                closing,
                base,
            );
        }
        let target = self.place_target(world, obs, destination, inside, &view)?;
        // A far destination: while the hand is open, a hollow object is grasped by the rim
        // point nearest the base (once closing, the rim point along the closing direction is
        // that point, so the held grasp stays the same).
        // Only when the destination is farther out than the object: an object picked far out
        // and placed nearer is carried inwards, within reach either way.
        let r = |x: f32, y: f32| (x - base[0]).hypot(y - base[1]);
        let r_dest = r(target.xy[0], target.xy[1]);
        let far = r_dest > self.far_reach && r_dest > r(pose.position[0], pose.position[1]);
        // Into a drawer: the rim grasp closes along the drawer's front ([`make_room`]).
        let side = match destination {
            Destination::Site(site) if !far => make_room::across_drawer(
                world,
                site,
                [pose.position[0], pose.position[1]],
                [base[0], base[1]],
            ),
            _ => far.then_some([base[0], base[1]]),
        };
        if g.hollow
            && obs.gripper_command < 0.0
            && let Some(b) = side
        {
            h.near_base = Some(b);
            view = pick_place::view(g, pose.position, pose.quaternion, &h, &obstacles, &free);
        }
        self.last_target = Some([
            target.xy[0],
            target.xy[1],
            target.release_bottom,
            target.carry_bottom,
        ]);
        let speed = world.robot().finger_speed(world.multibody_joints());
        let (phase, goal, gripper) = pick_place::decide(obs, speed, &view, &target);
        let yaw_error = match phase {
            Phase::Approach | Phase::Descend => view.yaw_error,
            _ => 0.0,
        };
        let command = Command {
            phase,
            goal,
            gripper,
            yaw_error,
        };
        Some((command, view.clearance < TIGHT))
    }

    fn obstacles(&self, obs: &Observation, object: &str) -> Vec<([f32; 3], [f32; 3])> {
        obs.objects
            .iter()
            .filter(|o| o.name != object)
            .filter_map(|o| {
                self.geometry
                    .get(&o.name)
                    .map(|g| g.world_bounds(o.position, o.quaternion))
            })
            .collect()
    }

    /// The command of an open / close / turn step, and for a drawer pulled open by a front
    /// grasp ([`front_grasp`]) the world rotation error to its front frame.
    fn articulate(
        &mut self,
        world: &World,
        hand: &HandState,
        frame: &front_grasp::Frame,
        axis: (usize, f32),
        predicate: &str,
        target: &str,
    ) -> Option<(Command, Option<[f32; 3]>)> {
        let pg = articulate::part_goal(world, predicate, target)?;
        let view = articulate::part_view(world, &pg.fixture, &pg.joint)?;
        let opening = pg.open_sign == Some(pg.sign);
        if pg.slide {
            let h = articulate::handle(&view, pg.open_sign.unwrap_or(-pg.sign))?;
            self.last_target = Some([h.centre[0], h.centre[1], h.centre[2], view.q]);
            Some(if opening {
                let closing = match self.closing_axis {
                    ClosingAxis::X => 0,
                    ClosingAxis::Y => 1,
                };
                let want = front_grasp::front_frame(h.out, axis, closing, frame);
                let e = front_grasp::orientation_error(frame, &want);
                let turn = (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt();
                (front_grasp::pull(hand, &h, turn), Some(e))
            } else {
                // Pushed in with the fingers pitched towards the cabinet: the wrist and the
                // forearm stay back from its front and top ([`articulate::PUSH_PITCH`]).
                let cmd = contact_skills::push_in(hand, &h);
                let down = self.reference_axis.map_or([0.0, 0.0, -1.0], |r| r.1);
                let want = articulate::pitched(down, h.out, articulate::PUSH_PITCH);
                let c = frame[axis.0];
                let a = [axis.1 * c[0], axis.1 * c[1], axis.1 * c[2]];
                let e = [
                    a[1] * want[2] - a[2] * want[1],
                    a[2] * want[0] - a[0] * want[2],
                    cmd.yaw_error,
                ];
                (cmd, Some(e))
            })
        } else {
            let (_, _, radius, _) = articulate::push_point(&view, pg.sign)?;
            if opening && radius > articulate::DOOR_RADIUS {
                return None;
            }
            contact_skills::turn(hand, &view, pg.sign).map(|c| (c, None))
        }
    }

    fn finish(&mut self, mut a: [f32; 7], noisy: bool) -> [f32; 7] {
        if let (true, Some((n, rng))) = (noisy, self.noise.as_mut()) {
            for v in a.iter_mut().take(6) {
                *v = (*v + n.sample(rng)).clamp(-1.0, 1.0);
            }
        }
        a
    }
}

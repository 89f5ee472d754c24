//! The Gymnasium-style tabletop environment.

use crate::error::SimError;
use crate::obs::{ObjectPose, Observation, RgbImage, quat_to_axis_angle};
use crate::scene::{CameraSpec, Scene};
use crate::world::World;
use phaselora_gym::wrappers::TimeLimit;
use phaselora_gym::{BoxSpace, Env, Info, InfoValue, Space, Step};
use phaselora_urdf::RobotDescription;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;

/// Seed used by the first `reset(None)`.
pub const DEFAULT_SEED: u64 = 0;

/// Something that turns the world's state into camera images (implemented by the render
/// crate; the simulator never depends on a renderer).
pub trait CameraRenderer: Send {
    /// Renders every camera of `cameras` for the current state of `world`.
    fn render(
        &mut self,
        world: &World,
        cameras: &[CameraSpec],
    ) -> Result<Vec<(String, RgbImage)>, String>;
}

/// A LIBERO-style tabletop task with the scene's robot (Piper or Panda) under OSC_POSE delta
/// control.
///
/// Action: `[dx, dy, dz, drx, dry, drz, gripper]` in `[-1, 1]^7` (robosuite OSC_POSE;
/// 0.05 m and 0.5 rad per unit; gripper -1 opens, +1 closes). Out-of-range entries are
/// clipped (`info["action_clipped"]`), a wrong length or a non-finite entry is rejected with
/// [`SimError::InvalidAction`] and leaves the state untouched. Reward 1 and `terminated` when
/// the scene's goal holds; the env itself never truncates (wrap it in [`TimeLimit`], as
/// [`make`] does with the scene's `max_episode_steps`).
pub struct TabletopEnv {
    scene: Arc<Scene>,
    description: Arc<RobotDescription>,
    world: Option<World>,
    rng: ChaCha8Rng,
    action_space: Space,
    observation_space: Space,
    renderer: Option<Box<dyn CameraRenderer>>,
    init_states: Option<Arc<crate::world::InitStates>>,
    events: Option<crate::events::EventDetector>,
}

/// Loads a scene file and wraps its env in a [`TimeLimit`] of the scene's `max_episode_steps`.
pub fn make(scene_path: impl AsRef<Path>) -> Result<TimeLimit<TabletopEnv>, SimError> {
    let env = TabletopEnv::from_file(scene_path)?;
    let max = env.scene.spec.max_episode_steps as u64;
    Ok(TimeLimit::new(env, max))
}

impl TabletopEnv {
    /// Loads the scene file and its robot.
    pub fn from_file(scene_path: impl AsRef<Path>) -> Result<Self, SimError> {
        let scene = Scene::load(scene_path)?;
        Self::new(Arc::new(scene))
    }

    /// An env for a loaded scene (the world is built at the first `reset`).
    pub fn new(scene: Arc<Scene>) -> Result<Self, SimError> {
        let description =
            RobotDescription::from_file(&scene.urdf_path).map_err(|source| SimError::Urdf {
                path: scene.urdf_path.clone(),
                source,
            })?;
        Ok(Self::with_robot(scene, Arc::new(description)))
    }

    /// An env sharing an already parsed robot description (cheap to create many).
    pub fn with_robot(scene: Arc<Scene>, description: Arc<RobotDescription>) -> Self {
        let action_space = Space::Box(BoxSpace::uniform(-1.0, 1.0, vec![7]).expect("valid box"));
        let observation_space = observation_space(&scene);
        Self {
            scene,
            description,
            world: None,
            rng: ChaCha8Rng::seed_from_u64(DEFAULT_SEED),
            action_space,
            observation_space,
            renderer: None,
            init_states: None,
            events: None,
        }
    }

    /// The scene's fixed initial states (loaded on first use); an error if it has none.
    pub fn init_states(&mut self) -> Result<Arc<crate::world::InitStates>, SimError> {
        if let Some(s) = &self.init_states {
            return Ok(s.clone());
        }
        let path = self.init_state_path().ok_or_else(|| SimError::InitState {
            path: self.scene.path.clone(),
            reason: "the scene names no `init_states` file".into(),
        })?;
        let states = Arc::new(crate::world::InitStates::load(&path)?);
        self.init_states = Some(states.clone());
        Ok(states)
    }

    fn init_state_path(&self) -> Option<std::path::PathBuf> {
        let rel = self.scene.spec.init_states.as_ref()?;
        Some(self.scene.path.parent().unwrap_or(Path::new(".")).join(rel))
    }

    /// Attaches a camera renderer; observations then carry the scene's camera images.
    pub fn set_renderer(&mut self, renderer: Box<dyn CameraRenderer>) {
        self.renderer = Some(renderer);
    }

    /// The scene.
    pub fn scene(&self) -> &Arc<Scene> {
        &self.scene
    }

    /// The world of the current episode (`None` before the first reset).
    pub fn world(&self) -> Option<&World> {
        self.world.as_ref()
    }

    /// The world, mutably (tests and tools).
    pub fn world_mut(&mut self) -> Option<&mut World> {
        self.world.as_mut()
    }

    fn observe(&mut self) -> Result<Observation, SimError> {
        let world = self.world.as_ref().expect("reset before observing");
        let mut obs = observe_state(world);
        if let Some(r) = self.renderer.as_mut()
            && !self.scene.spec.cameras.is_empty()
        {
            obs.images = r
                .render(world, &self.scene.spec.cameras)
                .map_err(SimError::Render)?;
        }
        Ok(obs)
    }
}

/// The state part of an observation (no images).
pub fn observe_state(world: &World) -> Observation {
    let robot = world.robot();
    let (q, qd) = robot.arm_state(world.multibody_joints());
    let site = robot.site_pose(world.bodies());
    let quat = [
        site.rotation.x,
        site.rotation.y,
        site.rotation.z,
        site.rotation.w,
    ];
    let objects = world
        .objects()
        .iter()
        .map(|o| {
            let p = world.bodies()[o.body].position();
            ObjectPose {
                name: o.name.clone(),
                position: p.translation.into(),
                quaternion: [p.rotation.x, p.rotation.y, p.rotation.z, p.rotation.w],
            }
        })
        .collect();
    Observation {
        joint_positions: q,
        joint_velocities: qd,
        grasp_site_position: site.translation.into(),
        grasp_site_quaternion: quat,
        grasp_site_axis_angle: quat_to_axis_angle(quat),
        finger_positions: robot.finger_positions(world.multibody_joints()),
        gripper_command: world.gripper_command(),
        objects,
        images: Vec::new(),
    }
}

fn unbounded(n: usize) -> Space {
    Space::Box(BoxSpace::uniform(f32::NEG_INFINITY, f32::INFINITY, vec![n]).expect("valid box"))
}

fn observation_space(scene: &Scene) -> Space {
    let mut m = BTreeMap::new();
    m.insert("joint_positions".into(), unbounded(6));
    m.insert("joint_velocities".into(), unbounded(6));
    m.insert("grasp_site_position".into(), unbounded(3));
    m.insert(
        "grasp_site_quaternion".into(),
        Space::Box(BoxSpace::uniform(-1.0, 1.0, vec![4]).expect("box")),
    );
    m.insert("grasp_site_axis_angle".into(), unbounded(3));
    m.insert(
        "finger_positions".into(),
        Space::Box(BoxSpace::uniform(-0.036, 0.036, vec![2]).expect("box")),
    );
    m.insert(
        "gripper_command".into(),
        Space::Box(BoxSpace::uniform(-1.0, 1.0, vec![1]).expect("box")),
    );
    for o in &scene.spec.objects {
        m.insert(format!("objects/{}/position", o.name), unbounded(3));
        m.insert(
            format!("objects/{}/quaternion", o.name),
            Space::Box(BoxSpace::uniform(-1.0, 1.0, vec![4]).expect("box")),
        );
    }
    for c in &scene.spec.cameras {
        m.insert(
            format!("images/{}", c.name),
            Space::Image {
                height: c.height as usize,
                width: c.width as usize,
                channels: 3,
            },
        );
    }
    Space::Dict(m)
}

impl Env for TabletopEnv {
    type Obs = Observation;
    type Error = SimError;

    /// `options["init_state"] = Int(k)` puts the world into the scene's fixed initial state k
    /// (LIBERO's `env.set_init_state(init_states[k])`); otherwise objects are placed by
    /// sampling the scene's init regions with the seed.
    fn reset(
        &mut self,
        seed: Option<u64>,
        options: Option<&Info>,
    ) -> Result<(Observation, Info), SimError> {
        if let Some(s) = seed {
            self.rng = ChaCha8Rng::seed_from_u64(s);
        }
        let init_state = match options.and_then(|o| o.get("init_state")) {
            None => None,
            Some(InfoValue::Int(k)) if *k >= 0 => Some(*k as usize),
            Some(other) => {
                return Err(SimError::InvalidOption {
                    reason: format!("init_state must be a non-negative integer, got {other:?}"),
                });
            }
        };
        let settle = if init_state.is_some() {
            0
        } else {
            crate::world::SETTLE_SUBSTEPS
        };
        let mut world = World::build(self.scene.clone(), &self.description, &mut self.rng, settle)?;
        if let Some(k) = init_state {
            let states = self.init_states()?;
            let path = self.init_state_path().unwrap_or_default();
            let state = states
                .init_states
                .get(k)
                .ok_or_else(|| SimError::InitState {
                    path: path.clone(),
                    reason: format!(
                        "init_state {k} out of range (the file has {})",
                        states.init_states.len()
                    ),
                })?;
            world.apply_init_state(state, &path)?;
        }
        self.events = Some(crate::events::EventDetector::new(&world));
        self.world = Some(world);
        let obs = self.observe()?;
        let mut info = Info::new();
        info.insert(
            "instruction".into(),
            InfoValue::Text(self.scene.spec.instruction.clone()),
        );
        Ok((obs, info))
    }

    fn step(&mut self, action: &[f32]) -> Result<Step<Observation>, SimError> {
        if action.len() != 7 {
            return Err(SimError::InvalidAction {
                reason: format!(
                    "expected 7 entries [dx, dy, dz, drx, dry, drz, gripper], got {}",
                    action.len()
                ),
            });
        }
        if let Some(i) = action.iter().position(|v| !v.is_finite()) {
            return Err(SimError::InvalidAction {
                reason: format!("entry {i} is not finite ({})", action[i]),
            });
        }
        let world = self.world.as_mut().ok_or_else(|| SimError::InvalidAction {
            reason: "step called before reset".into(),
        })?;
        let mut a = [0f32; 7];
        let mut clipped = false;
        for (dst, &src) in a.iter_mut().zip(action) {
            *dst = src.clamp(-1.0, 1.0);
            clipped |= *dst != src;
        }
        let report = world.control_step(&a);
        let success = world.success();
        let time = world.time();
        let detector = self
            .events
            .get_or_insert_with(|| crate::events::EventDetector::new(world));
        let events = detector.update(world, a[6]);
        let mut info = Info::new();
        crate::events::report(&events, detector.held(world), &mut info);
        let obs = self.observe()?;
        info.insert("success".into(), InfoValue::Bool(success));
        info.insert("action_clipped".into(), InfoValue::Bool(clipped));
        info.insert(
            "torque_clipped".into(),
            InfoValue::Bool(report.torque_clipped),
        );
        info.insert("sim_time".into(), InfoValue::Float(time));
        Ok(Step {
            obs,
            reward: if success { 1.0 } else { 0.0 },
            terminated: success,
            truncated: false,
            info,
        })
    }

    fn action_space(&self) -> &Space {
        &self.action_space
    }

    fn observation_space(&self) -> &Space {
        &self.observation_space
    }
}

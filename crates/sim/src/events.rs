//! Manipulation events detected from the simulator's contacts, not guessed from actions.
//!
//! Once per control step, [`EventDetector::update`] reads the narrow phase:
//! - **grasp** (object `O`): both fingers touch `O`, the gripper is commanded closed and `O` has
//!   left its support (no contact with anything but the robot);
//! - **release**: the held object no longer touches either finger;
//! - **place**: the released object comes to rest (speed below [`REST_SPEED`] for
//!   [`REST_STEPS`] control steps) on a target: the scene goal about `O` holds, or it rests on
//!   another object or a fixture; resting on the bare table away from any goal is a **drop**;
//! - **gripper_close** / **gripper_open**: the sign of the commanded gripper action changed
//!   (the paper's gripper-transition proxy, Sec. 5).
//!
//! [`crate::TabletopEnv`] reports them in every step's `info` (`event_grasp`, `event_release`,
//! `event_place`, `event_drop`, `event_gripper_close`, `event_gripper_open` flags, `events` as
//! text, `held_object`).

use crate::world::World;
use phaselora_gym::{Info, InfoValue};
use rapier3d::prelude::*;

/// Linear speed (m/s) below which a released object counts as at rest.
pub const REST_SPEED: f32 = 0.02;
/// Angular speed (rad/s) below which a released object counts as at rest.
pub const REST_ANGULAR_SPEED: f32 = 0.3;
/// Consecutive control steps at rest before a place (or drop) is reported.
pub const REST_STEPS: u32 = 2;

/// What happened.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum EventKind {
    /// An object was lifted off its support between both fingers.
    Grasp,
    /// The held object lost finger contact.
    Release,
    /// The released object came to rest on a target.
    Place,
    /// The released object came to rest on the bare table, away from its goal.
    Drop,
    /// The commanded gripper action turned to closing.
    GripperClose,
    /// The commanded gripper action turned to opening.
    GripperOpen,
}

impl EventKind {
    /// All kinds, in report order.
    pub const ALL: [EventKind; 6] = [
        EventKind::Grasp,
        EventKind::Release,
        EventKind::Place,
        EventKind::Drop,
        EventKind::GripperClose,
        EventKind::GripperOpen,
    ];

    /// Snake-case name (`grasp`, `gripper_close`, ...), also the `info` key suffix.
    pub fn name(self) -> &'static str {
        match self {
            EventKind::Grasp => "grasp",
            EventKind::Release => "release",
            EventKind::Place => "place",
            EventKind::Drop => "drop",
            EventKind::GripperClose => "gripper_close",
            EventKind::GripperOpen => "gripper_open",
        }
    }

    /// Parses [`EventKind::name`].
    pub fn from_name(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == s)
    }

    /// Whether this is a gripper-command transition (the paper's proxy).
    pub fn is_gripper_transition(self) -> bool {
        matches!(self, EventKind::GripperClose | EventKind::GripperOpen)
    }
}

/// One detected event.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Event {
    /// Kind.
    pub kind: EventKind,
    /// The object concerned (none for gripper transitions).
    pub object: Option<String>,
    /// Where a placed or dropped object rests (goal target, object, fixture or `table`).
    pub target: Option<String>,
}

impl Event {
    /// `kind`, `kind:object` or `kind:object@target`.
    pub fn label(&self) -> String {
        let mut s = self.kind.name().to_owned();
        if let Some(o) = &self.object {
            s.push(':');
            s.push_str(o);
        }
        if let Some(t) = &self.target {
            s.push('@');
            s.push_str(t);
        }
        s
    }
}

/// Per-episode detector state (create one per reset).
#[derive(Debug, Clone)]
pub struct EventDetector {
    /// Index of the held object.
    held: Option<usize>,
    /// Released object being watched until it rests, with its count of steps at rest.
    falling: Option<(usize, u32)>,
    /// Sign of the last non-zero gripper action (true = closing).
    closing: bool,
}

impl EventDetector {
    /// A detector for a freshly reset world (gripper state taken from its internal command).
    pub fn new(world: &World) -> Self {
        Self {
            held: None,
            falling: None,
            closing: world.gripper_command() > 0.0,
        }
    }

    /// Name of the held object.
    pub fn held<'w>(&self, world: &'w World) -> Option<&'w str> {
        self.held.map(|i| world.objects[i].name.as_str())
    }

    /// Events of the control step just simulated with gripper action `gripper_action`.
    pub fn update(&mut self, world: &World, gripper_action: f32) -> Vec<Event> {
        let mut out = Vec::new();
        let commanded = if gripper_action > 0.0 {
            Some(true)
        } else if gripper_action < 0.0 {
            Some(false)
        } else {
            None
        };
        if let Some(c) = commanded
            && c != self.closing
        {
            self.closing = c;
            out.push(Event {
                kind: if c {
                    EventKind::GripperClose
                } else {
                    EventKind::GripperOpen
                },
                object: None,
                target: None,
            });
        }
        let fingers = finger_bodies(world);
        let name = |i: usize| Some(world.objects[i].name.clone());
        match self.held {
            Some(i) => {
                let body = world.objects[i].body;
                if !fingers.iter().any(|&f| world.bodies_in_contact(body, f)) {
                    self.held = None;
                    self.falling = Some((i, 0));
                    out.push(Event {
                        kind: EventKind::Release,
                        object: name(i),
                        target: None,
                    });
                }
            }
            None if self.closing && fingers.len() >= 2 => {
                let grasped = (0..world.objects.len()).find(|&i| {
                    let body = world.objects[i].body;
                    fingers.iter().all(|&f| world.bodies_in_contact(body, f))
                        && supports(world, i).is_empty()
                });
                if let Some(i) = grasped {
                    self.held = Some(i);
                    self.falling = None;
                    out.push(Event {
                        kind: EventKind::Grasp,
                        object: name(i),
                        target: None,
                    });
                }
            }
            None => {}
        }
        if let Some((i, rest)) = self.falling {
            let b = &world.phys.bodies[world.objects[i].body];
            let at_rest =
                b.linvel().length() < REST_SPEED && b.angvel().length() < REST_ANGULAR_SPEED;
            let rest = if at_rest { rest + 1 } else { 0 };
            self.falling = Some((i, rest));
            if rest >= REST_STEPS {
                self.falling = None;
                let (kind, target) = resting_place(world, i);
                out.push(Event {
                    kind,
                    object: name(i),
                    target: Some(target),
                });
            }
        }
        out
    }
}

/// The finger link bodies (leader first).
fn finger_bodies(world: &World) -> Vec<RigidBodyHandle> {
    let r = &world.robot;
    r.fingers.iter().map(|&j| r.loaded.joints[j].body).collect()
}

fn is_robot_body(world: &World, body: RigidBodyHandle) -> bool {
    world.robot.loaded.links.iter().any(|l| l.body == body)
}

/// What object `i` touches apart from the robot: names of objects and fixtures, `table`.
fn supports(world: &World, i: usize) -> Vec<String> {
    let o = &world.objects[i];
    let mut out = Vec::new();
    for &c in &o.colliders {
        for pair in world.phys.narrow_phase.contact_pairs_with(c) {
            if !pair.has_any_active_contact() {
                continue;
            }
            let other = if pair.collider1 == c {
                pair.collider2
            } else {
                pair.collider1
            };
            let parent = world.phys.colliders.get(other).and_then(|c| c.parent());
            if parent == Some(o.body) || parent.is_some_and(|p| is_robot_body(world, p)) {
                continue;
            }
            let n = if other == world.table {
                "table".to_owned()
            } else if let Some(x) = world.objects.iter().find(|x| x.colliders.contains(&other)) {
                x.name.clone()
            } else if let Some(f) = world.fixtures.iter().find(|f| f.colliders.contains(&other)) {
                f.name.clone()
            } else {
                "world".to_owned()
            };
            if !out.contains(&n) {
                out.push(n);
            }
        }
    }
    out
}

/// Place (with the goal target or the supporting object/fixture) or drop (on the table).
fn resting_place(world: &World, i: usize) -> (EventKind, String) {
    let name = &world.objects[i].name;
    if let Some(g) = world
        .scene
        .spec
        .goal
        .iter()
        .find(|g| g.args.first() == Some(name) && world.predicate_holds(g))
    {
        return (EventKind::Place, g.args.get(1).cloned().unwrap_or_default());
    }
    let s = supports(world, i);
    match s.iter().find(|n| *n != "table") {
        Some(n) => (EventKind::Place, n.clone()),
        None => (EventKind::Drop, s.first().cloned().unwrap_or_default()),
    }
}

/// Writes a step's events into `info`: one `event_<kind>` flag per kind, `events` (labels,
/// space-separated) and `held_object` (empty when nothing is held).
pub fn report(events: &[Event], held: Option<&str>, info: &mut Info) {
    for k in EventKind::ALL {
        info.insert(
            format!("event_{}", k.name()),
            InfoValue::Bool(events.iter().any(|e| e.kind == k)),
        );
    }
    let labels: Vec<String> = events.iter().map(Event::label).collect();
    info.insert("events".into(), InfoValue::Text(labels.join(" ")));
    info.insert(
        "held_object".into(),
        InfoValue::Text(held.unwrap_or("").to_owned()),
    );
}

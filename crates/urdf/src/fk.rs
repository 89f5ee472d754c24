//! Forward kinematics in f64, independent of any physics engine.

use std::collections::{BTreeMap, HashMap};

use nalgebra::Isometry3;

use crate::model::{JointKind, RobotDescription};

/// Joint positions looked up by joint name (rad for revolute, m for prismatic).
///
/// Implemented for maps and slices of `(name, value)` pairs so that callers can pass whatever
/// they hold: `&[("joint1".to_string(), 0.3)]`, `&[("joint1", 0.3)]`, a `HashMap<&str, f64>`...
pub trait JointValues {
    /// The position of joint `name`, if given.
    fn joint_value(&self, name: &str) -> Option<f64>;
}

impl<K: AsRef<str>> JointValues for [(K, f64)] {
    fn joint_value(&self, name: &str) -> Option<f64> {
        self.iter()
            .rev()
            .find(|(k, _)| k.as_ref() == name)
            .map(|(_, v)| *v)
    }
}

impl<K: AsRef<str>, const N: usize> JointValues for [(K, f64); N] {
    fn joint_value(&self, name: &str) -> Option<f64> {
        self.as_slice().joint_value(name)
    }
}

impl<K: AsRef<str>> JointValues for Vec<(K, f64)> {
    fn joint_value(&self, name: &str) -> Option<f64> {
        self.as_slice().joint_value(name)
    }
}

impl<K: std::borrow::Borrow<str> + std::hash::Hash + Eq, S: std::hash::BuildHasher> JointValues
    for HashMap<K, f64, S>
{
    fn joint_value(&self, name: &str) -> Option<f64> {
        self.get(name).copied()
    }
}

impl<K: std::borrow::Borrow<str> + Ord> JointValues for BTreeMap<K, f64> {
    fn joint_value(&self, name: &str) -> Option<f64> {
        self.get(name).copied()
    }
}

impl RobotDescription {
    /// The position of every joint for the given values: joints absent from `q` are at 0,
    /// mimic joints follow their leader (`multiplier * q_leader + offset`, whatever `q` says
    /// about them), fixed joints are at 0. Values are not clamped to the limits.
    pub fn resolve_joint_positions<Q: JointValues + ?Sized>(&self, q: &Q) -> BTreeMap<String, f64> {
        let mut out = BTreeMap::new();
        for j in self.joints() {
            if j.kind.is_movable() && j.mimic.is_none() {
                out.insert(j.name.clone(), q.joint_value(&j.name).unwrap_or(0.0));
            }
        }
        for j in self.joints() {
            let value = match (&j.mimic, j.kind.is_movable()) {
                (Some(m), _) => {
                    m.multiplier * out.get(&m.leader).copied().unwrap_or(0.0) + m.offset
                }
                (None, false) => 0.0,
                (None, true) => continue,
            };
            out.insert(j.name.clone(), value);
        }
        out
    }

    /// The pose of every link frame in the root link's frame, for joint positions `q`
    /// (see [`Self::resolve_joint_positions`] for defaults and mimic joints).
    pub fn forward_kinematics<Q: JointValues + ?Sized>(
        &self,
        q: &Q,
    ) -> BTreeMap<String, Isometry3<f64>> {
        let positions = self.resolve_joint_positions(q);
        let mut poses: BTreeMap<String, Isometry3<f64>> = BTreeMap::new();
        poses.insert(self.root_link().name.clone(), Isometry3::identity());
        // Tree order guarantees the parent pose is known before the child's.
        for j in self.joints() {
            let parent = poses
                .get(&j.parent)
                .copied()
                .unwrap_or_else(Isometry3::identity);
            let value = positions.get(&j.name).copied().unwrap_or(0.0);
            poses.insert(j.child.clone(), parent * j.transform(value));
        }
        poses
    }

    /// The pose of one link in the root frame (`None` if the link does not exist).
    pub fn link_pose<Q: JointValues + ?Sized>(&self, q: &Q, link: &str) -> Option<Isometry3<f64>> {
        self.link(link)?;
        self.forward_kinematics(q).remove(link)
    }
}

impl RobotDescription {
    /// The joint efforts (N·m for rotations, N for translations) that hold the robot still
    /// against `gravity` (m/s², expressed in the root link frame) at positions `q`: the negated
    /// generalized gravity force, `tau_j = -sum_{i below j} J_ij^T m_i g`. Computed from the URDF
    /// inertials in f64, one entry per movable joint (mimic joints included: each joint carries its
    /// own load, so a mimic coupling sees none).
    pub fn gravity_compensation<Q: JointValues + ?Sized>(
        &self,
        q: &Q,
        gravity: nalgebra::Vector3<f64>,
    ) -> BTreeMap<String, f64> {
        let poses = self.forward_kinematics(q);
        // Mass and first moment (m * com, root frame) of each link's subtree, leaves first.
        let mut subtree: BTreeMap<&str, (f64, nalgebra::Vector3<f64>)> = BTreeMap::new();
        for link in self.links().iter().rev() {
            let own = link
                .inertial
                .as_ref()
                .map_or((0.0, nalgebra::Vector3::zeros()), |i| {
                    let com = poses[&link.name] * nalgebra::Point3::from(i.com());
                    (i.mass, com.coords * i.mass)
                });
            let entry = subtree
                .entry(link.name.as_str())
                .or_insert((0.0, nalgebra::Vector3::zeros()));
            entry.0 += own.0;
            entry.1 += own.1;
            if let Some(joint) = self.parent_joint(&link.name) {
                let (m, mc) = subtree[link.name.as_str()];
                let parent = subtree
                    .entry(joint.parent.as_str())
                    .or_insert((0.0, nalgebra::Vector3::zeros()));
                parent.0 += m;
                parent.1 += mc;
            }
        }
        let mut out = BTreeMap::new();
        for joint in self.joints().iter().filter(|j| j.kind.is_movable()) {
            let frame = poses[&joint.child];
            let axis = frame.rotation * joint.axis.into_inner();
            let (m, mc) = subtree[joint.child.as_str()];
            let generalized = match joint.kind {
                JointKind::Prismatic => axis.dot(&(gravity * m)),
                _ => {
                    let lever = mc - frame.translation.vector * m;
                    axis.dot(&lever.cross(&gravity))
                }
            };
            out.insert(joint.name.clone(), -generalized);
        }
        out
    }
}

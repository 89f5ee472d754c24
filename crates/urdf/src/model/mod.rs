//! The parsed and validated robot description ([`RobotDescription`]).
//!
//! This module holds the description types and their accessors; `parse` has the entry points
//! (`from_file`, `from_str`, `from_urdf_robot`) and the tree validation, `convert` the per-element
//! conversion from urdf-rs with field checks.

use std::collections::HashMap;
use std::path::PathBuf;

use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};

#[cfg(doc)] // only named in doc links
use crate::error::UrdfError;

mod convert;
mod parse;

/// How strictly [`RobotDescription::from_str_with`] treats references to other files.
#[derive(Clone, Debug)]
pub struct ParseOptions {
    /// Check that every collision mesh file exists (default `true`).
    ///
    /// Set it to `false` to read a URDF only for its kinematics, e.g. an upstream file whose
    /// `package://` meshes are not installed. [`RobotDescription::build_multibody`] still needs
    /// the files of mesh colliders and reports [`UrdfError::MissingMesh`] if they are absent.
    pub check_mesh_files: bool,
}

impl Default for ParseOptions {
    fn default() -> Self {
        Self {
            check_mesh_files: true,
        }
    }
}

impl ParseOptions {
    /// Options for kinematics-only use: mesh files are not looked for.
    pub fn kinematics_only() -> Self {
        Self {
            check_mesh_files: false,
        }
    }
}

/// The kind of a joint. Floating, planar and spherical URDF joints are rejected at parse time.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum JointKind {
    /// Rotation about `axis`, limited to `[lower, upper]` rad.
    Revolute,
    /// Rotation about `axis`, unlimited (limits are `-inf..inf`).
    Continuous,
    /// Translation along `axis`, limited to `[lower, upper]` m.
    Prismatic,
    /// No motion: the child link is rigidly attached to its parent.
    Fixed,
}

impl JointKind {
    /// Whether the joint has one degree of freedom (everything but `Fixed`).
    pub fn is_movable(self) -> bool {
        self != JointKind::Fixed
    }
}

/// Mass properties of a link (URDF `<inertial>`), in the link frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Inertial {
    /// Mass in kg (> 0).
    pub mass: f64,
    /// Frame of the centre of mass in the link frame; `inertia` is expressed in its axes.
    pub origin: Isometry3<f64>,
    /// Inertia tensor about the centre of mass, in `origin`'s axes (kg·m²), symmetric PSD.
    pub inertia: Matrix3<f64>,
}

impl Inertial {
    /// Centre of mass in the link frame (m).
    pub fn com(&self) -> Vector3<f64> {
        self.origin.translation.vector
    }
}

/// A collision shape in URDF conventions: cylinders and capsules are along their local z.
#[derive(Clone, Debug, PartialEq)]
pub enum Geometry {
    /// A box with full side lengths `size` (m), centred on its origin.
    Box {
        /// Full extents along x, y, z (m).
        size: Vector3<f64>,
    },
    /// A cylinder along local z, centred on its origin.
    Cylinder {
        /// Radius (m).
        radius: f64,
        /// Full length along z (m).
        length: f64,
    },
    /// A capsule along local z: a cylinder of `length` with hemispherical caps of `radius`.
    Capsule {
        /// Radius (m).
        radius: f64,
        /// Length of the cylindrical part (m); total length is `length + 2 radius`.
        length: f64,
    },
    /// A sphere centred on its origin.
    Sphere {
        /// Radius (m).
        radius: f64,
    },
    /// A triangle mesh (STL); the loader uses its convex hull.
    Mesh {
        /// The `filename` attribute as written.
        filename: String,
        /// The file it resolves to (see [`RobotDescription::from_str`]).
        path: PathBuf,
        /// Per-axis scale.
        scale: Vector3<f64>,
    },
}

/// One `<collision>` element.
#[derive(Clone, Debug, PartialEq)]
pub struct Collision {
    /// The optional `name` attribute.
    pub name: Option<String>,
    /// Pose of the shape in the link frame.
    pub origin: Isometry3<f64>,
    /// The shape.
    pub geometry: Geometry,
}

/// One `<link>`.
#[derive(Clone, Debug, PartialEq)]
pub struct Link {
    /// The link name.
    pub name: String,
    /// Mass properties; `None` when the URDF gives none (or a zero mass).
    pub inertial: Option<Inertial>,
    /// Collision shapes (visual elements are ignored).
    pub collisions: Vec<Collision>,
}

/// Joint limits. Position limits are `-inf..inf` for continuous and fixed joints.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    /// Lower position limit (rad or m).
    pub lower: f64,
    /// Upper position limit (rad or m).
    pub upper: f64,
    /// Maximum effort (N·m or N); as written (URDF 1.0 default 0, URDF 1.2 default inf).
    pub effort: f64,
    /// Maximum speed (rad/s or m/s); as written.
    pub velocity: f64,
}

/// A `<mimic>` relation: `q = multiplier * q_leader + offset`.
#[derive(Clone, Debug, PartialEq)]
pub struct Mimic {
    /// The joint followed.
    pub leader: String,
    /// Gain (default 1).
    pub multiplier: f64,
    /// Offset (default 0).
    pub offset: f64,
}

/// One `<joint>`.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// The joint name.
    pub name: String,
    /// Its kind.
    pub kind: JointKind,
    /// Parent link name.
    pub parent: String,
    /// Child link name.
    pub child: String,
    /// Pose of the child link frame in the parent link frame at q = 0.
    pub origin: Isometry3<f64>,
    /// Unit motion axis in the joint (= child link) frame; `+x` for fixed joints.
    pub axis: Unit<Vector3<f64>>,
    /// Limits.
    pub limits: JointLimits,
    /// Viscous damping (`<dynamics damping>`, N·m·s/rad or N·s/m), default 0.
    pub damping: f64,
    /// Dry friction (`<dynamics friction>`, N·m or N), default 0.
    pub friction: f64,
    /// The mimic relation, if any.
    pub mimic: Option<Mimic>,
}

impl Joint {
    /// The transform from the child link frame to the parent link frame at position `q`.
    pub fn transform(&self, q: f64) -> Isometry3<f64> {
        match self.kind {
            JointKind::Fixed => self.origin,
            JointKind::Revolute | JointKind::Continuous => {
                self.origin * UnitQuaternion::from_axis_angle(&self.axis, q)
            }
            JointKind::Prismatic => self.origin * Translation3::from(self.axis.into_inner() * q),
        }
    }
}

/// A parsed, validated URDF: a tree of links and joints.
///
/// `links()` and `joints()` are in a deterministic tree order: depth-first from the root, children
/// in the order their joints appear in the file; `joints()[i]` is the parent joint of
/// `links()[i + 1]`.
#[derive(Clone, Debug)]
pub struct RobotDescription {
    name: String,
    links: Vec<Link>,
    joints: Vec<Joint>,
    link_index: HashMap<String, usize>,
    joint_index: HashMap<String, usize>,
}

impl RobotDescription {
    /// The `<robot name>`.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The root link (the one link without a parent joint).
    pub fn root_link(&self) -> &Link {
        &self.links[0]
    }

    /// All links in tree order (root first).
    pub fn links(&self) -> &[Link] {
        &self.links
    }

    /// All joints in tree order: `joints()[i]` is the parent joint of `links()[i + 1]`.
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// A link by name.
    pub fn link(&self, name: &str) -> Option<&Link> {
        self.link_index.get(name).map(|&i| &self.links[i])
    }

    /// A joint by name.
    pub fn joint(&self, name: &str) -> Option<&Joint> {
        self.joint_index.get(name).map(|&i| &self.joints[i])
    }

    /// The joint whose child is `link` (`None` for the root or an unknown link).
    pub fn parent_joint(&self, link: &str) -> Option<&Joint> {
        let i = *self.link_index.get(link)?;
        (i > 0).then(|| &self.joints[i - 1])
    }

    /// Names of the independently actuated joints (movable and not mimic), in tree order.
    pub fn actuated_joints(&self) -> Vec<&str> {
        self.joints
            .iter()
            .filter(|j| j.kind.is_movable() && j.mimic.is_none())
            .map(|j| j.name.as_str())
            .collect()
    }

    /// Total mass of all links (kg).
    pub fn total_mass(&self) -> f64 {
        self.links
            .iter()
            .filter_map(|l| l.inertial.as_ref())
            .map(|i| i.mass)
            .sum()
    }
}

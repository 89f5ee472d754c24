//! The typed error of this crate. Every variant names the URDF element it is about.

use std::path::PathBuf;

/// Everything that can go wrong while reading, validating or loading a URDF.
///
/// Elements are named the way a reader finds them in the file: `link 'gripper_base'`,
/// `joint 'joint3'`, and fields by their XML path inside that element (`origin.xyz`,
/// `inertial.inertia.ixx`, `limit.lower`).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum UrdfError {
    /// The URDF file could not be read.
    #[error("cannot read URDF file {path}: {source}")]
    Io {
        /// The file that was read.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The XML is not well-formed or not a URDF `<robot>` (reported by urdf-rs).
    #[error("malformed URDF: {message}")]
    Xml {
        /// The parser's message.
        message: String,
    },
    /// A number is not a number (`abc`), or a vector has the wrong number of entries.
    #[error("{element}: field {field} = \"{value}\" is not a valid number list ({reason})")]
    InvalidNumber {
        /// The element, e.g. `joint 'joint2'`.
        element: String,
        /// The field, e.g. `origin.rpy`.
        field: String,
        /// The text found.
        value: String,
        /// Why it was rejected.
        reason: String,
    },
    /// A number is NaN or infinite where a finite value is required.
    #[error("{element}: field {field} is not finite ({value})")]
    NonFinite {
        /// The element, e.g. `link 'link2'`.
        element: String,
        /// The field, e.g. `inertial.mass`.
        field: String,
        /// The value found.
        value: f64,
    },
    /// A number is finite but physically invalid (negative mass, lower > upper limit, ...).
    #[error("{element}: field {field} is invalid: {reason}")]
    InvalidValue {
        /// The element.
        element: String,
        /// The field.
        field: String,
        /// Why the value is invalid.
        reason: String,
    },
    /// The robot has no `<link>`.
    #[error("the robot has no links")]
    NoLinks,
    /// Two links share a name.
    #[error("link '{link}' is defined more than once")]
    DuplicateLink {
        /// The repeated name.
        link: String,
    },
    /// Two joints share a name.
    #[error("joint '{joint}' is defined more than once")]
    DuplicateJoint {
        /// The repeated name.
        joint: String,
    },
    /// A joint refers to a link that does not exist.
    #[error("joint '{joint}': {role} link '{link}' does not exist")]
    MissingLink {
        /// The joint.
        joint: String,
        /// `"parent"` or `"child"`.
        role: &'static str,
        /// The missing link name.
        link: String,
    },
    /// A link is the child of more than one joint.
    #[error("link '{link}' is the child of several joints: {joints:?}")]
    MultipleParents {
        /// The link.
        link: String,
        /// The joints that claim it as child.
        joints: Vec<String>,
    },
    /// The joints form a cycle (no root, or links not reachable from the root).
    #[error("the kinematic graph has a cycle through links {links:?}")]
    Cycle {
        /// Links on or behind the cycle (not reachable from a root).
        links: Vec<String>,
    },
    /// More than one link has no parent joint: the URDF is a forest, not a tree.
    #[error("the robot has several root links: {roots:?}")]
    MultipleRoots {
        /// The parentless links.
        roots: Vec<String>,
    },
    /// The `type` attribute of a joint is not a URDF joint type.
    #[error("joint '{joint}': unknown joint type '{kind}'")]
    UnknownJointType {
        /// The joint.
        joint: String,
        /// The type string found.
        kind: String,
    },
    /// A valid URDF joint type this loader does not support (floating, planar, spherical).
    #[error(
        "joint '{joint}': joint type '{kind}' is not supported (revolute, continuous, prismatic, fixed are)"
    )]
    UnsupportedJointType {
        /// The joint.
        joint: String,
        /// The type found.
        kind: String,
    },
    /// A `<mimic>` names a joint that does not exist or cannot be mimicked.
    #[error("joint '{joint}': mimic leader '{leader}' {reason}")]
    InvalidMimic {
        /// The mimicking joint.
        joint: String,
        /// The joint named by `<mimic joint=...>`.
        leader: String,
        /// Why it is rejected.
        reason: String,
    },
    /// A collision mesh file does not exist.
    #[error("link '{link}': mesh file {path} does not exist")]
    MissingMesh {
        /// The link owning the collision element.
        link: String,
        /// The resolved path.
        path: PathBuf,
    },
    /// A mesh file exists but could not be read as STL, or its hull is degenerate.
    #[error("link '{link}': mesh file {path}: {reason}")]
    BadMesh {
        /// The link owning the collision element.
        link: String,
        /// The resolved path.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
    /// A name passed to the API (initial joint positions, joint lookups) is unknown.
    #[error("unknown joint '{joint}'")]
    UnknownJoint {
        /// The name.
        joint: String,
    },
    /// Building the multibody failed inside rapier (should not happen for a validated model).
    #[error("rapier refused joint '{joint}': {reason}")]
    Build {
        /// The joint being inserted.
        joint: String,
        /// What happened.
        reason: String,
    },
}

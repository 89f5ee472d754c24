//! Scene-format types of imported (LIBERO) scenes: MuJoCo primitives, articulated parts,
//! threshold tests and sites. See `scenes/README.md` ("LIBERO's 130 tasks").

use serde::Deserialize;

/// A primitive of a compound, in MuJoCo's conventions: `size` holds half sizes (box: 3 half
/// extents; sphere: radius; cylinder and capsule: radius and half length along local z).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GeomSpec {
    /// Primitive type.
    #[serde(rename = "type")]
    pub kind: GeomKind,
    /// Position in the owner frame (m).
    #[serde(default)]
    pub pos: [f32; 3],
    /// Orientation in the owner frame (w, x, y, z).
    #[serde(default = "identity_quat")]
    pub quat: [f32; 4],
    /// Half sizes (see the type).
    #[serde(default)]
    pub size: Vec<f32>,
    /// Hull points (m), in the geom frame given by `pos` and `quat`.
    #[serde(default)]
    pub points: Vec<[f32; 3]>,
}

/// Primitive types of [`GeomSpec`].
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum GeomKind {
    /// Box.
    Box,
    /// Sphere.
    Sphere,
    /// Cylinder.
    Cylinder,
    /// Capsule.
    Capsule,
    /// Convex hull of `points`.
    Hull,
}

pub(crate) fn identity_quat() -> [f32; 4] {
    [1.0, 0.0, 0.0, 0.0]
}

/// A joint-position test (LIBERO's articulation thresholds).
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ThresholdSpec {
    /// `lt` (q < value), `gt` (q > value) or `ge` (q >= value).
    pub op: ThresholdOp,
    /// Threshold (m or rad).
    pub value: f32,
}

/// Comparison of a [`ThresholdSpec`].
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ThresholdOp {
    /// Less than.
    Lt,
    /// Greater than.
    Gt,
    /// Greater or equal.
    Ge,
}

impl ThresholdSpec {
    /// Whether joint position `q` passes.
    pub fn holds(&self, q: f32) -> bool {
        match self.op {
            ThresholdOp::Lt => q < self.value,
            ThresholdOp::Gt => q > self.value,
            ThresholdOp::Ge => q >= self.value,
        }
    }
}

/// Joint type of a moving part.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum JointType {
    /// Revolute.
    Hinge,
    /// Prismatic.
    Slide,
}

/// A moving part of an `articulated` fixture: a body on one hinge or slide joint to the
/// housing (MuJoCo's joint conventions: position 0 at the body's frame as written).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PartSpec {
    /// Joint name; fixed initial states key it `<fixture>_<joint>`.
    pub joint: String,
    /// Hinge or slide.
    #[serde(rename = "type")]
    pub kind: JointType,
    /// Part frame in the fixture frame at q = 0.
    pub frame_position: [f32; 3],
    /// Part frame orientation (w, x, y, z).
    #[serde(default = "identity_quat")]
    pub frame_quat: [f32; 4],
    /// Joint axis in the part frame.
    pub axis: [f32; 3],
    /// Joint anchor in the part frame.
    #[serde(default)]
    pub anchor: [f32; 3],
    /// Joint range (m or rad).
    pub range: [f32; 2],
    /// Joint damping.
    #[serde(default)]
    pub damping: f32,
    /// Part mass (kg).
    pub mass: f32,
    /// Joint position at a seeded reset.
    #[serde(default)]
    pub initial: f32,
    /// Collision geoms in the part frame.
    #[serde(default)]
    pub geoms: Vec<GeomSpec>,
}

/// A box site of an object or fixture used as a region (LIBERO `SiteObject`).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SiteSpec {
    /// Full name (`wooden_cabinet_1_top_region`).
    pub name: String,
    /// Owning object or fixture.
    pub owner: String,
    /// The moving part (joint name) the site rides on, if any.
    #[serde(default)]
    pub part: Option<String>,
    /// Position in the owner (or part) frame.
    pub position: [f32; 3],
    /// Orientation (w, x, y, z).
    #[serde(default = "identity_quat")]
    pub quat: [f32; 4],
    /// Half extents.
    pub half_size: [f32; 3],
}

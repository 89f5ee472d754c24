//! The parsed and validated robot description ([`RobotDescription`]).

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};

use crate::error::UrdfError;
use crate::prescan::prescan;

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

fn pose_to_isometry(pose: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = pose.xyz.0;
    let [r, p, yaw] = pose.rpy.0;
    // URDF rpy: R = Rz(yaw) * Ry(pitch) * Rx(roll), which is nalgebra's from_euler_angles.
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, p, yaw),
    )
}

struct Checker<'a> {
    element: &'a str,
}

impl Checker<'_> {
    fn finite(&self, field: &str, value: f64) -> Result<f64, UrdfError> {
        if value.is_finite() {
            Ok(value)
        } else {
            Err(UrdfError::NonFinite {
                element: self.element.to_string(),
                field: field.to_string(),
                value,
            })
        }
    }

    fn finite3(&self, field: &str, v: &[f64; 3]) -> Result<(), UrdfError> {
        for &x in v {
            self.finite(field, x)?;
        }
        Ok(())
    }

    fn pose(&self, field: &str, pose: &urdf_rs::Pose) -> Result<Isometry3<f64>, UrdfError> {
        self.finite3(&format!("{field}.xyz"), &pose.xyz.0)?;
        self.finite3(&format!("{field}.rpy"), &pose.rpy.0)?;
        Ok(pose_to_isometry(pose))
    }

    fn invalid(&self, field: &str, reason: impl Into<String>) -> UrdfError {
        UrdfError::InvalidValue {
            element: self.element.to_string(),
            field: field.to_string(),
            reason: reason.into(),
        }
    }

    fn positive(&self, field: &str, value: f64) -> Result<f64, UrdfError> {
        self.finite(field, value)?;
        if value > 0.0 {
            Ok(value)
        } else {
            Err(self.invalid(field, format!("must be > 0, got {value}")))
        }
    }

    fn not_nan_non_negative(&self, field: &str, value: f64) -> Result<f64, UrdfError> {
        if value.is_nan() {
            return Err(UrdfError::NonFinite {
                element: self.element.to_string(),
                field: field.to_string(),
                value,
            });
        }
        if value < 0.0 {
            return Err(self.invalid(field, format!("must be >= 0, got {value}")));
        }
        Ok(value)
    }
}

fn resolve_mesh_path(filename: &str, base_dir: &Path) -> PathBuf {
    if let Some(rest) = filename.strip_prefix("file://") {
        let p = PathBuf::from(rest);
        return if p.is_absolute() { p } else { base_dir.join(p) };
    }
    if let Some(rest) = filename.strip_prefix("package://") {
        // No ROS package path here: drop the package name and look next to the URDF.
        let rest = rest.split_once('/').map_or(rest, |(_, r)| r);
        return base_dir.join(rest);
    }
    let p = PathBuf::from(filename);
    if p.is_absolute() { p } else { base_dir.join(p) }
}

fn convert_link(
    link: &urdf_rs::Link,
    base_dir: &Path,
    options: &ParseOptions,
) -> Result<Link, UrdfError> {
    let element = format!("link '{}'", link.name);
    let c = Checker { element: &element };
    let i = &link.inertial;
    let mass = c.finite("inertial.mass", i.mass.value)?;
    if mass < 0.0 {
        return Err(c.invalid("inertial.mass", format!("must be >= 0, got {mass}")));
    }
    let origin = c.pose("inertial.origin", &i.origin)?;
    let t = &i.inertia;
    let entries = [
        ("ixx", t.ixx),
        ("ixy", t.ixy),
        ("ixz", t.ixz),
        ("iyy", t.iyy),
        ("iyz", t.iyz),
        ("izz", t.izz),
    ];
    for (name, v) in entries {
        c.finite(&format!("inertial.inertia.{name}"), v)?;
    }
    let inertia = Matrix3::new(
        t.ixx, t.ixy, t.ixz, //
        t.ixy, t.iyy, t.iyz, //
        t.ixz, t.iyz, t.izz,
    );
    let eig = inertia.symmetric_eigen().eigenvalues;
    let scale = eig.abs().max().max(f64::MIN_POSITIVE);
    let tol = 1e-9 * scale;
    if eig.min() < -tol {
        return Err(c.invalid(
            "inertial.inertia",
            format!(
                "not positive semi-definite (principal moments {eig:?})",
                eig = eig.as_slice()
            ),
        ));
    }
    let (a, b, d) = (eig[0], eig[1], eig[2]);
    if a + b < d - tol || a + d < b - tol || b + d < a - tol {
        return Err(c.invalid(
            "inertial.inertia",
            format!(
                "principal moments {:?} violate the triangle inequality",
                eig.as_slice()
            ),
        ));
    }
    let inertial = (mass > 0.0).then_some(Inertial {
        mass,
        origin,
        inertia,
    });

    let mut collisions = Vec::with_capacity(link.collision.len());
    for (k, col) in link.collision.iter().enumerate() {
        let field = |f: &str| format!("collision[{k}].{f}");
        let origin = c.pose(&field("origin"), &col.origin)?;
        let geometry = match &col.geometry {
            urdf_rs::Geometry::Box { size } => {
                for &s in size.0.iter() {
                    c.positive(&field("geometry.box.size"), s)?;
                }
                Geometry::Box {
                    size: Vector3::from(size.0),
                }
            }
            urdf_rs::Geometry::Cylinder { radius, length } => Geometry::Cylinder {
                radius: c.positive(&field("geometry.cylinder.radius"), *radius)?,
                length: c.positive(&field("geometry.cylinder.length"), *length)?,
            },
            urdf_rs::Geometry::Capsule { radius, length } => {
                let radius = c.positive(&field("geometry.capsule.radius"), *radius)?;
                let length = c.finite(&field("geometry.capsule.length"), *length)?;
                if length < 0.0 {
                    return Err(c.invalid(
                        &field("geometry.capsule.length"),
                        format!("must be >= 0, got {length}"),
                    ));
                }
                Geometry::Capsule { radius, length }
            }
            urdf_rs::Geometry::Sphere { radius } => Geometry::Sphere {
                radius: c.positive(&field("geometry.sphere.radius"), *radius)?,
            },
            urdf_rs::Geometry::Mesh { filename, scale } => {
                let scale = scale.map_or([1.0; 3], |s| s.0);
                for &s in &scale {
                    c.finite(&field("geometry.mesh.scale"), s)?;
                    if s == 0.0 {
                        return Err(c.invalid(&field("geometry.mesh.scale"), "must be non-zero"));
                    }
                }
                let path = resolve_mesh_path(filename, base_dir);
                if options.check_mesh_files && !path.is_file() {
                    return Err(UrdfError::MissingMesh {
                        link: link.name.clone(),
                        path,
                    });
                }
                Geometry::Mesh {
                    filename: filename.clone(),
                    path,
                    scale: Vector3::from(scale),
                }
            }
        };
        collisions.push(Collision {
            name: col.name.clone(),
            origin,
            geometry,
        });
    }
    Ok(Link {
        name: link.name.clone(),
        inertial,
        collisions,
    })
}

fn convert_joint(joint: &urdf_rs::Joint) -> Result<Joint, UrdfError> {
    let element = format!("joint '{}'", joint.name);
    let c = Checker { element: &element };
    let kind = match joint.joint_type {
        urdf_rs::JointType::Revolute => JointKind::Revolute,
        urdf_rs::JointType::Continuous => JointKind::Continuous,
        urdf_rs::JointType::Prismatic => JointKind::Prismatic,
        urdf_rs::JointType::Fixed => JointKind::Fixed,
        ref other => {
            return Err(UrdfError::UnsupportedJointType {
                joint: joint.name.clone(),
                kind: format!("{other:?}").to_lowercase(),
            });
        }
    };
    let origin = c.pose("origin", &joint.origin)?;
    c.finite3("axis.xyz", &joint.axis.xyz.0)?;
    let axis_raw = Vector3::from(joint.axis.xyz.0);
    let axis = if kind.is_movable() {
        Unit::try_new(axis_raw, 1e-9)
            .ok_or_else(|| c.invalid("axis.xyz", "must be a non-zero vector"))?
    } else {
        Vector3::x_axis()
    };
    let l = &joint.limit;
    let (lower, upper) = match kind {
        JointKind::Revolute | JointKind::Prismatic => {
            if l.lower.is_nan() {
                return Err(UrdfError::NonFinite {
                    element,
                    field: "limit.lower".into(),
                    value: l.lower,
                });
            }
            if l.upper.is_nan() {
                return Err(UrdfError::NonFinite {
                    element,
                    field: "limit.upper".into(),
                    value: l.upper,
                });
            }
            if l.lower > l.upper {
                return Err(c.invalid(
                    "limit",
                    format!("lower ({}) > upper ({})", l.lower, l.upper),
                ));
            }
            (l.lower, l.upper)
        }
        JointKind::Continuous | JointKind::Fixed => (f64::NEG_INFINITY, f64::INFINITY),
    };
    let effort = c.not_nan_non_negative("limit.effort", l.effort)?;
    let velocity = c.not_nan_non_negative("limit.velocity", l.velocity)?;
    let (damping, friction) = match &joint.dynamics {
        Some(d) => {
            c.finite("dynamics.damping", d.damping)?;
            c.finite("dynamics.friction", d.friction)?;
            (
                c.not_nan_non_negative("dynamics.damping", d.damping)?,
                c.not_nan_non_negative("dynamics.friction", d.friction)?,
            )
        }
        None => (0.0, 0.0),
    };
    let mimic = match &joint.mimic {
        Some(m) => Some(Mimic {
            leader: m.joint.clone(),
            multiplier: c.finite("mimic.multiplier", m.multiplier.unwrap_or(1.0))?,
            offset: c.finite("mimic.offset", m.offset.unwrap_or(0.0))?,
        }),
        None => None,
    };
    Ok(Joint {
        name: joint.name.clone(),
        kind,
        parent: joint.parent.link.clone(),
        child: joint.child.link.clone(),
        origin,
        axis,
        limits: JointLimits {
            lower,
            upper,
            effort,
            velocity,
        },
        damping,
        friction,
        mimic,
    })
}

impl RobotDescription {
    /// Reads and validates a URDF file; mesh paths resolve relative to the file's folder.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, UrdfError> {
        Self::from_file_with(path, &ParseOptions::default())
    }

    /// [`Self::from_file`] with explicit [`ParseOptions`].
    pub fn from_file_with(
        path: impl AsRef<Path>,
        options: &ParseOptions,
    ) -> Result<Self, UrdfError> {
        let path = path.as_ref();
        let xml = std::fs::read_to_string(path).map_err(|source| UrdfError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let base_dir = path.parent().unwrap_or_else(|| Path::new("."));
        Self::from_str_with(&xml, base_dir, options)
    }

    /// Parses and validates URDF text. Mesh `filename`s resolve against `base_dir`:
    /// relative paths and `file://` paths directly, `package://PKG/rest` as `base_dir/rest`.
    #[allow(clippy::should_implement_trait)]
    pub fn from_str(xml: &str, base_dir: &Path) -> Result<Self, UrdfError> {
        Self::from_str_with(xml, base_dir, &ParseOptions::default())
    }

    /// [`Self::from_str`] with explicit [`ParseOptions`].
    pub fn from_str_with(
        xml: &str,
        base_dir: &Path,
        options: &ParseOptions,
    ) -> Result<Self, UrdfError> {
        prescan(xml)?;
        let robot = urdf_rs::read_from_string(xml).map_err(|e| UrdfError::Xml {
            message: e.to_string(),
        })?;
        Self::from_urdf_robot(&robot, base_dir, options)
    }

    /// Validates an already parsed [`urdf_rs::Robot`].
    pub fn from_urdf_robot(
        robot: &urdf_rs::Robot,
        base_dir: &Path,
        options: &ParseOptions,
    ) -> Result<Self, UrdfError> {
        if robot.links.is_empty() {
            return Err(UrdfError::NoLinks);
        }
        let mut by_name: HashMap<&str, usize> = HashMap::new();
        for (i, link) in robot.links.iter().enumerate() {
            if by_name.insert(link.name.as_str(), i).is_some() {
                return Err(UrdfError::DuplicateLink {
                    link: link.name.clone(),
                });
            }
        }
        let mut joint_names: HashMap<&str, usize> = HashMap::new();
        for (i, joint) in robot.joints.iter().enumerate() {
            if joint_names.insert(joint.name.as_str(), i).is_some() {
                return Err(UrdfError::DuplicateJoint {
                    joint: joint.name.clone(),
                });
            }
        }
        let mut joints = Vec::with_capacity(robot.joints.len());
        for joint in &robot.joints {
            let j = convert_joint(joint)?;
            for (role, link) in [("parent", &j.parent), ("child", &j.child)] {
                if !by_name.contains_key(link.as_str()) {
                    return Err(UrdfError::MissingLink {
                        joint: j.name.clone(),
                        role,
                        link: link.clone(),
                    });
                }
            }
            joints.push(j);
        }
        // Mimic relations.
        for j in &joints {
            let Some(m) = &j.mimic else { continue };
            let reject = |reason: &str| UrdfError::InvalidMimic {
                joint: j.name.clone(),
                leader: m.leader.clone(),
                reason: reason.to_string(),
            };
            if !j.kind.is_movable() {
                return Err(reject("cannot drive a fixed joint"));
            }
            let Some(&li) = joint_names.get(m.leader.as_str()) else {
                return Err(reject("does not exist"));
            };
            let leader = &joints[li];
            if leader.name == j.name {
                return Err(reject("is the joint itself"));
            }
            if !leader.kind.is_movable() {
                return Err(reject("is a fixed joint"));
            }
            if leader.mimic.is_some() {
                return Err(reject("is itself a mimic joint (chains are not supported)"));
            }
        }
        // Tree structure: each link has at most one parent joint; exactly one root.
        let mut parent_joint: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
        for (i, j) in joints.iter().enumerate() {
            parent_joint.entry(j.child.as_str()).or_default().push(i);
        }
        for (link, js) in &parent_joint {
            if js.len() > 1 {
                return Err(UrdfError::MultipleParents {
                    link: link.to_string(),
                    joints: js.iter().map(|&i| joints[i].name.clone()).collect(),
                });
            }
        }
        let roots: Vec<&urdf_rs::Link> = robot
            .links
            .iter()
            .filter(|l| !parent_joint.contains_key(l.name.as_str()))
            .collect();
        if roots.len() > 1 {
            // A root that is also part of a cycle elsewhere still reads best as "several roots".
            return Err(UrdfError::MultipleRoots {
                roots: roots.iter().map(|l| l.name.clone()).collect(),
            });
        }
        let Some(root) = roots.first() else {
            let mut links: Vec<String> = robot.links.iter().map(|l| l.name.clone()).collect();
            links.sort();
            return Err(UrdfError::Cycle { links });
        };
        // Depth-first order from the root; children in file order of their joints.
        let mut children: HashMap<&str, Vec<usize>> = HashMap::new();
        for (i, j) in joints.iter().enumerate() {
            children.entry(j.parent.as_str()).or_default().push(i);
        }
        let mut link_order: Vec<usize> = Vec::with_capacity(robot.links.len());
        let mut joint_order: Vec<usize> = Vec::with_capacity(joints.len());
        let mut visited = vec![false; robot.links.len()];
        let mut stack: Vec<(usize, Option<usize>)> = vec![(by_name[root.name.as_str()], None)];
        while let Some((li, via)) = stack.pop() {
            if visited[li] {
                continue;
            }
            visited[li] = true;
            link_order.push(li);
            if let Some(ji) = via {
                joint_order.push(ji);
            }
            if let Some(cs) = children.get(robot.links[li].name.as_str()) {
                for &ji in cs.iter().rev() {
                    stack.push((by_name[joints[ji].child.as_str()], Some(ji)));
                }
            }
        }
        if link_order.len() != robot.links.len() {
            let mut links: Vec<String> = robot
                .links
                .iter()
                .enumerate()
                .filter(|(i, _)| !visited[*i])
                .map(|(_, l)| l.name.clone())
                .collect();
            links.sort();
            return Err(UrdfError::Cycle { links });
        }
        let mut links = Vec::with_capacity(link_order.len());
        for &li in &link_order {
            links.push(convert_link(&robot.links[li], base_dir, options)?);
        }
        let joints: Vec<Joint> = joint_order.iter().map(|&ji| joints[ji].clone()).collect();
        let link_index = links
            .iter()
            .enumerate()
            .map(|(i, l)| (l.name.clone(), i))
            .collect();
        let joint_index = joints
            .iter()
            .enumerate()
            .map(|(i, j)| (j.name.clone(), i))
            .collect();
        Ok(Self {
            name: robot.name.clone(),
            links,
            joints,
            link_index,
            joint_index,
        })
    }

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

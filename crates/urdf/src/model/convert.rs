//! Conversion of single urdf-rs links and joints into [`Link`] and [`Joint`], checking every
//! field (finite, positive, physically consistent) on the way.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};

use super::{
    Collision, Geometry, Inertial, Joint, JointKind, JointLimits, Link, Mimic, ParseOptions,
};
use crate::error::UrdfError;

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

pub(super) fn convert_link(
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

pub(super) fn convert_joint(joint: &urdf_rs::Joint) -> Result<Joint, UrdfError> {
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

//! Rejecting descriptions whose values are too large for rapier's f32.

use crate::error::UrdfError;
use crate::model::{Geometry, RobotDescription};

/// Largest magnitude accepted for a simulated quantity: rapier works in f32, and values this
/// large (m, kg, kg·m²) are certainly unit mistakes.
const MAX_MAGNITUDE: f64 = 1e9;

impl RobotDescription {
    pub(super) fn check_f32_range(&self) -> Result<(), UrdfError> {
        let check = |element: String, field: &str, values: &[f64]| {
            if values.iter().all(|v| v.abs() <= MAX_MAGNITUDE) {
                Ok(())
            } else {
                Err(UrdfError::InvalidValue {
                    element,
                    field: field.to_string(),
                    reason: format!("magnitude above {MAX_MAGNITUDE:e}, too large to simulate"),
                })
            }
        };
        for link in self.links() {
            let element = || format!("link '{}'", link.name);
            if let Some(i) = &link.inertial {
                check(element(), "inertial.mass", &[i.mass])?;
                check(
                    element(),
                    "inertial.origin.xyz",
                    i.origin.translation.vector.as_slice(),
                )?;
                check(element(), "inertial.inertia", i.inertia.as_slice())?;
            }
            for (k, c) in link.collisions.iter().enumerate() {
                let field = format!("collision[{k}]");
                check(element(), &field, c.origin.translation.vector.as_slice())?;
                let dims: Vec<f64> = match &c.geometry {
                    Geometry::Box { size } => size.as_slice().to_vec(),
                    Geometry::Cylinder { radius, length }
                    | Geometry::Capsule { radius, length } => {
                        vec![*radius, *length]
                    }
                    Geometry::Sphere { radius } => vec![*radius],
                    Geometry::Mesh { scale, .. } => scale.as_slice().to_vec(),
                };
                check(element(), &field, &dims)?;
            }
        }
        for joint in self.joints() {
            let element = format!("joint '{}'", joint.name);
            check(
                element,
                "origin.xyz",
                joint.origin.translation.vector.as_slice(),
            )?;
        }
        Ok(())
    }
}

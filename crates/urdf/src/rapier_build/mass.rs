//! Merging link inertials into the mass properties of one rigid body.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use rapier3d::dynamics::MassProperties;
use rapier3d::math::{Real, Rotation, Vector};

/// Body-level mass properties: links merged into one body summed about their common COM.
pub(super) struct MassSum {
    mass: f64,
    first_moment: Vector3<f64>,
    // Second moment about the body origin: sum of (I_i + m_i (|c|^2 E - c c^T)).
    inertia_origin: Matrix3<f64>,
}

impl MassSum {
    pub(super) fn new() -> Self {
        Self {
            mass: 0.0,
            first_moment: Vector3::zeros(),
            inertia_origin: Matrix3::zeros(),
        }
    }

    pub(super) fn add(&mut self, mass: f64, com: Vector3<f64>, inertia_com: Matrix3<f64>) {
        self.mass += mass;
        self.first_moment += com * mass;
        self.inertia_origin +=
            inertia_com + (Matrix3::identity() * com.norm_squared() - com * com.transpose()) * mass;
    }

    pub(super) fn to_rapier(&self, min_mass: f64, min_inertia: f64) -> MassProperties {
        let (mass, com, inertia) = if self.mass > 0.0 {
            let com = self.first_moment / self.mass;
            let shift =
                (Matrix3::identity() * com.norm_squared() - com * com.transpose()) * self.mass;
            (self.mass, com, self.inertia_origin - shift)
        } else {
            (0.0, Vector3::zeros(), Matrix3::zeros())
        };
        let mass = mass.max(min_mass);
        let eig = inertia.symmetric_eigen();
        let mut frame = eig.eigenvectors;
        if frame.determinant() < 0.0 {
            frame.column_mut(2).neg_mut();
        }
        let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(frame));
        let q = rot.quaternion();
        let principal = eig.eigenvalues.map(|e| e.max(min_inertia));
        MassProperties::with_principal_inertia_frame(
            Vector::new(com.x as Real, com.y as Real, com.z as Real),
            mass as Real,
            Vector::new(
                principal[0] as Real,
                principal[1] as Real,
                principal[2] as Real,
            ),
            Rotation::from_xyzw(q.i as Real, q.j as Real, q.k as Real, q.w as Real).normalize(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merged_mass_uses_the_parallel_axis_theorem() {
        // Two 1 kg points at x = +-1: COM at 0, I = diag(0, 2, 2).
        let mut sum = MassSum::new();
        sum.add(1.0, Vector3::new(1.0, 0.0, 0.0), Matrix3::zeros());
        sum.add(1.0, Vector3::new(-1.0, 0.0, 0.0), Matrix3::zeros());
        let mp = sum.to_rapier(1e-3, 1e-7);
        assert!((mp.mass() - 2.0).abs() < 1e-6);
        assert!(mp.local_com.length() < 1e-6);
        let i = mp.reconstruct_inertia_matrix();
        assert!((i.x_axis.x - 1e-7).abs() < 1e-6, "floored, not zero");
        assert!((i.y_axis.y - 2.0).abs() < 1e-5 && (i.z_axis.z - 2.0).abs() < 1e-5);
    }
}

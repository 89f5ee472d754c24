//! Small rigid-transform helpers (f64; quaternions w, x, y, z as MuJoCo writes them).

/// A 3-vector.
pub type Vec3 = [f64; 3];
/// A unit quaternion (w, x, y, z).
pub type Quat = [f64; 4];

/// Normalised quaternion (identity if zero).
pub fn normalize(q: Quat) -> Quat {
    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    if n < 1e-12 {
        [1.0, 0.0, 0.0, 0.0]
    } else {
        q.map(|v| v / n)
    }
}

/// Normalised vector (+z if zero).
pub fn normalize3(v: Vec3) -> Vec3 {
    let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
    if n < 1e-12 {
        [0.0, 0.0, 1.0]
    } else {
        v.map(|x| x / n)
    }
}

/// Hamilton product `a * b`.
pub fn qmul(a: Quat, b: Quat) -> Quat {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

/// Rotates `v` by `q`.
pub fn rotate(q: Quat, v: Vec3) -> Vec3 {
    let p = qmul(
        qmul(q, [0.0, v[0], v[1], v[2]]),
        [q[0], -q[1], -q[2], -q[3]],
    );
    [p[1], p[2], p[3]]
}

/// MuJoCo's default `eulerseq="xyz"` (intrinsic x, then y, then z).
pub fn quat_from_euler_xyz(a: Vec3) -> Quat {
    let axis = |i: usize, t: f64| {
        let mut q = [(0.5 * t).cos(), 0.0, 0.0, 0.0];
        q[1 + i] = (0.5 * t).sin();
        q
    };
    qmul(qmul(axis(0, a[0]), axis(1, a[1])), axis(2, a[2]))
}

/// A pose: translation and rotation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Translation (m).
    pub pos: Vec3,
    /// Rotation (w, x, y, z).
    pub quat: Quat,
}

impl Pose {
    /// The identity.
    pub const IDENTITY: Pose = Pose {
        pos: [0.0; 3],
        quat: [1.0, 0.0, 0.0, 0.0],
    };
    /// `self * other` (other expressed in self's frame).
    pub fn compose(&self, other: &Pose) -> Pose {
        let r = rotate(self.quat, other.pos);
        Pose {
            pos: [self.pos[0] + r[0], self.pos[1] + r[1], self.pos[2] + r[2]],
            quat: normalize(qmul(self.quat, other.quat)),
        }
    }
    /// Applies the pose to a point.
    pub fn apply(&self, p: Vec3) -> Vec3 {
        let r = rotate(self.quat, p);
        [self.pos[0] + r[0], self.pos[1] + r[1], self.pos[2] + r[2]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn euler_and_rotation_agree() {
        let q = quat_from_euler_xyz([std::f64::consts::FRAC_PI_2, 0.0, 0.0]);
        let v = rotate(q, [0.0, 1.0, 0.0]);
        assert!((v[2] - 1.0).abs() < 1e-12 && v[1].abs() < 1e-12);
        let p = Pose {
            pos: [1.0, 0.0, 0.0],
            quat: q,
        }
        .compose(&Pose {
            pos: [0.0, 1.0, 0.0],
            quat: q,
        });
        assert!((p.pos[2] - 1.0).abs() < 1e-12 && (p.pos[0] - 1.0).abs() < 1e-12);
    }
}

//! Observations of the tabletop env. Frames and units: world frame (+z up, metres), joint
//! angles in radians, finger joint positions in metres (robosuite's `gripper_qpos` signs),
//! quaternions `[x, y, z, w]` (robosuite's `eef_quat` order), axis-angle = unit axis times
//! angle (rad), the representation openpi feeds pi0.5.

/// An 8-bit RGB image, rows top to bottom, `data.len() == width * height * 3`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RgbImage {
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// Row-major RGB bytes.
    pub data: Vec<u8>,
}

/// Pose of one object.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectPose {
    /// Scene name.
    pub name: String,
    /// Body origin (bottom centre) in the world (m).
    pub position: [f32; 3],
    /// Orientation `[x, y, z, w]`.
    pub quaternion: [f32; 4],
}

/// One observation.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    /// Arm joint angles (rad), URDF order.
    pub joint_positions: Vec<f32>,
    /// Arm joint velocities (rad/s).
    pub joint_velocities: Vec<f32>,
    /// Grasp-site position (m).
    pub grasp_site_position: [f32; 3],
    /// Grasp-site orientation `[x, y, z, w]`.
    pub grasp_site_quaternion: [f32; 4],
    /// Grasp-site orientation as axis-angle (rad).
    pub grasp_site_axis_angle: [f32; 3],
    /// Finger joint positions (m), leader first: the leader's is its opening (0 closed, 0.035
    /// open), the mimic finger's is its negative, as robosuite's `gripper_qpos`
    /// (LIBERO reports (0.0387, -0.0387) open).
    pub finger_positions: Vec<f32>,
    /// Internal rate-limited gripper command in [-1, 1].
    pub gripper_command: f32,
    /// Every object's pose, scene order.
    pub objects: Vec<ObjectPose>,
    /// Camera images by camera name, empty unless a renderer is attached.
    pub images: Vec<(String, RgbImage)>,
}

impl Observation {
    /// openpi's 8-D LIBERO state: site position (3), axis-angle (3), finger positions (2).
    pub fn state_vector(&self) -> Vec<f32> {
        let mut s = Vec::with_capacity(8);
        s.extend_from_slice(&self.grasp_site_position);
        s.extend_from_slice(&self.grasp_site_axis_angle);
        s.extend(
            self.finger_positions
                .iter()
                .copied()
                .chain(std::iter::repeat(0.0))
                .take(2),
        );
        s
    }

    /// Pose of a named object.
    pub fn object(&self, name: &str) -> Option<&ObjectPose> {
        self.objects.iter().find(|o| o.name == name)
    }
}

/// Axis-angle of a unit quaternion `[x, y, z, w]` (robosuite's `quat2axisangle`).
pub fn quat_to_axis_angle(q: [f32; 4]) -> [f32; 3] {
    let [x, y, z, mut w] = q;
    let (mut x, mut y, mut z) = (x, y, z);
    if w < 0.0 {
        (x, y, z, w) = (-x, -y, -z, -w);
    }
    let w = w.min(1.0);
    let den = (1.0 - w * w).sqrt();
    if den < 1e-8 {
        return [0.0; 3];
    }
    let angle = 2.0 * w.acos();
    [x * angle / den, y * angle / den, z * angle / den]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_angle_of_known_rotations() {
        assert_eq!(quat_to_axis_angle([0.0, 0.0, 0.0, 1.0]), [0.0; 3]);
        // 90 deg about z.
        let h = std::f32::consts::FRAC_1_SQRT_2;
        let aa = quat_to_axis_angle([0.0, 0.0, h, h]);
        assert!((aa[2] - std::f32::consts::FRAC_PI_2).abs() < 1e-5 && aa[0].abs() < 1e-6);
        // q and -q are the same rotation.
        assert_eq!(quat_to_axis_angle([0.0, 0.0, -h, -h]), aa);
        // 180 deg about x (robosuite's gripper-down quaternion).
        let aa = quat_to_axis_angle([1.0, 0.0, 0.0, 0.0]);
        assert!((aa[0] - std::f32::consts::PI).abs() < 1e-5);
    }
}

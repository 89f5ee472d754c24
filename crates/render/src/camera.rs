//! Camera poses and projections from the scene's [`CameraSpec`]s.
//!
//! Camera frames follow OpenGL: the camera looks along its local -z, +y is image up and +x
//! image right. Images have rows top to bottom, so pixel `(col, row) = (0, 0)` is the top-left
//! corner. Depth maps to `[0, 1]` (wgpu's clip space).

use crate::error::RenderError;
use phaselora_sim::World;
use phaselora_sim::rapier3d::glamx::{Mat3, Mat4, Pose3, Quat, Vec3, Vec4};
use phaselora_sim::scene::CameraSpec;

/// Near clipping plane (m): the wrist camera sees the finger tips a few centimetres away.
pub const NEAR: f32 = 0.01;
/// Far clipping plane (m).
pub const FAR: f32 = 20.0;

/// Pixels per metre across, at unit depth, of the camera with world-to-clip `view_proj` and
/// image `size` (the larger of the two image axes): clip w is the depth in front of the camera,
/// and the first two rows of a perspective view-projection scale the camera's x and y axes by
/// the projection's focal factors. Something `d` wide at depth `z` spans `d * focal / z` pixels.
pub(crate) fn focal_pixels(view_proj: Mat4, size: (u32, u32)) -> f32 {
    (view_proj.row(0).truncate().length() * 0.5 * size.0 as f32)
        .max(view_proj.row(1).truncate().length() * 0.5 * size.1 as f32)
}

/// A camera resolved against one world state: where it is and what it images.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraView {
    /// Camera name (observation key).
    pub name: String,
    /// Camera-to-world pose, OpenGL camera axes.
    pub pose: Pose3,
    /// Vertical field of view (degrees).
    pub fovy_deg: f32,
    /// Image width (px).
    pub width: u32,
    /// Image height (px).
    pub height: u32,
}

/// The camera-to-world rotation of a camera at `eye` looking at `target`, image up as close to
/// world +z as possible (world +x when looking straight up or down).
pub fn look_at_rotation(eye: Vec3, target: Vec3) -> Option<Quat> {
    let forward = (target - eye).try_normalize()?;
    let mut right = forward.cross(Vec3::Z);
    if right.length_squared() < 1e-10 {
        right = forward.cross(Vec3::X);
    }
    let right = right.normalize();
    let up = right.cross(forward);
    Some(Quat::from_mat3(&Mat3::from_cols(right, up, -forward)).normalize())
}

/// Rotation of roll, pitch, yaw about static X, Y, Z (URDF's `rpy`): `Rz(yaw) Ry(pitch) Rx(roll)`.
pub fn rpy_rotation(rpy: [f32; 3]) -> Quat {
    Quat::from_rotation_z(rpy[2]) * Quat::from_rotation_y(rpy[1]) * Quat::from_rotation_x(rpy[0])
}

/// Right-handed perspective projection onto wgpu's clip space (depth 0 at [`NEAR`], 1 at
/// [`FAR`]).
fn perspective(fovy: f32, aspect: f32) -> Mat4 {
    let f = 1.0 / (0.5 * fovy).tan();
    let depth = FAR / (NEAR - FAR);
    Mat4::from_cols(
        Vec4::new(f / aspect, 0.0, 0.0, 0.0),
        Vec4::new(0.0, f, 0.0, 0.0),
        Vec4::new(0.0, 0.0, depth, -1.0),
        Vec4::new(0.0, 0.0, NEAR * depth, 0.0),
    )
}

impl CameraView {
    /// Resolves a spec in a world: fixed cameras from `position` + `look_at`, attached cameras
    /// from the robot frame's current pose times the offset.
    pub fn from_spec(spec: &CameraSpec, world: &World) -> Result<Self, RenderError> {
        let invalid = |reason: &str| RenderError::InvalidCamera {
            camera: spec.name.clone(),
            reason: reason.to_owned(),
        };
        let pose = match (&spec.frame, spec.position, spec.look_at) {
            (Some(frame), _, _) => {
                let parent =
                    world
                        .robot_frame_pose(frame)
                        .ok_or_else(|| RenderError::UnknownFrame {
                            camera: spec.name.clone(),
                            frame: frame.clone(),
                        })?;
                let offset = Pose3::from_parts(
                    Vec3::from(spec.offset_position),
                    rpy_rotation(spec.offset_rpy),
                );
                parent * offset
            }
            (None, Some(p), Some(t)) => {
                let (eye, target) = (Vec3::from(p), Vec3::from(t));
                let rot = look_at_rotation(eye, target)
                    .ok_or_else(|| invalid("position and look_at coincide"))?;
                Pose3::from_parts(eye, rot)
            }
            _ => return Err(invalid("give either position + look_at or frame")),
        };
        if spec.width == 0 || spec.height == 0 {
            return Err(invalid("resolution must be at least 1 x 1"));
        }
        Ok(Self {
            name: spec.name.clone(),
            pose,
            fovy_deg: spec.fovy_deg,
            width: spec.width,
            height: spec.height,
        })
    }

    /// World-to-clip matrix (wgpu clip space: depth in `[0, 1]`).
    pub fn view_projection(&self) -> Mat4 {
        let aspect = self.width as f32 / self.height as f32;
        perspective(self.fovy_deg.to_radians(), aspect) * self.pose.inverse().to_mat4()
    }

    /// Pixel `(col, row)` (row 0 at the top, pixel centres at `.5`) where world point `p`
    /// appears, or `None` when it is behind the camera or outside the image.
    pub fn project(&self, p: Vec3) -> Option<[f32; 2]> {
        let clip = self.view_projection() * Vec4::new(p.x, p.y, p.z, 1.0);
        if clip.w <= NEAR {
            return None;
        }
        let ndc = clip / clip.w;
        let col = (ndc.x + 1.0) * 0.5 * self.width as f32;
        let row = (1.0 - ndc.y) * 0.5 * self.height as f32;
        let inside = (0.0..self.width as f32).contains(&col)
            && (0.0..self.height as f32).contains(&row)
            && (0.0..=1.0).contains(&ndc.z);
        inside.then_some([col, row])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn view(eye: Vec3, target: Vec3) -> CameraView {
        CameraView {
            name: "c".into(),
            pose: Pose3::from_parts(eye, look_at_rotation(eye, target).unwrap()),
            fovy_deg: 45.0,
            width: 128,
            height: 96,
        }
    }

    #[test]
    fn look_at_target_is_the_image_centre() {
        let v = view(Vec3::new(0.6, 0.0, 1.5), Vec3::new(-0.15, 0.0, 0.9));
        let [c, r] = v.project(Vec3::new(-0.15, 0.0, 0.9)).unwrap();
        assert!(
            (c - 64.0).abs() < 1e-3 && (r - 48.0).abs() < 1e-3,
            "{c} {r}"
        );
    }

    #[test]
    fn world_up_is_image_up_and_plus_y_is_right_seen_from_the_front() {
        // Camera on +x looking towards -x (LIBERO's agentview): world +y is image right.
        let v = view(Vec3::new(1.0, 0.0, 1.0), Vec3::new(0.0, 0.0, 1.0));
        let [_, r_up] = v.project(Vec3::new(0.0, 0.0, 1.2)).unwrap();
        assert!(r_up < 48.0, "higher points are nearer the top row");
        let [c_right, _] = v.project(Vec3::new(0.0, 0.2, 1.0)).unwrap();
        assert!(c_right > 64.0, "+y is on the right when looking along -x");
        assert!(
            v.project(Vec3::new(2.0, 0.0, 1.0)).is_none(),
            "behind the camera"
        );
    }

    #[test]
    fn straight_down_is_well_defined() {
        let q = look_at_rotation(Vec3::new(0.0, 0.0, 2.0), Vec3::ZERO).unwrap();
        assert!((q * Vec3::NEG_Z - Vec3::NEG_Z).length() < 1e-6);
    }

    #[test]
    fn rpy_matches_urdf_order() {
        // yaw 90 deg after roll 90 deg: x -> y, and z -> (rolled to -y) -> +x.
        let q = rpy_rotation([
            std::f32::consts::FRAC_PI_2,
            0.0,
            std::f32::consts::FRAC_PI_2,
        ]);
        assert!((q * Vec3::X - Vec3::Y).length() < 1e-6);
        assert!((q * Vec3::Z - Vec3::X).length() < 1e-6);
    }
}

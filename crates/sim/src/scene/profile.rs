//! Robot simulation profiles: the per-robot parameters URDF cannot carry (joint armature, the
//! finger servo, the OSC variant, the scripted expert's finger geometry), read from the file
//! `<urdf stem>.sim.toml` next to the robot's URDF when it exists. Every field has a default,
//! and the defaults are the Piper's values, so a robot without a profile behaves as the Piper
//! did before profiles existed. See `assets/robots/panda/panda.sim.toml` for a full example.

use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::error::SceneError;

/// What a robot's `.sim.toml` holds.
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RobotProfile {
    /// Joint parameters.
    #[serde(default)]
    pub joints: JointProfile,
    /// The finger position servo.
    #[serde(default)]
    pub gripper: GripperProfile,
    /// The OSC variant.
    #[serde(default)]
    pub osc: OscProfile,
    /// Parameters of the scripted expert that depend on the hand's geometry.
    #[serde(default)]
    pub expert: ExpertProfile,
    /// Robot frames with a workbench role.
    #[serde(default)]
    pub frames: FrameProfile,
}

/// Joint parameters MuJoCo has and URDF lacks.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct JointProfile {
    /// Armature (reflected rotor inertia, kg m^2 or kg) of every joint not in `armature`.
    /// Default 0.005 (MuJoCo Menagerie's Piper value).
    #[serde(default = "default_armature")]
    pub default_armature: f32,
    /// Armature by joint name (MuJoCo `joint armature`: added to the joint-space mass matrix
    /// diagonal).
    #[serde(default)]
    pub armature: BTreeMap<String, f32>,
    /// Factor on the URDF `<dynamics friction>` (MuJoCo `frictionloss`, dry joint friction).
    /// Default 0: the Piper's friction is switched off in simulation (see its README).
    #[serde(default)]
    pub friction_scale: f32,
}

fn default_armature() -> f32 {
    0.005
}

impl Default for JointProfile {
    fn default() -> Self {
        Self {
            default_armature: default_armature(),
            armature: BTreeMap::new(),
            friction_scale: 0.0,
        }
    }
}

/// The finger position servo: `f = stiffness (q* - q) - damping q'`, limited to the URDF
/// effort of the finger joint. (Joint damping from the URDF acts in addition.)
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GripperProfile {
    /// Servo stiffness (N/m). Default 2000 (Piper).
    #[serde(default = "default_servo_stiffness")]
    pub stiffness: f32,
    /// Servo damping (N s/m). Default 60 (Piper).
    #[serde(default = "default_servo_damping")]
    pub damping: f32,
}

fn default_servo_stiffness() -> f32 {
    2000.0
}
fn default_servo_damping() -> f32 {
    60.0
}

impl Default for GripperProfile {
    fn default() -> Self {
        Self {
            stiffness: default_servo_stiffness(),
            damping: default_servo_damping(),
        }
    }
}

/// OSC variant.
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OscProfile {
    /// robosuite's `uncouple_pos_ori`. Default false (the Piper's deviation, see
    /// crates/sim/README.md); a scene's `[robot] osc_uncouple_pos_ori` overrides it.
    #[serde(default)]
    pub uncouple_pos_ori: bool,
}

/// Hand geometry the scripted expert needs.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ExpertProfile {
    /// Lowest grasp-site height above an object's bottom (m), so that the finger tips stay
    /// above the table. Default 0.036 (the Piper's tips reach 3 cm past its site).
    #[serde(default = "default_min_grasp_height")]
    pub min_grasp_height: f32,
    /// How far below the top of a box or cylinder the grasp site goes (m). Default 0.008
    /// (Piper: its site is at the pad centres, 60 mm pads).
    #[serde(default = "default_grasp_depth")]
    pub grasp_depth: f32,
    /// The grasp-site axis the fingers close along, `"x"` or `"y"`. Default `"y"` (Piper);
    /// the Panda's is `"x"`.
    #[serde(default)]
    pub closing_axis: ClosingAxis,
    /// How far the finger tips reach past the grasp site along the approach axis (m): a ball
    /// is grasped with the tips just above its equator. Default 0.030 (Piper: its site is
    /// at the pad centres, 30 mm back from the tips).
    #[serde(default = "default_fingertip_reach")]
    pub fingertip_reach: f32,
    /// Horizontal distance of the grasp site from the robot base beyond which the arm is near
    /// its stretched (elbow-straight) singularity with the hand pointing down (m): the expert
    /// grasps hollow objects bound that far by the rim nearest the base, and carries low and
    /// inwards there. Default 10 (never; the Piper's tasks are all well within reach).
    #[serde(default = "default_far_reach")]
    pub far_reach: f32,
}

/// A grasp-site axis in the site's xy plane.
#[derive(Debug, Clone, Copy, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum ClosingAxis {
    /// The site's x axis.
    X,
    /// The site's y axis.
    #[default]
    Y,
}

fn default_min_grasp_height() -> f32 {
    0.036
}
fn default_grasp_depth() -> f32 {
    0.008
}
fn default_fingertip_reach() -> f32 {
    0.030
}
fn default_far_reach() -> f32 {
    10.0
}

impl Default for ExpertProfile {
    fn default() -> Self {
        Self {
            min_grasp_height: default_min_grasp_height(),
            grasp_depth: default_grasp_depth(),
            closing_axis: ClosingAxis::Y,
            fingertip_reach: default_fingertip_reach(),
            far_reach: default_far_reach(),
        }
    }
}

/// Names of robot frames with a role.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FrameProfile {
    /// The wrist camera's frame (OpenGL convention). Default `camera_mount` (Piper).
    #[serde(default = "default_camera_frame")]
    pub wrist_camera: String,
}

fn default_camera_frame() -> String {
    crate::robot::CAMERA_MOUNT.to_string()
}

impl Default for FrameProfile {
    fn default() -> Self {
        Self {
            wrist_camera: default_camera_frame(),
        }
    }
}

/// Where the profile of the robot at `urdf` lives: `<urdf without extension>.sim.toml`.
pub fn profile_path(urdf: &Path) -> PathBuf {
    urdf.with_extension("sim.toml")
}

impl RobotProfile {
    /// Reads the profile next to `urdf`, or the defaults when there is none.
    pub fn for_urdf(urdf: &Path) -> Result<Self, SceneError> {
        let path = profile_path(urdf);
        if !path.is_file() {
            return Ok(Self::default());
        }
        let text = std::fs::read_to_string(&path).map_err(|e| SceneError::Io {
            path: path.clone(),
            message: e.to_string(),
        })?;
        Self::from_str(&text, &path)
    }

    /// Parses and checks profile text; `path` names it in errors.
    #[allow(clippy::should_implement_trait)]
    pub fn from_str(text: &str, path: &Path) -> Result<Self, SceneError> {
        let invalid = |line: Option<usize>, field: &str, reason: String| SceneError::Invalid {
            path: path.to_owned(),
            line,
            field: field.to_string(),
            reason,
        };
        let p: Self = toml::from_str(text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
            invalid(line, "", e.message().to_owned())
        })?;
        let mut checks: Vec<(String, f32)> = vec![
            ("joints.default_armature".into(), p.joints.default_armature),
            ("joints.friction_scale".into(), p.joints.friction_scale),
            ("gripper.stiffness".into(), p.gripper.stiffness),
            ("gripper.damping".into(), p.gripper.damping),
            ("expert.min_grasp_height".into(), p.expert.min_grasp_height),
            ("expert.grasp_depth".into(), p.expert.grasp_depth),
            ("expert.fingertip_reach".into(), p.expert.fingertip_reach),
            ("expert.far_reach".into(), p.expert.far_reach),
        ];
        for (name, v) in &p.joints.armature {
            checks.push((format!("joints.armature.{name}"), *v));
        }
        for (field, v) in checks {
            if !v.is_finite() || v < 0.0 {
                return Err(invalid(
                    None,
                    &field,
                    format!("must be a finite number >= 0, got {v}"),
                ));
            }
        }
        Ok(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_profile_is_the_piper_default() {
        let p = RobotProfile::from_str("", Path::new("x.sim.toml")).unwrap();
        assert_eq!(p, RobotProfile::default());
        assert_eq!(p.joints.default_armature, 0.005);
        assert_eq!(p.gripper.stiffness, 2000.0);
        assert!(!p.osc.uncouple_pos_ori);
    }

    #[test]
    fn bad_values_name_the_file_and_field() {
        let e = RobotProfile::from_str(
            "[joints]\narmature = { j1 = -1.0 }\n",
            Path::new("r.sim.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("r.sim.toml") && e.contains("joints.armature.j1"),
            "{e}"
        );
        let e = RobotProfile::from_str("[gripper]\nstifness = 3.0\n", Path::new("r.sim.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("r.sim.toml:2") && e.contains("stifness"), "{e}");
    }

    #[test]
    fn shipped_profiles_parse() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let panda = RobotProfile::for_urdf(&root.join("assets/robots/panda/panda.urdf")).unwrap();
        assert!(panda.osc.uncouple_pos_ori);
        assert_eq!(panda.joints.armature["joint1"], 5.0);
        let piper = RobotProfile::for_urdf(&root.join("assets/robots/piper/piper.urdf")).unwrap();
        assert_eq!(piper, RobotProfile::default());
    }
}

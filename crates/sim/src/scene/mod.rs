//! Scene files: format, loading with located errors, and validation.

mod checks;
mod format;
mod format_imported;
mod physics;
mod profile;
mod validate;
mod validate_goal;
pub use checks::inscribed_radius as validate_inscribed_radius;

pub use format::*;
pub use format_imported::*;
pub use physics::PhysicsSpec;
pub use profile::{
    ClosingAxis, ExpertProfile, FrameProfile, GripperProfile, JointProfile, OscProfile,
    RobotProfile, profile_path,
};

use crate::error::SceneError;
use std::path::{Path, PathBuf};

/// A loaded, validated scene and where it came from.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The file's contents.
    pub spec: SceneFile,
    /// The scene file path (for error messages).
    pub path: PathBuf,
    /// The URDF path resolved against the scene file's folder. The robot's simulation profile
    /// (`<urdf stem>.sim.toml` beside it, when present) is in `spec.robot.profile`.
    pub urdf_path: PathBuf,
}

impl Scene {
    /// Reads, parses and validates a scene file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, SceneError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| SceneError::Io {
            path: path.to_owned(),
            message: e.to_string(),
        })?;
        Self::from_str(&text, path)
    }

    /// Parses and validates scene text; `path` names it in errors and anchors relative paths.
    pub fn from_str(text: &str, path: &Path) -> Result<Self, SceneError> {
        let mut spec: SceneFile = toml::from_str(text).map_err(|e| {
            let line = e.span().map(|s| line_of_offset(text, s.start));
            SceneError::Invalid {
                path: path.to_owned(),
                line,
                field: String::new(),
                reason: e.message().to_owned(),
            }
        })?;
        validate::validate(&spec).map_err(|issue| SceneError::Invalid {
            path: path.to_owned(),
            line: issue
                .needle
                .as_deref()
                .and_then(|n| find_line(text, &issue.section, n)),
            field: issue.field,
            reason: issue.reason,
        })?;
        let base = path.parent().unwrap_or(Path::new("."));
        let urdf_path = base.join(&spec.robot.urdf);
        spec.robot.profile = RobotProfile::for_urdf(&urdf_path)?;
        Ok(Self {
            spec,
            path: path.to_owned(),
            urdf_path,
        })
    }
}

fn line_of_offset(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())]
        .bytes()
        .filter(|&b| b == b'\n')
        .count()
        + 1
}

/// First line (1-based) containing `needle` after the first line that starts `section`
/// (a TOML table header such as `[[goal]]`), or anywhere when the section is empty.
fn find_line(text: &str, section: &str, needle: &str) -> Option<usize> {
    let mut in_section = section.is_empty();
    for (i, line) in text.lines().enumerate() {
        let t = line.trim_start();
        if !section.is_empty() && t.starts_with(section) {
            in_section = true;
        }
        if in_section && line.contains(needle) {
            return Some(i + 1);
        }
    }
    None
}

/// The scene file of task `id` in a suite folder of numbered scene files
/// (`<dir>/<id:02>_<name>.toml`, as the LIBERO importer writes them); `Ok(None)` when no file
/// has that number (the last in name order when several do).
pub fn numbered_scene_file(dir: &Path, id: usize) -> std::io::Result<Option<PathBuf>> {
    let prefix = format!("{id:02}_");
    let mut found: Vec<PathBuf> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension().is_some_and(|x| x == "toml")
                && p.file_name()
                    .is_some_and(|n| n.to_string_lossy().starts_with(&prefix))
        })
        .collect();
    found.sort();
    Ok(found.pop())
}

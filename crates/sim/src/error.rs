//! Typed errors of the simulator.

use std::path::PathBuf;

/// A scene file could not be read or is invalid.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file could not be read.
    #[error("{}: cannot read scene file: {message}", path.display())]
    Io {
        /// The scene file.
        path: PathBuf,
        /// OS error text.
        message: String,
    },
    /// Syntax or semantic error, located as precisely as possible.
    #[error("{}{}: {}{reason}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default(), if field.is_empty() { String::new() } else { format!("field `{field}`: ") })]
    Invalid {
        /// The scene file.
        path: PathBuf,
        /// 1-based line, when known.
        line: Option<usize>,
        /// Dotted field path (`goal[0].args[1]`), empty for syntax errors.
        field: String,
        /// What is wrong.
        reason: String,
    },
}

/// Errors while building or stepping the world.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The scene is invalid.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The robot description is invalid.
    #[error("robot URDF {}: {source}", path.display())]
    Urdf {
        /// URDF path.
        path: PathBuf,
        /// Loader error.
        #[source]
        source: phaselora_urdf::UrdfError,
    },
    /// The robot lacks something the controller needs.
    #[error("robot {}: {reason}", path.display())]
    Robot {
        /// URDF path.
        path: PathBuf,
        /// What is missing.
        reason: String,
    },
    /// An action had the wrong length or a non-finite entry; the state was not changed.
    #[error("invalid action: {reason}")]
    InvalidAction {
        /// What is wrong.
        reason: String,
    },
    /// The initial placement could not be sampled without overlaps.
    #[error("scene {scene}: could not place {object:?} without overlap after {tries} tries")]
    Placement {
        /// Scene name.
        scene: String,
        /// Object name.
        object: String,
        /// Attempts made.
        tries: u32,
    },
    /// A reset option was invalid.
    #[error("invalid reset option: {reason}")]
    InvalidOption {
        /// What is wrong.
        reason: String,
    },
    /// A fixed initial state could not be read or applied.
    #[error("init states {}: {reason}", path.display())]
    InitState {
        /// The init-state file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// Rendering was requested but is not available.
    #[error("rendering: {0}")]
    Render(String),
}

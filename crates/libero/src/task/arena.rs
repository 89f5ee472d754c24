//! Arenas per LIBERO problem class, the instruction openpi sends, episode limits.

use crate::error::ImportError;
use std::path::Path;

/// The arena of a problem class.
#[derive(Debug, Clone, PartialEq)]
pub struct Arena {
    /// Problem class.
    pub problem: String,
    /// Workspace name in the BDDL (`main_table`, `kitchen_table`, `floor`, ...).
    pub workspace: String,
    /// Table (or floor slab) full size (m).
    pub size: [f64; 3],
    /// Support surface height (m).
    pub top: f64,
    /// Workspace offset (regions are relative to its xy).
    pub offset: [f64; 3],
    /// Region sites' centre z (world).
    pub site_z: f64,
    /// Table friction.
    pub friction: f64,
    /// Colour.
    pub color: [f64; 3],
}

/// Arenas per problem class (`envs/problems/*.py`, `envs/arenas/*.py`; support heights as
/// measured in LIBERO, `shared/reference/libero.md` section 3). The living-room and study
/// tables are modelled as boxes with LIBERO's measured support height (their MJCF collision is
/// a mesh / a box set on the scene model that this importer does not read).
pub fn arena(problem: &str, path: &Path, line: usize) -> Result<Arena, ImportError> {
    let wood = [0.72, 0.62, 0.50];
    let (workspace, size, top, offset, site_z, color) = match problem {
        "LIBERO_Tabletop_Manipulation" => (
            "main_table",
            [1.0, 1.2, 0.05],
            0.90,
            [0.0, 0.0, 0.90],
            0.875 + 0.02,
            wood,
        ),
        "LIBERO_Kitchen_Tabletop_Manipulation" => (
            "kitchen_table",
            [1.0, 1.2, 0.05],
            0.90,
            [0.0, 0.0, 0.90],
            0.875,
            wood,
        ),
        "LIBERO_Living_Room_Tabletop_Manipulation" => (
            "living_room_table",
            [0.70, 1.6, 0.024],
            0.437,
            [0.0, 0.0, 0.41],
            0.41,
            [0.60, 0.45, 0.32],
        ),
        "LIBERO_Study_Tabletop_Manipulation" => (
            "study_table",
            [1.0, 1.2, 0.05],
            0.885,
            [-0.2, 0.0, 0.867],
            0.867,
            [0.50, 0.36, 0.25],
        ),
        "LIBERO_Floor_Manipulation" => (
            "floor",
            [4.0, 4.0, 0.1],
            0.0,
            [0.0, 0.0, -0.035],
            -0.035,
            [0.55, 0.55, 0.55],
        ),
        other => {
            return Err(ImportError::unsupported(
                path,
                line,
                other,
                "unknown problem class",
            ));
        }
    };
    Ok(Arena {
        problem: problem.to_owned(),
        workspace: workspace.to_owned(),
        size,
        top,
        offset,
        site_z,
        friction: 0.6,
        color,
    })
}

/// openpi's instruction: the file stem with a `SCENE<n>_` prefix dropped, underscores as spaces
/// (LIBERO `benchmark/__init__.py::grab_language_from_filename`).
pub fn instruction_from_name(stem: &str) -> String {
    let words: Vec<&str> = stem.split('_').collect();
    let start = words
        .iter()
        .position(|w| {
            w.starts_with("SCENE") && w[5..].chars().all(|c| c.is_ascii_digit()) && w.len() > 5
        })
        .map(|i| i + 1)
        .unwrap_or(0);
    words[start..].join(" ")
}

/// openpi's `max_steps` per suite.
pub fn max_steps(suite: &str) -> u32 {
    match suite {
        "libero_spatial" => 220,
        "libero_object" => 280,
        "libero_goal" => 300,
        "libero_10" => 520,
        _ => 400,
    }
}

//! LIBERO's cameras per problem class (`init_states/cameras.json`: each camera as MuJoCo
//! places it after `env.reset()`), turned into our fixed-camera form (position + look-at point).

use crate::error::ImportError;
use crate::math::{Quat, rotate};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

#[derive(Deserialize)]
struct Camera {
    pos: [f64; 3],
    quat_wxyz: [f64; 4],
    fovy_deg: f64,
}

#[derive(Deserialize)]
struct Problem {
    cameras: BTreeMap<String, Camera>,
}

#[derive(Deserialize)]
struct File {
    problems: BTreeMap<String, Problem>,
}

/// A fixed camera: position, a point it looks at, vertical field of view.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixedCamera {
    /// World position (m).
    pub position: [f64; 3],
    /// A point on the optical axis (where it meets the support surface).
    pub look_at: [f64; 3],
    /// Vertical field of view (deg).
    pub fovy_deg: f64,
}

/// LIBERO's `agentview` of every problem class, from `cameras.json`.
pub fn agentviews(
    path: &Path,
    support_z: impl Fn(&str) -> f64,
) -> Result<BTreeMap<String, FixedCamera>, ImportError> {
    let text = crate::error::read(path)?;
    let file: File = serde_json::from_str(&text).map_err(|e| ImportError::Syntax {
        path: path.to_owned(),
        line: e.line(),
        element: "cameras JSON".into(),
        reason: e.to_string(),
    })?;
    let mut out = BTreeMap::new();
    for (key, p) in file.problems {
        let class = key.rsplit('/').next().unwrap_or(&key).to_owned();
        let Some(c) = p.cameras.get("agentview") else {
            continue;
        };
        // MuJoCo cameras look along their local -z.
        let q: Quat = crate::math::normalize(c.quat_wxyz);
        let dir = rotate(q, [0.0, 0.0, -1.0]);
        let top = support_z(&class);
        let t = if dir[2] < -1e-6 {
            (c.pos[2] - top) / -dir[2]
        } else {
            1.0
        };
        let look_at = [
            c.pos[0] + t * dir[0],
            c.pos[1] + t * dir[1],
            c.pos[2] + t * dir[2],
        ];
        out.insert(
            class,
            FixedCamera {
                position: c.pos,
                look_at,
                fovy_deg: c.fovy_deg,
            },
        );
    }
    Ok(out)
}

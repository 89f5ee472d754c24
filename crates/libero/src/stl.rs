//! STL meshes (binary or ASCII) -> their distinct vertices, for convex-hull colliders.

use crate::error::ImportError;
use crate::math::Vec3;
use std::path::Path;

/// Distinct vertices of an STL file, in file order.
pub fn read_points(path: &Path) -> Result<Vec<Vec3>, ImportError> {
    let bytes = std::fs::read(path).map_err(|e| ImportError::Io {
        path: path.to_owned(),
        message: e.to_string(),
    })?;
    let bad = |reason: &str| ImportError::Syntax {
        path: path.to_owned(),
        line: 1,
        element: "STL".into(),
        reason: reason.into(),
    };
    let mut raw: Vec<Vec3> = Vec::new();
    let binary_len = (bytes.len() >= 84).then(|| {
        84 + 50 * u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize
    });
    if binary_len == Some(bytes.len()) {
        for tri in bytes[84..].chunks_exact(50) {
            for v in 0..3 {
                let mut p = [0.0; 3];
                for (k, c) in p.iter_mut().enumerate() {
                    let o = 12 + 12 * v + 4 * k;
                    *c = f32::from_le_bytes([tri[o], tri[o + 1], tri[o + 2], tri[o + 3]]) as f64;
                }
                raw.push(p);
            }
        }
    } else {
        let text = std::str::from_utf8(&bytes).map_err(|_| bad("neither binary nor ASCII STL"))?;
        for line in text.lines() {
            let mut it = line.split_whitespace();
            if it.next() == Some("vertex") {
                let v: Vec<f64> = it.filter_map(|t| t.parse().ok()).collect();
                if v.len() != 3 {
                    return Err(bad("vertex line without 3 numbers"));
                }
                raw.push([v[0], v[1], v[2]]);
            }
        }
    }
    if raw.len() < 4 || raw.iter().flatten().any(|c| !c.is_finite()) {
        return Err(bad("fewer than 4 finite vertices"));
    }
    let mut seen = std::collections::BTreeSet::new();
    Ok(raw
        .into_iter()
        .filter(|p| seen.insert(p.map(f64::to_bits)))
        .collect())
}

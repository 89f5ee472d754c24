//! Small building blocks of scene validation: the issue type and number checks.

use super::format::*;

/// A problem found in a scene: which field, why, and a text to locate its line.
pub(crate) struct Issue {
    pub field: String,
    pub reason: String,
    pub section: String,
    pub needle: Option<String>,
}

pub(crate) fn issue(
    field: impl Into<String>,
    reason: impl Into<String>,
    section: &str,
    needle: Option<&str>,
) -> Issue {
    Issue {
        field: field.into(),
        reason: reason.into(),
        section: section.to_owned(),
        needle: needle.map(str::to_owned),
    }
}

pub(crate) fn finite(field: &str, v: &[f32], section: &str) -> Result<(), Issue> {
    let key = field.rsplit('.').next().unwrap_or(field);
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(issue(
            format!("{field}[{i}]"),
            format!("must be a finite number, got {}", v[i]),
            section,
            Some(key),
        )),
        None => Ok(()),
    }
}

pub(crate) fn positive(field: &str, v: &[f32], section: &str) -> Result<(), Issue> {
    finite(field, v, section)?;
    let key = field.rsplit('.').next().unwrap_or(field);
    match v.iter().position(|x| *x <= 0.0) {
        Some(i) => Err(issue(
            format!("{field}[{i}]"),
            format!("must be positive, got {}", v[i]),
            section,
            Some(key),
        )),
        None => Ok(()),
    }
}

/// Radius of the largest circle that fits the shape's footprint (used to detect init regions
/// whose objects can never be placed apart).
pub fn inscribed_radius(shape: &ShapeSpec) -> f32 {
    match shape {
        ShapeSpec::Box { size } => 0.5 * size[0].min(size[1]),
        ShapeSpec::Cylinder { radius, .. }
        | ShapeSpec::Sphere { radius }
        | ShapeSpec::Bowl { radius, .. } => *radius,
        // Imported objects: LIBERO's regions are disjoint, no footprint test.
        ShapeSpec::Compound {} => 0.0,
    }
}

pub(crate) fn shape_numbers(shape: &ShapeSpec) -> Vec<f32> {
    match shape {
        ShapeSpec::Box { size } => size.to_vec(),
        ShapeSpec::Cylinder { radius, height } => vec![*radius, *height],
        ShapeSpec::Sphere { radius } => vec![*radius],
        ShapeSpec::Bowl {
            radius,
            height,
            wall,
            ..
        } => vec![*radius, *height, *wall],
        ShapeSpec::Compound {} => Vec::new(),
    }
}

pub(crate) fn max_rect_distance(a: &[f32; 4], b: &[f32; 4]) -> f32 {
    let dx = (a[2] - b[0]).abs().max((b[2] - a[0]).abs());
    let dy = (a[3] - b[1]).abs().max((b[3] - a[1]).abs());
    (dx * dx + dy * dy).sqrt()
}

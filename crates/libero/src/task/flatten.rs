//! MJCF body tree -> a fixture's housing and moving parts (or an object's geoms), sites with
//! the part they ride on.

use super::{PartDesc, PlacedGeom};
use crate::error::ImportError;
use crate::math::Pose;
use crate::mjcf::Body;
use std::path::Path;

fn local(b: &Body) -> Pose {
    Pose {
        pos: b.pos,
        quat: b.quat,
    }
}

fn placed(frame: &Pose, b: &Body) -> Vec<PlacedGeom> {
    b.geoms
        .iter()
        .map(|g| PlacedGeom {
            shape: g.shape.clone(),
            pose: frame.compose(&Pose {
                pos: g.pos,
                quat: g.quat,
            }),
        })
        .collect()
}

/// Walks the body tree: geoms of joint-less bodies go to the current owner (housing or part);
/// a body with a joint starts a part. Sites are recorded with their owner part.
pub(super) struct Flat {
    pub housing: Vec<PlacedGeom>,
    pub housing_mass: f64,
    pub parts: Vec<PartDesc>,
    pub sites: Vec<(String, Option<String>, Pose, Vec<f64>)>,
}

pub(super) fn flatten(
    path: &Path,
    b: &Body,
    frame: Pose,
    part: Option<usize>,
    flat: &mut Flat,
) -> Result<(), ImportError> {
    let mut part = part;
    let mut frame = frame;
    if let Some(j) = b.joints.first() {
        if b.joints.len() > 1 || part.is_some() {
            return Err(ImportError::unsupported(
                path,
                j.line,
                format!("<joint name=\"{}\">", j.name),
                "nested or multiple joints per body are not supported",
            ));
        }
        let range = j.range.ok_or_else(|| {
            ImportError::unsupported(
                path,
                j.line,
                format!("<joint name=\"{}\">", j.name),
                "unlimited joints are not supported",
            )
        })?;
        flat.parts.push(PartDesc {
            joint: j.name.clone(),
            hinge: j.hinge,
            frame,
            axis: j.axis,
            anchor: j.pos,
            range,
            damping: j.damping,
            mass: 0.0,
            geoms: Vec::new(),
            initial: 0.0,
        });
        part = Some(flat.parts.len() - 1);
        frame = Pose::IDENTITY;
    }
    let geoms = placed(&frame, b);
    let mass: f64 = b.geoms.iter().map(|g| g.mass).sum();
    match part {
        Some(i) => {
            // MuJoCo: an `<inertial>` replaces the body's geom-derived mass.
            let p = &mut flat.parts[i];
            p.mass += b.inertial_mass.unwrap_or(mass);
            p.geoms.extend(geoms);
        }
        None => {
            flat.housing.extend(geoms);
            flat.housing_mass += b.inertial_mass.unwrap_or(mass);
        }
    }
    for s in &b.sites {
        let pose = frame.compose(&Pose {
            pos: s.pos,
            quat: s.quat,
        });
        flat.sites.push((
            s.name.clone(),
            part.map(|i| flat.parts[i].joint.clone()),
            pose,
            s.size.clone(),
        ));
    }
    for c in &b.children {
        flatten(path, c, frame.compose(&local(c)), part, flat)?;
    }
    Ok(())
}

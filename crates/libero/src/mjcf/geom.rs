//! Collision geoms of the MJCF subset: shapes, volumes, MuJoCo's mass rule.

use super::{Body, Ctx, geom_attrs, last_attr};
use crate::error::ImportError;
use crate::math::{Quat, Vec3};
use crate::xml::Element;

/// MuJoCo's default geom density (kg/m^3).
pub const MUJOCO_DEFAULT_DENSITY: f64 = 1000.0;

/// Collision geometry of one geom, MuJoCo conventions (half sizes; cylinder and capsule axes
/// along local z).
#[derive(Debug, Clone, PartialEq)]
pub enum GeomShape {
    /// Half extents.
    Box([f64; 3]),
    /// Radius.
    Sphere(f64),
    /// Radius and half length.
    Cylinder(f64, f64),
    /// Radius and half length of the segment.
    Capsule(f64, f64),
    /// Convex hull of these points (scaled mesh vertices).
    Hull(Vec<Vec3>),
}

impl GeomShape {
    /// Volume (m^3) as MuJoCo uses it for `density` (hull: its bounding box, an upper bound).
    pub fn volume(&self) -> f64 {
        use std::f64::consts::PI;
        match self {
            GeomShape::Box(h) => 8.0 * h[0] * h[1] * h[2],
            GeomShape::Sphere(r) => 4.0 / 3.0 * PI * r.powi(3),
            GeomShape::Cylinder(r, h) => PI * r * r * 2.0 * h,
            GeomShape::Capsule(r, h) => PI * r * r * 2.0 * h + 4.0 / 3.0 * PI * r.powi(3),
            GeomShape::Hull(p) => {
                let (lo, hi) = bounds(p);
                (0..3).map(|i| (hi[i] - lo[i]).max(0.0)).product()
            }
        }
    }
}

fn bounds(p: &[Vec3]) -> (Vec3, Vec3) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for v in p {
        for i in 0..3 {
            lo[i] = lo[i].min(v[i]);
            hi[i] = hi[i].max(v[i]);
        }
    }
    (lo, hi)
}

/// A collision geom in its body's frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Geom {
    /// Shape.
    pub shape: GeomShape,
    /// Position in the body frame (m).
    pub pos: Vec3,
    /// Orientation in the body frame (w, x, y, z).
    pub quat: Quat,
    /// Mass (kg): the `mass` attribute, else density x volume.
    pub mass: f64,
    /// Sliding friction.
    pub friction: f64,
    /// Line in the file.
    pub line: usize,
}

pub(super) fn geom(ctx: &Ctx, e: &Element, body: &mut Body) -> Result<(), ImportError> {
    let attrs = geom_attrs(ctx, e);
    let get = |k: &str| last_attr(&attrs, k);
    let contype = get("contype").unwrap_or("1");
    let conaffinity = get("conaffinity").unwrap_or("1");
    let group = get("group").unwrap_or("0");
    let visual = (contype.trim() == "0" && conaffinity.trim() == "0") || group.trim() != "0";
    if visual {
        if body.visual_rgba.is_none() {
            body.visual_rgba = get("material")
                .and_then(|m| ctx.materials.get(m).copied())
                .or(match get("rgba") {
                    Some(v) => Some(ctx.fixed::<4>(e, "rgba", v)?),
                    None => None,
                });
        }
        return Ok(());
    }
    let kind = get("type").unwrap_or("sphere");
    let size = match get("size") {
        Some(v) => ctx.nums(e, "size", v)?,
        None => Vec::new(),
    };
    let need = |n: usize| -> Result<(), ImportError> {
        if size.len() < n || size[..n].iter().any(|&s| s <= 0.0) {
            Err(ctx.err(
                e,
                format!("type {kind} needs {n} positive size values, got {size:?}"),
            ))
        } else {
            Ok(())
        }
    };
    let shape = match kind {
        "box" => {
            need(3)?;
            GeomShape::Box([size[0], size[1], size[2]])
        }
        "sphere" => {
            need(1)?;
            GeomShape::Sphere(size[0])
        }
        "cylinder" => {
            need(2)?;
            GeomShape::Cylinder(size[0], size[1])
        }
        "capsule" => {
            need(2)?;
            GeomShape::Capsule(size[0], size[1])
        }
        "mesh" => {
            let name = get("mesh").ok_or_else(|| ctx.err(e, "mesh geom without `mesh`"))?;
            let (file, scale) = ctx
                .meshes
                .get(name)
                .ok_or_else(|| ctx.err(e, format!("unknown mesh {name:?}")))?;
            let points = crate::stl::read_points(file)?
                .into_iter()
                .map(|p| [p[0] * scale[0], p[1] * scale[1], p[2] * scale[2]])
                .collect();
            GeomShape::Hull(points)
        }
        other => return Err(ctx.err(e, format!("collision geom type {other:?} is not supported"))),
    };
    let (pos, quat) = ctx.pose(e, &attrs)?;
    let density = match get("density") {
        Some(v) => ctx.fixed::<1>(e, "density", v)?[0],
        None => MUJOCO_DEFAULT_DENSITY,
    };
    let mass = match get("mass") {
        Some(v) => ctx.fixed::<1>(e, "mass", v)?[0],
        None => density * shape.volume(),
    };
    let friction = match get("friction") {
        Some(v) => ctx.nums(e, "friction", v)?.first().copied().unwrap_or(1.0),
        None => 1.0,
    };
    body.geoms.push(Geom {
        shape,
        pos,
        quat,
        mass,
        friction,
        line: e.line,
    });
    Ok(())
}

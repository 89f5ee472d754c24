//! The subset of MuJoCo's MJCF that LIBERO's object and fixture assets use, read into a body
//! tree ([`Model`]) of collision geoms, joints, sites and inertials. Visual-only geoms
//! (`contype = conaffinity = 0`, or group 1) are dropped; `<default>` classes, `pos`, `quat`,
//! `euler` (with `<compiler angle>`), box / sphere / cylinder / capsule / mesh (STL) geoms are
//! understood; anything else that would change collision geometry is an error.

use crate::error::ImportError;
use crate::math::{Quat, Vec3, quat_from_euler_xyz};
use crate::xml::{self, Element};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

mod geom;
use geom::geom;
pub use geom::{Geom, GeomShape, MUJOCO_DEFAULT_DENSITY};

/// A hinge or slide joint of a body.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// Name in the asset (`top_level`, `microjoint`, `button`).
    pub name: String,
    /// Hinge (true) or slide (false).
    pub hinge: bool,
    /// Axis in the body frame.
    pub axis: Vec3,
    /// Anchor in the body frame (m).
    pub pos: Vec3,
    /// Range (m or rad); `None` if unlimited.
    pub range: Option<[f64; 2]>,
    /// Damping (N s/m or N m s/rad).
    pub damping: f64,
    /// Line in the file.
    pub line: usize,
}

/// A site (a named box or point) in its body's frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Site {
    /// Name in the asset.
    pub name: String,
    /// Position (m).
    pub pos: Vec3,
    /// Orientation (w, x, y, z).
    pub quat: Quat,
    /// Size as written (box: half extents; fewer entries for other types).
    pub size: Vec<f64>,
}

/// One body of the tree.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// Name (may be empty).
    pub name: String,
    /// Position in the parent frame (m).
    pub pos: Vec3,
    /// Orientation in the parent frame (w, x, y, z).
    pub quat: Quat,
    /// Collision geoms.
    pub geoms: Vec<Geom>,
    /// Joints (LIBERO's fixtures have at most one per body).
    pub joints: Vec<Joint>,
    /// Sites.
    pub sites: Vec<Site>,
    /// `<inertial mass>` if given.
    pub inertial_mass: Option<f64>,
    /// Child bodies.
    pub children: Vec<Body>,
    /// RGBA of the first visual geom's material, if any.
    pub visual_rgba: Option<[f64; 4]>,
    /// Line in the file.
    pub line: usize,
}

/// An asset file read into its `object` body.
#[derive(Debug, Clone)]
pub struct Model {
    /// The file.
    pub path: PathBuf,
    /// The body named `object` (robosuite's `MujocoXMLObject` root).
    pub object: Body,
}

pub(super) struct Ctx<'a> {
    pub(super) path: &'a Path,
    pub(super) dir: PathBuf,
    pub(super) radians: bool,
    pub(super) defaults: BTreeMap<String, Vec<(String, String)>>,
    pub(super) materials: BTreeMap<String, [f64; 4]>,
    pub(super) meshes: BTreeMap<String, (PathBuf, Vec3)>,
}

impl Ctx<'_> {
    pub(super) fn err(&self, e: &Element, reason: impl Into<String>) -> ImportError {
        ImportError::unsupported(self.path, e.line, format!("<{}>", e.name), reason)
    }
    pub(super) fn nums(&self, e: &Element, key: &str, v: &str) -> Result<Vec<f64>, ImportError> {
        v.split_whitespace()
            .map(|t| {
                t.parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| {
                        self.err(e, format!("attribute {key}={v:?}: not a list of numbers"))
                    })
            })
            .collect()
    }
    pub(super) fn fixed<const N: usize>(
        &self,
        e: &Element,
        key: &str,
        v: &str,
    ) -> Result<[f64; N], ImportError> {
        let n = self.nums(e, key, v)?;
        n.clone().try_into().map_err(|_| {
            self.err(
                e,
                format!("attribute {key} needs {N} numbers, got {}", n.len()),
            )
        })
    }
    /// Pose attributes of a body, geom or site.
    pub(super) fn pose(
        &self,
        e: &Element,
        attrs: &[(String, String)],
    ) -> Result<(Vec3, Quat), ImportError> {
        let get = |k: &str| last_attr(attrs, k);
        let pos = match get("pos") {
            Some(v) => self.fixed::<3>(e, "pos", v)?,
            None => [0.0; 3],
        };
        let mut quat = [1.0, 0.0, 0.0, 0.0];
        if let Some(v) = get("quat") {
            quat = crate::math::normalize(self.fixed::<4>(e, "quat", v)?);
        }
        if let Some(v) = get("euler") {
            let mut a = self.fixed::<3>(e, "euler", v)?;
            if !self.radians {
                a = a.map(f64::to_radians);
            }
            quat = quat_from_euler_xyz(a);
        }
        for k in ["axisangle", "xyaxes", "zaxis", "fromto"] {
            if get(k).is_some() {
                return Err(self.err(e, format!("attribute {k} is not supported")));
            }
        }
        Ok((pos, quat))
    }
}

/// Attributes of a `<geom>` after applying `<default>` classes (main, then the element's class).
/// The last value of attribute `key` (later entries override earlier ones: defaults first).
pub(super) fn last_attr<'a>(attrs: &'a [(String, String)], key: &str) -> Option<&'a str> {
    attrs
        .iter()
        .rev()
        .find(|(a, _)| a == key)
        .map(|(_, v)| v.as_str())
}

pub(super) fn geom_attrs(ctx: &Ctx, e: &Element) -> Vec<(String, String)> {
    let mut out = ctx.defaults.get("main").cloned().unwrap_or_default();
    if let Some(c) = e.attr("class")
        && let Some(d) = ctx.defaults.get(c)
    {
        out.extend(d.iter().cloned());
    }
    out.extend(e.attrs.iter().cloned());
    out
}

fn read_defaults(el: &Element, class: &str, out: &mut BTreeMap<String, Vec<(String, String)>>) {
    for c in &el.children {
        match c.name.as_str() {
            "geom" => out
                .entry(class.to_owned())
                .or_default()
                .extend(c.attrs.iter().cloned()),
            "default" => {
                let name = c.attr("class").unwrap_or(class);
                // Nested defaults inherit their parent's geom attributes.
                let inherited = out.get(class).cloned().unwrap_or_default();
                out.entry(name.to_owned())
                    .or_default()
                    .splice(0..0, inherited);
                read_defaults(c, name, out);
            }
            _ => {}
        }
    }
}

fn body(ctx: &Ctx, e: &Element) -> Result<Body, ImportError> {
    let (pos, quat) = ctx.pose(e, &e.attrs)?;
    let mut b = Body {
        name: e.attr("name").unwrap_or("").to_owned(),
        pos,
        quat,
        geoms: Vec::new(),
        joints: Vec::new(),
        sites: Vec::new(),
        inertial_mass: None,
        children: Vec::new(),
        visual_rgba: None,
        line: e.line,
    };
    for c in &e.children {
        match c.name.as_str() {
            "geom" => geom(ctx, c, &mut b)?,
            "body" => b.children.push(body(ctx, c)?),
            "site" => {
                let (pos, quat) = ctx.pose(c, &c.attrs)?;
                b.sites.push(Site {
                    name: c.attr("name").unwrap_or("").to_owned(),
                    pos,
                    quat,
                    size: match c.attr("size") {
                        Some(v) => ctx.nums(c, "size", v)?,
                        None => vec![0.005],
                    },
                });
            }
            "joint" => {
                let kind = c.attr("type").unwrap_or("hinge");
                if kind != "hinge" && kind != "slide" {
                    return Err(ctx.err(c, format!("joint type {kind:?} is not supported")));
                }
                let name = c
                    .attr("name")
                    .ok_or_else(|| ctx.err(c, "joint without a name"))?
                    .to_owned();
                let axis = match c.attr("axis") {
                    Some(v) => crate::math::normalize3(ctx.fixed::<3>(c, "axis", v)?),
                    None => [0.0, 0.0, 1.0],
                };
                let jpos = match c.attr("pos") {
                    Some(v) => ctx.fixed::<3>(c, "pos", v)?,
                    None => [0.0; 3],
                };
                let range = match c.attr("range") {
                    Some(v) if c.attr("limited") != Some("false") => {
                        let mut r = ctx.fixed::<2>(c, "range", v)?;
                        if kind == "hinge" && !ctx.radians {
                            r = r.map(f64::to_radians);
                        }
                        Some(r)
                    }
                    _ => None,
                };
                let damping = match c.attr("damping") {
                    Some(v) => ctx.fixed::<1>(c, "damping", v)?[0],
                    None => 0.0,
                };
                b.joints.push(Joint {
                    name,
                    hinge: kind == "hinge",
                    axis,
                    pos: jpos,
                    range,
                    damping,
                    line: c.line,
                });
            }
            "inertial" => {
                let m = c
                    .attr("mass")
                    .ok_or_else(|| ctx.err(c, "inertial without mass"))?;
                b.inertial_mass = Some(ctx.fixed::<1>(c, "mass", m)?[0]);
            }
            "freejoint" => {}
            other => {
                return Err(ctx.err(
                    c,
                    format!("element <{other}> inside <body> is not supported"),
                ));
            }
        }
    }
    Ok(b)
}

fn find_object(e: &Element) -> Option<&Element> {
    if e.name == "body" && e.attr("name") == Some("object") {
        return Some(e);
    }
    e.children.iter().find_map(find_object)
}

/// Parses MJCF text; `path` names the file and anchors mesh paths.
pub fn parse(text: &str, path: &Path) -> Result<Model, ImportError> {
    let root = xml::parse(text, path)?;
    if root.name != "mujoco" {
        return Err(ImportError::unsupported(
            path,
            root.line,
            format!("<{}>", root.name),
            "root element must be <mujoco>",
        ));
    }
    let mut ctx = Ctx {
        path,
        dir: path.parent().unwrap_or(Path::new(".")).to_owned(),
        radians: false,
        defaults: BTreeMap::new(),
        materials: BTreeMap::new(),
        meshes: BTreeMap::new(),
    };
    let mut meshdir = PathBuf::new();
    if let Some(c) = root.child("compiler") {
        ctx.radians = c.attr("angle") == Some("radian");
        if let Some(m) = c.attr("meshdir") {
            meshdir = PathBuf::from(m);
        }
    }
    for d in root.children_named("default") {
        let class = d.attr("class").unwrap_or("main");
        read_defaults(d, class, &mut ctx.defaults);
    }
    for a in root.children_named("asset") {
        for c in &a.children {
            match c.name.as_str() {
                "material" => {
                    if let (Some(n), Some(v)) = (c.attr("name"), c.attr("rgba")) {
                        let rgba = ctx.fixed::<4>(c, "rgba", v)?;
                        ctx.materials.insert(n.to_owned(), rgba);
                    }
                }
                "mesh" => {
                    let file = c
                        .attr("file")
                        .ok_or_else(|| ctx.err(c, "mesh without file"))?;
                    let name = c.attr("name").map(str::to_owned).unwrap_or_else(|| {
                        Path::new(file)
                            .file_stem()
                            .map(|s| s.to_string_lossy().into_owned())
                            .unwrap_or_default()
                    });
                    let scale = match c.attr("scale") {
                        Some(v) => ctx.fixed::<3>(c, "scale", v)?,
                        None => [1.0; 3],
                    };
                    let p = ctx.dir.join(&meshdir).join(file);
                    ctx.meshes.insert(name, (p, scale));
                }
                _ => {}
            }
        }
    }
    let world = root
        .child("worldbody")
        .ok_or_else(|| ImportError::unsupported(path, root.line, "<worldbody>", "missing"))?;
    let object = find_object(world).ok_or_else(|| {
        ImportError::unsupported(
            path,
            world.line,
            "<body name=\"object\">",
            "missing (robosuite objects need it)",
        )
    })?;
    Ok(Model {
        path: path.to_owned(),
        object: body(&ctx, object)?,
    })
}

/// Reads and parses an MJCF asset.
pub fn load(path: &Path) -> Result<Model, ImportError> {
    parse(&crate::error::read(path)?, path)
}

#[cfg(test)]
mod tests;

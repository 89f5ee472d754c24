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

struct Ctx<'a> {
    path: &'a Path,
    dir: PathBuf,
    radians: bool,
    defaults: BTreeMap<String, Vec<(String, String)>>,
    materials: BTreeMap<String, [f64; 4]>,
    meshes: BTreeMap<String, (PathBuf, Vec3)>,
}

impl Ctx<'_> {
    fn err(&self, e: &Element, reason: impl Into<String>) -> ImportError {
        ImportError::unsupported(self.path, e.line, format!("<{}>", e.name), reason)
    }
    fn nums(&self, e: &Element, key: &str, v: &str) -> Result<Vec<f64>, ImportError> {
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
    fn fixed<const N: usize>(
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
    fn pose(&self, e: &Element, attrs: &[(String, String)]) -> Result<(Vec3, Quat), ImportError> {
        let get = |k: &str| {
            attrs
                .iter()
                .rev()
                .find(|(a, _)| a == k)
                .map(|(_, v)| v.as_str())
        };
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
fn geom_attrs(ctx: &Ctx, e: &Element) -> Vec<(String, String)> {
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

fn geom(ctx: &Ctx, e: &Element, body: &mut Body) -> Result<(), ImportError> {
    let attrs = geom_attrs(ctx, e);
    let get = |k: &str| {
        attrs
            .iter()
            .rev()
            .find(|(a, _)| a == k)
            .map(|(_, v)| v.as_str())
    };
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
mod tests {
    use super::*;

    const GOOD: &str = r#"<mujoco model="t"><compiler angle="radian"/>
<asset><material name="red" rgba="1 0 0 1"/></asset>
<default><default class="col"><geom group="0" density="100"/></default></default>
<worldbody><body><body name="object">
  <geom type="mesh" mesh="nothing" contype="0" conaffinity="0" group="1" material="red"/>
  <geom class="col" type="box" size="0.1 0.2 0.3" pos="0 0 0.3"/>
  <geom type="cylinder" size="0.05 0.1" mass="2" euler="1.5707963 0 0"/>
  <body name="door" pos="0.1 0 0"><joint name="hinge" type="hinge" axis="0 0 1" range="-1 0" damping="0.5"/>
    <site name="region" type="box" size="0.1 0.1 0.1"/><geom type="capsule" size="0.01 0.05"/></body>
</body></body></worldbody></mujoco>"#;

    #[test]
    fn reads_collision_geoms_masses_joints_sites() {
        let m = parse(GOOD, Path::new("t.xml")).unwrap();
        let o = &m.object;
        assert_eq!(o.geoms.len(), 2, "the visual mesh is dropped");
        assert!((o.geoms[0].mass - 100.0 * 0.2 * 0.4 * 0.6).abs() < 1e-9);
        assert_eq!(o.geoms[1].mass, 2.0);
        assert!((o.geoms[1].quat[1] - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-6);
        assert_eq!(o.visual_rgba, Some([1.0, 0.0, 0.0, 1.0]));
        let door = &o.children[0];
        assert_eq!(door.joints[0].range, Some([-1.0, 0.0]));
        assert_eq!(door.sites[0].name, "region");
        // Default density 1000 for geoms without one.
        let cap = GeomShape::Capsule(0.01, 0.05).volume() * MUJOCO_DEFAULT_DENSITY;
        assert!((door.geoms[0].mass - cap).abs() < 1e-12);
    }

    #[test]
    fn unsupported_constructs_are_located() {
        let cases = [
            (
                GOOD.replace("type=\"capsule\"", "type=\"ellipsoid\""),
                9,
                "<geom>",
            ),
            (
                GOOD.replace("size=\"0.1 0.2 0.3\"", "size=\"0.1 x 0.3\""),
                6,
                "<geom>",
            ),
            (
                GOOD.replace("type=\"hinge\"", "type=\"ball\""),
                8,
                "<joint>",
            ),
            (
                GOOD.replace("name=\"object\"", "name=\"thing\""),
                4,
                "<body name=\"object\">",
            ),
            (GOOD.replace("<site name", "<camera name"), 9, "<camera>"),
        ];
        for (text, line, element) in cases {
            match parse(&text, Path::new("bad.xml")) {
                Err(ImportError::Unsupported {
                    line: l,
                    element: e,
                    ..
                }) => {
                    assert_eq!((l, e.as_str()), (line, element))
                }
                other => panic!("{element}: {other:?}"),
            }
        }
    }
}

//! A LIBERO task as plain data: [`Task`] is built from a BDDL problem, the asset MJCF of every
//! class it names, and the task's exported init state 0 (for where LIBERO put the fixtures and
//! spawned the objects). Nothing here knows the simulator.

use crate::bddl::{Atom, Problem};
use crate::catalog::{self, Thresholds};
use crate::error::ImportError;
use crate::init_states::{ExportedPose, ExportedTask};
use crate::math::Pose;
use crate::mjcf::{self, GeomShape};

mod arena;
mod flatten;
pub use arena::{Arena, arena, instruction_from_name, max_steps};
use flatten::{Flat, flatten};
use std::path::Path;

/// A collision geom placed in its owner's frame.
#[derive(Debug, Clone, PartialEq)]
pub struct PlacedGeom {
    /// Shape (MuJoCo half sizes).
    pub shape: GeomShape,
    /// Pose in the owner frame.
    pub pose: Pose,
}

/// A free object.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectDesc {
    /// Instance name (`akita_black_bowl_1`).
    pub name: String,
    /// LIBERO class (`akita_black_bowl`).
    pub class: String,
    /// Collision geoms in the object's root-body frame.
    pub geoms: Vec<PlacedGeom>,
    /// Mass (kg): LIBERO's measured body mass where known ([`catalog::measured_mass`]), else
    /// MuJoCo's derivation over the collision geoms (density x volume unless `mass` is given).
    pub mass: f64,
    /// Sliding friction.
    pub friction: f64,
    /// Colour.
    pub color: [f64; 3],
    /// Where LIBERO spawns it at init state 0 (world).
    pub spawn: Pose,
}

/// The moving part of an articulated fixture: one body on one hinge or slide joint.
#[derive(Debug, Clone, PartialEq)]
pub struct PartDesc {
    /// Joint name in the asset (`top_level`); init states key it `<fixture>_<joint>`.
    pub joint: String,
    /// Hinge (true) or slide.
    pub hinge: bool,
    /// Part body frame in the fixture frame at q = 0.
    pub frame: Pose,
    /// Joint axis in the part frame.
    pub axis: [f64; 3],
    /// Joint anchor in the part frame.
    pub anchor: [f64; 3],
    /// Range (m or rad).
    pub range: [f64; 2],
    /// Damping.
    pub damping: f64,
    /// Mass (kg): `<inertial>` if given, else the geoms'.
    pub mass: f64,
    /// Collision geoms in the part frame.
    pub geoms: Vec<PlacedGeom>,
    /// Joint position at init state 0.
    pub initial: f64,
}

/// A fixture: a fixed housing plus optional moving parts.
#[derive(Debug, Clone, PartialEq)]
pub struct FixtureDesc {
    /// Instance name.
    pub name: String,
    /// LIBERO class.
    pub class: String,
    /// Housing geoms in the fixture frame.
    pub geoms: Vec<PlacedGeom>,
    /// Moving parts.
    pub parts: Vec<PartDesc>,
    /// Predicate thresholds of the class.
    pub thresholds: Thresholds,
    /// Colour.
    pub color: [f64; 3],
    /// Pose at init state 0 (world).
    pub pose: Pose,
}

/// A site of an object or fixture used as a region (`wooden_cabinet_1_top_region`).
#[derive(Debug, Clone, PartialEq)]
pub struct SiteDesc {
    /// Full name.
    pub name: String,
    /// Owner instance.
    pub owner: String,
    /// The moving part (joint name) whose body carries the site, if any.
    pub part: Option<String>,
    /// Pose in the owner (or part) frame.
    pub pose: Pose,
    /// Half extents.
    pub half_size: [f64; 3],
}

/// A table region (LIBERO `TargetZone`), in world coordinates.
#[derive(Debug, Clone, PartialEq)]
pub struct RegionDesc {
    /// Full name.
    pub name: String,
    /// `[x_min, y_min, x_max, y_max]` (world, m).
    pub rect: [f64; 4],
    /// Yaw range (rad); `[0, 0]` if none.
    pub yaw: [f64; 2],
    /// World z of the zone's site centre.
    pub site_z: f64,
}

/// A whole task.
#[derive(Debug, Clone, PartialEq)]
pub struct Task {
    /// Suite (`libero_spatial`).
    pub suite: String,
    /// Task id in the suite's order.
    pub id: usize,
    /// BDDL file stem.
    pub name: String,
    /// The instruction openpi sends (from the file name).
    pub instruction: String,
    /// BDDL path relative to the vendored `bddl_files/`.
    pub bddl: String,
    /// Episode limit (openpi's max_steps per suite).
    pub max_episode_steps: u32,
    /// Arena.
    pub arena: Arena,
    /// Robot base (`robot0_base`) in the world.
    pub robot_base: Pose,
    /// Objects, in BDDL order.
    pub objects: Vec<ObjectDesc>,
    /// Fixtures (not the workspace), in BDDL order.
    pub fixtures: Vec<FixtureDesc>,
    /// Table regions.
    pub regions: Vec<RegionDesc>,
    /// Sites used as regions.
    pub sites: Vec<SiteDesc>,
    /// Initial atoms.
    pub init: Vec<Atom>,
    /// Goal atoms (a conjunction).
    pub goal: Vec<Atom>,
}

fn pose_of(p: &ExportedPose) -> Pose {
    Pose {
        pos: p.pos,
        quat: crate::math::normalize(p.quat_wxyz),
    }
}

/// Builds the task of `bddl` (already parsed) with the asset folder `assets` and the exported
/// init states `exported` (state 0 gives fixture poses and spawn poses).
pub fn build(
    problem: &Problem,
    suite: &str,
    id: usize,
    assets: &Path,
    exported: &ExportedTask,
) -> Result<Task, ImportError> {
    let path = problem.path.as_path();
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let instruction = instruction_from_name(&name);
    if instruction != exported.language {
        return Err(ImportError::unsupported(
            path,
            1,
            "file name",
            format!(
                "instruction {instruction:?} differs from the init states' language {:?}",
                exported.language
            ),
        ));
    }
    let arena = arena(&problem.class, path, 1)?;
    let state0 = exported
        .init_states
        .first()
        .ok_or_else(|| ImportError::unsupported(path, 0, "init states", "no states"))?;
    let line_of = |inst: &str, section: &str| -> usize {
        crate::error::read(path)
            .ok()
            .and_then(|t| {
                t.lines()
                    .position(|l| l.contains(inst) && (section.is_empty() || l.contains(" - ")))
                    .map(|i| i + 1)
            })
            .unwrap_or(0)
    };
    let mut objects = Vec::new();
    let mut sites = Vec::new();
    let mut fixtures = Vec::new();
    let mut models = Vec::new();
    for (inst, class, is_fixture) in problem
        .objects
        .iter()
        .map(|(a, b)| (a, b, false))
        .chain(problem.fixtures.iter().map(|(a, b)| (a, b, true)))
    {
        if is_fixture && catalog::is_workspace(class) {
            continue;
        }
        let asset = catalog::asset_path(assets, class).ok_or_else(|| {
            ImportError::unsupported(
                path,
                line_of(inst, " - "),
                class.as_str(),
                "unknown object class (no asset file)",
            )
        })?;
        let model = mjcf::load(&asset)?;
        let mut flat = Flat {
            housing: Vec::new(),
            housing_mass: 0.0,
            parts: Vec::new(),
            sites: Vec::new(),
        };
        flatten(&asset, &model.object, Pose::IDENTITY, None, &mut flat)?;
        let color = catalog::color(class)
            .or(model.object.visual_rgba.map(|c| [c[0], c[1], c[2]]))
            .unwrap_or([0.6, 0.6, 0.6]);
        let friction = model
            .object
            .geoms
            .first()
            .map(|g| g.friction)
            .unwrap_or(1.0);
        for (s, part, pose, size) in flat.sites.drain(..) {
            if size.len() == 3 {
                sites.push(SiteDesc {
                    name: format!("{inst}_{s}"),
                    owner: inst.clone(),
                    part,
                    pose,
                    half_size: [size[0], size[1], size[2]],
                });
            }
        }
        if is_fixture {
            let p = state0.fixtures.get(inst).ok_or_else(|| {
                ImportError::unsupported(
                    path,
                    line_of(inst, " - "),
                    inst.as_str(),
                    "fixture missing from the init states",
                )
            })?;
            let pose = pose_of(p);
            for part in &mut flat.parts {
                part.initial = state0
                    .fixture_joints
                    .get(&format!("{inst}_{}", part.joint))
                    .copied()
                    .unwrap_or(0.0);
            }
            fixtures.push(FixtureDesc {
                name: inst.clone(),
                class: class.clone(),
                geoms: flat.housing,
                parts: flat.parts,
                thresholds: catalog::thresholds(class),
                color,
                pose,
            });
        } else {
            if let Some(p) = flat.parts.first() {
                return Err(ImportError::unsupported(
                    &asset,
                    0,
                    format!("<joint name=\"{}\">", p.joint),
                    "articulated free objects are not supported",
                ));
            }
            let p = state0.objects.get(inst).ok_or_else(|| {
                ImportError::unsupported(
                    path,
                    line_of(inst, " - "),
                    inst.as_str(),
                    "object missing from the init states",
                )
            })?;
            if flat.housing.is_empty() {
                return Err(ImportError::unsupported(
                    &asset,
                    model.object.line,
                    "<body name=\"object\">",
                    "no collision geoms",
                ));
            }
            objects.push(ObjectDesc {
                name: inst.clone(),
                class: class.clone(),
                geoms: flat.housing,
                mass: catalog::measured_mass(class).unwrap_or(flat.housing_mass),
                friction,
                color,
                spawn: pose_of(p),
            });
        }
        models.push(model);
    }
    // Table regions and the sites that regions name.
    let mut regions = Vec::new();
    let mut used_sites = Vec::new();
    for r in &problem.regions {
        if r.target == arena.workspace {
            let rect = r.ranges.first().ok_or_else(|| {
                ImportError::unsupported(
                    path,
                    r.line,
                    r.short_name.as_str(),
                    "table region without `:ranges`",
                )
            })?;
            let (ox, oy) = (arena.offset[0], arena.offset[1]);
            regions.push(RegionDesc {
                name: r.name.clone(),
                rect: [rect[0] + ox, rect[1] + oy, rect[2] + ox, rect[3] + oy],
                yaw: r.yaw_rotation.first().copied().unwrap_or([0.0, 0.0]),
                site_z: arena.site_z,
            });
        } else if let Some(s) = sites.iter().find(|s| s.name == r.name) {
            used_sites.push(s.clone());
        } else if problem
            .init
            .iter()
            .chain(&problem.goal)
            .any(|a| a.args.contains(&r.name))
        {
            // LIBERO skips regions whose target has no such site; only used ones matter.
            return Err(ImportError::unsupported(
                path,
                r.line,
                r.short_name.as_str(),
                format!("target {:?} has no site {:?}", r.target, r.short_name),
            ));
        }
    }
    // Every predicate argument must resolve.
    let known = |n: &str| {
        objects.iter().any(|o| o.name == n)
            || fixtures.iter().any(|f| f.name == n)
            || regions.iter().any(|r| r.name == n)
            || used_sites.iter().any(|s| s.name == n)
    };
    for a in problem.init.iter().chain(&problem.goal) {
        for arg in &a.args {
            if !known(arg) {
                return Err(ImportError::unsupported(
                    path,
                    a.line,
                    arg.as_str(),
                    "names no object, fixture or region",
                ));
            }
        }
    }
    for f in &fixtures {
        let q = f.pose.quat;
        if q[1].abs() > 1e-6 || q[2].abs() > 1e-6 {
            return Err(ImportError::unsupported(
                path,
                0,
                f.name.as_str(),
                "fixture is tilted (only yaw is supported)",
            ));
        }
    }
    Ok(Task {
        suite: suite.to_owned(),
        id,
        name,
        instruction,
        bddl: format!(
            "{suite}/{}",
            path.file_name()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default()
        ),
        max_episode_steps: max_steps(suite),
        arena,
        robot_base: pose_of(&exported.robot_base_pose),
        objects,
        fixtures,
        regions,
        sites: used_sites,
        init: problem.init.clone(),
        goal: problem.goal.clone(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn instructions_drop_scene_prefixes() {
        assert_eq!(
            instruction_from_name("KITCHEN_SCENE3_turn_on_the_stove_and_put_the_moka_pot_on_it"),
            "turn on the stove and put the moka pot on it"
        );
        assert_eq!(
            instruction_from_name("open_the_middle_drawer_of_the_cabinet"),
            "open the middle drawer of the cabinet"
        );
    }
}

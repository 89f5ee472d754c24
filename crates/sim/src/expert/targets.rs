//! Where a pick-and-place skill puts its object: the footprint centre, the release and carry
//! heights and the horizontal tolerance, from the destination's geometry at this step.

use super::GoalExpert;
use super::geometry::{bounds, rotate};
use super::pick_place::{ObjectView, PlaceTarget};
use super::plan::Destination;
use crate::obs::Observation;
use crate::world::World;

impl GoalExpert {
    pub(super) fn place_target(
        &self,
        world: &World,
        obs: &Observation,
        destination: &Destination,
        inside: bool,
        held: &ObjectView,
    ) -> Option<PlaceTarget> {
        let spec = &world.scene().spec;
        let table = spec.table.top_height;
        let height = held.hi[2] - held.lo[2];
        let (xy, surface, tolerance) = match destination {
            Destination::Object(name) => {
                let p = obs.object(name)?;
                let (lo, hi) = self.geometry[name].world_bounds(p.position, p.quaternion);
                let xy = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
                let r = 0.25 * ((hi[0] - lo[0]) + (hi[1] - lo[1]));
                let surface = if inside { hi[2] + 0.01 } else { hi[2] };
                // On: LIBERO's check is 3 cm between origins, and a released bowl or ball
                // still slides or rolls a little; release within 1.2 cm.
                let tol = if inside { 0.5 * r } else { 0.25 * r };
                (
                    xy,
                    surface,
                    tol.clamp(0.006, if inside { 0.02 } else { 0.012 }),
                )
            }
            Destination::Region(name) => {
                let r = spec.regions.iter().find(|r| &r.name == name)?;
                let xy = [0.5 * (r.rect[0] + r.rect[2]), 0.5 * (r.rect[1] + r.rect[3])];
                let half = 0.5 * (r.rect[2] - r.rect[0]).min(r.rect[3] - r.rect[1]);
                (
                    xy,
                    r.site_z.unwrap_or(table),
                    (0.5 * half).clamp(0.005, 0.02),
                )
            }
            Destination::Site(name) => {
                let s = spec.sites.iter().find(|s| &s.name == name)?;
                let pose = world.site_pose(s)?;
                let qr = pose.rotation;
                let q = [qr.x, qr.y, qr.z, qr.w];
                let t = pose.translation;
                let h = s.half_size;
                let corners = (0..8).map(|k| {
                    let v = [
                        if k & 1 == 0 { -h[0] } else { h[0] },
                        if k & 2 == 0 { -h[1] } else { h[1] },
                        if k & 4 == 0 { -h[2] } else { h[2] },
                    ];
                    let r = rotate(q, v);
                    [r[0] + t.x, r[1] + t.y, r[2] + t.z]
                });
                let (lo, hi) = bounds(corners);
                let mut xy = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
                // Into a drawer: towards its front, out from under the cabinet above it.
                if let Some(out) = super::make_room::drawer_out(world, name).filter(|_| inside) {
                    let half =
                        0.5 * ((hi[0] - lo[0]) * out[0].abs() + (hi[1] - lo[1]) * out[1].abs());
                    let d = (half - 0.02).clamp(0.0, super::make_room::FRONT_SHIFT);
                    xy = [xy[0] + d * out[0], xy[1] + d * out[1]];
                }
                let half = 0.5 * (hi[0] - lo[0]).min(hi[1] - lo[1]);
                // A thin site is a surface; a deep one on an object (basket) is dropped
                // into from above its top; a deep one on a fixture (drawer, microwave) is
                // entered low.
                let on_object = spec.objects.iter().any(|o| o.name == s.owner);
                let surface = if hi[2] - lo[2] < 0.04 || on_object {
                    hi[2]
                } else {
                    lo[2] + 0.02
                };
                (xy, surface, (0.5 * half).clamp(0.005, 0.02))
            }
            Destination::Clear { site, object } => {
                // Out from under the open drawer, onto the table (`make_room`).
                let open = super::make_room::open_footprint(world, site)?;
                let others = self.obstacles(obs, object);
                let base = spec.robot.base_position;
                let xy = super::make_room::spot(
                    (held.lo, held.hi),
                    open,
                    &others,
                    [base[0], base[1]],
                    self.far_reach,
                );
                (xy, table, 0.01)
            }
            Destination::Fixture(name) => {
                let f = world.fixtures().iter().find(|f| &f.name == name)?;
                let (lo, hi) = bounds(
                    f.colliders
                        .iter()
                        .filter_map(|c| world.colliders().get(*c))
                        .flat_map(|c| {
                            let a = c.compute_aabb();
                            [
                                [a.mins.x, a.mins.y, a.mins.z],
                                [a.maxs.x, a.maxs.y, a.maxs.z],
                            ]
                        }),
                );
                ([0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])], hi[2], 0.02)
            }
        };
        // Balls roll off when dropped: lowered until they touch. Anything else set down on a
        // surface is lowered onto it (aiming a little below: contact stops the arm); things
        // dropped into a container are released 1 cm above its opening.
        // Into a drawer: set down level on its floor too (a bowl hanging from its rim, dropped,
        // landed on the drawer's front wall, LIBERO-10 3).
        let drawer = matches!(destination, Destination::Site(n) if super::make_room::is_drawer_site(spec, n));
        let set_down = (!inside || drawer) && !held.ball;
        let drop = surface + if held.ball { 0.0 } else { 0.01 };
        let release_bottom = if set_down { surface - 0.005 } else { drop };
        // Picked from inside a drawer or compartment: carried 2 cm above its walls.
        let walls = super::clearance::rim_top(world, held.lo, held.hi).map_or(0.0, |t| t + 0.02);
        let carry_bottom = (drop + 0.06).max(table + 0.10) + 0.2 * height.min(0.1);
        // Far from the base the arm is near its elbow-straight singularity, and a higher site
        // needs a longer reach: carried only 4 cm above the destination (still above walls).
        let base = spec.robot.base_position;
        let site = obs.grasp_site_position;
        let stretched = (site[0] - base[0]).hypot(site[1] - base[1]) > self.far_reach;
        let carry_bottom = if stretched {
            carry_bottom.min(drop + 0.04)
        } else {
            carry_bottom
        }
        .max(walls);
        Some(PlaceTarget {
            xy,
            release_bottom,
            carry_bottom,
            tolerance,
            set_down,
            surface,
            stretched,
            base: [base[0], base[1]],
            far_reach: self.far_reach,
        })
    }
}

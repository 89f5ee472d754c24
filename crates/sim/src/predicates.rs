//! LIBERO's goal predicates on the world (`envs/predicates/base_predicates.py`; geometry in
//! `shared/reference/libero.md` section 4). Positions are body origins; our object origins
//! are their bottom centres (LIBERO's are the XML body origins, also near the bottom).

use crate::scene::{FixtureKind, PredicateSpec, RegionSpec, SiteSpec, ThresholdSpec};
use crate::world::World;
use rapier3d::prelude::*;

/// `On(A, B)` xy tolerance (m), LIBERO's `check_ontop`.
pub const ON_XY_TOLERANCE: f32 = 0.03;
/// Table-region sites: centre height above the table top (m) and half height, LIBERO
/// `TargetZone`.
const REGION_SITE_Z: f32 = 0.02;
const REGION_SITE_HALF_Z: f32 = 0.0035;

impl World {
    fn object_index(&self, name: &str) -> Option<usize> {
        self.objects.iter().position(|o| o.name == name)
    }

    /// World position of an object's body origin.
    pub fn object_position(&self, name: &str) -> Option<Vector> {
        let i = self.object_index(name)?;
        Some(self.phys.bodies[self.objects[i].body].translation())
    }

    /// Whether any collider of body `a` touches any collider of body `b` (an active contact).
    pub fn bodies_in_contact(&self, a: RigidBodyHandle, b: RigidBodyHandle) -> bool {
        let Some(body_a) = self.phys.bodies.get(a) else {
            return false;
        };
        body_a.colliders().iter().any(|&ca| {
            self.phys.narrow_phase.contact_pairs_with(ca).any(|pair| {
                let other = if pair.collider1 == ca {
                    pair.collider2
                } else {
                    pair.collider1
                };
                pair.has_any_active_contact()
                    && self.phys.colliders.get(other).and_then(|c| c.parent()) == Some(b)
            })
        })
    }

    /// Slide opening (m, positive = out) or hinge angle (rad) of a fixture's articulation.
    pub fn articulation_position(&self, fixture: &str) -> Option<f32> {
        let f = self.fixtures.iter().find(|f| f.name == fixture)?;
        let a = f.articulation.as_ref()?;
        let housing = self.phys.bodies[f.housing].position();
        let part = self.phys.bodies[a.body].position();
        let rel = housing.inv_mul(part);
        if a.revolute {
            let q = rel.rotation;
            Some(2.0 * q.z.atan2(q.w))
        } else {
            let spec = self
                .scene
                .spec
                .fixtures
                .iter()
                .find(|s| s.name == fixture)?;
            let FixtureKind::Drawer { drawer_offset, .. } = &spec.kind else {
                return None;
            };
            Some((rel.translation - Vector::from(*drawer_offset)).dot(a.axis))
        }
    }

    /// LIBERO's `TargetZone` site of a table region: centre and half extents.
    fn region_site(&self, r: &RegionSpec) -> (Vector, Vector) {
        let top = self.scene.spec.table.top_height;
        let c = Vector::new(
            0.5 * (r.rect[0] + r.rect[2]),
            0.5 * (r.rect[1] + r.rect[3]),
            r.site_z.unwrap_or(top + REGION_SITE_Z),
        );
        let h = Vector::new(
            0.5 * (r.rect[2] - r.rect[0]),
            0.5 * (r.rect[3] - r.rect[1]),
            REGION_SITE_HALF_Z,
        );
        (c, h)
    }

    fn on_region(&self, a: Vector, r: &RegionSpec) -> bool {
        let (c, h) = self.region_site(r);
        if r.site_z.is_some() {
            return under(c, Rotation::IDENTITY, h, a);
        }
        let d = a - c;
        // LIBERO `under`: h_z - 0.005 < d_z < h_z + 0.10 and |d_x| < h_x, |d_y| < h_y. The z
        // window is relative to the site centre, which sits 2 cm above the table.
        d.x.abs() < h.x && d.y.abs() < h.y && d.z > -(REGION_SITE_Z + 0.005) && d.z < h.z + 0.10
    }

    /// Evaluates one predicate; unknown names evaluate to false (scenes are validated first).
    pub fn predicate_holds(&self, p: &PredicateSpec) -> bool {
        let arg = |i: usize| p.args.get(i).map(String::as_str).unwrap_or("");
        if let Some(v) = self.site_or_articulated_predicate(p.predicate.as_str(), arg(0), arg(1)) {
            return v;
        }
        match p.predicate.as_str() {
            "on" => {
                let Some(ia) = self.object_index(arg(0)) else {
                    return false;
                };
                let a_body = self.objects[ia].body;
                let a = self.phys.bodies[a_body].translation();
                if let Some(ib) = self.object_index(arg(1)) {
                    let b_body = self.objects[ib].body;
                    let b = self.phys.bodies[b_body].translation();
                    b.z <= a.z
                        && (a.x - b.x).hypot(a.y - b.y) < ON_XY_TOLERANCE
                        && self.bodies_in_contact(a_body, b_body)
                } else if let Some(r) = self.scene.spec.regions.iter().find(|r| r.name == arg(1)) {
                    // LIBERO: table regions have no parent object, so no contact test.
                    self.on_region(a, r)
                } else if let Some(f) = self.fixtures.iter().find(|f| f.name == arg(1)) {
                    let h = self.phys.bodies[f.housing].translation();
                    h.z <= a.z && self.bodies_in_contact(a_body, f.housing)
                } else {
                    false
                }
            }
            "in" => {
                let Some(a) = self.object_position(arg(0)) else {
                    return false;
                };
                if let Some(r) = self.scene.spec.regions.iter().find(|r| r.name == arg(1)) {
                    // LIBERO `in_box`: p_S - h - (0,0,0.01) < p_A < p_S + h in x and y; in z
                    // the window starts 5 mm below the table top (our origins are bottoms).
                    let top = self.scene.spec.table.top_height;
                    let (c, h) = self.region_site(r);
                    let lo = Vector::new(c.x - h.x, c.y - h.y, top - 0.005);
                    let hi = c + h;
                    a.x > lo.x && a.y > lo.y && a.z > lo.z && a.x < hi.x && a.y < hi.y && a.z < hi.z
                } else if let Some(ib) = self.object_index(arg(1)) {
                    // In another object: its body's footprint and height, plus contact.
                    let b = self.phys.bodies[self.objects[ib].body].translation();
                    let r =
                        crate::scene::validate_inscribed_radius(&self.scene.spec.objects[ib].shape);
                    let ia = self.object_index(arg(0)).expect("checked");
                    (a.x - b.x).hypot(a.y - b.y) < r
                        && a.z >= b.z - 0.01
                        && self.bodies_in_contact(self.objects[ia].body, self.objects[ib].body)
                } else {
                    false
                }
            }
            "open" | "close" | "turn_on" | "turn_off" => {
                let Some(spec) = self.scene.spec.fixtures.iter().find(|f| f.name == arg(0)) else {
                    return false;
                };
                let Some(x) = self.articulation_position(arg(0)) else {
                    return false;
                };
                match (&spec.kind, p.predicate.as_str()) {
                    (FixtureKind::Drawer { open_threshold, .. }, "open") => x > *open_threshold,
                    (
                        FixtureKind::Drawer {
                            close_threshold, ..
                        },
                        "close",
                    ) => x < *close_threshold,
                    (FixtureKind::Knob { on_threshold, .. }, "turn_on") => x >= *on_threshold,
                    (FixtureKind::Knob { off_threshold, .. }, "turn_off") => x < *off_threshold,
                    _ => false,
                }
            }
            _ => false,
        }
    }

    /// World pose of a site (its owner's, or its part's, frame times the site's pose).
    pub fn site_pose(&self, s: &SiteSpec) -> Option<Pose> {
        let local = Pose::from_parts(
            Vector::from(s.position),
            crate::world::rotation_wxyz(s.quat),
        );
        let frame = if let Some(o) = self.objects.iter().find(|o| o.name == s.owner) {
            *self.phys.bodies[o.body].position()
        } else {
            let f = self.fixtures.iter().find(|f| f.name == s.owner)?;
            match &s.part {
                Some(j) => {
                    *self.phys.bodies[f.parts.iter().find(|p| &p.joint == j)?.body].position()
                }
                None => *self.phys.bodies[f.housing].position(),
            }
        };
        Some(frame * local)
    }

    /// Joint positions of a fixture's imported parts (all, or those named).
    pub fn part_positions(&self, fixture: &str, only: Option<&str>) -> Vec<f32> {
        self.fixtures
            .iter()
            .filter(|f| f.name == fixture)
            .flat_map(|f| f.parts.iter())
            .filter(|p| only.is_none_or(|j| j == p.joint))
            .filter_map(|p| p.position(&self.phys.multibody_joints))
            .collect()
    }

    /// Whether any collider of object `a` touches any body of owner `owner` (object, or a
    /// fixture's housing and parts): robosuite's `check_contact` on contact geoms.
    fn touches_owner(&self, a: RigidBodyHandle, owner: &str) -> bool {
        if let Some(o) = self.objects.iter().find(|o| o.name == owner) {
            return self.bodies_in_contact(a, o.body);
        }
        let Some(f) = self.fixtures.iter().find(|f| f.name == owner) else {
            return false;
        };
        std::iter::once(f.housing)
            .chain(f.parts.iter().map(|p| p.body))
            .chain(f.articulation.as_ref().map(|x| x.body))
            .any(|b| self.bodies_in_contact(a, b))
    }

    /// Predicates on sites (`On`, `In`, `Open`, `Close`) and on `articulated` fixtures, with
    /// LIBERO's semantics (`object_states/base_object_states.py`); `None` when the arguments
    /// name neither.
    fn site_or_articulated_predicate(&self, pred: &str, a0: &str, a1: &str) -> Option<bool> {
        let spec = &self.scene.spec;
        let thresholds = |owner: &str| {
            spec.fixtures
                .iter()
                .find(|f| f.name == owner)
                .and_then(|f| match &f.kind {
                    FixtureKind::Articulated {
                        open,
                        close,
                        turn_on,
                        turn_off,
                    } => Some((*open, *close, *turn_on, *turn_off)),
                    _ => None,
                })
        };
        // any(): Open / TurnOn; all(): Close / TurnOff (LIBERO's loops over the joints).
        let unary = |qs: &[f32],
                     t: (
            Option<ThresholdSpec>,
            Option<ThresholdSpec>,
            Option<ThresholdSpec>,
            Option<ThresholdSpec>,
        )| match pred {
            "open" => t.0.is_some_and(|t| qs.iter().any(|&q| t.holds(q))),
            "close" => t.1.is_some_and(|t| qs.iter().all(|&q| t.holds(q))),
            "turn_on" => t.2.is_some_and(|t| qs.iter().any(|&q| t.holds(q))),
            "turn_off" => t.3.is_some_and(|t| qs.iter().all(|&q| t.holds(q))),
            _ => false,
        };
        match pred {
            "open" | "close" | "turn_on" | "turn_off" => {
                if let Some(s) = spec.sites.iter().find(|s| s.name == a0) {
                    let t = thresholds(&s.owner)?;
                    let qs = match &s.part {
                        Some(j) => self.part_positions(&s.owner, Some(j)),
                        None => Vec::new(),
                    };
                    return Some(unary(&qs, t));
                }
                let t = thresholds(a0)?;
                Some(unary(&self.part_positions(a0, None), t))
            }
            "on" | "in" => {
                let s = spec.sites.iter().find(|s| s.name == a1)?;
                let i = self.object_index(a0)?;
                let body = self.objects[i].body;
                let p_a = self.phys.bodies[body].translation();
                let site = self.site_pose(s)?;
                let h = Vector::from(s.half_size);
                Some(if pred == "on" {
                    under(site.translation, site.rotation, h, p_a)
                        && self.touches_owner(body, &s.owner)
                } else {
                    in_box(site.translation, site.rotation, h, p_a)
                })
            }
            _ => None,
        }
    }

    /// The conjunction of the scene's goal predicates.
    pub fn success(&self) -> bool {
        self.scene.spec.goal.iter().all(|p| self.predicate_holds(p))
    }
}

/// LIBERO `SiteObject.under`: with `d = R_S (p_A - p_S)` (as LIBERO writes it, the site's
/// rotation matrix applied to the offset), `h_z - 0.005 < d_z < h_z + 0.10` and `|d_x| < h_x`,
/// `|d_y| < h_y`.
pub(crate) fn under(c: Vector, r: Rotation, h: Vector, a: Vector) -> bool {
    let d = r * (a - c);
    d.x.abs() < h.x && d.y.abs() < h.y && d.z > h.z - 0.005 && d.z < h.z + 0.10
}

/// LIBERO `SiteObject.in_box`: `h' = |R_S h|`, `p_S - h' - (0, 0, 0.01) < p_A < p_S + h'`.
pub(crate) fn in_box(c: Vector, r: Rotation, h: Vector, a: Vector) -> bool {
    let hh = (r * h).abs();
    let lo = c - hh - Vector::new(0.0, 0.0, 0.01);
    let hi = c + hh;
    a.x > lo.x && a.y > lo.y && a.z > lo.z && a.x < hi.x && a.y < hi.y && a.z < hi.z
}

//! Semantic checks of a parsed scene: names resolve, numbers are finite and sensible, regions
//! lie on the table and can hold their objects.

use super::format::*;
use super::format_imported::*;
use std::collections::BTreeSet;

use super::checks::{
    Issue, finite, inscribed_radius, issue, max_rect_distance, positive, shape_numbers,
};
use super::validate_goal::validate_goal_and_cameras;

pub(crate) fn validate(s: &SceneFile) -> Result<(), Issue> {
    if s.max_episode_steps == 0 {
        return Err(issue(
            "max_episode_steps",
            "must be at least 1",
            "",
            Some("max_episode_steps"),
        ));
    }
    let r = &s.robot;
    finite("robot.base_position", &r.base_position, "[robot]")?;
    finite("robot.base_yaw", &[r.base_yaw], "[robot]")?;
    finite("robot.initial_joints", &r.initial_joints, "[robot]")?;
    finite("robot.initial_gripper", &[r.initial_gripper], "[robot]")?;
    if !(-1.0..=1.0).contains(&r.initial_gripper) {
        return Err(issue(
            "robot.initial_gripper",
            "must lie in [-1, 1]",
            "[robot]",
            Some("initial_gripper"),
        ));
    }
    s.physics.validate()?;
    let t = &s.table;
    positive("table.size", &t.size, "[table]")?;
    finite("table.top_height", &[t.top_height], "[table]")?;
    positive("table.friction", &[t.friction], "[table]")?;
    finite("table.color", &t.color, "[table]")?;

    let mut names = BTreeSet::new();
    for (i, o) in s.objects.iter().enumerate() {
        let sec = "[[objects]]";
        if !names.insert(o.name.as_str()) {
            return Err(issue(
                format!("objects[{i}].name"),
                format!("duplicate name {:?}", o.name),
                sec,
                Some(&o.name),
            ));
        }
        positive(
            &format!("objects[{i}].shape"),
            &shape_numbers(&o.shape),
            sec,
        )?;
        positive(&format!("objects[{i}].mass"), &[o.mass], sec)?;
        positive(&format!("objects[{i}].friction"), &[o.friction], sec)?;
        positive(
            &format!("objects[{i}].angular_damping"),
            &[o.angular_damping],
            sec,
        )?;
        finite(&format!("objects[{i}].color"), &o.color, sec)?;
        if matches!(o.shape, ShapeSpec::Compound {}) == o.geoms.is_empty() {
            return Err(issue(
                format!("objects[{i}].geoms"),
                "a `compound` shape needs geoms, other shapes take none",
                sec,
                Some(&o.name),
            ));
        }
        for (j, g) in o.geoms.iter().enumerate() {
            check_geom(&format!("objects[{i}].geoms[{j}]"), g, sec)?;
        }
        finite(
            &format!("objects[{i}].spawn_position"),
            &o.spawn_position.unwrap_or_default(),
            sec,
        )?;
        finite(
            &format!("objects[{i}].spawn_quat"),
            &o.spawn_quat.unwrap_or([1.0, 0.0, 0.0, 0.0]),
            sec,
        )?;
        if let ShapeSpec::Bowl {
            radius,
            height,
            wall,
            segments,
        } = &o.shape
            && (wall >= radius || wall >= height || *segments < 6)
        {
            return Err(issue(
                format!("objects[{i}].shape"),
                "bowl needs wall < radius, wall < height and at least 6 segments",
                sec,
                Some(&o.name),
            ));
        }
    }
    let mut fixtures = BTreeSet::new();
    for (i, f) in s.fixtures.iter().enumerate() {
        let sec = "[[fixtures]]";
        if !fixtures.insert(f.name.as_str()) || names.contains(f.name.as_str()) {
            return Err(issue(
                format!("fixtures[{i}].name"),
                format!("duplicate name {:?}", f.name),
                sec,
                Some(&f.name),
            ));
        }
        finite(&format!("fixtures[{i}].position"), &f.position, sec)?;
        finite(&format!("fixtures[{i}].yaw"), &[f.yaw], sec)?;
        for (j, b) in f.boxes.iter().enumerate() {
            finite(&format!("fixtures[{i}].boxes[{j}].center"), &b.center, sec)?;
            positive(&format!("fixtures[{i}].boxes[{j}].size"), &b.size, sec)?;
        }
        for (j, g) in f.geoms.iter().enumerate() {
            check_geom(&format!("fixtures[{i}].geoms[{j}]"), g, sec)?;
        }
        let mut joints = BTreeSet::new();
        for (j, p) in f.parts.iter().enumerate() {
            let field = format!("fixtures[{i}].parts[{j}]");
            if !joints.insert(p.joint.as_str()) {
                return Err(issue(
                    format!("{field}.joint"),
                    format!("duplicate joint {:?}", p.joint),
                    sec,
                    Some(&p.joint),
                ));
            }
            finite(&format!("{field}.frame_position"), &p.frame_position, sec)?;
            finite(&format!("{field}.frame_quat"), &p.frame_quat, sec)?;
            finite(&format!("{field}.axis"), &p.axis, sec)?;
            finite(&format!("{field}.anchor"), &p.anchor, sec)?;
            finite(
                &format!("{field}.range"),
                &[p.range[0], p.range[1], p.damping, p.initial],
                sec,
            )?;
            positive(&format!("{field}.mass"), &[p.mass], sec)?;
            if p.range[0] >= p.range[1]
                || p.initial < p.range[0]
                || p.initial > p.range[1]
                || p.damping < 0.0
            {
                return Err(issue(
                    format!("{field}.range"),
                    "need range[0] < range[1], initial within range, damping >= 0",
                    sec,
                    Some(&p.joint),
                ));
            }
            for (k, g) in p.geoms.iter().enumerate() {
                check_geom(&format!("{field}.geoms[{k}]"), g, sec)?;
            }
        }
        if !f.parts.is_empty() && !matches!(f.kind, FixtureKind::Articulated { .. }) {
            return Err(issue(
                format!("fixtures[{i}].parts"),
                "parts need kind = { type = \"articulated\" }",
                sec,
                Some(&f.name),
            ));
        }
        match &f.kind {
            FixtureKind::Static | FixtureKind::Articulated { .. } => {}
            FixtureKind::Drawer {
                drawer_size,
                drawer_offset,
                travel,
                open_threshold,
                close_threshold,
                mass,
                damping,
            } => {
                positive(&format!("fixtures[{i}].kind.drawer_size"), drawer_size, sec)?;
                finite(
                    &format!("fixtures[{i}].kind.drawer_offset"),
                    drawer_offset,
                    sec,
                )?;
                positive(
                    &format!("fixtures[{i}].kind.travel"),
                    &[*travel, *mass],
                    sec,
                )?;
                finite(
                    &format!("fixtures[{i}].kind.thresholds"),
                    &[*open_threshold, *close_threshold, *damping],
                    sec,
                )?;
                if open_threshold > travel || close_threshold > open_threshold {
                    return Err(issue(
                        format!("fixtures[{i}].kind.open_threshold"),
                        "need close_threshold <= open_threshold <= travel",
                        sec,
                        Some("open_threshold"),
                    ));
                }
            }
            FixtureKind::Knob {
                radius,
                height,
                offset,
                range,
                on_threshold,
                off_threshold,
            } => {
                positive(
                    &format!("fixtures[{i}].kind.radius"),
                    &[*radius, *height],
                    sec,
                )?;
                finite(&format!("fixtures[{i}].kind.offset"), offset, sec)?;
                finite(
                    &format!("fixtures[{i}].kind.range"),
                    &[range[0], range[1], *on_threshold, *off_threshold],
                    sec,
                )?;
                if range[0] >= range[1] {
                    return Err(issue(
                        format!("fixtures[{i}].kind.range"),
                        "lower must be below upper",
                        sec,
                        Some("range"),
                    ));
                }
            }
        }
    }
    let half = [0.5 * t.size[0], 0.5 * t.size[1]];
    let mut regions = BTreeSet::new();
    for (i, g) in s.regions.iter().enumerate() {
        let sec = "[[regions]]";
        if !regions.insert(g.name.as_str()) {
            return Err(issue(
                format!("regions[{i}].name"),
                format!("duplicate name {:?}", g.name),
                sec,
                Some(&g.name),
            ));
        }
        finite(&format!("regions[{i}].rect"), &g.rect, sec)?;
        finite(&format!("regions[{i}].yaw"), &g.yaw, sec)?;
        let [x0, y0, x1, y1] = g.rect;
        if x0 > x1 || y0 > y1 {
            return Err(issue(
                format!("regions[{i}].rect"),
                "need x_min <= x_max and y_min <= y_max",
                sec,
                Some(&g.name),
            ));
        }
        if x0 < -half[0] || x1 > half[0] || y0 < -half[1] || y1 > half[1] {
            return Err(issue(
                format!("regions[{i}].rect"),
                "region extends beyond the table top",
                sec,
                Some(&g.name),
            ));
        }
        if g.yaw[0] > g.yaw[1] {
            return Err(issue(
                format!("regions[{i}].yaw"),
                "need yaw[0] <= yaw[1]",
                sec,
                Some(&g.name),
            ));
        }
    }

    let mut placed = BTreeSet::new();
    for (i, e) in s.init.iter().enumerate() {
        let sec = "[[init]]";
        let field = format!("init[{i}]");
        if !names.contains(e.object.as_str()) {
            return Err(issue(
                format!("{field}.object"),
                format!("unknown object {:?}", e.object),
                sec,
                Some(&e.object),
            ));
        }
        if !placed.insert(e.object.as_str()) {
            return Err(issue(
                format!("{field}.object"),
                format!("object {:?} is placed twice", e.object),
                sec,
                Some(&e.object),
            ));
        }
        let has_spawn = s
            .objects
            .iter()
            .any(|o| o.name == e.object && o.spawn_position.is_some());
        match (&e.region, &e.on) {
            (None, None) if has_spawn => {}
            (Some(r), None) if !regions.contains(r.as_str()) => {
                return Err(issue(
                    format!("{field}.region"),
                    format!("unknown region {r:?}"),
                    sec,
                    Some(r),
                ));
            }
            (None, Some(o)) if !names.contains(o.as_str()) || o == &e.object => {
                return Err(issue(
                    format!("{field}.on"),
                    format!("unknown or self object {o:?}"),
                    sec,
                    Some(o),
                ));
            }
            (Some(_), None) | (None, Some(_)) => {}
            _ => {
                return Err(issue(
                    field,
                    "give exactly one of `region` or `on`",
                    sec,
                    Some(&e.object),
                ));
            }
        }
    }
    if let Some(o) = s.objects.iter().find(|o| !placed.contains(o.name.as_str())) {
        return Err(issue(
            "init",
            format!("object {:?} has no init entry", o.name),
            "[[objects]]",
            Some(&o.name),
        ));
    }
    // Stacking must not form a cycle (a on b, b on a).
    for e in &s.init {
        let mut cur = e;
        for _ in 0..=s.init.len() {
            match &cur.on {
                Some(o) => {
                    cur = s
                        .init
                        .iter()
                        .find(|x| &x.object == o)
                        .expect("checked above")
                }
                None => break,
            }
            if cur.object == e.object {
                return Err(issue(
                    "init",
                    format!("stacking cycle through {:?}", e.object),
                    "[[init]]",
                    Some(&e.object),
                ));
            }
        }
    }
    // Two objects whose regions are so close that no sample can keep them apart.
    let in_region: Vec<(&InitSpec, &ObjectSpec, &RegionSpec)> = s
        .init
        .iter()
        .filter_map(|e| {
            let obj = s.objects.iter().find(|o| o.name == e.object)?;
            let reg = s
                .regions
                .iter()
                .find(|r| Some(&r.name) == e.region.as_ref())?;
            Some((e, obj, reg))
        })
        .collect();
    for (a, (_, oa, ra)) in in_region.iter().enumerate() {
        for (_, ob, rb) in &in_region[a + 1..] {
            let need = inscribed_radius(&oa.shape) + inscribed_radius(&ob.shape);
            if max_rect_distance(&ra.rect, &rb.rect) < need {
                return Err(issue(
                    "init",
                    format!(
                        "objects {:?} (region {:?}) and {:?} (region {:?}) always overlap: their regions are at most {:.3} m apart, their footprints need {:.3} m",
                        oa.name,
                        ra.name,
                        ob.name,
                        rb.name,
                        max_rect_distance(&ra.rect, &rb.rect),
                        need
                    ),
                    "[[init]]",
                    Some(&ob.name),
                ));
            }
        }
    }

    let mut site_names = regions.clone();
    for (i, x) in s.sites.iter().enumerate() {
        let sec = "[[sites]]";
        if !site_names.insert(x.name.as_str()) {
            return Err(issue(
                format!("sites[{i}].name"),
                format!("duplicate region or site {:?}", x.name),
                sec,
                Some(&x.name),
            ));
        }
        let owner_fixture = s.fixtures.iter().find(|f| f.name == x.owner);
        if !names.contains(x.owner.as_str()) && owner_fixture.is_none() {
            return Err(issue(
                format!("sites[{i}].owner"),
                format!("unknown object or fixture {:?}", x.owner),
                sec,
                Some(&x.owner),
            ));
        }
        if let Some(j) = &x.part
            && !owner_fixture.is_some_and(|f| f.parts.iter().any(|p| &p.joint == j))
        {
            return Err(issue(
                format!("sites[{i}].part"),
                format!("{:?} has no part {j:?}", x.owner),
                sec,
                Some(j),
            ));
        }
        finite(&format!("sites[{i}].position"), &x.position, sec)?;
        finite(&format!("sites[{i}].quat"), &x.quat, sec)?;
        positive(&format!("sites[{i}].half_size"), &x.half_size, sec)?;
    }
    validate_goal_and_cameras(s, &names, &site_names, &fixtures)
}

fn check_geom(field: &str, g: &GeomSpec, sec: &str) -> Result<(), Issue> {
    finite(&format!("{field}.pos"), &g.pos, sec)?;
    finite(&format!("{field}.quat"), &g.quat, sec)?;
    let need = match g.kind {
        GeomKind::Box => 3,
        GeomKind::Sphere => 1,
        GeomKind::Cylinder | GeomKind::Capsule => 2,
        GeomKind::Hull => 0,
    };
    if g.size.len() != need {
        return Err(issue(
            format!("{field}.size"),
            format!("{:?} takes {need} half sizes, got {}", g.kind, g.size.len()),
            sec,
            Some("size"),
        ));
    }
    positive(&format!("{field}.size"), &g.size, sec)?;
    if g.kind == GeomKind::Hull && g.points.len() < 4 {
        return Err(issue(
            format!("{field}.points"),
            "a hull needs at least 4 points",
            sec,
            Some("points"),
        ));
    }
    finite(
        &format!("{field}.points"),
        &g.points.iter().flatten().copied().collect::<Vec<_>>(),
        sec,
    )
}

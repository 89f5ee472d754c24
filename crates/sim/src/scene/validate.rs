//! Semantic checks of a parsed scene: names resolve, numbers are finite and sensible, regions
//! lie on the table and can hold their objects.

use super::format::*;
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
        finite(&format!("objects[{i}].color"), &o.color, sec)?;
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
        match &f.kind {
            FixtureKind::Static => {}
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
        match (&e.region, &e.on) {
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

    validate_goal_and_cameras(s, &names, &regions, &fixtures)
}

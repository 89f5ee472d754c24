//! Semantic checks of a parsed scene: names resolve, numbers are finite and sensible, regions
//! lie on the table and can hold their objects.

use super::format::*;
use std::collections::BTreeSet;

/// A problem found in a scene: which field, why, and a text to locate its line.
pub(crate) struct Issue {
    pub field: String,
    pub reason: String,
    pub section: String,
    pub needle: Option<String>,
}

fn issue(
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

fn finite(field: &str, v: &[f32], section: &str) -> Result<(), Issue> {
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

fn positive(field: &str, v: &[f32], section: &str) -> Result<(), Issue> {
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
    }
}

fn shape_numbers(shape: &ShapeSpec) -> Vec<f32> {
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
    }
}

fn max_rect_distance(a: &[f32; 4], b: &[f32; 4]) -> f32 {
    let dx = (a[2] - b[0]).abs().max((b[2] - a[0]).abs());
    let dy = (a[3] - b[1]).abs().max((b[3] - a[1]).abs());
    (dx * dx + dy * dy).sqrt()
}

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

    for (i, p) in s.goal.iter().enumerate() {
        let sec = "[[goal]]";
        let field = format!("goal[{i}]");
        let want = match p.predicate.as_str() {
            "on" | "in" => 2,
            "open" | "close" | "turn_on" | "turn_off" => 1,
            other => {
                return Err(issue(
                    format!("{field}.predicate"),
                    format!(
                        "unknown predicate {other:?} (expected on, in, open, close, turn_on, turn_off)"
                    ),
                    sec,
                    Some(other),
                ));
            }
        };
        if p.args.len() != want {
            return Err(issue(
                format!("{field}.args"),
                format!(
                    "{} takes {want} argument(s), got {}",
                    p.predicate,
                    p.args.len()
                ),
                sec,
                Some(&p.predicate),
            ));
        }
        match p.predicate.as_str() {
            "on" | "in" => {
                if !names.contains(p.args[0].as_str()) {
                    return Err(issue(
                        format!("{field}.args[0]"),
                        format!("unknown object {:?}", p.args[0]),
                        sec,
                        Some(&p.args[0]),
                    ));
                }
                let target = p.args[1].as_str();
                let ok = names.contains(target)
                    || regions.contains(target)
                    || (p.predicate == "on" && fixtures.contains(target));
                if !ok || target == p.args[0] {
                    return Err(issue(
                        format!("{field}.args[1]"),
                        format!("unknown object or region {target:?}"),
                        sec,
                        Some(target),
                    ));
                }
            }
            _ => {
                let f = s.fixtures.iter().find(|f| f.name == p.args[0]);
                let kind_ok = matches!(
                    (p.predicate.as_str(), f.map(|f| &f.kind)),
                    ("open" | "close", Some(FixtureKind::Drawer { .. }))
                        | ("turn_on" | "turn_off", Some(FixtureKind::Knob { .. }))
                );
                if !kind_ok {
                    return Err(issue(
                        format!("{field}.args[0]"),
                        format!(
                            "{:?} is not a fixture with a {} articulation",
                            p.args[0],
                            if p.predicate.starts_with("turn") {
                                "knob"
                            } else {
                                "drawer"
                            }
                        ),
                        sec,
                        Some(&p.args[0]),
                    ));
                }
            }
        }
    }
    if s.goal.is_empty() {
        return Err(issue(
            "goal",
            "at least one goal predicate is required",
            "",
            None,
        ));
    }
    let mut cams = BTreeSet::new();
    for (i, c) in s.cameras.iter().enumerate() {
        let sec = "[[cameras]]";
        if !cams.insert(c.name.as_str()) {
            return Err(issue(
                format!("cameras[{i}].name"),
                format!("duplicate camera {:?}", c.name),
                sec,
                Some(&c.name),
            ));
        }
        let fixed = c.position.is_some() && c.look_at.is_some();
        if fixed == c.frame.is_some() {
            return Err(issue(
                format!("cameras[{i}]"),
                "give either position + look_at or frame",
                sec,
                Some(&c.name),
            ));
        }
        finite(
            &format!("cameras[{i}].position"),
            &c.position.unwrap_or_default(),
            sec,
        )?;
        finite(
            &format!("cameras[{i}].look_at"),
            &c.look_at.unwrap_or_default(),
            sec,
        )?;
        finite(
            &format!("cameras[{i}].offset_position"),
            &c.offset_position,
            sec,
        )?;
        finite(&format!("cameras[{i}].offset_rpy"), &c.offset_rpy, sec)?;
        if !(c.fovy_deg > 1.0 && c.fovy_deg < 170.0) {
            return Err(issue(
                format!("cameras[{i}].fovy_deg"),
                "must lie in (1, 170) degrees",
                sec,
                Some("fovy_deg"),
            ));
        }
        if c.width == 0 || c.height == 0 || c.width > 4096 || c.height > 4096 {
            return Err(issue(
                format!("cameras[{i}].width"),
                "resolution must be 1..=4096",
                sec,
                Some(&c.name),
            ));
        }
    }
    Ok(())
}

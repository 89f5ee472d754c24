//! Validation of the goal predicates and the cameras of a scene.

use super::checks::{Issue, finite, issue};
use super::format::*;
use std::collections::BTreeSet;

/// Checks goal predicates against the known object, region and fixture names.
pub(crate) fn validate_goal_and_cameras(
    s: &SceneFile,
    names: &BTreeSet<&str>,
    regions: &BTreeSet<&str>,
    fixtures: &BTreeSet<&str>,
) -> Result<(), Issue> {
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
                // A site of an articulated fixture names that fixture's part.
                let owner = s
                    .sites
                    .iter()
                    .find(|x| x.name == p.args[0])
                    .map_or(p.args[0].as_str(), |x| x.owner.as_str());
                let f = s.fixtures.iter().find(|f| f.name == owner);
                let kind_ok = matches!(
                    (p.predicate.as_str(), f.map(|f| &f.kind)),
                    ("open" | "close", Some(FixtureKind::Drawer { .. }))
                        | ("turn_on" | "turn_off", Some(FixtureKind::Knob { .. }))
                        | (_, Some(FixtureKind::Articulated { .. }))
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

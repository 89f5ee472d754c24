//! A light scan of the raw XML before urdf-rs sees it.
//!
//! urdf-rs reports an unknown joint type or an unparsable number as a serde message that names
//! neither the joint nor the field. This scan walks the tags of `<link>` and `<joint>` elements
//! (only those directly under `<robot>`) and turns such problems into [`UrdfError`] variants that
//! name the element and the field. Anything it does not understand is left to urdf-rs.

use crate::error::UrdfError;

/// Joint types of the URDF specification (supported or not by the loader).
const URDF_JOINT_TYPES: [&str; 7] = [
    "revolute",
    "continuous",
    "prismatic",
    "fixed",
    "floating",
    "planar",
    "spherical",
];

/// `(element, attribute, expected count)`; `0` means "one or more" is not used, counts are exact.
const NUMERIC_ATTRIBUTES: &[(&str, &str, usize)] = &[
    ("origin", "xyz", 3),
    ("origin", "rpy", 3),
    ("origin", "quat_xyzw", 4),
    ("axis", "xyz", 3),
    ("mass", "value", 1),
    ("inertia", "ixx", 1),
    ("inertia", "ixy", 1),
    ("inertia", "ixz", 1),
    ("inertia", "iyy", 1),
    ("inertia", "iyz", 1),
    ("inertia", "izz", 1),
    ("box", "size", 3),
    ("cylinder", "radius", 1),
    ("cylinder", "length", 1),
    ("capsule", "radius", 1),
    ("capsule", "length", 1),
    ("sphere", "radius", 1),
    ("mesh", "scale", 3),
    ("limit", "lower", 1),
    ("limit", "upper", 1),
    ("limit", "effort", 1),
    ("limit", "velocity", 1),
    ("limit", "acceleration", 1),
    ("limit", "deceleration", 1),
    ("limit", "jerk", 1),
    ("dynamics", "damping", 1),
    ("dynamics", "friction", 1),
    ("mimic", "multiplier", 1),
    ("mimic", "offset", 1),
];

/// One start tag: its name, attributes, and whether it closes itself (`<a/>`).
struct Tag<'a> {
    name: &'a str,
    attributes: Vec<(&'a str, &'a str)>,
    self_closing: bool,
    closing: bool,
}

/// Checks joint types and number syntax; returns the first problem found.
pub(crate) fn prescan(xml: &str) -> Result<(), UrdfError> {
    let mut stack: Vec<&str> = Vec::new();
    // (owner description, depth at which the owner element sits)
    let mut owner: Option<(String, usize)> = None;
    let mut rest = xml;
    while let Some(start) = rest.find('<') {
        rest = &rest[start..];
        if let Some(after) = rest.strip_prefix("<!--") {
            rest = after.find("-->").map_or("", |end| &after[end + 3..]);
            continue;
        }
        if let Some(after) = rest.strip_prefix("<![CDATA[") {
            rest = after.find("]]>").map_or("", |end| &after[end + 3..]);
            continue;
        }
        if rest.starts_with("<?") || rest.starts_with("<!") {
            rest = rest.find('>').map_or("", |end| &rest[end + 1..]);
            continue;
        }
        let Some((tag, after)) = parse_tag(&rest[1..]) else {
            // Malformed markup: urdf-rs will report it.
            return Ok(());
        };
        rest = after;
        if tag.closing {
            stack.pop();
            if owner
                .as_ref()
                .is_some_and(|(_, depth)| *depth >= stack.len())
            {
                owner = None;
            }
            continue;
        }
        let depth = stack.len();
        let attr = |key: &str| {
            tag.attributes
                .iter()
                .find(|(k, _)| *k == key)
                .map(|(_, v)| *v)
        };
        let directly_in_robot = depth == 1 && stack.first() == Some(&"robot");
        if directly_in_robot && (tag.name == "link" || tag.name == "joint") {
            let name = attr("name").unwrap_or("");
            let element = format!("{} '{}'", tag.name, name);
            if let Some(kind) = attr("type").filter(|_| tag.name == "joint")
                && !URDF_JOINT_TYPES.contains(&kind.trim())
            {
                return Err(UrdfError::UnknownJointType {
                    joint: name.to_string(),
                    kind: kind.to_string(),
                });
            }
            owner = Some((element, depth));
        } else if let Some((element, owner_depth)) = &owner {
            let path: Vec<&str> = stack
                .get(owner_depth + 1..)
                .unwrap_or_default()
                .iter()
                .copied()
                .chain(std::iter::once(tag.name))
                .collect();
            for (key, value) in &tag.attributes {
                let Some(&(_, _, count)) = NUMERIC_ATTRIBUTES
                    .iter()
                    .find(|(e, a, _)| *e == tag.name && a == key)
                else {
                    continue;
                };
                let field = format!("{}.{}", path.join("."), key);
                check_numbers(element, &field, value, count, tag.name == "limit")?;
            }
        }
        if !tag.self_closing {
            stack.push(tag.name);
        }
    }
    Ok(())
}

fn check_numbers(
    element: &str,
    field: &str,
    text: &str,
    count: usize,
    infinity_allowed: bool,
) -> Result<(), UrdfError> {
    let invalid = |reason: String| UrdfError::InvalidNumber {
        element: element.to_string(),
        field: field.to_string(),
        value: text.to_string(),
        reason,
    };
    let tokens: Vec<&str> = text.split_whitespace().collect();
    if tokens.len() != count {
        return Err(invalid(format!(
            "expected {count} number(s), found {} token(s)",
            tokens.len()
        )));
    }
    for token in tokens {
        let value: f64 = token
            .parse()
            .map_err(|_| invalid(format!("'{token}' is not a number")))?;
        if value.is_nan() || (value.is_infinite() && !infinity_allowed) {
            return Err(UrdfError::NonFinite {
                element: element.to_string(),
                field: field.to_string(),
                value,
            });
        }
    }
    Ok(())
}

/// Parses the tag that starts right after a `<`. Returns the tag and the text after its `>`.
fn parse_tag(s: &str) -> Option<(Tag<'_>, &str)> {
    let (closing, s) = match s.strip_prefix('/') {
        Some(rest) => (true, rest),
        None => (false, s),
    };
    let name_end = s
        .find(|c: char| c.is_whitespace() || c == '>' || c == '/')
        .unwrap_or(s.len());
    let name = &s[..name_end];
    if name.is_empty() {
        return None;
    }
    let mut rest = &s[name_end..];
    let mut attributes = Vec::new();
    loop {
        rest = rest.trim_start();
        if let Some(after) = rest.strip_prefix("/>") {
            return Some((
                Tag {
                    name,
                    attributes,
                    self_closing: true,
                    closing,
                },
                after,
            ));
        }
        if let Some(after) = rest.strip_prefix('>') {
            return Some((
                Tag {
                    name,
                    attributes,
                    self_closing: false,
                    closing,
                },
                after,
            ));
        }
        let eq = rest.find('=')?;
        let key = rest[..eq].trim();
        let after_eq = rest[eq + 1..].trim_start();
        let quote = after_eq.chars().next()?;
        if quote != '"' && quote != '\'' {
            return None;
        }
        let body = &after_eq[1..];
        let end = body.find(quote)?;
        attributes.push((key, &body[..end]));
        rest = &body[end + 1..];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ignores_comments_and_transmissions() {
        let xml = r#"<robot name="r"><!-- <joint name="x" type="bogus"/> -->
            <transmission name="t"><joint name="j"><hardwareInterface>x</hardwareInterface></joint></transmission>
            <link name="a"/></robot>"#;
        assert!(prescan(xml).is_ok());
    }

    #[test]
    fn names_the_field_of_a_bad_number() {
        let xml = r#"<robot name="r"><link name="a"><inertial><origin xyz="0 0 x"/>
            <mass value="1"/></inertial></link></robot>"#;
        match prescan(xml) {
            Err(UrdfError::InvalidNumber { element, field, .. }) => {
                assert_eq!(element, "link 'a'");
                assert_eq!(field, "inertial.origin.xyz");
            }
            other => panic!("unexpected {other:?}"),
        }
    }

    #[test]
    fn truncated_input_does_not_panic() {
        for xml in [
            "<",
            "<robot",
            "<robot name=\"",
            "<robot><link name='a' x=",
            "</",
        ] {
            let _ = prescan(xml);
        }
    }
}

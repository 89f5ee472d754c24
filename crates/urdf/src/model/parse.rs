//! Entry points of [`RobotDescription`] (file, text, parsed urdf-rs robot) and the validation
//! of names, mimic relations and tree structure.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use super::convert::{convert_joint, convert_link};
use super::{Joint, ParseOptions, RobotDescription};
use crate::error::UrdfError;
use crate::prescan::prescan;

impl RobotDescription {
    /// Reads and validates a URDF file; mesh paths resolve relative to the file's folder.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, UrdfError> {
        Self::from_file_with(path, &ParseOptions::default())
    }

    /// [`Self::from_file`] with explicit [`ParseOptions`].
    pub fn from_file_with(
        path: impl AsRef<Path>,
        options: &ParseOptions,
    ) -> Result<Self, UrdfError> {
        let path = path.as_ref();
        let xml = std::fs::read_to_string(path).map_err(|source| UrdfError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let base_dir = path.parent().unwrap_or_else(|| Path::new("."));
        Self::from_str_with(&xml, base_dir, options)
    }

    /// Parses and validates URDF text. Mesh `filename`s resolve against `base_dir`:
    /// relative paths and `file://` paths directly, `package://PKG/rest` as `base_dir/rest`.
    #[allow(clippy::should_implement_trait)]
    pub fn from_str(xml: &str, base_dir: &Path) -> Result<Self, UrdfError> {
        Self::from_str_with(xml, base_dir, &ParseOptions::default())
    }

    /// [`Self::from_str`] with explicit [`ParseOptions`].
    pub fn from_str_with(
        xml: &str,
        base_dir: &Path,
        options: &ParseOptions,
    ) -> Result<Self, UrdfError> {
        prescan(xml)?;
        let robot = urdf_rs::read_from_string(xml).map_err(|e| UrdfError::Xml {
            message: e.to_string(),
        })?;
        Self::from_urdf_robot(&robot, base_dir, options)
    }

    /// Validates an already parsed [`urdf_rs::Robot`].
    pub fn from_urdf_robot(
        robot: &urdf_rs::Robot,
        base_dir: &Path,
        options: &ParseOptions,
    ) -> Result<Self, UrdfError> {
        if robot.links.is_empty() {
            return Err(UrdfError::NoLinks);
        }
        let mut by_name: HashMap<&str, usize> = HashMap::new();
        for (i, link) in robot.links.iter().enumerate() {
            if by_name.insert(link.name.as_str(), i).is_some() {
                return Err(UrdfError::DuplicateLink {
                    link: link.name.clone(),
                });
            }
        }
        let mut joint_names: HashMap<&str, usize> = HashMap::new();
        for (i, joint) in robot.joints.iter().enumerate() {
            if joint_names.insert(joint.name.as_str(), i).is_some() {
                return Err(UrdfError::DuplicateJoint {
                    joint: joint.name.clone(),
                });
            }
        }
        let mut joints = Vec::with_capacity(robot.joints.len());
        for joint in &robot.joints {
            let j = convert_joint(joint)?;
            for (role, link) in [("parent", &j.parent), ("child", &j.child)] {
                if !by_name.contains_key(link.as_str()) {
                    return Err(UrdfError::MissingLink {
                        joint: j.name.clone(),
                        role,
                        link: link.clone(),
                    });
                }
            }
            joints.push(j);
        }
        // Mimic relations.
        for j in &joints {
            let Some(m) = &j.mimic else { continue };
            let reject = |reason: &str| UrdfError::InvalidMimic {
                joint: j.name.clone(),
                leader: m.leader.clone(),
                reason: reason.to_string(),
            };
            if !j.kind.is_movable() {
                return Err(reject("cannot drive a fixed joint"));
            }
            let Some(&li) = joint_names.get(m.leader.as_str()) else {
                return Err(reject("does not exist"));
            };
            let leader = &joints[li];
            if leader.name == j.name {
                return Err(reject("is the joint itself"));
            }
            if !leader.kind.is_movable() {
                return Err(reject("is a fixed joint"));
            }
            if leader.mimic.is_some() {
                return Err(reject("is itself a mimic joint (chains are not supported)"));
            }
        }
        // Tree structure: each link has at most one parent joint; exactly one root.
        let mut parent_joint: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
        for (i, j) in joints.iter().enumerate() {
            parent_joint.entry(j.child.as_str()).or_default().push(i);
        }
        for (link, js) in &parent_joint {
            if js.len() > 1 {
                return Err(UrdfError::MultipleParents {
                    link: link.to_string(),
                    joints: js.iter().map(|&i| joints[i].name.clone()).collect(),
                });
            }
        }
        let roots: Vec<&urdf_rs::Link> = robot
            .links
            .iter()
            .filter(|l| !parent_joint.contains_key(l.name.as_str()))
            .collect();
        if roots.len() > 1 {
            // A root that is also part of a cycle elsewhere still reads best as "several roots".
            return Err(UrdfError::MultipleRoots {
                roots: roots.iter().map(|l| l.name.clone()).collect(),
            });
        }
        let Some(root) = roots.first() else {
            let mut links: Vec<String> = robot.links.iter().map(|l| l.name.clone()).collect();
            links.sort();
            return Err(UrdfError::Cycle { links });
        };
        // Depth-first order from the root; children in file order of their joints.
        let mut children: HashMap<&str, Vec<usize>> = HashMap::new();
        for (i, j) in joints.iter().enumerate() {
            children.entry(j.parent.as_str()).or_default().push(i);
        }
        let mut link_order: Vec<usize> = Vec::with_capacity(robot.links.len());
        let mut joint_order: Vec<usize> = Vec::with_capacity(joints.len());
        let mut visited = vec![false; robot.links.len()];
        let mut stack: Vec<(usize, Option<usize>)> = vec![(by_name[root.name.as_str()], None)];
        while let Some((li, via)) = stack.pop() {
            if visited[li] {
                continue;
            }
            visited[li] = true;
            link_order.push(li);
            if let Some(ji) = via {
                joint_order.push(ji);
            }
            if let Some(cs) = children.get(robot.links[li].name.as_str()) {
                for &ji in cs.iter().rev() {
                    stack.push((by_name[joints[ji].child.as_str()], Some(ji)));
                }
            }
        }
        if link_order.len() != robot.links.len() {
            let mut links: Vec<String> = robot
                .links
                .iter()
                .enumerate()
                .filter(|(i, _)| !visited[*i])
                .map(|(_, l)| l.name.clone())
                .collect();
            links.sort();
            return Err(UrdfError::Cycle { links });
        }
        let mut links = Vec::with_capacity(link_order.len());
        for &li in &link_order {
            links.push(convert_link(&robot.links[li], base_dir, options)?);
        }
        let joints: Vec<Joint> = joint_order.iter().map(|&ji| joints[ji].clone()).collect();
        let link_index = links
            .iter()
            .enumerate()
            .map(|(i, l)| (l.name.clone(), i))
            .collect();
        let joint_index = joints
            .iter()
            .enumerate()
            .map(|(i, j)| (j.name.clone(), i))
            .collect();
        Ok(Self {
            name: robot.name.clone(),
            links,
            joints,
            link_index,
            joint_index,
        })
    }
}

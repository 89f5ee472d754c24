//! BDDL problem files (LIBERO's task definitions) -> [`Problem`], a plain description of what
//! the file says: problem class, language, regions, fixtures, objects, initial and goal atoms.

use crate::error::ImportError;
use crate::sexpr::{self, Sexpr};
use std::path::{Path, PathBuf};

/// A BDDL region: a set of rectangles on its target, with an optional yaw range.
#[derive(Debug, Clone, PartialEq)]
pub struct Region {
    /// Full name as predicates use it: `<target>_<name>` (`main_table_plate_region`).
    pub name: String,
    /// The region's own name (`plate_region`).
    pub short_name: String,
    /// The fixture or object it belongs to (`main_table`, `wooden_cabinet_1`).
    pub target: String,
    /// Rectangles `(x_min y_min x_max y_max)` (m), relative to the workspace offset.
    pub ranges: Vec<[f64; 4]>,
    /// Yaw ranges (rad).
    pub yaw_rotation: Vec<[f64; 2]>,
    /// Line in the file.
    pub line: usize,
}

/// One atom of `:init` or `:goal`, e.g. `(On plate_1 main_table_plate_region)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Atom {
    /// Predicate, lower-cased (`on`, `in`, `open`, `close`, `turnon`, `turnoff`).
    pub predicate: String,
    /// Arguments.
    pub args: Vec<String>,
    /// Line in the file.
    pub line: usize,
}

/// A parsed BDDL problem.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    /// The file read.
    pub path: PathBuf,
    /// Problem class (`LIBERO_Tabletop_Manipulation`).
    pub class: String,
    /// The `(:language ...)` text (not the instruction openpi sends; see [`crate::task`]).
    pub language: String,
    /// Regions.
    pub regions: Vec<Region>,
    /// Fixtures as (instance, class), in file order.
    pub fixtures: Vec<(String, String)>,
    /// Objects as (instance, class), in file order.
    pub objects: Vec<(String, String)>,
    /// `:obj_of_interest`.
    pub objects_of_interest: Vec<String>,
    /// `:init` atoms.
    pub init: Vec<Atom>,
    /// `:goal` atoms (the conjunction under `And`).
    pub goal: Vec<Atom>,
}

const PREDICATES: [&str; 6] = ["on", "in", "open", "close", "turnon", "turnoff"];

fn err(path: &Path, node: &Sexpr, element: &str, reason: impl Into<String>) -> ImportError {
    ImportError::unsupported(path, node.line(), element, reason)
}

fn atoms(path: &Path, node: &Sexpr, what: &str) -> Result<Vec<String>, ImportError> {
    node.list()
        .unwrap_or_default()
        .iter()
        .skip(1)
        .map(|n| {
            n.atom()
                .map(str::to_owned)
                .ok_or_else(|| err(path, n, what, "expected a word, found a list"))
        })
        .collect()
}

fn numbers<const N: usize>(path: &Path, node: &Sexpr, what: &str) -> Result<[f64; N], ImportError> {
    let items = node
        .list()
        .ok_or_else(|| err(path, node, what, "expected a list of numbers"))?;
    if items.len() != N {
        return Err(err(
            path,
            node,
            what,
            format!("expected {N} numbers, found {}", items.len()),
        ));
    }
    let mut out = [0.0; N];
    for (o, n) in out.iter_mut().zip(items) {
        *o = n
            .atom()
            .and_then(|a| a.parse::<f64>().ok())
            .filter(|v| v.is_finite())
            .ok_or_else(|| err(path, n, what, "expected a finite number"))?;
    }
    Ok(out)
}

/// `a b - class c - class2` -> [(a, class), (b, class), (c, class2)].
fn typed_names(
    path: &Path,
    node: &Sexpr,
    what: &str,
) -> Result<Vec<(String, String)>, ImportError> {
    let words = atoms(path, node, what)?;
    let mut out = Vec::new();
    let mut pending = Vec::new();
    let mut i = 0;
    while i < words.len() {
        if words[i] == "-" {
            let class = words
                .get(i + 1)
                .ok_or_else(|| err(path, node, what, "`-` without a class name"))?;
            if pending.is_empty() {
                return Err(err(
                    path,
                    node,
                    what,
                    format!("class {class:?} without instances"),
                ));
            }
            out.extend(pending.drain(..).map(|n: String| (n, class.clone())));
            i += 2;
        } else {
            pending.push(words[i].clone());
            i += 1;
        }
    }
    if !pending.is_empty() {
        return Err(err(
            path,
            node,
            what,
            format!("{pending:?} have no `- class`"),
        ));
    }
    Ok(out)
}

fn atom_of(path: &Path, node: &Sexpr, section: &str) -> Result<Atom, ImportError> {
    let items = node
        .list()
        .ok_or_else(|| err(path, node, section, "expected a predicate list"))?;
    let head = items
        .first()
        .and_then(Sexpr::atom)
        .ok_or_else(|| err(path, node, section, "empty predicate"))?;
    let predicate = head.to_ascii_lowercase();
    if !PREDICATES.contains(&predicate.as_str()) {
        return Err(err(
            path,
            node,
            head,
            format!("unknown predicate (known: {PREDICATES:?})"),
        ));
    }
    let args = atoms(path, node, head)?;
    let arity = if matches!(predicate.as_str(), "on" | "in") {
        2
    } else {
        1
    };
    if args.len() != arity {
        return Err(err(
            path,
            node,
            head,
            format!("takes {arity} arguments, got {}", args.len()),
        ));
    }
    Ok(Atom {
        predicate,
        args,
        line: node.line(),
    })
}

fn region(path: &Path, node: &Sexpr) -> Result<Region, ImportError> {
    let items = node.list().unwrap_or_default();
    let short_name = items
        .first()
        .and_then(Sexpr::atom)
        .ok_or_else(|| err(path, node, ":regions", "region without a name"))?
        .to_owned();
    let mut target = None;
    let mut ranges = Vec::new();
    let mut yaw_rotation = Vec::new();
    for item in &items[1..] {
        match item.head() {
            Some(":target") => target = atoms(path, item, ":target")?.into_iter().next(),
            Some(":ranges") => {
                for r in item.list().unwrap_or_default().iter().skip(1) {
                    for rect in r.list().unwrap_or_default() {
                        ranges.push(numbers::<4>(path, rect, ":ranges")?);
                    }
                }
            }
            Some(":yaw_rotation") => {
                for r in item.list().unwrap_or_default().iter().skip(1) {
                    for y in r.list().unwrap_or_default() {
                        yaw_rotation.push(numbers::<2>(path, y, ":yaw_rotation")?);
                    }
                }
            }
            Some(":rgba") => {}
            other => {
                return Err(err(
                    path,
                    item,
                    &short_name,
                    format!("unsupported region entry {other:?}"),
                ));
            }
        }
    }
    let target = target.ok_or_else(|| err(path, node, &short_name, "region without `:target`"))?;
    Ok(Region {
        name: format!("{target}_{short_name}"),
        short_name,
        target,
        ranges,
        yaw_rotation,
        line: node.line(),
    })
}

/// Parses BDDL text; `path` names the file in errors.
pub fn parse(text: &str, path: &Path) -> Result<Problem, ImportError> {
    let root = sexpr::parse(text, path)?;
    let items = root.list().unwrap_or_default();
    if items.first().and_then(Sexpr::atom) != Some("define") {
        return Err(err(
            path,
            &root,
            "define",
            "a BDDL file starts with `(define`",
        ));
    }
    let mut p = Problem {
        path: path.to_owned(),
        class: String::new(),
        language: String::new(),
        regions: Vec::new(),
        fixtures: Vec::new(),
        objects: Vec::new(),
        objects_of_interest: Vec::new(),
        init: Vec::new(),
        goal: Vec::new(),
    };
    for item in &items[1..] {
        match item.head() {
            Some("problem") => p.class = atoms(path, item, "problem")?.join(" "),
            Some(":domain") => {}
            Some(":language") => p.language = atoms(path, item, ":language")?.join(" "),
            Some(":regions") => {
                for r in item.list().unwrap_or_default().iter().skip(1) {
                    p.regions.push(region(path, r)?);
                }
            }
            Some(":fixtures") => p.fixtures = typed_names(path, item, ":fixtures")?,
            Some(":objects") => p.objects = typed_names(path, item, ":objects")?,
            Some(":obj_of_interest") => {
                p.objects_of_interest = atoms(path, item, ":obj_of_interest")?
            }
            Some(":init") => {
                for a in item.list().unwrap_or_default().iter().skip(1) {
                    p.init.push(atom_of(path, a, ":init")?);
                }
            }
            Some(":goal") => {
                let body = item.list().unwrap_or_default();
                for g in body.iter().skip(1) {
                    if g.head().map(str::to_ascii_lowercase).as_deref() == Some("and") {
                        for a in g.list().unwrap_or_default().iter().skip(1) {
                            p.goal.push(atom_of(path, a, ":goal")?);
                        }
                    } else {
                        p.goal.push(atom_of(path, g, ":goal")?);
                    }
                }
            }
            other => {
                return Err(err(
                    path,
                    item,
                    other.unwrap_or("?"),
                    "unsupported BDDL section",
                ));
            }
        }
    }
    if p.class.is_empty() {
        return Err(err(path, &root, "problem", "no `(problem ...)`"));
    }
    if p.goal.is_empty() {
        return Err(err(path, &root, ":goal", "no goal atoms"));
    }
    Ok(p)
}

/// Reads and parses a BDDL file.
pub fn load(path: &Path) -> Result<Problem, ImportError> {
    parse(&crate::error::read(path)?, path)
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = "(define (problem LIBERO_Tabletop_Manipulation)
  (:domain robosuite)
  (:language Pick the bowl)
  (:regions
    (plate_region (:target main_table) (:ranges ((0.05 0.19 0.07 0.21))))
    (cabinet_region (:target main_table) (:ranges ((0.02 -0.28 0.04 -0.26)))
        (:yaw_rotation ((2.66 2.72))))
    (top_region (:target wooden_cabinet_1)))
  (:fixtures main_table - table wooden_cabinet_1 - wooden_cabinet)
  (:objects bowl_1 bowl_2 - akita_black_bowl plate_1 - plate)
  (:obj_of_interest bowl_1)
  (:init (On bowl_1 main_table_plate_region) (Open wooden_cabinet_1_top_region))
  (:goal (And (On bowl_1 plate_1))))";

    #[test]
    fn parses_a_problem() {
        let p = parse(GOOD, Path::new("g.bddl")).unwrap();
        assert_eq!(p.class, "LIBERO_Tabletop_Manipulation");
        assert_eq!(p.language, "Pick the bowl");
        assert_eq!(p.regions[1].name, "main_table_cabinet_region");
        assert_eq!(p.regions[1].yaw_rotation, vec![[2.66, 2.72]]);
        assert_eq!(p.regions[2].name, "wooden_cabinet_1_top_region");
        assert_eq!(p.objects[1], ("bowl_2".into(), "akita_black_bowl".into()));
        assert_eq!(p.init[1].predicate, "open");
        assert_eq!(p.goal[0].args, vec!["bowl_1", "plate_1"]);
        assert_eq!(p.goal[0].line, 13);
    }

    #[test]
    fn bad_problems_name_line_and_element() {
        let cases = [
            (
                GOOD.replace("(On bowl_1 plate_1)", "(Above bowl_1 plate_1)"),
                13,
                "Above",
            ),
            (GOOD.replace("0.07 0.21", "0.07 x"), 5, ":ranges"),
            (GOOD.replace("plate_1 - plate", "plate_1 -"), 10, ":objects"),
            (
                GOOD.replace("(:target main_table) (:ranges ((0.05", "(:ranges ((0.05"),
                5,
                "plate_region",
            ),
            (
                GOOD.replace("(On bowl_1 main_table_plate_region)", "(On bowl_1)"),
                12,
                "On",
            ),
        ];
        for (text, line, element) in cases {
            match parse(&text, Path::new("bad.bddl")) {
                Err(ImportError::Unsupported {
                    line: l,
                    element: e,
                    path,
                    ..
                }) => {
                    assert_eq!((l, e.as_str()), (line, element));
                    assert_eq!(path, Path::new("bad.bddl"));
                }
                other => panic!("{element}: {other:?}"),
            }
        }
        assert!(matches!(
            parse(&GOOD[..GOOD.len() - 3], Path::new("t.bddl")),
            Err(ImportError::Syntax { .. })
        ));
    }
}

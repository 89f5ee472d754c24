//! The importer on LIBERO's real files (vendored in assets/libero) and on broken copies.

use phaselora_libero::{ImportError, Source, bddl, mjcf::GeomShape, task};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/libero")
}

#[test]
fn every_task_imports_with_its_parts_and_sites() {
    let src = Source { root: root() };
    let mut n = 0;
    for suite in phaselora_libero::SUITES {
        for id in 0..src.task_count(suite) {
            let t = src
                .task(suite, id)
                .unwrap_or_else(|e| panic!("{suite}[{id}]: {e}"));
            assert!(!t.objects.is_empty() && !t.goal.is_empty());
            for o in &t.objects {
                assert!(o.mass > 0.0 && !o.geoms.is_empty(), "{}", o.name);
            }
            n += 1;
        }
    }
    assert_eq!(n, 130);
    // LIBERO-Spatial task 0: the cabinet's three drawers and the stove knob, with LIBERO's
    // ranges and damping; the drawer regions ride on their drawers.
    let t = src.task("libero_spatial", 0).unwrap();
    let cabinet = t
        .fixtures
        .iter()
        .find(|f| f.name == "wooden_cabinet_1")
        .unwrap();
    let joints: Vec<&str> = cabinet.parts.iter().map(|p| p.joint.as_str()).collect();
    assert_eq!(joints, ["top_level", "middle_level", "bottom_level"]);
    for p in &cabinet.parts {
        assert_eq!(
            (p.hinge, p.range, p.damping, p.mass),
            (false, [-0.16, 0.01], 50.0, 3.0)
        );
    }
    let knob = &t
        .fixtures
        .iter()
        .find(|f| f.name == "flat_stove_1")
        .unwrap()
        .parts[0];
    assert_eq!(
        (knob.joint.as_str(), knob.hinge, knob.range),
        ("button", true, [-0.005, 2.1])
    );
    let top = t
        .sites
        .iter()
        .find(|s| s.name == "wooden_cabinet_1_top_region")
        .unwrap();
    assert_eq!(top.part.as_deref(), Some("top_level"));
    let cook = t
        .sites
        .iter()
        .find(|s| s.name == "flat_stove_1_cook_region")
        .unwrap();
    assert_eq!(cook.half_size, [0.075, 0.075, 0.0025]);
    let bowl = t
        .objects
        .iter()
        .find(|o| o.name == "akita_black_bowl_1")
        .unwrap();
    assert_eq!(bowl.geoms.len(), 40, "libero.md: the bowl is 40 boxes");
    assert!(
        bowl.geoms
            .iter()
            .all(|g| matches!(g.shape, GeomShape::Box(_)))
    );
    assert_eq!(bowl.mass, 0.015);
    let plate = t
        .regions
        .iter()
        .find(|r| r.name == "main_table_plate_region")
        .unwrap();
    assert_eq!(plate.rect, [0.05, 0.19, 0.07, 0.21]);
    assert!((plate.site_z - 0.895).abs() < 1e-12);
    // The microwave's door hinge (LIBERO-10 task 9).
    let t = src.task("libero_10", 9).unwrap();
    let door = &t
        .fixtures
        .iter()
        .find(|f| f.name == "microwave_1")
        .unwrap()
        .parts[0];
    assert_eq!(
        (door.joint.as_str(), door.hinge, door.range, door.damping),
        ("microjoint", true, [-2.094, 0.0], 0.5)
    );
    // Study regions are shifted by the workspace offset (-0.2, 0).
    let t = src.task("libero_10", 5).unwrap();
    let r = &t.regions[0];
    let b = bddl::load(&root().join("bddl_files").join(&t.bddl)).unwrap();
    let raw = b.regions.iter().find(|x| x.name == r.name).unwrap().ranges[0];
    assert!((r.rect[0] - (raw[0] - 0.2)).abs() < 1e-12);
}

fn broken_copy(edit: impl Fn(&str) -> String) -> Result<task::Task, ImportError> {
    let src = Source { root: root() };
    let exported =
        phaselora_libero::init_states::load_exported(&src.init_state_file("libero_spatial", 0))
            .unwrap();
    let path = root().join("bddl_files").join(&exported.bddl_file);
    let text = edit(&std::fs::read_to_string(&path).unwrap());
    // Same file name (the instruction comes from it), in a folder of its own.
    let dir = std::env::temp_dir().join(format!("broken_{}_{}", std::process::id(), text.len()));
    std::fs::create_dir_all(&dir).unwrap();
    let tmp = dir.join(path.file_name().unwrap());
    std::fs::write(&tmp, text).unwrap();
    let r = bddl::load(&tmp)
        .and_then(|p| task::build(&p, "libero_spatial", 0, &root().join("assets"), &exported));
    std::fs::remove_dir_all(&dir).ok();
    r
}

#[test]
fn bad_tasks_name_file_line_and_element() {
    // An unknown object class.
    match broken_copy(|t| t.replace("plate_1 - plate", "plate_1 - flying_saucer")) {
        Err(ImportError::Unsupported {
            path,
            line,
            element,
            ..
        }) => {
            assert!(path.to_string_lossy().contains("broken_"));
            assert_eq!(element, "flying_saucer");
            assert!(line > 0);
        }
        other => panic!("{other:?}"),
    }
    // A goal naming nothing.
    match broken_copy(|t| {
        t.replace(
            "(On akita_black_bowl_1 plate_1)",
            "(On akita_black_bowl_1 plate_9)",
        )
    }) {
        Err(ImportError::Unsupported { element, line, .. }) => {
            assert_eq!((element.as_str(), line > 100), ("plate_9", true))
        }
        other => panic!("{other:?}"),
    }
    // Unbalanced parentheses.
    assert!(matches!(
        broken_copy(|t| t.replacen("(:init", "(:init (", 1)),
        Err(ImportError::Syntax { .. })
    ));
    // A region naming a missing site that a predicate uses.
    match broken_copy(|t| {
        t.replace("(cook_region", "(grill_region").replace(
            "(On akita_black_bowl_1 plate_1)",
            "(On akita_black_bowl_1 flat_stove_1_grill_region)",
        )
    }) {
        Err(ImportError::Unsupported {
            element, reason, ..
        }) => {
            assert_eq!(element, "grill_region");
            assert!(reason.contains("has no site"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn malformed_mjcf_assets_are_located() {
    let asset = root().join("assets/stable_scanned_objects/plate/plate.xml");
    let text = std::fs::read_to_string(&asset).unwrap();
    // Cut the file short: an unclosed element.
    let cut = &text[..text.len() / 2];
    match phaselora_libero::mjcf::parse(cut, &asset) {
        Err(ImportError::Syntax { path, line, .. }) => {
            assert_eq!(path, asset);
            assert!(line >= 1);
        }
        other => panic!("{other:?}"),
    }
    let bad = text.replacen("type=\"box\"", "type=\"ellipsoid\"", 1);
    match phaselora_libero::mjcf::parse(&bad, &asset) {
        Err(ImportError::Unsupported { element, line, .. }) => {
            assert_eq!((element.as_str(), line > 1), ("<geom>", true))
        }
        other => panic!("{other:?}"),
    }
}

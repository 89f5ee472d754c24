//! The LIBERO importer end to end: regenerating every scene changes nothing, and every
//! generated scene parses and validates.

use phaselora_sim::Scene;
use std::path::Path;

#[test]
fn regenerating_the_libero_scenes_changes_nothing() {
    let generated = phaselora::libero_scenes::generate(Path::new("assets/libero")).expect("import");
    assert_eq!(generated.len(), 130, "LIBERO has 130 tasks");
    // Regenerate into a temp folder and compare bytes with the committed scenes.
    let tmp = std::env::temp_dir().join(format!("libero_regen_{}", std::process::id()));
    for g in &generated {
        let p = tmp.join(&g.path);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(&p, &g.text).unwrap();
        let fresh = std::fs::read(&p).unwrap();
        let committed = std::fs::read(Path::new("scenes/libero").join(&g.path))
            .unwrap_or_else(|e| panic!("{}: {e} (run import_libero)", g.path.display()));
        assert!(
            fresh == committed,
            "{} differs from a fresh import",
            g.path.display()
        );
    }
    std::fs::remove_dir_all(&tmp).ok();
    // And a second generation is identical to the first.
    let again = phaselora::libero_scenes::generate(Path::new("assets/libero")).unwrap();
    assert!(generated.iter().zip(&again).all(|(a, b)| a.text == b.text));
}

#[test]
fn every_libero_scene_validates_and_names_its_task() {
    for suite in phaselora_libero::SUITES {
        let dir = Path::new("scenes/libero").join(suite);
        let mut n = 0;
        for id in 0.. {
            let Ok(path) =
                phaselora::libero_scenes::scene_path(Path::new("scenes/libero"), suite, id)
            else {
                break;
            };
            let scene = Scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(scene.spec.suite, suite);
            assert!(!scene.spec.instruction.is_empty() && !scene.spec.goal.is_empty());
            n += 1;
        }
        let expected = if suite == "libero_90" { 90 } else { 10 };
        assert_eq!(n, expected, "{}", dir.display());
    }
}

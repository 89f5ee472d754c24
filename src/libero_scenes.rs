//! LIBERO scenes as the importer generates them, shared by `import_libero`, `rollout` and the
//! regeneration test.

use anyhow::Result;
use phaselora_libero::{Generated, Source};
use std::path::{Path, PathBuf};

/// What generated files say generated them.
pub const GENERATOR: &str = "`cargo run --release --bin import_libero` (crates/libero)";

/// Every scene, from the vendored sources at `source` (`assets/libero`). Scene files refer to
/// the init-state files relative to `scenes/libero/<suite>/`.
pub fn generate(source: &Path) -> Result<Vec<Generated>> {
    let src = Source {
        root: source.to_owned(),
    };
    Ok(src.generate_all(GENERATOR, "../../../assets/libero/init_states")?)
}

/// The scene file of task `id` of `suite` under `scenes_root` (`scenes/libero`).
pub fn scene_path(scenes_root: &Path, suite: &str, id: usize) -> Result<PathBuf> {
    let dir = scenes_root.join(suite);
    let prefix = format!("{id:02}_");
    let mut found: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map_err(|e| {
            anyhow::anyhow!(
                "{}: {e} (known suites: {:?})",
                dir.display(),
                phaselora_libero::SUITES
            )
        })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension().is_some_and(|x| x == "toml")
                && p.file_name()
                    .is_some_and(|n| n.to_string_lossy().starts_with(&prefix))
        })
        .collect();
    found.sort();
    found.pop().ok_or_else(|| {
        anyhow::anyhow!(
            "{}: no task {id} (files are named {prefix}<task>.toml)",
            dir.display()
        )
    })
}

//! LIBERO importer: reads LIBERO's BDDL task files and the subset of MuJoCo MJCF its assets
//! use, builds a plain task description ([`task::Task`]: objects with collision geoms and
//! MuJoCo-derived masses, fixtures with their joints and thresholds, regions, sites, goal), and
//! writes it as a scene file of the simulator's TOML format ([`emit`]).
//!
//! Steps are separate and testable on their own: [`xml`] / [`sexpr`] (syntax) -> [`mjcf`] /
//! [`bddl`] (source models) -> [`task`] (plain description) -> [`emit`] (scene text). Every
//! error names the file, line and element ([`ImportError`]); nothing panics on bad input.
//!
//! Must not depend on the simulator, a renderer or any learning code.
#![warn(missing_docs)]

pub mod bddl;
pub mod cameras;
pub mod catalog;
pub mod emit;
mod error;
pub mod init_states;
pub mod math;
pub mod mjcf;
pub mod sexpr;
pub mod stl;
pub mod task;
pub mod xml;

pub use error::ImportError;

use std::path::{Path, PathBuf};

/// The suites in LIBERO's order.
pub const SUITES: [&str; 5] = [
    "libero_spatial",
    "libero_object",
    "libero_goal",
    "libero_10",
    "libero_90",
];

/// One generated file: its path relative to the output root and its bytes.
pub struct Generated {
    /// Relative path (`libero_spatial/00_pick_up_....toml`).
    pub path: PathBuf,
    /// Contents.
    pub text: String,
}

/// The vendored source tree (`assets/libero/`): `bddl_files/`, `assets/`, `init_states/`.
pub struct Source {
    /// Root folder.
    pub root: PathBuf,
}

impl Source {
    /// The init-state file of a task.
    pub fn init_state_file(&self, suite: &str, id: usize) -> PathBuf {
        self.root
            .join("init_states")
            .join(format!("{suite}_{id:02}.json"))
    }

    /// Number of tasks of a suite (init-state files present, ids contiguous from 0).
    pub fn task_count(&self, suite: &str) -> usize {
        (0..)
            .take_while(|&i| self.init_state_file(suite, i).is_file())
            .count()
    }

    /// Imports one task.
    pub fn task(&self, suite: &str, id: usize) -> Result<task::Task, ImportError> {
        let exported = init_states::load_exported(&self.init_state_file(suite, id))?;
        let bddl_path = self.root.join("bddl_files").join(&exported.bddl_file);
        let problem = bddl::load(&bddl_path)?;
        task::build(&problem, suite, id, &self.root.join("assets"), &exported)
    }

    /// Every scene file, in suite and task order. `scenes_to_root` is the path from a scene's
    /// folder (`scenes/libero/<suite>/`) to the folder holding `assets/`.
    pub fn generate_all(
        &self,
        generator: &str,
        scenes_to_init: &str,
    ) -> Result<Vec<Generated>, ImportError> {
        let mut out = Vec::new();
        let cams = cameras::agentviews(
            &self.root.join("init_states").join("cameras.json"),
            |class| {
                task::arena(class, Path::new(""), 0)
                    .map(|a| a.top)
                    .unwrap_or(0.0)
            },
        )?;
        for suite in SUITES {
            for id in 0..self.task_count(suite) {
                let t = self.task(suite, id)?;
                let init = format!("{scenes_to_init}/{suite}_{id:02}.json");
                out.push(Generated {
                    path: Path::new(suite).join(format!("{id:02}_{}.toml", t.name)),
                    text: emit::scene_toml(&t, &init, generator, cams.get(&t.arena.problem)),
                });
            }
        }
        Ok(out)
    }
}

//! Regenerates every LIBERO scene file (`scenes/libero/<suite>/<id>_<task>.toml`) from the
//! vendored LIBERO sources (`assets/libero/`).

use anyhow::{Context, Result, bail};
use clap::Parser;
use std::path::PathBuf;

/// Import LIBERO's 130 tasks (BDDL + MJCF assets + exported init states) as scene files.
///
/// Reads `<source>/bddl_files`, `<source>/assets` and `<source>/init_states` and writes one
/// scene per task under `<out>/<suite>/`, byte-identical on every run. `--check` compares
/// instead of writing and fails if any file would change.
#[derive(Parser, Debug)]
#[command(version, about, long_about = None)]
struct Args {
    /// The vendored LIBERO sources.
    #[arg(long, default_value = "assets/libero")]
    source: PathBuf,
    /// Output folder.
    #[arg(long, default_value = "scenes/libero")]
    out: PathBuf,
    /// Compare with the files in `--out` instead of writing.
    #[arg(long)]
    check: bool,
}

fn main() -> Result<()> {
    let args = Args::parse();
    let generated = phaselora::libero_scenes::generate(&args.source)?;
    let mut changed = Vec::new();
    for g in &generated {
        let path = args.out.join(&g.path);
        let old = std::fs::read(&path).ok();
        if old.as_deref() == Some(g.text.as_bytes()) {
            continue;
        }
        changed.push(path.clone());
        if !args.check {
            let dir = path.parent().context("output path has a folder")?;
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
            let tmp = path.with_extension("toml.tmp");
            std::fs::write(&tmp, &g.text).with_context(|| format!("writing {}", tmp.display()))?;
            std::fs::rename(&tmp, &path)
                .with_context(|| format!("renaming to {}", path.display()))?;
        }
    }
    if args.check && !changed.is_empty() {
        bail!(
            "{} scene files differ from a fresh import, first: {}",
            changed.len(),
            changed[0].display()
        );
    }
    eprintln!(
        "{} scenes, {} {}",
        generated.len(),
        changed.len(),
        if args.check { "differ" } else { "written" }
    );
    Ok(())
}

//! Reads a Rerun recording back (decoder + ChunkStore) and prints what it holds: whether the
//! footer is there, the blueprint, and per entity its rows per timeline.

use anyhow::{Result, bail};
use clap::Parser;
use phaselora_viz::{paths, read_rrd};
use std::path::PathBuf;

/// Summarise an `.rrd` written by `rollout --rerun`.
#[derive(Parser, Debug)]
#[command(version, about, long_about = None)]
struct Args {
    /// The recording.
    rrd: PathBuf,
    /// Print every entity (default: the non-scene entities and a count of the scene's shapes).
    #[arg(long)]
    all: bool,
}

fn main() -> Result<()> {
    let args = Args::parse();
    let bytes = std::fs::metadata(&args.rrd)?.len();
    let s = read_rrd(&args.rrd)?;
    println!(
        "{}: {:.1} MB, footer {}, blueprint {}, {} stores, {} entities",
        args.rrd.display(),
        bytes as f64 / 1e6,
        if s.complete { "present" } else { "MISSING" },
        if s.has_blueprint {
            "present"
        } else {
            "missing"
        },
        s.stores,
        s.entities.len()
    );
    println!(
        "{:<40} {:>8} {:>8} {:>7}",
        "entity", "step", "query", "static"
    );
    let mut shapes = 0;
    for (path, e) in &s.entities {
        let scene_shape = path.starts_with("/world/") && path != &format!("/{}", paths::EE);
        shapes += scene_shape as usize;
        if scene_shape && !args.all {
            continue;
        }
        println!(
            "{:<40} {:>8} {:>8} {:>7}",
            path,
            e.rows.get(paths::STEP).copied().unwrap_or(0),
            e.rows.get(paths::QUERY).copied().unwrap_or(0),
            e.static_rows
        );
    }
    println!(
        "{shapes} scene shapes under /world (robot links, objects, fixtures, table){}",
        if args.all { "" } else { "; --all lists them" }
    );
    if !s.complete {
        bail!("the recording has no footer: the writer did not finish");
    }
    Ok(())
}

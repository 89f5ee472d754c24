//! The paper's update-direction analysis (Sec. 5, Table 4, Fig. 3) on rollout records.

use anyhow::{Context, Result, bail};
use clap::Parser;
use phaselora::analysis::plot::{EventMark, Fig3, fig3};
use phaselora::analysis::stats::Params;
use phaselora::analysis::{Axis, analyse, episodes, markdown};
use phaselora::records::{self, RunMeta, StepRecord};
use std::path::PathBuf;

/// The time coordinate of a record on the chosen axis.
type Column = Box<dyn Fn(&StepRecord) -> f64>;

/// Compute Table 4 statistics and Fig. 3 plots from `rollout --records` files.
///
/// Per policy label (from each file's meta line, or `--label`) and per suite: the timestep
/// score is the median of d_t over the adapted layers; Spearman ρ(d_t, |ΔP̂|) and ρ(d_t, |ΔÊ|)
/// over all valid timesteps; high-d_t = top 10% of the suite's valid timesteps; neighbourhoods
/// = ±5 timesteps around gripper-command transitions; the shares of high-d_t timesteps near
/// and outside the neighbourhoods and their ratio (enrichment). "overall" pools the suites,
/// each keeping its own high-d_t threshold.
///
/// The default time axis is the policy query (ΔW changes only when a chunk is predicted);
/// `--axis steps` uses control steps, where d_t is 0 between queries.
///
/// Writes `analysis.json`, `table.md` and one `fig3_<label>.png` per policy into `--out`.
#[derive(Parser, Debug)]
#[command(version, about, long_about = None)]
struct Args {
    /// Records files written by `rollout --records` (one or more per policy).
    #[arg(required = true)]
    records: Vec<PathBuf>,
    /// Output folder.
    #[arg(long, default_value = "runs/analysis")]
    out: PathBuf,
    /// Time axis.
    #[arg(long, value_enum, default_value_t = Axis::Queries)]
    axis: Axis,
    /// Fraction of timesteps that count as high-d_t.
    #[arg(long, default_value_t = 0.1)]
    top: f64,
    /// Half-width of the transition neighbourhoods, in timesteps of `--axis`.
    #[arg(long, default_value_t = 5)]
    window: usize,
    /// Episode to plot for every policy (default: the first successful one, else the one with
    /// the most grasp/place events, else the first).
    #[arg(long)]
    episode: Option<u32>,
}

fn representative(steps: &[StepRecord]) -> Option<u32> {
    let eps = episodes(steps);
    if let Some(e) = eps.iter().find(|e| e.iter().any(|r| r.success)) {
        return Some(e[0].episode);
    }
    eps.iter()
        .max_by_key(|e| {
            e.iter()
                .flat_map(|r| &r.events)
                .filter(|x| x.starts_with("grasp") || x.starts_with("place"))
                .count()
        })
        .map(|e| e[0].episode)
}

fn plot(meta: &RunMeta, steps: &[StepRecord], args: &Args) -> Result<Option<PathBuf>> {
    if meta.layers.is_empty() {
        return Ok(None);
    }
    let Some(want) = args.episode.or_else(|| representative(steps)) else {
        return Ok(None);
    };
    let eps = episodes(steps);
    let Some(ep) = eps.iter().find(|e| e[0].episode == want) else {
        bail!("{}: no episode {want} in the records", meta.label);
    };
    let queries: Vec<&&StepRecord> = ep.iter().filter(|r| r.query_step).collect();
    let nl = meta.layers.len();
    let (nt, col_of): (usize, Column) = match args.axis {
        Axis::Queries => (
            queries.len(),
            Box::new(|r: &StepRecord| r.query.unwrap_or(0) as f64),
        ),
        Axis::Steps => (ep.len(), Box::new(|r: &StepRecord| r.step as f64)),
    };
    let mut d = vec![vec![f64::NAN; nt]; nl];
    for r in ep.iter().filter(|r| r.query_step) {
        let t = col_of(r) as usize;
        if let Some(v) = &r.d_t {
            for (l, x) in v.iter().enumerate().take(nl) {
                d[l][t] = *x as f64;
            }
        }
    }
    if args.axis == Axis::Steps {
        // Between queries ΔW is unchanged: d_t = 0 after the first query.
        let first = ep.iter().position(|r| r.query_step).unwrap_or(0);
        for row in &mut d {
            for v in row.iter_mut().skip(first + 1) {
                if v.is_nan() {
                    *v = 0.0;
                }
            }
        }
    }
    let mut events = Vec::new();
    for r in ep.iter() {
        for e in &r.events {
            let kind = e.split(':').next().unwrap_or(e).to_owned();
            events.push(EventMark { t: col_of(r), kind });
        }
    }
    let success = ep.iter().any(|r| r.success);
    let title = format!(
        "{} ({}) - suite {} - episode {} seed {} ({})",
        meta.label,
        meta.adapter,
        meta.suite,
        want,
        ep[0].seed,
        if success { "success" } else { "failure" }
    );
    let axis = match args.axis {
        Axis::Queries => "POLICY QUERY",
        Axis::Steps => "CONTROL STEP",
    };
    let canvas = fig3(&Fig3 {
        title: &title,
        axis,
        layers: &meta.layers,
        d: &d,
        events: &events,
    });
    let clean: String = meta
        .label
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    let path = args.out.join(format!("fig3_{clean}.png"));
    canvas.save(&path)?;
    Ok(Some(path))
}

fn main() -> Result<()> {
    let args = Args::parse();
    if !(args.top > 0.0 && args.top <= 1.0) {
        bail!("--top must be in (0, 1], got {}", args.top);
    }
    let mut runs = Vec::new();
    for p in &args.records {
        runs.push(records::read(p)?);
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let params = Params {
        top: args.top,
        window: args.window,
    };
    let a = analyse(&runs, args.axis, params);
    let write = |name: &str, text: String| -> Result<()> {
        let path = args.out.join(name);
        let tmp = path.with_extension("tmp");
        std::fs::write(&tmp, text).with_context(|| format!("writing {}", tmp.display()))?;
        std::fs::rename(&tmp, &path).with_context(|| format!("writing {}", path.display()))
    };
    write("analysis.json", serde_json::to_string_pretty(&a)? + "\n")?;
    let md = markdown(&a);
    write("table.md", md.clone())?;
    print!("{md}");
    let mut plotted = std::collections::BTreeSet::new();
    for (meta, steps) in &runs {
        if plotted.insert(meta.label.clone())
            && let Some(p) = plot(meta, steps, &args)?
        {
            eprintln!("wrote {}", p.display());
        }
    }
    eprintln!("wrote {}/analysis.json and table.md", args.out.display());
    Ok(())
}

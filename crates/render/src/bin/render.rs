//! Writes one PNG per camera of a scene at a given seed, optionally after some steps of the
//! scripted pick-and-place expert (to show the wrist camera above the object).
//!
//! `cargo run --release -p phaselora-render --bin render -- --scene scenes/libero_spatial_0.toml --seed 0 --out docs/images`
//!
//! LIBERO tasks by suite and id, at one of their fixed initial states:
//! `render --suite libero_goal --task 0 --init-state 0 --camera agentview --out docs/images`

use clap::{Parser, ValueEnum};
use phaselora_gym::{Env, Info, InfoValue};
use phaselora_render::{GpuOptions, Renderer, write_png};
use phaselora_sim::TabletopEnv;
use phaselora_sim::scripted::{Phase, PickPlace};
use std::path::{Path, PathBuf};

/// Phases of the scripted expert that `--until` can stop at.
#[derive(Debug, Clone, Copy, ValueEnum)]
enum UntilPhase {
    Descend,
    Close,
    Lift,
    Carry,
    Lower,
    Release,
    Retreat,
}

impl UntilPhase {
    fn phase(self) -> Phase {
        match self {
            Self::Descend => Phase::Descend,
            Self::Close => Phase::Close,
            Self::Lift => Phase::Lift,
            Self::Carry => Phase::Carry,
            Self::Lower => Phase::Lower,
            Self::Release => Phase::Release,
            Self::Retreat => Phase::Retreat,
        }
    }
}

/// Render every camera of a scene to PNG files `<out>/<prefix>_<camera>.png`.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Args {
    /// Scene file (TOML).
    #[arg(long, required_unless_present = "suite", conflicts_with_all = ["suite", "task"])]
    scene: Option<PathBuf>,
    /// LIBERO suite (with `--task`): the scene `<scenes-root>/<suite>/<task:02>_*.toml`.
    #[arg(long, requires = "task")]
    suite: Option<String>,
    /// Task id within `--suite`.
    #[arg(long, requires = "suite")]
    task: Option<usize>,
    /// Folder of the imported LIBERO scenes.
    #[arg(long, default_value = "scenes/libero")]
    scenes_root: PathBuf,
    /// Put the world into this fixed initial state of the scene (LIBERO's `set_init_state`)
    /// instead of sampling the layout with `--seed`.
    #[arg(long)]
    init_state: Option<i64>,
    /// Reset seed (object placement).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output folder (created if missing).
    #[arg(long, default_value = ".")]
    out: PathBuf,
    /// File name prefix; defaults to the scene's name.
    #[arg(long)]
    prefix: Option<String>,
    /// Control steps of the scripted pick-and-place expert to run before rendering.
    #[arg(long, default_value_t = 0)]
    steps: u32,
    /// Keep stepping the expert until it enters this phase (at most 400 steps), then render.
    #[arg(long, value_enum)]
    until: Option<UntilPhase>,
    /// Image width and height in pixels instead of the scene's (LIBERO's 128 x 128).
    #[arg(long)]
    size: Option<u32>,
    /// Render only these cameras (repeatable); all of the scene's cameras by default.
    #[arg(long = "camera")]
    cameras: Vec<String>,
    /// Level of detail: leave out a thin box's edge faces where its thickness spans fewer
    /// pixels than this (`Renderer::set_lod_pixels`; 0 draws every triangle).
    #[arg(long)]
    lod_pixels: Option<f32>,
    /// Level of detail for objects of many parts: draw one as its proxy (its open hull) where
    /// it spans fewer pixels than this (`Renderer::set_proxy_pixels`; 0 draws every part).
    #[arg(long)]
    proxy_pixels: Option<f32>,
}

fn main() {
    if let Err(e) = run(Args::parse()) {
        eprintln!("render: {e}");
        std::process::exit(1);
    }
}

/// The scene file of LIBERO task `task` of `suite`: `<root>/<suite>/<task:02>_<name>.toml`.
fn task_scene(root: &Path, suite: &str, task: usize) -> Result<PathBuf, String> {
    let dir = root.join(suite);
    phaselora_sim::scene::numbered_scene_file(&dir, task)
        .map_err(|e| format!("{}: {e}", dir.display()))?
        .ok_or_else(|| format!("{}: no task {task} ({task:02}_*.toml)", dir.display()))
}

fn run(args: Args) -> Result<(), Box<dyn std::error::Error>> {
    let scene_path = match (&args.scene, &args.suite, args.task) {
        (Some(p), _, _) => p.clone(),
        (None, Some(suite), Some(task)) => task_scene(&args.scenes_root, suite, task)?,
        _ => return Err("give --scene, or --suite with --task".into()),
    };
    let mut env = TabletopEnv::from_file(&scene_path)?;
    let mut options = Info::new();
    if let Some(k) = args.init_state {
        options.insert("init_state".into(), InfoValue::Int(k));
    }
    let (mut obs, _) = env.reset(Some(args.seed), Some(&options))?;
    let mut expert = PickPlace::for_scene(&env.scene().spec);
    let mut taken = 0u32;
    let stop = |expert: &Option<PickPlace>, taken: u32| match (args.until, expert) {
        (Some(p), Some(x)) => x.phase() == p.phase() || taken >= 400,
        _ => taken >= args.steps,
    };
    while !stop(&expert, taken) {
        let action = match expert.as_mut() {
            Some(x) => x.act(&obs),
            None => [0.0; 7],
        };
        obs = env.step(&action)?.obs;
        taken += 1;
    }
    let renderer = Renderer::new(&GpuOptions::default())?;
    if let Some(px) = args.lod_pixels {
        renderer.set_lod_pixels(px);
    }
    if let Some(px) = args.proxy_pixels {
        renderer.set_proxy_pixels(px);
    }
    let world = env.world().ok_or("the env has no world after reset")?;
    let declared = &env.scene().spec.cameras;
    if declared.is_empty() {
        return Err(format!("{} declares no [[cameras]]", scene_path.display()).into());
    }
    if let Some(unknown) = args
        .cameras
        .iter()
        .find(|n| !declared.iter().any(|c| &c.name == *n))
    {
        let names: Vec<&str> = declared.iter().map(|c| c.name.as_str()).collect();
        return Err(format!("no camera {unknown:?} in the scene (it has {names:?})").into());
    }
    let cameras: Vec<_> = declared
        .iter()
        .filter(|c| args.cameras.is_empty() || args.cameras.contains(&c.name))
        .cloned()
        .map(|mut c| {
            if let Some(n) = args.size {
                c.width = n;
                c.height = n;
            }
            c
        })
        .collect();
    std::fs::create_dir_all(&args.out)?;
    let prefix = args
        .prefix
        .clone()
        .unwrap_or_else(|| env.scene().spec.name.clone());
    for (name, image) in renderer.render_cameras(world, &cameras)? {
        let path = args.out.join(format!("{prefix}_{name}.png"));
        write_png(&path, &image)?;
        println!(
            "{} ({} x {}, after {taken} steps, {})",
            path.display(),
            image.width,
            image.height,
            renderer.gpu().adapter_description()
        );
    }
    Ok(())
}

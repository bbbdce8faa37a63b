//! `umwelt run`: one agent explores one configuration and writes its outputs.
//!
//! The pipeline is generic over the world's dimension `D`; [`run`] resolves the
//! configuration and dispatches on `world.shape`'s length.
//!
//! ```
//! use umwelt::run::{RunOptions, run};
//! let dir = std::env::temp_dir().join("umwelt-run-doc");
//! let options = RunOptions {
//!     source: "sim2".into(),
//!     out: Some(dir.clone()),
//!     sets: vec!["scenes.changes=3".into()],
//!     ..RunOptions::default()
//! };
//! let summary = run(&options).unwrap();
//! let scene: ndarray::ArrayD<u8> = ndarray_npy::read_npy(dir.join("scene.npy")).unwrap();
//! assert_eq!(scene.shape(), &[50, 50]);
//! assert!(summary.memory_size > 100);
//! ```

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Result, bail};
use ndarray::{ArrayD, IxDyn};
use serde::Serialize;
use umwelt_world::{SceneBuffer, World};

use crate::config::{Config, Source, set};
use crate::output::{write_json, write_npy};

/// What `umwelt run` was asked to do.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// A preset name or a TOML file.
    pub source: String,
    /// Overrides the config's seed.
    pub seed: Option<u64>,
    /// Output directory (default `out/<name>`).
    pub out: Option<PathBuf>,
    /// `KEY=VALUE` overrides, applied in order.
    pub sets: Vec<String>,
}

/// Seconds spent per stage.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Timing {
    /// Building the world and its scene plan, rendering and scanning the first scene.
    pub world: f64,
    /// Writing the outputs.
    pub output: f64,
}

/// `summary.json`.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// umwelt's version.
    pub version: &'static str,
    /// The preset or file run.
    pub source: String,
    /// The seed of every stream.
    pub seed: u64,
    /// The resolved configuration.
    pub config: Config,
    /// Number of salient positions in the first scene (memory entries).
    pub memory_size: usize,
    /// Seconds per stage.
    pub timing: Timing,
    /// Where the outputs are.
    #[serde(skip)]
    pub out: PathBuf,
}

/// Loads the source, applies the overrides and the seed, and validates.
pub fn resolve(options: &RunOptions) -> Result<(Source, Config)> {
    let source = Source::parse(&options.source);
    let mut table = source.load()?;
    for assignment in &options.sets {
        set(&mut table, assignment)?;
    }
    let mut config = Config::from_table(table)?;
    if let Some(seed) = options.seed {
        config.seed = seed;
    }
    config.dimension()?;
    Ok((source, config))
}

/// Runs one configuration and writes its outputs.
pub fn run(options: &RunOptions) -> Result<Summary> {
    let (source, config) = resolve(options)?;
    let out = options
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(source.name()));
    match config.dimension()? {
        1 => run_in::<1>(source, config, out),
        2 => run_in::<2>(source, config, out),
        3 => run_in::<3>(source, config, out),
        d => bail!("world.shape: {d}-dimensional worlds are not supported (1, 2 or 3 axes)"),
    }
}

fn run_in<const D: usize>(source: Source, config: Config, out: PathBuf) -> Result<Summary> {
    let clock = Instant::now();
    let world = World::new(config.world_spec::<D>()?, config.seed, 0)?;
    let plan = world.plan()?;
    let mut scenes = SceneBuffer::new(&world);
    let first = scenes.render(&plan[0]).clone();
    let salient = world.sensor().salient_map(&first, world.saliency());
    let memory_size = salient.iter().filter(|&&s| s).count();
    if memory_size == 0 {
        bail!(
            "the first scene has no salient position: lower saliency.threshold (now {})",
            config.saliency.threshold
        );
    }
    let mut timing = Timing {
        world: clock.elapsed().as_secs_f64(),
        ..Timing::default()
    };

    let clock = Instant::now();
    std::fs::create_dir_all(&out)
        .map_err(|e| anyhow::anyhow!("cannot create {}: {e}", out.display()))?;
    write_npy(
        &out.join("scene.npy"),
        &ArrayD::from_shape_vec(IxDyn(&first.shape()), first.values().to_vec())?,
    )?;
    write_npy(
        &out.join("salient.npy"),
        &ArrayD::from_shape_vec(IxDyn(&world.sensor().motor_shape()), salient)?,
    )?;
    timing.output = clock.elapsed().as_secs_f64();
    let summary = Summary {
        version: env!("CARGO_PKG_VERSION"),
        source: source.name(),
        seed: config.seed,
        config,
        memory_size,
        timing,
        out,
    };
    // The summary is written last: its presence marks a complete output.
    write_json(&summary.out.join("summary.json"), &summary)?;
    Ok(summary)
}

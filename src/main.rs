//! The `umwelt` command line.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};
use umwelt::config::{Config, PRESETS};
use umwelt::explore::Algorithm;
use umwelt::run::{RunOptions, run};

/// Sensorimotor object discovery (Laflaquière & Hemion, ICDL 2015): a naive agent
/// explores simulated worlds and discovers objects as networks of transitions
/// that stay valid from scene to scene.
#[derive(Parser)]
#[command(version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Runs one agent on a preset or a TOML config and writes its outputs to DIR.
    Run {
        /// A preset name (see `umwelt presets`) or a FILE.toml.
        config: String,
        /// Seed of every random stream (default: the config's `seed`).
        #[arg(long)]
        seed: Option<u64>,
        /// Output directory (default: out/<preset or file stem>).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Worker threads (default: one per core).
        #[arg(long, value_name = "N")]
        threads: Option<usize>,
        /// Overrides a config key, e.g. --set scenes.p_env=0.1 or --set sensor.shape=[5].
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// Validity implementation: the fast offset cliques or the paper's literal checking.
        #[arg(long, value_enum, default_value_t = AlgorithmArg::Fast)]
        algorithm: AlgorithmArg,
    },
    /// Lists the built-in presets.
    Presets,
}

#[derive(Clone, Copy, ValueEnum)]
enum AlgorithmArg {
    Fast,
    Literal,
}

fn threads(n: Option<usize>) -> anyhow::Result<()> {
    if let Some(n) = n {
        if n == 0 {
            anyhow::bail!("--threads must be at least 1");
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()?;
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run {
            config,
            seed,
            out,
            threads: n,
            sets,
            algorithm,
        } => threads(n).and_then(|()| {
            let summary = run(&RunOptions {
                source: config,
                seed,
                out,
                sets,
                algorithm: match algorithm {
                    AlgorithmArg::Fast => Algorithm::Fast,
                    AlgorithmArg::Literal => Algorithm::Literal,
                },
                progress: true,
            })?;
            let blocks = &summary.metrics;
            let fmt = |b: Option<f64>| b.map_or("-".into(), |b| format!("{b:.3}"));
            println!(
                "{}: {} entries over {} scenes; object blocks [{}], background {}; outputs in {}",
                summary.source,
                summary.memory_size,
                summary.scenes,
                blocks
                    .object_blocks
                    .iter()
                    .map(|&b| fmt(b))
                    .collect::<Vec<_>>()
                    .join(", "),
                fmt(blocks.background_block),
                summary.out.display()
            );
            Ok(())
        }),
        Command::Presets => PRESETS.iter().try_for_each(|(name, text)| {
            let config = Config::from_table(text.parse()?)?;
            println!("{name:<14} {}", config.description);
            Ok(())
        }),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", format!("{e:#}").replace('\n', " "));
            ExitCode::from(2)
        }
    }
}

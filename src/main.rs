//! The `umwelt` command line.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand, ValueEnum};
use umwelt::config::{Config, PRESETS};
use umwelt::error::{AtRunTime, classified, exit_code, one_line};
use umwelt::explore::Algorithm;
use umwelt::output::{StagedDir, check_replaceable, write_counts, write_npy};
use umwelt::run::{RunOptions, Summary};
use umwelt::study::{RecordAgents, StudyOptions, merge};

/// mimalloc keeps freed pages for reuse: every agent allocates and frees
/// matrices of about a megabyte, which glibc's allocator returns to the system
/// and faults back in (84 k page faults and 13 % of a 64-agent sim2 study).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// Sensorimotor object discovery (Laflaquière & Hemion, ICDL 2015): a naive agent
/// explores simulated worlds and discovers objects as networks of transitions
/// that stay valid from scene to scene.
#[derive(Parser)]
#[command(
    version,
    about,
    long_about = None,
    after_help = "Exit codes: 0 success; 1 a failure at run time (an output that cannot be written, a log \
that cannot be finished, a replay whose counts disagree); 2 bad input (arguments, configs, paths, a run \
over its memory budget, a damaged or foreign log). Errors are one line on stderr."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Arguments that `run` and `study` share.
#[derive(Args)]
struct Common {
    /// Seed of every random stream, 0 to 2^63 − 1 like a TOML integer (default: the
    /// config's `seed`).
    #[arg(long, value_parser = clap::value_parser!(u64).range(..=i64::MAX as u64))]
    seed: Option<u64>,
    /// Worker threads (default: one per core; at most four per core).
    #[arg(long, value_name = "N", value_parser = parse_threads)]
    threads: Option<usize>,
    /// Overrides a config key, e.g. --set scenes.p_env=0.1 or --set sensor.shape=[5].
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// The memory the run may use, e.g. 4G or 512M (default: what the system has
    /// available); a run estimated above it is refused before it allocates.
    #[arg(long, value_name = "SIZE", value_parser = parse_memory)]
    max_memory: Option<u64>,
    /// Writes a Chrome trace (Perfetto, chrome://tracing): a span per stage and per
    /// parallel batch or agent, one track per thread. Under MPI, rank R > 0 writes
    /// FILE.rank-R.json.
    #[arg(long, value_name = "FILE.json")]
    trace: Option<PathBuf>,
}

#[derive(Subcommand)]
enum Command {
    /// Runs one agent per config (a preset or a TOML file): explores, clusters C and writes
    /// summary.json, the .npy matrices and figures/*.png. Under mpirun (a build with
    /// --features mpi) the ranks share each run's scenes and rank 0 writes the outputs.
    Run {
        /// Presets (see `umwelt presets`) or FILE.toml, e.g. `sim1 sim1-changing sim2`.
        #[arg(required = true, value_name = "PRESET|FILE.toml")]
        configs: Vec<String>,
        /// Output directory (default: out/<preset or file stem>), replaced whole when the
        /// run is complete; with several configs, each writes to DIR/<preset or file stem>.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        #[command(flatten)]
        common: Common,
        /// Number of clusters, or `auto` for the largest eigengap (default: the config's cluster.k).
        #[arg(long, value_name = "N|auto")]
        k: Option<String>,
        /// Validity implementation: the fast offset cliques or the paper's literal checking.
        #[arg(long, value_enum, default_value_t = AlgorithmArg::Fast)]
        algorithm: AlgorithmArg,
        /// Records every scene and every triplet's outcome to an MCAP log (one config only);
        /// `--set record.images=false` leaves out the scenes' Foxglove images (a lean log).
        #[arg(long, value_name = "FILE.mcap")]
        record: Option<PathBuf>,
        /// Prints a table of seconds, share and throughput per stage (world, scan, match,
        /// count, merge, cluster, record, output) after each run.
        #[arg(long)]
        profile: bool,
    },
    /// Replays an MCAP log: rebuilds the counts and C from the logged outcomes, re-derives
    /// them by re-running the explorer on the logged scenes and memory, and checks both
    /// against the logged counts; writes counts.npy and, below 5000 entries, C.npy. Exit 0 when all three agree.
    Replay {
        /// The log, from `umwelt run --record FILE.mcap`.
        #[arg(value_name = "FILE.mcap")]
        log: PathBuf,
        /// Output directory (default: out/replay-<file stem>).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
    },
    /// Runs a Monte Carlo study: N agents per sweep point (the Cartesian product of the
    /// sweeps), writing runs.csv (a row per agent), summary.csv (mean, std, 95 % interval per
    /// point and metric) and figures/*.png. Resumable and shardable; under mpirun (a build
    /// with --features mpi) the ranks share the agents and rank 0 writes the outputs.
    Study {
        /// A preset name or a FILE.toml.
        #[arg(value_name = "PRESET|FILE.toml")]
        config: String,
        /// Agents per sweep point (a study holds at most 10 000 000 agents).
        #[arg(long, value_name = "N")]
        agents: usize,
        /// Sweeps a key over values, e.g. --sweep scenes.p_env=0,0.05,0.1 (repeatable, each
        /// key once).
        #[arg(long = "sweep", value_name = "KEY=V1,V2,...")]
        sweeps: Vec<String>,
        /// Output directory (default: out/study-<preset or file stem>).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        #[command(flatten)]
        common: Common,
        /// Runs only part I of N (0-based); combine the parts with `umwelt merge`.
        #[arg(long, value_name = "I/N", value_parser = parse_shard)]
        shard: Option<(usize, usize)>,
        /// Continues the study in DIR from the blocks already on disk.
        #[arg(long)]
        resume: bool,
        /// Records the selected agents' runs as MCAP logs in DIR, one per agent:
        /// point-PPPP-agent-AAAAAA.mcap (replay each with `umwelt replay`); lean logs,
        /// without the scenes' Foxglove images, with `--set record.images=false`.
        #[arg(long, value_name = "DIR")]
        record: Option<PathBuf>,
        /// Which agents of each sweep point --record logs: all, the first N, or a list
        /// such as 0,5,7.
        #[arg(long, value_name = "all|N|LIST", default_value = "all", value_parser = parse_record_agents, requires = "record")]
        record_agents: RecordAgents,
    },
    /// Combines the shards of a study (their output directories) into the files one run writes.
    Merge {
        /// The shards' output directories.
        #[arg(required = true, value_name = "DIR")]
        dirs: Vec<PathBuf>,
        /// Where to write runs.csv, summary.csv and figures/ (default: the first DIR): one of
        /// the DIRs, a new directory, or one holding the same study.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
    },
    /// Lists the built-in presets.
    Presets,
}

fn parse_shard(text: &str) -> Result<(usize, usize), String> {
    let parse = || -> Option<(usize, usize)> {
        let (i, n) = text.split_once('/')?;
        let (i, n) = (i.trim().parse().ok()?, n.trim().parse().ok()?);
        (n > 0 && i < n).then_some((i, n))
    };
    parse().ok_or_else(|| format!("`{text}` is not I/N with 0 ≤ I < N"))
}

/// The most worker threads: four per logical core.
fn max_threads() -> usize {
    4 * std::thread::available_parallelism().map_or(1, usize::from)
}

fn parse_threads(text: &str) -> Result<usize, String> {
    let max = max_threads();
    match text.trim().parse::<usize>() {
        Ok(n) if (1..=max).contains(&n) => Ok(n),
        _ => Err(format!(
            "expected 1 to {max} threads (four per core of this machine)"
        )),
    }
}

fn parse_record_agents(text: &str) -> Result<RecordAgents, String> {
    RecordAgents::parse(text).map_err(|e| e.to_string())
}

fn parse_memory(text: &str) -> Result<u64, String> {
    umwelt::budget::parse_size(text).map_err(|e| e.to_string())
}

#[derive(Clone, Copy, ValueEnum)]
enum AlgorithmArg {
    Fast,
    Literal,
}

/// Sets the worker threads and starts the trace, if asked for: the trace is
/// written when the guard returned drops.
fn start(common: &Common) -> anyhow::Result<Option<umwelt::profile::FlushGuard>> {
    if let Some(n) = common.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .at_run_time()?;
    }
    let trace = match umwelt::mpi::rank() {
        0 => common.trace.clone(),
        rank => common
            .trace
            .as_ref()
            .map(|t| t.with_extension(format!("rank-{rank}.json"))),
    };
    trace.as_deref().map(umwelt::profile::trace).transpose()
}

/// A few lines for a person: what was found and where the files are.
fn report(summary: &Summary) {
    let m = &summary.findings.metrics;
    let fmt = |b: Option<f64>| b.map_or("-".into(), |b| format!("{b:.3}"));
    let objects: Vec<String> = m.blocks.object_blocks.iter().map(|&b| fmt(b)).collect();
    println!(
        "{}: {} memory entries over {} scenes, k = {} clusters, ARI {:.3}, objects recovered {}/{}",
        summary.source,
        summary.findings.memory_size,
        summary.findings.scenes,
        summary.findings.k,
        m.ari,
        m.objects_recovered,
        objects.len()
    );
    println!(
        "  mean C: objects [{}], background {}; outputs in {} (figures/ for the panels)",
        objects.join(", "),
        fmt(m.blocks.background_block),
        summary.out.display()
    );
    if let Some(log) = &summary.record {
        println!(
            "  log: {} ({} bytes, {:.0} bytes per scene)",
            log.path.display(),
            log.bytes,
            log.bytes_per_scene()
        );
    }
}

/// `umwelt replay`: checks a log and writes the counts it rebuilt.
fn replay_log(log: &std::path::Path, out: Option<PathBuf>) -> anyhow::Result<()> {
    let stem = log
        .file_stem()
        .map_or("log".into(), |s| s.to_string_lossy().into_owned());
    let out = out.unwrap_or_else(|| PathBuf::from("out").join(format!("replay-{stem}")));
    let owns = |name: &str| matches!(name, "counts.npy" | "C.npy");
    check_replaceable(&out, owns)?;
    let replayed = umwelt_record::replay(log).map_err(|e| {
        let bad_input = e.is_bad_input();
        // A read error names the log; damage is named here.
        let text = match e {
            umwelt_record::ReplayError::Read { .. } => e.to_string(),
            _ => format!("{}: {e}", log.display()),
        };
        classified(anyhow::anyhow!(text), bad_input)
    })?;
    let staged = StagedDir::new(&out, owns)?;
    write_counts(
        &staged.path().join("counts.npy"),
        replayed.from_outcomes.valid(),
    )?;
    // As a run: C.npy, which follows from the counts, below `LARGE` entries only.
    let with_c = replayed.memory_size < umwelt::agent::LARGE;
    if with_c {
        write_npy(
            &staged.path().join("C.npy"),
            &replayed.from_outcomes.probability(),
        )?;
    }
    staged.commit()?;
    let same = |a: &umwelt::explore::Counts| {
        if a == &replayed.logged {
            "equal"
        } else {
            "DIFFERENT"
        }
    };
    println!(
        "{}: {}D world, {} entries, {} scenes; counts from outcomes {}, re-derived {} (to the logged counts); counts.npy{} in {}",
        log.display(),
        replayed.dimension,
        replayed.memory_size,
        replayed.scenes,
        same(&replayed.from_outcomes),
        same(&replayed.rederived),
        if with_c { " and C.npy" } else { "" },
        out.display()
    );
    if !replayed.agrees() {
        return Err(anyhow::anyhow!(
            "{}: the logged counts disagree with the logged outcomes or scenes",
            log.display()
        ))
        .at_run_time();
    }
    Ok(())
}

/// A command-line error on one line: clap's message without its usage block,
/// its lines joined.
fn usage_line(error: &clap::Error) -> String {
    let text = error.render().to_string();
    let text = text.split("\nUsage:").next().unwrap_or(&text);
    let text = text.split("\nFor more information").next().unwrap_or(text);
    let lines: Vec<&str> = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect();
    let text = lines.join(" ");
    text.strip_prefix("error: ").unwrap_or(&text).to_string()
}

/// Refuses configs that would write to the same directory.
fn distinct_outputs(configs: &[String]) -> anyhow::Result<()> {
    let names: Vec<String> = configs
        .iter()
        .map(|c| umwelt::config::Source::parse(c).name())
        .collect();
    for (i, name) in names.iter().enumerate() {
        if let Some(j) = names[..i].iter().position(|n| n == name) {
            anyhow::bail!(
                "{} and {} would both write to the outputs named {name}: run them separately with their own --out",
                configs[j],
                configs[i]
            );
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    // Under an MPI launcher every rank runs this; rank 0 alone speaks. MPI is
    // finalised when the session drops, after everything else.
    let _mpi = match umwelt::mpi::init() {
        Ok(session) => session,
        Err(e) => {
            eprintln!("error: {}", one_line(&e));
            return ExitCode::from(exit_code(&e));
        }
    };
    let root = umwelt::mpi::rank() == 0;
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => {
            // --help and --version
            if root {
                print!("{}", e.render());
            }
            return ExitCode::SUCCESS;
        }
        Err(e) => {
            umwelt::mpi::ending(2);
            if root {
                eprintln!("error: {}", usage_line(&e));
            }
            return ExitCode::from(2);
        }
    };
    if !root && !matches!(cli.command, Command::Run { .. } | Command::Study { .. }) {
        return ExitCode::SUCCESS; // only run and study share their work over the ranks
    }
    let result = match cli.command {
        Command::Run {
            configs,
            out,
            common,
            k,
            algorithm,
            record,
            profile,
        } => start(&common).and_then(|_trace| {
            let mut sets = common.sets;
            sets.extend(k.map(|k| format!("cluster.k={k}")));
            let several = configs.len() > 1;
            if several && record.is_some() {
                anyhow::bail!("--record takes one config: a log records one run");
            }
            if record.is_some() && umwelt::mpi::size() > 1 {
                anyhow::bail!(
                    "--record under MPI: a log is written by one process (record without mpirun)"
                );
            }
            distinct_outputs(&configs)?;
            for source in configs {
                let out = match (&out, several) {
                    (Some(dir), true) => {
                        Some(dir.join(umwelt::config::Source::parse(&source).name()))
                    }
                    (dir, _) => dir.clone(),
                };
                let summary = umwelt::mpi::run(&RunOptions {
                    source,
                    seed: common.seed,
                    out,
                    sets: sets.clone(),
                    algorithm: match algorithm {
                        AlgorithmArg::Fast => Algorithm::Fast,
                        AlgorithmArg::Literal => Algorithm::Literal,
                    },
                    progress: true,
                    record: record.clone(),
                    max_memory: common.max_memory,
                })?;
                let Some(summary) = summary else {
                    continue; // another rank's share: rank 0 reports
                };
                report(&summary);
                if profile {
                    let transitions = summary.findings.memory_size * summary.findings.memory_size;
                    println!("{}", summary.timing.table(summary.findings.scenes, transitions));
                }
            }
            Ok(())
        }),
        Command::Replay { log, out } => replay_log(&log, out),
        Command::Study {
            config,
            agents,
            sweeps,
            out,
            common,
            shard,
            resume,
            record,
            record_agents,
        } => start(&common).and_then(|_trace| {
            let done = umwelt::mpi::study(&StudyOptions {
                source: config,
                agents,
                sweeps,
                sets: common.sets,
                seed: common.seed,
                out,
                shard,
                resume,
                progress: true,
                record,
                record_agents,
                max_memory: common.max_memory,
            })?;
            let Some(done) = done else {
                return Ok(()); // another rank's share: rank 0 reports
            };
            if let Some(g) = &done.gathered {
                println!(
                    "MPI: {} ranks; rank 0 received {} bytes of blocks from the others in {:.3} s",
                    g.ranks, g.bytes, g.seconds
                );
            }
            match shard {
                Some((i, n)) if n > 1 => println!(
                    "shard {i}/{n}: {} agents computed; outputs in {} (combine the shards with umwelt merge)",
                    done.computed,
                    done.out.display()
                ),
                _ => println!(
                    "{} agents ({} computed now); runs.csv, summary.csv and figures/ in {}",
                    done.rows,
                    done.computed,
                    done.out.display()
                ),
            }
            Ok(())
        }),
        Command::Merge { dirs, out } => {
            let out = out.unwrap_or_else(|| dirs[0].clone());
            merge(&dirs, &out).map(|rows| println!("{rows} agents merged into {}", out.display()))
        }
        Command::Presets => {
            let width = PRESETS.iter().map(|(name, _)| name.len()).max().unwrap_or(0);
            PRESETS.iter().try_for_each(|(name, text)| {
                let config = Config::from_table(text.parse()?)?;
                println!("{name:<width$} {}", config.description);
                Ok(())
            })
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let code = exit_code(&e);
            umwelt::mpi::ending(code);
            if root {
                eprintln!("error: {}", one_line(&e));
            }
            ExitCode::from(code)
        }
    }
}

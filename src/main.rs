//! The `ridesweep` command line: run, check, list and inspect parameter studies.
//!
//! Errors are `anyhow` here only; [`exit_code`] maps them to the documented exit codes in one
//! place.

mod tables;

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::{Args, Parser, Subcommand};
use ridesweep_study::output::OutputError;
use ridesweep_study::progress::{ProgressMode, human_duration};
use ridesweep_study::runner::{Faults, RunOptions, RunnerError, calibrate, run_study, thread_pool};
use ridesweep_study::shard::{Shard, ShardError};
use ridesweep_study::{Study, StudyError};

const EXIT_CODES: &str = "\
Exit codes:
  0  success
  1  some runs failed (their rows say why in `status`), results outside the published
     tolerance (compare), or results incomplete (status)
  2  bad study file or bad usage
  3  the output directory holds conflicting results (another study, or this one without
     --resume or --force), or --resume was refused because the study changed
  4  I/O error (cannot read or write files)";

const ABOUT: &str = "Batch parameter studies of a 7-DOF truck ride model with wheel lift-off";

/// The command line.
#[derive(Debug, Parser)]
#[command(name = "ridesweep", version, about = ABOUT, long_about = None, after_long_help = EXIT_CODES)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Runs a study and writes its summary table to Parquet parts
    #[command(after_long_help = RUN_HELP)]
    Run(RunArgs),
    /// Validates a study, prints its runs and axes, and estimates its wall time
    Check {
        /// The study file
        study: PathBuf,
        /// Worker threads for the calibration (default: all cores)
        #[arg(long)]
        threads: Option<usize>,
        /// Runs timed for the estimate
        #[arg(long, default_value_t = 20)]
        calibration_runs: usize,
    },
    /// Prints the expanded runs as a table: run_id and axis values
    List {
        /// The study file
        study: PathBuf,
        /// Print at most N runs (0: all)
        #[arg(long, default_value_t = 100)]
        limit: u64,
    },
    /// Prints the JSON Schema of study files
    Schema,
    /// Prints the modes of a vehicle: the GAZ-66, or the base vehicle of a study
    Modes {
        /// A study file whose vehicle (that of run 0) to analyse
        study: Option<PathBuf>,
    },
    /// Compares a result of the published sine study with the published T_LC table
    Compare {
        /// The output directory of `ridesweep run studies/paper-sine.json`
        dir: PathBuf,
    },
    /// Reports done, failed and missing runs of an output directory, across all shards
    Status {
        /// The output directory
        dir: PathBuf,
    },
}

const RUN_HELP: &str = "\
Output: DIR/summary/part-NNNNN.parquet (one row per run, part NNNNN holds runs
NNNNN*rows_per_part ..), DIR/manifest.json (or manifest-shard-K-of-N.json).

Each part is written under a temporary name, synced and renamed, so a part exists
completely or not at all. After a crash or kill, `--resume` keeps the committed parts,
removes temporary files and computes the rest: the dataset ends with exactly the rows
of an uninterrupted run.

Without --resume, a directory that already holds results of this study is refused;
one that holds results of another study is refused unless --force, which deletes them.
--resume with a changed study file is refused, naming what changed.

Sharding: --shard K/N runs the parts whose index modulo N is K; N shards writing into
one directory form one dataset. --shard auto reads RIDESWEEP_SHARD=K/N, or a Slurm array
(SLURM_ARRAY_TASK_ID, SLURM_ARRAY_TASK_COUNT, SLURM_ARRAY_TASK_MIN), or a Kubernetes
Indexed Job (JOB_COMPLETION_INDEX, with RIDESWEEP_SHARD_COUNT set to the completions).";

#[derive(Debug, Args)]
struct RunArgs {
    /// The study file
    study: PathBuf,
    /// Output directory (default: results/<name>/)
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads (default: all cores)
    #[arg(long)]
    threads: Option<usize>,
    /// Finish the results already in the output directory
    #[arg(long)]
    resume: bool,
    /// Delete conflicting results in the output directory and start over
    #[arg(long)]
    force: bool,
    /// Run only shard K of N (K/N, 0-based), or `auto` to read it from the environment
    #[arg(long, value_name = "K/N|auto")]
    shard: Option<String>,
    /// No progress and no final line
    #[arg(long, short)]
    quiet: bool,
    /// Runs per Parquet part (default 10000; a resumed sweep keeps its part size)
    #[arg(long, value_name = "N")]
    rows_per_part: Option<u64>,
    /// Inject failures into runs, e.g. `fail:3,panic:5` (for testing)
    #[arg(long, hide = true)]
    inject_faults: Option<String>,
}

/// The documented exit codes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Exit {
    Ok = 0,
    Failed = 1,
    Usage = 2,
    Conflict = 3,
    Io = 4,
}

/// Maps an error to its exit code: the one place that does.
fn exit_code(err: &anyhow::Error) -> Exit {
    for cause in err.chain() {
        if let Some(e) = cause.downcast_ref::<RunnerError>() {
            return match e {
                RunnerError::Study(_) | RunnerError::Zero { .. } => Exit::Usage,
                RunnerError::Output(o) => output_exit(o),
                RunnerError::ThreadPool(_) => Exit::Io,
                RunnerError::AlreadyThere { .. }
                | RunnerError::OtherStudy { .. }
                | RunnerError::StudyChanged { .. }
                | RunnerError::RowsPerPart { .. }
                | RunnerError::ForeignPart { .. } => Exit::Conflict,
            };
        }
        if cause.downcast_ref::<StudyError>().is_some()
            || cause.downcast_ref::<ShardError>().is_some()
        {
            return Exit::Usage;
        }
        if cause.downcast_ref::<UsageError>().is_some() {
            return Exit::Usage;
        }
        if let Some(o) = cause.downcast_ref::<OutputError>() {
            return output_exit(o);
        }
        if cause.downcast_ref::<std::io::Error>().is_some() {
            return Exit::Io;
        }
    }
    Exit::Io
}

fn output_exit(e: &OutputError) -> Exit {
    match e {
        OutputError::NotAPart { .. } | OutputError::NotAManifest { .. } => Exit::Conflict,
        OutputError::Io { .. } | OutputError::Parquet { .. } | OutputError::Arrow { .. } => {
            Exit::Io
        }
    }
}

/// A usage error raised by the command line itself (exit code 2).
#[derive(Debug)]
pub struct UsageError(pub String);

impl std::fmt::Display for UsageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for UsageError {}

/// Panics inside runs are caught by the runner and recorded in the run's `status`: print one
/// line for those instead of a backtrace, and keep the default hook for everything else.
fn install_panic_hook() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let worker = std::thread::current()
            .name()
            .is_some_and(|n| n.starts_with("ridesweep-worker"));
        if worker {
            let at = info
                .location()
                .map_or_else(String::new, |l| format!(" at {}:{}", l.file(), l.line()));
            eprintln!(
                "ridesweep: a run panicked{at}; it is recorded as failed and the sweep goes on"
            );
        } else {
            default(info);
        }
    }));
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    install_panic_hook();
    match dispatch(cli.command) {
        Ok(code) => ExitCode::from(code as u8),
        Err(err) => {
            if tables::is_broken_pipe(&err) {
                return ExitCode::SUCCESS;
            }
            // The typed errors already include their causes; print each cause only once.
            let mut msg = err.to_string();
            for cause in err.chain().skip(1) {
                let c = cause.to_string();
                if !msg.contains(&c) {
                    msg.push_str(": ");
                    msg.push_str(&c);
                }
            }
            eprintln!("error: {msg}");
            ExitCode::from(exit_code(&err) as u8)
        }
    }
}

fn dispatch(command: Command) -> Result<Exit> {
    match command {
        Command::Run(args) => run(args),
        Command::Check {
            study,
            threads,
            calibration_runs,
        } => check(&study, threads, calibration_runs),
        Command::List { study, limit } => tables::list(&Study::load(&study)?, limit),
        Command::Schema => {
            let text = serde_json::to_string_pretty(&ridesweep_study::json_schema())?;
            tables::print_lines(std::iter::once(text))
        }
        Command::Modes { study } => tables::modes(study.as_deref()),
        Command::Compare { dir } => tables::compare(&dir),
        Command::Status { dir } => tables::status(&dir),
    }
}

/// `results/<name>` with anything but `[A-Za-z0-9._-]` in the name replaced by `_`.
fn default_out_dir(name: &str) -> PathBuf {
    let safe: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "._-".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    let safe = if safe.is_empty() || safe.chars().all(|c| c == '.') {
        "unnamed".to_owned()
    } else {
        safe
    };
    PathBuf::from("results").join(safe)
}

fn run(args: RunArgs) -> Result<Exit> {
    let study = Study::load(&args.study)?;
    let shard = match args.shard.as_deref() {
        None => Shard::ALL,
        Some("auto") => Shard::from_env()?,
        Some(s) => s.parse()?,
    };
    let faults = match args.inject_faults.as_deref() {
        None => Faults::default(),
        Some(s) => Faults::parse(s).ok_or_else(|| {
            UsageError(format!(
                "invalid --inject-faults `{s}`: expected e.g. fail:3,panic:5"
            ))
        })?,
    };
    let opts = RunOptions {
        out_dir: args.out.unwrap_or_else(|| default_out_dir(&study.name)),
        threads: args.threads,
        resume: args.resume,
        force: args.force,
        shard,
        rows_per_part: args.rows_per_part,
        progress: ProgressMode::detect(args.quiet),
        faults,
    };
    let r = run_study(&study, &opts)?;
    if !args.quiet {
        let share = if r.shard.is_all() {
            String::new()
        } else {
            format!(" (shard {})", r.shard)
        };
        let rate = if r.wall_s > 0.0 {
            r.computed as f64 / r.wall_s
        } else {
            0.0
        };
        let threads = if r.threads == 1 { "thread" } else { "threads" };
        let resumed = if r.skipped > 0 {
            format!(", {} already committed", r.skipped)
        } else {
            String::new()
        };
        eprintln!(
            "ridesweep: {} runs{share}: {} ok, {} failed; computed {} in {}, {rate:.1} runs/s on {} {threads}{resumed}; results in {}",
            r.share_runs,
            r.ok,
            r.failed,
            r.computed,
            human_duration(r.wall_s),
            r.threads,
            r.out_dir.display()
        );
        if r.failed > 0 {
            let runs = if r.failed == 1 { "run" } else { "runs" };
            eprintln!(
                "ridesweep: {} {runs} failed; their `status` column says why",
                r.failed
            );
        }
    }
    Ok(if r.failed > 0 { Exit::Failed } else { Exit::Ok })
}

fn check(path: &std::path::Path, threads: Option<usize>, calibration_runs: usize) -> Result<Exit> {
    let study = Study::load(path)?;
    let pool = thread_pool(threads)?;
    let mut lines = vec![format!("study: {} ({})", study.name, study.path.display())];
    if let Some(d) = &study.description {
        lines.push(format!("  {d}"));
    }
    lines.push(format!("hash: {}", study.hash));
    lines.push(format!("runs: {}", study.run_count()));
    let stats = ridesweep_study::runner::axis_stats(&study, &pool)?;
    if stats.is_empty() {
        lines.push("axes: none (one run: the base)".to_owned());
    } else {
        lines.push("axes:".to_owned());
        let width = stats.iter().map(|s| s.path.len()).max().unwrap_or(0);
        for (s, unit) in stats.iter().zip(study.axis_units()) {
            let unit = if unit.is_empty() {
                String::new()
            } else {
                format!(" [{unit}]")
            };
            let runs = if s.runs == study.run_count() {
                String::new()
            } else {
                format!(", set in {} runs", s.runs)
            };
            lines.push(format!(
                "  {:width$}  {} values from {} to {}{unit}{runs}",
                s.path,
                s.distinct,
                tables::num(s.min),
                tables::num(s.max)
            ));
        }
    }
    let cal = calibrate(&study, &pool, calibration_runs);
    let failed = if cal.failed > 0 {
        format!(", {} of them failed", cal.failed)
    } else {
        String::new()
    };
    lines.push(format!(
        "estimated wall time: {} on {} threads ({} calibration runs, {} per run{failed})",
        human_duration(cal.estimated_wall_s),
        cal.threads,
        cal.runs,
        human_duration(cal.mean_run_s)
    ));
    tables::print_lines(lines)
}

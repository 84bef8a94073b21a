//! The `ridesweep` command line: run, check, list and inspect parameter studies.
//!
//! Errors are `anyhow` here only; [`exit_code`] maps them to the documented exit codes in one
//! place.

mod overrides;
mod tables;
mod vehicle;

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::{Args, Parser, Subcommand};
use ridesweep_study::manifest::Manifest;
use ridesweep_study::output::OutputError;
use ridesweep_study::plot::{PlotError, Summary, road_description, short};
use ridesweep_study::progress::{ProgressMode, human_duration};
use ridesweep_study::runner::{Faults, RunOptions, RunnerError, calibrate, run_study, thread_pool};
use ridesweep_study::shard::{Shard, ShardError};
use ridesweep_study::timeseries::{TimeSeriesError, TimeSeriesOutputs};
use ridesweep_study::{Study, StudyError};

const EXIT_CODES: &str = "\
Exit codes:
  0  success
  1  some runs failed (their rows say why in `status`), results outside the published
     tolerance (compare), or results incomplete (status)
  2  bad study file or bad usage
  3  the output directory holds conflicting results (another study, or this one without
     --resume or --force), --resume was refused because the study changed, or another
     process is writing the same shard (its lock file .lock-shard-K-of-N names it)
  4  I/O error (cannot read or write files)
  130  run: stopped by SIGINT (Ctrl-C) after committing the finished parts; --resume goes on
  143  run: stopped by SIGTERM (e.g. Slurm's time limit or preemption), likewise";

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
    /// Sobol' indices or Morris statistics of a finished sobol/morris design, written to
    /// DIR/sensitivity/ and printed
    Analyze {
        /// The result directory
        dir: PathBuf,
        /// Output columns, comma separated (default: every t_lc, r_max, dyn_load_rms,
        /// body_accel_rms column and the ride metrics present)
        #[arg(long, value_delimiter = ',', value_name = "COL,...")]
        outputs: Option<Vec<String>>,
        /// Bootstrap resamples of the confidence half-widths
        #[arg(long, default_value_t = 1000)]
        resamples: u64,
        /// Confidence level of the half-widths
        #[arg(long, default_value_t = 0.95)]
        confidence: f64,
        /// Seed of the bootstrap
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
    /// Runs a study and writes its summary table to Parquet parts
    #[command(after_long_help = RUN_HELP)]
    Run(RunArgs),
    /// Validates a study, prints its runs and axes, and estimates its wall time
    Check {
        /// The study file
        study: PathBuf,
        #[command(flatten)]
        set: overrides::SetArgs,
        /// Worker threads for the calibration (default: all cores)
        #[arg(long)]
        threads: Option<usize>,
        /// Runs timed for the estimate
        #[arg(long, default_value_t = 20)]
        calibration_runs: usize,
        /// Also simulate N sampled runs at their setting and at a tight one (as `run --audit
        /// N` would) and print the worst T_LC difference; writes nothing
        #[arg(long, value_name = "N")]
        audit: Option<usize>,
    },
    /// Prints the expanded runs as a table: run_id and axis values
    List {
        /// The study file
        study: PathBuf,
        #[command(flatten)]
        set: overrides::SetArgs,
        /// Print at most N runs (0: all)
        #[arg(long, default_value_t = 100)]
        limit: u64,
    },
    /// Prints the JSON Schema of study files
    Schema,
    /// Shows vehicles: `vehicle show [FILE|PRESET]` prints the parameters with units
    Vehicle {
        #[command(subcommand)]
        command: vehicle::VehicleCommand,
    },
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
    /// Simulates one run of a study and writes its time series and plots
    #[command(after_long_help = SIMULATE_HELP)]
    Simulate(SimulateArgs),
    /// Draws T_LC plots (and critical-speed curves) of a result directory into DIR/plots/
    #[command(after_long_help = PLOT_HELP)]
    Plot {
        /// The output directory of `ridesweep run`
        dir: PathBuf,
    },
    /// Writes the HTML report of a result directory, DIR/report/index.html
    #[command(after_long_help = REPORT_HELP)]
    Report {
        /// The output directory of `ridesweep run`
        dir: PathBuf,
    },
}

const SIMULATE_HELP: &str = "\
Output (default results/<name>/simulate/run-N/):
  timeseries.parquet        one row per sample: t_s, every coordinate with its rate and
                            acceleration (z_b_m, z_b_m_per_s, z_b_m_per_s2, ...), rbar_j_n,
                            r_d_j_n, f_t_j_n, stroke_j_m and s_j for the wheels j = 1..4; units
                            in the Arrow field metadata, the located contact events in the
                            key-value metadata (ridesweep.events)
  reaction_forces.svg/.png  road reactions R_Dj(t) of the chosen wheels, flights shaded from
                            the located lift-off and touch-down times
  body.svg/.png             body bounce, pitch and roll
  strokes.svg/.png          suspension strokes of the four wheels

The run is simulated with the same solver settings as in a sweep, so its T_LC agrees with
the run's row in the summary table (to rounding: a sampled run integrates the flat lead-in
that a sweep skips).";

const PLOT_HELP: &str = "\
Output: DIR/plots/t_lc_curves.svg/.png (T_LC per wheel against the first swept axis, one
curve per value of the second) and DIR/plots/t_lc_heatmap.svg/.png (T_LC over the first two
axes). Further axes that take few values are held at the value of the first run. With
critical_speed blocks: DIR/plots/critical_speed.svg/.png from DIR/critical/ (per wheel, against
the block's first axis, one curve per value of its second).";

const REPORT_HELP: &str = "\
Output: DIR/report/index.html, one self-contained page (plots inlined, no script, nothing
fetched): run counts and failures by reason, the modal frequencies of the vehicle, the plots,
the road reactions of the runs with a time series, the runs with the longest loss of contact
and the study file. Draws DIR/plots/ on the way.";

#[derive(Debug, Args)]
struct SimulateArgs {
    /// The study file
    study: PathBuf,
    #[command(flatten)]
    set: overrides::SetArgs,
    /// The run to simulate (see `ridesweep list`); 0 is the first run, the base when the
    /// study sweeps nothing
    #[arg(long, default_value_t = 0)]
    run: u64,
    /// Output directory (default: results/<name>/simulate/run-N/)
    #[arg(long)]
    out: Option<PathBuf>,
    /// Sampling step of the time series [s]
    #[arg(long, value_name = "S", default_value_t = ridesweep_study::timeseries::DEFAULT_SAMPLE_DT_S)]
    sample_dt: f64,
    /// Wheels whose road reactions to plot: 1 front-left, 2 front-right, 3 rear-left,
    /// 4 rear-right
    #[arg(long, value_name = "LIST", default_value = "1,2,3,4")]
    wheels: String,
}

const RUN_HELP: &str = "\
Output: DIR/summary/part-NNNNN.parquet (one row per run, part NNNNN holds runs
NNNNN*rows_per_part ..), DIR/manifest.json (or manifest-shard-K-of-N.json).

Each part is written under a temporary name, synced and renamed, so a part exists
completely or not at all. Commits by time: when --commit-every-s seconds (default 60)
have passed since the last commit, the finished runs of the part under way are committed
as a piece, summary/part-NNNNN-rFIRST-nCOUNT.parquet (same protocol); when the part is
complete its pieces are compacted into part-NNNNN.parquet. A kill at any moment (even
SIGKILL) therefore loses at most about --commit-every-s seconds of computing. After a
crash or kill, `--resume` keeps the committed parts and pieces, removes temporary files
and computes only the missing runs: the dataset ends with exactly the rows of an
uninterrupted run, each run once.

Without --resume, a directory that already holds results of this study is refused;
one that holds results of another study is refused unless --force. --force deletes
everything ridesweep writes there (summary/, critical/, timeseries/, plots/, report/,
audit/, sensitivity/, manifests, lock files no process holds) and nothing else; with
--shard K/N beside other shards' results of the study, only this shard's share and the
plots, report and sensitivity indices drawn from the whole dataset.
--resume with a changed study file is refused, naming what changed (including the
order of the grid, zip and sample axes, which decides which run gets which run_id).

One writer per shard: a run holds an advisory lock on DIR/.lock-shard-K-of-N (pid, host,
start time inside); a second process on the same shard is refused with exit code 3. The
kernel releases the lock when the process ends in any way, so a killed run blocks nothing.

SIGINT and SIGTERM stop the sweep after the runs under way: the finished runs are
committed (those of the part under way as a piece), the manifest is written, the --resume
command is printed, and the exit code is 130 (SIGINT) or 143 (SIGTERM). A second signal
ends the process at once.

Sharding: --shard K/N runs the parts whose index modulo N is K; N shards writing into
one directory form one dataset. --shard auto reads RIDESWEEP_SHARD=K/N, or a Slurm array
(SLURM_ARRAY_TASK_ID, SLURM_ARRAY_TASK_COUNT, SLURM_ARRAY_TASK_MIN), or a Kubernetes
Indexed Job (JOB_COMPLETION_INDEX, with RIDESWEEP_SHARD_COUNT set to the completions).";

#[derive(Debug, Args)]
struct RunArgs {
    /// The study file
    study: PathBuf,
    #[command(flatten)]
    set: overrides::SetArgs,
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
    /// Runs per Parquet part (default 2000; a resumed sweep keeps its part size)
    #[arg(long, value_name = "N")]
    rows_per_part: Option<u64>,
    /// Also commit the finished runs of the part under way as a piece when this many seconds
    /// have passed since the last commit, so that a kill loses at most about this much
    /// computing
    #[arg(long, value_name = "S", default_value_t = 60.0)]
    commit_every_s: f64,
    /// Inject failures into runs, e.g. `fail:3,panic:5` (for testing)
    #[arg(long, hide = true)]
    inject_faults: Option<String>,
    /// Also write time series of selected runs to DIR/timeseries/run_id=N/, as the study's
    /// `outputs.time_series` would ask: '{"runs": [0, 5], "sample_dt_s": 0.001}' or
    /// '{"runs": {"every": 10}}'; overrides the study's
    #[arg(long, value_name = "JSON")]
    time_series: Option<String>,
    /// After the sweep, re-run N runs of this share (a seeded choice that holds the runs with
    /// the most contact events) at a tight solver setting (step min(0.5 ms, step/2), 8 nodes,
    /// 4x points per wavelength) into DIR/audit/, and record the worst T_LC difference in the
    /// manifest
    #[arg(long, value_name = "N")]
    audit: Option<u64>,
}

/// The documented exit codes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Exit {
    Ok = 0,
    Failed = 1,
    Usage = 2,
    Conflict = 3,
    Io = 4,
    Interrupted = 130,
    Terminated = 143,
}

const SIGINT: usize = signal_hook::consts::SIGINT as usize;

/// A flag that SIGINT and SIGTERM set to their number; a second signal ends the process at
/// once (with 130 or 143), for a user who does not want to wait for the runs under way.
fn stop_on_signals() -> Result<std::sync::Arc<std::sync::atomic::AtomicUsize>> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, AtomicUsize};
    let stop = Arc::new(AtomicUsize::new(0));
    let seen = Arc::new(AtomicBool::new(false));
    for (signal, code) in [(SIGINT, 130), (SIGTERM, 143)] {
        signal_hook::flag::register_conditional_shutdown(signal, code, Arc::clone(&seen))?;
        signal_hook::flag::register(signal, Arc::clone(&seen))?;
        signal_hook::flag::register_usize(signal, Arc::clone(&stop), signal as usize)?;
    }
    Ok(stop)
}

/// Maps an error to its exit code: the one place that does.
fn exit_code(err: &anyhow::Error) -> Exit {
    for cause in err.chain() {
        if let Some(e) = cause.downcast_ref::<RunnerError>() {
            return match e {
                RunnerError::Study(_) | RunnerError::Zero { .. } => Exit::Usage,
                RunnerError::Output(o) => output_exit(o),
                RunnerError::ThreadPool(_) => Exit::Io,
                RunnerError::Lock(ridesweep_study::lock::LockError::Held { .. }) => Exit::Conflict,
                RunnerError::Lock(_) => Exit::Io,
                RunnerError::AlreadyThere { .. }
                | RunnerError::OtherStudy { .. }
                | RunnerError::StudyChanged { .. }
                | RunnerError::RowsPerPart { .. }
                | RunnerError::ForeignPart { .. } => Exit::Conflict,
            };
        }
        // A study file that cannot be read is an I/O error, as documented.
        if let Some(StudyError::Read { .. } | StudyError::VehicleRead { .. }) =
            cause.downcast_ref::<StudyError>()
        {
            return Exit::Io;
        }
        if cause.downcast_ref::<StudyError>().is_some()
            || cause.downcast_ref::<ShardError>().is_some()
        {
            return Exit::Usage;
        }
        if cause.downcast_ref::<UsageError>().is_some() {
            return Exit::Usage;
        }
        if let Some(e) = cause.downcast_ref::<TimeSeriesError>() {
            return match e {
                TimeSeriesError::Outputs { .. }
                | TimeSeriesError::SampleStep { .. }
                | TimeSeriesError::Study(_) => Exit::Usage,
                TimeSeriesError::Solve { .. } => Exit::Failed,
                TimeSeriesError::Output(o) => output_exit(o),
            };
        }
        if let Some(e) = cause.downcast_ref::<PlotError>() {
            return match e {
                PlotError::NoSummary { .. } => Exit::Usage,
                PlotError::MissingColumn { .. } => Exit::Conflict,
                PlotError::Draw { .. } | PlotError::Png { .. } => Exit::Io,
                PlotError::Output(o) => output_exit(o),
            };
        }
        if let Some(e) = cause.downcast_ref::<ridesweep_study::sensitivity::AnalyzeError>() {
            use ridesweep_study::sensitivity::AnalyzeError as A;
            return match e {
                A::Output(o) => output_exit(o),
                A::Write { .. } | A::Read { .. } | A::Io { .. } => Exit::Io,
                A::FailedRuns { .. } | A::MissingRuns { .. } | A::StudyChanged { .. } => {
                    Exit::Conflict
                }
                _ => Exit::Usage,
            };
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
        OutputError::Io { .. }
        | OutputError::Fs { .. }
        | OutputError::Rename { .. }
        | OutputError::Parquet { .. }
        | OutputError::Arrow { .. } => Exit::Io,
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
        Command::Analyze {
            dir,
            outputs,
            resamples,
            confidence,
            seed,
        } => analyze(
            &dir,
            &ridesweep_study::sensitivity::Options {
                outputs,
                resamples,
                confidence,
                seed,
            },
        ),
        Command::Check {
            study,
            set,
            threads,
            calibration_runs,
            audit,
        } => check(set.load(&study)?, threads, calibration_runs, audit),
        Command::List { study, set, limit } => tables::list(&set.load(&study)?, limit),
        Command::Schema => {
            let text = serde_json::to_string_pretty(&ridesweep_study::json_schema())?;
            tables::print_lines(std::iter::once(text))
        }
        Command::Vehicle { command } => vehicle::run(command),
        Command::Modes { study } => tables::modes(study.as_deref()),
        Command::Compare { dir } => tables::compare(&dir),
        Command::Status { dir } => tables::status(&dir),
        Command::Simulate(args) => simulate(args),
        Command::Plot { dir } => plot(&dir),
        Command::Report { dir } => report(&dir),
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
    let study = args.set.load(&args.study)?;
    for w in ridesweep_study::sensitivity::warnings(&study) {
        eprintln!("{w}");
    }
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
    let series = time_series_outputs(&study, args.time_series.as_deref())?;
    for w in study_warnings(&study, series.as_ref()) {
        eprintln!("ridesweep: warning: {w}");
    }
    if !(args.commit_every_s.is_finite() && args.commit_every_s > 0.0) {
        return Err(UsageError(format!(
            "invalid --commit-every-s {}: expected a positive number of seconds, e.g. 60",
            args.commit_every_s
        ))
        .into());
    }
    let opts = RunOptions {
        commit_every: std::time::Duration::from_secs_f64(args.commit_every_s),
        out_dir: args.out.unwrap_or_else(|| default_out_dir(&study.name)),
        threads: args.threads,
        resume: args.resume,
        force: args.force,
        shard,
        rows_per_part: args.rows_per_part,
        progress: ProgressMode::detect(args.quiet),
        faults,
        stop: Some(stop_on_signals()?),
        audit: args.audit,
    };
    let r = run_study(&study, &opts)?;
    if let Some(signal) = r.interrupted {
        let name = if signal == SIGINT {
            "SIGINT"
        } else {
            "SIGTERM"
        };
        let shard = if r.shard.is_all() {
            String::new()
        } else {
            format!(" --shard {}", r.shard)
        };
        eprintln!(
            "ridesweep: stopped by {name}: {} of {} runs{} committed; continue with:\n  ridesweep run {} --out {}{shard} --resume",
            r.skipped + r.computed,
            r.share_runs,
            if r.shard.is_all() {
                String::new()
            } else {
                format!(" of shard {}", r.shard)
            },
            args.study.display(),
            r.out_dir.display()
        );
        return Ok(if signal == SIGINT {
            Exit::Interrupted
        } else {
            Exit::Terminated
        });
    }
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
        let audit = match &r.audit {
            Some(a) => match (a.worst_t_lc_error_s, a.worst_run_id) {
                (Some(e), Some(id)) => format!(
                    "; audit: {} runs, worst T_LC error {e:.3e} s (run {id})",
                    a.runs
                ),
                _ => format!("; audit: {} runs, none succeeded", a.runs),
            },
            None => String::new(),
        };
        eprintln!(
            "ridesweep: {} runs{share}: {} ok, {} failed; computed {} in {}, {rate:.1} runs/s on {} {threads}{resumed}{audit}; results in {}",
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
        let c = r.critical;
        if c.searched + c.skipped > 0 {
            eprintln!(
                "ridesweep: critical speeds: {} combinations searched, {} already committed, {} failed; results in {}",
                c.searched,
                c.skipped,
                c.failed,
                r.out_dir.join("critical").display()
            );
        }
    }
    // After the summary is complete: runs are deterministic, so the selected ones are simply
    // simulated again with sampling on.
    let series_failed = match &series {
        Some(ts) => sweep_series(&study, ts, &r, args.threads, args.quiet)?,
        None => 0,
    };
    Ok(
        if r.failed > 0 || series_failed > 0 || r.critical.failed > 0 {
            Exit::Failed
        } else {
            Exit::Ok
        },
    )
}

/// The time series a sweep should write: `--time-series` if given, else the study's
/// `outputs.time_series`.
fn time_series_outputs(study: &Study, option: Option<&str>) -> Result<Option<TimeSeriesOutputs>> {
    let Some(text) = option else {
        return Ok(ridesweep_study::timeseries::study_outputs(study)?);
    };
    let value: serde_json::Value = serde_json::from_str(text).map_err(|e| {
        UsageError(format!(
            "--time-series: invalid JSON ({e}); expected e.g. '{{\"runs\": [0, 5]}}'"
        ))
    })?;
    Ok(Some(ridesweep_study::timeseries::parse_time_series(
        &value,
        std::path::Path::new("--time-series"),
        "time_series",
        study.run_count(),
    )?))
}

/// Writes the time series of the selected runs of this share after the summary is complete;
/// returns how many selected runs failed.
fn sweep_series(
    study: &Study,
    ts: &TimeSeriesOutputs,
    r: &ridesweep_study::runner::RunReport,
    threads: Option<usize>,
    quiet: bool,
) -> Result<usize> {
    let rows_per_part = Manifest::load(&r.manifest_path)?.rows_per_part;
    let pool = thread_pool(threads)?;
    let rep = ridesweep_study::timeseries::write_sweep_series(
        study,
        ts,
        &r.out_dir,
        r.shard,
        rows_per_part,
        &pool,
    )?;
    for (id, why) in &rep.failed {
        eprintln!("ridesweep: no time series for run {id}: {why}");
    }
    if !quiet {
        let kept = if rep.kept > 0 {
            format!(", {} already there", rep.kept)
        } else {
            String::new()
        };
        eprintln!(
            "ridesweep: time series of {} runs in {} ({} written{kept}, every {} s)",
            rep.written + rep.kept,
            rep.dir.display(),
            rep.written,
            short(ts.sample_dt_s)
        );
    }
    Ok(rep.failed.len())
}

/// `--wheels 1,4` as 0-based indices.
fn parse_wheels(s: &str) -> Result<Vec<usize>> {
    let mut wheels = Vec::new();
    for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        match part.parse::<usize>() {
            Ok(j @ 1..=4) if !wheels.contains(&(j - 1)) => wheels.push(j - 1),
            Ok(1..=4) => {}
            _ => {
                return Err(UsageError(format!(
                    "invalid --wheels `{s}`: expected wheel numbers 1 to 4 separated by commas, e.g. 1,4"
                ))
                .into());
            }
        }
    }
    if wheels.is_empty() {
        return Err(UsageError(format!(
            "invalid --wheels `{s}`: name at least one wheel, e.g. 1,4"
        ))
        .into());
    }
    Ok(wheels)
}

fn simulate(args: SimulateArgs) -> Result<Exit> {
    use ridesweep_study::timeseries::{self, TIMESERIES_FILE};
    let wheels = parse_wheels(&args.wheels)?;
    let study = args.set.load(&args.study)?;
    let spec = study.run(args.run)?;
    let run = timeseries::simulate(&spec, args.sample_dt)?;
    let out = args.out.unwrap_or_else(|| {
        default_out_dir(&study.name)
            .join("simulate")
            .join(format!("run-{}", args.run))
    });
    let series_path = out.join(TIMESERIES_FILE);
    timeseries::write_file(&series_path, &study, &run)?;
    let values: std::collections::BTreeMap<String, String> = study
        .axes()
        .iter()
        .zip(&spec.axis_values)
        .filter_map(|(a, v)| Some((a.clone(), short((*v)?))))
        .collect();
    let road = format!(
        "{}; at {} km/h",
        road_description(&study.document, &values),
        short(spec.speed_kmh())
    );
    let title = format!("{}, run {}", study.name, args.run);
    let files = ridesweep_study::plot::run_plots(&out, &run, &title, &road, &wheels)?;
    let mut lines = vec![
        format!("{title}: {road}, {} s", short(spec.t_max_s)),
        format!(
            "{:>3}  {:<12}  {:>10}  {:>9}  {:>10}",
            "j", "wheel", "t_lc_s", "lift_offs", "r_max_kn"
        ),
    ];
    for (j, w) in run.result.wheels.iter().enumerate() {
        lines.push(format!(
            "{:>3}  {:<12}  {:>10.6}  {:>9}  {:>10.2}",
            j + 1,
            ridesweep_core::model::WHEEL_NAMES[j],
            w.t_lc_s,
            w.lift_offs,
            w.r_max_n / 1000.0
        ));
    }
    lines.push(format!(
        "wrote {} ({} samples every {} s)",
        series_path.display(),
        run.series.len(),
        short(args.sample_dt)
    ));
    for f in files {
        lines.push(format!("wrote {}", f.display()));
    }
    tables::print_lines(lines)
}

fn plot(dir: &std::path::Path) -> Result<Exit> {
    let summary = Summary::read(dir)?;
    let mut plots = ridesweep_study::plot::sweep_plots(&summary)?;
    let sensitivity =
        ridesweep_study::sensitivity_plots::sensitivity_plots(dir, &summary.study_name())?;
    plots.files.extend(sensitivity.files);
    plots.skipped.extend(sensitivity.skipped);
    let mut lines: Vec<String> = plots
        .files
        .iter()
        .map(|f| format!("wrote {}", f.display()))
        .collect();
    lines.extend(plots.skipped.iter().map(|s| format!("skipped {s}")));
    tables::print_lines(lines)
}

/// Width of the parameter column of the `analyze` tables: the longest name, at least
/// `"parameter"`.
fn parameter_width<'a>(names: impl Iterator<Item = &'a str>) -> usize {
    names.map(str::len).max().unwrap_or(9).max(9)
}

fn analyze(dir: &std::path::Path, options: &ridesweep_study::sensitivity::Options) -> Result<Exit> {
    use ridesweep_study::sensitivity::Analysis;
    let analysis = ridesweep_study::sensitivity::analyze(dir, options)?;
    let pct = (options.confidence * 100.0).round();
    let mut lines = Vec::new();
    match &analysis {
        Analysis::Sobol {
            indices,
            second_order,
            constant,
            base_rows,
            ..
        } => {
            lines.push(format!(
                "sobol indices, {base_rows} base rows, +- {pct} % half-widths ({} resamples)",
                options.resamples
            ));
            let width = parameter_width(indices.iter().map(|r| r.parameter.as_str()));
            let mut last = "";
            for r in indices {
                if r.output != last {
                    lines.push(format!("{}:", r.output));
                    lines.push(format!(
                        "  {:width$}  {:>17}  {:>17}",
                        "parameter", "S1", "ST"
                    ));
                    last = &r.output;
                }
                lines.push(format!(
                    "  {:width$}  {:>8.4} +- {:<6.4}  {:>8.4} +- {:<6.4}",
                    r.parameter, r.s1, r.s1_conf, r.st, r.st_conf
                ));
            }
            for r in second_order {
                lines.push(format!(
                    "{}: S2({}, {}) = {:.4} +- {:.4}",
                    r.output, r.parameter_i, r.parameter_j, r.s2, r.s2_conf
                ));
            }
            for c in constant {
                lines.push(format!("{c}: constant over the design, no indices"));
            }
            lines.push(format!(
                "wrote {}/sensitivity/sobol.parquet, sobol_convergence.parquet{}",
                dir.display(),
                if second_order.is_empty() {
                    ""
                } else {
                    ", sobol_s2.parquet"
                }
            ));
        }
        Analysis::Morris { rows, trajectories } => {
            lines.push(format!(
                "morris statistics, {trajectories} trajectories, mu* +- {pct} % half-width"
            ));
            let width = parameter_width(rows.iter().map(|r| r.parameter.as_str()));
            let mut last = "";
            for r in rows {
                if r.output != last {
                    lines.push(format!("{}:", r.output));
                    lines.push(format!(
                        "  {:width$}  {:>12}  {:>25}  {:>12}",
                        "parameter", "mu", "mu*", "sigma"
                    ));
                    last = &r.output;
                }
                lines.push(format!(
                    "  {:width$}  {:>12.5e}  {:>12.5e} +- {:<9.3e}  {:>12.5e}",
                    r.parameter, r.mu, r.mu_star, r.mu_star_conf, r.sigma
                ));
            }
            lines.push(format!(
                "wrote {}/sensitivity/morris.parquet",
                dir.display()
            ));
        }
        Analysis::Centered { rows, steps } => centered_lines(&mut lines, rows, *steps, dir),
    }
    tables::print_lines(lines)
}

/// The table that `analyze` prints for a centered parameter study.
fn centered_lines(
    lines: &mut Vec<String>,
    rows: &[ridesweep_study::centered::CenteredRow],
    steps: u64,
    dir: &std::path::Path,
) {
    lines.push(format!(
        "centered parameter study, {steps} step(s) each side: central-difference slopes at one step"
    ));
    let width = parameter_width(rows.iter().map(|r| r.parameter.as_str()));
    let mut last = "";
    for r in rows {
        if r.output != last {
            lines.push(format!(
                "{} (at the centre {:.6e}):",
                r.output, r.slopes.y_center
            ));
            lines.push(format!(
                "  {:width$}  {:>12}  {:>12}  {:>12}  {:>12}  {:>10}",
                "parameter", "center", "slope", "slope -", "slope +", "elasticity"
            ));
            last = &r.output;
        }
        let e = r
            .slopes
            .elasticity
            .map_or_else(|| "-".to_owned(), |e| format!("{e:.4}"));
        lines.push(format!(
            "  {:width$}  {:>12.5e}  {:>12.5e}  {:>12.5e}  {:>12.5e}  {:>10}",
            r.parameter, r.center, r.slopes.slope, r.slopes.slope_minus, r.slopes.slope_plus, e
        ));
    }
    lines.push(format!(
        "wrote {}/sensitivity/centered.parquet",
        dir.display()
    ));
}

fn report(dir: &std::path::Path) -> Result<Exit> {
    let out = ridesweep_study::report::write_report(dir)?;
    let mut lines: Vec<String> = out
        .plots
        .iter()
        .map(|f| format!("wrote {}", f.display()))
        .collect();
    lines.push(format!("wrote {}", out.index.display()));
    tables::print_lines(lines)
}

fn check(
    study: Study,
    threads: Option<usize>,
    calibration_runs: usize,
    audit: Option<usize>,
) -> Result<Exit> {
    for w in ridesweep_study::sensitivity::warnings(&study) {
        eprintln!("{w}");
    }
    let pool = thread_pool(threads)?;
    let mut lines = vec![format!("study: {} ({})", study.name, study.path.display())];
    if let Some(d) = &study.description {
        lines.push(format!("  {d}"));
    }
    lines.push(format!("hash: {}", study.hash));
    lines.push(format!("runs: {}", study.run_count()));
    let stats = ridesweep_study::runner::axis_stats(&study, &pool)?;
    if stats.is_empty() && study.run_count() == 1 {
        lines.push("axes: none (one run: the base)".to_owned());
    } else if stats.is_empty() {
        lines.push("axes: none".to_owned());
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
    let series = ridesweep_study::timeseries::study_outputs(&study)?;
    for w in study_warnings(&study, series.as_ref()) {
        lines.push(format!("warning: {w}"));
    }
    if let Some(ts) = series {
        lines.push(format!(
            "time series: {} runs, sampled every {} s, into DIR/timeseries/",
            ts.runs.ids(study.run_count()).len(),
            short(ts.sample_dt_s)
        ));
    }
    for b in study.critical_blocks() {
        let s = &b.search;
        lines.push(format!(
            "critical speeds (sweep[{}]): {} combinations of {}, each searched over {} to {} km/h to {} km/h ({} scan points, then bisection)",
            b.block_index,
            b.combination_count(),
            if b.axes().is_empty() { "no axes".to_owned() } else { b.axes().join(", ") },
            short(s.lo_kmh),
            short(s.hi_kmh),
            short(s.tolerance_kmh),
            s.scan_points
        ));
    }
    if study.run_count() == 0 {
        return tables::print_lines(lines);
    }
    let cal = calibrate(&study, &pool, calibration_runs);
    let failed = if cal.failed > 0 {
        format!(", {} of them failed", cal.failed)
    } else {
        String::new()
    };
    let scaled = if cal.simulated_fraction < 1.0 {
        format!(
            ", timed over {:.2} % of t_max_s and scaled",
            100.0 * cal.simulated_fraction
        )
    } else {
        String::new()
    };
    lines.push(format!(
        "estimated wall time: {} on {} threads ({} calibration runs, {} per run{scaled}{failed})",
        human_duration(cal.estimated_wall_s),
        cal.threads,
        cal.runs,
        human_duration(cal.mean_run_s)
    ));
    for (id, why) in &cal.failures {
        lines.push(format!("calibration run {id} failed: {why}"));
    }
    if let Some(n) = audit {
        lines.push(audit_line(&ridesweep_study::audit::check_audit(
            &study, &pool, n,
        )));
    }
    // A study whose calibration runs fail would give failed rows: exit 1, as `run` would.
    let code = tables::print_lines(lines)?;
    Ok(if cal.failed > 0 { Exit::Failed } else { code })
}

/// `check --audit N`'s line.
fn audit_line(a: &ridesweep_study::audit::CheckAudit) -> String {
    let failed = if a.failed > 0 {
        format!(", {} failed at the tight setting", a.failed)
    } else {
        String::new()
    };
    match a.worst {
        Some((id, e)) => format!(
            "audit: {} runs at a tight setting: worst T_LC error {e:.3e} s (run {id}){failed}",
            a.runs
        ),
        None => format!("audit: {} runs, none succeeded at both settings", a.runs),
    }
}

/// The warnings of a study (costly or pointless values), with that of its time series.
fn study_warnings(
    study: &Study,
    series: Option<&TimeSeriesOutputs>,
) -> Vec<ridesweep_study::spec::Warning> {
    let mut out = study.warnings().to_vec();
    if let Some(ts) = series {
        let runs = ts.runs.ids(study.run_count()).len() as u64;
        let bytes = 8 * ridesweep_study::timeseries::columns().len();
        out.extend(study.time_series_warning(runs, ts.sample_dt_s, bytes));
    }
    out
}

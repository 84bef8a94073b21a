//! The `ridesweep` command line: run, check, list and inspect parameter studies.
//!
//! A command returns its exit code or a [`exit::Failure`]; [`exit::Failure::exit`] maps failures
//! to the documented exit codes in one place, from the exit class the study crate's error says.

/// `eprintln!` that never panics: a line for the user on stderr, dropped when stderr cannot
/// be written (a full disk, a closed pipe), so that the exit code stays the outcome's.
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

mod commands;
mod exit;
mod overrides;
mod tables;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};

pub use exit::{Exit, Result, UsageError};

const EXIT_CODES: &str = "\
Exit codes:
  0  success
  1  some runs failed (their rows say why in `status`), results outside the published
     tolerance (compare), or results incomplete (status)
  2  bad study file or bad usage
  3  the output directory holds conflicting results (another study, or this one without
     --resume or --force), --resume was refused because the study changed or with another
     --rows-per-part than the results were written with, another process is writing the
     same shard (its lock file .lock-shard-K-of-N names it) or an overlapping shard of
     another split, or --force would delete what another live process writes
  4  I/O error (cannot read or write files; also a damaged part file, which the message
     says how `run --resume` moves aside)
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
    /// Sobol' indices, Morris statistics or centered slopes and elasticities of a finished
    /// sobol, morris or centered design, written to DIR/sensitivity/ and printed
    Analyze {
        /// The result directory
        dir: PathBuf,
        /// Output columns, comma separated (default: every t_lc, r_max, dyn_load_rms,
        /// body_accel_rms column and the ride metrics present)
        #[arg(long, value_delimiter = ',', value_name = "COL,...")]
        outputs: Option<Vec<String>>,
        /// Bootstrap resamples of the confidence half-widths (2 to 100000)
        #[arg(long, default_value_t = 1000, value_parser = clap::value_parser!(u64).range(2..=100_000), allow_negative_numbers = true)]
        resamples: u64,
        /// Confidence level of the half-widths
        #[arg(long, default_value_t = 0.95, allow_negative_numbers = true)]
        confidence: f64,
        /// Seed of the bootstrap
        #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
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
        #[arg(long, allow_negative_numbers = true)]
        threads: Option<usize>,
        /// Runs timed for the estimate (at least 1)
        #[arg(long, default_value_t = 20, value_parser = at_least_one::<usize>, allow_negative_numbers = true)]
        calibration_runs: usize,
        /// Also simulate N sampled runs at their setting and at a tight one (as `run --audit
        /// N` would) and print the worst T_LC difference; writes nothing
        #[arg(long, value_name = "N", value_parser = at_least_one::<usize>, allow_negative_numbers = true)]
        audit: Option<usize>,
    },
    /// Prints the expanded runs as a table: run_id and axis values
    List {
        /// The study file
        study: PathBuf,
        #[command(flatten)]
        set: overrides::SetArgs,
        /// Print at most N runs (0: all)
        #[arg(long, default_value_t = 100, allow_negative_numbers = true)]
        limit: u64,
    },
    /// Prints the JSON Schema of study files
    Schema,
    /// Prints the modes of a vehicle: the GAZ-66, or the base vehicle of a study
    Modes {
        /// A study file whose vehicle (that of run 0) to analyse
        study: Option<PathBuf>,
        #[command(flatten)]
        set: overrides::SetArgs,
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
    /// Draws plots of any summary metric (default T_LC, critical speeds, sensitivity) into
    /// DIR/plots/
    #[command(after_long_help = PLOT_HELP)]
    Plot(commands::plot::PlotArgs),
    /// Writes the summary of a result directory as a long (tidy) per-wheel Parquet table
    Export(commands::export::ExportArgs),
    /// Shows vehicles: `vehicle show [FILE|PRESET]` prints the parameters with units
    Vehicle {
        #[command(subcommand)]
        command: commands::vehicle::VehicleCommand,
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
  reaction_forces.svg/.png  the road height under the chosen wheels (a panel of its own) and
                            their road reactions R_Dj(t), flights shaded from the located
                            lift-off and touch-down times; --window T0,T1 shows a stretch,
                            by default spikes shorter than 10 ms (the road-start
                            transient) do not set the y-scales; --scale-from S fits
                            them to every sample from S on
  body.svg/.png             body bounce, pitch and roll
  strokes.svg/.png          suspension strokes of the four wheels

The run is simulated with the same solver settings as in a sweep, so its T_LC agrees with
the run's row in the summary table (to rounding: a sampled run integrates the flat lead-in
that a sweep skips).";

const PLOT_HELP: &str = "\
Output: DIR/plots/METRIC_curves.svg/.png (METRIC per wheel against the x axis, one curve per
value of the --by axis), DIR/plots/METRIC_heatmap.svg/.png (over x and --by) or, for a sampled
design (lhs, sobol, morris), DIR/plots/METRIC_scatter.svg/.png (runs as points over two sampled
axes coloured by the metric). Defaults from the design: x is the first grid axis, a zip is one
dimension (one curve per zip entry, or drawn against its first axis), never a fake grid.
Further dimensions are held at the value of the first run (named in the subtitle); --filter
AXIS=VALUE picks the value instead. With --wheel J the file names end in _wheelJ, with --x
and --by in _vs_X and _by_B. With
critical_speed blocks: DIR/plots/critical_speed.svg/.png from DIR/critical/ (per wheel, against
the block's first axis, one curve per value of its second). --table critical|audit|sensitivity
(or --metric TABLE.COL) draws from DIR/critical/, DIR/audit/ (tight setting minus run, per
audited run) or DIR/sensitivity/ (over the text axes parameter and output) with the same
options; files of the audit and sensitivity tables start with audit_ and sensitivity_. A text
axis (e.g. road.class) is drawn as categories; --filter road.class=C picks one.";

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
    #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
    run: u64,
    /// Output directory (default: results/<name>/simulate/run-N/)
    #[arg(long)]
    out: Option<PathBuf>,
    /// Sampling step of the time series [s]
    #[arg(long, value_name = "S", default_value_t = ridesweep_study::timeseries::DEFAULT_SAMPLE_DT_S, allow_negative_numbers = true)]
    sample_dt: f64,
    /// Wheels whose road reactions to plot: 1 front-left, 2 front-right, 3 rear-left,
    /// 4 rear-right
    #[arg(long, value_name = "LIST", default_value = "1,2,3,4")]
    wheels: String,
    /// Show only T0 <= t <= T1 [s] in the plots (the time series keeps the whole run)
    #[arg(long, value_name = "T0,T1", allow_hyphen_values = true)]
    window: Option<String>,
    /// Fit the plots' y-scales to every sample from S seconds on (what lies outside is cut at
    /// the frame); 0 fits them to every sample. Default: the levels held for at least 10 ms,
    /// so that the spike when an axle reaches the road start does not set them
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    scale_from: Option<f64>,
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
everything ridesweep writes there: its folders summary/, runs/, critical/, timeseries/,
plots/, report/, audit/, sensitivity/ with all they hold, the manifests, the long table
summary_long.parquet, and lock files no process holds; nothing else. With --shard K/N
beside other shards' results of the study, only this shard's share and the plots, report,
sensitivity indices and long table drawn from the whole dataset.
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
    #[arg(long, allow_negative_numbers = true)]
    threads: Option<usize>,
    /// Finish the results already in the output directory
    #[arg(long, conflicts_with = "force")]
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
    /// Runs per Parquet part (default ceil(runs / 128) within 20 to 2000; a resumed sweep keeps
    /// its part size)
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    rows_per_part: Option<u64>,
    /// Also commit the finished runs of the part under way as a piece when this many seconds
    /// have passed since the last commit, so that a kill loses at most about this much
    /// computing
    #[arg(
        long,
        value_name = "S",
        default_value_t = 60.0,
        allow_negative_numbers = true
    )]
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
    #[arg(long, value_name = "N", value_parser = at_least_one::<u64>, allow_negative_numbers = true)]
    audit: Option<u64>,
}

/// Panics inside runs are caught by the runner and recorded in the run's `status`: print one
/// line for those instead of a backtrace, and keep the default hook for everything else.
/// On SIGINT or SIGTERM: deletes the temporary files being written, says so, and ends the
/// process with 130 or 143 (the files renamed into place before are whole). They were left
/// behind as `.NAME.tmp` beside the user's files.
fn end_on_signals() {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) else {
        return;
    };
    std::thread::spawn(move || {
        if let Some(signal) = signals.forever().next() {
            let removed = ridesweep_study::output::remove_files_being_written();
            let (name, code) = if signal == SIGINT {
                ("SIGINT", 130)
            } else {
                ("SIGTERM", 143)
            };
            let what = match removed {
                0 => String::new(),
                n => format!("; deleted the {n} file(s) it was writing"),
            };
            say!("ridesweep: stopped by {name}{what}; the files written before are whole");
            std::process::exit(code);
        }
    });
}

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
            say!("ridesweep: a run panicked{at}; it is recorded as failed and the sweep goes on");
        } else {
            default(info);
        }
    }));
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    install_panic_hook();
    // `run` stops between runs on a signal; the other commands that write files end at once,
    // deleting the file they are writing.
    if matches!(
        cli.command,
        Command::Analyze { .. }
            | Command::Simulate(_)
            | Command::Plot(_)
            | Command::Export(_)
            | Command::Report { .. }
    ) {
        end_on_signals();
    }
    match dispatch(cli.command) {
        Ok(code) => ExitCode::from(code as u8),
        Err(err) => {
            if err.is_broken_pipe() {
                return ExitCode::SUCCESS;
            }
            say!("error: {}", err.message());
            ExitCode::from(err.exit() as u8)
        }
    }
}

fn dispatch(command: Command) -> Result<Exit> {
    match command {
        Command::Run(args) => commands::run::run(args),
        Command::Analyze {
            dir,
            outputs,
            resamples,
            confidence,
            seed,
        } => commands::analyze::analyze(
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
        } => commands::check::check(set.load(&study, false)?, threads, calibration_runs, audit),
        Command::List { study, set, limit } => tables::list(&set.load(&study, false)?, limit),
        Command::Schema => {
            let text = serde_json::to_string_pretty(&ridesweep_study::json_schema())
                .map_err(std::io::Error::from)?;
            tables::print_lines(std::iter::once(text))
        }
        Command::Modes { study, set } => tables::modes(study.as_deref(), &set),
        Command::Compare { dir } => tables::compare(&dir),
        Command::Status { dir } => tables::status(&dir),
        Command::Simulate(args) => commands::simulate::simulate(args),
        Command::Plot(args) => commands::plot::plot(args),
        Command::Vehicle { command } => commands::vehicle::run(command),
        Command::Export(args) => commands::export::export(args),
        Command::Report { dir } => commands::plot::report(&dir),
    }
}

/// A whole number of at least 1 (`--audit N`).
fn at_least_one<T: std::str::FromStr>(text: &str) -> Result<T, String> {
    match text.parse::<u64>() {
        Ok(n) if n >= 1 => text
            .parse::<T>()
            .map_err(|_| format!("`{text}` is too large")),
        _ => Err(format!(
            "expected a whole number of at least 1, not `{text}`"
        )),
    }
}

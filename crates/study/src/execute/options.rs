//! How to run a study and how a run of it can fail: [`RunOptions`], [`Faults`] and
//! [`RunnerError`]. Apart from the pipeline (`runner`) so that the executor and the resume rules
//! (`existing`) use them without importing the pipeline.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicUsize;
use std::time::Duration;

use thiserror::Error;

use crate::StudyError;
use crate::dataset::output::OutputError;
use crate::definition::shard::Shard;
use crate::execute::progress::ProgressMode;

/// Why a sweep could not be run.
#[derive(Debug, Error)]
pub enum RunnerError {
    /// The study is not usable.
    #[error(transparent)]
    Study(#[from] StudyError),
    /// Writing or reading the output failed.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// The directory already holds results of this study.
    #[error(
        "{}: already holds results of this study ({found}); pass --resume to finish them, or --force to delete them and start over",
        dir.display()
    )]
    AlreadyThere {
        /// The output directory.
        dir: PathBuf,
        /// What was found, e.g. `3 parts and manifest.json`.
        found: String,
    },
    /// The directory holds results of another study (or of another version of this one).
    #[error(
        "{}: holds results of {other} ({changes}); choose another --out, or pass --force to delete them and start over",
        dir.display()
    )]
    OtherStudy {
        /// The output directory.
        dir: PathBuf,
        /// `study `x`` or `an earlier version of this study`.
        other: String,
        /// What differs between the documents.
        changes: String,
    },
    /// The results there are of this study, computed by another revision of the solver.
    #[error(
        "{}: cannot resume: these results were computed by another revision of the solver (this build computes results revision {}, whose numbers differ), and one table must not mix the two; finish the sweep with the ridesweep that started it, or pass --force instead of --resume to start over",
        dir.display(),
        ridesweep_core::RESULTS_REVISION
    )]
    SolverRevision {
        /// The output directory.
        dir: PathBuf,
    },
    /// `--resume` with a study that differs from the one the results were written for.
    #[error(
        "{}: cannot resume: the study changed since these results were written ({changes}); restore the study file, or pass --force instead of --resume to start over",
        dir.display()
    )]
    StudyChanged {
        /// The output directory.
        dir: PathBuf,
        /// What differs between the documents.
        changes: String,
    },
    /// The existing results use another part size.
    #[error(
        "{}: the results there were written with --rows-per-part {existing}, not {requested}; leave --rows-per-part out to continue with {existing}",
        dir.display()
    )]
    RowsPerPart {
        /// The output directory.
        dir: PathBuf,
        /// Part size found.
        existing: u64,
        /// Part size asked for.
        requested: u64,
    },
    /// A part on disk does not fit the study (a different part size or run count).
    #[error("{}: this part does not fit the study ({reason}); move it away, or pass --force to start over", path.display())]
    ForeignPart {
        /// The part file.
        path: PathBuf,
        /// What does not fit.
        reason: String,
    },
    /// `--rows-per-part 0` or `--threads 0`.
    #[error("{what} must be at least 1")]
    Zero {
        /// The option.
        what: &'static str,
    },
    /// `--threads` (or a Slurm job's `SLURM_CPUS_PER_TASK`) far above the machine's cores.
    #[error(
        "{source_of}{given}: at most {max} worker threads on this machine ({cores} cores; the default is one per core)"
    )]
    TooManyThreads {
        /// Where the number came from, as it precedes it: `--threads ` or `SLURM_CPUS_PER_TASK=`.
        source_of: &'static str,
        /// The threads asked for.
        given: usize,
        /// The most allowed: 4 per core, at least 64.
        max: usize,
        /// The machine's cores.
        cores: usize,
    },
    /// Another process writes this shard, or its lock file cannot be used.
    #[error(transparent)]
    Lock(#[from] crate::dataset::lock::LockError),
    /// The worker threads could not be started.
    #[error("could not start the worker threads: {0}")]
    ThreadPool(#[from] rayon::ThreadPoolBuildError),
}

/// Failures to inject into chosen runs, for testing failure isolation end to end.
#[doc(hidden)]
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Faults {
    /// Runs whose solver "fails".
    pub fail: Vec<u64>,
    /// Runs that panic.
    pub panic: Vec<u64>,
    /// Sleep this long in every run [ms] (to make a sweep slow enough to interrupt).
    pub delay_ms: u64,
}

impl Faults {
    /// Parses `fail:3,panic:5,delay_ms:2`.
    pub fn parse(s: &str) -> Option<Self> {
        let mut f = Self::default();
        for item in s.split(',').filter(|i| !i.is_empty()) {
            let (kind, id) = item.split_once(':')?;
            let id = id.parse().ok()?;
            match kind {
                "fail" => f.fail.push(id),
                "panic" => f.panic.push(id),
                "delay_ms" => f.delay_ms = id,
                _ => return None,
            }
        }
        Some(f)
    }
}

/// How to run a study.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Output directory.
    pub out_dir: PathBuf,
    /// Worker threads; `None` for all cores.
    pub threads: Option<usize>,
    /// Finish the results already in `out_dir`.
    pub resume: bool,
    /// Delete conflicting results in `out_dir` first.
    pub force: bool,
    /// Which share of the parts to run.
    pub shard: Shard,
    /// Runs per part; `None` for the existing part size, else
    /// [`default_rows_per_part`](crate::dataset::output::default_rows_per_part) of the study.
    pub rows_per_part: Option<u64>,
    /// How to show progress.
    pub progress: ProgressMode,
    /// Injected failures (testing only).
    #[doc(hidden)]
    pub faults: Faults,
    /// Set to a signal number (non-zero) to stop: the runs under way are abandoned between two
    /// solver steps (`--resume` computes them), the finished runs of the part being computed
    /// are committed as pieces of consecutive runs, the manifest is written and
    /// [`RunReport::interrupted`] says so.
    pub stop: Option<Arc<AtomicUsize>>,
    /// Commit the finished runs of the part under way as a piece when this much time has
    /// passed since the last commit (default [`DEFAULT_COMMIT_EVERY`]), so that a kill loses
    /// at most about this much computing.
    pub commit_every: Duration,
    /// After the share is complete, audit this many of its runs at a tight solver setting
    /// (see [`crate::audit`]); `None` keeps the audit parts on disk as they are.
    pub audit: Option<u64>,
    /// The time-series pass that follows the sweep (`outputs.time_series` or `--time-series`),
    /// recorded in the manifest as begun and not ended from the first manifest of the session,
    /// so that a kill before the pass ends leaves `status` incomplete (a kill between the
    /// summary and the pass once left it "complete" with no time series at all); `None`
    /// keeps the manifest's record as it is.
    pub series: Option<crate::definition::series_selection::TimeSeriesOutputs>,
}

impl RunOptions {
    /// A fresh sweep of the whole study into `out_dir`: all cores, no `--resume` or `--force`,
    /// the default part size and commit interval, no progress shown, no stop flag, no audit and
    /// no time-series pass. Set the other fields with struct update syntax.
    pub fn new(out_dir: PathBuf) -> Self {
        Self {
            out_dir,
            threads: None,
            resume: false,
            force: false,
            shard: Shard::ALL,
            rows_per_part: None,
            progress: ProgressMode::Quiet,
            faults: Faults::default(),
            stop: None,
            commit_every: DEFAULT_COMMIT_EVERY,
            audit: None,
            series: None,
        }
    }
}

/// Default of [`RunOptions::commit_every`]: 60 s.
pub const DEFAULT_COMMIT_EVERY: Duration = Duration::from_secs(60);

/// The signal number in the stop flag `stop`, 0 while none arrived (or without a flag).
pub fn stop_signal(stop: Option<&Arc<AtomicUsize>>) -> usize {
    stop.map_or(0, |s| s.load(std::sync::atomic::Ordering::Relaxed))
}

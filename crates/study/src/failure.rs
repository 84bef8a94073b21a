//! The crate's one public error, [`Error`], and the [`ExitClass`] of every failure: the one
//! place that decides which of the README's exit codes an error of the study crate means, so
//! that the command line maps errors to exit codes without downcasting.
//!
//! Every module keeps its own typed error (`StudyError`, `RunnerError`, ...), with the file,
//! key and expected value in it; `Error` wraps each with `#[from]`, so `?` lifts any of them.
//! Its `Display` and `source` are those of the wrapped error (transparent).

use crate::analyze::sensitivity::AnalyzeError;
use crate::dataset::lock::LockError;
use crate::dataset::output::OutputError;
use crate::definition::error::{DataProblem, StudyError};
use crate::definition::series_selection::SelectionError;
use crate::definition::shard::ShardError;
use crate::execute::runner::RunnerError;
use crate::execute::series::TimeSeriesError;
use crate::view::plot::PlotError;

/// The class of a failure, as documented in the README's exit-code table; the discriminant is
/// the process exit code.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ExitClass {
    /// 1: a simulation failed (a run's time series could not be computed).
    Failed = 1,
    /// 2: a bad study file, option or request.
    Usage = 2,
    /// 3: the output directory holds conflicting results, or another process writes the shard.
    Conflict = 3,
    /// 4: a file could not be read or written.
    Io = 4,
}

impl ExitClass {
    /// The process exit code of this class (1 to 4).
    pub fn code(self) -> u8 {
        self as u8
    }
}

/// Any error of the study crate.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The study file cannot be read, parsed or expanded.
    #[error(transparent)]
    Study(#[from] StudyError),
    /// A bad `--shard` value or environment.
    #[error(transparent)]
    Shard(#[from] ShardError),
    /// A sweep could not run or was refused.
    #[error(transparent)]
    Runner(#[from] RunnerError),
    /// A time series could not be selected, simulated or written.
    #[error(transparent)]
    TimeSeries(#[from] TimeSeriesError),
    /// A figure could not be drawn.
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// A sensitivity analysis was refused or failed.
    #[error(transparent)]
    Analyze(#[from] AnalyzeError),
    /// A table or manifest could not be read or written.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// A shard lock could not be taken.
    #[error(transparent)]
    Lock(#[from] LockError),
    /// Any other I/O error (e.g. writing to stdout).
    #[error(transparent)]
    Io(#[from] std::io::Error),
}

impl Error {
    /// The exit class of this error (the README's exit-code table).
    pub fn exit_class(&self) -> ExitClass {
        match self {
            Error::Study(e) => study_class(e),
            Error::Shard(_) => ExitClass::Usage,
            Error::Runner(e) => runner_class(e),
            Error::TimeSeries(e) => time_series_class(e),
            Error::Plot(e) => plot_class(e),
            Error::Analyze(e) => analyze_class(e),
            Error::Output(e) => output_class(e),
            Error::Lock(e) => lock_class(e),
            Error::Io(_) => ExitClass::Io,
        }
    }

    /// The process exit code of this error: `self.exit_class().code()`.
    pub fn exit_code(&self) -> u8 {
        self.exit_class().code()
    }

    /// Whether this is a write to a closed pipe (`ridesweep list | head`), which the command
    /// line ends quietly.
    pub fn is_broken_pipe(&self) -> bool {
        matches!(self, Error::Io(e) if e.kind() == std::io::ErrorKind::BrokenPipe)
    }
}

/// A file that cannot be read (the study, its vehicle file, a measured road's data file) is an
/// I/O error; anything else wrong with them is usage.
fn study_class(e: &StudyError) -> ExitClass {
    match e {
        StudyError::Read { .. } | StudyError::VehicleRead { .. } => ExitClass::Io,
        StudyError::Data { problem, .. } if matches!(**problem, DataProblem::Read(_)) => {
            ExitClass::Io
        }
        StudyError::FromOverride { source, .. } => study_class(source),
        _ => ExitClass::Usage,
    }
}

fn runner_class(e: &RunnerError) -> ExitClass {
    match e {
        // The study was loaded before the sweep: what is left wrong with it is usage.
        RunnerError::Study(_) | RunnerError::Zero { .. } | RunnerError::TooManyThreads { .. } => {
            ExitClass::Usage
        }
        RunnerError::Output(o) => output_class(o),
        RunnerError::ThreadPool(_) => ExitClass::Io,
        RunnerError::Lock(l) => lock_class(l),
        RunnerError::AlreadyThere { .. }
        | RunnerError::OtherStudy { .. }
        | RunnerError::StudyChanged { .. }
        | RunnerError::SolverRevision { .. }
        | RunnerError::RowsPerPart { .. }
        | RunnerError::ForeignPart { .. } => ExitClass::Conflict,
    }
}

impl From<SelectionError> for Error {
    fn from(e: SelectionError) -> Self {
        Error::TimeSeries(e.into())
    }
}

fn time_series_class(e: &TimeSeriesError) -> ExitClass {
    match e {
        TimeSeriesError::Outputs(_)
        | TimeSeriesError::SampleStep { .. }
        | TimeSeriesError::SelectionStep { .. }
        | TimeSeriesError::Study(_) => ExitClass::Usage,
        TimeSeriesError::Solve { .. } => ExitClass::Failed,
        TimeSeriesError::Output(o) => output_class(o),
    }
}

fn plot_class(e: &PlotError) -> ExitClass {
    match e {
        PlotError::NoSummary { .. } | PlotError::NoRuns { .. } | PlotError::Unknown { .. } => {
            ExitClass::Usage
        }
        PlotError::MissingColumn { .. } => ExitClass::Conflict,
        PlotError::Draw { .. } | PlotError::Png { .. } => ExitClass::Io,
        PlotError::Output(o) => output_class(o),
    }
}

fn analyze_class(e: &AnalyzeError) -> ExitClass {
    match e {
        AnalyzeError::Output(o) => output_class(o),
        AnalyzeError::Write { .. } | AnalyzeError::Read { .. } | AnalyzeError::Io { .. } => {
            ExitClass::Io
        }
        AnalyzeError::FailedRuns { .. }
        | AnalyzeError::MissingRuns { .. }
        | AnalyzeError::StudyChanged { .. } => ExitClass::Conflict,
        AnalyzeError::NoManifest { .. }
        | AnalyzeError::Study(_)
        | AnalyzeError::NoDesign { .. }
        | AnalyzeError::SeveralDesigns { .. }
        | AnalyzeError::UnknownOutput { .. }
        | AnalyzeError::InputNotOutput { .. }
        | AnalyzeError::NullOutput { .. }
        | AnalyzeError::NoOutputs
        | AnalyzeError::AllConstant { .. }
        | AnalyzeError::BadOption { .. } => ExitClass::Usage,
    }
}

fn output_class(e: &OutputError) -> ExitClass {
    match e {
        OutputError::NotAPart { .. } | OutputError::NotAManifest { .. } => ExitClass::Conflict,
        OutputError::Io { .. }
        | OutputError::Fs { .. }
        | OutputError::Rename { .. }
        | OutputError::Parquet { .. }
        | OutputError::Arrow { .. }
        | OutputError::Damaged { .. } => ExitClass::Io,
        OutputError::NotOneDataset { foreign: true, .. } => ExitClass::Conflict,
        // Damaged parts only: exit 4 as a damaged part read alone (`run` says the same).
        OutputError::NotOneDataset { foreign: false, .. } => ExitClass::Io,
    }
}

/// Another process holding the shard's lock is a conflict; failing to take it is I/O.
fn lock_class(e: &LockError) -> ExitClass {
    match e {
        LockError::Held { .. } | LockError::Overlaps { .. } | LockError::Busy { .. } => {
            ExitClass::Conflict
        }
        LockError::Io { .. } => ExitClass::Io,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn io() -> std::io::Error {
        std::io::Error::from(std::io::ErrorKind::PermissionDenied)
    }

    #[test]
    fn the_class_of_an_error_is_that_of_the_readme_table() {
        let read = StudyError::Read {
            file: PathBuf::from("s.json"),
            source: io(),
        };
        assert_eq!(Error::from(read).exit_code(), 4);
        let not_a_part = OutputError::NotAPart {
            path: PathBuf::from("p"),
            reason: "x".to_owned(),
        };
        assert_eq!(Error::from(not_a_part).exit_code(), 3);
        let held = LockError::Held {
            path: PathBuf::from(".lock-shard-0-of-1"),
            shard: crate::shard::Shard::ALL,
            holder: "pid 1".to_owned(),
        };
        assert_eq!(
            Error::from(RunnerError::Lock(held)).exit_class(),
            ExitClass::Conflict
        );
        let zero = RunnerError::Zero { what: "--threads" };
        assert_eq!(Error::from(zero).exit_class(), ExitClass::Usage);
        let shard = ShardError::NotInEnvironment;
        assert_eq!(Error::from(shard).exit_code(), 2);
        assert_eq!(Error::from(io()).exit_code(), 4);
        // A measured road's file that cannot be read is I/O like a vehicle file (it was 2);
        // one that reads but holds no profile is a bad study; either through --set too.
        let data = |problem| StudyError::Data {
            file: PathBuf::from("s.json"),
            key: "road.file".to_owned(),
            data_file: PathBuf::from("gone.csv"),
            problem: Box::new(problem),
        };
        assert_eq!(Error::from(data(DataProblem::Read(io()))).exit_code(), 4);
        assert_eq!(Error::from(data(DataProblem::NoHeader)).exit_code(), 2);
        let set = StudyError::FromOverride {
            option: "road.file=gone.csv".to_owned(),
            source: Box::new(data(DataProblem::Read(io()))),
        };
        assert_eq!(Error::from(set).exit_code(), 4);
    }

    #[test]
    fn a_wrapped_error_reads_as_itself() {
        let shard = ShardError::NotInEnvironment;
        let text = shard.to_string();
        assert_eq!(Error::from(shard).to_string(), text);
        let pipe = std::io::Error::from(std::io::ErrorKind::BrokenPipe);
        assert!(Error::from(pipe).is_broken_pipe());
        assert!(!Error::from(io()).is_broken_pipe());
    }
}

//! The documented exit codes and the one place that maps an error to its code.

use ridesweep_study::StudyError;
use ridesweep_study::output::OutputError;
use ridesweep_study::plot::PlotError;
use ridesweep_study::runner::RunnerError;
use ridesweep_study::shard::ShardError;
use ridesweep_study::timeseries::TimeSeriesError;

/// The documented exit codes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exit {
    Ok = 0,
    Failed = 1,
    Usage = 2,
    Conflict = 3,
    Io = 4,
    Interrupted = 130,
    Terminated = 143,
}

/// Maps an error to its exit code: the one place that does.
pub fn exit_code(err: &anyhow::Error) -> Exit {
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
        if let Some(StudyError::Read { .. }) = cause.downcast_ref::<StudyError>() {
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

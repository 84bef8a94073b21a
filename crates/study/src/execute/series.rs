//! Simulating runs with their time series: one run sampled at a fixed step ([`simulate`],
//! for `ridesweep simulate`) and the time-series pass of a sweep ([`write_sweep_series`]),
//! which writes the selected runs into the `timeseries/` dataset of `dataset::timeseries`.
//!
//! Runs are deterministic, so the selected runs are simply simulated again after the summary
//! is written.

use std::fs;
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use ridesweep_core::model::NQ;
use ridesweep_core::road::Side;
use ridesweep_core::{RunInput, Settings, SolveError, Solver, TimeSeries};
use thiserror::Error;

use crate::dataset::manifest::SeriesEntry;
use crate::dataset::output::OutputError;
use crate::dataset::timeseries::{
    SimulatedRun, TIMESERIES_DIR, list_partitions, partition_path, read_stamp, write_file,
};
use crate::definition::series_selection::{SelectionError, TimeSeriesOutputs};
use crate::definition::shard::Shard;
use crate::{RunSpec, Study, StudyError};

/// Fewest samples a time series may have.
const MIN_SAMPLES: f64 = 2.0;
/// Most samples a time series may have (about 0.5 GB of columns).
const MAX_SAMPLES: f64 = 1e7;

/// Why a time series could not be made, selected or written.
#[derive(Debug, Error)]
pub enum TimeSeriesError {
    /// `outputs` of the study (or `--time-series`) is not a valid selection.
    #[error(transparent)]
    Outputs(#[from] SelectionError),
    /// The sampling step does not fit the run.
    #[error("sampling step {dt_s} s: {expected}")]
    SampleStep {
        /// The step [s].
        dt_s: f64,
        /// What was expected.
        expected: String,
    },
    /// The sampling step of a selection does not fit one of its runs.
    #[error("{at}: {source}")]
    SelectionStep {
        /// Where the step was given, e.g. `--time-series: time_series.sample_dt_s`.
        at: String,
        /// The [`TimeSeriesError::SampleStep`] of the run.
        source: Box<TimeSeriesError>,
    },
    /// The study cannot give the run.
    #[error(transparent)]
    Study(#[from] StudyError),
    /// The solver refused the run.
    #[error("run {run_id}: {source}")]
    Solve {
        /// The run.
        run_id: u64,
        /// The cause.
        source: SolveError,
    },
    /// Writing or reading a file failed.
    #[error(transparent)]
    Output(#[from] OutputError),
}

/// Checks that `dt_s` gives between 2 and 10^7 samples over `t_max_s`.
pub fn check_sample_dt(dt_s: f64, t_max_s: f64) -> Result<(), TimeSeriesError> {
    if !(dt_s.is_finite() && dt_s > 0.0) {
        return Err(TimeSeriesError::SampleStep {
            dt_s,
            expected: "give a step greater than zero, e.g. 0.001".into(),
        });
    }
    let n = t_max_s / dt_s + 1.0;
    if n < MIN_SAMPLES {
        return Err(TimeSeriesError::SampleStep {
            dt_s,
            expected: format!("longer than the run (t_max_s = {t_max_s} s); give a smaller step"),
        });
    }
    if n > MAX_SAMPLES {
        return Err(TimeSeriesError::SampleStep {
            dt_s,
            expected: format!(
                "gives {n:.0} samples over {t_max_s} s, more than {MAX_SAMPLES:.0}; give a larger step"
            ),
        });
    }
    Ok(())
}

/// Checks before a sweep that the sampling step of `ts` suits its selected runs (every one,
/// or 1000 spread over the selection when it holds more), so that a sweep does not end with
/// every time series refused; the error names where the step was given (`at`, e.g.
/// `--time-series: time_series.sample_dt_s`) and the first run that does not fit.
pub fn check_outputs(
    study: &Study,
    ts: &TimeSeriesOutputs,
    at: &str,
) -> Result<(), TimeSeriesError> {
    use crate::definition::series_selection::RunSelection;
    let n = study.run_count();
    // The selection as its count and its i-th run, without listing every k-th run.
    let listed = match &ts.runs {
        RunSelection::List(_) => ts.runs.ids(n),
        RunSelection::Every(_) => Vec::new(),
    };
    let (count, id_of): (u64, Box<dyn Fn(u64) -> u64>) = match &ts.runs {
        RunSelection::List(_) => (listed.len() as u64, Box::new(|i| listed[i as usize])),
        RunSelection::Every(k) => {
            let k = (*k).max(1);
            (n.div_ceil(k), Box::new(move |i| i * k))
        }
    };
    let stride = count.div_ceil(1000).max(1);
    for id in (0..count).step_by(stride as usize).map(id_of) {
        let spec = study.run(id)?;
        check_sample_dt(ts.sample_dt_s, spec.t_max_s).map_err(|e| match e {
            TimeSeriesError::SampleStep { dt_s, expected } => TimeSeriesError::SelectionStep {
                at: at.to_owned(),
                source: Box::new(TimeSeriesError::SampleStep {
                    dt_s,
                    expected: format!("run {id}: {expected}"),
                }),
            },
            other => other,
        })?;
    }
    Ok(())
}

/// Simulates one run with the solver settings a sweep uses for it ([`RunSpec::settings`]:
/// contact model, ride metrics), sampled every `sample_dt_s`, with the road height under each
/// wheel and the seat acceleration at the samples.
pub fn simulate(spec: &RunSpec, sample_dt_s: f64) -> Result<SimulatedRun, TimeSeriesError> {
    simulate_until_stopped(spec, sample_dt_s, None)
}

/// [`simulate`] with a stop flag: once it is nonzero the run is abandoned between two solver
/// steps with [`SolveError::Stopped`].
fn simulate_until_stopped(
    spec: &RunSpec,
    sample_dt_s: f64,
    stop: Option<&std::sync::Arc<std::sync::atomic::AtomicUsize>>,
) -> Result<SimulatedRun, TimeSeriesError> {
    check_sample_dt(sample_dt_s, spec.t_max_s)?;
    let solve = |source| TimeSeriesError::Solve {
        run_id: spec.run_id,
        source,
    };
    let settings = Settings {
        series_dt_s: Some(sample_dt_s),
        ..spec.settings()
    };
    let mut solver = Solver::new(&spec.vehicle, settings).map_err(solve)?;
    solver.set_stop(stop.cloned());
    let road = spec.build_road();
    let input = RunInput {
        road: &road,
        speed_m_s: spec.speed_m_s,
        t_max_s: spec.t_max_s,
    };
    let (result, series) = solver.simulate_with_series(&input).map_err(solve)?;
    let series = series.expect("the exponential method records the requested series");
    let wheelbase_m = spec.vehicle.wheelbase_m();
    let road_m = std::array::from_fn(|j| {
        let behind_m = if j < 2 { 0.0 } else { wheelbase_m };
        series
            .t_s
            .iter()
            .map(|t| {
                road.track(j)
                    .eval(spec.speed_m_s * t - behind_m, Side::After)
                    .0
            })
            .collect()
    });
    let seat_m = seat_point_m(spec);
    let seat_accel_m_per_s2 = seat_acceleration(&series, seat_m);
    Ok(SimulatedRun {
        spec: spec.clone(),
        result,
        series,
        static_loads_n: solver.static_wheel_loads_n(),
        road_m,
        seat_m,
        seat_accel_m_per_s2,
    })
}

/// The seat point `(x ahead of, y left of)` the body centre of mass [m]: the study's
/// `ride.seat_x_m`, `seat_y_m`, or without a `ride` block the driver's position above the
/// front axle on the left attachment line, `(a1, c)` (MODEL.md has no seat point).
pub fn seat_point_m(spec: &RunSpec) -> (f64, f64) {
    match &spec.ride {
        Some(r) => (r.seat_x_m, r.seat_y_m),
        None => (spec.vehicle.a1, spec.vehicle.c),
    }
}

/// Vertical acceleration of the body point `(x, y)` [m/s^2]: `z_B'' + x phi_B'' + y psi_B''`
/// (small angles; pitch positive front up, roll positive left up, MODEL.md 1).
fn seat_acceleration(series: &TimeSeries, (x, y): (f64, f64)) -> Vec<f64> {
    const _: () = assert!(NQ == 7, "z_B, phi_B, psi_B lead the coordinates");
    series
        .qdd
        .iter()
        .map(|a| a[0] + x * a[1] + y * a[2])
        .collect()
}

/// What the time-series pass of a sweep did.
#[derive(Debug, Clone, Default)]
pub struct SweepSeriesReport {
    /// Partitions written.
    pub written: u64,
    /// Partitions of this study already there, kept.
    pub kept: u64,
    /// Partitions of another study removed.
    pub removed: u64,
    /// Selected runs that failed, with the reason (their summary rows say so too).
    pub failed: Vec<(u64, String)>,
    /// The dataset directory.
    pub dir: PathBuf,
    /// The signal that stopped the pass before every selected run was written, if one did.
    pub stopped: Option<usize>,
}

/// Whether an existing partition is this study's run `run_id`, at this sampling step.
fn is_current(path: &Path, study: &Study, run_id: u64, sample_dt_s: f64) -> bool {
    read_stamp(path).is_some_and(|(hash, run)| {
        hash == study.hash && run.run_id == run_id && run.sample_dt_s == sample_dt_s
    })
}

/// The runs of `shard`'s share (run `N` belongs to it when its part `N / rows_per_part`
/// does) whose time series `outputs` selects, ascending.
fn selected_runs(
    study: &Study,
    outputs: &TimeSeriesOutputs,
    shard: Shard,
    rows_per_part: u64,
) -> Vec<u64> {
    let rows_per_part = rows_per_part.max(1);
    outputs
        .runs
        .ids(study.run_count())
        .into_iter()
        .filter(|&id| shard.owns(id / rows_per_part))
        .collect()
}

/// The manifest's record of the time-series pass of `outputs` for `shard`'s share as a sweep
/// starts: `on_disk` when it is an ended pass of the same runs at the same step (its files are
/// there), else a pass begun and not ended, which the pass marks ended when it ends.
pub(crate) fn planned_entry(
    study: &Study,
    outputs: &TimeSeriesOutputs,
    shard: Shard,
    rows_per_part: u64,
    on_disk: Option<SeriesEntry>,
) -> SeriesEntry {
    let planned = SeriesEntry {
        runs: selected_runs(study, outputs, shard, rows_per_part).len() as u64,
        sample_dt_s: outputs.sample_dt_s,
        complete: false,
    };
    match on_disk {
        Some(e)
            if e == SeriesEntry {
                complete: true,
                ..planned
            } =>
        {
            e
        }
        _ => planned,
    }
}

/// Writes the time series of the selected runs of this shard's share into
/// `out_dir/timeseries/run_id=N/part-00000.parquet`.
///
/// Run `N` belongs to the share when its part (`N / rows_per_part`) does. Partitions already
/// written for this study at this step are kept; those of another study (left by `--force`)
/// are replaced or removed. A run that fails is reported and skipped. When the stop flag
/// `stop` is set (SIGINT/SIGTERM), the runs not yet started are left out and
/// [`SweepSeriesReport::stopped`] says so: `--resume` writes them.
///
/// `held` is the lock of the shard whose series are written, which the caller holds for the
/// whole pass (the one [`run_study_holding`](crate::execute::runner::run_study_holding)
/// returns): a second writer of the share is refused while the series are written.
pub fn write_sweep_series(
    study: &Study,
    outputs: &TimeSeriesOutputs,
    out_dir: &Path,
    held: &crate::dataset::lock::ShardLock,
    rows_per_part: u64,
    pool: &rayon::ThreadPool,
    stop: Option<&std::sync::Arc<std::sync::atomic::AtomicUsize>>,
) -> Result<SweepSeriesReport, TimeSeriesError> {
    use crate::execute::options::stop_signal;
    let shard = held.shard();
    let rows_per_part = rows_per_part.max(1);
    let mine = |id: u64| shard.owns(id / rows_per_part);
    let selected = selected_runs(study, outputs, shard, rows_per_part);
    let mut report = SweepSeriesReport {
        dir: out_dir.join(TIMESERIES_DIR),
        ..SweepSeriesReport::default()
    };
    for (id, path) in list_partitions(out_dir)? {
        if mine(id)
            && selected.binary_search(&id).is_err()
            && !is_current(&path, study, id, outputs.sample_dt_s)
        {
            fs::remove_file(&path).map_err(OutputError::io(&path))?;
            if let Some(dir) = path.parent() {
                let _ = fs::remove_dir(dir); // only when empty
            }
            report.removed += 1;
        }
    }
    // The manifest says the pass began, and below that it ended: a kill in between leaves
    // `complete: false` for `status` to report.
    let mark = |complete: bool| -> Result<(), OutputError> {
        let path = out_dir.join(shard.manifest_name());
        let mut m = crate::dataset::manifest::Manifest::load(&path)?;
        let entry = SeriesEntry {
            runs: selected.len() as u64,
            sample_dt_s: outputs.sample_dt_s,
            complete,
        };
        if m.time_series != Some(entry) {
            m.time_series = Some(entry);
            // The time of the pass, by which `status` tells whether a later pass that ended
            // supersedes one of another split that did not (a finished share's resumed pass
            // rewrote its series and left the time of the sweep before).
            m.timings.updated_utc = crate::dataset::manifest::utc_now();
            m.store(out_dir)?;
        }
        Ok(())
    };
    // The selected runs whose partition is not this study's at this step; the others are kept.
    let todo: Vec<u64> = pool.install(|| {
        selected
            .par_iter()
            .copied()
            .filter(|&id| {
                let path = partition_path(out_dir, id);
                !(path.is_file() && is_current(&path, study, id, outputs.sample_dt_s))
            })
            .collect()
    });
    report.kept = (selected.len() - todo.len()) as u64;
    // A finished pass resumed again writes nothing (a read-only directory of finished results
    // can be resumed).
    if !todo.is_empty() {
        mark(false)?;
    }
    let outcomes: Vec<(u64, Option<Result<(), TimeSeriesError>>)> = pool.install(|| {
        todo.par_iter()
            .map(|&id| {
                if stop_signal(stop) != 0 {
                    return (id, None);
                }
                let path = partition_path(out_dir, id);
                let r = study
                    .run(id)
                    .map_err(TimeSeriesError::from)
                    .and_then(|spec| simulate_until_stopped(&spec, outputs.sample_dt_s, stop));
                // A run under way when the flag rose is abandoned, not written: `--resume`
                // writes it.
                if let Err(TimeSeriesError::Solve {
                    source: SolveError::Stopped { .. },
                    ..
                }) = r
                {
                    return (id, None);
                }
                let r = r.and_then(|run| Ok(write_file(&path, study, &run)?));
                (id, Some(r))
            })
            .collect()
    });
    for (id, r) in outcomes {
        let Some(r) = r else {
            report.stopped = Some(stop_signal(stop));
            continue;
        };
        match r {
            Ok(()) => report.written += 1,
            Err(TimeSeriesError::Output(e)) => return Err(e.into()),
            Err(e) => report.failed.push((id, e.to_string())),
        }
    }
    // A pass with nothing left to write (every selected run kept, or none selected in this
    // share) has ended too; `mark` writes only when the manifest says otherwise.
    if report.stopped.is_none() {
        mark(true)?;
    }
    Ok(report)
}

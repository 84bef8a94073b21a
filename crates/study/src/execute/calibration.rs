//! Estimates of a study's cost before it runs: the calibration of `ridesweep check` (a few
//! runs timed, scaled to the whole study) and the statistics of its axes.

use std::time::Instant;

use rayon::prelude::*;

use crate::dataset::output::Outcome;
use crate::{Study, StudyError};

use crate::execute::executor::Executor;
use crate::execute::runner::Faults;

/// Wall-time budget of [`calibrate`] [s]: `check` answers in about this long.
pub const CALIBRATION_BUDGET_S: f64 = 1.0;

/// Simulated time [s] of a calibration run's first, warm-up pass (at most `t_max_s`, and at
/// most [`CALIBRATION_FIRST_STEPS`] steps).
const CALIBRATION_FIRST_S: f64 = 0.02;

/// Most integration steps of the first pass: a tiny `solver.step_s` must not make it long.
const CALIBRATION_FIRST_STEPS: f64 = 2000.0;

/// Simulated time [s] of a run's first calibration pass: 0.02 s, its whole `t_max_s` if
/// shorter, and at most 2000 of its steps.
fn first_pass_s(spec: &crate::RunSpec) -> f64 {
    spec.t_max_s
        .min(CALIBRATION_FIRST_S)
        .min(CALIBRATION_FIRST_STEPS * spec.step_estimate_s())
}

/// Timing of a few runs, to size a study.
#[derive(Debug, Clone)]
pub struct Calibration {
    /// Runs timed.
    pub runs: usize,
    /// Of which failed (an error, a non-finite result or a panic).
    pub failed: usize,
    /// The first failures: run id and reason.
    pub failures: Vec<(u64, String)>,
    /// Estimated mean wall time of one whole run on one thread [s].
    pub mean_run_s: f64,
    /// Mean share of `t_max_s` the timed runs simulated (1 when they ran whole).
    pub simulated_fraction: f64,
    /// Least share of `t_max_s` a timed run that succeeded simulated (1 when all ran whole, 0
    /// when none succeeded): a run that fails later than that is not seen.
    pub least_simulated_fraction: f64,
    /// Threads the estimate assumes.
    pub threads: usize,
    /// Estimated wall time of the whole study [s].
    pub estimated_wall_s: f64,
}

/// [`calibrate_within`] with the budget of `check`, [`CALIBRATION_BUDGET_S`].
pub fn calibrate(study: &Study, pool: &rayon::ThreadPool, n: usize) -> Calibration {
    calibrate_within(study, pool, n, CALIBRATION_BUDGET_S)
}

/// Times `n` runs sampled evenly across the study on all threads of `pool` and extrapolates
/// to the whole study, in about `budget_s` of wall time whatever `t_max_s` is.
///
/// Each run is simulated first over `min(t_max_s, 0.02 s, 2000 steps)` (which also builds its solver),
/// then again over a duration grown by up to 8 times per pass while its share of the budget
/// (`budget_s threads / n`) allows; the last pass, scaled by `t_max_s` over its duration, is
/// the run's estimate. A run that fails in any pass counts as failed.
pub fn calibrate_within(
    study: &Study,
    pool: &rayon::ThreadPool,
    n: usize,
    budget_s: f64,
) -> Calibration {
    let total = study.run_count();
    let n = (n as u64).min(total).max(1);
    let ids: Vec<u64> = (0..n).map(|i| i * total / n).collect();
    let faults = Faults::default();
    let threads = pool.current_num_threads();
    let exec = Executor::new(study, threads, &faults);
    let per_run_s = budget_s * threads as f64 / ids.len() as f64;
    let timed: Vec<Result<(f64, f64), String>> = pool.install(|| {
        ids.par_iter()
            .map(|&id| {
                let spec = study.run(id).map_err(|e| e.to_string())?;
                time_run(&spec, per_run_s, |s| simulated(&exec, s))
            })
            .collect()
    });
    let ok: Vec<(f64, f64)> = timed
        .iter()
        .filter_map(|r| r.as_ref().ok().copied())
        .collect();
    let failures: Vec<(u64, String)> = ids
        .iter()
        .zip(&timed)
        .filter_map(|(&id, r)| r.as_ref().err().map(|why| (id, why.clone())))
        .collect();
    let mean = |f: fn(&(f64, f64)) -> f64| {
        if ok.is_empty() {
            0.0
        } else {
            ok.iter().map(f).sum::<f64>() / ok.len() as f64
        }
    };
    let mean_run_s = mean(|r| r.0);
    let longest_run_s = ok.iter().map(|r| r.0).fold(0.0, f64::max);
    Calibration {
        runs: timed.len(),
        failed: failures.len(),
        failures: failures.into_iter().take(5).collect(),
        mean_run_s,
        simulated_fraction: mean(|r| r.1),
        least_simulated_fraction: ok.iter().map(|r| r.1).reduce(f64::min).unwrap_or(0.0),
        threads,
        estimated_wall_s: wall_estimate_s(total, threads, mean_run_s, longest_run_s),
    }
}

/// `spec` simulated by `exec`, or why it failed.
fn simulated(exec: &Executor<'_>, spec: &crate::RunSpec) -> Result<(), String> {
    match exec.simulate(spec) {
        Outcome::Failed(why) => Err(why),
        _ => Ok(()),
    }
}

/// The estimated wall time [s] of `spec` on one thread, and the share of its `t_max_s` timed:
/// `simulate` of the run truncated to `min(t_max_s, 0.02 s, 2000 steps)` (which also builds
/// its solver), then again over a duration grown by up to 8 times per pass while `budget_s`
/// allows; the last pass, scaled by `t_max_s` over its duration, is the estimate.
fn time_run(
    spec: &crate::RunSpec,
    budget_s: f64,
    simulate: impl Fn(&crate::RunSpec) -> Result<(), String>,
) -> Result<(f64, f64), String> {
    let mut t = first_pass_s(spec);
    let mut spent = 0.0;
    loop {
        let start = Instant::now();
        simulate(&spec.truncated(t))?;
        let el = start.elapsed().as_secs_f64();
        spent += el;
        let remaining = budget_s - spent;
        if t >= spec.t_max_s || remaining < 2.0 * el {
            return Ok((el * spec.t_max_s / t, t / spec.t_max_s));
        }
        // At least doubles, so a day of simulated time takes some 22 passes.
        t = spec.t_max_s.min(t * (remaining / el.max(1e-9)).min(8.0));
    }
}

/// The cost of the passes of a sweep after its runs, estimated as [`calibrate`] estimates the
/// runs: the critical-speed searches and the time series.
#[derive(Debug, Clone, Default)]
pub struct PassEstimates {
    /// Searches of every `critical_speed` block.
    pub critical_searches: u64,
    /// Simulations one search takes, about: its scan points and the halvings of two brackets
    /// (the front and the rear onset) to `tolerance_kmh`, over the blocks.
    pub simulations_per_search: f64,
    /// Estimated wall time of the searches [s].
    pub critical_wall_s: f64,
    /// Runs with a time series.
    pub series_runs: u64,
    /// Estimated wall time of the time-series pass [s]: each selected run simulated again with
    /// sampling on and its file encoded.
    pub series_wall_s: f64,
    /// Why a timed search run or series failed, if one did.
    pub failure: Option<String>,
}

/// Estimates the critical-speed searches of `study` and its time series `series` (from the
/// study's `outputs.time_series` or `--time-series`) on the threads of `pool`, timing one run
/// per block at the middle of its speed range and up to two selected series, within about
/// `budget_s` of wall time.
pub fn calibrate_passes(
    study: &Study,
    pool: &rayon::ThreadPool,
    series: Option<&crate::timeseries::TimeSeriesOutputs>,
    budget_s: f64,
) -> PassEstimates {
    let threads = pool.current_num_threads().max(1) as u64;
    let blocks = study.critical_blocks();
    let ids: Vec<u64> = series
        .map(|ts| ts.runs.ids(study.run_count()))
        .unwrap_or_default();
    let timed_series: Vec<u64> = match ids.len() {
        0 => Vec::new(),
        1 => vec![ids[0]],
        n => vec![ids[0], ids[n / 2]],
    };
    let jobs = blocks.len() + timed_series.len();
    let mut out = PassEstimates {
        series_runs: ids.len() as u64,
        ..PassEstimates::default()
    };
    if jobs == 0 {
        return out;
    }
    let each_s = budget_s / jobs as f64;
    let faults = Faults::default();
    let exec = Executor::new(study, threads as usize, &faults);
    let mut weighted_sims = 0.0;
    for block in blocks {
        let search = &block.search;
        let n = block.combination_count();
        let points = search.scan_points.max(2) as f64;
        let span = (search.hi_kmh - search.lo_kmh) / (points - 1.0);
        let halvings = (span / search.tolerance_kmh).log2().ceil().max(0.0);
        let sims = points + 2.0 * halvings;
        let mid = 0.5 * (search.lo_kmh + search.hi_kmh);
        // On a thread of the pool, so that the executor keeps one solver for the passes, as a
        // search keeps one for its combination.
        let run_s = block
            .combination_at(n / 2, mid)
            .map_err(|e| e.to_string())
            .and_then(|spec| pool.install(|| time_run(&spec, each_s, |s| simulated(&exec, s))));
        match run_s {
            Ok((run_s, _)) => {
                out.critical_wall_s += n.div_ceil(threads) as f64 * sims * run_s;
            }
            Err(why) => out.failure = out.failure.or(Some(why)),
        }
        out.critical_searches += n;
        weighted_sims += sims * n as f64;
    }
    if out.critical_searches > 0 {
        out.simulations_per_search = weighted_sims / out.critical_searches as f64;
    }
    if let Some(ts) = series {
        let mut total = 0.0;
        let mut timed = 0usize;
        for &id in &timed_series {
            let timing = study.run(id).map_err(|e| e.to_string()).and_then(|spec| {
                time_run(&spec, each_s, |s| {
                    let run = crate::execute::series::simulate(s, ts.sample_dt_s)
                        .map_err(|e| e.to_string())?;
                    crate::dataset::timeseries::file_bytes(std::path::Path::new("-"), study, &run)
                        .map(|_| ())
                        .map_err(|e| e.to_string())
                })
            });
            match timing {
                Ok((s, _)) => {
                    total += s;
                    timed += 1;
                }
                Err(why) => out.failure = out.failure.or(Some(why)),
            }
        }
        if timed > 0 {
            let mean = total / timed as f64;
            out.series_wall_s = out.series_runs.div_ceil(threads) as f64 * mean;
        }
    }
    out
}

/// Wall time [s] of `total` runs of `mean_run_s` each on `threads` threads: `ceil(total /
/// threads)` runs one after another on the busiest thread (so fewer runs than threads take a
/// whole run, not a fraction of one), and never less than the longest run timed.
fn wall_estimate_s(total: u64, threads: usize, mean_run_s: f64, longest_run_s: f64) -> f64 {
    let rounds = total.div_ceil(threads.max(1) as u64);
    (rounds as f64 * mean_run_s).max(longest_run_s)
}

/// Range and count of the values of one axis over all runs.
#[derive(Debug, Clone)]
pub struct AxisStats {
    /// Axis path.
    pub path: String,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// Number of distinct values, at most [`MAX_DISTINCT`].
    pub distinct: usize,
    /// Whether the axis has more than [`MAX_DISTINCT`] distinct values.
    pub more_distinct: bool,
    /// A text-valued axis: its distinct texts, sorted (empty for a numeric axis; `min` and
    /// `max` are then infinite).
    pub texts: Vec<&'static str>,
    /// Runs in which the axis is set.
    pub runs: u64,
}

/// Most distinct values counted per axis ([`AxisStats::distinct`]): a sampled axis of 1e8 runs
/// has 1e8 of them, and a set of them would take gigabytes.
pub const MAX_DISTINCT: usize = 1_000_000;

/// Statistics of every axis over all runs of the study (in parallel on `pool`); `progress`
/// hears the runs done so far.
pub fn axis_stats(
    study: &Study,
    pool: &rayon::ThreadPool,
    progress: Option<&crate::spec::CheckProgress<'_>>,
) -> Result<Vec<AxisStats>, StudyError> {
    use std::collections::{BTreeSet, HashSet};
    use std::sync::atomic::{AtomicU64, Ordering};
    const BLOCK: u64 = 1 << 14;
    let axes = study.axes();
    /// Per axis: min, max, distinct values, runs that set it, texts, more than MAX_DISTINCT.
    type Stat = (f64, f64, HashSet<u64>, u64, BTreeSet<&'static str>, bool);
    type Acc = Vec<Stat>;
    let empty = || -> Acc {
        vec![
            (
                f64::INFINITY,
                f64::NEG_INFINITY,
                HashSet::new(),
                0,
                BTreeSet::new(),
                false,
            );
            axes.len()
        ]
    };
    let insert = |a: &mut Stat, bits| {
        if a.2.len() < MAX_DISTINCT {
            a.2.insert(bits);
        } else if !a.2.contains(&bits) {
            a.5 = true;
        }
    };
    let total = study.run_count();
    let done = AtomicU64::new(0);
    let merged: Acc = pool.install(|| {
        (0..total.div_ceil(BLOCK))
            .into_par_iter()
            .try_fold(empty, |mut acc, b| {
                let ids = b * BLOCK..((b + 1) * BLOCK).min(total);
                let len = ids.end - ids.start;
                for id in ids {
                    let spec = study.run(id)?;
                    for (a, v) in acc.iter_mut().zip(&spec.axis_values) {
                        if let Some(v) = *v {
                            a.0 = a.0.min(v);
                            a.1 = a.1.max(v);
                            insert(a, v.to_bits());
                            a.3 += 1;
                        }
                    }
                    for (a, t) in acc.iter_mut().zip(&spec.axis_texts) {
                        if let Some(t) = *t {
                            a.4.insert(t);
                            a.3 += 1;
                        }
                    }
                }
                let now = done.fetch_add(len, Ordering::Relaxed) + len;
                if let Some(progress) = progress {
                    progress(now, total);
                }
                Ok::<_, StudyError>(acc)
            })
            .try_reduce(empty, |mut a, b| {
                for (x, y) in a.iter_mut().zip(b) {
                    x.0 = x.0.min(y.0);
                    x.1 = x.1.max(y.1);
                    x.5 |= y.5;
                    for bits in y.2 {
                        insert(x, bits);
                    }
                    x.3 += y.3;
                    x.4.extend(y.4);
                }
                Ok(a)
            })
    })?;
    Ok(axes
        .iter()
        .zip(merged)
        .map(|(path, (min, max, set, runs, texts, capped))| AxisStats {
            path: path.clone(),
            min,
            max,
            distinct: set.len() + texts.len(),
            more_distinct: capped,
            runs,
            texts: texts.into_iter().collect(),
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 1-run study on 2 threads was estimated at half its run.
    #[test]
    fn the_wall_time_is_whole_runs_per_thread_and_at_least_the_longest_run() {
        assert_eq!(wall_estimate_s(1, 2, 7.5, 7.5), 7.5);
        assert_eq!(wall_estimate_s(3, 2, 2.0, 2.5), 4.0);
        assert_eq!(wall_estimate_s(2, 8, 1.0, 3.0), 3.0);
        assert_eq!(wall_estimate_s(1000, 4, 0.5, 0.9), 125.0);
    }

    /// With `solver.step_s` 1e-6 s the first pass covered 0.02 s, 20,000 steps per run, and
    /// `check` took a minute; it now stops at 2000 steps (the default's 8 ms steps keep 0.02 s).
    #[test]
    fn the_first_pass_is_a_few_thousand_steps_at_most() {
        let study = |step: &str| {
            let text = format!(
                r#"{{ "name": "s", "vehicle": {{ "preset": "gaz66" }}, "speed_kmh": 60, "t_max_s": 1.0,
  "road": {{ "kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.5 }}{step} }}"#
            );
            Study::from_json_str(&text, std::path::Path::new("s.json")).unwrap()
        };
        let fine = study(r#", "solver": { "step_s": 1e-6 }"#).run(0).unwrap();
        assert!((first_pass_s(&fine) - 2000.0 * 1e-6).abs() < 1e-15);
        let default = study("").run(0).unwrap();
        assert_eq!(first_pass_s(&default), CALIBRATION_FIRST_S);
    }

    /// `check` left the critical-speed searches and the time series out of its estimate
    /// (0.60 ms for a sweep of 2 to 3 s, found by a review). The passes are estimated now; the
    /// simulations per search (33 scan points, then two brackets of 2.5 km/h halved 8 times to
    /// 0.01 km/h: 49) are about what the searches take.
    #[test]
    fn the_passes_after_the_runs_are_estimated() {
        let text = r#"{ "name": "p", "vehicle": { "preset": "gaz66" }, "speed_kmh": 60, "t_max_s": 2.0,
  "road": { "kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.5 },
  "outputs": { "time_series": { "runs": [0, 1], "sample_dt_s": 0.01 } },
  "sweep": [ { "grid": { "speed_kmh": [50, 70] } },
             { "critical_speed": { "speed_kmh": [20, 100], "tolerance_kmh": 0.01, "scan_points": 33 },
               "grid": { "road.amplitude_m": [0.065, 0.08] } } ] }"#;
        let study = Study::from_json_str(text, std::path::Path::new("p.json")).unwrap();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let series = crate::timeseries::study_outputs(&study).unwrap();
        let p = calibrate_passes(&study, &pool, series.as_ref(), 0.2);
        assert_eq!(p.failure, None);
        assert_eq!((p.critical_searches, p.series_runs), (2, 2));
        assert_eq!(p.simulations_per_search, 49.0);
        assert!(p.critical_wall_s > 0.0 && p.series_wall_s > 0.0, "{p:?}");
        // One search per thread: the estimate is one search's 49 runs of a 2-s run, which
        // take longer than one run (a run at 60 km/h is at least a millisecond).
        assert!(p.critical_wall_s > 49.0 * 1e-4, "{p:?}");
        let tmp = tempfile::tempdir().unwrap();
        let shard = crate::definition::shard::Shard::ALL;
        crate::execute::critical::run_critical(&study, tmp.path(), &pool, shard, None).unwrap();
        for k in 0..2 {
            let path = tmp.path().join(format!("critical/part-0000{k}.parquet"));
            let file = std::fs::File::open(path).unwrap();
            let batch =
                parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file)
                    .unwrap()
                    .build()
                    .unwrap()
                    .next()
                    .unwrap()
                    .unwrap();
            let sims = batch.column_by_name("simulations").unwrap();
            let sims = arrow_array::cast::AsArray::as_primitive::<arrow_array::types::UInt32Type>(
                sims.as_ref(),
            );
            let taken = f64::from(sims.value(0));
            assert!(
                (taken - 49.0).abs() <= 6.0,
                "combination {k}: {taken} simulations"
            );
        }
        // No pass: nothing estimated.
        let plain = Study::from_json_str(
            &text.replace(
                r#""outputs": { "time_series": { "runs": [0, 1], "sample_dt_s": 0.01 } },"#,
                "",
            ),
            std::path::Path::new("p.json"),
        )
        .unwrap();
        let q = calibrate_passes(&plain, &pool, None, 0.2);
        assert_eq!((q.series_runs, q.series_wall_s), (0, 0.0));
    }
}

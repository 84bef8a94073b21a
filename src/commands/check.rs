//! `ridesweep check`: what a study holds and what it will cost.

use crate::exit::Result;
use ridesweep_study::Study;
use ridesweep_study::plot::short;
use ridesweep_study::progress::{CheckLine, ProgressMode, human_duration};
use ridesweep_study::runner::{CALIBRATION_BUDGET_S, calibrate, calibrate_passes, thread_pool};

use super::study_warnings;
use crate::{Exit, tables};

pub fn check(
    study: Study,
    threads: Option<usize>,
    calibration_runs: usize,
    audit: Option<usize>,
) -> Result<Exit> {
    for w in ridesweep_study::sensitivity::warnings(&study) {
        say!("{w}");
    }
    let pool = thread_pool(threads)?;
    let mut lines = vec![format!("study: {} ({})", study.name, study.path.display())];
    if let Some(d) = &study.description {
        lines.push(format!("  {d}"));
    }
    lines.push(format!("hash: {}", study.hash));
    lines.push(format!("runs: {}", study.run_count()));
    let line = CheckLine::new(ProgressMode::detect(false)).counting();
    let report = |done, total| line.report(done, total);
    let stats = ridesweep_study::runner::axis_stats(&study, &pool, Some(&report))?;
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
            if !s.texts.is_empty() {
                lines.push(format!(
                    "  {:width$}  {} values: {}{runs}",
                    s.path,
                    s.distinct,
                    s.texts.join(", ")
                ));
                continue;
            }
            let distinct = if s.more_distinct {
                format!("over {}", s.distinct)
            } else {
                s.distinct.to_string()
            };
            lines.push(format!(
                "  {:width$}  {distinct} values from {} to {}{unit}{runs}",
                s.path,
                tables::num(s.min),
                tables::num(s.max)
            ));
        }
    }
    let series = ridesweep_study::timeseries::study_outputs(&study)?;
    for w in study_warnings(&study, series.as_ref()) {
        lines.push(format!("warning: {w}"));
    }
    if let Some(ts) = &series {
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
    // The passes after the runs: the critical-speed searches and the time series.
    let passes = calibrate_passes(&study, &pool, series.as_ref(), CALIBRATION_BUDGET_S);
    let threads_words = |n: usize| format!("{n} thread{}", if n == 1 { "" } else { "s" });
    let mut pass_lines = Vec::new();
    // A timed run that failed leaves its pass without an estimate (not 0.00 ms).
    let estimate = |wall_s: f64| {
        if wall_s == 0.0 && passes.failure.is_some() {
            "unknown".to_owned()
        } else {
            human_duration(wall_s)
        }
    };
    if passes.critical_searches > 0 {
        pass_lines.push(format!(
            "estimated critical-speed searches: {} on {} ({} searches of about {:.0} simulations each, one run per block timed at the middle of its speed range)",
            estimate(passes.critical_wall_s),
            threads_words(pool.current_num_threads()),
            passes.critical_searches,
            passes.simulations_per_search
        ));
    }
    if passes.series_runs > 0 {
        pass_lines.push(format!(
            "estimated time-series pass: {} on {} ({} runs simulated again with sampling on, their files encoded)",
            estimate(passes.series_wall_s),
            threads_words(pool.current_num_threads()),
            passes.series_runs
        ));
    }
    if let Some(why) = &passes.failure {
        pass_lines.push(format!("a timed search run or time series failed: {why}"));
    }
    if study.run_count() == 0 {
        lines.extend(pass_lines);
        return tables::print_lines(lines);
    }
    let cal = calibrate(&study, &pool, calibration_runs);
    let failed = if cal.failed > 0 {
        format!(", {} of them failed", cal.failed)
    } else {
        String::new()
    };
    // The share of t_max_s the runs were timed over, from the least to the mean: a run that
    // fails after it is not seen by `check` (its time budget decides how far a run goes).
    let scaled = if cal.simulated_fraction < 1.0 {
        let least = 100.0 * cal.least_simulated_fraction;
        let mean = 100.0 * cal.simulated_fraction;
        let over = if format!("{least:.2}") == format!("{mean:.2}") {
            format!("{mean:.2} %")
        } else {
            format!("{least:.2} % (mean {mean:.2} %)")
        };
        format!(
            ", timed over {over} of t_max_s and scaled; a run that fails after that is not seen here"
        )
    } else {
        String::new()
    };
    let threads = threads_words(cal.threads);
    let runs = format!(
        "{} calibration run{}",
        cal.runs,
        if cal.runs == 1 { "" } else { "s" }
    );
    if cal.failed == cal.runs {
        let all = if cal.runs == 1 {
            "the calibration run failed".to_owned()
        } else {
            format!("all {runs} failed")
        };
        lines.push(format!("estimated wall time: unknown on {threads} ({all})"));
    } else {
        lines.push(format!(
            "estimated wall time: {} on {threads} ({runs}{failed}, {} per run{scaled})",
            human_duration(cal.estimated_wall_s),
            human_duration(cal.mean_run_s)
        ));
    }
    for (id, why) in &cal.failures {
        lines.push(format!("calibration run {id} failed: {why}"));
    }
    // The total only where every part of it is known.
    let has_passes = !pass_lines.is_empty();
    lines.extend(pass_lines);
    if has_passes && cal.failed < cal.runs && passes.failure.is_none() {
        lines.push(format!(
            "estimated wall time of the sweep with its passes: {}",
            human_duration(cal.estimated_wall_s + passes.critical_wall_s + passes.series_wall_s)
        ));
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

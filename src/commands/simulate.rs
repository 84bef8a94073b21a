//! `ridesweep simulate`: one run's time series and plots.

use crate::exit::Result;
use ridesweep_study::plot::{road_description, short};

use super::run::default_out_dir;
use crate::{Exit, SimulateArgs, UsageError, tables};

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

/// `--window 0.5,2` and `--scale-from S` as the plots' window of a run of `t_max_s`: without
/// `--scale-from`, the y-scales leave out spikes shorter than
/// [`SPIKE_S`](ridesweep_study::plot::SPIKE_S); with it, they fit every sample from `S` on.
fn parse_window(
    window: Option<&str>,
    scale_from: Option<f64>,
    t_max_s: f64,
) -> Result<ridesweep_study::plot::RunWindow> {
    let (scale_from_s, spike_s) = match scale_from {
        Some(s) => (s, 0.0),
        None => (0.0, ridesweep_study::plot::SPIKE_S),
    };
    let bad = |s: &str| {
        UsageError(format!(
            "invalid --window `{s}`: expected T0,T1 in seconds with 0 <= T0 < T1 <= {} (the run's t_max_s), e.g. 0.5,2",
            short(t_max_s)
        ))
    };
    if !scale_from_s.is_finite() || scale_from_s < 0.0 || scale_from_s >= t_max_s {
        return Err(UsageError(format!(
            "invalid --scale-from `{scale_from_s}`: expected seconds from 0 to below {} (the run's t_max_s), e.g. 0.05",
            short(t_max_s)
        ))
        .into());
    }
    let (t0, t1) = match window {
        None => (0.0, t_max_s),
        Some(s) => {
            let (a, b) = s.split_once(',').ok_or_else(|| bad(s))?;
            let t0: f64 = a.trim().parse().map_err(|_| bad(s))?;
            let t1: f64 = b.trim().parse().map_err(|_| bad(s))?;
            if t0.is_nan() || t1.is_nan() || t0 < 0.0 || t0 >= t1 || t1 > t_max_s {
                return Err(bad(s).into());
            }
            (t0, t1)
        }
    };
    Ok(ridesweep_study::plot::RunWindow {
        t0_s: t0,
        t1_s: t1,
        scale_from_s: scale_from_s.min(t1),
        spike_s,
    })
}

pub fn simulate(args: SimulateArgs) -> Result<Exit> {
    use ridesweep_study::timeseries::{self, TIMESERIES_FILE};
    let wheels = parse_wheels(&args.wheels)?;
    let study = args.set.load(&args.study, false)?;
    let spec = study.run(args.run)?;
    let window = parse_window(args.window.as_deref(), args.scale_from, spec.t_max_s)?;
    let out = args.out.unwrap_or_else(|| {
        default_out_dir(&study.name)
            .join("simulate")
            .join(format!("run-{}", args.run))
    });
    if out.exists() && !out.is_dir() {
        return Err(UsageError(format!(
            "--out {}: names an existing file, not a directory: give a directory (it is created if missing), or delete the file",
            out.display()
        ))
        .into());
    }
    // Into a sweep's own folders (`summary/`, `runs/`, ...) or beside its manifest, the time
    // series and the figures would join that dataset's files (a glob of `summary/*.parquet`
    // would read the time series as a part); the default, `DIR/simulate/run-N`, is outside them.
    if let Some((dataset, folder)) = ridesweep_study::dataset::owning_dataset(&out) {
        return Err(UsageError(format!(
            "--out {}: lies in {}'s `{folder}`, which `ridesweep run` owns (the time series and figures would join that dataset's files); give a directory outside it, e.g. {}",
            out.display(),
            dataset.display(),
            dataset.join("simulate").join(format!("run-{}", args.run)).display()
        ))
        .into());
    }
    if ridesweep_study::manifest::list_manifests(&out).is_ok_and(|(m, _)| !m.is_empty()) {
        return Err(UsageError(format!(
            "--out {}: is the result directory of a sweep (it holds its manifest); give a directory of its own, e.g. {}",
            out.display(),
            out.join("simulate").join(format!("run-{}", args.run)).display()
        ))
        .into());
    }
    // A step that does not fit the run is the option's fault: name it.
    let run = timeseries::simulate(&spec, args.sample_dt).map_err(|e| match e {
        timeseries::TimeSeriesError::SampleStep { .. } => {
            crate::exit::Failure::from(UsageError(format!("invalid --sample-dt: {e}")))
        }
        e => e.into(),
    })?;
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
    let files = ridesweep_study::plot::run_plots(&out, &run, &title, &road, &wheels, window)?;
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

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

pub fn simulate(args: SimulateArgs) -> Result<Exit> {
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

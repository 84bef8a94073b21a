//! `ridesweep plot` and `ridesweep report`: figures and the HTML page of a result directory.

use crate::exit::Result;
use ridesweep_study::plot::Summary;

use crate::{Exit, tables};

pub fn plot(dir: &std::path::Path) -> Result<Exit> {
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

pub fn report(dir: &std::path::Path) -> Result<Exit> {
    let out = ridesweep_study::report::write_report(dir)?;
    let mut lines: Vec<String> = out
        .plots
        .iter()
        .map(|f| format!("wrote {}", f.display()))
        .collect();
    lines.push(format!("wrote {}", out.index.display()));
    tables::print_lines(lines)
}

//! `ridesweep analyze`: the sensitivity tables it prints.

use crate::exit::Result;

use crate::{Exit, tables};

/// Width of the parameter column of the `analyze` tables: the longest name, at least
/// `"parameter"`.
fn parameter_width<'a>(names: impl Iterator<Item = &'a str>) -> usize {
    names.map(str::len).max().unwrap_or(9).max(9)
}

pub fn analyze(
    dir: &std::path::Path,
    options: &ridesweep_study::sensitivity::Options,
) -> Result<Exit> {
    use ridesweep_study::sensitivity::Analysis;
    let analysis = ridesweep_study::sensitivity::analyze(dir, options)?;
    // The level as given, to the digits it has (0.999999999 read "100 %").
    let pct = (options.confidence * 1e11).round() / 1e9;
    let mut lines = Vec::new();
    match &analysis {
        Analysis::Sobol {
            indices,
            second_order,
            constant,
            base_rows,
            ..
        } => {
            lines.push(format!(
                "sobol indices, {base_rows} base rows, +- {pct} % half-widths ({} resamples)",
                options.resamples
            ));
            let width = parameter_width(indices.iter().map(|r| r.parameter.as_str()));
            let mut last = "";
            for r in indices {
                if r.output != last {
                    lines.push(format!("{}:", r.output));
                    lines.push(format!(
                        "  {:width$}  {:>17}  {:>17}",
                        "parameter", "S1", "ST"
                    ));
                    last = &r.output;
                }
                lines.push(format!(
                    "  {:width$}  {:>8.4} +- {:<6.4}  {:>8.4} +- {:<6.4}",
                    r.parameter, r.s1, r.s1_conf, r.st, r.st_conf
                ));
            }
            for r in second_order {
                lines.push(format!(
                    "{}: S2({}, {}) = {:.4} +- {:.4}",
                    r.output, r.parameter_i, r.parameter_j, r.s2, r.s2_conf
                ));
            }
            for c in constant {
                lines.push(format!("{c}: constant over the design, no indices"));
            }
            lines.push(format!(
                "wrote {}/sensitivity/sobol.parquet, sobol_convergence.parquet{}",
                dir.display(),
                if second_order.is_empty() {
                    ""
                } else {
                    ", sobol_s2.parquet"
                }
            ));
        }
        Analysis::Morris { rows, trajectories } => {
            lines.push(format!(
                "morris statistics, {trajectories} trajectories, mu* +- {pct} % half-width"
            ));
            let width = parameter_width(rows.iter().map(|r| r.parameter.as_str()));
            let mut last = "";
            for r in rows {
                if r.output != last {
                    lines.push(format!("{}:", r.output));
                    lines.push(format!(
                        "  {:width$}  {:>12}  {:>25}  {:>12}",
                        "parameter", "mu", "mu*", "sigma"
                    ));
                    last = &r.output;
                }
                lines.push(format!(
                    "  {:width$}  {:>12.5e}  {:>12.5e} +- {:<9.3e}  {:>12.5e}",
                    r.parameter, r.mu, r.mu_star, r.mu_star_conf, r.sigma
                ));
            }
            lines.push(format!(
                "wrote {}/sensitivity/morris.parquet",
                dir.display()
            ));
        }
        Analysis::Centered { rows, steps } => centered_lines(&mut lines, rows, *steps, dir),
    }
    tables::print_lines(lines)
}

/// The table that `analyze` prints for a centered parameter study.
fn centered_lines(
    lines: &mut Vec<String>,
    rows: &[ridesweep_study::sensitivity::CenteredRow],
    steps: u64,
    dir: &std::path::Path,
) {
    lines.push(format!(
        "centered parameter study, {steps} step(s) each side: central-difference slopes at one step"
    ));
    let width = parameter_width(rows.iter().map(|r| r.parameter.as_str()));
    let mut last = "";
    for r in rows {
        if r.output != last {
            lines.push(format!(
                "{} (at the centre {:.6e}):",
                r.output, r.slopes.y_center
            ));
            lines.push(format!(
                "  {:width$}  {:>12}  {:>12}  {:>12}  {:>12}  {:>10}",
                "parameter", "center", "slope", "slope -", "slope +", "elasticity"
            ));
            last = &r.output;
        }
        let e = r
            .slopes
            .elasticity
            .map_or_else(|| "-".to_owned(), |e| format!("{e:.4}"));
        lines.push(format!(
            "  {:width$}  {:>12.5e}  {:>12.5e}  {:>12.5e}  {:>12.5e}  {:>10}",
            r.parameter, r.center, r.slopes.slope, r.slopes.slope_minus, r.slopes.slope_plus, e
        ));
    }
    lines.push(format!(
        "wrote {}/sensitivity/centered.parquet",
        dir.display()
    ));
}

//! The centered analysis of `ridesweep analyze`: the outputs of a centered design read from
//! the summary, the slopes of [`crate::definition::centered`] per output and parameter, and the
//! `centered.parquet` table.

use std::path::Path;
use std::sync::Arc;

use arrow_array::{ArrayRef, Float64Array, UInt64Array};

use crate::analyze::analysis::{AnalyzeError, DesignInfo};
use crate::analyze::summary_scan::scan;
use crate::analyze::tables::{numbers, strings, write_table};
use crate::definition::centered::{Centered, Slopes};

/// One row of `centered.parquet`.
#[derive(Debug, Clone, PartialEq)]
pub struct CenteredRow {
    /// Output column.
    pub output: String,
    /// Parameter (axis path).
    pub parameter: String,
    /// Its centre value.
    pub center: f64,
    /// Its step `h`.
    pub step: f64,
    /// The slopes.
    pub slopes: Slopes,
}

/// Analyses a centered design: reads the outputs of its runs and gives the slopes per output
/// and parameter (outputs in the order given, parameters in file order).
pub(crate) fn analyze(
    dir: &Path,
    design: &DesignInfo,
    c: &Centered,
    outputs: &[String],
) -> Result<Vec<CenteredRow>, AnalyzeError> {
    let runs = c.len() as usize;
    let mut y = vec![vec![0.0; runs]; outputs.len()];
    scan(dir, design, outputs, |local, values| {
        for (k, v) in values.iter().enumerate() {
            y[k][local as usize] = *v;
        }
    })?;
    let mut rows = Vec::new();
    for (k, output) in outputs.iter().enumerate() {
        for (j, s) in c.slopes(&y[k]).into_iter().enumerate() {
            rows.push(CenteredRow {
                output: output.clone(),
                parameter: design.parameters[j].clone(),
                center: c.center(j),
                step: c.step(j),
                slopes: s,
            });
        }
    }
    Ok(rows)
}

/// Writes `centered.parquet`.
pub(crate) fn write(path: &Path, rows: &[CenteredRow], steps: u64) -> Result<(), AnalyzeError> {
    let elasticity: ArrayRef = Arc::new(Float64Array::from_iter(
        rows.iter().map(|r| r.slopes.elasticity),
    ));
    write_table(
        path,
        vec![
            ("output", strings(rows, |r| &r.output)),
            ("parameter", strings(rows, |r| &r.parameter)),
            ("center", numbers(rows, |r| r.center)),
            ("step", numbers(rows, |r| r.step)),
            (
                "steps",
                Arc::new(UInt64Array::from_iter_values(rows.iter().map(|_| steps))),
            ),
            ("y_center", numbers(rows, |r| r.slopes.y_center)),
            ("slope", numbers(rows, |r| r.slopes.slope)),
            ("slope_minus", numbers(rows, |r| r.slopes.slope_minus)),
            ("slope_plus", numbers(rows, |r| r.slopes.slope_plus)),
            (
                "slope_per_unit_fraction",
                numbers(rows, |r| r.slopes.slope_per_unit_fraction),
            ),
            ("elasticity", elasticity),
        ],
    )
}

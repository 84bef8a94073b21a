//! The centered analysis of `ridesweep analyze`: the outputs of a centered design read from
//! the summary and the slopes of [`crate::definition::centered`] per output and parameter
//! (`centered.parquet` is written by [`crate::analyze::tables`]).

use std::path::Path;

use crate::analyze::analysis::{AnalyzeError, CenteredRow, DesignInfo};
use crate::analyze::summary_scan::scan;
use crate::definition::centered::Centered;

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

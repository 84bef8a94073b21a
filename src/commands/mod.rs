//! One module per command (or group of commands); `main.rs` holds the clap definition and
//! the dispatch. The text tables of `list`, `modes`, `compare` and `status` are in
//! `crate::tables`.

pub mod analyze;
pub mod check;
pub mod plot;
pub mod run;
pub mod simulate;

use ridesweep_study::Study;
use ridesweep_study::timeseries::TimeSeriesOutputs;

/// The warnings of a study (costly or pointless values), with that of its time series.
pub fn study_warnings(
    study: &Study,
    series: Option<&TimeSeriesOutputs>,
) -> Vec<ridesweep_study::spec::Warning> {
    let mut out = study.warnings().to_vec();
    if let Some(ts) = series {
        let runs = ts.runs.ids(study.run_count()).len() as u64;
        let bytes = 8 * ridesweep_study::timeseries::columns().len();
        out.extend(study.time_series_warning(runs, ts.sample_dt_s, bytes));
    }
    out
}

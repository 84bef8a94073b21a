//! One module per command (or group of commands); `main.rs` holds the clap definition and
//! the dispatch. The text tables of `list`, `modes`, `compare` and `status` are in
//! `crate::tables`.

pub mod analyze;
pub mod check;
pub mod export;
pub mod plot;
pub mod run;
pub mod simulate;
pub mod vehicle;

use ridesweep_study::Study;
use ridesweep_study::timeseries::TimeSeriesOutputs;

/// Warnings printed in full; the rest are counted (a study of 10,000 blocks that each
/// repeated a value printed 11,040 lines).
const SHOWN_WARNINGS: usize = 20;

/// The warnings of a study (costly or pointless values), with that of its time series: the
/// first [`SHOWN_WARNINGS`], then one that counts the others.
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
    if out.len() > SHOWN_WARNINGS {
        let more = out.len() - SHOWN_WARNINGS;
        out.truncate(SHOWN_WARNINGS);
        out.push(ridesweep_study::spec::Warning {
            key: study.path.display().to_string(),
            message: format!(
                "{more} more warnings not shown; mend the ones above and `ridesweep check` the study again"
            ),
        });
    }
    out
}

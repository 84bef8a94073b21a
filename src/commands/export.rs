//! `ridesweep export DIR --long [--out FILE]`: the summary as a tidy long Parquet table.

use std::path::PathBuf;

use clap::Args;
use ridesweep_study::view::export::{long_output_path, write_long};

use crate::exit::Result;
use crate::{Exit, UsageError, tables};

/// The arguments of `ridesweep export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// The output directory of `ridesweep run`
    pub dir: PathBuf,
    /// Write the long (tidy) table: one row per run, wheel and per-wheel metric (run_id, the
    /// axes, status, wheel, metric, unit, value)
    #[arg(long)]
    pub long: bool,
    /// The Parquet file to write (default DIR/summary_long.parquet; not inside DIR's own
    /// folders)
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

/// Writes the long table.
pub fn export(args: ExportArgs) -> Result<Exit> {
    if !args.long {
        return Err(UsageError(
            "ridesweep export writes the long table: pass --long (the summary itself is already Parquet in DIR/summary/)".to_owned(),
        )
        .into());
    }
    let out = long_output_path(&args.dir, args.out.as_deref()).map_err(UsageError)?;
    let n = write_long(&args.dir, &out)?;
    // A dataset still being computed (a shard not yet run, a sweep stopped) exports the runs
    // that are done; say so, as the report does, so that a partial table is not taken for the
    // study.
    let missing = n.study_runs.saturating_sub(n.runs as u64);
    if missing > 0 {
        say!(
            "ridesweep: warning: {}: {} of the study's {} runs are not computed yet; the long table holds the {} that are done (finish them with `ridesweep run STUDY --out {} --resume`, and export again)",
            args.dir.display(),
            missing,
            n.study_runs,
            n.runs,
            args.dir.display()
        );
    }
    tables::print_lines([format!(
        "wrote {} ({} rows: {} runs x per-wheel metrics x 4 wheels)",
        out.display(),
        n.rows,
        n.runs
    )])
}

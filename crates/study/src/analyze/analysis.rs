//! What an analysis holds and how it can fail: the options, the result rows, the designs of a
//! study and the error. Apart from the estimators (`sensitivity`) so that the summary scan and
//! the table writer use them without importing the analysis itself.

use std::path::PathBuf;

use thiserror::Error;

use crate::dataset::output::OutputError;
use crate::definition::error::StudyError;
use crate::definition::sample::Structured;

pub use crate::dataset::SENSITIVITY_DIR;

/// Prefixes of the columns analysed by default (when present and never null).
pub(crate) const DEFAULT_PREFIXES: [&str; 7] = [
    "t_lc_",
    "r_max_",
    "dyn_load_rms_",
    "body_accel_rms",
    "wk_rms_",
    "vdv_",
    "crest_factor_",
];

/// Why a result directory could not be analysed.
#[derive(Debug, Error)]
pub enum AnalyzeError {
    /// The directory has no manifest.
    #[error("{dir}: no manifest.json: give the directory that `ridesweep run` wrote")]
    NoManifest {
        /// The directory.
        dir: PathBuf,
    },
    /// Reading the summary or the manifest failed.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// The recorded study no longer loads.
    #[error(transparent)]
    Study(#[from] StudyError),
    /// The study file is not the one that was run.
    #[error(
        "{dir}: {file} has changed since it was run (its hash differs from the manifest's): analyze with the study file that was run"
    )]
    StudyChanged {
        /// The directory.
        dir: PathBuf,
        /// The study file recorded in the manifest.
        file: PathBuf,
    },
    /// The study has no sensitivity design.
    #[error(
        "{dir}: the study has no `sobol` or `morris` sample block and no `centered` block: analyze works on those designs"
    )]
    NoDesign {
        /// The directory.
        dir: PathBuf,
    },
    /// The study has more than one sensitivity design.
    #[error(
        "{dir}: the study has {count} sobol/morris/centered blocks: analyze needs exactly one, split the study"
    )]
    SeveralDesigns {
        /// The directory.
        dir: PathBuf,
        /// How many.
        count: usize,
    },
    /// Some runs of the design failed.
    #[error(
        "{dir}: {count} run(s) of the design failed (run_id {ids}): a sensitivity design cannot lose rows: their rows' `status` says why; change the study so that they succeed and run it again (--resume keeps failed rows, so into a new directory or with --force)"
    )]
    FailedRuns {
        /// The directory.
        dir: PathBuf,
        /// How many failed.
        count: usize,
        /// The first of them, comma separated.
        ids: String,
    },
    /// Some runs of the design are not in the summary yet.
    #[error(
        "{dir}: {count} run(s) of the design are missing from summary/ (first run_id {first}): finish the study with `ridesweep run STUDY --out {dir} --resume` (a sharded study: the missing shards, each with its `--shard K/N`; `ridesweep status {dir}` names them)"
    )]
    MissingRuns {
        /// The directory.
        dir: PathBuf,
        /// How many.
        count: u64,
        /// The first missing run id.
        first: u64,
    },
    /// An output asked for is not a numeric column of the summary.
    #[error(
        "--outputs: `{name}` is not a numeric column of the summary: use one of {available} (the columns that hold a value in every run)"
    )]
    UnknownOutput {
        /// The name asked for.
        name: String,
        /// The numeric columns without a null.
        available: String,
    },
    /// An output asked for is an axis of the design, one of its inputs.
    #[error(
        "--outputs: `{name}` is an input of the design (an axis it varies), not an output: name the outputs whose sensitivity to the inputs to compute, such as t_lc_1_s"
    )]
    InputNotOutput {
        /// The name asked for.
        name: String,
    },
    /// An output asked for is null in some run.
    #[error("--outputs: `{name}` is null at run_id {run_id}: analyze another output")]
    NullOutput {
        /// The column.
        name: String,
        /// A run where it is null.
        run_id: u64,
    },
    /// No output to analyse.
    #[error("no output to analyse: name columns with --outputs")]
    NoOutputs,
    /// Every output asked for is constant over the design: no Sobol' index is defined.
    #[error("every output analysed is constant over the design ({}): their Sobol' indices are undefined; name outputs that vary with --outputs (the tables in DIR/sensitivity/ are left as they were)", .outputs.join(", "))]
    AllConstant {
        /// The outputs.
        outputs: Vec<String>,
    },
    /// Bad options.
    #[error("{option} must be {expected}, got {got}")]
    BadOption {
        /// The option.
        option: &'static str,
        /// What it must be.
        expected: &'static str,
        /// What was given.
        got: String,
    },
    /// Writing a table failed.
    #[error("{path}: cannot write the table: {source}")]
    Write {
        /// The table.
        path: PathBuf,
        /// The cause.
        source: parquet::errors::ParquetError,
    },
    /// Reading a part failed.
    #[error("{path}: cannot read the part: {reason}")]
    Read {
        /// The part.
        path: PathBuf,
        /// The cause.
        reason: String,
    },
    /// File system error.
    #[error("{path}: {source}")]
    Io {
        /// The path.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

/// Options of an analysis.
#[derive(Debug, Clone)]
pub struct Options {
    /// Columns to analyse; `None` for the defaults.
    pub outputs: Option<Vec<String>>,
    /// Bootstrap resamples (at least 2).
    pub resamples: u64,
    /// Confidence level in `(0, 1)`.
    pub confidence: f64,
    /// Seed of the bootstrap.
    pub seed: u64,
}

/// One row of `sobol.parquet`.
#[derive(Debug, Clone, PartialEq)]
pub struct SobolRow {
    /// Output column.
    pub output: String,
    /// Parameter (axis path).
    pub parameter: String,
    /// First-order index.
    pub s1: f64,
    /// Its confidence half-width.
    pub s1_conf: f64,
    /// Total-order index.
    pub st: f64,
    /// Its confidence half-width.
    pub st_conf: f64,
}

/// One row of `sobol_s2.parquet`.
#[derive(Debug, Clone, PartialEq)]
pub struct SecondOrderRow {
    /// Output column.
    pub output: String,
    /// First parameter.
    pub parameter_i: String,
    /// Second parameter (after the first in file order).
    pub parameter_j: String,
    /// Second-order index.
    pub s2: f64,
    /// Its confidence half-width.
    pub s2_conf: f64,
}

/// One row of `sobol_convergence.parquet`.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvergenceRow {
    /// Output column.
    pub output: String,
    /// Parameter.
    pub parameter: String,
    /// Base rows used (`n/4`, `n/2`, `n`).
    pub base_rows: u64,
    /// First-order index on those rows; `None` where the output is constant on them.
    pub s1: Option<f64>,
    /// Total-order index on those rows; `None` where the output is constant on them.
    pub st: Option<f64>,
}

/// One row of `morris.parquet`.
#[derive(Debug, Clone, PartialEq)]
pub struct MorrisRow {
    /// Output column.
    pub output: String,
    /// Parameter.
    pub parameter: String,
    /// Mean elementary effect.
    pub mu: f64,
    /// Mean absolute elementary effect.
    pub mu_star: f64,
    /// Standard deviation of the elementary effects (NaN with one trajectory: written as
    /// null).
    pub sigma: f64,
    /// Confidence half-width of `mu_star`.
    pub mu_star_conf: f64,
}

/// The result of an analysis.
#[derive(Debug, Clone, PartialEq)]
pub enum Analysis {
    /// A Sobol' design.
    Sobol {
        /// First and total order.
        indices: Vec<SobolRow>,
        /// Second order (empty without the `BA` rows).
        second_order: Vec<SecondOrderRow>,
        /// Point estimates on `n/4`, `n/2` and `n` base rows.
        convergence: Vec<ConvergenceRow>,
        /// Outputs left out because they are constant over the design.
        constant: Vec<String>,
        /// Base rows `n`.
        base_rows: u64,
    },
    /// A Morris design.
    Morris {
        /// Statistics per output and parameter.
        rows: Vec<MorrisRow>,
        /// Trajectories `r`.
        trajectories: u64,
    },
    /// A centered parameter study.
    Centered {
        /// Slopes per output and parameter.
        rows: Vec<CenteredRow>,
        /// Steps on each side of the centre.
        steps: u64,
    },
}

/// The sensitivity design of a study: its runs and parameters.
#[derive(Debug, Clone)]
pub struct DesignInfo {
    /// First run id of the design.
    pub first_run: u64,
    /// Runs of the design.
    pub runs: u64,
    /// Parameters (axis paths), in file order.
    pub parameters: Vec<String>,
    pub(crate) kind: Structured,
}

impl DesignInfo {
    /// `sobol`, `morris` or `centered`.
    pub fn method(&self) -> &'static str {
        match self.kind {
            Structured::Sobol(_) => "sobol",
            Structured::Centered(_) => "centered",
            _ => "morris",
        }
    }

    /// Base rows of a Sobol' design, `None` for Morris.
    pub fn base_rows(&self) -> Option<u64> {
        match &self.kind {
            Structured::Sobol(s) => Some(s.base_rows()),
            _ => None,
        }
    }
}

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
    pub slopes: crate::definition::centered::Slopes,
}

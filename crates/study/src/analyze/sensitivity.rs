//! `ridesweep analyze`: Sobol' indices and Morris statistics of a finished sensitivity design,
//! computed by streaming the summary parts, written to `DIR/sensitivity/`.
//!
//! # Estimators (those of SALib 1.6 `sobol.analyze` and `morris.analyze`)
//!
//! **Sobol'.** Each output `Y` is centred by its mean over all rows of the design (SALib also
//! divides by the standard deviation, which cancels in every ratio below). With `A`, `B`,
//! `AB_j`, `BA_j` the outputs of the rows of base row `i` (see `crate::definition::sobol`) and
//! `V = var(A ∪ B)` (population variance over the `2n` values):
//! `S1_j = mean(B (AB_j - A)) / V` (Saltelli 2010), `ST_j = mean((A - AB_j)^2) / (2 V)`
//! (Jansen), `S2_jk = mean(BA_j AB_k - A B) / V - S1_j - S1_k` (Saltelli 2002). When `V`
//! vanishes the indices are 0, as SALib returns. The convergence table repeats the point
//! estimates on the first `n/4` and `n/2` base rows (each subset centred by its own mean, as
//! SALib would on those rows).
//!
//! **Confidence half-widths** are `z · sd` of the index over bootstrap resamples of the base
//! rows (`z` the normal quantile of `(1 + confidence) / 2`). To stream, the resamples are
//! Poisson bootstraps: base row `i` enters resample `b` with the weight `Poisson(1)` drawn from
//! SplitMix64 of `(seed, i, b)`, which is independent of the order the parts are read in (SALib
//! draws multinomial resamples; both estimate the same sampling spread).
//!
//! **Morris.** Elementary effects in unit-cube steps: step `s` of a trajectory that moves factor
//! `j` by `±Δ` gives `EE_j = ±(y_s - y_{s-1}) / Δ`. Per factor, `mu = mean(EE)`,
//! `mu_star = mean(|EE|)`, `sigma = sd(EE)` (`n - 1` denominator) and `mu_star_conf = z · sd`
//! of `mu_star` over multinomial bootstrap resamples of the trajectories (ChaCha8, `seed`).
//!
//! **Centered.** A `centered` block's local slopes are those of `crate::centered`
//! (`centered.parquet`).
//!
//! Memory: the parts are read one at a time with only `run_id`, `status` and the analysed
//! columns; rows wait only until their base row (trajectory) is complete.

// The estimators index several parallel arrays by parameter, as the formulas do.
#![allow(clippy::needless_range_loop)]

use std::collections::HashMap;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::{
    Array, ArrayRef, Float64Array, RecordBatch, StringArray, UInt32Array, UInt64Array,
};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::ArrowWriter;
use parquet::arrow::ProjectionMask;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use thiserror::Error;

use crate::dataset::manifest::{Manifest, list_manifests};
use crate::dataset::output::{OutputError, list_summary};
use crate::definition::error::StudyError;
use crate::definition::morris::Morris;
use crate::definition::sample::Structured;
use crate::definition::sobol::{Saltelli, SaltelliRow};
use crate::definition::spec::Study;

/// Folder of the analysis tables inside a result directory.
pub const SENSITIVITY_DIR: &str = "sensitivity";

/// Prefixes of the columns analysed by default (when present and never null).
const DEFAULT_PREFIXES: [&str; 7] = [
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
        "{dir}: {count} run(s) of the design failed (run_id {ids}): a sensitivity design cannot lose rows; fix them and rerun with --resume"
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
        "{dir}: {count} run(s) of the design are missing from summary/ (first run_id {first}): finish the study with `ridesweep run --resume`"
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
    #[error("--outputs: `{name}` is not a numeric column of the summary: use one of {available}")]
    UnknownOutput {
        /// The name asked for.
        name: String,
        /// The numeric columns.
        available: String,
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
    /// First-order index on those rows.
    pub s1: f64,
    /// Total-order index on those rows.
    pub st: f64,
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
    /// Standard deviation of the elementary effects.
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
        rows: Vec<crate::centered::CenteredRow>,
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
    kind: Structured,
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

/// The sensitivity designs of a study, in block order.
pub fn designs(study: &Study) -> Vec<DesignInfo> {
    study
        .sample_blocks()
        .filter(|(_, d, _)| !matches!(d.kind(), Structured::Random))
        .map(|(first_run, d, parameters)| DesignInfo {
            first_run,
            runs: d.len(),
            parameters,
            kind: d.kind().clone(),
        })
        .collect()
}

/// Warnings about a study's designs (a Sobol' `n` that is not a power of two).
pub fn warnings(study: &Study) -> Vec<String> {
    designs(study)
        .iter()
        .filter_map(|d| {
            let n = d.base_rows()?;
            (!n.is_power_of_two()).then(|| {
                format!(
                    "warning: sobol sample n = {n} is not a power of two: the Sobol' sequence is balanced only at powers of two, use n = {}",
                    n.next_power_of_two()
                )
            })
        })
        .collect()
}

/// The standard normal quantile (Acklam's rational approximation, relative error < 1.2e-9).
pub fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.38357751867269e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e1,
        1.615858368580409e2,
        -1.556989798598866e2,
        6.680131188771972e1,
        -1.328068155288572e1,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549732539343734,
        4.374664141464968,
        2.938163982698783,
    ];
    const D: [f64; 4] = [
        7.784695709041462e-3,
        3.224671290700398e-1,
        2.445134137142996,
        3.754408661907416,
    ];
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < 0.02425 {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - 0.02425 {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

/// Sample standard deviation (`n - 1` denominator); NaN for fewer than two values.
fn sd(values: &[f64]) -> f64 {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
}

/// Weighted sums of one output over base rows, from which the Sobol' indices follow.
#[derive(Debug, Clone)]
pub struct SobolSums {
    d: usize,
    w: f64,
    sa: f64,
    sb: f64,
    sq: f64,
    first: Vec<f64>,
    total: Vec<f64>,
    /// `sum(BA_j AB_k - A B)` for `j < k`, row-major over the full `D x D` square.
    second: Vec<f64>,
}

/// Indices from [`SobolSums`]: `S1`, `ST` per parameter and `S2` (row-major `D x D`, `j < k`).
#[derive(Debug, Clone, PartialEq)]
pub struct SobolIndices {
    /// First order.
    pub s1: Vec<f64>,
    /// Total order.
    pub st: Vec<f64>,
    /// Second order (zero where not estimated).
    pub s2: Vec<f64>,
}

impl SobolSums {
    /// Empty sums for `d` parameters; `second_order` keeps the `S2` sums.
    pub fn new(d: usize, second_order: bool) -> Self {
        Self {
            d,
            w: 0.0,
            sa: 0.0,
            sb: 0.0,
            sq: 0.0,
            first: vec![0.0; d],
            total: vec![0.0; d],
            second: if second_order {
                vec![0.0; d * d]
            } else {
                Vec::new()
            },
        }
    }

    /// Adds base row (`A`, `B`, `AB_j`, `BA_j` outputs, already centred) with weight `w`.
    pub fn add(&mut self, w: f64, a: f64, b: f64, ab: &[f64], ba: &[f64]) {
        self.w += w;
        self.sa += w * a;
        self.sb += w * b;
        self.sq += w * (a * a + b * b);
        for j in 0..self.d {
            self.first[j] += w * b * (ab[j] - a);
            self.total[j] += w * (a - ab[j]).powi(2);
        }
        if !self.second.is_empty() {
            for j in 0..self.d {
                for k in j + 1..self.d {
                    self.second[j * self.d + k] += w * (ba[j] * ab[k] - a * b);
                }
            }
        }
    }

    /// The indices (all 0 when the variance of `A ∪ B` vanishes).
    pub fn indices(&self) -> SobolIndices {
        let d = self.d;
        let m = (self.sa + self.sb) / (2.0 * self.w);
        let var = self.sq / (2.0 * self.w) - m * m;
        if var.is_nan() || var <= f64::EPSILON {
            return SobolIndices {
                s1: vec![0.0; d],
                st: vec![0.0; d],
                s2: vec![0.0; self.second.len()],
            };
        }
        let s1: Vec<f64> = self.first.iter().map(|f| f / self.w / var).collect();
        let st = self.total.iter().map(|t| 0.5 * t / self.w / var).collect();
        let mut s2 = vec![0.0; self.second.len()];
        if !s2.is_empty() {
            for j in 0..d {
                for k in j + 1..d {
                    s2[j * d + k] = self.second[j * d + k] / self.w / var - s1[j] - s1[k];
                }
            }
        }
        SobolIndices { s1, st, s2 }
    }
}

/// SplitMix64.
fn splitmix(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    x ^ (x >> 31)
}

/// The Poisson(1) weight of base row `i` in resample `b`.
fn poisson_weight(seed: u64, i: u64, b: u64) -> f64 {
    let h = splitmix(splitmix(splitmix(seed) ^ i) ^ b);
    let u = (h >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
    let (mut k, mut p) = (0u32, (-1.0f64).exp());
    let mut cum = p;
    while u > cum && k < 30 {
        k += 1;
        p /= f64::from(k);
        cum += p;
    }
    f64::from(k)
}

/// Sobol' analysis of one output, fed base row by base row.
#[derive(Debug, Clone)]
pub struct SobolEstimator {
    /// Base-row limits of the sums (`n/4`, `n/2`, `n`) and their means.
    levels: Vec<(u64, f64, SobolSums)>,
    boot: Vec<SobolSums>,
    seed: u64,
}

impl SobolEstimator {
    /// An estimator for `d` parameters; `levels` are `(base rows, mean of the output over
    /// their rows)`, the last one the whole design (with `resamples` bootstrap sums).
    pub fn new(
        d: usize,
        second_order: bool,
        levels: &[(u64, f64)],
        resamples: u64,
        seed: u64,
    ) -> Self {
        Self {
            levels: levels
                .iter()
                .map(|&(m, mean)| (m, mean, SobolSums::new(d, second_order)))
                .collect(),
            boot: (0..resamples)
                .map(|_| SobolSums::new(d, second_order))
                .collect(),
            seed,
        }
    }

    /// Adds base row `i` with raw outputs `a`, `b`, `ab`, `ba` (`ba` empty without second
    /// order).
    pub fn add(&mut self, i: u64, a: f64, b: f64, ab: &[f64], ba: &[f64]) {
        let last = self.levels.len() - 1;
        for (l, (m, mean, sums)) in self.levels.iter_mut().enumerate() {
            if i >= *m {
                continue;
            }
            let c = |v: &[f64]| v.iter().map(|x| x - *mean).collect::<Vec<f64>>();
            let (abc, bac) = (c(ab), c(ba));
            sums.add(1.0, a - *mean, b - *mean, &abc, &bac);
            if l == last {
                for (r, boot) in self.boot.iter_mut().enumerate() {
                    let w = poisson_weight(self.seed, i, r as u64);
                    if w > 0.0 {
                        boot.add(w, a - *mean, b - *mean, &abc, &bac);
                    }
                }
            }
        }
    }

    /// Point estimates per level, and the confidence half-widths (`S1`, `ST`, `S2`) of the
    /// last level for quantile `z`.
    pub fn finish(&self, z: f64) -> (Vec<(u64, SobolIndices)>, SobolIndices) {
        let points = self
            .levels
            .iter()
            .map(|(m, _, s)| (*m, s.indices()))
            .collect::<Vec<_>>();
        let boots: Vec<SobolIndices> = self.boot.iter().map(SobolSums::indices).collect();
        let spread = |get: &dyn Fn(&SobolIndices) -> &Vec<f64>, len: usize| {
            (0..len)
                .map(|j| z * sd(&boots.iter().map(|b| get(b)[j]).collect::<Vec<_>>()))
                .collect::<Vec<f64>>()
        };
        let full = &points.last().expect("one level at least").1;
        let conf = SobolIndices {
            s1: spread(&|b| &b.s1, full.s1.len()),
            st: spread(&|b| &b.st, full.st.len()),
            s2: spread(&|b| &b.s2, full.s2.len()),
        };
        (points, conf)
    }
}

/// Morris statistics of elementary effects `ee[t]` of one factor: `mu`, `mu_star`, `sigma`,
/// `mu_star_conf`.
pub fn morris_statistics(ee: &[f64], resamples: u64, z: f64, rng: &mut ChaCha8Rng) -> [f64; 4] {
    let r = ee.len() as f64;
    let mu = ee.iter().sum::<f64>() / r;
    let mu_star = ee.iter().map(|e| e.abs()).sum::<f64>() / r;
    let sigma = sd(ee);
    let n = ee.len() as u64;
    let boot: Vec<f64> = (0..resamples)
        .map(|_| {
            (0..n)
                .map(|_| ee[((u128::from(rng.next_u64()) * u128::from(n)) >> 64) as usize].abs())
                .sum::<f64>()
                / r
        })
        .collect();
    [mu, mu_star, sigma, z * sd(&boot)]
}

/// The manifest of a result directory (the first one, for sharded results).
fn manifest_of(dir: &Path) -> Result<Manifest, AnalyzeError> {
    let (found, _) = list_manifests(dir)?;
    let path = found.first().ok_or_else(|| AnalyzeError::NoManifest {
        dir: dir.to_owned(),
    })?;
    Ok(Manifest::load(path)?)
}

/// Reads the summary of `dir` part by part and calls `f(local run, outputs)` for every run of
/// the design, in part order; checks that no run failed or is missing and no value is null.
pub(crate) fn scan(
    dir: &Path,
    design: &DesignInfo,
    outputs: &[String],
    mut f: impl FnMut(u64, &[f64]),
) -> Result<(), AnalyzeError> {
    let range = design.first_run..design.first_run + design.runs;
    let mut seen = 0u64;
    let mut failed = Vec::new();
    let mut values = vec![0.0; outputs.len()];
    for (_, path) in list_summary(dir)?.parts {
        let read_err = |e: &dyn std::fmt::Display| AnalyzeError::Read {
            path: path.clone(),
            reason: e.to_string(),
        };
        let file = File::open(&path).map_err(|source| AnalyzeError::Io {
            path: path.clone(),
            source,
        })?;
        let builder = ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| read_err(&e))?;
        let schema = builder.schema().clone();
        let mut wanted = vec!["run_id", "status"];
        wanted.extend(outputs.iter().map(String::as_str));
        let mut roots = Vec::new();
        for name in &wanted {
            roots.push(schema.index_of(name).map_err(|e| read_err(&e))?);
        }
        let mask = ProjectionMask::roots(builder.parquet_schema(), roots);
        let reader = builder
            .with_projection(mask)
            .build()
            .map_err(|e| read_err(&e))?;
        for batch in reader {
            let batch = batch.map_err(|e| read_err(&e))?;
            let col = |name: &str| batch.column(batch.schema().index_of(name).expect("projected"));
            let ids = col("run_id")
                .as_any()
                .downcast_ref::<UInt64Array>()
                .ok_or_else(|| read_err(&"run_id is not UInt64"))?
                .clone();
            let status = col("status")
                .as_any()
                .downcast_ref::<StringArray>()
                .ok_or_else(|| read_err(&"status is not a string"))?
                .clone();
            let columns: Vec<ArrayRef> = outputs.iter().map(|o| col(o).clone()).collect();
            for row in 0..batch.num_rows() {
                let id = ids.value(row);
                if !range.contains(&id) {
                    continue;
                }
                let local = id - range.start;
                seen += 1;
                if status.value(row) != "ok" {
                    failed.push(id);
                    continue;
                }
                for (k, c) in columns.iter().enumerate() {
                    values[k] = value_at(c, row).ok_or_else(|| AnalyzeError::NullOutput {
                        name: outputs[k].clone(),
                        run_id: id,
                    })?;
                }
                f(local, &values);
            }
        }
    }
    if !failed.is_empty() {
        failed.sort_unstable();
        let ids: Vec<String> = failed.iter().take(10).map(u64::to_string).collect();
        let more = if failed.len() > 10 { ", ..." } else { "" };
        return Err(AnalyzeError::FailedRuns {
            dir: dir.to_owned(),
            count: failed.len(),
            ids: format!("{}{more}", ids.join(", ")),
        });
    }
    if seen < design.runs {
        return Err(AnalyzeError::MissingRuns {
            dir: dir.to_owned(),
            count: design.runs - seen,
            first: design.first_run,
        });
    }
    Ok(())
}

/// A numeric value of a column, `None` when null or not numeric.
fn value_at(c: &ArrayRef, row: usize) -> Option<f64> {
    if c.is_null(row) {
        return None;
    }
    let any = c.as_any();
    if let Some(a) = any.downcast_ref::<Float64Array>() {
        return Some(a.value(row));
    }
    if let Some(a) = any.downcast_ref::<UInt32Array>() {
        return Some(f64::from(a.value(row)));
    }
    any.downcast_ref::<UInt64Array>()
        .map(|a| a.value(row) as f64)
}

/// The numeric columns of the summary (besides `run_id` and the axes) and, for each, whether
/// it has nulls.
fn numeric_columns(dir: &Path, axes: &[String]) -> Result<Vec<(String, bool)>, AnalyzeError> {
    let mut out: Vec<(String, bool)> = Vec::new();
    for (_, path) in list_summary(dir)?.parts {
        let file = File::open(&path).map_err(|source| AnalyzeError::Io {
            path: path.clone(),
            source,
        })?;
        let builder =
            ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| AnalyzeError::Read {
                path: path.clone(),
                reason: e.to_string(),
            })?;
        let meta = builder.metadata().clone();
        let schema = builder.schema().clone();
        for (k, field) in schema.fields().iter().enumerate() {
            let numeric = matches!(
                field.data_type(),
                DataType::Float64 | DataType::UInt32 | DataType::UInt64
            );
            if !numeric || field.name() == "run_id" || axes.contains(field.name()) {
                continue;
            }
            let nulls = meta.row_groups().iter().any(|g| {
                g.column(k)
                    .statistics()
                    .is_none_or(|s| s.null_count_opt().is_none_or(|n| n > 0))
            });
            match out.iter_mut().find(|(n, _)| n == field.name()) {
                Some(entry) => entry.1 |= nulls,
                None => out.push((field.name().clone(), nulls)),
            }
        }
    }
    Ok(out)
}

/// Analyses the sensitivity design of result directory `dir`, writes the tables under
/// `dir/sensitivity/` and returns them.
pub fn analyze(dir: &Path, options: &Options) -> Result<Analysis, AnalyzeError> {
    if !(options.confidence > 0.0 && options.confidence < 1.0) {
        return Err(AnalyzeError::BadOption {
            option: "--confidence",
            expected: "between 0 and 1 (exclusive)",
            got: options.confidence.to_string(),
        });
    }
    if options.resamples < 2 {
        return Err(AnalyzeError::BadOption {
            option: "--resamples",
            expected: "at least 2",
            got: options.resamples.to_string(),
        });
    }
    let manifest = manifest_of(dir)?;
    // The study file itself, not the recorded document: that one is canonical (keys sorted),
    // and the order of the ranges is the order of the design's dimensions.
    let study = Study::load(&manifest.study.path)?;
    if study.hash != manifest.study.hash {
        return Err(AnalyzeError::StudyChanged {
            dir: dir.to_owned(),
            file: manifest.study.path.clone(),
        });
    }
    let mut found = designs(&study);
    let design = match found.len() {
        0 => {
            return Err(AnalyzeError::NoDesign {
                dir: dir.to_owned(),
            });
        }
        1 => found.remove(0),
        count => {
            return Err(AnalyzeError::SeveralDesigns {
                dir: dir.to_owned(),
                count,
            });
        }
    };
    // Failed and missing runs first: their null values would otherwise hide the outputs.
    scan(dir, &design, &[], |_, _| {})?;
    let columns = numeric_columns(dir, study.axes())?;
    let outputs: Vec<String> = match &options.outputs {
        Some(list) => {
            for name in list {
                if !columns.iter().any(|(c, _)| c == name) {
                    let names: Vec<&str> = columns.iter().map(|(c, _)| c.as_str()).collect();
                    return Err(AnalyzeError::UnknownOutput {
                        name: name.clone(),
                        available: names.join(", "),
                    });
                }
            }
            list.clone()
        }
        None => columns
            .iter()
            .filter(|(c, nulls)| !nulls && DEFAULT_PREFIXES.iter().any(|p| c.starts_with(p)))
            .map(|(c, _)| c.clone())
            .collect(),
    };
    if outputs.is_empty() {
        return Err(AnalyzeError::NoOutputs);
    }
    let z = normal_quantile(0.5 + options.confidence / 2.0);
    let out_dir = dir.join(SENSITIVITY_DIR);
    std::fs::create_dir_all(&out_dir).map_err(|source| AnalyzeError::Io {
        path: out_dir.clone(),
        source,
    })?;
    let analysis = match &design.kind {
        Structured::Sobol(s) => sobol(dir, &design, s, &outputs, options, z)?,
        Structured::Morris(m) => morris(dir, &design, m, &outputs, options, z)?,
        Structured::Centered(c) => Analysis::Centered {
            rows: crate::centered::analyze(dir, &design, c, &outputs)?,
            steps: c.steps(),
        },
        Structured::Random => unreachable!("designs() keeps sobol, morris and centered"),
    };
    write_tables(&out_dir, &analysis)?;
    Ok(analysis)
}

/// Rows of groups of `per` consecutive runs, handed on when a group is complete.
struct Groups {
    per: u64,
    width: usize,
    pending: HashMap<u64, (Vec<f64>, u64)>,
}

impl Groups {
    fn new(per: u64, width: usize) -> Self {
        Self {
            per,
            width,
            pending: HashMap::new(),
        }
    }

    /// Adds run `local` with `values`; returns the group index and its rows (row-major,
    /// `per x width`) when this completes it.
    fn push(&mut self, local: u64, values: &[f64]) -> Option<(u64, Vec<f64>)> {
        let (g, p) = (local / self.per, (local % self.per) as usize);
        let (per, width) = (self.per, self.width);
        let entry = self
            .pending
            .entry(g)
            .or_insert_with(|| (vec![0.0; per as usize * width], 0));
        entry.0[p * width..(p + 1) * width].copy_from_slice(values);
        entry.1 += 1;
        if entry.1 == per {
            self.pending.remove(&g).map(|(rows, _)| (g, rows))
        } else {
            None
        }
    }
}

fn sobol(
    dir: &Path,
    design: &DesignInfo,
    s: &Saltelli,
    outputs: &[String],
    options: &Options,
    z: f64,
) -> Result<Analysis, AnalyzeError> {
    let n = s.base_rows();
    let d = s.parameters();
    let mut limits: Vec<u64> = [n / 4, n / 2]
        .into_iter()
        .filter(|&m| m >= 1 && m < n)
        .collect();
    limits.dedup();
    limits.push(n);
    let per = s.rows_per_base();
    // Pass 1: the mean of each output over the rows of each level.
    let mut sums = vec![vec![0.0f64; limits.len()]; outputs.len()];
    let mut first = vec![f64::NAN; outputs.len()];
    let mut constant = vec![true; outputs.len()];
    scan(dir, design, outputs, |local, values| {
        let i = local / per;
        for (k, v) in values.iter().enumerate() {
            if first[k].is_nan() {
                first[k] = *v;
            }
            constant[k] &= *v == first[k];
            for (l, &m) in limits.iter().enumerate() {
                if i < m {
                    sums[k][l] += v;
                }
            }
        }
    })?;
    let kept: Vec<usize> = (0..outputs.len()).filter(|&k| !constant[k]).collect();
    let mut estimators: Vec<SobolEstimator> = kept
        .iter()
        .map(|&k| {
            let levels: Vec<(u64, f64)> = limits
                .iter()
                .enumerate()
                .map(|(l, &m)| (m, sums[k][l] / (m * per) as f64))
                .collect();
            SobolEstimator::new(
                d,
                s.second_order(),
                &levels,
                options.resamples,
                options.seed,
            )
        })
        .collect();
    // Pass 2: the sums, base row by base row.
    let mut groups = Groups::new(per, outputs.len());
    let (mut ab, mut ba) = (vec![0.0; d], Vec::new());
    scan(dir, design, outputs, |local, values| {
        let Some((i, rows)) = groups.push(local, values) else {
            return;
        };
        for (e, &k) in estimators.iter_mut().zip(&kept) {
            let at = |p: u64| rows[p as usize * outputs.len() + k];
            let (mut a, mut b) = (0.0, 0.0);
            ba.clear();
            for p in 0..per {
                match s.row(i * per + p).1 {
                    SaltelliRow::A => a = at(p),
                    SaltelliRow::B => b = at(p),
                    SaltelliRow::AB(j) => ab[j] = at(p),
                    SaltelliRow::BA(_) => ba.push(at(p)),
                }
            }
            e.add(i, a, b, &ab, &ba);
        }
    })?;
    let (mut indices, mut second_order, mut convergence) = (Vec::new(), Vec::new(), Vec::new());
    let names = &design.parameters;
    for (e, &k) in estimators.iter().zip(&kept) {
        let (points, conf) = e.finish(z);
        let full = &points.last().expect("the whole design").1;
        for j in 0..d {
            indices.push(SobolRow {
                output: outputs[k].clone(),
                parameter: names[j].clone(),
                s1: full.s1[j],
                s1_conf: conf.s1[j],
                st: full.st[j],
                st_conf: conf.st[j],
            });
            for (m, p) in &points {
                convergence.push(ConvergenceRow {
                    output: outputs[k].clone(),
                    parameter: names[j].clone(),
                    base_rows: *m,
                    s1: p.s1[j],
                    st: p.st[j],
                });
            }
        }
        if s.second_order() {
            for j in 0..d {
                for l in j + 1..d {
                    second_order.push(SecondOrderRow {
                        output: outputs[k].clone(),
                        parameter_i: names[j].clone(),
                        parameter_j: names[l].clone(),
                        s2: full.s2[j * d + l],
                        s2_conf: conf.s2[j * d + l],
                    });
                }
            }
        }
    }
    Ok(Analysis::Sobol {
        indices,
        second_order,
        convergence,
        constant: (0..outputs.len())
            .filter(|&k| constant[k])
            .map(|k| outputs[k].clone())
            .collect(),
        base_rows: n,
    })
}

fn morris(
    dir: &Path,
    design: &DesignInfo,
    m: &Morris,
    outputs: &[String],
    options: &Options,
    z: f64,
) -> Result<Analysis, AnalyzeError> {
    let d = m.factors();
    let r = m.trajectories();
    let per = d as u64 + 1;
    let width = outputs.len();
    // Elementary effects per output and factor, by trajectory.
    let mut ee = vec![vec![vec![0.0; r as usize]; d]; width];
    let mut groups = Groups::new(per, width);
    let delta = m.delta();
    scan(dir, design, outputs, |local, values| {
        let Some((t, rows)) = groups.push(local, values) else {
            return;
        };
        for s in 1..=d {
            let (j, up) = m.step(t, s);
            for (k, per_output) in ee.iter_mut().enumerate() {
                let dy = rows[s * width + k] - rows[(s - 1) * width + k];
                per_output[j][t as usize] = if up { dy } else { -dy } / delta;
            }
        }
    })?;
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    let mut rows = Vec::new();
    for (k, per_output) in ee.iter().enumerate() {
        for (j, effects) in per_output.iter().enumerate() {
            let [mu, mu_star, sigma, mu_star_conf] =
                morris_statistics(effects, options.resamples, z, &mut rng);
            rows.push(MorrisRow {
                output: outputs[k].clone(),
                parameter: design.parameters[j].clone(),
                mu,
                mu_star,
                sigma,
                mu_star_conf,
            });
        }
    }
    Ok(Analysis::Morris {
        rows,
        trajectories: r,
    })
}

/// Writes one table of string and number columns.
pub(crate) fn write_table(path: &Path, columns: Vec<(&str, ArrayRef)>) -> Result<(), AnalyzeError> {
    let fields: Vec<Field> = columns
        .iter()
        .map(|(name, a)| Field::new(*name, a.data_type().clone(), a.null_count() > 0))
        .collect();
    let schema = Arc::new(Schema::new(fields));
    let batch = RecordBatch::try_new(
        schema.clone(),
        columns.into_iter().map(|(_, a)| a).collect(),
    )
    .expect("columns of equal length");
    let werr = |source| AnalyzeError::Write {
        path: path.to_owned(),
        source,
    };
    let file = File::create(path).map_err(|source| AnalyzeError::Io {
        path: path.to_owned(),
        source,
    })?;
    let mut writer = ArrowWriter::try_new(file, schema, None).map_err(werr)?;
    writer.write(&batch).map_err(werr)?;
    writer.close().map_err(werr)?;
    Ok(())
}

pub(crate) fn strings<T>(rows: &[T], f: impl Fn(&T) -> &str) -> ArrayRef {
    Arc::new(StringArray::from_iter_values(rows.iter().map(f)))
}

pub(crate) fn numbers<T>(rows: &[T], f: impl Fn(&T) -> f64) -> ArrayRef {
    Arc::new(Float64Array::from_iter_values(rows.iter().map(f)))
}

fn write_tables(out: &Path, analysis: &Analysis) -> Result<(), AnalyzeError> {
    match analysis {
        Analysis::Sobol {
            indices,
            second_order,
            convergence,
            ..
        } => {
            write_table(
                &out.join("sobol.parquet"),
                vec![
                    ("output", strings(indices, |r| &r.output)),
                    ("parameter", strings(indices, |r| &r.parameter)),
                    ("s1", numbers(indices, |r| r.s1)),
                    ("s1_conf", numbers(indices, |r| r.s1_conf)),
                    ("st", numbers(indices, |r| r.st)),
                    ("st_conf", numbers(indices, |r| r.st_conf)),
                ],
            )?;
            let s2 = out.join("sobol_s2.parquet");
            if second_order.is_empty() {
                let _ = std::fs::remove_file(&s2);
            } else {
                write_table(
                    &s2,
                    vec![
                        ("output", strings(second_order, |r| &r.output)),
                        ("parameter_i", strings(second_order, |r| &r.parameter_i)),
                        ("parameter_j", strings(second_order, |r| &r.parameter_j)),
                        ("s2", numbers(second_order, |r| r.s2)),
                        ("s2_conf", numbers(second_order, |r| r.s2_conf)),
                    ],
                )?;
            }
            write_table(
                &out.join("sobol_convergence.parquet"),
                vec![
                    ("output", strings(convergence, |r| &r.output)),
                    ("parameter", strings(convergence, |r| &r.parameter)),
                    (
                        "base_rows",
                        Arc::new(UInt64Array::from_iter_values(
                            convergence.iter().map(|r| r.base_rows),
                        )),
                    ),
                    ("s1", numbers(convergence, |r| r.s1)),
                    ("st", numbers(convergence, |r| r.st)),
                ],
            )
        }
        Analysis::Centered { rows, steps } => {
            crate::centered::write(&out.join("centered.parquet"), rows, *steps)
        }
        Analysis::Morris { rows, .. } => write_table(
            &out.join("morris.parquet"),
            vec![
                ("output", strings(rows, |r| &r.output)),
                ("parameter", strings(rows, |r| &r.parameter)),
                ("mu", numbers(rows, |r| r.mu)),
                ("mu_star", numbers(rows, |r| r.mu_star)),
                ("sigma", numbers(rows, |r| r.sigma)),
                ("mu_star_conf", numbers(rows, |r| r.mu_star_conf)),
            ],
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Ishigami's function (a = 7, b = 0.1) on `[-pi, pi]^3`.
    fn ishigami(x: [f64; 3]) -> f64 {
        x[0].sin() + 7.0 * x[1].sin().powi(2) + 0.1 * x[2].powi(4) * x[0].sin()
    }

    /// Analytic indices of Ishigami's function.
    const S1: [f64; 3] = [0.313_905_2, 0.442_411_1, 0.0];
    const ST: [f64; 3] = [0.557_588_9, 0.442_411_1, 0.243_683_7];
    const S13: f64 = ST[0] - S1[0];

    /// Runs Ishigami's function through the real Saltelli design and estimator.
    fn estimate(n: u64, resamples: u64) -> (SobolIndices, SobolIndices) {
        let design = Saltelli::new(n, 3, true, 11);
        let per = design.rows_per_base();
        let y: Vec<f64> = (0..design.len())
            .map(|row| {
                let x = [0, 1, 2].map(|k| {
                    -std::f64::consts::PI + 2.0 * std::f64::consts::PI * design.unit(k, row)
                });
                ishigami(x)
            })
            .collect();
        let mean = y.iter().sum::<f64>() / y.len() as f64;
        let mut e = SobolEstimator::new(3, true, &[(n, mean)], resamples, 3);
        for i in 0..n {
            let rows = &y[(i * per) as usize..((i + 1) * per) as usize];
            e.add(i, rows[0], rows[7], &rows[1..4], &rows[4..7]);
        }
        let (mut points, conf) = e.finish(normal_quantile(0.975));
        (points.pop().unwrap().1, conf)
    }

    #[test]
    fn ishigami_indices_converge_to_the_analytic_values() {
        let error = |s: &SobolIndices| {
            let mut worst: f64 = 0.0;
            for j in 0..3 {
                worst = worst
                    .max((s.s1[j] - S1[j]).abs())
                    .max((s.st[j] - ST[j]).abs());
            }
            worst
                .max((s.s2[2] - S13).abs())
                .max(s.s2[1].abs())
                .max(s.s2[5].abs())
        };
        let (coarse, _) = estimate(64, 2);
        let (mid, _) = estimate(1024, 2);
        let (fine, conf) = estimate(16384, 100);
        let (e1, e2, e3) = (error(&coarse), error(&mid), error(&fine));
        assert!(e3 < 0.01, "n = 16384: worst error {e3}, {fine:?}");
        assert!(
            e3 < e2 && e2 < e1,
            "errors {e1} {e2} {e3} do not fall with n"
        );
        // The 95 % half-widths cover the analytic values and are small at this n.
        for j in 0..3 {
            assert!(
                (fine.s1[j] - S1[j]).abs() < 3.0 * conf.s1[j].max(1e-3),
                "S1 {j}"
            );
            assert!(conf.st[j] < 0.05 && conf.st[j] > 0.0, "{conf:?}");
        }
    }

    #[test]
    fn the_normal_quantile_is_right() {
        assert!((normal_quantile(0.975) - 1.959_963_984_540_054).abs() < 1e-8);
        assert!((normal_quantile(0.5)).abs() < 1e-12);
        assert!((normal_quantile(0.001) + 3.090_232_306_167_813_5).abs() < 1e-8);
    }

    #[test]
    fn morris_statistics_of_known_effects() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let [mu, mu_star, sigma, conf] =
            morris_statistics(&[1.0, -3.0, 2.0, 4.0], 200, 1.96, &mut rng);
        assert_eq!((mu, mu_star), (1.0, 2.5));
        assert!((sigma - (26.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert!(conf > 0.2 && conf < 2.5, "{conf}");
        let [_, _, _, zero] = morris_statistics(&[2.0, -2.0, 2.0], 50, 1.96, &mut rng);
        assert_eq!(zero, 0.0);
    }
}

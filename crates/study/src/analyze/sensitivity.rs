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
//! vanishes no index is defined (SALib gives NaN): an output constant over the whole design is
//! reported and left out, and on the first `n/4` or `n/2` base rows of the convergence table
//! (each subset centred by its own mean, as SALib would on those rows) its indices are null.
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
use std::path::Path;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::definition::morris::Morris;
use crate::definition::sample::Structured;
use crate::definition::sobol::{Saltelli, SaltelliRow};

pub use crate::analyze::estimators::{
    SobolEstimator, SobolIndices, SobolSums, morris_statistics, normal_quantile,
};
pub(crate) use crate::analyze::summary_scan::scan;
use crate::analyze::summary_scan::{manifest_of, numeric_columns};
use crate::analyze::tables::{TableMetadata, write_tables};
use crate::dataset::output::{KEY_STUDY_HASH, KEY_VERSION};
use crate::definition::spec::Study;

pub use crate::analyze::analysis::CenteredRow;
pub use crate::analyze::analysis::*;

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

/// Warnings about a study's designs: a Sobol' `n` that is not a power of two or below 64, a
/// Morris design of one trajectory.
pub fn warnings(study: &Study) -> Vec<String> {
    let mut out = Vec::new();
    for d in designs(study) {
        match &d.kind {
            Structured::Sobol(s) => {
                let n = s.base_rows();
                if !n.is_power_of_two() {
                    out.push(format!(
                        "warning: sobol sample n = {n} is not a power of two: the Sobol' sequence is balanced only at powers of two, use n = {}",
                        n.next_power_of_two()
                    ));
                }
                if n < MIN_SOBOL_BASE_ROWS {
                    out.push(format!(
                        "warning: sobol sample n = {n}: so few base rows give indices whose confidence intervals are wider than the indices (S1 can exceed 1); use n = {MIN_SOBOL_BASE_ROWS} or more"
                    ));
                }
                // It ran n extra runs and wrote no S2 table without a word.
                if s.second_order() && s.parameters() < 2 {
                    out.push(format!(
                        "warning: sobol sample with second_order and one range: there is no pair of parameters, so `analyze` writes no S2 table and the {n} runs it adds buy nothing; drop `second_order`, or add a range"
                    ));
                }
            }
            Structured::Morris(m) if m.trajectories() < 2 => out.push(format!(
                "warning: morris sample with {} trajectory: sigma (the spread of the elementary effects) and the mu* half-width need at least 2 and will be NaN; use 10 or more",
                m.trajectories()
            )),
            _ => {}
        }
    }
    out
}

/// Fewest Sobol' base rows without the small-sample warning.
const MIN_SOBOL_BASE_ROWS: u64 = 64;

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
    // The recorded document (with any `--set` overrides the run had) in the recorded file
    // order of its axis maps: the order of the ranges is the order of the design's dimensions.
    // The study file's directory as recorded, so that its measured-road files are found from
    // any working directory.
    let mut study = Study::from_stored(
        &manifest.study.document,
        &manifest.study.axis_order,
        &manifest.study.study_file(),
    )?;
    if study.hash != manifest.study.hash {
        // A measured-road file edited since the run changes the hash but not the design: the
        // rows on disk were computed with the recorded file and are what is analysed.
        let recorded: Vec<(std::path::PathBuf, String)> = manifest
            .study
            .data_files
            .iter()
            .map(|d| (d.path.clone(), d.sha256.clone()))
            .collect();
        let now: Vec<String> = study.data_files().into_iter().map(|(_, h)| h).collect();
        let data_differs = !recorded.is_empty()
            && (now.len() != recorded.len() || now.iter().zip(&recorded).any(|(a, (_, b))| a != b));
        if !data_differs {
            return Err(AnalyzeError::StudyChanged {
                dir: dir.to_owned(),
                file: manifest.study.path.clone(),
            });
        }
        study.hash = manifest.study.hash.clone();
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
                // An axis of the design is an input: say so (it read "not a numeric column"
                // of a float64 column).
                if study.axes().iter().any(|a| a == name) {
                    return Err(AnalyzeError::InputNotOutput { name: name.clone() });
                }
                if !columns.iter().any(|(c, _)| c == name) {
                    // The columns that can be analysed: those null in some run are not offered.
                    let names: Vec<&str> = columns
                        .iter()
                        .filter(|(_, nulls)| !nulls)
                        .map(|(c, _)| c.as_str())
                        .collect();
                    return Err(AnalyzeError::UnknownOutput {
                        name: name.clone(),
                        available: names.join(", "),
                    });
                }
            }
            // A name given twice is analysed once (its rows were written twice).
            let mut once: Vec<String> = Vec::new();
            for name in list {
                if !once.contains(name) {
                    once.push(name.clone());
                }
            }
            once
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
        source: crate::dataset::output::name_the_file_in_the_way(&out_dir, source),
    })?;
    let analysis = match &design.kind {
        Structured::Sobol(s) => sobol(dir, &design, s, &outputs, options, z)?,
        Structured::Morris(m) => morris(dir, &design, m, &outputs, options, z)?,
        Structured::Centered(c) => Analysis::Centered {
            rows: crate::analyze::centered_slopes::analyze(dir, &design, c, &outputs)?,
            steps: c.steps(),
        },
        Structured::Random => unreachable!("designs() keeps sobol, morris and centered"),
    };
    let meta = TableMetadata {
        pairs: vec![
            (KEY_STUDY_HASH, study.hash.clone()),
            (KEY_VERSION, env!("CARGO_PKG_VERSION").to_owned()),
            ("ridesweep.design", design.kind.name().to_owned()),
            ("ridesweep.confidence", options.confidence.to_string()),
            ("ridesweep.resamples", options.resamples.to_string()),
            ("ridesweep.seed", options.seed.to_string()),
        ],
    };
    write_tables(&out_dir, &analysis, &meta)?;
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
    // Nothing to write: an earlier analysis's tables are not replaced by empty ones.
    if kept.is_empty() {
        return Err(AnalyzeError::AllConstant {
            outputs: outputs.to_vec(),
        });
    }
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
        let full = points
            .last()
            .and_then(|(_, p)| p.as_ref())
            .expect("a kept output varies over the whole design");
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
                    s1: p.as_ref().map(|p| p.s1[j]),
                    st: p.as_ref().map(|p| p.st[j]),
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

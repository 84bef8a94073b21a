//! The Parquet tables that `ridesweep analyze` writes under `DIR/sensitivity/`.

use std::path::Path;
use std::sync::Arc;

use arrow_array::{Array, ArrayRef, Float64Array, RecordBatch, StringArray, UInt64Array};
use arrow_schema::{Field, Schema};
use parquet::arrow::ArrowWriter;

use crate::analyze::analysis::{Analysis, AnalyzeError, CenteredRow};
use crate::dataset::output::write_atomic;
use crate::dataset::props::{TABLE_ZSTD_LEVEL, stamped};

/// What every table of `DIR/sensitivity/` records in its footer: the study it was computed
/// from and the settings of the analysis, so that a half-width read later says what it is.
#[derive(Debug, Clone)]
pub(crate) struct TableMetadata {
    /// `(key, value)` pairs, in the order written.
    pub pairs: Vec<(&'static str, String)>,
}

/// Writes one table of string and number columns atomically (a temporary file renamed into
/// place: a kill or a full disk leaves the previous table or none, never half of one), with
/// `meta` as its key-value metadata.
pub(crate) fn write_table(
    path: &Path,
    columns: Vec<(&str, ArrayRef)>,
    meta: &TableMetadata,
) -> Result<(), AnalyzeError> {
    let fields: Vec<Field> = columns
        .iter()
        .map(|(name, a)| Field::new(*name, a.data_type().clone(), a.null_count() > 0))
        .collect();
    let pairs: Vec<(&str, &str)> = meta.pairs.iter().map(|(k, v)| (*k, v.as_str())).collect();
    let (schema, props) = stamped(Schema::new(fields), TABLE_ZSTD_LEVEL, &pairs);
    let batch = RecordBatch::try_new(
        schema.clone(),
        columns.into_iter().map(|(_, a)| a).collect(),
    )
    .expect("columns of equal length");
    let werr = |source| AnalyzeError::Write {
        path: path.to_owned(),
        source,
    };
    let mut bytes = Vec::new();
    let mut writer = ArrowWriter::try_new(&mut bytes, schema, Some(props)).map_err(werr)?;
    writer.write(&batch).map_err(werr)?;
    writer.close().map_err(werr)?;
    write_atomic(path, &bytes)?;
    Ok(())
}

pub(crate) fn strings<T>(rows: &[T], f: impl Fn(&T) -> &str) -> ArrayRef {
    Arc::new(StringArray::from_iter_values(rows.iter().map(f)))
}

/// A number column; a value that is not finite (an undefined statistic, such as Morris's
/// `sigma` of one trajectory) is written as null, never as NaN.
pub(crate) fn numbers<T>(rows: &[T], f: impl Fn(&T) -> f64) -> ArrayRef {
    optional_numbers(rows, |r| Some(f(r)))
}

/// A number column with nulls where a value is undefined (or not finite).
fn optional_numbers<T>(rows: &[T], f: impl Fn(&T) -> Option<f64>) -> ArrayRef {
    Arc::new(Float64Array::from_iter(
        rows.iter().map(|r| f(r).filter(|v| v.is_finite())),
    ))
}

pub(crate) fn write_tables(
    out: &Path,
    analysis: &Analysis,
    meta: &TableMetadata,
) -> Result<(), AnalyzeError> {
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
                meta,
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
                    meta,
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
                    ("s1", optional_numbers(convergence, |r| r.s1)),
                    ("st", optional_numbers(convergence, |r| r.st)),
                ],
                meta,
            )
        }
        Analysis::Centered { rows, steps } => {
            write_centered(&out.join("centered.parquet"), rows, *steps, meta)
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
            meta,
        ),
    }
}

/// Writes `centered.parquet`.
fn write_centered(
    path: &Path,
    rows: &[CenteredRow],
    steps: u64,
    meta: &TableMetadata,
) -> Result<(), AnalyzeError> {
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
        meta,
    )
}

//! The Parquet tables that `ridesweep analyze` writes under `DIR/sensitivity/`.

use std::fs::File;
use std::path::Path;
use std::sync::Arc;

use arrow_array::{Array, ArrayRef, Float64Array, RecordBatch, StringArray, UInt64Array};
use arrow_schema::{Field, Schema};
use parquet::arrow::ArrowWriter;

use crate::analyze::analysis::{Analysis, AnalyzeError, CenteredRow};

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

pub(crate) fn write_tables(out: &Path, analysis: &Analysis) -> Result<(), AnalyzeError> {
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
            write_centered(&out.join("centered.parquet"), rows, *steps)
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

/// Writes `centered.parquet`.
fn write_centered(path: &Path, rows: &[CenteredRow], steps: u64) -> Result<(), AnalyzeError> {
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

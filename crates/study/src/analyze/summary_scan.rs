//! Reading a finished sweep for `ridesweep analyze`: its manifest, and its summary parts one at
//! a time with only `run_id`, `status` and the analysed columns.

use std::path::Path;

use arrow_array::{Array, ArrayRef, Float64Array, StringArray, UInt32Array, UInt64Array};
use arrow_schema::DataType;
use parquet::arrow::ProjectionMask;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

use crate::dataset::manifest::{Manifest, list_manifests};
use crate::dataset::output::list_summary;

use crate::analyze::analysis::{AnalyzeError, DesignInfo};

/// The manifest of a result directory (the first one, for sharded results).
pub(crate) fn manifest_of(dir: &Path) -> Result<Manifest, AnalyzeError> {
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
    crate::dataset::manifest::check_dataset(dir)?;
    let mut seen = vec![false; design.runs as usize];
    let mut failed = Vec::new();
    let mut values = vec![0.0; outputs.len()];
    for (_, path) in list_summary(dir)?.parts {
        let read_err = |e: &dyn std::fmt::Display| AnalyzeError::Read {
            path: path.clone(),
            reason: e.to_string(),
        };
        let file =
            crate::dataset::output::open_regular(&path).map_err(|source| AnalyzeError::Io {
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
                seen[local as usize] = true;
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
    if let Some(first) = seen.iter().position(|s| !s) {
        return Err(AnalyzeError::MissingRuns {
            dir: dir.to_owned(),
            count: seen.iter().filter(|s| !**s).count() as u64,
            first: design.first_run + first as u64,
        });
    }
    Ok(())
}

/// A numeric value of a column, `None` when null or not numeric.
pub(crate) fn value_at(c: &ArrayRef, row: usize) -> Option<f64> {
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
pub(crate) fn numeric_columns(
    dir: &Path,
    axes: &[String],
) -> Result<Vec<(String, bool)>, AnalyzeError> {
    let mut out: Vec<(String, bool)> = Vec::new();
    for (_, path) in list_summary(dir)?.parts {
        let file =
            crate::dataset::output::open_regular(&path).map_err(|source| AnalyzeError::Io {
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

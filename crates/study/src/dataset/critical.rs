//! The `critical/` table of a sweep: one row per combination of a `critical_speed` block and
//! wheel (`block`, `combination_id` uint64, the blocks' axes, `wheel`, `critical_speed_kmh`,
//! null when no speed of the range lifts the wheel, `status`, `simulations`, `scan_windows`), units and
//! descriptions in the field metadata, the study in the key-value metadata. The searches are
//! `execute::critical`'s.

use crate::definition::search::CriticalSpeeds;

pub use crate::dataset::output::CRITICAL_DIR;

/// The version of the cut of `critical_speed` blocks into parts, recorded in the manifest: 2
/// is up to 64 parts per block (`execute::critical::combinations_per_part`); manifests that
/// record none had 1000 combinations to a part, which `--resume` searches again.
pub const CRITICAL_CUT: u32 = 2;

/// The column that counts the windows of lift-off along a search's scan
/// ([`CriticalSpeeds::scan_windows`]).
pub const SCAN_WINDOWS: &str = "scan_windows";

/// Whether the `critical/` part at `path` is the current one of the combinations `range` of the
/// block `block` (its index in `sweep`): it has this version's columns (a part written before
/// [`SCAN_WINDOWS`] existed is searched again on `--resume`, so that the folder stays one
/// schema) and holds exactly those combinations, four rows each (one per wheel), in order (a
/// part of another cut is searched again).
pub fn holds_combinations(path: &std::path::Path, block: u32, range: std::ops::Range<u64>) -> bool {
    use arrow_array::Array;
    use arrow_array::cast::AsArray;
    use arrow_array::types::UInt64Type;
    let Some(reader) = crate::dataset::output::open_regular(path)
        .ok()
        .and_then(|f| {
            parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(f).ok()
        })
        .filter(|b| b.schema().field_with_name(SCAN_WINDOWS).is_ok())
        .and_then(|b| b.build().ok())
    else {
        return false;
    };
    let mut ids = Vec::new();
    for batch in reader {
        let Ok(batch) = batch else { return false };
        let Some(col) = batch
            .column_by_name("combination_id")
            .and_then(|c| c.as_primitive_opt::<UInt64Type>())
        else {
            return false;
        };
        let Some(blocks) = batch
            .column_by_name("block")
            .and_then(|c| c.as_primitive_opt::<arrow_array::types::UInt32Type>())
        else {
            return false;
        };
        if col.null_count() > 0 || blocks.null_count() > 0 {
            return false;
        }
        if blocks.values().iter().any(|&b| b != block) {
            return false;
        }
        ids.extend(col.values().iter().copied());
    }
    let want: Vec<u64> = range.flat_map(|i| [i; 4]).collect();
    ids == want
}

/// How many combinations of the `critical/` part at `path` failed their search (rows whose
/// `status` is not `ok`, one per wheel: four to a combination).
pub fn failed_searches(path: &std::path::Path) -> Result<u64, crate::dataset::output::OutputError> {
    use crate::dataset::output::OutputError;
    use arrow_array::cast::AsArray;
    let file = crate::dataset::output::open_regular(path)
        .map_err(OutputError::fs("open the part", path))?;
    let damaged = |reason: String| OutputError::Damaged {
        path: path.to_owned(),
        reason,
    };
    let reader = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file)
        .and_then(|b| b.build())
        .map_err(|e| damaged(e.to_string()))?;
    let mut failed_rows = 0u64;
    for batch in reader {
        let batch = batch.map_err(|e| damaged(e.to_string()))?;
        let Some(status) = batch.column_by_name("status") else {
            return Err(damaged("no `status` column".to_owned()));
        };
        let Some(status) = status.as_string_opt::<i32>() else {
            return Err(damaged("its `status` column is not text".to_owned()));
        };
        failed_rows += status.iter().filter(|s| *s != Some("ok")).count() as u64;
    }
    Ok(failed_rows.div_ceil(4))
}

/// One searched combination: its index, axis values and the speeds (or why it failed).
pub type CriticalRow = (u64, Vec<Option<f64>>, Result<CriticalSpeeds, String>);

/// The bytes of one `critical/` part: one row per combination and wheel.
pub fn part_bytes(
    study: &crate::Study,
    block: &crate::definition::spec::CriticalBlock,
    axes: &[String],
    rows: &[CriticalRow],
) -> Result<Vec<u8>, parquet::errors::ParquetError> {
    use arrow_array::builder::{Float64Builder, StringBuilder, UInt32Builder, UInt64Builder};
    use arrow_array::{ArrayRef, RecordBatch};
    use arrow_schema::{DataType, Field, Schema};
    use parquet::arrow::ArrowWriter;
    use std::collections::HashMap;
    use std::sync::Arc;

    let meta = |unit: &str, doc: &str| {
        HashMap::from([
            ("unit".to_owned(), unit.to_owned()),
            ("description".to_owned(), doc.to_owned()),
        ])
    };
    let mut fields = vec![
        Field::new("block", DataType::UInt32, false)
            .with_metadata(meta("", "index of the critical_speed block in sweep")),
        Field::new("combination_id", DataType::UInt64, false)
            .with_metadata(meta("", "index of the combination of the block's axes")),
    ];
    for a in axes {
        // The unit of the path itself: a block's axes need not be axes of the summary.
        let unit = crate::definition::path::Target::parse(a).map_or("", |t| t.unit());
        fields.push(
            Field::new(a, DataType::Float64, true).with_metadata(meta(unit, "value of this axis")),
        );
    }
    fields.push(
        Field::new("wheel", DataType::UInt32, false).with_metadata(meta(
            "",
            "1 front-left, 2 front-right, 3 rear-left, 4 rear-right",
        )),
    );
    fields.push(
        Field::new("critical_speed_kmh", DataType::Float64, true).with_metadata(meta(
            "km/h",
            "lowest speed in the range at which the wheel loses contact (null: none in the range)",
        )),
    );
    fields.push(
        Field::new("status", DataType::Utf8, false)
            .with_metadata(meta("", "ok, or why the search failed")),
    );
    fields.push(
        Field::new("simulations", DataType::UInt32, false)
            .with_metadata(meta("", "simulations the search ran")),
    );
    fields.push(
        Field::new(SCAN_WINDOWS, DataType::UInt32, true).with_metadata(meta(
            "",
            "separate runs of scan points at which the wheel lifted: above 1, lift-off stops and starts again along the range, and a window narrower than the scan spacing below critical_speed_kmh may be missed (raise scan_points); null when the search failed",
        )),
    );
    let document = study.document_json();
    let (schema, props) = crate::dataset::props::stamped(
        Schema::new(fields),
        crate::dataset::props::TABLE_ZSTD_LEVEL,
        &[
            (crate::dataset::output::KEY_STUDY, &document),
            (crate::dataset::output::KEY_STUDY_HASH, &study.hash),
            (
                crate::dataset::output::KEY_VERSION,
                env!("CARGO_PKG_VERSION"),
            ),
        ],
    );
    let n = rows.len() * 4;
    let mut b_block = UInt32Builder::with_capacity(n);
    let mut b_combo = UInt64Builder::with_capacity(n);
    let mut b_axes: Vec<Float64Builder> = axes
        .iter()
        .map(|_| Float64Builder::with_capacity(n))
        .collect();
    let mut b_wheel = UInt32Builder::with_capacity(n);
    let mut b_speed = Float64Builder::with_capacity(n);
    let mut b_status = StringBuilder::with_capacity(n, 4 * n);
    let mut b_sims = UInt32Builder::with_capacity(n);
    let mut b_windows = UInt32Builder::with_capacity(n);
    for (i, values, result) in rows {
        for j in 0..4 {
            b_block.append_value(block.block_index as u32);
            b_combo.append_value(*i);
            for (k, a) in axes.iter().enumerate() {
                let v = block
                    .axes()
                    .iter()
                    .position(|x| x == a)
                    .and_then(|p| values.get(p).copied().flatten());
                b_axes[k].append_option(v);
            }
            b_wheel.append_value(j as u32 + 1);
            match result {
                Ok(r) => {
                    b_speed.append_option(r.speed_kmh[j]);
                    b_status.append_value("ok");
                    b_sims.append_value(r.simulations);
                    b_windows.append_value(r.scan_windows[j]);
                }
                Err(e) => {
                    b_speed.append_null();
                    b_status.append_value(format!("failed: {e}"));
                    b_sims.append_value(0);
                    b_windows.append_null();
                }
            }
        }
    }
    let mut columns: Vec<ArrayRef> = vec![Arc::new(b_block.finish()), Arc::new(b_combo.finish())];
    for mut b in b_axes {
        columns.push(Arc::new(b.finish()));
    }
    columns.push(Arc::new(b_wheel.finish()));
    columns.push(Arc::new(b_speed.finish()));
    columns.push(Arc::new(b_status.finish()));
    columns.push(Arc::new(b_sims.finish()));
    columns.push(Arc::new(b_windows.finish()));
    let batch = RecordBatch::try_new(schema.clone(), columns)?;
    let mut buf = Vec::new();
    let mut w = ArrowWriter::try_new(&mut buf, schema, Some(props))?;
    w.write(&batch)?;
    w.close()?;
    Ok(buf)
}

//! `ridesweep export DIR --long`: the summary as a tidy long table, one row per run, wheel and
//! per-wheel metric: `run_id`, the swept axes, `status`, `wheel` (1..4), `metric` (the
//! column name without its wheel, e.g. `t_lc_s`, `r_max_n`, `dlc`, `lift_offs`), `unit` and
//! `value` (float64; null where the run failed or the metric is undefined). Metrics without a
//! wheel (ride metrics, solver statistics) stay in the summary.

use std::path::Path;
use std::sync::Arc;

use arrow_array::{ArrayRef, Float64Array, RecordBatch, StringArray, UInt32Array, UInt64Array};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::ArrowWriter;

use crate::dataset::output::{
    KEY_AXIS_ORDER, KEY_STUDY, KEY_STUDY_HASH, KEY_VERSION, OutputError, footer_entries,
    footer_rows, list_summary, read_part_batches, write_atomic_with,
};
use crate::dataset::props::{TABLE_ZSTD_LEVEL, stamped};
use crate::view::plot::{PlotError, Summary, wheel_split};

pub use crate::dataset::LONG_FILE;

/// Where `ridesweep export DIR --long --out OUT` writes: `OUT`, or `DIR/summary_long.parquet`
/// without it. Refused with a message naming `--out`: a directory, and any file inside one of
/// the result directory's own folders (`summary/`, `runs/`, ...) or in the place of its
/// manifest, where the long table would replace or join the dataset's parts.
pub fn long_output_path(dir: &Path, out: Option<&Path>) -> Result<std::path::PathBuf, String> {
    let Some(out) = out else {
        return Ok(dir.join(LONG_FILE));
    };
    if out.is_dir() {
        // Suggest a file there only where it may go (not inside the dataset's folders).
        let inside = out.join(LONG_FILE);
        let example = if long_output_path(dir, Some(&inside)).is_ok() {
            inside
        } else {
            dir.join(LONG_FILE)
        };
        return Err(format!(
            "--out {}: is a directory; give the file to write, e.g. {}",
            out.display(),
            example.display()
        ));
    }
    // Compare real locations: the nearest existing ancestor of the file, resolved.
    let resolve = crate::dataset::resolved;
    let (dir_real, out_real) = (resolve(dir), resolve(out));
    if let Ok(inside) = out_real.strip_prefix(&dir_real) {
        let mut parts = inside.components();
        let first = parts
            .next()
            .map(|c| c.as_os_str().to_string_lossy().into_owned());
        let nested = parts.next().is_some();
        if let Some(first) = first
            && (nested || crate::dataset::manifest::is_manifest_name(&first))
        {
            return Err(format!(
                "--out {}: lies in {}'s `{first}`, which `ridesweep run` owns (the long table \
                 would replace or join its files); write it beside them (the default, {}) or \
                 outside the result directory",
                out.display(),
                dir.display(),
                dir.join(LONG_FILE).display()
            ));
        }
    }
    // Inside another result directory's folders it would join that dataset.
    if let Some((other, folder)) = crate::dataset::owning_dataset(out) {
        return Err(format!(
            "--out {}: lies in {}'s `{folder}`, which `ridesweep run` owns (the long table \
             would join that dataset's files); write it outside that result directory's folders",
            out.display(),
            other.display(),
        ));
    }
    // Under the long table's own name beside another result directory's manifest it would
    // pass for that study's long table (and its `run --force` would delete it); another
    // name beside its folders is the user's file.
    if let Some(parent) = out_real.parent()
        && out_real.file_name() == Some(std::ffi::OsStr::new(LONG_FILE))
        && parent != dir_real
        && crate::dataset::manifest::list_manifests(parent).is_ok_and(|(m, _)| !m.is_empty())
    {
        return Err(format!(
            "--out {}: is the long table's name in another result directory, {}, where it would pass for the long table of the results there; write it into {} (the default, {}), or under another name",
            out.display(),
            parent.display(),
            dir.display(),
            dir.join(LONG_FILE).display()
        ));
    }
    // An existing `--out` is replaced (written beside, then renamed over): only a regular
    // Parquet file may be, never a link (the link, not its target, would be replaced), a
    // device, or a file of another kind.
    if let Ok(meta) = std::fs::symlink_metadata(out) {
        let refuse = |what: &str| {
            Err(format!(
                "--out {}: {what}; ridesweep replaces only a Parquet file there: give a new file \
                 name, or delete it first",
                out.display()
            ))
        };
        if meta.file_type().is_symlink() {
            return refuse("is a symbolic link");
        }
        if !meta.is_file() {
            return refuse("exists and is not a regular file (a device, FIFO or socket)");
        }
        let parquet = std::fs::File::open(out)
            .is_ok_and(|mut f| crate::dataset::output::starts_with_parquet_magic(&mut f));
        if !parquet {
            return refuse("exists and is not a Parquet file");
        }
    }
    Ok(out.to_owned())
}

/// How many runs the long table at `path` holds, and of how many the study has, from its
/// metadata; `None` when the file is none or was written before the table recorded them.
pub fn long_table_runs(path: &Path) -> Option<(u64, u64)> {
    let kv = footer_entries(path, &[KEY_LONG_RUNS, KEY_LONG_STUDY_RUNS]).ok()?;
    let value = |k: &str| kv.iter().find(|(key, _)| key == k)?.1.parse().ok();
    Some((value(KEY_LONG_RUNS)?, value(KEY_LONG_STUDY_RUNS)?))
}

/// One row of the long table.
#[derive(Debug, Clone, PartialEq)]
pub struct LongRow {
    /// Index into the summary's rows.
    pub row: usize,
    /// Wheel, 1-based.
    pub wheel: u8,
    /// Metric name without the wheel (`t_lc_s`).
    pub metric: String,
    /// Unit of the metric.
    pub unit: String,
    /// Value.
    pub value: Option<f64>,
}

/// The long rows of `summary`, by run, then metric in column order, then wheel.
pub fn long_rows(summary: &Summary) -> Vec<LongRow> {
    // (column index, metric, wheel) of every per-wheel column.
    let mut cols: Vec<(usize, String, u8)> = summary
        .columns
        .iter()
        .enumerate()
        .filter_map(|(i, c)| {
            let (stem, rest, j) = wheel_split(&c.name)?;
            Some((i, format!("{stem}{rest}"), j as u8))
        })
        .collect();
    // Metric order: first appearance; wheels ascending.
    let order: Vec<String> = {
        let mut o: Vec<String> = Vec::new();
        for (_, m, _) in &cols {
            if !o.contains(m) {
                o.push(m.clone());
            }
        }
        o
    };
    cols.sort_by_key(|(_, m, j)| (order.iter().position(|o| o == m), *j));
    let mut out = Vec::new();
    for (r, row) in summary.rows.iter().enumerate() {
        for (i, m, j) in &cols {
            out.push(LongRow {
                row: r,
                wheel: *j,
                metric: m.clone(),
                unit: summary.columns[*i].unit.clone(),
                value: row.values.get(*i).copied().flatten(),
            });
        }
    }
    out
}

/// What [`write_long`] wrote.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LongCounts {
    /// Rows of the long table.
    pub rows: usize,
    /// Runs they come from.
    pub runs: usize,
    /// Runs of the study (more than `runs` for an unfinished sweep).
    pub study_runs: u64,
}

/// Footer entries of the summary that the long table keeps: the study, its hash, the version
/// and the axis order, so that the table says how it was made.
const KEPT_KEYS: [&str; 4] = [KEY_STUDY, KEY_STUDY_HASH, KEY_VERSION, KEY_AXIS_ORDER];

/// Key-value metadata of the long table: how many runs it holds (decimal).
pub const KEY_LONG_RUNS: &str = "ridesweep.long.runs";
/// Key-value metadata of the long table: how many runs the study has (decimal); fewer in
/// [`KEY_LONG_RUNS`] means the table was drawn from an unfinished sweep.
pub const KEY_LONG_STUDY_RUNS: &str = "ridesweep.long.study_runs";

/// Writes the long table of the summary of `dir` to `path` (Parquet, zstd), part by part, so
/// that memory stays that of one summary part whatever the study's size; the summary's study,
/// hash, version and axis order are in its key-value metadata (and the schema's, for pyarrow),
/// and the file's metadata says how many runs it holds of how many ([`KEY_LONG_RUNS`],
/// [`KEY_LONG_STUDY_RUNS`]), so that a table drawn from an unfinished sweep says so.
/// Written beside `path` and renamed into place: an error leaves the previous file or none.
/// The dataset's checks of [`read_dataset`](crate::dataset::manifest::read_dataset) come first.
pub fn write_long(dir: &Path, path: &Path) -> Result<LongCounts, PlotError> {
    // The checks of every reader; the status they read says how many runs the table holds.
    let st = crate::dataset::manifest::checked_status(dir)?.unwrap_or_default();
    let parts = list_summary(dir)?.parts;
    if parts.is_empty() && st.study_runs == 0 && !st.study_hash.is_empty() {
        return Err(PlotError::NoRuns {
            dir: dir.to_owned(),
        });
    }
    let Some((_, first)) = parts.first() else {
        return Err(PlotError::NoSummary {
            dir: dir.to_owned(),
        });
    };
    let mut entries = footer_entries(first, &KEPT_KEYS)?;
    // The runs of the parts read below (one row each), not of the status read before them:
    // a sweep still running commits parts in between.
    let held = parts
        .iter()
        .map(|(_, part)| footer_rows(part))
        .sum::<Result<u64, _>>()?;
    entries.push((KEY_LONG_RUNS.to_owned(), held.to_string()));
    entries.push((KEY_LONG_STUDY_RUNS.to_owned(), st.study_runs.to_string()));
    let pairs: Vec<(&str, &str)> = entries
        .iter()
        .map(|(k, v)| (k.as_str(), v.as_str()))
        .collect();
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(OutputError::fs(
            "create the folder of the long table",
            parent,
        ))?;
    }
    // The first part gives the schema (every part of one study has the same columns).
    let part_summary =
        |part: &Path| Summary::of_batches(dir, None, None, &read_part_batches(part)?);
    let first_summary = part_summary(first)?;
    let (schema, props) = stamped(long_schema(&first_summary), TABLE_ZSTD_LEVEL, &pairs);
    let mut counts = LongCounts {
        rows: 0,
        runs: 0,
        study_runs: st.study_runs,
    };
    write_atomic_with(path, |file, tmp| -> Result<(), PlotError> {
        let perr = |source| OutputError::Parquet {
            path: tmp.to_owned(),
            source,
        };
        let mut writer = ArrowWriter::try_new(file, schema.clone(), Some(props)).map_err(perr)?;
        let rest = parts[1..].iter().map(|(_, part)| part_summary(part));
        for (summary, (_, part)) in std::iter::once(Ok(first_summary)).chain(rest).zip(&parts) {
            let summary = summary?;
            let rows = long_rows(&summary);
            let batch = long_batch(&summary, &rows, schema.clone()).map_err(|source| {
                OutputError::Arrow {
                    path: part.clone(),
                    source,
                }
            })?;
            writer.write(&batch).map_err(perr)?;
            counts.rows += rows.len();
            counts.runs += summary.rows.len();
        }
        writer.close().map_err(perr)?;
        Ok(())
    })?;
    Ok(counts)
}

/// The columns of the long table of `summary`: `run_id`, its axes (text axes as text), then
/// `status`, `wheel`, `metric`, `unit` and `value`.
fn long_schema(summary: &Summary) -> Schema {
    let mut fields = vec![Field::new("run_id", DataType::UInt64, false)];
    for a in &summary.axes {
        let ty = if a.is_text() {
            DataType::Utf8
        } else {
            DataType::Float64
        };
        fields.push(
            Field::new(&a.path, ty, true).with_metadata(
                [("unit".to_owned(), a.unit.clone())]
                    .into_iter()
                    .collect::<arrow_schema::Metadata>(),
            ),
        );
    }
    fields.push(Field::new("status", DataType::Utf8, false));
    // uint32 as in `critical/`, so that the two tables join on it in any reader (Polars refuses
    // keys of two integer types).
    fields.push(Field::new("wheel", DataType::UInt32, false));
    fields.push(Field::new("metric", DataType::Utf8, false));
    fields.push(Field::new("unit", DataType::Utf8, false));
    fields.push(Field::new("value", DataType::Float64, true));
    Schema::new(fields)
}

/// The long `rows` of `summary` as one batch of `schema` ([`long_schema`]'s columns).
fn long_batch(
    summary: &Summary,
    rows: &[LongRow],
    schema: arrow_schema::SchemaRef,
) -> Result<RecordBatch, arrow_schema::ArrowError> {
    let run = |l: &LongRow| &summary.rows[l.row];
    let mut arrays: Vec<ArrayRef> = vec![Arc::new(UInt64Array::from_iter_values(
        rows.iter().map(|l| run(l).run_id),
    ))];
    for (k, a) in summary.axes.iter().enumerate() {
        if a.is_text() {
            // A text axis stays text: its values, not their category indices.
            arrays.push(Arc::new(StringArray::from_iter(
                rows.iter().map(|l| run(l).axes[k].map(|v| a.text(v))),
            )));
        } else {
            arrays.push(Arc::new(Float64Array::from_iter(
                rows.iter().map(|l| run(l).axes[k]),
            )));
        }
    }
    arrays.push(Arc::new(StringArray::from_iter_values(
        rows.iter().map(|l| run(l).status.as_str()),
    )));
    arrays.push(Arc::new(UInt32Array::from_iter_values(
        rows.iter().map(|l| u32::from(l.wheel)),
    )));
    arrays.push(Arc::new(StringArray::from_iter_values(
        rows.iter().map(|l| l.metric.as_str()),
    )));
    arrays.push(Arc::new(StringArray::from_iter_values(
        rows.iter().map(|l| l.unit.as_str()),
    )));
    arrays.push(Arc::new(Float64Array::from_iter(
        rows.iter().map(|l| l.value),
    )));
    RecordBatch::try_new(schema, arrays)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `export --long --out` once wrote over `DIR/summary/part-00000.parquet` and lost the
    /// results: every path inside the result directory's folders or on its manifest is
    /// refused, naming `--out`; beside them and outside the directory is fine.
    #[test]
    fn an_existing_out_is_replaced_only_when_it_is_a_parquet_file() {
        // `export --long --out /dev/null` once replaced the device node with a regular file,
        // and `--out study.json` overwrote the study.
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("res");
        std::fs::create_dir_all(&dir).unwrap();
        let study = tmp.path().join("study.json");
        std::fs::write(&study, "{}").unwrap();
        let old = tmp.path().join("old.parquet");
        std::fs::write(&old, b"PAR1 then the rest").unwrap();
        let link = tmp.path().join("link.parquet");
        std::os::unix::fs::symlink(&old, &link).unwrap();
        for (out, says) in [
            (Path::new("/dev/null"), "is not a regular file"),
            (study.as_path(), "is not a Parquet file"),
            (link.as_path(), "is a symbolic link"),
        ] {
            let e = long_output_path(&dir, Some(out)).unwrap_err();
            assert!(e.starts_with("--out ") && e.contains(says), "{e}");
        }
        assert_eq!(long_output_path(&dir, Some(&old)).unwrap(), old);
        let new = tmp.path().join("new.parquet");
        assert_eq!(long_output_path(&dir, Some(&new)).unwrap(), new);
    }

    #[test]
    fn the_long_table_never_lands_among_the_dataset_files() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("res");
        std::fs::create_dir_all(dir.join("summary")).unwrap();
        std::fs::write(dir.join("summary/part-00000.parquet"), b"x").unwrap();
        std::fs::write(dir.join("manifest.json"), b"{}").unwrap();
        for bad in [
            dir.join("summary/part-00000.parquet"),
            dir.join("summary/long.parquet"),
            dir.join("runs/new/long.parquet"),
            dir.join("manifest.json"),
            dir.join("manifest-shard-1-of-4.json"),
            dir.join("summary/../summary/x.parquet"),
        ] {
            let e = long_output_path(&dir, Some(&bad)).unwrap_err();
            assert!(
                e.starts_with("--out ") && e.contains("ridesweep run"),
                "{e}"
            );
        }
        let e = long_output_path(&dir, Some(tmp.path())).unwrap_err();
        assert!(e.contains("is a directory"), "{e}");
        // A folder of the dataset: the example is the default place, not a file in it, which
        // would be refused (it suggested `res/summary/summary_long.parquet`).
        let e = long_output_path(&dir, Some(&dir.join("summary"))).unwrap_err();
        let default = dir.join(LONG_FILE);
        assert!(e.ends_with(&format!("e.g. {}", default.display())), "{e}");
        for good in [
            dir.join("long.parquet"),
            tmp.path().join("elsewhere/long.parquet"),
        ] {
            assert_eq!(long_output_path(&dir, Some(&good)).unwrap(), good);
        }
        assert_eq!(long_output_path(&dir, None).unwrap(), dir.join(LONG_FILE));
    }

    /// The long table of a dataset of several parts, written part by part, holds the rows of
    /// the whole summary's long view in run order, zstd-compressed, with the study's hash and
    /// the document in its footer and schema (it once had no metadata and no compression, and
    /// held the whole study in memory).
    #[test]
    fn the_long_table_is_written_part_by_part_and_says_how_it_was_made() {
        use crate::Study;
        use crate::execute::runner::{RunOptions, run_study};
        let text = r#"{"name": "long", "vehicle": {"preset": "gaz66"},
            "road": {"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.2},
            "speed_kmh": 60, "t_max_s": 0.5,
            "sweep": [{"grid": {"speed_kmh": [40, 50, 60, 70, 80]}}]}"#;
        let study = Study::from_json_str(text, Path::new("long.json")).unwrap();
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("out");
        let opts = RunOptions {
            threads: Some(2),
            rows_per_part: Some(2),
            ..RunOptions::new(dir.clone())
        };
        assert_eq!(run_study(&study, &opts).unwrap().parts_written, 3);
        let path = tmp.path().join("long.parquet");
        let counts = write_long(&dir, &path).unwrap();
        let whole = Summary::read(&dir).unwrap();
        let expected = long_rows(&whole);
        assert_eq!(
            counts,
            LongCounts {
                rows: expected.len(),
                runs: 5,
                study_runs: 5,
            }
        );
        let file = std::fs::File::open(&path).unwrap();
        let reader =
            parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file).unwrap();
        let meta = reader.metadata().clone();
        let kv = meta.file_metadata().key_value_metadata().unwrap();
        let hash = kv.iter().find(|e| e.key == KEY_STUDY_HASH).unwrap();
        assert_eq!(hash.value.as_deref(), Some(study.hash.as_str()));
        assert!(kv.iter().any(|e| e.key == KEY_STUDY));
        assert!(matches!(
            meta.row_group(0).column(0).compression(),
            parquet::basic::Compression::ZSTD(_)
        ));
        let reader = reader.build().unwrap();
        let mut ids = Vec::new();
        let mut values = Vec::new();
        for b in reader {
            let b = b.unwrap();
            let id = b.column_by_name("run_id").unwrap();
            let id = id.as_any().downcast_ref::<UInt64Array>().unwrap();
            ids.extend(id.values().iter().copied());
            let v = b.column_by_name("value").unwrap();
            let v = v.as_any().downcast_ref::<Float64Array>().unwrap();
            values.extend(v.iter());
        }
        let want_ids: Vec<u64> = expected.iter().map(|l| whole.rows[l.row].run_id).collect();
        assert_eq!(ids, want_ids);
        let want: Vec<Option<f64>> = expected.iter().map(|l| l.value).collect();
        assert_eq!(values, want);
    }
}

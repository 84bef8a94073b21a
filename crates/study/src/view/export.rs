//! `ridesweep export DIR --long`: the summary as a tidy long table, one row per run, wheel and
//! per-wheel metric: `run_id`, the swept axes, `status`, `wheel` (1..4), `metric` (the
//! column name without its wheel, e.g. `t_lc_s`, `r_max_n`, `dlc`, `lift_offs`), `unit` and
//! `value` (float64; null where the run failed or the metric is undefined). Metrics without a
//! wheel (ride metrics, solver statistics) stay in the summary.

use std::path::Path;
use std::sync::Arc;

use arrow_array::{ArrayRef, Float64Array, RecordBatch, StringArray, UInt8Array, UInt64Array};
use arrow_schema::{Field, Schema};
use parquet::arrow::ArrowWriter;

use crate::dataset::output::{OutputError, write_atomic};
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
        return Err(format!(
            "--out {}: is a directory; give the file to write, e.g. {}",
            out.display(),
            out.join(LONG_FILE).display()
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

/// Writes the long table of `summary` to `path` (Parquet, written atomically); returns the
/// number of rows.
pub fn write_long(summary: &Summary, path: &Path) -> Result<usize, PlotError> {
    let rows = long_rows(summary);
    let mut fields = vec![Field::new("run_id", arrow_schema::DataType::UInt64, false)];
    let mut arrays: Vec<ArrayRef> = vec![Arc::new(UInt64Array::from_iter_values(
        rows.iter().map(|l| summary.rows[l.row].run_id),
    ))];
    for (k, a) in summary.axes.iter().enumerate() {
        let md: std::collections::HashMap<String, String> =
            [("unit".to_owned(), a.unit.clone())].into_iter().collect();
        if a.is_text() {
            // A text axis stays text: its values, not their category indices.
            fields.push(Field::new(&a.path, arrow_schema::DataType::Utf8, true).with_metadata(md));
            arrays.push(Arc::new(StringArray::from_iter(
                rows.iter()
                    .map(|l| summary.rows[l.row].axes[k].map(|v| a.text(v))),
            )));
            continue;
        }
        fields.push(Field::new(&a.path, arrow_schema::DataType::Float64, true).with_metadata(md));
        arrays.push(Arc::new(Float64Array::from_iter(
            rows.iter().map(|l| summary.rows[l.row].axes[k]),
        )));
    }
    fields.push(Field::new("status", arrow_schema::DataType::Utf8, false));
    arrays.push(Arc::new(StringArray::from_iter_values(
        rows.iter().map(|l| summary.rows[l.row].status.as_str()),
    )));
    fields.push(Field::new("wheel", arrow_schema::DataType::UInt8, false));
    arrays.push(Arc::new(UInt8Array::from_iter_values(
        rows.iter().map(|l| l.wheel),
    )));
    fields.push(Field::new("metric", arrow_schema::DataType::Utf8, false));
    arrays.push(Arc::new(StringArray::from_iter_values(
        rows.iter().map(|l| l.metric.as_str()),
    )));
    fields.push(Field::new("unit", arrow_schema::DataType::Utf8, false));
    arrays.push(Arc::new(StringArray::from_iter_values(
        rows.iter().map(|l| l.unit.as_str()),
    )));
    fields.push(Field::new("value", arrow_schema::DataType::Float64, true));
    arrays.push(Arc::new(Float64Array::from_iter(
        rows.iter().map(|l| l.value),
    )));
    let schema = Arc::new(Schema::new(fields));
    let arrow_err = |source| OutputError::Arrow {
        path: path.to_owned(),
        source,
    };
    let batch = RecordBatch::try_new(schema.clone(), arrays).map_err(arrow_err)?;
    let perr = |source| OutputError::Parquet {
        path: path.to_owned(),
        source,
    };
    let mut bytes = Vec::new();
    {
        let mut w = ArrowWriter::try_new(&mut bytes, schema, None).map_err(perr)?;
        w.write(&batch).map_err(perr)?;
        w.close().map_err(perr)?;
    }
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(OutputError::io(parent))?;
    }
    write_atomic(path, &bytes)?;
    Ok(rows.len())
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
        for good in [
            dir.join("long.parquet"),
            tmp.path().join("elsewhere/long.parquet"),
        ] {
            assert_eq!(long_output_path(&dir, Some(&good)).unwrap(), good);
        }
        assert_eq!(long_output_path(&dir, None).unwrap(), dir.join(LONG_FILE));
    }
}

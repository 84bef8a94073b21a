//! Measured road profiles read from CSV or Parquet files: columns `x_m`, `z_left_m`,
//! `z_right_m`, one sample per row, `x_m` strictly increasing.
//!
//! **CSV** (`.csv`): a header line naming the three columns (in any order), then one line of
//! comma-separated numbers per sample. Blank lines and lines starting with `#` are skipped;
//! fields may be padded with spaces. Errors name the line.
//!
//! **Parquet** (`.parquet`, `.pq`): the three columns as `Float64` (or `Float32`), no nulls;
//! other columns are ignored. Errors name the row, counted from 1.
//!
//! The data are read once, when the study loads, and checked by the core's
//! [`ridesweep_core::Measured`] rules; runs share them.

use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::cast::AsArray;
use arrow_array::types::{Float32Type, Float64Type};
use arrow_schema::DataType;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use ridesweep_core::MeasuredError;
use ridesweep_core::error::Shown;
use sha2::{Digest, Sha256};

use crate::definition::error::DataProblem;

/// The columns of a measured profile file, in the order they are stored here.
pub const COLUMNS: [&str; 3] = ["x_m", "z_left_m", "z_right_m"];

/// The samples of a measured profile file, checked.
#[derive(Clone)]
pub struct MeasuredData {
    /// The file, as resolved against the study file's directory.
    pub path: PathBuf,
    /// Distances [m], strictly increasing.
    pub x_m: Arc<[f64]>,
    /// Heights of the left track [m].
    pub z_left_m: Arc<[f64]>,
    /// Heights of the right track [m].
    pub z_right_m: Arc<[f64]>,
    /// SHA-256 of the file's bytes.
    pub digest: [u8; 32],
    /// Smallest distance between two samples [m].
    min_gap_m: f64,
    /// Largest `|x_m|` [m].
    span_m: f64,
}

impl fmt::Debug for MeasuredData {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // The file's name and contents, not the path it was reached by: the runs table holds
        // this text, and one study run from another directory must give the same rows.
        let sha: String = self.digest[..8]
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
        f.debug_struct("MeasuredData")
            .field(
                "file",
                &self
                    .path
                    .file_name()
                    .map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
            )
            .field("sha256", &format_args!("{sha}…"))
            .field("samples", &self.x_m.len())
            .finish()
    }
}

impl PartialEq for MeasuredData {
    fn eq(&self, other: &Self) -> bool {
        self.path == other.path && self.digest == other.digest
    }
}

impl MeasuredData {
    /// Whether both tracks have the same heights.
    pub fn tracks_identical(&self) -> bool {
        self.z_left_m == self.z_right_m
    }

    /// Whether adding `start_m` to every distance keeps the samples strictly increasing:
    /// the rounding of the sum, at most an ulp of `|start| + max |x|`, stays below half the
    /// smallest gap.
    pub fn can_shift_by(&self, start_m: f64) -> bool {
        shift_keeps_apart(start_m, self.span_m, self.min_gap_m)
    }

    /// Reads and checks `path`; the format comes from its extension.
    pub fn read(path: &Path) -> Result<MeasuredData, DataProblem> {
        // A FIFO would block the load forever and a device never end: only regular files.
        let meta = std::fs::metadata(path).map_err(DataProblem::Read)?;
        if !meta.is_file() {
            return Err(DataProblem::Read(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "not a regular file (a directory, FIFO or device)",
            )));
        }
        let bytes = std::fs::read(path).map_err(DataProblem::Read)?;
        let digest: [u8; 32] = Sha256::digest(&bytes).into();
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("")
            .to_ascii_lowercase();
        let (cols, place) = match ext.as_str() {
            "csv" => read_csv(&bytes)?,
            "parquet" | "pq" => read_parquet(path)?,
            _ => return Err(DataProblem::Format { extension: ext }),
        };
        let [x, l, r] = cols;
        ridesweep_core::road::measured::check_columns(&x, &l, &r)
            .map_err(|e| samples_problem(e, &place))?;
        let min_gap_m = x
            .windows(2)
            .map(|w| w[1] - w[0])
            .fold(f64::INFINITY, f64::min);
        let span_m = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if !shift_keeps_apart(0.0, span_m, min_gap_m) {
            return Err(too_close(&x, &place));
        }
        Ok(MeasuredData {
            path: path.to_owned(),
            x_m: x.into(),
            z_left_m: l.into(),
            z_right_m: r.into(),
            digest,
            min_gap_m,
            span_m,
        })
    }
}

/// Whether samples at most `span_m` from zero and at least `min_gap_m` apart stay apart
/// after `start_m` is added to each ([`MeasuredData::can_shift_by`]).
fn shift_keeps_apart(start_m: f64, span_m: f64, min_gap_m: f64) -> bool {
    (start_m.abs() + span_m) * f64::EPSILON < 0.5 * min_gap_m
}

/// The samples of `x` (checked: finite, increasing) are too close together for their
/// distance from zero: rounding a distance that large, as placing the profile on the road
/// does, could merge or reorder them. Names the closer sample of the closest pair and the
/// sample farthest from zero.
fn too_close(x: &[f64], place: &Place) -> DataProblem {
    let close = (1..x.len())
        .min_by(|&i, &j| (x[i] - x[i - 1]).total_cmp(&(x[j] - x[j - 1])))
        .expect("at least two samples");
    let far = (0..x.len())
        .max_by(|&i, &j| x[i].abs().total_cmp(&x[j].abs()))
        .expect("at least two samples");
    let span_m = x[far].abs();
    let unit = match place {
        Place::Lines(_) => "line",
        Place::Rows => "row",
    };
    DataProblem::Samples {
        at: place.of(close + 1),
        message: format!(
            "x_m = {} is {} m after x_m = {} on the {unit} before, too close together for samples that reach |x_m| = {} ({}): distances that large round by up to {:.1e} m, which would merge or reorder them; keep every two samples more than {:.1e} m apart, or give distances nearer to zero (and place the profile with `start_m`)",
            Shown(x[close]),
            Shown(x[close] - x[close - 1]),
            Shown(x[close - 1]),
            Shown(span_m),
            place.of(far + 1),
            0.5 * span_m * f64::EPSILON,
            2.0 * span_m * f64::EPSILON,
        ),
    }
}

/// Where sample `i` (from 0) sits in its file: a CSV line or a Parquet row.
enum Place {
    /// Line numbers (from 1) of the samples.
    Lines(Vec<usize>),
    Rows,
}

impl Place {
    fn of(&self, sample: usize) -> String {
        match self {
            Place::Lines(lines) => format!("line {}", lines[sample - 1]),
            Place::Rows => format!("row {sample}"),
        }
    }
}

/// The core's verdict on the samples, with the line or row of the file.
fn samples_problem(e: MeasuredError, place: &Place) -> DataProblem {
    let (at, message) = match e {
        MeasuredError::TooFew { count } => {
            return DataProblem::TooFew { count };
        }
        MeasuredError::Lengths { .. } => unreachable!("the reader makes columns of one length"),
        MeasuredError::NonFinite {
            sample,
            column,
            value,
        } => (
            place.of(sample),
            format!("`{column}` = {value} is not a finite number"),
        ),
        MeasuredError::OutOfRange {
            sample,
            column,
            what,
        } => (place.of(sample), format!("`{column}` {what}")),
        MeasuredError::NotIncreasing {
            sample,
            x_m,
            previous_m,
        } => (
            place.of(sample),
            format!(
                "x_m = {x_m} is not greater than x_m = {previous_m} on the {} before: sort the samples by x_m and remove duplicates",
                match place {
                    Place::Lines(_) => "line",
                    Place::Rows => "row",
                }
            ),
        ),
    };
    DataProblem::Samples { at, message }
}

fn read_csv(bytes: &[u8]) -> Result<([Vec<f64>; 3], Place), DataProblem> {
    let text = std::str::from_utf8(bytes).map_err(|e| DataProblem::Text {
        offset: e.valid_up_to(),
    })?;
    // Spreadsheets save UTF-8 with a byte-order mark; it is not part of the header.
    let text = crate::definition::source::without_bom(text);
    let mut order: Option<[usize; 3]> = None;
    let mut cols: [Vec<f64>; 3] = Default::default();
    let mut lines = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line_no = i + 1;
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let Some(order) = order else {
            order = Some(header(&fields, line_no)?);
            continue;
        };
        if fields.len() != 3 {
            return Err(DataProblem::Fields {
                line: line_no,
                count: fields.len(),
            });
        }
        for (c, &f) in order.iter().enumerate() {
            let text = fields[f];
            let v: f64 = text.parse().map_err(|_| DataProblem::Number {
                line: line_no,
                column: COLUMNS[c],
                text: text.to_owned(),
            })?;
            cols[c].push(v);
        }
        lines.push(line_no);
    }
    if order.is_none() {
        return Err(DataProblem::NoHeader);
    }
    Ok((cols, Place::Lines(lines)))
}

/// Position of each of [`COLUMNS`] in a CSV header.
fn header(fields: &[&str], line: usize) -> Result<[usize; 3], DataProblem> {
    let bad = || DataProblem::Header {
        line,
        found: fields.join(","),
    };
    if fields.len() != 3 {
        return Err(bad());
    }
    let mut order = [0; 3];
    for (c, name) in COLUMNS.iter().enumerate() {
        order[c] = fields.iter().position(|f| f == name).ok_or_else(bad)?;
    }
    Ok(order)
}

fn read_parquet(path: &Path) -> Result<([Vec<f64>; 3], Place), DataProblem> {
    let parquet = |e: &dyn fmt::Display| DataProblem::Parquet {
        message: e.to_string(),
    };
    let file = crate::dataset::output::open_regular(path).map_err(DataProblem::Read)?;
    let builder = ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| parquet(&e))?;
    let schema = builder.schema().clone();
    for name in COLUMNS {
        let field = schema
            .field_with_name(name)
            .map_err(|_| DataProblem::MissingColumn { column: name })?;
        if !matches!(field.data_type(), DataType::Float64 | DataType::Float32) {
            return Err(DataProblem::ColumnType {
                column: name,
                found: field.data_type().to_string(),
            });
        }
    }
    let reader = builder.build().map_err(|e| parquet(&e))?;
    let mut cols: [Vec<f64>; 3] = Default::default();
    for batch in reader {
        let batch = batch.map_err(|e| parquet(&e))?;
        let first_row = cols[0].len();
        for (c, name) in COLUMNS.iter().enumerate() {
            let array = batch
                .column_by_name(name)
                .expect("the schema has the column");
            if let Some(i) = (0..array.len()).find(|&i| array.is_null(i)) {
                return Err(DataProblem::Null {
                    row: first_row + i + 1,
                    column: name,
                });
            }
            match array.data_type() {
                DataType::Float64 => cols[c].extend(array.as_primitive::<Float64Type>().values()),
                _ => cols[c].extend(
                    array
                        .as_primitive::<Float32Type>()
                        .values()
                        .iter()
                        .map(|&v| f64::from(v)),
                ),
            }
        }
    }
    Ok((cols, Place::Rows))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A FIFO as the road file blocked `check` and `run` forever, `/dev/zero` ran out of memory.
    #[test]
    fn a_road_file_that_is_not_a_regular_file_is_refused_at_once() {
        for path in ["/dev/zero", "/dev/null", "/tmp"] {
            let e = MeasuredData::read(Path::new(path)).unwrap_err().to_string();
            assert!(e.contains("not a regular file"), "{path}: {e}");
        }
    }

    #[test]
    fn a_byte_order_mark_before_the_csv_header_is_skipped() {
        let plain = "x_m,z_left_m,z_right_m\n0,0,0\n1,0.01,0.02\n";
        let (cols, _) = read_csv(format!("\u{feff}{plain}").as_bytes()).unwrap();
        assert_eq!(cols, read_csv(plain.as_bytes()).unwrap().0);
        assert_eq!(cols[2], [0.0, 0.02]);
    }
}

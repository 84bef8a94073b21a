//! The data a sweep figure selects from: the summary dataset and the critical-speed table of an
//! output directory, read from their Parquet parts.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use arrow_array::cast::AsArray;
use arrow_array::types::{Float64Type, UInt32Type, UInt64Type};
use arrow_array::{Array, RecordBatch};
use serde_json::Value;

use super::*;
use crate::dataset::manifest::check_dataset;
use crate::dataset::output::{OutputError, list_summary, read_part_batches};

/// Most distinct values of the second axis drawn as separate curves.
pub(crate) const MAX_CURVES: usize = 12;

/// One row of the summary, as the plots and the report need it.
#[derive(Debug, Clone, PartialEq)]
pub struct SummaryRow {
    /// Run id.
    pub run_id: u64,
    /// Axis values, aligned with [`Summary::axes`].
    pub axes: Vec<Option<f64>>,
    /// `ok` or `failed: ...`.
    pub status: String,
    /// `T_LC` per wheel [s] (null for failed runs).
    pub t_lc_s: [Option<f64>; 4],
    /// Lift-offs per wheel.
    pub lift_offs: [Option<u32>; 4],
    /// Longest flight per wheel [s].
    pub longest_flight_s: [Option<f64>; 4],
    /// Peak road reaction per wheel [N].
    pub r_max_n: [Option<f64>; 4],
    /// Every numeric column, aligned with [`Summary::columns`] (integers as floats).
    pub values: Vec<Option<f64>>,
}

impl SummaryRow {
    /// The largest `T_LC` over the wheels [s].
    pub fn t_lc_max_s(&self) -> Option<f64> {
        self.t_lc_s.iter().flatten().copied().reduce(f64::max)
    }
}

/// A swept axis of a summary.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SummaryAxis {
    /// Path, e.g. `speed_kmh`.
    pub path: String,
    /// Unit, e.g. `km/h`.
    pub unit: String,
    /// The values of a text axis (an Arrow Utf8 column, e.g. `road.class`), in the order of
    /// the runs; a row then holds the index of its value here (0, 1, ...). Empty for a
    /// numeric axis.
    pub categories: Vec<String>,
}

impl SummaryAxis {
    /// A numeric axis.
    pub fn numeric(path: &str, unit: &str) -> Self {
        Self {
            path: path.to_owned(),
            unit: unit.to_owned(),
            categories: Vec::new(),
        }
    }

    /// Whether the axis holds text (categories).
    pub fn is_text(&self) -> bool {
        !self.categories.is_empty()
    }

    /// A value as written: the category of a text axis, else the number (`C`, `150000`).
    pub fn text(&self, v: f64) -> String {
        if self.is_text() {
            self.categories
                .get(v as usize)
                .cloned()
                .unwrap_or_else(|| short(v))
        } else {
            short(v)
        }
    }

    /// A value with its unit: `C`, `150000 N/m`.
    pub fn text_with_unit(&self, v: f64) -> String {
        if self.is_text() {
            self.text(v)
        } else {
            with_unit(v, &self.unit)
        }
    }

    /// The value `s` a user wrote for this axis (`C` for a text axis, a number otherwise).
    pub fn parse(&self, s: &str) -> Option<f64> {
        if self.is_text() {
            self.categories
                .iter()
                .position(|c| c == s)
                .map(|i| i as f64)
        } else {
            s.parse().ok()
        }
    }

    /// The values of the column `c` for this axis: numbers as floats, text as the index of
    /// its category (new categories appended). `None` when the column is neither.
    pub(crate) fn values_of(&mut self, c: &dyn Array) -> Option<Vec<Option<f64>>> {
        if let Some(a) = c.as_string_opt::<i32>() {
            return Some(
                (0..a.len())
                    .map(|i| a.is_valid(i).then(|| self.category(a.value(i))))
                    .collect(),
            );
        }
        if let Some(a) = c.as_string_opt::<i64>() {
            return Some(
                (0..a.len())
                    .map(|i| a.is_valid(i).then(|| self.category(a.value(i))))
                    .collect(),
            );
        }
        c.data_type().is_numeric().then(|| numbers_of(c))
    }

    /// The index of the category `s`, added when new.
    pub(crate) fn category(&mut self, s: &str) -> f64 {
        match self.categories.iter().position(|c| c == s) {
            Some(i) => i as f64,
            None => {
                self.categories.push(s.to_owned());
                (self.categories.len() - 1) as f64
            }
        }
    }
}

/// Where the rows of a [`Summary`] come from.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Source {
    /// The summary table: one row per run.
    #[default]
    Summary,
    /// The critical-speed table of one `critical_speed` block: one row per combination of its
    /// axes, the critical speed of each wheel a column.
    Critical {
        /// Index of the block in `sweep`.
        block: u32,
        /// The searched speed range [km/h].
        range_kmh: (f64, f64),
    },
    /// The audit: the audited runs, each column the tight setting's value minus the run's.
    Audit,
    /// The sensitivity tables of `ridesweep analyze`: one row per output and parameter.
    Sensitivity,
}

/// The summary dataset of an output directory, read from its parts.
#[derive(Debug, Clone)]
pub struct Summary {
    /// The output directory.
    pub dir: PathBuf,
    /// Swept axes in column order.
    pub axes: Vec<SummaryAxis>,
    /// Rows by run id.
    pub rows: Vec<SummaryRow>,
    /// The study document from the parts' metadata.
    pub document: Option<Value>,
    /// The critical-speed table (`critical/`), if the study has `critical_speed` blocks.
    pub critical: Option<Critical>,
    /// Every numeric column after `status` (the metrics), in table order; each row's
    /// [`SummaryRow::values`] is aligned with it.
    pub columns: Vec<Column>,
    /// Which table the rows are.
    pub source: Source,
}

/// A numeric column of the summary, as its Arrow field describes it.
#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    /// Name, e.g. `t_lc_1_s`.
    pub name: String,
    /// Unit from the field metadata, e.g. `s` (empty: none).
    pub unit: String,
    /// Description from the field metadata.
    pub description: String,
}

/// One row of the critical-speed table: one wheel of one combination of a block's axes.
#[derive(Debug, Clone, PartialEq)]
pub struct CriticalRow {
    /// Index of the `critical_speed` block in `sweep`.
    pub block: u32,
    /// Axis values, aligned with [`Critical::axes`] (null where the block does not set one).
    pub axes: Vec<Option<f64>>,
    /// Wheel, 0-based.
    pub wheel: usize,
    /// Lowest speed with a loss of contact [km/h]; `None` when none in the range.
    pub speed_kmh: Option<f64>,
    /// `ok`, or why the search failed.
    pub status: String,
}

/// The critical-speed table of an output directory, read from `critical/part-*.parquet`.
#[derive(Debug, Clone, Default)]
pub struct Critical {
    /// Axes of the blocks, the union over the parts in first-appearance order.
    pub axes: Vec<SummaryAxis>,
    /// Rows.
    pub rows: Vec<CriticalRow>,
    /// The study document from the parts' metadata.
    pub document: Option<Value>,
}

impl Critical {
    /// Reads `dir/critical/`; `None` when it holds no parts.
    pub fn read(dir: &Path) -> Result<Option<Critical>, PlotError> {
        let cdir = dir.join("critical");
        let entries = match std::fs::read_dir(&cdir) {
            Ok(e) => e,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(source) => return Err(OutputError::Io { path: cdir, source }.into()),
        };
        let mut parts: Vec<(u64, PathBuf)> = Vec::new();
        for entry in entries {
            let entry = entry.map_err(OutputError::io(&cdir))?;
            let name = entry.file_name().to_string_lossy().into_owned();
            if let Some(i) = crate::dataset::output::parse_part_name(&name) {
                parts.push((i, entry.path()));
            }
        }
        parts.sort();
        if parts.is_empty() {
            return Ok(None);
        }
        let mut out = Critical::default();
        let missing = |column: &str| PlotError::MissingColumn {
            dir: cdir.clone(),
            column: column.to_owned(),
        };
        for (_, path) in &parts {
            // Bytes that cannot be decoded are a damaged part: the message says how
            // `--resume` moves it aside and searches its combinations again.
            let perr = |source: parquet::errors::ParquetError| OutputError::Damaged {
                path: path.clone(),
                reason: source.to_string(),
            };
            let file = crate::dataset::output::open_regular(path).map_err(OutputError::io(path))?;
            let builder =
                parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file)
                    .map_err(perr)?;
            if out.document.is_none() {
                out.document = builder
                    .metadata()
                    .file_metadata()
                    .key_value_metadata()
                    .and_then(|kv| {
                        kv.iter()
                            .find(|e| e.key == crate::dataset::output::KEY_STUDY)
                    })
                    .and_then(|e| e.value.as_deref())
                    .and_then(|v| serde_json::from_str(v).ok());
            }
            for batch in builder.build().map_err(perr)? {
                let b = batch.map_err(|source| OutputError::Damaged {
                    path: path.clone(),
                    reason: source.to_string(),
                })?;
                let schema = b.schema();
                let names: Vec<&str> = schema.fields().iter().map(|f| f.name().as_str()).collect();
                let (Some(first), Some(wheel_at)) = (
                    names.iter().position(|n| *n == "combination_id"),
                    names.iter().position(|n| *n == "wheel"),
                ) else {
                    return Err(missing("combination_id` or `wheel"));
                };
                let mut cols: Vec<(usize, Vec<Option<f64>>)> = Vec::new();
                for f in &schema.fields()[first + 1..wheel_at] {
                    let k = match out.axes.iter().position(|a| &a.path == f.name()) {
                        Some(k) => k,
                        None => {
                            // The unit from the metadata, else from the key's suffix.
                            let unit = f
                                .metadata()
                                .get("unit")
                                .filter(|u| !u.is_empty())
                                .cloned()
                                .unwrap_or_else(|| {
                                    let key = f.name().rsplit('.').next().unwrap_or(f.name());
                                    split_unit(key).1.to_owned()
                                });
                            out.axes.push(SummaryAxis::numeric(f.name(), &unit));
                            out.axes.len() - 1
                        }
                    };
                    let c = b
                        .column_by_name(f.name())
                        .ok_or_else(|| missing(f.name()))?;
                    let v = out.axes[k]
                        .values_of(c.as_ref())
                        .ok_or_else(|| missing(f.name()))?;
                    cols.push((k, v));
                }
                let u32_col = |name: &str| {
                    b.column_by_name(name)
                        .and_then(|c| c.as_primitive_opt::<UInt32Type>())
                        .ok_or_else(|| missing(name))
                };
                let block = u32_col("block")?;
                let wheel = u32_col("wheel")?;
                let speed = b
                    .column_by_name("critical_speed_kmh")
                    .and_then(|c| c.as_primitive_opt::<Float64Type>())
                    .ok_or_else(|| missing("critical_speed_kmh"))?;
                let status = b
                    .column_by_name("status")
                    .and_then(|c| c.as_string_opt::<i32>())
                    .ok_or_else(|| missing("status"))?;
                for i in 0..b.num_rows() {
                    let mut axes = vec![None; out.axes.len()];
                    for (k, v) in &cols {
                        axes[*k] = v[i];
                    }
                    out.rows.push(CriticalRow {
                        block: block.value(i),
                        axes,
                        wheel: (wheel.value(i) as usize).clamp(1, 4) - 1,
                        speed_kmh: speed.is_valid(i).then(|| speed.value(i)),
                        status: status.value(i).to_owned(),
                    });
                }
            }
        }
        let n = out.axes.len();
        for r in &mut out.rows {
            r.axes.resize(n, None);
        }
        Ok(Some(out))
    }
}

impl Summary {
    /// Reads every committed part of `dir/summary/`, and `dir/critical/` when there is one.
    /// A study of critical-speed searches only has no summary parts; its summary is empty.
    pub fn read(dir: &Path) -> Result<Summary, PlotError> {
        let listing = list_summary(dir)?;
        let critical = Critical::read(dir)?;
        let document = match (listing.parts.is_empty(), &critical) {
            (false, _) => crate::dataset::output::stored_document(dir)?,
            (true, Some(c)) => c.document.clone(),
            // A FIFO or device under a part's name is no part, and no reason to run again.
            (true, None) if !listing.strays.is_empty() => {
                let stray = &listing.strays[0];
                return Err(crate::dataset::output::SummaryListing::stray_error(stray).into());
            }
            (true, None) => {
                return Err(PlotError::NoSummary {
                    dir: dir.to_owned(),
                });
            }
        };
        // Part by part, so that only one part's Arrow batches are held beside the rows (all
        // of them at once were a fifth of the memory of a million-run summary).
        check_dataset(dir)?;
        let mut out = Summary::empty(dir, document, critical);
        for (_, path) in list_summary(dir)?.parts {
            out.add_batches(&read_part_batches(&path)?)?;
        }
        out.finish();
        Ok(out)
    }

    /// The summary of `batches` (tables with the summary's schema: `run_id`, the axes,
    /// `status`, the metrics).
    pub(crate) fn of_batches(
        dir: &Path,
        document: Option<Value>,
        critical: Option<Critical>,
        batches: &[RecordBatch],
    ) -> Result<Summary, PlotError> {
        let mut out = Summary::empty(dir, document, critical);
        out.add_batches(batches)?;
        out.finish();
        Ok(out)
    }

    /// A summary without rows; its axes and columns come with the first batch.
    fn empty(dir: &Path, document: Option<Value>, critical: Option<Critical>) -> Summary {
        Summary {
            dir: dir.to_owned(),
            axes: Vec::new(),
            rows: Vec::new(),
            document,
            critical,
            columns: Vec::new(),
            source: Source::Summary,
        }
    }

    /// Adds the rows of `batches`; the first batch added names the axes and columns.
    fn add_batches(&mut self, batches: &[RecordBatch]) -> Result<(), PlotError> {
        let (dir, out) = (self.dir.clone(), self);
        // Every summary has metric columns: none yet means no batch was added.
        if let Some(b) = batches.first().filter(|_| out.columns.is_empty()) {
            let schema = b.schema();
            let names: Vec<&str> = schema.fields().iter().map(|f| f.name().as_str()).collect();
            let status_at = names.iter().position(|n| *n == "status").ok_or_else(|| {
                PlotError::MissingColumn {
                    dir: dir.to_owned(),
                    column: "status".into(),
                }
            })?;
            out.axes = schema.fields()[1..status_at]
                .iter()
                .map(|f| {
                    SummaryAxis::numeric(
                        f.name(),
                        f.metadata().get("unit").map_or("", String::as_str),
                    )
                })
                .collect();
            out.columns = schema.fields()[status_at + 1..]
                .iter()
                .filter(|f| f.data_type().is_numeric())
                .map(|f| Column {
                    name: f.name().clone(),
                    unit: f.metadata().get("unit").cloned().unwrap_or_default(),
                    description: f.metadata().get("description").cloned().unwrap_or_default(),
                })
                .collect();
        }
        for b in batches {
            out.read_batch(b)?;
        }
        Ok(())
    }

    /// Rows by run id, text categories in run order.
    fn finish(&mut self) {
        self.rows.sort_by_key(|r| r.run_id);
        self.order_categories();
    }

    /// Renumbers the categories of every text axis in the order of first appearance along
    /// the rows (run order), so that curves, legends and ticks follow the study file.
    pub(crate) fn order_categories(&mut self) {
        for k in 0..self.axes.len() {
            if !self.axes[k].is_text() {
                continue;
            }
            let mut order: Vec<usize> = Vec::new();
            for r in &self.rows {
                if let Some(v) = r.axes[k]
                    && !order.contains(&(v as usize))
                {
                    order.push(v as usize);
                }
            }
            for i in 0..self.axes[k].categories.len() {
                if !order.contains(&i) {
                    order.push(i);
                }
            }
            let old = std::mem::take(&mut self.axes[k].categories);
            self.axes[k].categories = order.iter().map(|&i| old[i].clone()).collect();
            for r in &mut self.rows {
                if let Some(v) = r.axes[k] {
                    r.axes[k] = order
                        .iter()
                        .position(|&i| i == v as usize)
                        .map(|i| i as f64);
                }
            }
        }
    }

    fn read_batch(&mut self, b: &RecordBatch) -> Result<(), PlotError> {
        let dir = self.dir.clone();
        let missing = |c: &str| PlotError::MissingColumn {
            dir: dir.clone(),
            column: c.to_owned(),
        };
        let col = |name: &str| b.column_by_name(name).ok_or_else(|| missing(name));
        let f64s = |name: &str| -> Result<Vec<Option<f64>>, PlotError> {
            let c = col(name)?;
            let a = c
                .as_primitive_opt::<Float64Type>()
                .ok_or_else(|| missing(name))?;
            Ok((0..a.len())
                .map(|i| a.is_valid(i).then(|| a.value(i)))
                .collect())
        };
        let u32s = |name: &str| -> Result<Vec<Option<u32>>, PlotError> {
            let c = col(name)?;
            let a = c
                .as_primitive_opt::<UInt32Type>()
                .ok_or_else(|| missing(name))?;
            Ok((0..a.len())
                .map(|i| a.is_valid(i).then(|| a.value(i)))
                .collect())
        };
        let ids = col("run_id")?;
        let ids = ids
            .as_primitive_opt::<UInt64Type>()
            .ok_or_else(|| missing("run_id"))?;
        let status = col("status")?;
        let status = status
            .as_string_opt::<i32>()
            .ok_or_else(|| missing("status"))?;
        let mut axes: Vec<Vec<Option<f64>>> = Vec::new();
        for k in 0..self.axes.len() {
            let path = self.axes[k].path.clone();
            let c = col(&path)?;
            axes.push(
                self.axes[k]
                    .values_of(c.as_ref())
                    .ok_or_else(|| missing(&path))?,
            );
        }
        let per_wheel_f = |pattern: &str| -> Result<[Vec<Option<f64>>; 4], PlotError> {
            let v: Vec<Vec<Option<f64>>> = (1..=4)
                .map(|j| f64s(&pattern.replace("{j}", &j.to_string())))
                .collect::<Result<_, _>>()?;
            Ok(v.try_into().expect("four wheels"))
        };
        let t_lc = per_wheel_f("t_lc_{j}_s")?;
        let longest = per_wheel_f("longest_flight_{j}_s")?;
        let r_max = per_wheel_f("r_max_{j}_n")?;
        let lifts: Vec<Vec<Option<u32>>> = (1..=4)
            .map(|j| u32s(&format!("lift_offs_{j}")))
            .collect::<Result<_, _>>()?;
        let values: Vec<Vec<Option<f64>>> =
            self.columns.iter().map(|c| numbers(b, &c.name)).collect();
        for i in 0..b.num_rows() {
            self.rows.push(SummaryRow {
                run_id: ids.value(i),
                axes: axes.iter().map(|a| a[i]).collect(),
                status: status.value(i).to_owned(),
                t_lc_s: std::array::from_fn(|j| t_lc[j][i]),
                lift_offs: std::array::from_fn(|j| lifts[j][i]),
                longest_flight_s: std::array::from_fn(|j| longest[j][i]),
                r_max_n: std::array::from_fn(|j| r_max[j][i]),
                values: values.iter().map(|v| v.get(i).copied().flatten()).collect(),
            });
        }
        Ok(())
    }

    /// Study name from the document.
    pub fn study_name(&self) -> String {
        self.document
            .as_ref()
            .and_then(|d| d.get("name"))
            .and_then(Value::as_str)
            .unwrap_or("study")
            .to_owned()
    }

    /// The second title line of sweep plots: the road and the speed, swept values marked.
    pub fn road_and_speed(&self) -> String {
        let Some(doc) = &self.document else {
            return String::new();
        };
        // The table's own axes and whatever the design varied (a sensitivity table is keyed
        // by parameter and output, yet its runs took many speeds): none is "at" one value.
        let in_design = swept_paths(Some(doc));
        let swept: BTreeMap<String, String> = self
            .axes
            .iter()
            .map(|a| a.path.clone())
            .chain(in_design.iter().cloned())
            .map(|p| (p, "swept".to_owned()))
            .collect();
        let road = road_description(doc, &swept);
        if let Source::Critical { range_kmh, .. } = &self.source {
            return format!(
                "{road}; critical speed: the lowest with a loss of contact, searched from {} to {} km/h; no point: none in the range",
                short(range_kmh.0),
                short(range_kmh.1)
            );
        }
        let speed_swept = self
            .axes
            .iter()
            .any(|a| a.path == "speed_kmh" || a.path == "speed_m_s");
        let speed_varies = in_design
            .iter()
            .any(|p| p == "speed_kmh" || p == "speed_m_s");
        let searched = critical_speed_range(Some(doc));
        let speed = if let (true, Some((lo, hi))) = (self.rows.is_empty(), searched) {
            // No sweep runs: speed is what the searches look for, never a fixed value.
            return format!(
                "{road}; speed searched from {} to {} km/h (critical-speed searches only)",
                short(lo),
                short(hi)
            );
        } else if speed_swept {
            let (lo, hi) = self.axis_extent("speed_kmh", "speed_m_s");
            format!("speed swept {lo} to {hi}")
        } else if speed_varies {
            "speed varies over the design".to_owned()
        } else if let Some(k) = doc.get("speed_kmh").and_then(Value::as_f64) {
            format!("at {} km/h", short(k))
        } else if let Some(v) = doc.get("speed_m_s").and_then(Value::as_f64) {
            format!("at {} m/s ({} km/h)", short(v), short(v * 3.6))
        } else {
            String::new()
        };
        match searched {
            Some((lo, hi)) if !speed.is_empty() => format!(
                "{road}; {speed}; critical-speed searches from {} to {} km/h",
                short(lo),
                short(hi)
            ),
            _ => format!("{road}; {speed}"),
        }
    }

    fn axis_extent(&self, kmh: &str, m_s: &str) -> (String, String) {
        for (path, unit) in [(kmh, "km/h"), (m_s, "m/s")] {
            if let Some(k) = self.axes.iter().position(|a| a.path == path) {
                let vals = self.rows.iter().filter_map(|r| r.axes[k]);
                let (lo, hi) = vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                    (a.min(v), b.max(v))
                });
                return (short(lo), format!("{} {unit}", short(hi)));
            }
        }
        (String::new(), String::new())
    }
}

/// The values of a numeric column of `b` as floats (nulls and a missing column as `None`).
fn numbers(b: &RecordBatch, name: &str) -> Vec<Option<f64>> {
    match b.column_by_name(name) {
        Some(c) => numbers_of(c.as_ref()),
        None => vec![None; b.num_rows()],
    }
}

/// The values of a numeric array as floats (nulls, and every value of another type, `None`).
pub(crate) fn numbers_of(c: &dyn Array) -> Vec<Option<f64>> {
    let n = c.len();
    macro_rules! of {
        ($t:ty) => {
            if let Some(a) = c.as_primitive_opt::<$t>() {
                return (0..n)
                    .map(|i| a.is_valid(i).then(|| a.value(i) as f64))
                    .collect();
            }
        };
    }
    of!(Float64Type);
    of!(UInt32Type);
    of!(UInt64Type);
    of!(arrow_array::types::Int64Type);
    of!(arrow_array::types::Int32Type);
    of!(arrow_array::types::Float32Type);
    of!(arrow_array::types::UInt8Type);
    vec![None; n]
}

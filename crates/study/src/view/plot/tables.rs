//! The other tables of an output directory as a [`Summary`] that every sweep figure can
//! select from (`ridesweep plot --table critical|audit|sensitivity`, or `--metric
//! TABLE.COLUMN`):
//!
//! - **critical**: one [`Summary`] per `critical_speed` block, one row per combination of the
//!   block's axes, the columns `critical_speed_J_kmh` per wheel (null: no loss of contact in
//!   the searched range, drawn as a gap);
//! - **audit**: the audited runs, each metric column the value at the tight solver setting
//!   minus the run's own value (the solver error the audit estimates), drawn as points;
//! - **sensitivity**: the rows of `sobol.parquet`, `morris.parquet` and `centered.parquet`
//!   keyed by two text axes, `parameter` and `output`, with their numeric columns (`s1`, `st`,
//!   `mu_star`, `sigma`, `elasticity`, ...).

use std::borrow::Cow;
use std::path::{Path, PathBuf};

use arrow_array::cast::AsArray;
use arrow_array::{Array, RecordBatch};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use serde_json::Value;

use super::*;
use crate::dataset::SENSITIVITY_DIR;
use crate::dataset::output::{OutputError, parse_part_name};

/// The audit's folder in an output directory (as `ridesweep run --audit N` writes it).
const AUDIT_DIR: &str = "audit";

/// The tables `ridesweep plot` draws from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Table {
    /// `summary/`: one row per run (the default).
    Summary,
    /// `critical/`: the critical speeds of `critical_speed` blocks.
    Critical,
    /// `audit/`: the audited runs at a tight solver setting.
    Audit,
    /// `sensitivity/`: the tables of `ridesweep analyze`.
    Sensitivity,
}

impl Table {
    /// Every table, by name.
    pub const ALL: [(&'static str, Table); 4] = [
        ("summary", Table::Summary),
        ("critical", Table::Critical),
        ("audit", Table::Audit),
        ("sensitivity", Table::Sensitivity),
    ];

    /// The table named `s`.
    pub fn parse(s: &str) -> Option<Table> {
        Table::ALL.iter().find(|(n, _)| *n == s).map(|(_, t)| *t)
    }

    /// Its name.
    pub fn name(self) -> &'static str {
        Table::ALL
            .iter()
            .find(|(_, t)| *t == self)
            .map_or("summary", |(n, _)| n)
    }

    /// The metric drawn when none is given.
    pub fn default_metric(self) -> &'static str {
        match self {
            Table::Summary | Table::Audit => "t_lc",
            Table::Critical => "critical_speed",
            Table::Sensitivity => "",
        }
    }
}

/// `critical.critical_speed` -> (Critical, `critical_speed`); a name without a table prefix
/// keeps `default`. `critical_speed` alone names the critical table too.
pub fn split_table(metric: &str, default: Table) -> (Table, &str) {
    if let Some((t, rest)) = metric.split_once('.')
        && let Some(table) = Table::parse(t)
    {
        return (table, rest);
    }
    if metric.starts_with("critical_speed") {
        return (Table::Critical, metric);
    }
    (default, metric)
}

/// The critical-speed table of `summary` as one summary per block, in block order.
pub fn critical_summaries(summary: &Summary) -> Vec<Summary> {
    let Some(c) = &summary.critical else {
        return Vec::new();
    };
    let mut blocks: Vec<u32> = c.rows.iter().map(|r| r.block).collect();
    blocks.sort_unstable();
    blocks.dedup();
    blocks
        .into_iter()
        .map(|block| critical_summary(summary, c, block))
        .collect()
}

fn critical_summary(summary: &Summary, c: &Critical, block: u32) -> Summary {
    let rows: Vec<&CriticalRow> = c.rows.iter().filter(|r| r.block == block).collect();
    let used: Vec<usize> = (0..c.axes.len())
        .filter(|&k| rows.iter().any(|r| r.axes[k].is_some()))
        .collect();
    let mut out_rows: Vec<SummaryRow> = Vec::new();
    let mut keys: Vec<Vec<Option<f64>>> = Vec::new();
    for r in &rows {
        let key: Vec<Option<f64>> = used.iter().map(|&k| r.axes[k]).collect();
        let i = match keys.iter().position(|k| *k == key) {
            Some(i) => i,
            None => {
                keys.push(key.clone());
                out_rows.push(SummaryRow {
                    run_id: out_rows.len() as u64,
                    axes: key,
                    status: "ok".to_owned(),
                    t_lc_s: [None; 4],
                    lift_offs: [None; 4],
                    longest_flight_s: [None; 4],
                    r_max_n: [None; 4],
                    values: vec![None; 4],
                });
                out_rows.len() - 1
            }
        };
        let row = &mut out_rows[i];
        if r.status == "ok" {
            row.values[r.wheel] = r.speed_kmh;
        } else if row.status == "ok" {
            row.status = format!("failed: wheel {}: {}", r.wheel + 1, r.status);
        }
    }
    let range_kmh = summary
        .document
        .as_ref()
        .and_then(|d| d.get("sweep"))
        .and_then(|s| s.get(block as usize))
        .and_then(|b| b.get("critical_speed"))
        .and_then(|c| c.get("speed_kmh"))
        .and_then(Value::as_array)
        .and_then(|a| Some((a.first()?.as_f64()?, a.get(1)?.as_f64()?)))
        .unwrap_or_else(|| padded_range(rows.iter().filter_map(|r| r.speed_kmh), true));
    let mut axes: Vec<SummaryAxis> = used.iter().map(|&k| c.axes[k].clone()).collect();
    if axes.is_empty() {
        // One combination: drawn at its index.
        axes.push(SummaryAxis::numeric("combination_id", ""));
        for r in &mut out_rows {
            r.axes = vec![Some(r.run_id as f64)];
        }
    }
    Summary {
        dir: summary.dir.clone(),
        axes,
        rows: out_rows,
        document: summary.document.clone(),
        critical: None,
        columns: (1..=4)
            .map(|j| Column {
                name: format!("critical_speed_{j}_kmh"),
                unit: "km/h".to_owned(),
                description: format!("critical speed, wheel {j}"),
            })
            .collect(),
        source: Source::Critical { block, range_kmh },
    }
}

/// Every Parquet file `dir/NAME/part-*.parquet`, in part order.
fn parts_of(dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(source) => {
            return Err(OutputError::Io {
                path: dir.to_owned(),
                source,
            }
            .into());
        }
    };
    let mut parts: Vec<(u64, PathBuf)> = Vec::new();
    for entry in entries {
        let entry = entry.map_err(OutputError::io(dir))?;
        if let Some(i) = parse_part_name(&entry.file_name().to_string_lossy()) {
            parts.push((i, entry.path()));
        }
    }
    parts.sort();
    Ok(parts.into_iter().map(|(_, p)| p).collect())
}

/// Every batch of the Parquet file `path`.
fn batches_of(path: &Path) -> Result<Vec<RecordBatch>, PlotError> {
    let perr = |source| OutputError::Parquet {
        path: path.to_owned(),
        source,
    };
    let file = crate::dataset::output::open_regular(path).map_err(OutputError::io(path))?;
    let reader = ParquetRecordBatchReaderBuilder::try_new(file)
        .map_err(perr)?
        .build()
        .map_err(perr)?;
    let mut out = Vec::new();
    for b in reader {
        out.push(b.map_err(|source| OutputError::Arrow {
            path: path.to_owned(),
            source,
        })?);
    }
    Ok(out)
}

/// The audit of `summary` (`dir/audit/`): the audited runs with status `ok` in both tables,
/// each metric the tight setting's value minus the run's; `None` without an audit.
pub fn audit_summary(summary: &Summary) -> Result<Option<Summary>, PlotError> {
    let dir = summary.dir.join(AUDIT_DIR);
    let mut batches = Vec::new();
    for p in parts_of(&dir)? {
        batches.extend(batches_of(&p)?);
    }
    if batches.is_empty() {
        return Ok(None);
    }
    let mut audit = Summary::of_batches(&dir, summary.document.clone(), None, &batches)?;
    audit.dir = summary.dir.clone();
    audit.source = Source::Audit;
    // The audit's columns by the summary's index, so that a value is compared with its own.
    let index: Vec<Option<usize>> = audit
        .columns
        .iter()
        .map(|c| summary.columns.iter().position(|s| s.name == c.name))
        .collect();
    audit.rows.retain_mut(|r| {
        let Ok(i) = summary.rows.binary_search_by_key(&r.run_id, |s| s.run_id) else {
            return false;
        };
        let base = &summary.rows[i];
        if r.status != "ok" || base.status != "ok" {
            return false;
        }
        for (v, k) in r.values.iter_mut().zip(&index) {
            *v = match (*v, k.and_then(|k| base.values.get(k).copied().flatten())) {
                (Some(a), Some(b)) => Some(a - b),
                _ => None,
            };
        }
        r.axes = base.axes.clone();
        true
    });
    // The rows now carry the summary's axis values (and its categories).
    audit.axes = summary.axes.clone();
    for c in &mut audit.columns {
        let words = metric_words(&c.description, &c.name);
        let wheel = c
            .description
            .find(", wheel ")
            .map_or(String::new(), |i| c.description[i..].to_owned());
        c.description = format!("audit error of the {words} (tight setting minus run){wheel}");
    }
    Ok(Some(audit))
}

/// Words for the columns of the sensitivity tables.
fn sensitivity_words(column: &str) -> &'static str {
    match column {
        "s1" => "first-order Sobol' index S1",
        "s1_conf" => "confidence half-width of S1",
        "st" => "total-order Sobol' index ST",
        "st_conf" => "confidence half-width of ST",
        "mu" => "Morris mean elementary effect mu",
        "mu_star" => "Morris mean absolute elementary effect mu*",
        "sigma" => "Morris spread of the elementary effects sigma",
        "mu_star_conf" => "confidence half-width of mu*",
        "center" => "centre value of the parameter",
        "step" => "step of the parameter",
        "y_center" => "output at the centre",
        "slope" => "central slope",
        "slope_minus" => "slope below the centre",
        "slope_plus" => "slope above the centre",
        "elasticity" => "local elasticity",
        _ => "",
    }
}

/// The sensitivity tables of `summary.dir` as one summary: rows keyed by the text axes
/// `parameter` (without `vehicle.`) and `output`, the numeric columns of `sobol`, `morris` and `centered` (in that
/// order); `None` when `ridesweep analyze` wrote none of them.
pub fn sensitivity_summary(summary: &Summary) -> Result<Option<Summary>, PlotError> {
    let dir = summary.dir.join(SENSITIVITY_DIR);
    let mut out = Summary {
        dir: summary.dir.clone(),
        axes: vec![
            SummaryAxis::numeric("parameter", ""),
            SummaryAxis::numeric("output", ""),
        ],
        rows: Vec::new(),
        document: summary.document.clone(),
        critical: None,
        columns: Vec::new(),
        source: Source::Sensitivity,
    };
    let mut found = false;
    for name in ["sobol", "morris", "centered"] {
        let path = dir.join(format!("{name}.parquet"));
        if !path.is_file() {
            continue;
        }
        found = true;
        for b in batches_of(&path)? {
            let missing = |c: &str| PlotError::MissingColumn {
                dir: path.clone(),
                column: c.to_owned(),
            };
            let text = |c: &str| -> Result<Vec<String>, PlotError> {
                let a = b
                    .column_by_name(c)
                    .and_then(|a| a.as_string_opt::<i32>())
                    .ok_or_else(|| missing(c))?;
                Ok((0..a.len()).map(|i| a.value(i).to_owned()).collect())
            };
            let (parameters, outputs) = (text("parameter")?, text("output")?);
            let schema = b.schema();
            let cols: Vec<(usize, Vec<Option<f64>>)> = schema
                .fields()
                .iter()
                .filter(|f| f.data_type().is_numeric())
                .map(|f| {
                    let k = match out.columns.iter().position(|c| &c.name == f.name()) {
                        Some(k) => k,
                        None => {
                            out.columns.push(Column {
                                name: f.name().clone(),
                                unit: String::new(),
                                description: sensitivity_words(f.name()).to_owned(),
                            });
                            for r in &mut out.rows {
                                r.values.push(None);
                            }
                            out.columns.len() - 1
                        }
                    };
                    let v = b
                        .column_by_name(f.name())
                        .map_or_else(Vec::new, |c| numbers_of(c.as_ref()));
                    (k, v)
                })
                .collect();
            for (i, (p, o)) in parameters.iter().zip(&outputs).enumerate() {
                // Parameters without `vehicle.`, as the sensitivity figures name them.
                let p = p.strip_prefix("vehicle.").unwrap_or(p);
                let key = [out.axes[0].category(p), out.axes[1].category(o)];
                let at = match out
                    .rows
                    .iter()
                    .position(|r| r.axes == [Some(key[0]), Some(key[1])])
                {
                    Some(at) => at,
                    None => {
                        out.rows.push(SummaryRow {
                            run_id: out.rows.len() as u64,
                            axes: vec![Some(key[0]), Some(key[1])],
                            status: "ok".to_owned(),
                            t_lc_s: [None; 4],
                            lift_offs: [None; 4],
                            longest_flight_s: [None; 4],
                            r_max_n: [None; 4],
                            values: vec![None; out.columns.len()],
                        });
                        out.rows.len() - 1
                    }
                };
                for (k, v) in &cols {
                    out.rows[at].values[*k] = v.get(i).copied().flatten().filter(|v| v.is_finite());
                }
            }
        }
    }
    Ok(found.then_some(out))
}

/// The summaries `table` of `summary` names (one per block for the critical table), or why
/// there is none. The summary table is `summary` itself, borrowed (a million runs are some
/// gigabytes).
pub fn table_summaries(
    summary: &Summary,
    table: Table,
) -> Result<Vec<Cow<'_, Summary>>, PlotError> {
    let none = |what: &str| PlotError::Unknown {
        dir: summary.dir.clone(),
        what: "table",
        name: table.name().to_owned(),
        known: format!("{what} (tables: summary, critical, audit, sensitivity)"),
    };
    match table {
        Table::Summary => Ok(vec![Cow::Borrowed(summary)]),
        Table::Critical => {
            let v = critical_summaries(summary);
            if v.is_empty() {
                return Err(none(
                    "no critical/ here: the study has no critical_speed block",
                ));
            }
            Ok(v.into_iter().map(Cow::Owned).collect())
        }
        Table::Audit => audit_summary(summary)?
            .map(|a| vec![Cow::Owned(a)])
            .ok_or_else(|| none("no audit/ here: run the study with --audit N first")),
        Table::Sensitivity => sensitivity_summary(summary)?
            .map(|a| vec![Cow::Owned(a)])
            .ok_or_else(|| none("no sensitivity/ here: run `ridesweep analyze DIR` first")),
    }
}

//! Time series of single runs: simulation at a fixed sampling step, the Parquet file that holds
//! it, and the `outputs.time_series` selection that asks a sweep for them.
//!
//! A time-series file has one row per sample `t = k dt` (`k = 0, 1, ...` up to `t_max`):
//! `t_s`, every coordinate of [`COORDINATES`] with its unit as suffix (`z_b_m`, `phi_b_rad`),
//! its rate (`z_b_m_per_s`) and acceleration (`z_b_m_per_s2`), then per wheel `j = 1..4` the
//! tyre test quantity `rbar_j_n`, the road reaction `r_d_j_n = s_j rbar_j_n`, the suspension
//! force `f_t_j_n`, the suspension stroke `stroke_j_m` (compression positive) and the contact
//! state `s_j` (uint8, 1 = in contact). Every field carries `unit` and `description` in its
//! Arrow metadata; the key-value metadata holds the study, its hash, the run
//! (`ridesweep.run`: id, axis values, speed, sampling step) and the exact contact events
//! (`ridesweep.events`), so that a plot can shade flights from the located switch times rather
//! than from the samples.
//!
//! In a sweep the selected runs are written as a Hive-partitioned dataset
//! `DIR/timeseries/run_id=N/part-00000.parquet` (the run id is in the path, not in the file).
//! Runs are deterministic, so the runs are simply simulated again after the summary is written;
//! each file is written under a temporary name and renamed.

use std::fs::{self, File};
use std::io;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::cast::AsArray;
use arrow_array::types::{Float64Type, UInt8Type};
use arrow_array::{ArrayRef, Float64Array, RecordBatch, UInt8Array};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::ArrowWriter;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use rayon::prelude::*;
use ridesweep_core::model::{COORDINATES, WHEEL_NAMES, strokes};
use ridesweep_core::{ContactEvent, RunInput, RunResult, Settings, SolveError, Solver, TimeSeries};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use thiserror::Error;

use crate::dataset::output::{KEY_STUDY, KEY_STUDY_HASH, KEY_VERSION, OutputError, write_atomic};
use crate::definition::shard::Shard;
use crate::{RunSpec, Study, StudyError};

/// Sub-directory of a sweep's output directory that holds the time-series dataset.
pub const TIMESERIES_DIR: &str = "timeseries";
/// File name of the time series of `ridesweep simulate` and of each partition.
pub const TIMESERIES_FILE: &str = "timeseries.parquet";
/// File name inside each `run_id=N/` partition.
pub const PARTITION_FILE: &str = "part-00000.parquet";
/// Sampling step when none is given [s].
pub const DEFAULT_SAMPLE_DT_S: f64 = 0.001;
/// Key-value metadata key of the run description ([`RunStamp`] as JSON).
pub const KEY_RUN: &str = "ridesweep.run";
/// Key-value metadata key of the contact events ([`EventStamp`]s as a JSON array).
pub const KEY_EVENTS: &str = "ridesweep.events";
/// Fewest samples a time series may have.
const MIN_SAMPLES: f64 = 2.0;
/// Most samples a time series may have (about 0.5 GB of columns).
const MAX_SAMPLES: f64 = 1e7;

/// Why a time series could not be made, selected or written.
#[derive(Debug, Error)]
pub enum TimeSeriesError {
    /// `outputs` of the study (or `--time-series`) is not a valid selection.
    #[error("{}: {key}: {expected}", .file.display())]
    Outputs {
        /// The study file, or the option that gave the selection.
        file: PathBuf,
        /// Dotted key path, e.g. `outputs.time_series.runs[2]`.
        key: String,
        /// What is wrong and what was expected.
        expected: String,
    },
    /// The sampling step does not fit the run.
    #[error("sampling step {dt_s} s: {expected}")]
    SampleStep {
        /// The step [s].
        dt_s: f64,
        /// What was expected.
        expected: String,
    },
    /// The study cannot give the run.
    #[error(transparent)]
    Study(#[from] StudyError),
    /// The solver refused the run.
    #[error("run {run_id}: {source}")]
    Solve {
        /// The run.
        run_id: u64,
        /// The cause.
        source: SolveError,
    },
    /// Writing or reading a file failed.
    #[error(transparent)]
    Output(#[from] OutputError),
}

/// Which runs of a sweep get a time series.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RunSelection {
    /// These run ids.
    List(Vec<u64>),
    /// Run ids `0, k, 2k, ...`.
    Every(u64),
}

impl RunSelection {
    /// The selected run ids below `run_count`, ascending and without repeats.
    pub fn ids(&self, run_count: u64) -> Vec<u64> {
        match self {
            RunSelection::List(ids) => {
                let mut v: Vec<u64> = ids.iter().copied().filter(|&i| i < run_count).collect();
                v.sort_unstable();
                v.dedup();
                v
            }
            RunSelection::Every(k) => (0..run_count).step_by((*k).max(1) as usize).collect(),
        }
    }
}

/// `outputs.time_series` of a study: which runs, at what sampling step.
#[derive(Debug, Clone, PartialEq)]
pub struct TimeSeriesOutputs {
    /// The selected runs.
    pub runs: RunSelection,
    /// Sampling step [s].
    pub sample_dt_s: f64,
}

/// The `outputs.time_series` of a loaded study, if it asks for one.
///
/// Reads `study.document["outputs"]`; see [`parse_outputs`].
pub fn study_outputs(study: &Study) -> Result<Option<TimeSeriesOutputs>, TimeSeriesError> {
    match study.document.get("outputs") {
        None | Some(Value::Null) => Ok(None),
        Some(outputs) => parse_outputs(outputs, &study.path, "outputs", study.run_count()),
    }
}

/// Validates an `outputs` object, `{"time_series": {"runs": [0, 5] | {"every": k},
/// "sample_dt_s": 0.001}}`, naming `file` and the key path (from `key`) in errors.
pub fn parse_outputs(
    outputs: &Value,
    file: &Path,
    key: &str,
    run_count: u64,
) -> Result<Option<TimeSeriesOutputs>, TimeSeriesError> {
    let err = |key: String, expected: &str| TimeSeriesError::Outputs {
        file: file.to_owned(),
        key,
        expected: expected.to_owned(),
    };
    let obj = outputs.as_object().ok_or_else(|| {
        err(
            key.to_owned(),
            "expected an object like {\"time_series\": {...}}",
        )
    })?;
    for k in obj.keys() {
        if k != "time_series" {
            return Err(err(
                format!("{key}.{k}"),
                "unknown key: the only output is `time_series`",
            ));
        }
    }
    match obj.get("time_series") {
        None | Some(Value::Null) => Ok(None),
        Some(ts) => parse_time_series(ts, file, &format!("{key}.time_series"), run_count).map(Some),
    }
}

/// Validates a `time_series` object: `runs` (a list of run ids or `{"every": k}`) and an
/// optional `sample_dt_s` (default [`DEFAULT_SAMPLE_DT_S`]).
pub fn parse_time_series(
    ts: &Value,
    file: &Path,
    key: &str,
    run_count: u64,
) -> Result<TimeSeriesOutputs, TimeSeriesError> {
    let err = |key: String, expected: String| TimeSeriesError::Outputs {
        file: file.to_owned(),
        key,
        expected,
    };
    let obj = ts.as_object().ok_or_else(|| {
        err(
            key.to_owned(),
            "expected an object with `runs` and optionally `sample_dt_s`".into(),
        )
    })?;
    for k in obj.keys() {
        if k != "runs" && k != "sample_dt_s" {
            return Err(err(
                format!("{key}.{k}"),
                "unknown key: expected `runs` or `sample_dt_s`".into(),
            ));
        }
    }
    let runs_key = format!("{key}.runs");
    let as_id = |v: &Value, key: String| -> Result<u64, TimeSeriesError> {
        v.as_u64()
            .ok_or_else(|| err(key, "expected a run id: an integer 0 or greater".into()))
    };
    let runs = match obj.get("runs") {
        None => {
            return Err(err(
                runs_key,
                "missing: give a list of run ids, e.g. [0, 5], or {\"every\": 10}".into(),
            ));
        }
        Some(Value::Array(items)) => {
            let mut ids = Vec::with_capacity(items.len());
            for (i, v) in items.iter().enumerate() {
                let id = as_id(v, format!("{runs_key}[{i}]"))?;
                if id >= run_count {
                    return Err(err(
                        format!("{runs_key}[{i}]"),
                        format!(
                            "run {id} does not exist: the study has {run_count} runs (0 to {})",
                            run_count.saturating_sub(1)
                        ),
                    ));
                }
                ids.push(id);
            }
            RunSelection::List(ids)
        }
        Some(Value::Object(every)) => {
            for k in every.keys() {
                if k != "every" {
                    return Err(err(
                        format!("{runs_key}.{k}"),
                        "unknown key: expected `every`".into(),
                    ));
                }
            }
            let key = format!("{runs_key}.every");
            let k = every
                .get("every")
                .ok_or_else(|| err(key.clone(), "missing: give a step of at least 1".into()))?;
            let k = as_id(k, key.clone())?;
            if k == 0 {
                return Err(err(key, "expected a step of at least 1".into()));
            }
            RunSelection::Every(k)
        }
        Some(_) => {
            return Err(err(
                runs_key,
                "expected a list of run ids, e.g. [0, 5], or {\"every\": 10}".into(),
            ));
        }
    };
    let sample_dt_s = match obj.get("sample_dt_s") {
        None => DEFAULT_SAMPLE_DT_S,
        Some(v) => v
            .as_f64()
            .filter(|d| d.is_finite() && *d > 0.0)
            .ok_or_else(|| {
                err(
                    format!("{key}.sample_dt_s"),
                    "expected a sampling step in seconds greater than zero, e.g. 0.001".into(),
                )
            })?,
    };
    Ok(TimeSeriesOutputs { runs, sample_dt_s })
}

/// One run simulated with its time series.
#[derive(Debug, Clone)]
pub struct SimulatedRun {
    /// The run.
    pub spec: RunSpec,
    /// Its metrics and contact events. They agree with its row in a sweep's summary to
    /// rounding, not bit for bit: with sampling on, the solver integrates the flat lead-in of
    /// the road that a sweep skips.
    pub result: RunResult,
    /// Its samples.
    pub series: TimeSeries,
    /// Static road reactions per wheel [N].
    pub static_loads_n: [f64; 4],
}

impl SimulatedRun {
    /// Flight intervals `(lift-off, touch-down)` of wheel `j` (0-based) from the located
    /// events [s]; a flight still open at `t_max` ends there.
    pub fn flights(&self, j: usize) -> Vec<(f64, f64)> {
        flights(&self.result.events, j, self.spec.t_max_s)
    }
}

/// Flight intervals of wheel `j` (0-based) from located contact events, up to `t_max_s`.
pub fn flights(events: &[ContactEvent], j: usize, t_max_s: f64) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    let mut open: Option<f64> = None;
    let mut first = true;
    for e in events.iter().filter(|e| e.wheel == j) {
        if e.lift_off {
            open = Some(e.t_s);
        } else {
            // A touch-down without a lift-off before it: the wheel started in the air.
            let start = open.take().or(if first { Some(0.0) } else { None });
            if let Some(a) = start {
                out.push((a, e.t_s));
            }
        }
        first = false;
    }
    if let Some(a) = open {
        out.push((a, t_max_s));
    }
    out
}

/// Checks that `dt_s` gives between 2 and 10^7 samples over `t_max_s`.
pub fn check_sample_dt(dt_s: f64, t_max_s: f64) -> Result<(), TimeSeriesError> {
    if !(dt_s.is_finite() && dt_s > 0.0) {
        return Err(TimeSeriesError::SampleStep {
            dt_s,
            expected: "give a step greater than zero, e.g. 0.001".into(),
        });
    }
    let n = t_max_s / dt_s + 1.0;
    if n < MIN_SAMPLES {
        return Err(TimeSeriesError::SampleStep {
            dt_s,
            expected: format!("longer than the run (t_max_s = {t_max_s} s); give a smaller step"),
        });
    }
    if n > MAX_SAMPLES {
        return Err(TimeSeriesError::SampleStep {
            dt_s,
            expected: format!(
                "gives {n:.0} samples over {t_max_s} s, more than {MAX_SAMPLES:.0}; give a larger step"
            ),
        });
    }
    Ok(())
}

/// Simulates one run with the solver settings a sweep uses for it ([`RunSpec::settings`]:
/// contact model, ride metrics), sampled every `sample_dt_s`.
pub fn simulate(spec: &RunSpec, sample_dt_s: f64) -> Result<SimulatedRun, TimeSeriesError> {
    check_sample_dt(sample_dt_s, spec.t_max_s)?;
    let solve = |source| TimeSeriesError::Solve {
        run_id: spec.run_id,
        source,
    };
    let settings = Settings {
        series_dt_s: Some(sample_dt_s),
        ..spec.settings()
    };
    let mut solver = Solver::new(&spec.vehicle, settings).map_err(solve)?;
    let road = spec.build_road();
    let input = RunInput {
        road: &road,
        speed_m_s: spec.speed_m_s,
        t_max_s: spec.t_max_s,
    };
    let (result, series) = solver.simulate_with_series(&input).map_err(solve)?;
    let series = series.expect("the exponential method records the requested series");
    Ok(SimulatedRun {
        spec: spec.clone(),
        result,
        series,
        static_loads_n: solver.static_wheel_loads_n(),
    })
}

/// The run as recorded in a time-series file's `ridesweep.run` metadata.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunStamp {
    /// Index of the run in its study.
    pub run_id: u64,
    /// Swept axes and this run's value of each (`null` where its block does not sweep it).
    pub axes: Vec<(String, Option<f64>)>,
    /// Speed [km/h].
    pub speed_kmh: f64,
    /// Simulated duration [s].
    pub t_max_s: f64,
    /// Sampling step [s].
    pub sample_dt_s: f64,
    /// Total time of loss of contact per wheel [s], from the located events.
    pub t_lc_s: [f64; 4],
    /// Static road reactions per wheel [N].
    pub static_loads_n: [f64; 4],
}

/// A contact event as recorded in a time-series file's `ridesweep.events` metadata.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EventStamp {
    /// Time [s].
    pub t_s: f64,
    /// Wheel, 1..4.
    pub wheel: usize,
    /// `true` for a lift-off, `false` for a touch-down.
    pub lift_off: bool,
    /// Bound on the location error [s].
    pub uncertainty_s: f64,
}

/// Name, unit and description of every column, in file order.
pub fn columns() -> Vec<(String, String, String)> {
    let mut out = vec![(
        "t_s".to_owned(),
        "s".to_owned(),
        "time since the start of the run".to_owned(),
    )];
    for (name, unit) in COORDINATES {
        out.push((
            format!("{name}_{unit}"),
            unit.to_owned(),
            format!("coordinate {name}"),
        ));
    }
    for (name, unit) in COORDINATES {
        out.push((
            format!("{name}_{unit}_per_s"),
            format!("{unit}/s"),
            format!("rate of {name}"),
        ));
    }
    for (name, unit) in COORDINATES {
        out.push((
            format!("{name}_{unit}_per_s2"),
            format!("{unit}/s^2"),
            format!("acceleration of {name}"),
        ));
    }
    let per_wheel: [(&str, &str, &str); 5] = [
        (
            "rbar_{j}_n",
            "N",
            "tyre test quantity Rbar_j (the reaction if the tyre could pull)",
        ),
        ("r_d_{j}_n", "N", "road reaction R_Dj = s_j Rbar_j"),
        ("f_t_{j}_n", "N", "suspension force F_Tj"),
        (
            "stroke_{j}_m",
            "m",
            "suspension stroke, compression positive",
        ),
        ("s_{j}", "", "contact state s_j: 1 in contact, 0 in flight"),
    ];
    for (pattern, unit, doc) in per_wheel {
        for j in 1..=4 {
            out.push((
                pattern.replace("{j}", &j.to_string()),
                unit.to_owned(),
                format!("{doc}, wheel {j} ({})", WHEEL_NAMES[j - 1]),
            ));
        }
    }
    out
}

/// The Arrow schema of a time-series file (without its key-value metadata).
pub fn schema() -> Schema {
    let fields: Vec<Field> = columns()
        .into_iter()
        .map(|(name, unit, doc)| {
            let ty = if name.starts_with("s_") {
                DataType::UInt8
            } else {
                DataType::Float64
            };
            Field::new(name, ty, false)
                .with_metadata([("unit", unit.as_str()), ("description", doc.as_str())])
        })
        .collect();
    Schema::new(fields)
}

/// One float64 column per entry of fixed-size rows.
fn columns_of<const N: usize>(rows: &[[f64; N]]) -> impl Iterator<Item = ArrayRef> + '_ {
    (0..N).map(move |i| {
        Arc::new(Float64Array::from_iter_values(rows.iter().map(|r| r[i]))) as ArrayRef
    })
}

/// The samples of a run as one record batch with [`schema`].
pub fn batch(run: &SimulatedRun) -> RecordBatch {
    let ts = &run.series;
    let stroke: Vec<[f64; 4]> = ts.q.iter().map(|q| strokes(&run.spec.vehicle, q)).collect();
    let mut arrays: Vec<ArrayRef> = vec![Arc::new(Float64Array::from(ts.t_s.clone()))];
    arrays.extend(columns_of(&ts.q));
    arrays.extend(columns_of(&ts.qd));
    arrays.extend(columns_of(&ts.qdd));
    arrays.extend(columns_of(&ts.rbar_n));
    arrays.extend(columns_of(&ts.r_d_n));
    arrays.extend(columns_of(&ts.f_t_n));
    arrays.extend(columns_of(&stroke));
    arrays
        .extend((0..4).map(|j| {
            Arc::new(UInt8Array::from_iter_values(ts.s.iter().map(|s| s[j]))) as ArrayRef
        }));
    RecordBatch::try_new(Arc::new(schema()), arrays)
        .expect("the columns are built to match the schema")
}

fn run_stamp(study: &Study, run: &SimulatedRun) -> RunStamp {
    RunStamp {
        run_id: run.spec.run_id,
        axes: study
            .axes()
            .iter()
            .cloned()
            .zip(run.spec.axis_values.iter().copied())
            .collect(),
        speed_kmh: run.spec.speed_kmh(),
        t_max_s: run.spec.t_max_s,
        sample_dt_s: run.series.dt_s,
        t_lc_s: std::array::from_fn(|j| run.result.wheels[j].t_lc_s),
        static_loads_n: run.static_loads_n,
    }
}

/// Writes the time series of `run` to `path` atomically (temporary file, sync, rename).
pub fn write_file(path: &Path, study: &Study, run: &SimulatedRun) -> Result<(), OutputError> {
    let stamp = serde_json::to_string(&run_stamp(study, run)).expect("plain struct serialises");
    let events: Vec<EventStamp> = run
        .result
        .events
        .iter()
        .map(|e| EventStamp {
            t_s: e.t_s,
            wheel: e.wheel + 1,
            lift_off: e.lift_off,
            uncertainty_s: e.uncertainty_s,
        })
        .collect();
    let events = serde_json::to_string(&events).expect("plain structs serialise");
    let document = study.document_json();
    let entries = [
        (KEY_STUDY, document.as_str()),
        (KEY_STUDY_HASH, study.hash.as_str()),
        (KEY_VERSION, env!("CARGO_PKG_VERSION")),
        (KEY_RUN, stamp.as_str()),
        (KEY_EVENTS, events.as_str()),
    ];
    // The same entries as schema metadata, which is what pyarrow shows.
    let schema = Arc::new(
        schema().with_metadata(entries.iter().copied().collect::<arrow_schema::Metadata>()),
    );
    let batch = batch(run)
        .with_schema(schema.clone())
        .map_err(|source| OutputError::Arrow {
            path: path.to_owned(),
            source,
        })?;
    let props = WriterProperties::builder()
        .set_compression(Compression::ZSTD(
            ZstdLevel::try_new(3).expect("3 is a valid zstd level"),
        ))
        .set_key_value_metadata(Some(
            entries
                .iter()
                .map(|(k, v)| KeyValue::new((*k).to_owned(), (*v).to_owned()))
                .collect(),
        ))
        .build();
    let parquet_err = |source| OutputError::Parquet {
        path: path.to_owned(),
        source,
    };
    let mut bytes = Vec::new();
    let mut writer = ArrowWriter::try_new(&mut bytes, schema, Some(props)).map_err(parquet_err)?;
    writer.write(&batch).map_err(parquet_err)?;
    writer.close().map_err(parquet_err)?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        fs::create_dir_all(dir).map_err(OutputError::io(dir))?;
    }
    write_atomic(path, &bytes)
}

/// A time-series file read back: the columns needed to plot it and its metadata.
#[derive(Debug, Clone)]
pub struct SeriesFile {
    /// The run.
    pub run: RunStamp,
    /// Located contact events.
    pub events: Vec<EventStamp>,
    /// Hash of the study that wrote it.
    pub study_hash: String,
    /// Sample times [s].
    pub t_s: Vec<f64>,
    /// Road reactions per wheel [N].
    pub r_d_n: [Vec<f64>; 4],
    /// Contact states per wheel.
    pub s: [Vec<u8>; 4],
}

impl SeriesFile {
    /// Flight intervals of wheel `j` (0-based) from the recorded events [s].
    pub fn flights(&self, j: usize) -> Vec<(f64, f64)> {
        let events: Vec<ContactEvent> = self
            .events
            .iter()
            .map(|e| ContactEvent {
                t_s: e.t_s,
                wheel: e.wheel.saturating_sub(1),
                lift_off: e.lift_off,
                uncertainty_s: e.uncertainty_s,
            })
            .collect();
        flights(&events, j, self.run.t_max_s)
    }
}

/// Reads the metadata, times, road reactions and contact states of a time-series file.
pub fn read_file(path: &Path) -> Result<SeriesFile, OutputError> {
    let file = File::open(path).map_err(OutputError::io(path))?;
    let perr = |source| OutputError::Parquet {
        path: path.to_owned(),
        source,
    };
    let builder = ParquetRecordBatchReaderBuilder::try_new(file).map_err(perr)?;
    let kv = builder.metadata().file_metadata().key_value_metadata();
    let get = |key: &str| {
        kv.and_then(|kv| kv.iter().find(|e| e.key == key))
            .and_then(|e| e.value.clone())
    };
    let not_ours = |what: &str| OutputError::NotAPart {
        path: path.to_owned(),
        reason: format!("no valid `{what}` metadata"),
    };
    let run: RunStamp = get(KEY_RUN)
        .and_then(|s| serde_json::from_str(&s).ok())
        .ok_or_else(|| not_ours(KEY_RUN))?;
    let events: Vec<EventStamp> = get(KEY_EVENTS)
        .and_then(|s| serde_json::from_str(&s).ok())
        .ok_or_else(|| not_ours(KEY_EVENTS))?;
    let study_hash = get(KEY_STUDY_HASH).ok_or_else(|| not_ours(KEY_STUDY_HASH))?;
    let reader = builder.build().map_err(perr)?;
    let mut out = SeriesFile {
        run,
        events,
        study_hash,
        t_s: Vec::new(),
        r_d_n: Default::default(),
        s: Default::default(),
    };
    for batch in reader {
        let batch = batch.map_err(|source| OutputError::Arrow {
            path: path.to_owned(),
            source,
        })?;
        let f64s = |name: &str| -> Result<Vec<f64>, OutputError> {
            batch
                .column_by_name(name)
                .and_then(|c| c.as_primitive_opt::<Float64Type>())
                .map(|a| a.values().to_vec())
                .ok_or_else(|| not_ours(name))
        };
        out.t_s.extend(f64s("t_s")?);
        for j in 0..4 {
            out.r_d_n[j].extend(f64s(&format!("r_d_{}_n", j + 1))?);
            let name = format!("s_{}", j + 1);
            let s = batch
                .column_by_name(&name)
                .and_then(|c| c.as_primitive_opt::<UInt8Type>())
                .ok_or_else(|| not_ours(&name))?;
            out.s[j].extend((0..s.len()).map(|k| s.value(k)));
        }
    }
    Ok(out)
}

/// Path of run `run_id`'s partition in the dataset of `out_dir`.
pub fn partition_path(out_dir: &Path, run_id: u64) -> PathBuf {
    out_dir
        .join(TIMESERIES_DIR)
        .join(format!("run_id={run_id}"))
        .join(PARTITION_FILE)
}

/// Run ids of the partitions in `out_dir/timeseries/`, ascending.
pub fn list_partitions(out_dir: &Path) -> Result<Vec<(u64, PathBuf)>, OutputError> {
    let dir = out_dir.join(TIMESERIES_DIR);
    let entries = match fs::read_dir(&dir) {
        Ok(e) => e,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(source) => return Err(OutputError::Io { path: dir, source }),
    };
    let mut out = Vec::new();
    for entry in entries {
        let entry = entry.map_err(OutputError::io(&dir))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        if let Some(id) = name
            .strip_prefix("run_id=")
            .and_then(|s| s.parse::<u64>().ok())
        {
            let file = entry.path().join(PARTITION_FILE);
            if file.is_file() {
                out.push((id, file));
            }
        }
    }
    out.sort();
    Ok(out)
}

/// What the time-series pass of a sweep did.
#[derive(Debug, Clone, Default)]
pub struct SweepSeriesReport {
    /// Partitions written.
    pub written: u64,
    /// Partitions of this study already there, kept.
    pub kept: u64,
    /// Partitions of another study removed.
    pub removed: u64,
    /// Selected runs that failed, with the reason (their summary rows say so too).
    pub failed: Vec<(u64, String)>,
    /// The dataset directory.
    pub dir: PathBuf,
}

/// The study hash and run of a time-series file, from its footer only.
fn read_stamp(path: &Path) -> Option<(String, RunStamp)> {
    let file = File::open(path).ok()?;
    let builder = ParquetRecordBatchReaderBuilder::try_new(file).ok()?;
    let kv = builder.metadata().file_metadata().key_value_metadata()?;
    let get = |key: &str| kv.iter().find(|e| e.key == key)?.value.clone();
    let run = serde_json::from_str(&get(KEY_RUN)?).ok()?;
    Some((get(KEY_STUDY_HASH)?, run))
}

/// Whether an existing partition is this study's run `run_id`, at this sampling step.
fn is_current(path: &Path, study: &Study, run_id: u64, sample_dt_s: f64) -> bool {
    read_stamp(path).is_some_and(|(hash, run)| {
        hash == study.hash && run.run_id == run_id && run.sample_dt_s == sample_dt_s
    })
}

/// Writes the time series of the selected runs of this shard's share into
/// `out_dir/timeseries/run_id=N/part-00000.parquet`.
///
/// Run `N` belongs to the share when its part (`N / rows_per_part`) does. Partitions already
/// written for this study at this step are kept; those of another study (left by `--force`)
/// are replaced or removed. A run that fails is reported and skipped.
pub fn write_sweep_series(
    study: &Study,
    outputs: &TimeSeriesOutputs,
    out_dir: &Path,
    shard: Shard,
    rows_per_part: u64,
    pool: &rayon::ThreadPool,
) -> Result<SweepSeriesReport, TimeSeriesError> {
    let rows_per_part = rows_per_part.max(1);
    let mine = |id: u64| shard.owns(id / rows_per_part);
    let selected: Vec<u64> = outputs
        .runs
        .ids(study.run_count())
        .into_iter()
        .filter(|&id| mine(id))
        .collect();
    let mut report = SweepSeriesReport {
        dir: out_dir.join(TIMESERIES_DIR),
        ..SweepSeriesReport::default()
    };
    for (id, path) in list_partitions(out_dir)? {
        if mine(id)
            && selected.binary_search(&id).is_err()
            && !is_current(&path, study, id, outputs.sample_dt_s)
        {
            fs::remove_file(&path).map_err(OutputError::io(&path))?;
            if let Some(dir) = path.parent() {
                let _ = fs::remove_dir(dir); // only when empty
            }
            report.removed += 1;
        }
    }
    let outcomes: Vec<(u64, Result<bool, TimeSeriesError>)> = pool.install(|| {
        selected
            .par_iter()
            .map(|&id| {
                let path = partition_path(out_dir, id);
                if path.is_file() && is_current(&path, study, id, outputs.sample_dt_s) {
                    return (id, Ok(false));
                }
                let r = study
                    .run(id)
                    .map_err(TimeSeriesError::from)
                    .and_then(|spec| simulate(&spec, outputs.sample_dt_s))
                    .and_then(|run| Ok(write_file(&path, study, &run)?))
                    .map(|()| true);
                (id, r)
            })
            .collect()
    });
    for (id, r) in outcomes {
        match r {
            Ok(true) => report.written += 1,
            Ok(false) => report.kept += 1,
            Err(TimeSeriesError::Output(e)) => return Err(e.into()),
            Err(e) => report.failed.push((id, e.to_string())),
        }
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn parse(v: Value, runs: u64) -> Result<Option<TimeSeriesOutputs>, TimeSeriesError> {
        parse_outputs(&v, Path::new("s.json"), "outputs", runs)
    }

    #[test]
    fn selections_parse_and_bad_ones_name_the_key() {
        let ok = parse(json!({"time_series": {"runs": [5, 0, 5]}}), 6)
            .unwrap()
            .unwrap();
        assert_eq!(ok.runs.ids(6), vec![0, 5]);
        assert_eq!(ok.sample_dt_s, DEFAULT_SAMPLE_DT_S);
        let every = parse(
            json!({"time_series": {"runs": {"every": 4}, "sample_dt_s": 0.002}}),
            10,
        )
        .unwrap()
        .unwrap();
        assert_eq!(every.runs.ids(10), vec![0, 4, 8]);
        assert_eq!(every.sample_dt_s, 0.002);
        assert!(parse(json!({}), 3).unwrap().is_none());
        let cases = [
            (
                json!({"time_serie": {}}),
                "s.json: outputs.time_serie: unknown key",
            ),
            (
                json!({"time_series": {"runs": [0, 7]}}),
                "outputs.time_series.runs[1]: run 7 does not exist",
            ),
            (
                json!({"time_series": {"runs": [-1]}}),
                "outputs.time_series.runs[0]: expected a run id",
            ),
            (
                json!({"time_series": {"runs": {"every": 0}}}),
                "outputs.time_series.runs.every: expected a step",
            ),
            (
                json!({"time_series": {"runs": "all"}}),
                "outputs.time_series.runs: expected a list",
            ),
            (
                json!({"time_series": {}}),
                "outputs.time_series.runs: missing",
            ),
            (
                json!({"time_series": {"runs": [0], "sample_dt_s": 0}}),
                "outputs.time_series.sample_dt_s: expected a sampling step",
            ),
            (
                json!({"time_series": {"runs": [0], "dt": 1}}),
                "outputs.time_series.dt: unknown key",
            ),
            (json!([1]), "outputs: expected an object"),
        ];
        for (v, want) in cases {
            let e = parse(v.clone(), 3).unwrap_err().to_string();
            assert!(e.contains(want), "{v}: got `{e}`, want `{want}`");
        }
    }

    #[test]
    fn flights_pair_lift_offs_with_touch_downs_and_close_at_t_max() {
        let ev = |t_s, wheel, lift_off| ContactEvent {
            t_s,
            wheel,
            lift_off,
            uncertainty_s: 0.0,
        };
        let events = [
            ev(1.0, 0, true),
            ev(1.5, 1, false),
            ev(1.2, 0, false),
            ev(2.0, 0, true),
        ];
        assert_eq!(flights(&events, 0, 3.0), vec![(1.0, 1.2), (2.0, 3.0)]);
        assert_eq!(flights(&events, 1, 3.0), vec![(0.0, 1.5)]);
        assert!(flights(&events, 2, 3.0).is_empty());
    }
}

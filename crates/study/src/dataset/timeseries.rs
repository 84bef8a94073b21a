//! The on-disk format of a run's time series: the Parquet file's schema (one row per sample,
//! units in the field metadata), its key-value metadata, its writer and reader, and the
//! Hive-partitioned `timeseries/` dataset of a sweep. Simulating the runs is `execute`'s
//! (`execute::series`), choosing them is `definition`'s (`definition::series_selection`).
//!
//! A time-series file has one row per sample `t = k dt` (`k = 0, 1, ...` up to `t_max`):
//! `t_s`, every coordinate of [`COORDINATES`] with its unit as suffix (`z_b_m`, `phi_b_rad`),
//! its rate (`z_b_m_per_s`) and acceleration (`z_b_m_per_s2`), then per wheel `j = 1..4` the
//! tyre test quantity `rbar_j_n`, the road reaction `r_d_j_n = s_j rbar_j_n`, the suspension
//! force `f_t_j_n`, the suspension stroke `stroke_j_m` (compression positive), the contact
//! state `s_j` (uint8, 1 = in contact) and the road height under the wheel `z_d_j_m` (MODEL.md
//! `z_Dj`, as the solver sees it: after the tyre envelope), and last the vertical acceleration
//! of the seat point `a_seat_m_per_s2` (`z_B'' + x phi_B'' + y psi_B''` with the point `(x, y)`
//! of the study's `ride` block, or, without one, the driver's position on the body above the
//! front axle, `(a1, c)`: MODEL.md has no seat point, and the driver of a left-hand-drive
//! cab-over truck sits over the front axle on the left). Every field carries `unit` and
//! `description` in its Arrow metadata; the key-value metadata holds the study, its hash, the
//! run (`ridesweep.run`: id, axis values, speed, sampling step, seat point) and the exact contact
//! events (`ridesweep.events`), so that a plot can shade flights from the located switch times
//! rather than from the samples.
//!
//! In a sweep the selected runs are written as a Hive-partitioned dataset
//! `DIR/timeseries/run_id=N/part-00000.parquet`: the run id is in the path, not in the file
//! (read it as uint64, the type of `run_id` in every other table: README "Output"). Each file
//! is written under a temporary name and renamed.

use std::fs;
use std::io;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::cast::AsArray;
use arrow_array::types::{Float64Type, UInt8Type};
use arrow_array::{ArrayRef, Float64Array, RecordBatch, UInt8Array};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::ArrowWriter;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use ridesweep_core::model::{COORDINATES, WHEEL_NAMES, strokes};
use ridesweep_core::{ContactEvent, RunResult, TimeSeries};
use serde::{Deserialize, Serialize};

use crate::dataset::output::{KEY_STUDY, KEY_STUDY_HASH, KEY_VERSION, OutputError, write_atomic};
use crate::dataset::props::{TABLE_ZSTD_LEVEL, stamped};
use crate::{RunSpec, Study};

/// Sub-directory of a sweep's output directory that holds the time-series dataset.
pub const TIMESERIES_DIR: &str = "timeseries";
/// File name of the time series of `ridesweep simulate` and of each partition.
pub const TIMESERIES_FILE: &str = "timeseries.parquet";
/// File name inside each `run_id=N/` partition.
pub const PARTITION_FILE: &str = "part-00000.parquet";
/// Key-value metadata key of the run description ([`RunStamp`] as JSON).
pub const KEY_RUN: &str = "ridesweep.run";
/// Key-value metadata key of the contact events ([`EventStamp`]s as a JSON array).
pub const KEY_EVENTS: &str = "ridesweep.events";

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
    /// Road height under each wheel at the sample times [m] (MODEL.md `z_Dj`: the wheel's
    /// track at `x = V t`, `V t - d_a` for the rear wheels, after the tyre envelope).
    pub road_m: [Vec<f64>; 4],
    /// The seat point `(x ahead of, y left of)` the body centre of mass [m] (module doc).
    pub seat_m: (f64, f64),
    /// Vertical acceleration of the seat point at the sample times [m/s^2].
    pub seat_accel_m_per_s2: Vec<f64>,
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
    /// The seat point of `a_seat_m_per_s2`, `[x ahead of, y left of]` the body centre of mass
    /// [m] (absent in files written before it was recorded).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seat_m: Option<[f64; 2]>,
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
    let per_wheel: [(&str, &str, &str); 6] = [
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
        (
            "z_d_{j}_m",
            "m",
            "road height z_Dj under the wheel, as the solver sees it (after the tyre envelope)",
        ),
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
    out.push((
        "a_seat_m_per_s2".to_owned(),
        "m/s^2".to_owned(),
        "vertical acceleration of the seat point z_B'' + x phi_B'' + y psi_B'' (the study's ride.seat_x_m, seat_y_m; without a ride block the driver's position above the front axle, x = a1, y = c; the point is in ridesweep.run)".to_owned(),
    ));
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
    arrays.extend(
        run.road_m
            .iter()
            .map(|z| Arc::new(Float64Array::from(z.clone())) as ArrayRef),
    );
    arrays.push(Arc::new(Float64Array::from(
        run.seat_accel_m_per_s2.clone(),
    )));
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
        seat_m: Some([run.seat_m.0, run.seat_m.1]),
    }
}

/// Writes the time series of `run` to `path` atomically (temporary file, sync, rename).
pub fn write_file(path: &Path, study: &Study, run: &SimulatedRun) -> Result<(), OutputError> {
    let bytes = file_bytes(path, study, run)?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        fs::create_dir_all(dir).map_err(OutputError::fs("create the time-series folder", dir))?;
    }
    write_atomic(path, &bytes)
}

/// The bytes [`write_file`] writes for `run` (`path` names the file in errors).
pub fn file_bytes(path: &Path, study: &Study, run: &SimulatedRun) -> Result<Vec<u8>, OutputError> {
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
    let (schema, props) = stamped(schema(), TABLE_ZSTD_LEVEL, &entries);
    let batch = batch(run)
        .with_schema(schema.clone())
        .map_err(|source| OutputError::Arrow {
            path: path.to_owned(),
            source,
        })?;
    let parquet_err = |source| OutputError::Parquet {
        path: path.to_owned(),
        source,
    };
    let mut bytes = Vec::new();
    let mut writer = ArrowWriter::try_new(&mut bytes, schema, Some(props)).map_err(parquet_err)?;
    writer.write(&batch).map_err(parquet_err)?;
    writer.close().map_err(parquet_err)?;
    Ok(bytes)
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
    let file = crate::dataset::output::open_regular(path).map_err(OutputError::io(path))?;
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

/// The study hash and run of a time-series file, from its footer only (`None` when it is not
/// a readable time-series file).
pub fn read_stamp(path: &Path) -> Option<(String, RunStamp)> {
    let file = crate::dataset::output::open_regular(path).ok()?;
    let builder = ParquetRecordBatchReaderBuilder::try_new(file).ok()?;
    let kv = builder.metadata().file_metadata().key_value_metadata()?;
    let get = |key: &str| kv.iter().find(|e| e.key == key)?.value.clone();
    let run = serde_json::from_str(&get(KEY_RUN)?).ok()?;
    Some((get(KEY_STUDY_HASH)?, run))
}

/// Run ids of the partitions in `out_dir/timeseries/`, ascending.
pub fn list_partitions(out_dir: &Path) -> Result<Vec<(u64, PathBuf)>, OutputError> {
    let dir = out_dir.join(TIMESERIES_DIR);
    let entries = match fs::read_dir(&dir) {
        Ok(e) => e,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(source) => return Err(OutputError::io(dir)(source)),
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

#[cfg(test)]
mod tests {
    use super::*;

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

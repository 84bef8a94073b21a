//! The `runs/` table: every run's full resolved parameter set, so that a run explains itself
//! without its study file and merged studies stay comparable.
//!
//! `DIR/runs/part-NNNNN.parquet` holds the runs of summary block `NNNNN` (`rows_per_part` runs
//! from `NNNNN * rows_per_part`, the same blocks as `summary/`), one row per run, written by
//! the shard that owns the block when the block completes, just before its summary part (from
//! the specs its runs were simulated with; a block found complete without its runs part gets
//! it when a session starts), under a temporary name, synced and renamed. A part whose footer
//! carries this study's hash and the block's run count is kept on `--resume`; `--force`
//! removes the directory with the others. Columns, every one with `unit` and `description` in
//! its field metadata:
//!
//! - `run_id` (uint64, as in `summary/`);
//! - `speed_kmh`, `speed_m_s`, `t_max_s`;
//! - `vehicle.<symbol>` for every parameter of MODEL.md section 6 (`vehicle.m_b`, ...);
//! - `contact` (`unilateral` | `always`), `tyre` (`point` | `moving_average`),
//!   `tyre.length_m` (null for a point contact);
//! - `solver.step_s`, `solver.nodes` (uint64), `solver.points_per_wavelength`;
//! - `ride.seat_x_m`, `ride.seat_y_m` (null without a `ride` block);
//! - `road`: the resolved road as text (kinds and values in SI units, starts in metres,
//!   random-road seeds derived), for reading, not parsing.
//!
//! Names are the axis paths of STUDY.md, so a column of `runs/` and the axis column of the same
//! name in `summary/` hold the same values.

use std::path::Path;
use std::sync::Arc;

use arrow_array::{ArrayRef, Float64Array, RecordBatch, StringArray, UInt64Array};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::ArrowWriter;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use ridesweep_core::solver::ContactModel;
use ridesweep_core::{Tyre, Vehicle};

use crate::dataset::output::{KEY_STUDY, KEY_STUDY_HASH, KEY_VERSION, OutputError, write_atomic};
use crate::dataset::props::{TABLE_ZSTD_LEVEL, stamped};
use crate::{RunSpec, Study};

/// Sub-directory of an output directory that holds the runs table.
pub const RUNS_DIR: &str = "runs";

/// One column: name, Arrow type, nullable, unit, description.
type Column = (String, DataType, bool, &'static str, String);

/// The columns of the runs table, in file order.
pub fn columns() -> Vec<Column> {
    let f = |name: &str, unit: &'static str, doc: &str| {
        (
            name.to_owned(),
            DataType::Float64,
            false,
            unit,
            doc.to_owned(),
        )
    };
    let mut out = vec![
        (
            "run_id".to_owned(),
            DataType::UInt64,
            false,
            "",
            "index of the run in the study (as in summary/)".to_owned(),
        ),
        f("speed_kmh", "km/h", "vehicle speed V"),
        f("speed_m_s", "m/s", "vehicle speed V"),
        f("t_max_s", "s", "simulated duration"),
    ];
    for name in Vehicle::parameter_names() {
        out.push(f(
            &format!("vehicle.{name}"),
            Vehicle::unit_of(name).unwrap_or(""),
            &format!("vehicle parameter {name} (MODEL.md section 6)"),
        ));
    }
    out.extend([
        (
            "contact".to_owned(),
            DataType::Utf8,
            false,
            "",
            "contact model: unilateral (the tyre cannot pull) or always".to_owned(),
        ),
        (
            "tyre".to_owned(),
            DataType::Utf8,
            false,
            "",
            "how the wheel sees the road: point or moving_average".to_owned(),
        ),
        (
            "tyre.length_m".to_owned(),
            DataType::Float64,
            true,
            "m",
            "contact length of the moving-average tyre (null for a point contact)".to_owned(),
        ),
        f("solver.step_s", "s", "step of the exponential integrator"),
        (
            "solver.nodes".to_owned(),
            DataType::UInt64,
            false,
            "",
            "road interpolation nodes per step".to_owned(),
        ),
        f(
            "solver.points_per_wavelength",
            "",
            "least steps per shortest road wavelength",
        ),
        (
            "ride.seat_x_m".to_owned(),
            DataType::Float64,
            true,
            "m",
            "seat point ahead of the body centre of mass (null without a ride block)".to_owned(),
        ),
        (
            "ride.seat_y_m".to_owned(),
            DataType::Float64,
            true,
            "m",
            "seat point left of the body centre of mass (null without a ride block)".to_owned(),
        ),
        (
            "road".to_owned(),
            DataType::Utf8,
            false,
            "",
            "the resolved road as text: kinds and values in SI units, starts in metres".to_owned(),
        ),
    ]);
    out
}

/// The Arrow schema of a runs part (without its key-value metadata).
pub fn schema() -> Schema {
    Schema::new(
        columns()
            .into_iter()
            .map(|(name, ty, nullable, unit, doc)| {
                Field::new(name, ty, nullable)
                    .with_metadata([("unit", unit), ("description", doc.as_str())])
            })
            .collect::<Vec<Field>>(),
    )
}

/// The runs as one record batch with [`schema`].
pub fn batch(runs: &[RunSpec]) -> RecordBatch {
    let num = |f: &dyn Fn(&RunSpec) -> f64| -> ArrayRef {
        Arc::new(Float64Array::from_iter_values(runs.iter().map(f)))
    };
    let opt = |f: &dyn Fn(&RunSpec) -> Option<f64>| -> ArrayRef {
        Arc::new(Float64Array::from_iter(runs.iter().map(f)))
    };
    let text = |f: &dyn Fn(&RunSpec) -> String| -> ArrayRef {
        Arc::new(StringArray::from_iter_values(runs.iter().map(f)))
    };
    let mut arrays: Vec<ArrayRef> = vec![
        Arc::new(UInt64Array::from_iter_values(runs.iter().map(|r| r.run_id))),
        num(&|r| r.speed_kmh()),
        num(&|r| r.speed_m_s),
        num(&|r| r.t_max_s),
    ];
    for name in Vehicle::parameter_names() {
        arrays.push(num(&|r| r.vehicle.get(name).expect("a parameter name")));
    }
    arrays.push(text(&|r| {
        match r.contact {
            ContactModel::Unilateral => "unilateral",
            ContactModel::Always => "always",
        }
        .to_owned()
    }));
    arrays.push(text(&|r| {
        match r.tyre {
            Tyre::Point => "point",
            Tyre::MovingAverage { .. } => "moving_average",
        }
        .to_owned()
    }));
    arrays.push(opt(&|r| match r.tyre {
        Tyre::Point => None,
        Tyre::MovingAverage { length_m } => Some(length_m),
    }));
    arrays.push(num(&|r| r.step_s));
    arrays.push(Arc::new(UInt64Array::from_iter_values(
        runs.iter().map(|r| r.nodes as u64),
    )));
    arrays.push(num(&|r| r.points_per_wavelength));
    arrays.push(opt(&|r| r.ride.map(|s| s.seat_x_m)));
    arrays.push(opt(&|r| r.ride.map(|s| s.seat_y_m)));
    arrays.push(text(&|r| format!("{:?}", r.road)));
    RecordBatch::try_new(Arc::new(schema()), arrays)
        .expect("the columns are built to match the schema")
}

/// Writes the runs of one block to `path` atomically, with the study in the key-value
/// metadata.
pub fn write_part(path: &Path, study: &Study, runs: &[RunSpec]) -> Result<(), OutputError> {
    let document = study.document_json();
    let entries = [
        (KEY_STUDY, document.as_str()),
        (KEY_STUDY_HASH, study.hash.as_str()),
        (KEY_VERSION, env!("CARGO_PKG_VERSION")),
    ];
    let (schema, props) = stamped(schema(), TABLE_ZSTD_LEVEL, &entries);
    let batch = batch(runs)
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
    write_atomic(path, &bytes)
}

/// The study hash and row count of a runs part, from its footer (`None` when it is not a
/// readable runs part).
pub fn read_footer(path: &Path) -> Option<(String, u64)> {
    let file = crate::dataset::output::open_regular(path).ok()?;
    let builder = ParquetRecordBatchReaderBuilder::try_new(file).ok()?;
    let meta = builder.metadata().file_metadata();
    let hash = meta
        .key_value_metadata()?
        .iter()
        .find(|e| e.key == KEY_STUDY_HASH)?
        .value
        .clone()?;
    Some((hash, meta.num_rows() as u64))
}

//! Set-up shared by the end-to-end tests: running the binary, writing small studies, and reading
//! result tables back cell by cell (bit for bit).

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use arrow_array::cast::AsArray;
use arrow_array::types::{Float64Type, UInt32Type, UInt64Type};
use arrow_array::{Array, RecordBatch};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

pub fn ridesweep() -> Command {
    Command::new(env!("CARGO_BIN_EXE_ridesweep"))
}

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn run(args: &[&str]) -> Output {
    ridesweep().args(args).output().expect("ridesweep starts")
}

/// Runs `ridesweep run STUDY --out OUT --quiet EXTRA..`: the set-up of most tests.
pub fn sweep(study: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "run",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ];
    args.extend_from_slice(extra);
    run(&args)
}

/// [`sweep`] without extra options, asserting that it succeeded.
pub fn sweep_ok(study: &Path, out: &Path) {
    let o = sweep(study, out, &[]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
}

pub fn code(o: &Output) -> i32 {
    o.status.code().expect("exited, not killed")
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Writes a study with a speed x amplitude grid of `n_speed x n_amp` runs.
pub fn grid_study(dir: &Path, name: &str, n_speed: u32, n_amp: u32, t_max_s: f64) -> PathBuf {
    let path = dir.join(format!("{name}.json"));
    let text = format!(
        r#"{{
  "name": "{name}",
  "vehicle": {{ "preset": "gaz66" }},
  "road": {{ "kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.2 }},
  "speed_kmh": 60,
  "t_max_s": {t_max_s},
  "sweep": [ {{ "grid": {{ "speed_kmh": {{"linspace": [30, 90, {n_speed}]}},
                          "road.amplitude_m": {{"linspace": [0.02, 0.08, {n_amp}]}} }} }} ]
}}"#
    );
    fs::write(&path, text).unwrap();
    path
}

/// One cell of the table, bit for bit.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub enum Cell {
    Null,
    F64(u64),
    U32(u32),
    U64(u64),
    Str(String),
}

/// The summary table of an output directory: column names and types, and rows by run id.
#[derive(Debug, PartialEq)]
pub struct Table {
    pub fields: Vec<String>,
    pub rows: BTreeMap<u64, Vec<Cell>>,
}

pub fn parts(out: &Path) -> Vec<PathBuf> {
    let mut p: Vec<PathBuf> = fs::read_dir(out.join("summary"))
        .map(|d| d.map(|e| e.unwrap().path()).collect())
        .unwrap_or_default();
    p.retain(|p| p.extension().is_some_and(|e| e == "parquet"));
    p.sort();
    p
}

pub fn read_batches(path: &Path) -> Vec<RecordBatch> {
    let f = fs::File::open(path).unwrap();
    ParquetRecordBatchReaderBuilder::try_new(f)
        .unwrap()
        .build()
        .unwrap()
        .map(|b| b.unwrap())
        .collect()
}

pub fn read_table(out: &Path) -> Table {
    table_of(parts(out))
}

/// The `runs/` table of `out` (every run's resolved parameters), read like [`read_table`].
pub fn read_runs_table(out: &Path) -> Table {
    table_of(runs_part_files(out))
}

/// The committed parts of `out/runs`, in order.
pub fn runs_part_files(out: &Path) -> Vec<PathBuf> {
    let mut p: Vec<PathBuf> = fs::read_dir(out.join("runs"))
        .map(|d| d.map(|e| e.unwrap().path()).collect())
        .unwrap_or_default();
    p.retain(|p| p.extension().is_some_and(|e| e == "parquet"));
    p.sort();
    p
}

fn table_of(files: Vec<PathBuf>) -> Table {
    let mut fields = None;
    let mut rows = BTreeMap::new();
    for part in files {
        for b in read_batches(&part) {
            let schema = b.schema();
            let names: Vec<String> = schema
                .fields()
                .iter()
                .map(|f| format!("{}:{}", f.name(), f.data_type()))
                .collect();
            assert_eq!(
                fields.get_or_insert_with(|| names.clone()),
                &names,
                "every part has the same schema"
            );
            let ids = b
                .column_by_name("run_id")
                .unwrap()
                .as_primitive::<UInt64Type>()
                .clone();
            for i in 0..b.num_rows() {
                let cells: Vec<Cell> = b
                    .columns()
                    .iter()
                    .map(|c| {
                        if c.is_null(i) {
                            Cell::Null
                        } else if let Some(a) = c.as_primitive_opt::<Float64Type>() {
                            Cell::F64(a.value(i).to_bits())
                        } else if let Some(a) = c.as_primitive_opt::<UInt32Type>() {
                            Cell::U32(a.value(i))
                        } else if let Some(a) = c.as_primitive_opt::<UInt64Type>() {
                            Cell::U64(a.value(i))
                        } else {
                            Cell::Str(c.as_string::<i32>().value(i).to_owned())
                        }
                    })
                    .collect();
                assert!(
                    rows.insert(ids.value(i), cells).is_none(),
                    "run {} appears twice",
                    ids.value(i)
                );
            }
        }
    }
    Table {
        fields: fields.unwrap_or_default(),
        rows,
    }
}

pub fn column<'a>(t: &'a Table, name: &str) -> impl Iterator<Item = &'a Cell> + 'a {
    let i = t
        .fields
        .iter()
        .position(|f| f.split(':').next() == Some(name))
        .expect("column exists");
    t.rows.values().map(move |r| &r[i])
}

pub fn manifest(out: &Path, name: &str) -> serde_json::Value {
    serde_json::from_str(&fs::read_to_string(out.join(name)).unwrap()).unwrap()
}

/// The key-value metadata of a Parquet file.
pub fn kv_metadata(path: &Path) -> BTreeMap<String, String> {
    let f = fs::File::open(path).unwrap();
    let b = ParquetRecordBatchReaderBuilder::try_new(f).unwrap();
    b.metadata()
        .file_metadata()
        .key_value_metadata()
        .map(|kv| {
            kv.iter()
                .map(|e| (e.key.clone(), e.value.clone().unwrap_or_default()))
                .collect()
        })
        .unwrap_or_default()
}

pub fn is_png(path: &Path) -> bool {
    fs::read(path).is_ok_and(|b| b.len() > 1000 && b.starts_with(b"\x89PNG\r\n\x1a\n"))
}

//! End-to-end tests of the `ridesweep` command line: bad study files, determinism over threads
//! and shards, kill -9 and resume, refusals, failure isolation, `compare` and `status`.
//!
//! Every test builds its studies in a temporary directory and keeps them small (short `t_max_s`,
//! few runs) so that the whole binary runs in seconds.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use arrow_array::cast::AsArray;
use arrow_array::types::{Float64Type, UInt32Type, UInt64Type};
use arrow_array::{Array, RecordBatch};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

fn ridesweep() -> Command {
    Command::new(env!("CARGO_BIN_EXE_ridesweep"))
}

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn run(args: &[&str]) -> Output {
    ridesweep().args(args).output().expect("ridesweep starts")
}

fn code(o: &Output) -> i32 {
    o.status.code().expect("exited, not killed")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Writes a study with a speed x amplitude grid of `n_speed x n_amp` runs.
fn grid_study(dir: &Path, name: &str, n_speed: u32, n_amp: u32, t_max_s: f64) -> PathBuf {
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
enum Cell {
    Null,
    F64(u64),
    U32(u32),
    U64(u64),
    Str(String),
}

/// The summary table of an output directory: column names and types, and rows by run id.
#[derive(Debug, PartialEq)]
struct Table {
    fields: Vec<String>,
    rows: BTreeMap<u64, Vec<Cell>>,
}

fn parts(out: &Path) -> Vec<PathBuf> {
    let mut p: Vec<PathBuf> = fs::read_dir(out.join("summary"))
        .map(|d| d.map(|e| e.unwrap().path()).collect())
        .unwrap_or_default();
    p.retain(|p| p.extension().is_some_and(|e| e == "parquet"));
    p.sort();
    p
}

fn read_batches(path: &Path) -> Vec<RecordBatch> {
    let f = fs::File::open(path).unwrap();
    ParquetRecordBatchReaderBuilder::try_new(f)
        .unwrap()
        .build()
        .unwrap()
        .map(|b| b.unwrap())
        .collect()
}

fn read_table(out: &Path) -> Table {
    let mut fields = None;
    let mut rows = BTreeMap::new();
    for part in parts(out) {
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

fn column<'a>(t: &'a Table, name: &str) -> impl Iterator<Item = &'a Cell> + 'a {
    let i = t
        .fields
        .iter()
        .position(|f| f.split(':').next() == Some(name))
        .expect("column exists");
    t.rows.values().map(move |r| &r[i])
}

fn manifest(out: &Path, name: &str) -> serde_json::Value {
    serde_json::from_str(&fs::read_to_string(out.join(name)).unwrap()).unwrap()
}

#[test]
fn bad_studies_are_refused_with_their_messages() {
    let dir = repo().join("tests/bad_studies");
    let expected: serde_json::Map<String, serde_json::Value> = serde_json::from_str(
        &fs::read_to_string(dir.join("expected.json")).expect("tests/bad_studies/expected.json"),
    )
    .unwrap();
    assert!(!expected.is_empty());
    let tmp = tempfile::tempdir().unwrap();
    let mut failures = Vec::new();
    for (file, want) in &expected {
        let path = dir.join(file);
        assert!(
            path.exists(),
            "{file} is listed in expected.json but missing"
        );
        let want: Vec<String> = match want {
            serde_json::Value::String(s) => vec![s.clone()],
            serde_json::Value::Array(a) => {
                a.iter().map(|s| s.as_str().unwrap().to_owned()).collect()
            }
            other => panic!("{file}: expected a string or a list of strings, got {other}"),
        };
        let out = tmp.path().join(file);
        for args in [
            vec!["check", path.to_str().unwrap()],
            vec![
                "run",
                path.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
                "--quiet",
            ],
        ] {
            let o = run(&args);
            let err = stderr(&o);
            if code(&o) != 2
                || err.contains("panicked")
                || !want.iter().all(|w| err.contains(w.as_str()))
            {
                failures.push(format!(
                    "{} {file}: exit {} stderr {err:?}, want {want:?}",
                    args[0],
                    code(&o)
                ));
            }
            if !parts(&out).is_empty() {
                failures.push(format!("{file}: parquet written"));
            }
        }
    }
    // Every bad study in the folder is in the table.
    for e in fs::read_dir(&dir).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        if name.ends_with(".json") && name != "expected.json" && !expected.contains_key(&name) {
            failures.push(format!("{name} has no entry in expected.json"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn table_has_the_contracted_columns_types_units_and_metadata() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "cols", 3, 2, 1.0);
    let out = tmp.path().join("out");
    let o = run(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(
        stderr(&o).contains("6 runs: 6 ok, 0 failed"),
        "{}",
        stderr(&o)
    );
    let batches = read_batches(&out.join("summary/part-00000.parquet"));
    let schema = batches[0].schema();
    let ty = |n: &str| schema.field_with_name(n).unwrap().data_type().to_string();
    assert_eq!(schema.field(0).name(), "run_id");
    assert_eq!(ty("run_id"), "UInt64");
    assert!(!schema.field(0).is_nullable());
    assert_eq!(ty("speed_kmh"), "Float64");
    assert_eq!(ty("road.amplitude_m"), "Float64");
    assert_eq!(ty("status"), "Utf8");
    for j in 1..=4 {
        assert_eq!(ty(&format!("t_lc_{j}_s")), "Float64");
        assert_eq!(ty(&format!("lift_offs_{j}")), "UInt32");
        assert_eq!(ty(&format!("r_max_{j}_n")), "Float64");
    }
    assert_eq!(ty("solver_steps"), "UInt64");
    let unit = |n: &str| {
        schema
            .field_with_name(n)
            .unwrap()
            .metadata()
            .get("unit")
            .cloned()
    };
    assert_eq!(unit("r_max_1_n").as_deref(), Some("N"));
    assert_eq!(unit("t_lc_2_s").as_deref(), Some("s"));
    assert_eq!(unit("speed_kmh").as_deref(), Some("km/h"));
    assert!(
        schema
            .field_with_name("t_lc_1_s")
            .unwrap()
            .metadata()
            .contains_key("description")
    );

    let f = fs::File::open(out.join("summary/part-00000.parquet")).unwrap();
    let builder = ParquetRecordBatchReaderBuilder::try_new(f).unwrap();
    let kv: BTreeMap<String, String> = builder
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .unwrap()
        .iter()
        .map(|e| (e.key.clone(), e.value.clone().unwrap_or_default()))
        .collect();
    let doc: serde_json::Value = serde_json::from_str(&kv["ridesweep.study"]).unwrap();
    assert_eq!(doc["name"], "cols");
    let m = manifest(&out, "manifest.json");
    assert_eq!(
        kv["ridesweep.study_hash"],
        m["study"]["hash"].as_str().unwrap()
    );
    assert_eq!(kv["ridesweep.version"], env!("CARGO_PKG_VERSION"));
    let units: serde_json::Value = serde_json::from_str(&kv["ridesweep.units"]).unwrap();
    assert_eq!(units["r_max_3_n"], "N");
    assert_eq!(m["runs"]["total"], 6);
    assert_eq!(m["runs"]["ok"], 6);
    assert_eq!(m["complete"], true);
    assert_eq!(m["parts"][0]["last_run_id"], 5);
}

#[test]
fn one_and_two_threads_give_identical_rows() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "threads", 8, 5, 1.5);
    let mut tables = Vec::new();
    for threads in ["1", "2"] {
        let out = tmp.path().join(format!("t{threads}"));
        let o = run(&[
            "run",
            study.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--threads",
            threads,
            "--rows-per-part",
            "7",
            "-q",
        ]);
        assert_eq!(code(&o), 0, "{}", stderr(&o));
        assert!(
            stderr(&o).is_empty(),
            "--quiet prints nothing: {}",
            stderr(&o)
        );
        tables.push(read_table(&out));
    }
    assert_eq!(tables[0].rows.len(), 40);
    assert!(
        column(&tables[0], "lift_offs_1").any(|c| *c != Cell::U32(0)),
        "some runs lift off"
    );
    assert_eq!(tables[0], tables[1]);
}

#[test]
fn shards_merged_equal_one_unsharded_run_and_status_counts_them() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "shards", 7, 5, 1.0);
    let s = study.to_str().unwrap();
    let whole = tmp.path().join("whole");
    let o = run(&[
        "run",
        s,
        "--out",
        whole.to_str().unwrap(),
        "--rows-per-part",
        "4",
        "-q",
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let sharded = tmp.path().join("sharded");
    let d = sharded.to_str().unwrap();
    for k in 0..3 {
        if k == 2 {
            // Two of three shards done: status sees the missing runs.
            let st = run(&["status", d]);
            assert_eq!(code(&st), 1, "{}", stdout(&st));
            let text = stdout(&st);
            assert!(text.contains("total 35"), "{text}");
            assert!(text.contains("missing 11"), "{text}");
            assert!(text.contains("manifest-shard-0-of-3.json"), "{text}");
        }
        let shard = format!("{k}/3");
        let o = run(&[
            "run",
            s,
            "--out",
            d,
            "--rows-per-part",
            "4",
            "--shard",
            &shard,
            "-q",
        ]);
        assert_eq!(code(&o), 0, "shard {shard}: {}", stderr(&o));
    }
    for k in 0..3 {
        let m = manifest(&sharded, &format!("manifest-shard-{k}-of-3.json"));
        assert_eq!(m["complete"], true);
        assert_eq!(m["shard"]["index"], k);
    }
    assert_eq!(read_table(&sharded), read_table(&whole));
    let st = run(&["status", d]);
    assert_eq!(code(&st), 0, "{}", stdout(&st));
    assert!(
        stdout(&st).contains("done 35  ok 35  failed 0  missing 0"),
        "{}",
        stdout(&st)
    );
    // `--shard auto` from a Kubernetes Indexed Job environment.
    let auto = tmp.path().join("auto");
    let o = ridesweep()
        .args([
            "run",
            s,
            "--out",
            auto.to_str().unwrap(),
            "--rows-per-part",
            "4",
            "--shard",
            "auto",
            "-q",
        ])
        .env("JOB_COMPLETION_INDEX", "1")
        .env("RIDESWEEP_SHARD_COUNT", "3")
        .output()
        .unwrap();
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(auto.join("manifest-shard-1-of-3.json").exists());
    let o = run(&[
        "run",
        s,
        "--out",
        auto.to_str().unwrap(),
        "--shard",
        "auto",
        "-q",
    ]);
    assert_eq!(code(&o), 2, "no shard in the environment is a usage error");
}

/// Starts `ridesweep run ... --resume` and kills it with SIGKILL after `after`; true if the
/// kill landed before the sweep finished.
fn run_and_kill(study: &str, out: &str, after: Duration) -> bool {
    let mut child = ridesweep()
        .args([
            "run",
            study,
            "--out",
            out,
            "--rows-per-part",
            "6",
            "--resume",
            "-q",
            "--inject-faults",
            "delay_ms:2",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while start.elapsed() < after {
        if let Some(status) = child.try_wait().unwrap() {
            assert!(status.success(), "resumed run failed: {status}");
            return false;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap(); // SIGKILL
    let status = child.wait().unwrap();
    status.code().is_none()
}

#[test]
fn kill_9_at_any_moment_then_resume_gives_the_rows_of_an_uninterrupted_run() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "kill", 20, 12, 1.0);
    let s = study.to_str().unwrap();
    let reference = tmp.path().join("reference");
    let o = run(&[
        "run",
        s,
        "--out",
        reference.to_str().unwrap(),
        "--rows-per-part",
        "6",
        "-q",
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let out = tmp.path().join("killed");
    let d = out.to_str().unwrap();
    let mut kills = 0;
    let mut mid_sweep = 0;
    for attempt in 0..60 {
        let after = Duration::from_millis(30 + 17 * attempt);
        if !run_and_kill(s, d, after) {
            break;
        }
        kills += 1;
        let done = parts(&out).len();
        if done > 0 && done < 40 {
            mid_sweep += 1;
        }
    }
    eprintln!("kill test: {kills} kills, {mid_sweep} with the sweep part-way");
    assert!(
        kills >= 2 && mid_sweep >= 1,
        "the kills landed mid-sweep ({kills} kills, {mid_sweep} mid-sweep)"
    );
    assert_eq!(read_table(&out), read_table(&reference));
    let m = manifest(&out, "manifest.json");
    assert_eq!(m["runs"]["done"], 240);
    assert_eq!(m["parts"].as_array().unwrap().len(), 40);
    assert!(m["timings"]["sessions"].as_u64().unwrap() >= 2);
    let stray: Vec<_> = fs::read_dir(out.join("summary"))
        .unwrap()
        .filter(|e| {
            let name = e.as_ref().unwrap().file_name();
            name.to_string_lossy().starts_with('.')
        })
        .collect();
    assert!(stray.is_empty(), "no temporary files remain");
}

#[test]
fn resume_trusts_the_parts_over_a_lagging_manifest_and_removes_stray_temps() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "lag", 5, 5, 1.0);
    let s = study.to_str().unwrap();
    let out = tmp.path().join("out");
    let d = out.to_str().unwrap();
    let o = run(&["run", s, "--out", d, "--rows-per-part", "5", "-q"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let reference = read_table(&out);
    // As if killed: one part lost, a half-written part, a manifest that lags, one that is gone.
    fs::remove_file(out.join("summary/part-00002.parquet")).unwrap();
    fs::write(out.join("summary/.part-00002.parquet.tmp"), b"half a part").unwrap();
    fs::write(out.join(".manifest.json.tmp"), b"{").unwrap();
    fs::remove_file(out.join("manifest.json")).unwrap();
    let st = run(&["status", d]);
    assert_eq!(code(&st), 1);
    assert!(stdout(&st).contains("missing 5"), "{}", stdout(&st));
    assert!(
        stdout(&st).contains("missing run ids: 10-14"),
        "{}",
        stdout(&st)
    );
    let o = run(&["run", s, "--out", d, "--resume"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(
        stderr(&o).contains("20 runs already committed"),
        "{}",
        stderr(&o)
    );
    assert_eq!(read_table(&out), reference);
    assert!(!out.join("summary/.part-00002.parquet.tmp").exists());
    assert!(!out.join(".manifest.json.tmp").exists());
    let m = manifest(&out, "manifest.json");
    assert_eq!(m["runs"]["done"], 25);
    assert_eq!(m["parts"].as_array().unwrap().len(), 5);
    // A different part size on resume is refused rather than mixed in.
    let o = run(&["run", s, "--out", d, "--resume", "--rows-per-part", "7"]);
    assert_eq!(code(&o), 3);
    assert!(stderr(&o).contains("--rows-per-part 5"), "{}", stderr(&o));
}

#[test]
fn output_directory_conflicts_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "mine", 3, 2, 1.0);
    let s = study.to_str().unwrap();
    let out = tmp.path().join("out");
    let d = out.to_str().unwrap();
    assert_eq!(code(&run(&["run", s, "--out", d, "-q"])), 0);
    let before = read_table(&out);

    // The same study again without --resume.
    let o = run(&["run", s, "--out", d, "-q"]);
    assert_eq!(code(&o), 3);
    assert!(
        stderr(&o).contains("--resume") && stderr(&o).contains("--force"),
        "{}",
        stderr(&o)
    );

    // A changed study with --resume: refused, naming the change.
    let text = fs::read_to_string(&study)
        .unwrap()
        .replace("\"t_max_s\": 1", "\"t_max_s\": 1.5");
    let changed = tmp.path().join("changed.json");
    fs::write(&changed, text).unwrap();
    let o = run(&[
        "run",
        changed.to_str().unwrap(),
        "--out",
        d,
        "--resume",
        "-q",
    ]);
    assert_eq!(code(&o), 3);
    assert!(stderr(&o).contains("changed `t_max_s`"), "{}", stderr(&o));

    // Another study: refused without --force, and nothing touched.
    let other = grid_study(tmp.path(), "other", 2, 2, 1.0);
    let o = run(&["run", other.to_str().unwrap(), "--out", d, "-q"]);
    assert_eq!(code(&o), 3);
    assert!(
        stderr(&o).contains("another study, `mine`") && stderr(&o).contains("--force"),
        "{}",
        stderr(&o)
    );
    assert_eq!(read_table(&out), before);

    // --force replaces it.
    let o = run(&["run", other.to_str().unwrap(), "--out", d, "--force", "-q"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert_eq!(read_table(&out).rows.len(), 4);
    assert_eq!(manifest(&out, "manifest.json")["study"]["name"], "other");
}

#[test]
fn failed_runs_become_rows_and_the_sweep_goes_on() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "faults", 4, 2, 1.0);
    let out = tmp.path().join("out");
    let d = out.to_str().unwrap();
    let o = run(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        d,
        "--rows-per-part",
        "3",
        "--inject-faults",
        "fail:2,panic:5",
    ]);
    assert_eq!(code(&o), 1, "{}", stderr(&o));
    assert!(stderr(&o).contains("6 ok, 2 failed"), "{}", stderr(&o));
    let t = read_table(&out);
    assert_eq!(t.rows.len(), 8);
    let status: Vec<&Cell> = column(&t, "status").collect();
    assert_eq!(*status[0], Cell::Str("ok".into()));
    assert_eq!(
        *status[2],
        Cell::Str("failed: injected failure in run 2".into())
    );
    assert_eq!(
        *status[5],
        Cell::Str("failed: panicked: injected panic in run 5".into())
    );
    let t_lc: Vec<&Cell> = column(&t, "t_lc_1_s").collect();
    assert_eq!((t_lc[2], t_lc[5]), (&Cell::Null, &Cell::Null));
    assert!(matches!(t_lc[4], Cell::F64(_)));
    assert!(
        column(&t, "speed_kmh").all(|c| matches!(c, Cell::F64(_))),
        "axis values stay for failed runs"
    );
    let m = manifest(&out, "manifest.json");
    assert_eq!(
        (m["runs"]["ok"].as_u64(), m["runs"]["failed"].as_u64()),
        (Some(6), Some(2))
    );
    let st = run(&["status", d]);
    assert!(
        stdout(&st).contains("ok 6  failed 2  missing 0"),
        "{}",
        stdout(&st)
    );
}

#[test]
fn compare_prints_the_published_table_beside_the_model() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("paper-sine");
    let study = repo().join("studies/paper-sine.json");
    let o = run(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let o = run(&["compare", out.to_str().unwrap()]);
    let text = stdout(&o);
    assert_eq!(code(&o), 0, "{text}{}", stderr(&o));
    for published in [
        "0.1227", "1.8661", "1.9940", "2.0715", "2.0522", "1.6051", "2.0024", "2.1795", "2.1509",
    ] {
        assert!(text.contains(published), "{published} missing from\n{text}");
    }
    assert!(text.contains("within the tolerance"), "{text}");
}

#[test]
fn check_list_schema_and_modes_print_their_tables() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "inspect", 4, 3, 0.5);
    let s = study.to_str().unwrap();
    let o = run(&["check", s, "--calibration-runs", "4"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.contains("runs: 12"), "{text}");
    assert!(
        text.contains("speed_kmh") && text.contains("4 values from 30 to 90"),
        "{text}"
    );
    assert!(text.contains("estimated wall time"), "{text}");
    let o = run(&["list", s, "--limit", "5"]);
    let text = stdout(&o);
    assert_eq!(text.lines().count(), 7, "{text}");
    assert!(
        text.lines().next().unwrap().contains("road.amplitude_m"),
        "{text}"
    );
    assert!(text.contains("7 more runs"), "{text}");
    let o = run(&["schema"]);
    let schema: serde_json::Value = serde_json::from_slice(&o.stdout).expect("the schema is JSON");
    assert!(schema.is_object());
    let o = run(&["modes"]);
    assert_eq!(code(&o), 0);
    assert!(
        stdout(&o).contains("undamped") && stdout(&o).contains("damping_ratio"),
        "{}",
        stdout(&o)
    );
    // Overdamped roots are shown as such, never as "0.0000 Hz, damping ratio 1.0000"; the
    // wheel-hop and axle-tramp modes are named.
    let text = stdout(&o);
    assert!(!text.contains("0.0000         1.0000"), "{text}");
    assert_eq!(text.matches("overdamped  ").count(), 8, "{text}");
    for name in ["front axle hop", "rear axle tramp", "body pitch"] {
        assert!(text.contains(name), "{text}");
    }
    let o = run(&["--help"]);
    assert!(stdout(&o).contains("Exit codes"), "{}", stdout(&o));
}

/// The key-value metadata of a Parquet file.
fn kv_metadata(path: &Path) -> BTreeMap<String, String> {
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

fn is_png(path: &Path) -> bool {
    fs::read(path).is_ok_and(|b| b.len() > 1000 && b.starts_with(b"\x89PNG\r\n\x1a\n"))
}

#[test]
fn simulate_writes_the_time_series_and_plots_of_one_run_agreeing_with_its_summary_row() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "one", 2, 2, 1.5);
    let s = study.to_str().unwrap();
    let out = tmp.path().join("sim");
    let o = run(&[
        "simulate",
        s,
        "--run",
        "3",
        "--out",
        out.to_str().unwrap(),
        "--sample-dt",
        "0.002",
        "--wheels",
        "1,4",
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(stdout(&o).contains("front-left"), "{}", stdout(&o));
    for stem in ["reaction_forces", "body", "strokes"] {
        assert!(is_png(&out.join(format!("{stem}.png"))), "{stem}.png");
        let svg = fs::read_to_string(out.join(format!("{stem}.svg"))).unwrap();
        assert!(
            svg.starts_with("<svg") && svg.contains("time t [s]"),
            "{stem}.svg"
        );
    }
    let svg = fs::read_to_string(out.join("reaction_forces.svg")).unwrap();
    for text in [
        "wheel 1 (front-left)",
        "wheel 4 (rear-right)",
        "R_D1 [kN]",
        "at 90 km/h",
    ] {
        assert!(svg.contains(text), "reaction_forces.svg lacks `{text}`");
    }

    let path = out.join("timeseries.parquet");
    let batches = read_batches(&path);
    let b = &batches[0];
    let schema = b.schema();
    let names: Vec<&str> = schema.fields().iter().map(|f| f.name().as_str()).collect();
    for want in [
        "t_s",
        "z_b_m",
        "phi_b_rad",
        "psi_c2_rad",
        "z_b_m_per_s",
        "phi_b_rad_per_s",
        "z_b_m_per_s2",
        "psi_c2_rad_per_s2",
        "rbar_1_n",
        "r_d_4_n",
        "f_t_2_n",
        "stroke_3_m",
        "s_1",
        "s_4",
    ] {
        assert!(names.contains(&want), "missing column {want} in {names:?}");
    }
    let unit = |n: &str| schema.field_with_name(n).unwrap().metadata()["unit"].clone();
    assert_eq!(
        (unit("z_b_m"), unit("phi_b_rad_per_s"), unit("z_b_m_per_s2")),
        ("m".into(), "rad/s".into(), "m/s^2".into())
    );
    let rows: usize = batches.iter().map(|b| b.num_rows()).sum();
    assert_eq!(rows, 751, "1.5 s every 2 ms");
    let kv = kv_metadata(&path);
    let stamp: serde_json::Value = serde_json::from_str(&kv["ridesweep.run"]).unwrap();
    assert_eq!(stamp["run_id"], 3);
    let events: serde_json::Value = serde_json::from_str(&kv["ridesweep.events"]).unwrap();
    assert!(
        events.as_array().is_some_and(|e| !e.is_empty()),
        "run 3 lifts off"
    );

    // The same run in a sweep: the same T_LC, to rounding (the sampled run integrates the flat
    // lead-in that a sweep skips).
    let sweep = tmp.path().join("sweep");
    let o = run(&["run", s, "--out", sweep.to_str().unwrap(), "-q"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let t = read_table(&sweep);
    for j in 1..=4 {
        let Cell::F64(bits) = column(&t, &format!("t_lc_{j}_s")).nth(3).unwrap().clone() else {
            panic!("run 3 is ok");
        };
        let series = stamp["t_lc_s"][j - 1].as_f64().unwrap();
        let summary = f64::from_bits(bits);
        assert!(
            (summary - series).abs() <= 1e-9,
            "T_LC of wheel {j}: {summary} vs {series}"
        );
    }

    for (args, want) in [
        (vec!["--wheels", "0,5"], "invalid --wheels"),
        (vec!["--run", "99"], "99"),
        (vec!["--sample-dt", "10"], "sampling step"),
    ] {
        let mut all = vec!["simulate", s, "--out", out.to_str().unwrap()];
        all.extend(args);
        let o = run(&all);
        assert_eq!(code(&o), 2, "{all:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(want), "{all:?}: {}", stderr(&o));
    }
}

#[test]
fn a_sweep_writes_the_time_series_of_selected_runs_as_hive_partitions() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "ts", 3, 2, 1.0);
    let s = study.to_str().unwrap();
    let out = tmp.path().join("out");
    let d = out.to_str().unwrap();
    let sel = r#"{"runs": {"every": 2}, "sample_dt_s": 0.005}"#;
    let o = run(&[
        "run",
        s,
        "--out",
        d,
        "--rows-per-part",
        "2",
        "--time-series",
        sel,
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(
        stderr(&o).contains("time series of 3 runs"),
        "{}",
        stderr(&o)
    );
    let mut found: Vec<String> = fs::read_dir(out.join("timeseries"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    found.sort();
    assert_eq!(found, ["run_id=0", "run_id=2", "run_id=4"]);
    let part = out.join("timeseries/run_id=2/part-00000.parquet");
    let rows: usize = read_batches(&part).iter().map(|b| b.num_rows()).sum();
    assert_eq!(rows, 201);
    assert!(
        read_batches(&part)[0].column_by_name("run_id").is_none(),
        "the run id is in the path"
    );
    let before = fs::metadata(&part).unwrap().modified().unwrap();
    let o = run(&["run", s, "--out", d, "--resume", "--time-series", sel]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(stderr(&o).contains("3 already there"), "{}", stderr(&o));
    assert_eq!(fs::metadata(&part).unwrap().modified().unwrap(), before);

    // Sharded: each shard writes the series of its own parts.
    let sharded = tmp.path().join("sharded");
    for k in ["0/2", "1/2"] {
        let o = run(&[
            "run",
            s,
            "--out",
            sharded.to_str().unwrap(),
            "--rows-per-part",
            "2",
            "--shard",
            k,
            "--time-series",
            sel,
            "-q",
        ]);
        assert_eq!(code(&o), 0, "{}", stderr(&o));
    }
    for id in [0, 2, 4] {
        let a = read_batches(&out.join(format!("timeseries/run_id={id}/part-00000.parquet")));
        let b = read_batches(&sharded.join(format!("timeseries/run_id={id}/part-00000.parquet")));
        assert_eq!(a, b, "run {id}: sharded and unsharded series are equal");
    }

    for (sel, want) in [
        (
            r#"{"runs": [0, 6]}"#,
            "--time-series: time_series.runs[1]: run 6 does not exist",
        ),
        (r#"{"runs": {"every": 0}}"#, "time_series.runs.every"),
        (r#"{"run": [0]}"#, "time_series.run: unknown key"),
        ("[0", "--time-series: invalid JSON"),
    ] {
        let o = run(&[
            "run",
            s,
            "--out",
            tmp.path().join("bad").to_str().unwrap(),
            "--time-series",
            sel,
        ]);
        assert_eq!(code(&o), 2, "{sel}: {}", stderr(&o));
        assert!(stderr(&o).contains(want), "{sel}: {}", stderr(&o));
        assert!(!tmp.path().join("bad").exists(), "refused before running");
    }
}

#[test]
fn plot_and_report_draw_a_sweep_with_its_failures() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "rep", 3, 2, 1.0);
    let out = tmp.path().join("out");
    let d = out.to_str().unwrap();
    let o = run(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        d,
        "-q",
        "--inject-faults",
        "fail:1",
        "--time-series",
        r#"{"runs": [5]}"#,
    ]);
    assert_eq!(code(&o), 1, "{}", stderr(&o));
    let o = run(&["plot", d]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    for f in ["t_lc_curves", "t_lc_heatmap"] {
        assert!(is_png(&out.join(format!("plots/{f}.png"))), "{f}.png");
        assert!(stdout(&o).contains(&format!("{f}.svg")), "{}", stdout(&o));
    }
    let svg = fs::read_to_string(out.join("plots/t_lc_curves.svg")).unwrap();
    for text in [
        "wheel 3 (rear-left)",
        "speed [km/h]",
        "T_LC1 [s]",
        "road.amplitude_m = 0.02 m",
        "sine road",
    ] {
        assert!(svg.contains(text), "t_lc_curves.svg lacks `{text}`");
    }
    let o = run(&["report", d]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let html = fs::read_to_string(out.join("report/index.html")).unwrap();
    for text in [
        "<h1>rep</h1>",
        "injected failure in run 1",
        "Modal frequencies",
        "frequency [Hz]",
        "data:image/png;base64,",
        "../plots/t_lc_heatmap.svg",
        "Road reactions R_Dj of run 5",
        "longest loss of contact",
        "&quot;preset&quot;: &quot;gaz66&quot;",
    ] {
        assert!(html.contains(text), "the report lacks `{text}`");
    }
    assert!(
        !html.contains("http://") && !html.contains("https://"),
        "nothing fetched"
    );
    assert_eq!(
        html.matches("<img ").count(),
        3,
        "two sweep plots and one run"
    );

    let empty = tmp.path().join("empty");
    fs::create_dir_all(&empty).unwrap();
    for cmd in ["plot", "report"] {
        let o = run(&[cmd, empty.to_str().unwrap()]);
        assert_eq!(code(&o), 2, "{cmd}: {}", stderr(&o));
        assert!(stderr(&o).contains("no summary parts"), "{}", stderr(&o));
    }
}

#[test]
fn plot_and_report_draw_critical_speed_curves_of_a_search_only_study() {
    let tmp = tempfile::tempdir().unwrap();
    let study = tmp.path().join("crit.json");
    fs::write(
        &study,
        r#"{ "name": "crit", "vehicle": { "preset": "gaz66" },
             "road": { "kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.2 },
             "speed_kmh": 60, "t_max_s": 1.5,
             "sweep": [ { "critical_speed": { "speed_kmh": [20, 90], "tolerance_kmh": 2, "scan_points": 5 },
                          "grid": { "road.amplitude_m": [0.05, 0.08] } } ] }"#,
    )
    .unwrap();
    let out = tmp.path().join("out");
    let d = out.to_str().unwrap();
    let o = run(&["run", study.to_str().unwrap(), "--out", d, "-q"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let o = run(&["plot", d]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(is_png(&out.join("plots/critical_speed.png")));
    let svg = fs::read_to_string(out.join("plots/critical_speed.svg")).unwrap();
    for text in [
        "critical speed, wheel 1 [km/h]",
        "road.amplitude_m [m]",
        "wheel 4 (rear-right)",
    ] {
        assert!(svg.contains(text), "critical_speed.svg lacks `{text}`");
    }
    let o = run(&["report", d]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let html = fs::read_to_string(out.join("report/index.html")).unwrap();
    assert!(
        html.contains("Critical-speed searches: 2 combinations"),
        "{html}"
    );
    assert!(html.contains("Vehicle of the first critical-speed search"));
}

// ---------------------------------------------------------------------------------------------
// Issue 9: never mix, never lose (axis order in the hash, commits by time, signals, shard lock,
// --force, read-only directories).
// ---------------------------------------------------------------------------------------------

/// The issue's study A (speed, then amplitude) or B (the same axes in the other order).
fn ab_study(dir: &Path, name: &str, speed_first: bool, description: &str) -> PathBuf {
    let speed = r#""speed_kmh": {"linspace": [40, 90, 10]}"#;
    let amp = r#""road.amplitude_m": [0.03, 0.05, 0.065, 0.08]"#;
    let (a, b) = if speed_first {
        (speed, amp)
    } else {
        (amp, speed)
    };
    let path = dir.join(format!("{name}.json"));
    fs::write(
        &path,
        format!(
            r#"{{"name": "ab", "description": "{description}", "vehicle": {{"preset": "gaz66"}},
  "road": {{"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.2}},
  "speed_kmh": 60, "t_max_s": 0.3,
  "sweep": [{{"grid": {{{a}, {b}}}}}]}}"#
        ),
    )
    .unwrap();
    path
}

#[test]
fn resume_with_the_grid_axes_in_another_order_is_refused_naming_the_order() {
    let tmp = tempfile::tempdir().unwrap();
    let a = ab_study(tmp.path(), "a", true, "first");
    let b = ab_study(tmp.path(), "b", false, "first");
    let out = tmp.path().join("out");
    let o = out.to_str().unwrap();
    let r = run(&[
        "run",
        a.to_str().unwrap(),
        "--out",
        o,
        "--quiet",
        "--rows-per-part",
        "10",
        "--shard",
        "0/2",
    ]);
    assert_eq!(code(&r), 0, "{}", stderr(&r));
    let r = run(&[
        "run",
        b.to_str().unwrap(),
        "--out",
        o,
        "--quiet",
        "--resume",
    ]);
    assert_eq!(code(&r), 3, "{}", stderr(&r));
    assert!(
        stderr(&r).contains(
            "grid axis order changed in sweep[0]: was [speed_kmh, road.amplitude_m], now [road.amplitude_m, speed_kmh]"
        ),
        "{}",
        stderr(&r)
    );
    // The stored study keeps the file order: in the manifest and in the Parquet metadata.
    let m = fs::read_to_string(out.join("manifest-shard-0-of-2.json")).unwrap();
    let (s, amp) = (
        m.find("\"speed_kmh\": {").unwrap(),
        m.find("\"road.amplitude_m\": [").unwrap(),
    );
    assert!(s < amp, "{m}");
    let kv = kv_metadata(&parts(&out)[0]);
    let doc = &kv["ridesweep.study"];
    assert!(doc.find("\"speed_kmh\":{").unwrap() < doc.find("\"road.amplitude_m\":[").unwrap());
    // Editing the description is no change of the study: resume goes on.
    let a2 = ab_study(tmp.path(), "a2", true, "edited");
    let r = run(&[
        "run",
        a2.to_str().unwrap(),
        "--out",
        o,
        "--quiet",
        "--resume",
        "--shard",
        "1/2",
    ]);
    assert_eq!(code(&r), 0, "{}", stderr(&r));
    // 40 rows of 40 distinct points, speed the outer loop as in A.
    let t = read_table(&out);
    assert_eq!(t.rows.len(), 40);
    let points: std::collections::BTreeSet<_> = t
        .rows
        .values()
        .map(|r| (r[1].clone(), r[2].clone()))
        .collect();
    assert_eq!(points.len(), 40);
    assert_eq!(t.fields[1], "speed_kmh:Float64");
    assert_eq!(t.rows[&1][1], Cell::F64(40f64.to_bits()));
    assert_eq!(t.rows[&1][2], Cell::F64(0.05f64.to_bits()));
}

/// Starts a slow run (50 ms a run on one thread, parts of 5 runs) of `study` into `out`.
fn slow_run(study: &Path, out: &Path, extra: &[&str]) -> std::process::Child {
    ridesweep()
        .args([
            "run",
            study.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args(["--rows-per-part", "5", "--threads", "1", "-q"])
        .args(["--inject-faults", "delay_ms:50"])
        .args(extra)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Waits until `out/summary` holds at least `n` committed parts.
fn wait_for_parts(out: &Path, n: usize) {
    let start = Instant::now();
    while parts(out).len() < n {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no parts appeared"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn files_named_tmp(out: &Path) -> Vec<PathBuf> {
    let mut found = Vec::new();
    for d in [out.to_owned(), out.join("summary")] {
        for e in fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.to_string_lossy().ends_with(".tmp") {
                found.push(p);
            }
        }
    }
    found
}

#[test]
fn sigint_and_sigterm_commit_finished_parts_and_print_the_resume_command() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "sig", 8, 5, 0.3); // 40 runs, 2 s
    let reference = tmp.path().join("reference");
    let r = run(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        reference.to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(code(&r), 0, "{}", stderr(&r));
    for (signal, exit) in [("TERM", 143), ("INT", 130)] {
        let out = tmp.path().join(format!("out-{signal}"));
        let child = slow_run(&study, &out, &[]);
        wait_for_parts(&out, 1);
        let sent = Instant::now();
        let k = Command::new("kill")
            .args([format!("-{signal}"), child.id().to_string()])
            .status()
            .unwrap();
        assert!(k.success());
        let o = child.wait_with_output().unwrap();
        let waited = sent.elapsed();
        assert_eq!(o.status.code(), Some(exit), "{}", stderr(&o));
        assert!(waited < Duration::from_secs(3), "took {waited:?} to stop");
        let e = stderr(&o);
        assert!(e.contains(&format!("stopped by SIG{signal}")), "{e}");
        assert!(e.contains("--resume"), "{e}");
        assert!(files_named_tmp(&out).is_empty());
        // The manifest lists exactly the parts on disk, and the share is not complete.
        let m = manifest(&out, "manifest.json");
        let on_disk = parts(&out).len();
        assert_eq!(m["parts"].as_array().unwrap().len(), on_disk);
        assert!(on_disk < 8 && !m["complete"].as_bool().unwrap());
        let r = run(&[
            "run",
            study.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "-q",
            "--resume",
        ]);
        assert_eq!(code(&r), 0, "{}", stderr(&r));
        assert_eq!(read_table(&out), read_table(&reference));
    }
}

#[test]
fn a_second_writer_of_a_shard_is_refused_naming_the_holder_and_a_killed_one_blocks_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "lock", 8, 5, 0.3);
    let out = tmp.path().join("out");
    let o = out.to_str().unwrap();
    let mut first = slow_run(&study, &out, &["--shard", "0/2"]);
    wait_for_parts(&out, 1);
    let second = run(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        o,
        "-q",
        "--shard",
        "0/2",
        "--resume",
    ]);
    assert_eq!(code(&second), 3, "{}", stderr(&second));
    let e = stderr(&second);
    assert!(
        e.contains(&format!("pid {}", first.id())) && e.contains(".lock-shard-0-of-2"),
        "{e}"
    );
    // The other shard is free meanwhile.
    let other = run(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        o,
        "-q",
        "--shard",
        "1/2",
    ]);
    assert_eq!(code(&other), 0, "{}", stderr(&other));
    first.kill().unwrap(); // SIGKILL: the kernel releases the lock
    first.wait().unwrap();
    let again = run(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        o,
        "-q",
        "--shard",
        "0/2",
        "--resume",
    ]);
    assert_eq!(code(&again), 0, "{}", stderr(&again));
    assert_eq!(read_table(&out).rows.len(), 40);
}

#[test]
fn a_finished_resume_rewrites_nothing() {
    use std::os::unix::fs::MetadataExt;
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "done", 3, 2, 0.3);
    let out = tmp.path().join("out");
    let args = [
        "run",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-q",
        "--rows-per-part",
        "2",
    ];
    assert_eq!(code(&run(&args)), 0);
    let before = fs::metadata(out.join("manifest.json")).unwrap();
    let text = fs::read_to_string(out.join("manifest.json")).unwrap();
    std::thread::sleep(Duration::from_millis(1100)); // a rewrite would change `updated_utc`
    let r = run(&[&args[..], &["--resume"]].concat());
    assert_eq!(code(&r), 0, "{}", stderr(&r));
    let after = fs::metadata(out.join("manifest.json")).unwrap();
    assert_eq!(
        (before.ino(), before.mtime_nsec()),
        (after.ino(), after.mtime_nsec())
    );
    assert_eq!(fs::read_to_string(out.join("manifest.json")).unwrap(), text);
}

#[test]
fn analyze_refuses_a_design_with_failed_runs_and_reads_a_morris_design() {
    let tmp = tempfile::tempdir().unwrap();
    let study = repo().join("studies/morris.json");
    let out = tmp.path().join("m");
    let o = run(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--inject-faults",
        "fail:3",
    ]);
    assert_eq!(code(&o), 1, "{}", stderr(&o));
    let o = run(&["analyze", out.to_str().unwrap()]);
    assert_eq!(code(&o), 3, "{}", stderr(&o));
    assert!(
        stderr(&o).contains("1 run(s) of the design failed (run_id 3)"),
        "{}",
        stderr(&o)
    );
    let good = tmp.path().join("g");
    let o = run(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        good.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let o = run(&[
        "analyze",
        good.to_str().unwrap(),
        "--outputs",
        "t_lc_1_s",
        "--resamples",
        "50",
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(
        stdout(&o).contains("morris statistics, 40 trajectories"),
        "{}",
        stdout(&o)
    );
    let t = read_batches(&good.join("sensitivity/morris.parquet"));
    assert_eq!(t.iter().map(|b| b.num_rows()).sum::<usize>(), 8);
}

/// Runs `ridesweep args` and kills it after `limit`: `None` when it had to be killed.
fn run_within(args: &[&str], limit: Duration) -> Option<Output> {
    let mut child = ridesweep()
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("ridesweep starts");
    let start = Instant::now();
    while child.try_wait().expect("wait").is_none() {
        if start.elapsed() > limit {
            child.kill().ok();
            child.wait().ok();
            return None;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    Some(child.wait_with_output().expect("output"))
}

#[test]
fn extreme_values_are_refused_quickly_and_a_day_long_run_is_estimated_from_a_short_one() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, text: String| {
        let p = dir.path().join(name);
        fs::write(&p, text).unwrap();
        p
    };
    let sine = |t_max: &str| {
        format!(
            r#"{{"name": "x", "vehicle": {{"preset": "gaz66"}},
            "road": {{"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.5}},
            "speed_kmh": 60, "t_max_s": {t_max}}}"#
        )
    };
    let pulse = r#"{"name": "x", "vehicle": {"preset": "gaz66"},
        "road": {"kind": "parabolic_pulse", "amplitude_m": 0.05, "wavelength_m": 0.6, "start_s": 0.5},
        "speed_kmh": 30, "t_max_s": 1e308}"#;
    let iso = r#"{"name": "x", "vehicle": {"preset": "gaz66"},
        "road": {"kind": "iso8608", "class": "C", "tracks": "correlated", "start_s": 0.2},
        "speed_kmh": 1e20, "t_max_s": 5}"#;
    let out = dir.path().join("out");
    for (path, key, want) in [
        (
            write("sine.json", sine("1e20")),
            "t_max_s",
            "at most 86400 s",
        ),
        (
            write("pulse.json", pulse.into()),
            "t_max_s",
            "at most 86400 s",
        ),
        (
            write("iso.json", iso.into()),
            "speed_kmh",
            "at most 500 km/h",
        ),
    ] {
        let p = path.to_str().unwrap();
        for args in [
            vec!["check", p],
            vec!["run", p, "--out", out.to_str().unwrap(), "--quiet"],
        ] {
            // They used to hang (t_max_s) or panic in every run (speed on a random road).
            let o = run_within(&args, Duration::from_secs(30))
                .unwrap_or_else(|| panic!("{args:?} did not finish in 30 s"));
            let err = stderr(&o);
            assert_eq!(code(&o), 2, "{args:?}: {err}");
            assert!(err.contains(key) && err.contains(want), "{err}");
            assert!(!err.contains("panicked"), "{err}");
        }
    }
    // A day of simulated time is legal: check times a short stretch of it and scales it up.
    // (A small amplitude: at 0.065 m the wheels lift every cycle and a day-long run would
    // rightly fail at the solver's event limit, which a calibration on a fast machine reaches.)
    let day = write(
        "day.json",
        sine("86400").replace(r#""amplitude_m": 0.065"#, r#""amplitude_m": 0.01"#),
    );
    let o = run_within(&["check", day.to_str().unwrap()], Duration::from_secs(60))
        .expect("check of a day-long run answers without simulating the day");
    let text = stdout(&o);
    assert_eq!(code(&o), 0, "{text} {}", stderr(&o));
    assert!(text.contains("% of t_max_s and scaled"), "{text}");
    assert!(text.contains("warning: t_max_s"), "{text}");
    // A calibration run that fails makes check exit 1, naming the run and why.
    let failing = write(
        "failing.json",
        sine("1").replace(r#""gaz66"}"#, r#""gaz66", "m_c1": 1e-9}"#),
    );
    let o = run(&["check", failing.to_str().unwrap()]);
    assert_eq!(code(&o), 1, "{}", stdout(&o));
    assert!(
        stdout(&o).contains("calibration run 0 failed"),
        "{}",
        stdout(&o)
    );
    // A study file that does not exist is an I/O error.
    let o = run(&["check", dir.path().join("missing.json").to_str().unwrap()]);
    assert_eq!(code(&o), 4, "{}", stderr(&o));
}

#[test]
fn an_enveloped_kerb_runs_as_a_ramp_over_the_contact_length_and_bad_lengths_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let write = |name: &str, road: &str, extra: &str| {
        let path = tmp.path().join(format!("{name}.json"));
        let text = format!(
            r#"{{"name": "{name}", "vehicle": {{"preset": "gaz66"}}, "road": {road},
                "speed_kmh": 30, "t_max_s": 2.0{extra}}}"#
        );
        fs::write(&path, text).unwrap();
        path
    };
    let kerb = write(
        "kerb",
        r#"{"kind": "step", "height_m": 0.1, "start_m": 5.0}"#,
        r#", "tyre": {"envelope": "moving_average", "length_m": 0.3},
           "sweep": [{"grid": {"tyre.length_m": [0.3]}}]"#,
    );
    let ramp = write(
        "ramp",
        r#"{"kind": "ramp", "height_m": 0.1, "length_m": 0.3, "start_m": 4.85}"#,
        "",
    );
    let table = |study: &Path| {
        let out = tmp.path().join(study.file_stem().unwrap()).join("out");
        let o = run(&[
            "run",
            study.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code(&o), 0, "{}", stderr(&o));
        read_table(&out)
    };
    let (k, r) = (table(&kerb), table(&ramp));
    assert_eq!(
        column(&k, "tyre.length_m").next(),
        Some(&Cell::F64(0.3f64.to_bits()))
    );
    for name in [
        "t_lc_1_s",
        "t_lc_3_s",
        "dyn_load_max_1_n",
        "dyn_load_max_3_n",
    ] {
        let (a, b) = match (column(&k, name).next(), column(&r, name).next()) {
            (Some(Cell::F64(a)), Some(Cell::F64(b))) => (f64::from_bits(*a), f64::from_bits(*b)),
            other => panic!("{name}: {other:?}"),
        };
        assert!(
            (a - b).abs() <= 1e-6 * b.abs().max(1.0),
            "{name}: {a} vs {b}"
        );
    }
    let bad = write(
        "bad",
        r#"{"kind": "step", "height_m": 0.1, "start_m": 5.0}"#,
        r#", "tyre": {"envelope": "moving_average", "length_m": 2}"#,
    );
    let o = run(&["check", bad.to_str().unwrap()]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    assert!(
        stderr(&o).contains("tyre.length_m") && stderr(&o).contains("at most 1 m"),
        "{}",
        stderr(&o)
    );
}

/// The summary files of `out` that are pieces of parts (`part-NNNNN-r...-n....parquet`).
fn pieces(out: &Path) -> Vec<PathBuf> {
    parts(out)
        .into_iter()
        .filter(|p| p.file_name().unwrap().to_string_lossy().contains("-r"))
        .collect()
}

/// Starts a slow run of `study` into `out` at the default part size (one part of all runs):
/// 50 ms a run on one thread.
fn slow_default_run(study: &Path, out: &Path, extra: &[&str]) -> std::process::Child {
    ridesweep()
        .args([
            "run",
            study.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args(["--threads", "1", "-q", "--inject-faults", "delay_ms:50"])
        .args(extra)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// The committed rows of `out` are rows of `reference`, bit for bit; returns how many.
fn committed_rows_match(out: &Path, reference: &Table) -> usize {
    let t = read_table(out);
    assert_eq!(t.fields, reference.fields);
    for (id, row) in &t.rows {
        assert_eq!(Some(row), reference.rows.get(id), "run {id}");
    }
    t.rows.len()
}

#[test]
fn a_kill_9_keeps_the_runs_committed_by_time_and_resume_computes_only_the_missing_ones() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "timed", 10, 8, 0.3); // 80 runs, 4 s at 50 ms a run
    let reference = tmp.path().join("reference");
    let r = run(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        reference.to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(code(&r), 0, "{}", stderr(&r));
    let reference = read_table(&reference);
    let out = tmp.path().join("out");
    let mut child = slow_default_run(&study, &out, &["--commit-every-s", "1"]);
    let start = Instant::now();
    while pieces(&out).is_empty() {
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "no piece was committed by time"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    // Nothing but pieces of part 0: the part of 80 runs was never complete.
    assert!(parts(&out).iter().all(|p| pieces(&out).contains(p)));
    let kept = committed_rows_match(&out, &reference);
    assert!(kept > 0 && kept < 80, "{kept} runs kept");
    let st = run(&["status", out.to_str().unwrap()]);
    let text = stdout(&st);
    assert!(
        text.contains(&format!("done {kept} ")) && text.contains(&format!("missing {}", 80 - kept)),
        "{text}"
    );
    assert!(text.contains("piece"), "{text}");
    let r = run(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--resume",
    ]);
    assert_eq!(code(&r), 0, "{}", stderr(&r));
    assert!(
        stderr(&r).contains(&format!("resuming: {kept} runs already committed")),
        "{}",
        stderr(&r)
    );
    assert!(
        stderr(&r).contains(&format!("computed {} in", 80 - kept)),
        "{}",
        stderr(&r)
    );
    // Every column, every run once, bit for bit; the pieces compacted into one part.
    assert_eq!(read_table(&out), reference);
    assert_eq!(
        parts(&out),
        vec![out.join("summary").join("part-00000.parquet")]
    );
    let m = manifest(&out, "manifest.json");
    assert_eq!(m["parts"].as_array().unwrap().len(), 1);
    assert_eq!(m["runs"]["done"], 80);
    assert!(m["complete"].as_bool().unwrap());
}

#[test]
fn sigint_commits_the_finished_runs_of_the_part_under_way() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "partial", 10, 8, 0.3); // 80 runs, one part
    let reference = tmp.path().join("reference");
    let r = run(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        reference.to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(code(&r), 0, "{}", stderr(&r));
    let reference = read_table(&reference);
    let out = tmp.path().join("out");
    let child = slow_default_run(&study, &out, &[]);
    // The manifest is written before the first run starts; then a few chunks of runs finish.
    let start = Instant::now();
    while !out.join("manifest.json").exists() {
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "the run did not start"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(Duration::from_millis(800));
    let sent = Instant::now();
    let k = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(k.success());
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    assert!(sent.elapsed() < Duration::from_secs(3));
    assert!(files_named_tmp(&out).is_empty());
    let kept = committed_rows_match(&out, &reference);
    assert!(kept > 0 && kept < 80, "{kept} runs kept");
    assert!(
        stderr(&o).contains(&format!("{kept} of 80 runs committed")),
        "{}",
        stderr(&o)
    );
    let m = manifest(&out, "manifest.json");
    assert_eq!(m["runs"]["done"], kept);
    assert_eq!(m["parts"].as_array().unwrap().len(), pieces(&out).len());
    let r = run(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-q",
        "--resume",
    ]);
    assert_eq!(code(&r), 0, "{}", stderr(&r));
    assert_eq!(read_table(&out), reference);
}

fn names_in(dir: &Path) -> Vec<String> {
    let mut n: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    n.sort();
    n
}

#[test]
fn force_removes_everything_the_program_wrote_and_nothing_else() {
    let tmp = tempfile::tempdir().unwrap();
    let old = grid_study(tmp.path(), "old", 3, 2, 0.5);
    let new = grid_study(tmp.path(), "new", 2, 2, 0.3);
    let out = tmp.path().join("out");
    let d = out.to_str().unwrap();
    let o = run(&[
        "run",
        old.to_str().unwrap(),
        "--out",
        d,
        "-q",
        "--rows-per-part",
        "2",
        "--time-series",
        r#"{"runs": [5]}"#,
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    for cmd in ["plot", "report"] {
        let o = run(&[cmd, d]);
        assert_eq!(code(&o), 0, "{cmd}: {}", stderr(&o));
    }
    // What other commands write (solver audit, sensitivity indices), a free lock of a shard,
    // and the user's own files.
    for sub in ["audit", "sensitivity", "critical"] {
        fs::create_dir_all(out.join(sub)).unwrap();
        fs::write(out.join(sub).join("part-00000.parquet"), "old").unwrap();
    }
    fs::write(out.join(".lock-shard-1-of-2"), "pid 1\n").unwrap();
    fs::write(out.join("notes.txt"), "my notes").unwrap();
    fs::create_dir_all(out.join("mine")).unwrap();
    fs::write(out.join("mine/keep.csv"), "1,2").unwrap();
    assert!(names_in(&out).contains(&"timeseries".to_owned()));
    let o = run(&["run", new.to_str().unwrap(), "--out", d, "-q", "--force"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert_eq!(
        names_in(&out),
        [
            ".lock-shard-0-of-1",
            "manifest.json",
            "mine",
            "notes.txt",
            "summary"
        ]
    );
    assert_eq!(names_in(&out.join("summary")), ["part-00000.parquet"]);
    assert_eq!(read_table(&out).rows.len(), 4);
    assert_eq!(
        fs::read_to_string(out.join("notes.txt")).unwrap(),
        "my notes"
    );
    assert_eq!(
        fs::read_to_string(out.join("mine/keep.csv")).unwrap(),
        "1,2"
    );
}

#[test]
fn io_errors_name_the_operation_and_the_path() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "io", 2, 2, 0.3);
    let file = tmp.path().join("a-file");
    fs::write(&file, "not a directory").unwrap();
    let out = file.join("out");
    let o = run(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(code(&o), 4, "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains(&format!(
            "could not create the output directory {}",
            out.display()
        )) && e.contains("Not a directory"),
        "{e}"
    );
}

// ---------------------------------------------------------------------------------------------
// Centered parameter studies and the sensitivity figures (issue 10)

/// A column of doubles from a table's batches.
fn f64_column(batches: &[RecordBatch], name: &str) -> Vec<Option<f64>> {
    batches
        .iter()
        .flat_map(|b| {
            let c = b
                .column_by_name(name)
                .unwrap_or_else(|| panic!("no column {name}"))
                .as_primitive::<Float64Type>()
                .clone();
            (0..c.len())
                .map(|i| (!c.is_null(i)).then(|| c.value(i)))
                .collect::<Vec<_>>()
        })
        .collect()
}

/// A column of strings from a table's batches.
fn str_column(batches: &[RecordBatch], name: &str) -> Vec<String> {
    batches
        .iter()
        .flat_map(|b| {
            let c = b.column_by_name(name).unwrap().as_string::<i32>().clone();
            (0..c.len())
                .map(|i| c.value(i).to_owned())
                .collect::<Vec<_>>()
        })
        .collect()
}

#[test]
fn centered_study_runs_and_analyze_gives_the_slopes_of_its_summary() {
    let tmp = tempfile::tempdir().unwrap();
    let study = repo().join("studies/centered.json");
    let out = tmp.path().join("c");
    let o = run(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    // 1 + 2 steps D runs, the centre first, then each parameter in increasing value.
    let t = read_table(&out);
    assert_eq!(t.rows.len(), 1 + 2 * 3 * 4);
    let speeds: Vec<f64> = column(&t, "speed_kmh")
        .map(|c| match c {
            Cell::F64(bits) => f64::from_bits(*bits),
            other => panic!("{other:?}"),
        })
        .collect();
    let expect = [60.0, 42.0, 48.0, 54.0, 66.0, 72.0, 78.0];
    for (got, want) in speeds.iter().zip(expect) {
        assert!((got - want).abs() < 1e-9, "{speeds:?}");
    }
    assert!(speeds[7..].iter().all(|&s| (s - 60.0).abs() < 1e-12));
    let o = run(&[
        "analyze",
        out.to_str().unwrap(),
        "--outputs",
        "dyn_load_rms_1_n",
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(
        stdout(&o).contains("centered parameter study, 3 step(s) each side"),
        "{}",
        stdout(&o)
    );
    let c = read_batches(&out.join("sensitivity/centered.parquet"));
    assert_eq!(
        str_column(&c, "parameter"),
        ["speed_kmh", "vehicle.k_tf", "vehicle.c_tf", "vehicle.m_b"]
    );
    // The slope of speed from the summary rows themselves: runs 3 (54 km/h) and 4 (66 km/h).
    let y: Vec<f64> = column(&t, "dyn_load_rms_1_n")
        .map(|c| match c {
            Cell::F64(bits) => f64::from_bits(*bits),
            other => panic!("{other:?}"),
        })
        .collect();
    let slope = f64_column(&c, "slope");
    let want = (y[4] - y[3]) / 12.0;
    assert!(
        (slope[0].unwrap() - want).abs() <= 1e-12 * want.abs(),
        "{slope:?} {want}"
    );
    let minus = f64_column(&c, "slope_minus")[0].unwrap();
    assert!((minus - (y[0] - y[3]) / 6.0).abs() <= 1e-9 * minus.abs().max(1e-9));
    let e = f64_column(&c, "elasticity")[0].unwrap();
    assert!((e - want * 60.0 / y[0]).abs() < 1e-12 * e.abs().max(1.0));
    // The report draws the elasticities in its sensitivity section.
    let o = run(&["report", out.to_str().unwrap()]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(out.join("plots/centered.png").is_file());
    let html = std::fs::read_to_string(out.join("report/index.html")).unwrap();
    assert!(html.contains("<section id=\"sensitivity\">"));
}

#[test]
fn centered_blocks_with_a_zero_centre_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let base = std::fs::read_to_string(repo().join("studies/centered.json")).unwrap();
    let zero = base.replace("\"vehicle.c_tf\": 1500", "\"vehicle.c_tf\": 0");
    let path = tmp.path().join("zero.json");
    std::fs::write(&path, zero).unwrap();
    let o = run(&["check", path.to_str().unwrap()]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    assert!(
        stderr(&o).contains("sweep[0].centered.center.vehicle.c_tf")
            && stderr(&o).contains("has no relative step"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn plot_draws_the_sobol_and_morris_figures_from_sensitivity() {
    let tmp = tempfile::tempdir().unwrap();
    let study = repo().join("studies/morris.json");
    let out = tmp.path().join("m");
    let o = run(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let o = run(&["plot", out.to_str().unwrap()]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(
        !out.join("plots/morris.png").exists(),
        "no sensitivity/ yet"
    );
    let o = run(&["analyze", out.to_str().unwrap(), "--resamples", "50"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let o = run(&["plot", out.to_str().unwrap()]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(stdout(&o).contains("morris.png"), "{}", stdout(&o));
    for f in ["morris.png", "morris.svg"] {
        assert!(std::fs::metadata(out.join("plots").join(f)).unwrap().len() > 1000);
    }
    let svg = std::fs::read_to_string(out.join("plots/morris.svg")).unwrap();
    assert!(
        svg.contains("k_tf") && svg.contains("sigma"),
        "labels in the figure"
    );
}

// ---- the solver audit (issue 8): run --audit N, check --audit N ----

/// `(run_id, [t_lc_1_s .. t_lc_4_s], solver_events)` of every row of the part files of `dir`.
fn audit_columns(dir: &Path) -> BTreeMap<u64, ([f64; 4], u64)> {
    let mut out = BTreeMap::new();
    let mut files: Vec<PathBuf> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "parquet"))
        .collect();
    files.sort();
    for f in files {
        for b in read_batches(&f) {
            let ids = b
                .column_by_name("run_id")
                .unwrap()
                .as_primitive::<UInt64Type>();
            let ev = b
                .column_by_name("solver_events")
                .unwrap()
                .as_primitive::<UInt64Type>();
            let t: Vec<_> = (1..=4)
                .map(|j| {
                    b.column_by_name(&format!("t_lc_{j}_s"))
                        .unwrap()
                        .as_primitive::<Float64Type>()
                        .clone()
                })
                .collect();
            for i in 0..b.num_rows() {
                let tl = [t[0].value(i), t[1].value(i), t[2].value(i), t[3].value(i)];
                out.insert(ids.value(i), (tl, ev.value(i)));
            }
        }
    }
    out
}

#[test]
fn run_audit_reruns_chosen_runs_tightly_and_records_the_worst_error() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "audit", 3, 3, 0.6);
    let out = tmp.path().join("out");
    let (s, o) = (study.to_str().unwrap(), out.to_str().unwrap());
    let args = [
        "run",
        s,
        "--out",
        o,
        "--rows-per-part",
        "4",
        "--threads",
        "2",
    ];
    let r = run(&[&args[..], &["--audit", "5"][..]].concat());
    assert_eq!(code(&r), 0, "{}", stderr(&r));
    let summary = audit_columns(&out.join("summary"));
    let audit = audit_columns(&out.join("audit"));
    assert_eq!((summary.len(), audit.len()), (9, 5));
    // The run with the most contact events is audited.
    let most = summary
        .iter()
        .max_by_key(|(id, v)| (v.1, std::cmp::Reverse(**id)))
        .unwrap();
    assert!(audit.contains_key(most.0), "{:?}", audit.keys());
    // The manifest's figure is the worst wheel difference between the two tables.
    let (mut worst, mut worst_id) = (-1.0f64, 0);
    for (id, (t, _)) in &audit {
        let e = t
            .iter()
            .zip(&summary[id].0)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        if e > worst {
            (worst, worst_id) = (e, *id);
        }
    }
    let manifest = || -> serde_json::Value {
        serde_json::from_str(&fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap()
    };
    let m = manifest();
    assert_eq!(m["audit"]["runs"], 5);
    assert_eq!(m["audit"]["worst_t_lc_error_s"].as_f64(), Some(worst));
    assert_eq!(m["audit"]["worst_run_id"].as_u64(), Some(worst_id));
    assert!(worst < 1e-6, "worst {worst}");
    assert!(
        stderr(&r).contains("audit: 5 runs, worst T_LC error"),
        "{}",
        stderr(&r)
    );
    // The same schema as the summary.
    let schema = |p: &Path| read_batches(p)[0].schema();
    let first_audit = fs::read_dir(out.join("audit"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|e| e == "parquet"))
        .unwrap();
    assert_eq!(schema(&first_audit), schema(&parts(&out)[0]));
    // A resume keeps the audit, with or without --audit.
    let before: Vec<(PathBuf, Vec<u8>)> = fs::read_dir(out.join("audit"))
        .unwrap()
        .map(|e| {
            let p = e.unwrap().path();
            let b = fs::read(&p).unwrap();
            (p, b)
        })
        .collect();
    for extra in [&["--resume", "--audit", "5"][..], &["--resume"][..]] {
        let r = run(&[&args[..], extra].concat());
        assert_eq!(code(&r), 0, "{}", stderr(&r));
        for (p, b) in &before {
            assert_eq!(&fs::read(p).unwrap(), b, "{} kept", p.display());
        }
        assert_eq!(manifest()["audit"], m["audit"]);
    }
}

#[test]
fn check_audit_prints_the_worst_error_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "check-audit", 3, 3, 0.6);
    let r = ridesweep()
        .current_dir(tmp.path())
        .args(["check", study.to_str().unwrap(), "--audit", "3"])
        .output()
        .unwrap();
    assert_eq!(code(&r), 0, "{}", stderr(&r));
    let text = stdout(&r);
    let line = text
        .lines()
        .find(|l| l.starts_with("audit: 3 runs at a tight setting: worst T_LC error "))
        .unwrap_or_else(|| panic!("{text}"));
    let e: f64 = line
        .split("error ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(e < 1e-6, "{line}");
    assert_eq!(
        fs::read_dir(tmp.path()).unwrap().count(),
        1,
        "only the study file"
    );
}

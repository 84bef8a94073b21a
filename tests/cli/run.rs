//! `run`: the contracted table, determinism over threads and shards, failed rows, refusals and
//! I/O errors.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

use crate::common::*;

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
fn output_directory_conflicts_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let (study, out) = swept_once(tmp.path());
    let (s, d) = (study.to_str().unwrap(), out.to_str().unwrap());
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

/// A directory whose study is the same document but whose hash differs, as a sweep started by
/// a ridesweep of another results revision leaves it (the revision is part of the hash): the
/// rows of two solvers are never resumed into one table, and the message says why.
#[test]
fn results_of_another_solver_revision_are_not_resumed() {
    let tmp = tempfile::tempdir().unwrap();
    let (study, out) = swept_once(tmp.path());
    let (s, d) = (study.to_str().unwrap(), out.to_str().unwrap());
    let before = read_table(&out);
    let path = out.join("manifest.json");
    let mut m: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(&path).unwrap()).unwrap();
    m["study"]["hash"] = serde_json::Value::String("0".repeat(64));
    fs::write(&path, serde_json::to_string_pretty(&m).unwrap()).unwrap();
    let o = run(&["run", s, "--out", d, "--resume", "-q"]);
    assert_eq!(code(&o), 3, "{}", stderr(&o));
    assert!(
        stderr(&o).contains("another revision of the solver")
            && stderr(&o).contains(&format!(
                "results revision {}",
                ridesweep_core::RESULTS_REVISION
            ))
            && stderr(&o).contains("--force"),
        "{}",
        stderr(&o)
    );
    assert_eq!(read_table(&out), before, "nothing is touched");
    // Without --resume the conflict names the same cause.
    let o = run(&["run", s, "--out", d, "-q"]);
    assert_eq!(code(&o), 3, "{}", stderr(&o));
    assert!(
        stderr(&o).contains("another revision of the solver"),
        "{}",
        stderr(&o)
    );
    let o = run(&["run", s, "--out", d, "--force", "-q"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert_eq!(read_table(&out), before);
}

/// The 3 x 2 grid study `mine` in `dir`, run once into `dir/out`: (study file, output).
fn swept_once(dir: &Path) -> (PathBuf, PathBuf) {
    let study = grid_study(dir, "mine", 3, 2, 1.0);
    let out = dir.join("out");
    let o = run(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    (study, out)
}

/// A measured road in a Parquet file written with the defaults of pandas or pyarrow (snappy),
/// or with gzip or LZ4, was refused ("Disabled feature at compile time: snap"; a reported
/// defect): every common codec is read, and gives the profile of the uncompressed file.
#[test]
fn measured_parquet_files_of_every_common_codec_are_read() {
    use std::sync::Arc;

    use arrow_array::{ArrayRef, Float64Array, RecordBatch};
    use parquet::arrow::ArrowWriter;
    use parquet::basic::{Compression, GzipLevel};
    use parquet::file::properties::WriterProperties;

    let tmp = tempfile::tempdir().unwrap();
    let x: Vec<f64> = (0..400).map(|i| f64::from(i) * 0.25).collect();
    let z: Vec<f64> = x.iter().map(|x| 0.03 * (x * 0.9).sin()).collect();
    let batch = RecordBatch::try_from_iter([
        ("x_m", Arc::new(Float64Array::from(x)) as ArrayRef),
        (
            "z_left_m",
            Arc::new(Float64Array::from(z.clone())) as ArrayRef,
        ),
        ("z_right_m", Arc::new(Float64Array::from(z)) as ArrayRef),
    ])
    .unwrap();
    let mut t_lc = Vec::new();
    for (name, codec) in [
        ("none", Compression::UNCOMPRESSED),
        ("snappy", Compression::SNAPPY),
        ("gzip", Compression::GZIP(GzipLevel::default())),
        ("lz4", Compression::LZ4_RAW),
        ("lz4_hadoop", Compression::LZ4),
    ] {
        let file = tmp.path().join(format!("{name}.parquet"));
        let props = WriterProperties::builder().set_compression(codec).build();
        let mut w = ArrowWriter::try_new(
            fs::File::create(&file).unwrap(),
            batch.schema(),
            Some(props),
        )
        .unwrap();
        w.write(&batch).unwrap();
        w.close().unwrap();
        let study = tmp.path().join(format!("{name}.json"));
        fs::write(
            &study,
            format!(
                r#"{{"name": "{name}", "vehicle": {{"preset": "gaz66"}}, "speed_kmh": 60, "t_max_s": 3,
                    "road": {{"kind": "measured", "file": "{name}.parquet"}}}}"#
            ),
        )
        .unwrap();
        let out = tmp.path().join(format!("out-{name}"));
        let o = run(&[
            "run",
            study.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "-q",
        ]);
        assert_eq!(code(&o), 0, "{name}: {}", stderr(&o));
        let table = read_table(&out);
        let row = table.rows.values().next().unwrap();
        t_lc.push(format!("{:?}", &row[..]));
    }
    // The same profile whatever the codec: the same row.
    assert!(t_lc.iter().all(|r| r == &t_lc[0]), "{t_lc:#?}");
}

/// `run --out` and `export --long --out` wrote into another result directory's folders (a
/// reported defect: `run B --out A/runs` made a glob over `A/runs` read both studies, and a
/// later `--force` of A deleted B): both are refused, naming the folder and its directory.
#[test]
fn nothing_is_written_into_another_result_directorys_folders() {
    let tmp = tempfile::tempdir().unwrap();
    let a = grid_study(tmp.path(), "a", 2, 2, 0.3);
    let b = grid_study(tmp.path(), "b", 3, 2, 0.3);
    let out_a = tmp.path().join("res/a");
    sweep_ok(&a, &out_a);
    for folder in ["runs", "summary", "summary/nested"] {
        let into = out_a.join(folder);
        let o = run(&[
            "run",
            b.to_str().unwrap(),
            "--out",
            into.to_str().unwrap(),
            "-q",
        ]);
        assert_eq!(code(&o), 2, "{folder}: {}", stderr(&o));
        let e = stderr(&o);
        let name = folder.split('/').next().unwrap();
        assert!(
            e.contains(&format!("`{name}` folder")) && e.contains("res/a"),
            "{e}"
        );
    }
    assert!(!out_a.join("runs/manifest.json").exists());
    let out_b = tmp.path().join("res/b");
    sweep_ok(&b, &out_b);
    let long = out_a.join("summary/b_long.parquet");
    let o = run(&[
        "export",
        out_b.to_str().unwrap(),
        "--long",
        "--out",
        long.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    assert!(stderr(&o).contains("`summary`"), "{}", stderr(&o));
    assert!(!long.exists());
    assert_eq!(read_table(&out_a).rows.len(), 4);
    // Beside a result directory's folders is fine.
    let beside = out_a.join("b_long.parquet");
    let o = run(&[
        "export",
        out_b.to_str().unwrap(),
        "--long",
        "--out",
        beside.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
}

/// Seconds of a duration as `run` prints it such as `12 ms`, `1.5 s` or `0.02 ms`.
fn seconds_of(text: &str) -> f64 {
    let (value, unit) = text.trim().split_once(' ').expect("value and unit");
    let v: f64 = value.parse().expect("a number");
    match unit {
        "ms" => v / 1000.0,
        "s" => v,
        other => panic!("unit {other} of {text}"),
    }
}

#[test]
fn the_closing_rate_counts_the_runs_alone_and_the_critical_searches_say_their_time_and_wheels_join()
{
    // "computed 2 in 2.0 s, 1.0 runs/s" counted the critical-speed searches after the runs as
    // run time.
    let tmp = tempfile::tempdir().unwrap();
    let study = tmp.path().join("rate.json");
    fs::write(
        &study,
        r#"{"name": "rate", "vehicle": {"preset": "gaz66"},
  "road": {"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.2},
  "speed_kmh": 60, "t_max_s": 3.0,
  "sweep": [{"grid": {"speed_kmh": [40, 60]}},
            {"critical_speed": {"speed_kmh": [20, 100], "tolerance_kmh": 0.01},
             "grid": {"road.amplitude_m": {"linspace": [0.03, 0.08, 24]}}}]}"#,
    )
    .unwrap();
    let out = tmp.path().join("out");
    let o = run(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--threads",
        "1",
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let e = stderr(&o);
    let after = |marker: &str| {
        let rest = &e[e.find(marker).unwrap_or_else(|| panic!("{marker} in {e}")) + marker.len()..];
        seconds_of(&rest[..rest.find(',').unwrap()])
    };
    let runs_s = after("computed 2 in ");
    let searches_s = after("24 combinations searched in ");
    // Two runs (and their part) take some 50 ms; 24 searches of some 49 runs each about 1 s.
    assert!(
        searches_s > 0.0 && runs_s < searches_s / 5.0,
        "runs {runs_s} s, searches {searches_s} s: {e}"
    );
    // The long table's `wheel` was uint8 where `critical/` has uint32: Polars refuses to join
    // keys of two types.
    let o = run(&["export", out.to_str().unwrap(), "--long"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let wheel_type = |path: &Path| {
        read_batches(path)[0]
            .schema()
            .field_with_name("wheel")
            .unwrap()
            .data_type()
            .clone()
    };
    assert_eq!(
        wheel_type(&out.join("summary_long.parquet")),
        wheel_type(&out.join("critical/part-00000.parquet"))
    );
}

/// `export --long` of a study of critical-speed searches alone said "no summary parts; run
/// ... first" of a finished study.
#[test]
fn exporting_a_study_of_no_runs_points_at_its_critical_speed_table() {
    let tmp = tempfile::tempdir().unwrap();
    let study = tmp.path().join("crit.json");
    fs::write(
        &study,
        r#"{"name": "crit", "vehicle": {"preset": "gaz66"},
  "road": {"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.2},
  "speed_kmh": 60, "t_max_s": 2.0,
  "sweep": [{"critical_speed": {"speed_kmh": [20, 100], "tolerance_kmh": 1.0, "scan_points": 5}}]}"#,
    )
    .unwrap();
    let out = tmp.path().join("out");
    sweep_ok(&study, &out);
    let o = run(&["export", out.to_str().unwrap(), "--long"]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    assert!(
        stderr(&o).contains("the study has no runs") && stderr(&o).contains("critical"),
        "{}",
        stderr(&o)
    );
}

//! `analyze`: refusals, Morris designs and the slopes of centered studies.

use std::fs;

use arrow_array::cast::AsArray;
use arrow_array::types::Float64Type;
use arrow_array::{Array, RecordBatch};

use crate::common::*;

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
fn analyze_refuses_a_design_with_failed_runs_and_reads_a_morris_design() {
    let tmp = tempfile::tempdir().unwrap();
    let study = repo().join("studies/morris.json");
    let out = tmp.path().join("m");
    let o = sweep(&study, &out, &["--inject-faults", "fail:3"]);
    assert_eq!(code(&o), 1, "{}", stderr(&o));
    let o = run(&["analyze", out.to_str().unwrap()]);
    assert_eq!(code(&o), 3, "{}", stderr(&o));
    assert!(
        stderr(&o).contains("1 run(s) of the design failed (run_id 3)"),
        "{}",
        stderr(&o)
    );
    // One shard of two: the message once said "first run_id 0" for every share.
    let half = tmp.path().join("half");
    let o = sweep(&study, &half, &["--rows-per-part", "8", "--shard", "0/2"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let o = run(&["analyze", half.to_str().unwrap()]);
    assert_ne!(code(&o), 0);
    assert!(
        stderr(&o).contains("are missing from summary/ (first run_id 8)"),
        "{}",
        stderr(&o)
    );
    let good = tmp.path().join("g");
    sweep_ok(&study, &good);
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
    // An output named twice is analysed once (its 8 rows were written twice).
    let o = run(&[
        "analyze",
        good.to_str().unwrap(),
        "--outputs",
        "t_lc_1_s,t_lc_1_s",
        "--resamples",
        "50",
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let t = read_batches(&good.join("sensitivity/morris.parquet"));
    assert_eq!(t.iter().map(|b| b.num_rows()).sum::<usize>(), 8);
}

#[test]
fn centered_study_runs_and_analyze_gives_the_slopes_of_its_summary() {
    let tmp = tempfile::tempdir().unwrap();
    let study = repo().join("studies/centered.json");
    let out = tmp.path().join("c");
    sweep_ok(&study, &out);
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

/// `analyze` of a study on a measured road failed from another working directory (it looked
/// for the road file relative to the study path as given to `run`) and, after the road file
/// was edited, blamed the study file (a reported defect): it finds the files where the run
/// did and analyses the rows on disk either way.
#[test]
fn analyze_reads_the_stored_study_from_any_directory_and_after_a_road_file_changed() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("work");
    fs::create_dir_all(d.join("data")).unwrap();
    fs::copy(
        repo().join("studies/data/two-track.csv"),
        d.join("data/road.csv"),
    )
    .unwrap();
    fs::write(
        d.join("m.json"),
        r#"{"name": "m", "vehicle": {"preset": "gaz66"}, "speed_kmh": 40, "t_max_s": 1.0,
  "road": {"kind": "measured", "file": "data/road.csv"},
  "sweep": [{"sample": {"method": "morris", "trajectories": 4, "levels": 4, "seed": 1,
             "ranges": {"speed_kmh": [20, 60], "vehicle.k_tf": [2e5, 3e5]}}}]}"#,
    )
    .unwrap();
    let o = ridesweep()
        .current_dir(&d)
        .args(["run", "m.json", "--out", "out", "-q"])
        .output()
        .unwrap();
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let out = d.join("out");
    let analyze = |from: &std::path::Path| {
        let o = ridesweep()
            .current_dir(from)
            .args(["analyze", out.to_str().unwrap(), "--resamples", "20"])
            .output()
            .unwrap();
        assert_eq!(code(&o), 0, "{}", stderr(&o));
        read_batches(&out.join("sensitivity/morris.parquet"))
    };
    let here = analyze(&d);
    let elsewhere = analyze(tmp.path());
    assert!(here == elsewhere);
    // The road file edited: the rows on disk are still the ones analysed.
    let csv = fs::read_to_string(d.join("data/road.csv")).unwrap();
    fs::write(d.join("data/road.csv"), csv.replace("0.0", "0.00")).unwrap();
    assert!(analyze(tmp.path()) == here);
}

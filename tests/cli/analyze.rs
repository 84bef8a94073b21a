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
    // `status` names the shard that has no manifest (it listed only the manifests present).
    let o = run(&["status", half.to_str().unwrap()]);
    assert_eq!(code(&o), 1, "{}", stdout(&o));
    assert!(
        stdout(&o)
            .contains("shards without a manifest (not started, or nothing written yet): 1/2;"),
        "{}",
        stdout(&o)
    );
    // `export` writes the runs that are done, and says that the others are not (it said nothing).
    let o = run(&["export", half.to_str().unwrap(), "--long"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(
        stderr(&o)
            .contains("of the study's 360 runs are not computed yet; the long table holds the"),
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
    // An input of the design named as an output: it was "not a numeric column" of a float64.
    let o = run(&["analyze", good.to_str().unwrap(), "--outputs", "speed_kmh"]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    assert!(
        stderr(&o).contains(
            "--outputs: `speed_kmh` is an input of the design (an axis it varies), not an output"
        ),
        "{}",
        stderr(&o)
    );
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

/// An undefined statistic is null, never NaN or 0, and every sensitivity table records what it
/// was computed from (reported by a data-analyst review): Morris's `sigma` of one trajectory
/// was NaN, and the Sobol' convergence rows of an output constant on the first base rows were
/// 0.0 (SALib gives NaN).
#[test]
fn undefined_sensitivity_statistics_are_null_and_the_tables_say_what_they_are() {
    let tmp = tempfile::tempdir().unwrap();
    let base = |name: &str, sample: &str| {
        let path = tmp.path().join(format!("{name}.json"));
        fs::write(
            &path,
            format!(
                r#"{{"name": "{name}", "vehicle": {{"preset": "gaz66"}},
  "road": {{"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.5}},
  "speed_kmh": 60, "t_max_s": 1.5, "sweep": [{{"sample": {sample}}}]}}"#
            ),
        )
        .unwrap();
        path
    };
    let morris = base(
        "m1",
        r#"{"method": "morris", "trajectories": 1, "levels": 4, "seed": 9,
            "ranges": {"speed_kmh": [30, 90], "vehicle.k_tf": [180000, 320000]}}"#,
    );
    let out = tmp.path().join("m1");
    sweep_ok(&morris, &out);
    let o = run(&["analyze", out.to_str().unwrap(), "--outputs", "r_max_1_n"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let path = out.join("sensitivity/morris.parquet");
    let t = read_batches(&path);
    assert_eq!(f64_column(&t, "sigma"), vec![None, None]);
    assert!(
        f64_column(&t, "mu_star")
            .iter()
            .all(|v| v.is_some_and(f64::is_finite))
    );
    let kv = kv_metadata(&path);
    assert_eq!(kv["ridesweep.design"], "morris");
    assert_eq!(kv["ridesweep.confidence"], "0.95");
    assert_eq!(kv["ridesweep.study_hash"].len(), 64);
    assert!(kv.contains_key("ridesweep.resamples") && kv.contains_key("ridesweep.seed"));

    // The amplitude 0.065 m lifts the wheels only above about 40 km/h: over 20-43 km/h, T_LC is
    // 0 on most base rows, and on the first 4 it is 0 everywhere.
    let sobol = base(
        "s1",
        r#"{"method": "sobol", "n": 16, "seed": 11, "second_order": false,
            "ranges": {"vehicle.c_tf": [800, 3000], "speed_kmh": [20, 43]}}"#,
    );
    let out = tmp.path().join("s1");
    sweep_ok(&sobol, &out);
    let o = run(&["analyze", out.to_str().unwrap(), "--outputs", "t_lc_1_s"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let t = read_batches(&out.join("sensitivity/sobol_convergence.parquet"));
    let rows: Vec<(u64, Option<f64>, Option<f64>)> = {
        let base_rows = t.iter().flat_map(|b| {
            let c = b.column_by_name("base_rows").unwrap();
            let c = c.as_primitive::<arrow_array::types::UInt64Type>().clone();
            (0..c.len()).map(|i| c.value(i)).collect::<Vec<_>>()
        });
        base_rows
            .zip(f64_column(&t, "s1"))
            .zip(f64_column(&t, "st"))
            .map(|((n, s1), st)| (n, s1, st))
            .collect()
    };
    assert!(
        rows.iter()
            .any(|&(n, s1, st)| n == 4 && s1.is_none() && st.is_none()),
        "the first 4 base rows hold no variance: {rows:?}"
    );
    assert!(
        rows.iter()
            .all(|&(n, s1, st)| n != 16 || (s1.is_some() && st.is_some())),
        "the whole design has indices: {rows:?}"
    );
    // An output constant over the whole design (the rear wheels never lift below 43 km/h)
    // exited 0 and replaced the tables above with empty ones.
    let before = fs::read(out.join("sensitivity/sobol.parquet")).unwrap();
    let o = run(&["analyze", out.to_str().unwrap(), "--outputs", "t_lc_3_s"]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    assert!(
        stderr(&o).contains("every output analysed is constant over the design (t_lc_3_s)"),
        "{}",
        stderr(&o)
    );
    assert_eq!(
        fs::read(out.join("sensitivity/sobol.parquet")).unwrap(),
        before
    );
}

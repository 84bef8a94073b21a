//! Time series: `simulate` of one run, and those a sweep writes as Hive partitions.

use std::fs;

use crate::common::*;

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
fn a_sampling_step_too_fine_for_a_run_names_where_it_was_given() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "fine", 2, 2, 1.5);
    let s = study.to_str().unwrap();
    let out = tmp.path().join("out");
    let o = run(&[
        "run",
        s,
        "--out",
        out.to_str().unwrap(),
        "--time-series",
        r#"{"runs": [0], "sample_dt_s": 1e-8}"#,
    ]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    // It began "sampling step 0.00000001 s: run 0: ...", naming neither option nor key.
    assert!(
        stderr(&o).contains(
            "--time-series: time_series.sample_dt_s: sampling step 0.00000001 s: run 0: gives"
        ),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists(), "nothing is written");
}

//! Text-valued and linked axes end to end: `check`, `list`, `run` (a Utf8 column, one column
//! per linked path), shards and `--resume`, `status`, and the values in the study hash.

use std::fs;

use crate::common::*;

/// `studies/tyre-and-class.toml` cut short: 6 runs of 0.6 s.
fn short_study(dir: &std::path::Path, classes: &str) -> std::path::PathBuf {
    let text = fs::read_to_string(repo().join("studies/tyre-and-class.toml"))
        .unwrap()
        .replace("t_max_s = 3.0", "t_max_s = 0.6")
        .replace(r#"["C", "D"]"#, classes);
    let path = dir.join("tc.toml");
    fs::write(&path, text).unwrap();
    path
}

#[test]
fn text_and_linked_axes_check_list_and_run() {
    let tmp = tempfile::tempdir().unwrap();
    let study = short_study(tmp.path(), r#"["C", "D"]"#);
    let s = study.to_str().unwrap();

    let o = run(&["check", s, "--calibration-runs", "1"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.contains("runs: 6"), "{text}");
    assert!(text.contains("road.class    2 values: C, D"), "{text}");
    assert!(
        text.contains("vehicle.k_lr  3 values from 600000 to 1000000 [N/m]"),
        "{text}"
    );

    let o = run(&["list", s]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let lines: Vec<String> = stdout(&o)
        .lines()
        .map(|l| l.split_whitespace().collect::<Vec<_>>().join(" "))
        .collect();
    assert_eq!(lines[0], "run_id road.class vehicle.k_lf vehicle.k_lr");
    assert_eq!(lines[1], "0 C 600000 600000");
    assert_eq!(lines[6], "5 D 1000000 1000000");

    let out = tmp.path().join("out");
    let d = out.to_str().unwrap();
    let o = run(&["run", s, "--out", d, "--rows-per-part", "4", "-q"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let t = read_table(&out);
    assert_eq!(
        &t.fields[..4],
        [
            "run_id:UInt64",
            "road.class:Utf8",
            "vehicle.k_lf:Float64",
            "vehicle.k_lr:Float64"
        ]
    );
    let class: Vec<&Cell> = column(&t, "road.class").collect();
    let want: Vec<Cell> = ["C", "C", "C", "D", "D", "D"]
        .map(|c| Cell::Str(c.into()))
        .into();
    assert_eq!(class, want.iter().collect::<Vec<_>>());
    let front: Vec<&Cell> = column(&t, "vehicle.k_lf").collect();
    let rear: Vec<&Cell> = column(&t, "vehicle.k_lr").collect();
    assert_eq!(front, rear, "linked paths hold equal values");
    assert_eq!(*front[4], Cell::F64(800000f64.to_bits()));

    // Run 4 (class D, 8e5 N/m) is the study with those values written in, metric for metric.
    let single = tmp.path().join("single.toml");
    let text = fs::read_to_string(&study).unwrap();
    let base = text
        .split("[[sweep]]")
        .next()
        .unwrap()
        .replace("class = \"C\"", "class = \"D\"");
    let base = base.replace(
        "preset = \"gaz66\"",
        "preset = \"gaz66\"\nk_lf = 800000\nk_lr = 800000",
    );
    fs::write(&single, base).unwrap();
    let one = tmp.path().join("one");
    sweep_ok(&single, &one);
    let t1 = read_table(&one);
    let metrics = |t: &Table, row: &[Cell]| -> Vec<(String, Cell)> {
        t.fields
            .iter()
            .zip(row)
            .filter(|(f, _)| f.starts_with("t_lc_") || f.starts_with("r_max_"))
            .map(|(f, c)| (f.clone(), c.clone()))
            .collect()
    };
    let swept = metrics(&t, &t.rows[&4]);
    assert!(swept.len() >= 8, "{swept:?}");
    assert_eq!(swept, metrics(&t1, &t1.rows[&0]));
    // Class C at the same stiffness is another road: the metrics differ.
    assert_ne!(swept, metrics(&t, &t.rows[&1]));

    // Shards and status see the same table; --resume finds every run committed.
    let sharded = tmp.path().join("sharded");
    let sd = sharded.to_str().unwrap();
    for shard in ["0/2", "1/2"] {
        let o = run(&[
            "run",
            s,
            "--out",
            sd,
            "--rows-per-part",
            "4",
            "--shard",
            shard,
            "-q",
        ]);
        assert_eq!(code(&o), 0, "{}", stderr(&o));
    }
    assert_eq!(read_table(&sharded), t);
    let st = run(&["status", sd]);
    assert_eq!(code(&st), 0, "{}", stdout(&st));
    assert!(
        stdout(&st).contains("done 6  ok 6  failed 0  missing 0"),
        "{}",
        stdout(&st)
    );
    let o = run(&["run", s, "--out", d, "--resume"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(
        stderr(&o).contains("resuming: 6 runs already committed"),
        "{}",
        stderr(&o)
    );
    assert_eq!(read_table(&out), t);

    // Other texts are another study: --resume refuses to mix them.
    short_study(tmp.path(), r#"["C", "E"]"#);
    let o = run(&["run", s, "--out", d, "--resume", "-q"]);
    assert_eq!(code(&o), 3, "{}", stderr(&o));
}

#[test]
fn misspelt_axes_and_keys_say_what_was_meant() {
    let tmp = tempfile::tempdir().unwrap();
    let study = tmp.path().join("bad.toml");
    let text = fs::read_to_string(repo().join("studies/tyre-and-class.toml")).unwrap();
    fs::write(&study, text.replace("\"road.class\" =", "\"road.clas\" =")).unwrap();
    let o = run(&["check", study.to_str().unwrap()]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("sweep[0].grid.road.clas: `road.clas` is not a parameter that can be swept: did you mean `road.class`? Otherwise use one of road.class, road.tracks, road.coherence, road.start_s, road.start_m, road.gd_n0_m3, road.exponent,"),
        "{e}"
    );
    fs::write(&study, text.replace("start_s = 0.2", "strat_s = 0.2")).unwrap();
    let o = run(&["check", study.to_str().unwrap()]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("road.strat_s: unknown field `strat_s` of a `iso8608` road (did you mean `start_s`?): a `iso8608` road takes kind, class, gd_n0_m3, exponent, band_cycles_per_m, harmonics, seed, tracks, coherence, track_width_m, start_s, start_m"),
        "{e}"
    );
}

#[test]
fn analyze_ignores_a_text_axis_beside_the_design() {
    let tmp = tempfile::tempdir().unwrap();
    let study = tmp.path().join("m.json");
    fs::write(
        &study,
        r#"{
  "name": "morris-and-contact",
  "vehicle": { "preset": "gaz66" },
  "road": { "kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.2 },
  "speed_kmh": 60,
  "t_max_s": 1.2,
  "sweep": [
    { "grid": { "contact": ["always", "unilateral"] } },
    { "sample": { "method": "morris", "trajectories": 4, "levels": 4, "seed": 5,
      "ranges": { "speed_kmh": [40, 80], "vehicle.k_tf": [180000, 320000] } } }
  ]
}"#,
    )
    .unwrap();
    let out = tmp.path().join("out");
    sweep_ok(&study, &out);
    let t = read_table(&out);
    assert_eq!(t.rows.len(), 2 + 4 * 3);
    assert!(
        t.fields.contains(&"contact:Utf8".to_owned()),
        "{:?}",
        t.fields
    );
    let o = run(&["analyze", out.to_str().unwrap(), "--resamples", "20"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.contains("morris statistics, 4 trajectories"), "{text}");
    assert!(
        !text
            .lines()
            .any(|l| l.split_whitespace().next() == Some("contact")),
        "the text axis is neither an output nor a parameter: {text}"
    );
    assert!(text.contains("vehicle.k_tf"), "{text}");
}

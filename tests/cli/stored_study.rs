//! Commands that read a study made with `--set`: `analyze DIR` uses the study the run stored
//! (overrides included), and `modes` takes `--set` like `simulate`.

use std::fs;

use crate::common::*;

/// A small Morris design (3 parameters, 4 trajectories: 16 runs of 1.2 s).
const MORRIS: &str = r#"{
  "name": "small-morris",
  "vehicle": { "preset": "gaz66" },
  "road": { "kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.2 },
  "speed_kmh": 60,
  "t_max_s": 1.2,
  "sweep": [ { "sample": { "method": "morris", "trajectories": 4, "levels": 4, "seed": 5,
    "ranges": { "speed_kmh": [40, 80], "vehicle.k_tf": [180000, 320000], "vehicle.c_tf": [800, 3000] } } } ]
}"#;

#[test]
fn analyze_uses_the_study_the_run_stored_with_its_overrides() {
    let tmp = tempfile::tempdir().unwrap();
    let study = tmp.path().join("m.json");
    fs::write(&study, MORRIS).unwrap();
    let with_set = tmp.path().join("with-set");
    let o = run(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        with_set.to_str().unwrap(),
        "--quiet",
        "--set",
        "t_max_s=1.5",
        "--set",
        "sweep[0].sample.seed=9",
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    // The file on disk is not what was run: analyze must not reload it.
    let o = run(&["analyze", with_set.to_str().unwrap(), "--resamples", "20"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(
        stdout(&o).contains("morris statistics, 4 trajectories"),
        "{}",
        stdout(&o)
    );
    // The same study written out as a file gives the same analysis, bit for bit.
    let edited = tmp.path().join("m2.json");
    let text = MORRIS
        .replace("\"t_max_s\": 1.2", "\"t_max_s\": 1.5")
        .replace("\"seed\": 5", "\"seed\": 9");
    assert_ne!(text, MORRIS);
    fs::write(&edited, text).unwrap();
    let plain = tmp.path().join("plain");
    sweep_ok(&edited, &plain);
    let o2 = run(&["analyze", plain.to_str().unwrap(), "--resamples", "20"]);
    assert_eq!(code(&o2), 0, "{}", stderr(&o2));
    let tables = |dir: &std::path::Path| {
        let t = read_batches(&dir.join("sensitivity/morris.parquet"));
        format!("{t:?}")
    };
    assert_eq!(tables(&with_set), tables(&plain));
    // Both print the same table but for the directory they wrote.
    let strip = |s: String, dir: &std::path::Path| s.replace(dir.to_str().unwrap(), "DIR");
    assert_eq!(
        strip(stdout(&o), &with_set),
        strip(stdout(&o2), &plain),
        "same tables"
    );
}

#[test]
fn modes_takes_set_like_simulate() {
    let tmp = tempfile::tempdir().unwrap();
    let study = tmp.path().join("m.json");
    fs::write(&study, MORRIS).unwrap();
    let modes = |args: &[&str]| {
        let o = run(args);
        assert_eq!(code(&o), 0, "{}", stderr(&o));
        stdout(&o)
    };
    let base = modes(&["modes", study.to_str().unwrap()]);
    let set = modes(&[
        "modes",
        study.to_str().unwrap(),
        "--set",
        "vehicle.m_b=3000",
    ]);
    assert_ne!(base, set, "a heavier body changes the modes");
    let heavy = tmp.path().join("heavy.json");
    fs::write(
        &heavy,
        MORRIS.replace(
            r#"{ "preset": "gaz66" }"#,
            r#"{ "preset": "gaz66", "m_b": 3000 }"#,
        ),
    )
    .unwrap();
    assert_eq!(set, modes(&["modes", heavy.to_str().unwrap()]));
    // Without a study there is nothing to set.
    let o = run(&["modes", "--set", "vehicle.m_b=3000"]);
    assert_eq!(code(&o), 2);
    assert!(
        stderr(&o).contains("--set changes a study: give the study file"),
        "{}",
        stderr(&o)
    );
}

//! Study files the command line refuses, with their messages, and costly ones it estimates.

use std::fs;
use std::path::Path;
use std::process::{Output, Stdio};
use std::time::{Duration, Instant};

use crate::common::*;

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
        // A data file that cannot be read is an I/O error, as a vehicle file is (exit 4).
        let exit = if file == "measured_missing_file.json" {
            4
        } else {
            2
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
            if code(&o) != exit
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
        (write("iso.json", iso.into()), "speed_kmh", "to 500 km/h"),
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

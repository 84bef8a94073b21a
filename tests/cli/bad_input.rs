//! Bad input found by trying the command line as a new user would: each was a panic, a hang,
//! lost results or a misleading answer, and is now refused up front, naming the option or key
//! and what was expected, with nothing written.

use std::fs;

use crate::common::*;

/// The published sine road for 1 s: the part of most studies below that is not under test.
const SINE_1S: &str = r#""t_max_s": 1.0,
  "road": { "kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.5 }"#;

/// Writes `dir/NAME.json`: the reference vehicle at 60 km/h with the study's other `keys`.
fn study_with(dir: &std::path::Path, name: &str, keys: &str) -> std::path::PathBuf {
    let path = dir.join(format!("{name}.json"));
    fs::write(
        &path,
        format!(
            r#"{{ "name": "{name}", "vehicle": {{ "preset": "gaz66" }}, "speed_kmh": 60, {keys} }}"#
        ),
    )
    .unwrap();
    path
}

/// Runs `args` and asserts a usage error (exit 2) whose message contains `want`.
fn refused(args: &[&str], want: &str) {
    let o = run(args);
    assert_eq!(code(&o), 2, "{args:?}: {}", stderr(&o));
    assert!(stderr(&o).contains(want), "{args:?}: {}", stderr(&o));
}

/// A large finite `--commit-every-s` panicked converting it to a duration.
#[test]
fn a_huge_commit_interval_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "commit", 2, 1, 0.2);
    let out = tmp.path().join("out");
    let o = sweep(&study, &out, &["--commit-every-s", "1e20"]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    assert!(stderr(&o).contains("--commit-every-s") && stderr(&o).contains("a year"));
    assert!(!out.exists());
}

/// `--threads 100000` started 100,000 threads and brought the machine down.
#[test]
fn thousands_of_threads_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "threads", 2, 1, 0.2);
    let out = tmp.path().join("out");
    let o = sweep(&study, &out, &["--threads", "100000"]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--threads 100000: at most"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
}

/// A sampling step that gives too many samples let the whole sweep run, then refused every
/// time series after it.
#[test]
fn a_time_series_step_too_fine_is_refused_before_the_sweep() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "fine", 2, 1, 1.0);
    let out = tmp.path().join("out");
    let o = sweep(
        &study,
        &out,
        &[
            "--time-series",
            r#"{"runs": {"every": 1}, "sample_dt_s": 1e-7}"#,
        ],
    );
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    assert!(
        stderr(&o).contains("run 0: gives 10000001 samples"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
}

/// An ISO 8608 band down to 1e-300 cycles/m passed `check` and panicked every run; a
/// `solver.step_s` of 1e-9 s made `check` calibrate for minutes.
#[test]
fn a_road_or_step_that_cannot_run_is_refused_by_check() {
    let tmp = tempfile::tempdir().unwrap();
    let iso = study_with(
        tmp.path(),
        "iso",
        r#""t_max_s": 1.0,
  "road": { "kind": "iso8608", "class": "C", "band_cycles_per_m": [1e-300, 2e-300] }"#,
    );
    let o = run(&["check", iso.to_str().unwrap()]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("road.band_cycles_per_m[0]")
            && e.contains("= 1e-300")
            && e.contains("RMS height"),
        "{e}"
    );
    let step = study_with(
        tmp.path(),
        "step",
        &format!(r#"{SINE_1S}, "solver": {{ "step_s": 1e-9 }}"#),
    );
    let o = run(&["check", step.to_str().unwrap()]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    assert!(stderr(&o).contains("solver.step_s") && stderr(&o).contains("from 1e-6 to 0.01 s"));
}

/// `export --long --out DIR/summary/part-00000.parquet` replaced the summary and lost the
/// results; `compare` on another study printed a table and "OUTSIDE the tolerance".
#[test]
fn export_never_overwrites_the_dataset_and_compare_names_another_study() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "other", 2, 1, 0.5);
    let out = tmp.path().join("out");
    sweep_ok(&study, &out);
    let before = read_table(&out);
    let part = out.join("summary/part-00000.parquet");
    let o = run(&[
        "export",
        out.to_str().unwrap(),
        "--long",
        "--out",
        part.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    assert!(
        stderr(&o).contains("`summary`, which `ridesweep run` owns"),
        "{}",
        stderr(&o)
    );
    assert_eq!(read_table(&out), before);
    // `simulate --out DIR/summary` wrote its time series and figures among the parts (a glob
    // of `summary/*.parquet` then read 5007 rows of the time series); `--out DIR` beside the
    // manifest likewise.
    for into in [out.join("summary"), out.clone()] {
        let o = run(&[
            "simulate",
            study.to_str().unwrap(),
            "--out",
            into.to_str().unwrap(),
        ]);
        assert_eq!(code(&o), 2, "{}", stderr(&o));
        assert!(stderr(&o).contains("--out "), "{}", stderr(&o));
    }
    let mut names: Vec<String> = fs::read_dir(out.join("summary"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["part-00000.parquet"]);
    assert!(!out.join("timeseries.parquet").exists());
    assert_eq!(read_table(&out), before);
    let o = run(&["compare", out.to_str().unwrap()]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    assert!(
        stderr(&o).contains("not a result of the published sine study")
            && stderr(&o).contains("`t_max_s` is 0.5 s"),
        "{}",
        stderr(&o)
    );
    assert!(stdout(&o).is_empty());
}

/// `status` on a directory holding only an unreadable part reported an empty study and
/// exited 0.
#[test]
fn status_of_unreadable_files_only_is_an_error() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("broken");
    fs::create_dir_all(dir.join("summary")).unwrap();
    fs::write(dir.join("summary/part-00000.parquet"), b"not parquet").unwrap();
    let o = run(&["status", dir.to_str().unwrap()]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    assert!(
        stderr(&o).contains("no readable ridesweep results"),
        "{}",
        stderr(&o)
    );
}

/// Messages that left the user guessing: an unquoted dotted axis key in TOML (read as a
/// table), an out-of-range number without its value's place, a vehicle that is neither a
/// preset nor a file.
#[test]
fn messages_say_what_to_write_instead() {
    let tmp = tempfile::tempdir().unwrap();
    let toml = tmp.path().join("dotted.toml");
    fs::write(
        &toml,
        "name = \"t\"\nspeed_kmh = 60\nt_max_s = 1.0\n[vehicle]\npreset = \"gaz66\"\n[road]\n\
         kind = \"sine\"\namplitude_m = 0.065\nwavelength_m = 7.0\nstart_s = 0.5\n[[sweep]]\n\
         [sweep.grid]\nroad.amplitude_m = [0.01, 0.02]\n",
    )
    .unwrap();
    let o = run(&["check", toml.to_str().unwrap()]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    assert!(
        stderr(&o)
            .contains(r#"write its path as one quoted key (TOML: `"road.amplitude_m" = [...]`)"#),
        "{}",
        stderr(&o)
    );
    let settle = study_with(
        tmp.path(),
        "settle",
        &format!(r#"{SINE_1S}, "ride": {{ "seat_x_m": 0.0, "seat_y_m": 0.0, "settle_s": -10 }}"#),
    );
    refused(
        &["check", settle.to_str().unwrap()],
        "ride.settle_s: -10 is out of range: expected",
    );
    let tyre = study_with(
        tmp.path(),
        "tyre",
        &format!(r#"{SINE_1S}, "sweep": [ {{ "grid": {{ "tyre.length_m": [0.1, 0.2] }} }} ]"#),
    );
    refused(
        &["check", tyre.to_str().unwrap()],
        r#"give it `"tyre": {"envelope": "moving_average""#,
    );
    let o = run(&["vehicle", "show", "nope"]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    assert!(stderr(&o).contains("`nope` is neither a vehicle preset (gaz66) nor a vehicle file"));
}

/// serde's terse words (`expected value`, `trailing characters`, `struct TrackFile`) read as
/// the study file's.
#[test]
fn type_errors_read_in_the_study_files_words() {
    let tmp = tempfile::tempdir().unwrap();
    let cases = [
        (
            r#""road": { "kind": 3, "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.5 }"#,
            "road.kind: expected a name in quotes",
        ),
        (
            r#""road": { "kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.5 },
  "sweep": [ { "grid": { "speed_kmh": { "linspace": [40, 60, 3, 4] } } } ]"#,
            "linspace: expected three numbers, [start, stop, number of values]",
        ),
        (
            r#""road": { "kind": "sine", "left": 5, "right": { "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.5 } }"#,
            "road.left: invalid type: integer `5`, expected a track object",
        ),
    ];
    for (i, (road, want)) in cases.iter().enumerate() {
        let path = study_with(
            tmp.path(),
            &format!("case{i}"),
            &format!(r#""t_max_s": 1.0, {road}"#),
        );
        let o = run(&["check", path.to_str().unwrap()]);
        assert_eq!(code(&o), 2, "{}", stderr(&o));
        assert!(stderr(&o).contains(want), "case {i}: {}", stderr(&o));
        assert!(!stderr(&o).contains("File"), "case {i}: {}", stderr(&o));
    }
}

/// Options that were accepted and then did nothing sensible: `--resume` with `--force`,
/// `--audit 0`, `plot --x A --by A`, `simulate --scale-from` past the run, and a bootstrap
/// of 10^8 resamples (which ran for minutes).
#[test]
fn options_that_cannot_mean_anything_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "opts", 2, 1, 0.5);
    let s = study.to_str().unwrap();
    let out = tmp.path().join("out");
    sweep_ok(&study, &out);
    let o = out.to_str().unwrap();
    let cases: [(&[&str], &str); 11] = [
        (
            &["run", s, "--out", o, "--resume", "--force"],
            "cannot be used with",
        ),
        (
            &["run", s, "--out", o, "--force", "--audit", "0"],
            "at least 1, not `0`",
        ),
        (&["check", s, "--audit", "0"], "at least 1, not `0`"),
        (
            &["plot", o, "--x", "speed_kmh", "--by", "speed_kmh"],
            "--x and --by are both",
        ),
        (
            &["simulate", s, "--scale-from", "0.5"],
            "below 0.5 (the run's t_max_s)",
        ),
        (&["analyze", o, "--resamples", "100000000"], "2..=100000"),
        // A negative number is the option's value, refused by its own range check (clap read
        // `-0.1` as an unknown flag and suggested `-- -0.1`).
        (
            &["analyze", o, "--confidence", "-0.1"],
            "--confidence must be between 0 and 1",
        ),
        (
            &["simulate", s, "--window", "-1,0.2"],
            "invalid --window `-1,0.2`",
        ),
        (
            &["simulate", s, "--sample-dt", "-1"],
            "invalid --sample-dt: sampling step -1 s",
        ),
        (
            &["simulate", s, "--scale-from", "-1"],
            "invalid --scale-from `-1`",
        ),
        (
            &["run", s, "--out", o, "--resume", "--commit-every-s", "-5"],
            "invalid --commit-every-s -5",
        ),
    ];
    for (args, want) in cases {
        refused(args, want);
    }
}

/// A study of 10,000 blocks that each repeated a value printed 1,040 warnings before its run
/// (11,040 for 100,000 blocks): the first 20 are printed, then their count.
#[test]
fn a_flood_of_warnings_is_cut_to_twenty_and_a_count() {
    let tmp = tempfile::tempdir().unwrap();
    let blocks: Vec<String> = (0..30)
        .map(|i| format!(r#"{{"grid": {{"speed_kmh": [{v}, {v}]}}}}"#, v = 30 + i))
        .collect();
    let study = study_with(
        tmp.path(),
        "flood",
        &format!(r#"{SINE_1S}, "sweep": [{}]"#, blocks.join(", ")),
    );
    let o = run(&["check", study.to_str().unwrap(), "--threads", "1"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let text = format!("{}{}", stdout(&o), stderr(&o));
    assert_eq!(text.matches("is given 2 times").count(), 20, "{text}");
    assert!(
        text.contains("flood.json: 10 more warnings not shown; mend the ones above"),
        "{text}"
    );
}

/// A Sobol' design of one base row gave S1 1.33 and ST 2.0, a Morris design of one trajectory
/// sigma NaN, without a word: `check` now warns about both.
#[test]
fn designs_too_small_to_mean_anything_are_warned_about() {
    let tmp = tempfile::tempdir().unwrap();
    for (sample, want) in [
        (
            r#"{ "method": "sobol", "n": 1, "seed": 1, "ranges": { "speed_kmh": [20, 100], "road.amplitude_m": [0.02, 0.08] } }"#,
            "sobol sample n = 1: so few base rows",
        ),
        (
            r#"{ "method": "morris", "trajectories": 1, "levels": 4, "seed": 1, "ranges": { "speed_kmh": [20, 100] } }"#,
            "morris sample with 1 trajectory",
        ),
        // It ran the extra runs and wrote no S2 table without a word (a refusal would have
        // locked `analyze` and `--resume` out of results written before).
        (
            r#"{ "method": "sobol", "n": 64, "seed": 1, "second_order": true, "ranges": { "speed_kmh": [20, 100] } }"#,
            "sobol sample with second_order and one range: there is no pair",
        ),
    ] {
        let path = study_with(
            tmp.path(),
            "design",
            &format!(
                r#""t_max_s": 0.5,
  "road": {{ "kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.2 }},
  "sweep": [ {{ "sample": {sample} }} ]"#
            ),
        );
        let o = run(&["check", path.to_str().unwrap(), "--calibration-runs", "1"]);
        assert_eq!(code(&o), 0, "{}", stderr(&o));
        assert!(stderr(&o).contains(want), "{}", stderr(&o));
    }
}

/// `simulate --out FILE` said only "File exists (os error 17)", after simulating.
#[test]
fn simulate_into_an_existing_file_says_a_directory_is_needed() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("afile");
    std::fs::write(&file, "mine").unwrap();
    let study = repo().join("studies/paper-sine.json");
    let o = run(&[
        "simulate",
        study.to_str().unwrap(),
        "--out",
        file.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    assert!(
        stderr(&o).contains("names an existing file, not a directory"),
        "{}",
        stderr(&o)
    );
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "mine");
}

/// A study whose path is not UTF-8 ran every run and then panicked writing its manifest
/// (exit 101, results lost).
#[test]
fn a_study_path_that_is_not_utf8_runs() {
    use std::os::unix::ffi::OsStrExt;
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join(std::ffi::OsStr::from_bytes(b"dir\xff"));
    fs::create_dir_all(&dir).unwrap();
    let study = grid_study(&dir, "odd", 2, 1, 0.3);
    let out = tmp.path().join("out");
    let o = ridesweep()
        .arg("run")
        .arg(&study)
        .arg("--out")
        .arg(&out)
        .arg("--quiet")
        .output()
        .unwrap();
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let o = run(&["status", out.to_str().unwrap()]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert_eq!(read_table(&out).rows.len(), 2);
}

/// A FIFO in place of `manifest.json` or of a summary part blocked every reader for ever, and
/// `manifest.json` linked to /dev/zero filled the memory.
#[test]
fn a_fifo_or_device_in_a_result_directory_is_not_read() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "fifo", 2, 1, 0.3);
    let out = tmp.path().join("out");
    sweep_ok(&study, &out);
    let mkfifo = |p: &std::path::Path| {
        assert!(
            std::process::Command::new("mkfifo")
                .arg(p)
                .status()
                .unwrap()
                .success()
        );
    };
    let part = out.join("summary/part-00000.parquet");
    fs::rename(&part, tmp.path().join("kept.parquet")).unwrap();
    mkfifo(&part);
    // `status`, killed after 20 s: a reader that blocks on a FIFO fails the test, not CI.
    let status = || {
        let mut child = ridesweep()
            .args(["status", out.to_str().unwrap()])
            .stdin(std::process::Stdio::null())
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let start = std::time::Instant::now();
        while child.try_wait().unwrap().is_none() {
            if start.elapsed() > std::time::Duration::from_secs(20) {
                child.kill().unwrap();
                panic!("status blocked on a FIFO");
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        child.wait_with_output().unwrap()
    };
    let o = status();
    let said = format!("{}{}", stdout(&o), stderr(&o));
    assert_ne!(code(&o), 0, "{said}");
    assert!(said.contains("part-00000.parquet"), "{said}");
    fs::remove_file(&part).unwrap();
    fs::rename(tmp.path().join("kept.parquet"), &part).unwrap();
    let manifest = out.join("manifest.json");
    fs::remove_file(&manifest).unwrap();
    std::os::unix::fs::symlink("/dev/zero", &manifest).unwrap();
    let o = status();
    assert!(stderr(&o).contains("not a regular file"), "{}", stderr(&o));
    fs::remove_file(&manifest).unwrap();
    mkfifo(&manifest);
    let o = status();
    assert!(stderr(&o).contains("not a regular file"), "{}", stderr(&o));
    // The runs table is read through the same check.
    fs::remove_file(&manifest).unwrap();
    let runs = out.join("runs/part-00000.parquet");
    fs::remove_file(&runs).unwrap();
    mkfifo(&runs);
    status();
}

/// `export --long --out` beside another study's manifest wrote a long table that passed for
/// that study's; `check --calibration-runs 0` quietly timed one run.
#[test]
fn export_beside_another_study_and_zero_calibration_runs_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let (one, two) = (tmp.path().join("one"), tmp.path().join("two"));
    sweep_ok(&grid_study(tmp.path(), "one", 2, 1, 0.3), &one);
    let study = grid_study(tmp.path(), "two", 1, 1, 0.3);
    sweep_ok(&study, &two);
    let into = two.join("summary_long.parquet");
    let o = run(&[
        "export",
        one.to_str().unwrap(),
        "--long",
        "--out",
        into.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    // Another result directory, whatever study it holds (the same study's was called
    // "another study").
    assert!(
        stderr(&o).contains("in another result directory"),
        "{}",
        stderr(&o)
    );
    assert!(!into.exists());
    let o = run(&["check", study.to_str().unwrap(), "--calibration-runs", "0"]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    assert!(stderr(&o).contains("at least 1"), "{}", stderr(&o));
}

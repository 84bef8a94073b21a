//! Never mix, never lose: kill -9 and `--resume`, commits by time, SIGINT/SIGTERM, the shard
//! lock, `--force` and the axis order in the study hash.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::common::*;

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

/// Starts a slow run (50 ms a run on one thread, parts of 5 runs) of `study` into `out`.
fn slow_run(study: &Path, out: &Path, extra: &[&str]) -> std::process::Child {
    let mut args = vec!["--rows-per-part", "5"];
    args.extend_from_slice(extra);
    slow_default_run(study, out, &args)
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

/// The summary files of `out` that are pieces of parts (`part-NNNNN-r...-n....parquet`).
fn pieces(out: &Path) -> Vec<PathBuf> {
    parts(out)
        .into_iter()
        .filter(|p| p.file_name().unwrap().to_string_lossy().contains("-r"))
        .collect()
}

/// Starts a slow run of `study` into `out` (unless `extra` says otherwise, in parts of 2,000
/// runs: one part of all runs of these studies): 50 ms a run on one thread.
fn slow_default_run(study: &Path, out: &Path, extra: &[&str]) -> std::process::Child {
    ridesweep()
        .args([
            "run",
            study.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args(["--threads", "1", "-q", "--inject-faults", "delay_ms:50"])
        .args(if extra.contains(&"--rows-per-part") {
            &[][..]
        } else {
            &["--rows-per-part", "2000"][..]
        })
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

fn names_in(dir: &Path) -> Vec<String> {
    let mut n: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    n.sort();
    n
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
    // On a loaded machine the 60th kill can still land mid-sweep: the rows must then come
    // from one more resume that is left to finish (the kills above are the test).
    if parts(&out).len() < 40 {
        assert!(
            !run_and_kill(s, d, Duration::from_secs(600)),
            "the last resume finishes"
        );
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

#[test]
fn sigint_and_sigterm_commit_finished_parts_and_print_the_resume_command() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "sig", 8, 5, 0.3); // 40 runs, 2 s
    let reference = tmp.path().join("reference");
    sweep_ok(&study, &reference);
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
        // `runs/` holds the parts of the blocks completed, as `summary/` does.
        let names = |files: Vec<PathBuf>| -> Vec<_> {
            files
                .iter()
                .map(|p| p.file_name().unwrap().to_owned())
                .collect()
        };
        let whole: Vec<PathBuf> = parts(&out)
            .into_iter()
            .filter(|p| !pieces(&out).contains(p))
            .collect();
        assert_eq!(names(runs_part_files(&out)), names(whole));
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
        assert_eq!(read_runs_table(&out), read_runs_table(&reference));
        assert_eq!(runs_part_files(&out).len(), 8);
    }
}

#[test]
fn status_names_the_live_writer_of_a_shard_and_the_lock_file_a_killed_one_left() {
    // `status` said neither; a lock file left by a SIGKILL stayed unexplained.
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "held", 8, 1, 0.3);
    let out = tmp.path().join("out");
    let o = out.to_str().unwrap();
    let mut writer = ridesweep()
        .args([
            "run",
            study.to_str().unwrap(),
            "--out",
            o,
            "-q",
            "--threads",
            "1",
        ])
        .args(["--shard", "1/2", "--rows-per-part", "1"])
        .args(["--inject-faults", "delay_ms:500"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let lock = out.join(".lock-shard-1-of-2");
    let start = Instant::now();
    // The lock names its holder, and the manifest is there (a kill before it leaves no
    // results to report on).
    let manifest = out.join("manifest-shard-1-of-2.json");
    while !(lock.is_file()
        && fs::read_to_string(&lock).is_ok_and(|t| t.contains("pid "))
        && manifest.is_file())
    {
        assert!(start.elapsed() < Duration::from_secs(60), "no lock file");
        std::thread::sleep(Duration::from_millis(10));
    }
    let o_status = run(&["status", o]);
    let st = stdout(&o_status);
    assert!(
        st.contains(&format!("being written: shard 1/2 (pid {}", writer.id())),
        "{st}{}",
        stderr(&o_status)
    );
    writer.kill().unwrap(); // SIGKILL: the kernel releases the lock, the file stays
    writer.wait().unwrap();
    let st = stdout(&run(&["status", o]));
    assert!(
        st.contains("stale lock file: ")
            && st.contains(
                ".lock-shard-1-of-2 (no process holds it: a writer of shard 1/2 was killed)"
            )
            && !st.contains("being written"),
        "{st}"
    );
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

/// `--force` of another study's shard deleted the committed parts of a shard still running
/// (a reported defect: the directory ended with the rows of two studies, and the running one's
/// manifest listed parts that no longer existed).
#[test]
fn force_refuses_to_delete_what_another_process_is_writing() {
    let tmp = tempfile::tempdir().unwrap();
    let running = grid_study(tmp.path(), "running", 8, 5, 0.3);
    let other = grid_study(tmp.path(), "other", 4, 5, 0.3);
    let out = tmp.path().join("out");
    let o = out.to_str().unwrap();
    let mut first = slow_run(&running, &out, &["--shard", "0/2"]);
    wait_for_parts(&out, 1);
    let before = parts(&out);
    let forced = run(&[
        "run",
        other.to_str().unwrap(),
        "--out",
        o,
        "-q",
        "--shard",
        "1/2",
        "--force",
    ]);
    assert_eq!(code(&forced), 3, "{}", stderr(&forced));
    let e = stderr(&forced);
    assert!(
        e.contains("--force would delete results that another process is writing")
            && e.contains("shard 0/2")
            && e.contains(&format!("pid {}", first.id())),
        "{e}"
    );
    // Nothing of the running shard was deleted.
    for p in &before {
        assert!(p.exists(), "{} was deleted", p.display());
    }
    // This study's own other shard may still start over with --force: it deletes only its
    // own share.
    let own = run(&[
        "run",
        running.to_str().unwrap(),
        "--out",
        o,
        "-q",
        "--shard",
        "1/2",
        "--force",
    ]);
    assert_eq!(code(&own), 0, "{}", stderr(&own));
    let status = first.wait().unwrap();
    assert!(status.success(), "{status}");
    assert_eq!(read_table(&out).rows.len(), 40);
    // With nobody writing, --force of the other study deletes the first one.
    let forced = run(&["run", other.to_str().unwrap(), "--out", o, "-q", "--force"]);
    assert_eq!(code(&forced), 0, "{}", stderr(&forced));
    assert_eq!(read_table(&out).rows.len(), 20);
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
fn a_kill_9_keeps_the_runs_committed_by_time_and_resume_computes_only_the_missing_ones() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "timed", 10, 8, 0.3); // 80 runs, 4 s at 50 ms a run
    let reference_dir = tmp.path().join("reference");
    sweep_ok(&study, &reference_dir);
    let reference = read_table(&reference_dir);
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
    // The runs part of the block: the runs of the pieces of the killed session resolved again,
    // the others from the specs they were simulated with.
    assert_eq!(read_runs_table(&out), read_runs_table(&reference_dir));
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
    sweep_ok(&study, &reference);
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
    // The long table once survived --force, holding the old study's rows.
    let o = run(&["export", d, "--long"]);
    assert_eq!(code(&o), 0, "export: {}", stderr(&o));
    assert!(out.join("summary_long.parquet").is_file());
    // What other commands write (solver audit, sensitivity indices), a free lock of a shard,
    // and the user's own files.
    for sub in ["audit", "sensitivity", "critical"] {
        fs::create_dir_all(out.join(sub)).unwrap();
        fs::write(out.join(sub).join("part-00000.parquet"), "old").unwrap();
    }
    fs::write(out.join(".lock-shard-1-of-2"), "pid 1\n").unwrap();
    // A folder inside the summary: --force stopped at it ("Is a directory", exit 4) after
    // deleting the summary's parts, leaving the old study's manifest over nothing.
    fs::create_dir_all(out.join("summary/sub")).unwrap();
    fs::write(out.join("summary/sub/x.txt"), "x").unwrap();
    fs::write(out.join("notes.txt"), "my notes").unwrap();
    fs::create_dir_all(out.join("mine")).unwrap();
    fs::write(out.join("mine/keep.csv"), "1,2").unwrap();
    assert!(names_in(&out).contains(&"timeseries".to_owned()));
    let o = run(&["run", new.to_str().unwrap(), "--out", d, "-q", "--force"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert_eq!(
        names_in(&out),
        ["manifest.json", "mine", "notes.txt", "runs", "summary"]
    );
    assert_eq!(names_in(&out.join("summary")), ["part-00000.parquet"]);
    // The old study's runs table (three parts of two runs) is gone; the new one has one part.
    assert_eq!(names_in(&out.join("runs")), ["part-00000.parquet"]);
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

/// Reported defects: a part with a damaged page passed `status` and `--resume` (only the
/// report failed, on decoding); a truncated part made `--resume` fail with a bare Parquet
/// error; and `report`, `plot` and `export` read a copy of a part (every run twice) or a
/// part of another study that `status` and `run` refuse.
#[test]
fn damaged_parts_are_moved_aside_and_recomputed_and_stray_parts_are_never_read() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "damage", 4, 2, 0.4);
    let reference = tmp.path().join("reference");
    sweep_ok(&study, &reference);
    let expected = read_table(&reference);
    let out = tmp.path().join("out");
    let o = sweep(&study, &out, &["--rows-per-part", "2"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let d = out.to_str().unwrap();
    // Flip bytes in the middle of one part (inside a data page), truncate another.
    let flipped = out.join("summary/part-00001.parquet");
    let mut bytes = fs::read(&flipped).unwrap();
    let n = bytes.len();
    for b in &mut bytes[n / 3..n / 3 + 2] {
        *b ^= 0xFF;
    }
    fs::write(&flipped, bytes).unwrap();
    let truncated = out.join("summary/part-00003.parquet");
    let len = fs::metadata(&truncated).unwrap().len();
    fs::OpenOptions::new()
        .write(true)
        .open(&truncated)
        .unwrap()
        .set_len(len / 2)
        .unwrap();
    // And one cut to nothing, as a crash can leave it: it was "not a ridesweep part", which
    // `--resume` refused, where a part cut to 4 bytes or more was damaged and recomputed.
    fs::File::create(out.join("summary/part-00002.parquet")).unwrap();
    let o = run(&["status", d]);
    assert_eq!(code(&o), 1, "{}", stdout(&o));
    let s = stdout(&o);
    assert!(
        s.contains("missing run ids: 2-7")
            && s.matches("damaged: ").count() == 3
            && s.contains("--resume` moves it to"),
        "{s}"
    );
    // Exit 4 as `run`'s, the README's code of a damaged part (these said 3, a conflict).
    for cmd in [&["report", d][..], &["plot", d], &["export", d, "--long"]] {
        let o = run(cmd);
        assert_eq!(code(&o), 4, "{cmd:?}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("damaged part"),
            "{cmd:?}: {}",
            stderr(&o)
        );
    }
    // A plain run says what to do; --resume moves both aside and computes their runs again.
    let o = sweep(&study, &out, &[]);
    assert_eq!(code(&o), 4, "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--resume` moves it to"),
        "{}",
        stderr(&o)
    );
    let o = run(&["run", study.to_str().unwrap(), "--out", d, "--resume"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(stderr(&o).contains("is damaged"), "{}", stderr(&o));
    assert_eq!(
        names_in(&out.join("damaged")),
        [
            "part-00001.parquet",
            "part-00002.parquet",
            "part-00003.parquet"
        ]
    );
    assert_eq!(read_table(&out), expected);
    assert_eq!(code(&run(&["status", d])), 0);

    // A copy of a part under another part's name, then a part of another study.
    fs::copy(
        out.join("summary/part-00000.parquet"),
        out.join("summary/part-00004.parquet"),
    )
    .unwrap();
    for cmd in [&["report", d][..], &["export", d, "--long"], &["status", d]] {
        let o = run(cmd);
        assert_ne!(code(&o), 0, "{cmd:?}");
        let said = stderr(&o) + &stdout(&o);
        assert!(
            said.contains(
                "part-00004.parquet: not a ridesweep part (its name and its metadata disagree"
            ),
            "{cmd:?}: {said}"
        );
    }
    fs::remove_file(out.join("summary/part-00004.parquet")).unwrap();
    // A copy under a name that is not a part's was ignored by ridesweep (status complete) and
    // read by pyarrow's dataset and DuckDB's glob: every run of it twice.
    let copy = out.join("summary/part-00000 (1).parquet");
    fs::copy(out.join("summary/part-00000.parquet"), &copy).unwrap();
    for cmd in [&["status", d][..], &["export", d, "--long"], &["report", d]] {
        let o = run(cmd);
        assert_ne!(code(&o), 0, "{cmd:?}");
        let said = stderr(&o) + &stdout(&o);
        assert!(
            said.contains("part-00000 (1).parquet: not a ridesweep part (its name is not a part's"),
            "{cmd:?}: {said}"
        );
    }
    let o = run(&["run", study.to_str().unwrap(), "--out", d, "--resume"]);
    assert_eq!(code(&o), 3, "{}", stderr(&o));
    fs::remove_file(&copy).unwrap();
    assert_eq!(code(&run(&["status", d])), 0);
    let other = grid_study(tmp.path(), "other", 2, 1, 0.3);
    let elsewhere = tmp.path().join("elsewhere");
    sweep_ok(&other, &elsewhere);
    fs::copy(
        elsewhere.join("summary/part-00000.parquet"),
        out.join("summary/part-00000.parquet"),
    )
    .unwrap();
    let o = run(&["plot", d]);
    assert_eq!(code(&o), 3, "{}", stderr(&o));
    assert!(
        stderr(&o).contains("part-00000.parquet: a part of another study"),
        "{}",
        stderr(&o)
    );
}

/// A measured-road file edited between a kill and `--resume` was refused as "another revision
/// of the solver", which sent the user after the wrong cause.
#[test]
fn a_changed_road_file_is_named_when_resume_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let csv = tmp.path().join("road.csv");
    let rows: String = (0..=40)
        .map(|i| format!("{}.0,{:.4},{:.4}\n", i, 0.01 * (i % 3) as f64, 0.0))
        .collect();
    fs::write(&csv, format!("x_m,z_left_m,z_right_m\n{rows}")).unwrap();
    let study = tmp.path().join("m.json");
    fs::write(
        &study,
        r#"{ "name": "m", "vehicle": {"preset": "gaz66"},
  "road": { "kind": "measured", "file": "road.csv" }, "speed_kmh": 40, "t_max_s": 0.3,
  "sweep": [ { "grid": { "speed_kmh": [30, 40] } } ] }"#,
    )
    .unwrap();
    let out = tmp.path().join("out");
    sweep_ok(&study, &out);
    fs::write(
        &csv,
        format!("x_m,z_left_m,z_right_m\n{rows}").replace("2.0,0.0200", "2.0,0.0300"),
    )
    .unwrap();
    let o = sweep(&study, &out, &["--resume"]);
    assert_eq!(code(&o), 3, "{}", stderr(&o));
    assert!(
        stderr(&o).contains("the bytes of the road file")
            && stderr(&o).contains("road.csv differ")
            && !stderr(&o).contains("revision"),
        "{}",
        stderr(&o)
    );
}

/// `status` said "complete" with a part of the runs table deleted or truncated.
#[test]
fn status_reports_a_missing_or_unreadable_runs_table_part_and_resume_writes_it() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "runs-table", 3, 2, 0.3);
    let out = tmp.path().join("out");
    let o = sweep(&study, &out, &["--rows-per-part", "2"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let before = read_runs_table(&out);
    let d = out.to_str().unwrap();
    fs::remove_file(out.join("runs/part-00001.parquet")).unwrap();
    fs::write(out.join("runs/part-00002.parquet"), b"PAR1 cut").unwrap();
    let o = run(&["status", d]);
    assert_eq!(code(&o), 1, "{}", stdout(&o));
    let s = stdout(&o);
    assert!(
        s.contains("runs table: ")
            && s.contains("part-00001.parquet: missing")
            && s.contains("part-00002.parquet: unreadable"),
        "{s}"
    );
    let o = sweep(&study, &out, &["--resume"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert_eq!(code(&run(&["status", d])), 0);
    assert_eq!(read_runs_table(&out), before);
}

/// Waits until `path` exists (a pass has begun), at most 60 s.
fn wait_for(path: &Path) {
    let start = Instant::now();
    while !path.exists() {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "{} never appeared",
            path.display()
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// The batches of every Parquet file under `dir`, by path relative to it.
fn tables_under(dir: &Path) -> Vec<(PathBuf, Vec<arrow_array::RecordBatch>)> {
    let mut files = Vec::new();
    let mut stack = vec![dir.to_owned()];
    while let Some(d) = stack.pop() {
        for e in fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|e| e == "parquet") {
                files.push(p);
            }
        }
    }
    files.sort();
    files
        .into_iter()
        .map(|p| (p.strip_prefix(dir).unwrap().to_owned(), read_batches(&p)))
        .collect()
}

/// A signal during the critical-speed, audit or time-series pass waited for the simulations under
/// way: a critical-speed search of 2000-s runs held SIGTERM for 14 s and then wrote its part
/// (the stop message said its searches would be done again), an audit run likewise, and a
/// series under way ran to its end and exited 0. Now the simulations under way stop between two
/// solver steps, nothing of them is written, and the exit code is the signal's.
#[test]
fn a_signal_stops_the_simulations_under_way_in_every_pass_after_the_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let study = tmp.path().join("long.json");
    fs::write(
        &study,
        r#"{"name": "long", "vehicle": {"preset": "gaz66"},
  "road": {"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.5},
  "speed_kmh": 60, "t_max_s": 2000.0,
  "sweep": [{"grid": {"speed_kmh": [60]}},
            {"critical_speed": {"speed_kmh": [20, 100], "tolerance_kmh": 0.01},
             "grid": {"road.amplitude_m": [0.05]}}]}"#,
    )
    .unwrap();
    // Each pass's folder, and what shows that the pass is under way.
    let series_begun = |out: &Path| {
        fs::read_to_string(out.join("manifest.json"))
            .is_ok_and(|m| m.contains("\"time_series\"") && m.contains("\"complete\": false"))
    };
    type Begun<'a> = &'a dyn Fn(&Path) -> bool;
    let cases: [(&str, &[&str], Begun); 3] = [
        ("critical", &[], &|out: &Path| out.join("critical").is_dir()),
        (
            "audit",
            &[
                "--audit",
                "1",
                "--set",
                "sweep=[{\"grid\": {\"speed_kmh\": [60]}}]",
            ],
            &|out: &Path| out.join("audit").is_dir(),
        ),
        (
            "timeseries",
            &[
                "--set",
                "sweep=[{\"grid\": {\"speed_kmh\": [60]}}]",
                "--time-series",
                r#"{"runs": [0], "sample_dt_s": 0.05}"#,
            ],
            &series_begun,
        ),
    ];
    for (pass, extra, begun) in cases {
        let out = tmp.path().join(pass);
        let child = ridesweep()
            .args([
                "run",
                study.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ])
            .args(["--threads", "1", "-q"])
            .args(extra)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let start = Instant::now();
        while !begun(&out) {
            assert!(
                start.elapsed() < Duration::from_secs(60),
                "{pass} never began"
            );
            std::thread::sleep(Duration::from_millis(5));
        }
        // Into the simulations of the pass (a search takes some 20 s, the audit's tight run and
        // the series some 5 s).
        std::thread::sleep(Duration::from_millis(300));
        let sent = Instant::now();
        let k = Command::new("kill")
            .args(["-TERM".to_owned(), child.id().to_string()])
            .status()
            .unwrap();
        assert!(k.success());
        let o = child.wait_with_output().unwrap();
        let waited = sent.elapsed();
        assert_eq!(o.status.code(), Some(143), "{pass}: {}", stderr(&o));
        assert!(
            waited < Duration::from_secs(2),
            "{pass}: took {waited:?} to stop"
        );
        assert!(
            !out.join(pass).exists() || tables_under(&out.join(pass)).is_empty(),
            "{pass}: a file of the simulations under way was written after the signal"
        );
        // The stop message named the critical-speed combinations, not the audit under way.
        assert_eq!(
            stderr(&o).contains("the audit of 1 run was under way and is done again"),
            pass == "audit",
            "{pass}: {}",
            stderr(&o)
        );
        // `status` said complete (exit 0) after the stopped audit; it names it until an audit
        // ends.
        if pass == "audit" {
            let st = run(&["status", out.to_str().unwrap()]);
            assert_eq!(code(&st), 1, "{}", stdout(&st));
            assert!(
                stdout(&st).contains("audit: the audit of manifest.json (1 runs) did not end"),
                "{}",
                stdout(&st)
            );
            let mut resume: Vec<&str> = vec!["run", study.to_str().unwrap(), "--out"];
            resume.extend([out.to_str().unwrap(), "-q", "--resume", "--threads", "1"]);
            resume.extend_from_slice(extra);
            let r = run(&resume);
            assert_eq!(code(&r), 0, "{}", stderr(&r));
            let st = run(&["status", out.to_str().unwrap()]);
            assert_eq!(code(&st), 0, "{}", stdout(&st));
        }
    }
}

/// The first SIGTERM or SIGINT during the critical-speed or the time-series pass was ignored
/// (a reported defect: the process ran on and exited 0, and a second SIGINT ended it without
/// the command that continues). Now either pass stops at once with the signal's exit code and
/// the resume command, and `--resume` ends with the tables of an uninterrupted run.
#[test]
fn a_signal_during_the_critical_speed_or_time_series_pass_stops_it() {
    let tmp = tempfile::tempdir().unwrap();
    // 150 critical-speed searches on 1 thread, 1 to 2 s.
    let critical = tmp.path().join("critical.json");
    fs::write(
        &critical,
        r#"{"name": "crit", "vehicle": {"preset": "gaz66"},
  "road": {"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.5},
  "speed_kmh": 60, "t_max_s": 3.0,
  "sweep": [{"critical_speed": {"speed_kmh": [20, 100], "tolerance_kmh": 0.01},
             "grid": {"road.amplitude_m": {"linspace": [0.04, 0.09, 15]},
                      "road.wavelength_m": {"linspace": [5, 9, 10]}}}]}"#,
    )
    .unwrap();
    // 60 runs, each with its time series every 0.5 ms.
    let series = tmp.path().join("series.json");
    fs::write(
        &series,
        r#"{"name": "ts", "vehicle": {"preset": "gaz66"},
  "road": {"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.5},
  "speed_kmh": 60, "t_max_s": 5.0,
  "outputs": {"time_series": {"runs": {"every": 1}, "sample_dt_s": 0.0005}},
  "sweep": [{"grid": {"speed_kmh": {"linspace": [40, 90, 60]}}}]}"#,
    )
    .unwrap();
    for (study, pass, signal, exit) in [
        (&critical, "critical", "TERM", 143),
        (&series, "timeseries", "INT", 130),
    ] {
        let reference = tmp.path().join(format!("ref-{pass}"));
        let o = sweep(study, &reference, &["--threads", "1"]);
        assert_eq!(code(&o), 0, "{}", stderr(&o));
        let out = tmp.path().join(format!("out-{pass}"));
        let child = ridesweep()
            .args([
                "run",
                study.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ])
            .args(["--threads", "1", "-q"])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        wait_for(&out.join(pass));
        let sent = Instant::now();
        let k = Command::new("kill")
            .args([format!("-{signal}"), child.id().to_string()])
            .status()
            .unwrap();
        assert!(k.success());
        let o = child.wait_with_output().unwrap();
        let waited = sent.elapsed();
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(exit), "{pass}: {e}");
        assert!(
            waited < Duration::from_secs(2),
            "{pass}: took {waited:?} to stop"
        );
        assert!(
            e.contains(&format!("stopped by SIG{signal}")) && e.contains("--resume"),
            "{pass}: {e}"
        );
        if pass == "critical" {
            assert!(
                e.contains(
                    "critical-speed combinations committed (the searches under way are done again)"
                ),
                "{e}"
            );
        }
        let before = tables_under(&out.join(pass)).len();
        let all = tables_under(&reference.join(pass)).len();
        assert!(
            before < all,
            "{pass}: {before} of {all} files before the resume"
        );
        // status said complete (exit 0) with the critical-speed table or time series missing.
        let st = run(&["status", out.to_str().unwrap()]);
        assert_eq!(code(&st), 1, "{}", stdout(&st));
        let says = if pass == "critical" {
            // 150 combinations in 50 parts of 3: the stop loses the part under way only.
            "parts of the critical/ table missing (part-000"
        } else {
            "time series: the pass of manifest.json (60 runs selected) did not end"
        };
        assert!(stdout(&st).contains(says), "{}", stdout(&st));
        let r = run(&[
            "run",
            study.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "-q",
            "--resume",
        ]);
        assert_eq!(code(&r), 0, "{pass}: {}", stderr(&r));
        let st = run(&["status", out.to_str().unwrap()]);
        assert_eq!(code(&st), 0, "{pass}: {}", stdout(&st));
        assert_eq!(read_table(&out), read_table(&reference), "{pass}");
        let (got, want) = (
            tables_under(&out.join(pass)),
            tables_under(&reference.join(pass)),
        );
        assert_eq!(got.len(), want.len(), "{pass}");
        for ((pg, bg), (pw, bw)) in got.iter().zip(&want) {
            assert_eq!(pg, pw);
            assert!(bg == bw, "{pass}: {} differs", pg.display());
        }
    }
}

/// A part of this study copied from a directory with another part size was counted by
/// `status` and read by `export` (a reported defect; `--resume` refused it): every reader now
/// refuses it as not part of the dataset.
#[test]
fn a_part_of_another_part_size_is_not_part_of_the_dataset() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "rpp", 8, 5, 0.3);
    let (small, large) = (tmp.path().join("small"), tmp.path().join("large"));
    for (out, rpp) in [(&small, "5"), (&large, "20")] {
        let o = sweep(&study, out, &["--rows-per-part", rpp]);
        assert_eq!(code(&o), 0, "{}", stderr(&o));
    }
    // The small dataset loses part 1 (runs 5..10); the large one's part 1 (runs 20..40) takes
    // its name.
    fs::copy(
        large.join("summary/part-00001.parquet"),
        small.join("summary/part-00001.parquet"),
    )
    .unwrap();
    let o = run(&["status", small.to_str().unwrap()]);
    assert_eq!(code(&o), 1, "{}", stdout(&o));
    assert!(
        stdout(&o).contains("written with 20 runs per part, not this dataset's 5"),
        "{}",
        stdout(&o)
    );
    let o = run(&["export", small.to_str().unwrap(), "--long"]);
    assert_eq!(code(&o), 3, "{}", stderr(&o));
}

/// SIGTERM while a long run is under way commits the runs that are finished at once and exits
/// 143: the long run is abandoned (`--resume` computes it). Before, the signal waited for the
/// runs under way, so a run longer than Slurm's KillWait lost every finished run to the SIGKILL
/// that followed (reported by a Slurm review).
#[test]
fn sigterm_does_not_wait_for_a_long_run_and_keeps_the_finished_ones() {
    let tmp = tempfile::tempdir().unwrap();
    let study = tmp.path().join("long.json");
    // Run 0 takes hours at a 10 µs step; runs 1-7 some 50 ms each.
    fs::write(
        &study,
        r#"{"name": "long", "vehicle": {"preset": "gaz66"},
 "road": {"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.5},
 "speed_kmh": 60, "t_max_s": 1.0, "solver": {"step_s": 1e-5},
 "sweep": [{"zip": {"t_max_s": [86400, 1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.6]}}]}"#,
    )
    .unwrap();
    let out = tmp.path().join("out");
    let mut child = ridesweep()
        .args([
            "run",
            study.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args(["--threads", "2", "-q"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The short runs end within a second or so on the second thread.
    std::thread::sleep(Duration::from_secs(4));
    let k = Command::new("kill")
        .args(["-TERM".to_owned(), child.id().to_string()])
        .status()
        .unwrap();
    assert!(k.success());
    let sent = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if sent.elapsed() > Duration::from_secs(60) {
            child.kill().unwrap();
            panic!("still running 60 s after SIGTERM: it waits for the long run");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let o = child.wait_with_output().unwrap();
    assert_eq!(status.code(), Some(143), "{}", stderr(&o));
    assert!(stderr(&o).contains("continue with:"), "{}", stderr(&o));
    let done: Vec<u64> = read_table(&out).rows.keys().copied().collect();
    assert_eq!(
        done,
        (1..8).collect::<Vec<u64>>(),
        "the finished runs are committed"
    );
    let o = run(&["status", out.to_str().unwrap()]);
    assert_eq!(code(&o), 1, "{}", stdout(&o));
}

#[test]
fn two_writers_of_different_shards_started_together_never_mix_two_studies() {
    // Two shards of one directory hold different shard locks; started at the same moment into
    // a fresh directory, both found it empty, and in 4 of 6 trials a study and its twin with
    // another `t_max_s` (or another `--rows-per-part`) both wrote there and exited 0.
    let tmp = tempfile::tempdir().unwrap();
    let one = grid_study(tmp.path(), "twin", 10, 4, 0.4);
    let other = tmp.path().join("twin-other.json");
    fs::write(
        &other,
        fs::read_to_string(&one)
            .unwrap()
            .replace("\"t_max_s\": 0.4", "\"t_max_s\": 0.5"),
    )
    .unwrap();
    for trial in 0..8 {
        let out = tmp.path().join(format!("out{trial}"));
        let start = |study: &Path, shard: &str, rows: &str| {
            ridesweep()
                .args([
                    "run",
                    study.to_str().unwrap(),
                    "--out",
                    out.to_str().unwrap(),
                ])
                .args(["--shard", shard, "--rows-per-part", rows, "--resume", "-q"])
                .args(["--threads", "1"])
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap()
        };
        // Even trials: two studies; odd trials: one study with two part sizes.
        let (a, b) = if trial % 2 == 0 {
            (start(&one, "0/2", "5"), start(&other, "1/2", "5"))
        } else {
            (start(&one, "0/2", "5"), start(&one, "1/2", "10"))
        };
        let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
        let codes = (a.status.code(), b.status.code());
        assert!(
            codes == (Some(0), Some(3)) || codes == (Some(3), Some(0)),
            "trial {trial}: exit codes {codes:?}: {} / {}",
            stderr(&a),
            stderr(&b)
        );
        let o = run(&["status", out.to_str().unwrap()]);
        assert!(
            !stdout(&o).contains("not part of this dataset"),
            "trial {trial}: {}",
            stdout(&o)
        );
    }
}

#[test]
fn a_time_series_pass_left_by_another_split_is_superseded_by_one_that_covers_it() {
    // Shard 1/2's time-series pass was stopped (its manifest says it did not end), then the
    // sweep was finished unsharded: `status` said incomplete for good, and only `--shard 1/2
    // --resume`, which its message did not name, cleared it.
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "split", 10, 4, 0.4);
    let out = tmp.path().join("out");
    // Run 7 is in part 1, shard 1/2's.
    let series = r#"{"runs": [3, 7], "sample_dt_s": 0.01}"#;
    let o = sweep(
        &study,
        &out,
        &[
            "--shard",
            "1/2",
            "--rows-per-part",
            "5",
            "--time-series",
            series,
        ],
    );
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    stop_series_pass(&out, "manifest-shard-1-of-2.json");
    let o = run(&["status", out.to_str().unwrap()]);
    assert_eq!(code(&o), 1, "a pass that did not end: {}", stdout(&o));
    // The share's own line says so too (it said "complete").
    let share = stdout(&o)
        .lines()
        .find(|l| l.trim_start().starts_with("manifest-shard-1-of-2.json"))
        .map(str::to_owned)
        .unwrap_or_default();
    assert!(
        share
            .contains("20/20 runs done, 0 failed, runs complete, its time-series pass did not end"),
        "{}",
        stdout(&o)
    );
    // Shard 0/2 at the same step does not cover it.
    let o = sweep(
        &study,
        &out,
        &[
            "--shard",
            "0/2",
            "--rows-per-part",
            "5",
            "--time-series",
            series,
        ],
    );
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let o = run(&["status", out.to_str().unwrap()]);
    assert_eq!(code(&o), 1, "{}", stdout(&o));
    assert!(
        stdout(&o).contains("manifest-shard-1-of-2.json"),
        "{}",
        stdout(&o)
    );
    // The whole study at the same step writes every series the stopped pass selected.
    let o = sweep(&study, &out, &["--resume", "--time-series", series]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let o = run(&["status", out.to_str().unwrap()]);
    assert_eq!(code(&o), 0, "{}", stdout(&o));
}

#[test]
fn status_reports_a_damaged_critical_part_or_time_series_and_resume_rewrites_it() {
    // A truncated critical/ part stopped `status` with an I/O error (exit 4); a truncated
    // time-series file passed for complete (exit 0), and a glob reader failed on it.
    let tmp = tempfile::tempdir().unwrap();
    let study = tmp.path().join("both.json");
    fs::write(
        &study,
        r#"{"name": "both", "vehicle": {"preset": "gaz66"},
  "road": {"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.2},
  "speed_kmh": 60, "t_max_s": 1.0,
  "outputs": {"time_series": {"runs": [1, 4], "sample_dt_s": 0.01}},
  "sweep": [{"grid": {"speed_kmh": {"linspace": [40, 90, 6]}}},
            {"critical_speed": {"speed_kmh": [20, 100], "tolerance_kmh": 0.5, "scan_points": 5},
             "grid": {"road.amplitude_m": [0.05, 0.08]}}]}"#,
    )
    .unwrap();
    let out = tmp.path().join("out");
    let reference = tmp.path().join("ref");
    sweep_ok(&study, &reference);
    for damaged in [
        "critical/part-00000.parquet",
        "timeseries/run_id=4/part-00000.parquet",
    ] {
        let _ = fs::remove_dir_all(&out);
        sweep_ok(&study, &out);
        let file = out.join(damaged);
        let len = fs::metadata(&file).unwrap().len();
        fs::OpenOptions::new()
            .write(true)
            .open(&file)
            .unwrap()
            .set_len(len / 2)
            .unwrap();
        let cut = fs::read(&file).unwrap();
        let critical = damaged.starts_with("critical/");
        let o = run(&["status", out.to_str().unwrap()]);
        assert_eq!(code(&o), 1, "{damaged}: {}{}", stdout(&o), stderr(&o));
        assert!(stdout(&o).contains(damaged), "{damaged}: {}", stdout(&o));
        if critical {
            // `status` promised the move to damaged/ that `--resume` did not make (it
            // overwrote the part); `plot` printed Parquet's bare error.
            assert!(
                stdout(&o).contains("and searches its combinations again"),
                "{}",
                stdout(&o)
            );
            let o = run(&["plot", out.to_str().unwrap()]);
            assert_eq!(code(&o), 4, "{}", stderr(&o));
            assert!(stderr(&o).contains("damaged part"), "{}", stderr(&o));
        }
        let o = sweep(&study, &out, &["--resume"]);
        assert_eq!(code(&o), 0, "{damaged}: {}", stderr(&o));
        if critical {
            let kept = out.join("damaged/critical-part-00000.parquet");
            assert!(stderr(&o).contains("is damaged"), "{}", stderr(&o));
            assert_eq!(fs::read(&kept).unwrap(), cut, "the damaged part is kept");
        }
        let o = run(&["status", out.to_str().unwrap()]);
        assert_eq!(code(&o), 0, "{damaged}: {}", stdout(&o));
        assert_eq!(
            fs::read(&file).unwrap(),
            fs::read(reference.join(damaged)).unwrap(),
            "{damaged} written again as it was"
        );
    }
}

#[test]
fn a_finished_share_whose_pass_rewrites_series_supersedes_a_later_stopped_pass() {
    // The whole study ended its pass at one step; shard 1/2 then began one at another step and
    // was stopped; the whole study resumed at its step rewrote those series but left its
    // manifest's time as it was, so the stopped pass stayed "did not end" for good.
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "later", 10, 4, 0.4);
    let out = tmp.path().join("out");
    let whole = r#"{"runs": [3, 7], "sample_dt_s": 0.02}"#;
    let o = sweep(
        &study,
        &out,
        &["--rows-per-part", "5", "--time-series", whole],
    );
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    // Manifest times are in seconds.
    std::thread::sleep(Duration::from_millis(1100));
    let other = r#"{"runs": [3, 7], "sample_dt_s": 0.01}"#;
    let o = sweep(
        &study,
        &out,
        &["--shard", "1/2", "--resume", "--time-series", other],
    );
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    stop_series_pass(&out, "manifest-shard-1-of-2.json");
    let o = run(&["status", out.to_str().unwrap()]);
    assert_eq!(code(&o), 1, "{}", stdout(&o));
    std::thread::sleep(Duration::from_millis(1100));
    let o = sweep(&study, &out, &["--resume", "--time-series", whole]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let o = run(&["status", out.to_str().unwrap()]);
    assert_eq!(code(&o), 0, "{}", stdout(&o));
}

/// A long table exported while the sweep was unfinished stayed beside the finished parts,
/// unmarked, after the other shard ran (`status` said complete; the table held half the runs).
/// It now says how many runs it holds of how many, the session that adds runs removes it, and
/// `status` names a stale one (here a copy put back by hand) without failing the results.
#[test]
fn a_long_table_of_an_unfinished_sweep_is_marked_removed_by_the_next_session_and_named_stale() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "long", 4, 2, 0.05);
    let out = tmp.path().join("out");
    let d = out.to_str().unwrap();
    let o = sweep(&study, &out, &["--rows-per-part", "2", "--shard", "0/2"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let o = run(&["export", d, "--long"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let long = out.join("summary_long.parquet");
    let kv = kv_metadata(&long);
    assert_eq!(kv["ridesweep.long.runs"], "4");
    assert_eq!(kv["ridesweep.long.study_runs"], "8");
    let half = fs::read(&long).unwrap();
    let o = sweep(&study, &out, &["--rows-per-part", "2", "--shard", "1/2"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(!long.exists(), "the stale long table is removed");
    // A session with nothing to compute keeps a table of every run.
    let o = run(&["export", d, "--long"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert_eq!(kv_metadata(&long)["ridesweep.long.runs"], "8");
    let o = sweep(&study, &out, &["--rows-per-part", "2", "--resume"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(long.is_file());
    let o = run(&["status", d]);
    assert_eq!(code(&o), 0, "{}", stdout(&o));
    assert!(!stdout(&o).contains("long table"), "{}", stdout(&o));
    fs::write(&long, half).unwrap();
    let o = run(&["status", d]);
    assert_eq!(code(&o), 0, "{}", stdout(&o));
    assert!(
        stdout(&o).contains("summary_long.parquet holds 4 of the study's 8 runs, 8 are done now"),
        "{}",
        stdout(&o)
    );
}

/// Marks the time-series pass of the manifest `name` in `out` as begun and not ended, as a
/// stop during the pass leaves it.
fn stop_series_pass(out: &Path, name: &str) {
    let mut m = manifest(out, name);
    m["time_series"]["complete"] = serde_json::Value::Bool(false);
    fs::write(out.join(name), serde_json::to_string_pretty(&m).unwrap()).unwrap();
}

/// SIGINT or SIGTERM during `export --long` left `.NAME.tmp` beside the user's files (found by
/// a review): the file being written is deleted, and the exit code says which signal it was.
#[test]
fn a_signal_during_export_deletes_the_file_it_was_writing() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "big", 100, 60, 0.001);
    let out = tmp.path().join("out");
    sweep_ok(&study, &out);
    let mut stopped = 0;
    for (signal, exit) in [("INT", 130), ("TERM", 143)] {
        let long = tmp.path().join(format!("long-{signal}.parquet"));
        let partial = tmp.path().join(format!(".long-{signal}.parquet.tmp"));
        let child = ridesweep()
            .args(["export", out.to_str().unwrap(), "--long", "--out"])
            .arg(&long)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let start = Instant::now();
        while !partial.exists() && start.elapsed() < Duration::from_secs(60) {
            std::thread::sleep(Duration::from_millis(2));
        }
        assert!(partial.exists(), "the export wrote no temporary file");
        let k = Command::new("kill")
            .args([format!("-{signal}"), child.id().to_string()])
            .status()
            .unwrap();
        assert!(k.success());
        let o = child.wait_with_output().unwrap();
        // The export may have finished between the look and the signal.
        if o.status.code() == Some(0) {
            assert!(long.is_file());
            continue;
        }
        assert_eq!(o.status.code(), Some(exit), "{}", stderr(&o));
        assert!(
            stderr(&o).contains(&format!("stopped by SIG{signal}; deleted the 1 file(s)")),
            "{}",
            stderr(&o)
        );
        assert!(!partial.exists() && !long.exists());
        stopped += 1;
    }
    assert!(stopped > 0, "every export finished before its signal");
}

/// A directory whose manifest records the critical-speed table in the earlier cut (1000
/// combinations to a part, no `critical_cut`) was reported complete by `status` while
/// `--resume` searched it again (found by a review): `status` names it and exits 1, and the
/// resume records the current cut.
#[test]
fn status_names_a_critical_table_of_the_earlier_cut_until_a_resume() {
    let tmp = tempfile::tempdir().unwrap();
    let study = tmp.path().join("crit.json");
    fs::write(
        &study,
        r#"{"name": "crit", "vehicle": {"preset": "gaz66"},
  "road": {"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.2},
  "speed_kmh": 60, "t_max_s": 1.0,
  "sweep": [{"critical_speed": {"speed_kmh": [20, 100], "tolerance_kmh": 1.0, "scan_points": 5},
             "grid": {"road.amplitude_m": [0.05, 0.08, 0.1]}}]}"#,
    )
    .unwrap();
    let out = tmp.path().join("out");
    sweep_ok(&study, &out);
    let mut m = manifest(&out, "manifest.json");
    assert_eq!(m["study"]["critical_cut"], 2);
    assert_eq!(m["study"]["critical_parts"], 3);
    m["study"].as_object_mut().unwrap().remove("critical_cut");
    fs::write(
        out.join("manifest.json"),
        serde_json::to_string_pretty(&m).unwrap(),
    )
    .unwrap();
    let o = run(&["status", out.to_str().unwrap()]);
    assert_eq!(code(&o), 1, "{}", stdout(&o));
    assert!(
        stdout(&o).contains("critical/ table is in the parts of an earlier version"),
        "{}",
        stdout(&o)
    );
    let o = sweep(&study, &out, &["--resume"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert_eq!(manifest(&out, "manifest.json")["study"]["critical_cut"], 2);
    let o = run(&["status", out.to_str().unwrap()]);
    assert_eq!(code(&o), 0, "{}", stdout(&o));
}

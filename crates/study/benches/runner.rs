//! Runner overhead benchmark (`make bench`): `run_study` on a 100,000-run sine study, writing
//! Parquet parts and manifests, against the same runs simulated by the core alone (expanded
//! and solved on the same rayon pool, results dropped), in the same process and run.

use std::path::Path;
use std::time::Instant;

use rayon::prelude::*;
use ridesweep_study::Study;
use ridesweep_study::output::Outcome;
use ridesweep_study::runner::{Executor, Faults, RunOptions, run_study, thread_pool};

const STUDY: &str = r#"{
  "name": "bench-100k",
  "vehicle": { "preset": "gaz66" },
  "road": { "kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.5 },
  "speed_kmh": 60,
  "t_max_s": 5.0,
  "sweep": [ { "grid": {
      "road.amplitude_m": { "linspace": [0.03, 0.08, 100] },
      "speed_kmh": { "linspace": [40, 90, 1000] } } } ]
}"#;

fn main() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("bench-100k.json");
    std::fs::write(&path, STUDY).expect("write study");
    let study = Study::load(&path).expect("valid study");
    let n = study.run_count();
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
    println!("runner overhead: {n} runs (sine road, 5 s each, default solver), {threads} threads");

    let pool = thread_pool(Some(threads)).expect("pool");
    let faults = Faults::default();
    let exec = Executor::new(&study, threads, &faults);
    let start = Instant::now();
    let ok: u64 = pool.install(|| {
        (0..n)
            .into_par_iter()
            .map(|id| u64::from(matches!(exec.execute(id).outcome, Outcome::Ok(_))))
            .sum()
    });
    let core_s = start.elapsed().as_secs_f64();
    assert_eq!(ok, n, "every bench run succeeds");

    let out = dir.path().join("out");
    let opts = RunOptions {
        threads: Some(threads),
        ..RunOptions::new(out.clone())
    };
    let start = Instant::now();
    let report = run_study(&study, &opts).expect("run succeeds");
    let runner_s = start.elapsed().as_secs_f64();
    assert_eq!(report.ok, n);
    let bytes = dir_size(&out.join("summary"));
    println!(
        "{:<44} {:>10.0} runs/s  ({core_s:.1} s)",
        "core alone (expand + simulate, no output)",
        n as f64 / core_s
    );
    println!(
        "{:<44} {:>10.0} runs/s  ({runner_s:.1} s, {:.1} MB of Parquet)",
        "ridesweep run (with Parquet and manifest)",
        n as f64 / runner_s,
        bytes as f64 / 1e6
    );
    println!(
        "runner overhead: {:+.1} % (target < 5 %)",
        100.0 * (runner_s / core_s - 1.0)
    );
}

fn dir_size(p: &Path) -> u64 {
    std::fs::read_dir(p).map_or(0, |rd| {
        rd.filter_map(|e| e.ok())
            .filter_map(|e| e.metadata().ok())
            .map(|m| m.len())
            .sum()
    })
}

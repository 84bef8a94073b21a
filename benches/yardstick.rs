//! The yardstick of the solver and `ridesweep run` end to end against it (`make bench`).
//!
//! In one run, on 2 threads:
//!
//! 1. **Yardstick**: a lean fixed-step RK4 loop over the 20,000-speed sine sweep of the
//!    published road (q = 0.065 m, L = 7 m, t0 = 0.5 s, 40-90 km/h, 5 s) with rayon, dt
//!    1.5 ms, the contact states frozen within a step and switched after it (the switch time
//!    interpolated linearly in `Rbar` between the two steps), nothing recorded but `T_LC`.
//! 2. `ridesweep run` end to end (process start, study expansion, runs, Parquet) on the same
//!    sweep as a study file, `--threads 2`.
//! 3. `ridesweep run` end to end on ISO 8608 class C, 60 km/h, 5 s, correlated tracks, seeds
//!    1-20 (road set-up included), with a point contact and with the 0.3 m moving-average
//!    envelope, each at the default and at the tightest solver setting.
//! 4. The fixed cost of one such invocation: `ridesweep run` on 20 runs that simulate almost
//!    nothing (a sine of zero height for 1 ms), the process start, study, thread pool, lock, manifest
//!    and two Parquet tables written durably. The ISO lines print their cost in sine runs as
//!    measured and net of this fixed cost, which the 20,000-run sine sweep spreads thinly and
//!    a 20-run study does not.
//!
//! Wall clock on a shared machine is noisy, so every rate is the best of `REPS` repetitions,
//! the sides alternating, and the spread (slowest / fastest) is printed beside it. `T_LC`
//! errors are against a tight setting of ridesweep's own solver (0.5 ms, 8 nodes on the sine
//! road, on every 10th speed; a fixed step of 46.9 µs (128 per shortest wavelength at 60
//! km/h, whatever the step rule would choose) with 8 nodes on the random roads, on all 20
//! seeds).

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use arrow_array::{Array, Float64Array, UInt64Array};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use rayon::prelude::*;
use ridesweep_core::model::{ContactState, LinearSystem, NQ, NX, axle_inputs, tyre_points};
use ridesweep_core::published::SINE_ROAD;
use ridesweep_core::{Road, RunInput, Settings, Sine, Solver, Vehicle, statics};

/// Speeds of the sine sweep.
const SPEEDS: usize = 20_000;
/// Repetitions of every timed side.
const REPS: usize = 3;
/// Threads of every side.
const THREADS: usize = 2;
/// Step of the yardstick [s].
const DT_S: f64 = 0.0015;

fn speeds_kmh() -> Vec<f64> {
    (0..SPEEDS)
        .map(|i| 40.0 + 50.0 * i as f64 / (SPEEDS - 1) as f64)
        .collect()
}

/// The lean loop's view of the vehicle: the linear system of every contact state and the
/// tyre constants.
struct Lean {
    vehicle: Vehicle,
    systems: Vec<LinearSystem>,
    x0: [f64; NX],
    k_l: [f64; 4],
    c_l: [f64; 4],
}

impl Lean {
    fn new() -> Self {
        let vehicle = Vehicle::gaz66();
        Self {
            systems: (0..16u8)
                .map(|s| LinearSystem::new(&vehicle, ContactState(s)))
                .collect(),
            x0: statics::initial_state(&vehicle),
            k_l: [vehicle.k_lf, vehicle.k_lf, vehicle.k_lr, vehicle.k_lr],
            c_l: [vehicle.c_lf, vehicle.c_lf, vehicle.c_lr, vehicle.c_lr],
            vehicle,
        }
    }

    /// `T_LC` per wheel [s] of one run at `v` [m/s]: classical RK4 at `DT_S`.
    fn t_lc(&self, v: f64) -> [f64; 4] {
        let (q, l, t0, t_max) = SINE_ROAD;
        let x0 = v * t0;
        let k = std::f64::consts::TAU / l;
        let off = [
            0.0,
            0.0,
            self.vehicle.wheelbase_m(),
            self.vehicle.wheelbase_m(),
        ];
        // Road height and vertical velocity under the front and the rear axle (both tracks
        // are the same sine).
        let road = |t: f64| -> ([f64; 4], [f64; 4]) {
            let mut z = [0.0; 4];
            let mut zd = [0.0; 4];
            for j in [0, 2] {
                let x = v * t - off[j] - x0;
                if x >= 0.0 {
                    let (s, c) = (k * x).sin_cos();
                    z[j] = q * s;
                    zd[j] = q * k * v * c;
                }
                z[j + 1] = z[j];
                zd[j + 1] = zd[j];
            }
            (z, zd)
        };
        let inputs = |z: &[f64; 4], zd: &[f64; 4]| {
            axle_inputs(&std::array::from_fn(|j| {
                self.k_l[j] * z[j] + self.c_l[j] * zd[j]
            }))
        };
        let rbar = |x: &[f64; NX], z: &[f64; 4], zd: &[f64; 4]| -> [f64; 4] {
            let (p, pd) = (
                tyre_points(&self.vehicle, &x[..NQ]),
                tyre_points(&self.vehicle, &x[NQ..]),
            );
            std::array::from_fn(|j| self.k_l[j] * (z[j] - p[j]) + self.c_l[j] * (zd[j] - pd[j]))
        };
        let mut x = self.x0;
        let mut s = ContactState::ALL;
        let mut t = 0.0;
        let (mut z, mut zd) = road(0.0);
        let mut u0 = inputs(&z, &zd);
        let mut g0 = rbar(&x, &z, &zd);
        let mut left_at = [0.0f64; 4];
        let mut t_lc = [0.0f64; 4];
        let n = (t_max / DT_S).round() as usize;
        for i in 1..=n {
            let t1 = i as f64 * DT_S;
            let h = t1 - t;
            let sys = &self.systems[s.0 as usize];
            let (zm, zdm) = road(t + 0.5 * h);
            let um = inputs(&zm, &zdm);
            (z, zd) = road(t1);
            let u1 = inputs(&z, &zd);
            let k1 = sys.derivative(&x, &u0);
            let k2 = sys.derivative(&std::array::from_fn(|r| x[r] + 0.5 * h * k1[r]), &um);
            let k3 = sys.derivative(&std::array::from_fn(|r| x[r] + 0.5 * h * k2[r]), &um);
            let k4 = sys.derivative(&std::array::from_fn(|r| x[r] + h * k3[r]), &u1);
            x = std::array::from_fn(|r| x[r] + h / 6.0 * (k1[r] + 2.0 * (k2[r] + k3[r]) + k4[r]));
            let g1 = rbar(&x, &z, &zd);
            for j in 0..4 {
                let on = s.touches(j);
                if (on && g1[j] < 0.0) || (!on && g1[j] >= 0.0) {
                    let te = t + h * (g0[j] / (g0[j] - g1[j])).clamp(0.0, 1.0);
                    if on {
                        left_at[j] = te;
                    } else {
                        t_lc[j] += te - left_at[j];
                    }
                    s = s.flipped(j);
                }
            }
            for j in 0..4 {
                if !s.touches(j) && i == n {
                    t_lc[j] += t1 - left_at[j];
                }
            }
            (t, u0, g0) = (t1, u1, g1);
        }
        t_lc
    }
}

/// `T_LC` of ridesweep's core at a tight setting on the speeds `kmh`, on `THREADS` threads.
fn tight_sine(kmh: &[f64]) -> Vec<[f64; 4]> {
    let (q, l, t0, t_max) = SINE_ROAD;
    kmh.par_iter()
        .map_init(
            || Solver::new(&Vehicle::gaz66(), Settings::exponential(0.0005, 8)).expect("ok"),
            |solver, &kmh| {
                let v = kmh / 3.6;
                let road = Road::both(Sine::new(q, l, v * t0).expect("road"));
                let r = solver
                    .simulate(&RunInput {
                        road: &road,
                        speed_m_s: v,
                        t_max_s: t_max,
                    })
                    .expect("run");
                std::array::from_fn(|j| r.wheels[j].t_lc_s)
            },
        )
        .collect()
}

/// Runs `ridesweep run` on `study` into `out` on `THREADS` threads: wall seconds.
fn ridesweep_run(bin: &Path, study: &Path, out: &Path) -> f64 {
    let start = Instant::now();
    let status = Command::new(bin)
        .arg("run")
        .arg(study)
        .arg("--out")
        .arg(out)
        .args(["--threads", &THREADS.to_string(), "--quiet", "--force"])
        .status()
        .expect("ridesweep starts");
    let s = start.elapsed().as_secs_f64();
    assert!(status.success(), "ridesweep run {} failed", study.display());
    s
}

/// `T_LC` per wheel of every run of a result, in run order.
fn read_t_lc(out: &Path) -> Vec<[f64; 4]> {
    let mut rows: Vec<(u64, [f64; 4])> = Vec::new();
    let mut parts: Vec<PathBuf> = std::fs::read_dir(out.join("summary"))
        .expect("summary")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "parquet"))
        .collect();
    parts.sort();
    for part in parts {
        let reader = ParquetRecordBatchReaderBuilder::try_new(File::open(&part).expect("part"))
            .expect("parquet")
            .build()
            .expect("reader");
        for batch in reader {
            let batch = batch.expect("batch");
            let col = |name: &str| -> &Float64Array {
                batch
                    .column_by_name(name)
                    .and_then(|c| c.as_any().downcast_ref::<Float64Array>())
                    .unwrap_or_else(|| panic!("{name} is a Float64 column"))
            };
            let ids = batch
                .column_by_name("run_id")
                .and_then(|c| c.as_any().downcast_ref::<UInt64Array>())
                .expect("run_id is a UInt64 column");
            let t: Vec<&Float64Array> = (1..=4).map(|j| col(&format!("t_lc_{j}_s"))).collect();
            for i in 0..batch.num_rows() {
                rows.push((ids.value(i), std::array::from_fn(|j| t[j].value(i))));
            }
        }
    }
    rows.sort_by_key(|r| r.0);
    rows.into_iter().map(|r| r.1).collect()
}

/// Worst `|a - b|` over runs and wheels.
fn worst(a: &[[f64; 4]], b: &[[f64; 4]]) -> f64 {
    errors(a, b).into_iter().fold(0.0, f64::max)
}

/// `max_j |a_j - b_j|` per run.
fn errors(a: &[[f64; 4]], b: &[[f64; 4]]) -> Vec<f64> {
    assert_eq!(a.len(), b.len(), "the same runs");
    a.iter()
        .zip(b)
        .map(|(x, y)| (0..4).map(|j| (x[j] - y[j]).abs()).fold(0.0, f64::max))
        .collect()
}

/// The worst error, where it is, and how many runs exceed 1e-6 s and 1e-4 s.
fn describe(a: &[[f64; 4]], b: &[[f64; 4]], kmh: &[f64]) -> String {
    let e = errors(a, b);
    let (i, w) = e
        .iter()
        .copied()
        .enumerate()
        .fold((0, 0.0), |m, (i, x)| if x > m.1 { (i, x) } else { m });
    let over = |lim: f64| e.iter().filter(|&&x| x > lim).count();
    // The worst error of a fixed-step loop sits at one grazing speed (a flight that barely
    // opens, where `T_LC` moves with the square root of any error), so the median and the
    // 99th percentile say more about the bulk of the sweep.
    let mut sorted = e.clone();
    sorted.sort_by(f64::total_cmp);
    let pct = |p: f64| sorted[((sorted.len() - 1) as f64 * p).round() as usize];
    format!(
        "{w:>12.3e} at {:.4} km/h; median {:.1e}, 99th pct {:.1e}; runs above 1e-6 s: {}, above 1e-4 s: {} of {}",
        kmh[i],
        pct(0.5),
        pct(0.99),
        over(1e-6),
        over(1e-4),
        e.len()
    )
}

/// Best and slowest of a list of wall times.
fn best_and_spread(times: &[f64]) -> (f64, f64) {
    let best = times.iter().copied().fold(f64::INFINITY, f64::min);
    let worst = times.iter().copied().fold(0.0, f64::max);
    (best, worst / best)
}

fn iso_study(path: &Path, envelope: bool, tight: bool) {
    let seeds: Vec<String> = (1..=20).map(|s| s.to_string()).collect();
    let seeds = seeds.join(", ");
    let tyre = if envelope {
        r#""tyre": { "envelope": "moving_average", "length_m": 0.3 },"#
    } else {
        ""
    };
    let solver = if tight {
        r#""solver": { "step_s": 0.0000469, "nodes": 8, "points_per_wavelength": 1 },"#
    } else {
        ""
    };
    std::fs::write(
        path,
        format!(
            r#"{{ "name": "bench-iso", "vehicle": {{ "preset": "gaz66" }},
  "road": {{ "kind": "iso8608", "class": "C", "tracks": "correlated", "start_s": 0.2 }},
  {tyre} {solver}
  "speed_kmh": 60, "t_max_s": 5.0,
  "sweep": [ {{ "grid": {{ "road.seed": [{seeds}] }} }} ] }}"#
        ),
    )
    .expect("study written");
}

fn main() {
    let bin = PathBuf::from(env!("CARGO_BIN_EXE_ridesweep"));
    let tmp = std::env::temp_dir().join(format!("ridesweep-yardstick-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).expect("temp dir");
    rayon::ThreadPoolBuilder::new()
        .num_threads(THREADS)
        .build_global()
        .expect("thread pool");
    let kmh = speeds_kmh();
    let (q, l, t0, t_max) = SINE_ROAD;
    let sine = tmp.join("sine.json");
    std::fs::write(
        &sine,
        format!(
            r#"{{ "name": "bench-sine", "vehicle": {{ "preset": "gaz66" }},
  "road": {{ "kind": "sine", "amplitude_m": {q}, "wavelength_m": {l}, "start_s": {t0} }},
  "speed_kmh": 60, "t_max_s": {t_max},
  "sweep": [ {{ "grid": {{ "speed_kmh": {{ "linspace": [40, 90, {SPEEDS}] }} }} }} ] }}"#
        ),
    )
    .expect("study written");
    println!(
        "yardstick: sine road (q = {q} m, L = {l} m, t0 = {t0} s), {SPEEDS} speeds 40..90 km/h, t_max = {t_max} s, {THREADS} threads, best of {REPS}"
    );
    let lean = Lean::new();
    let sine_out = tmp.join("sine");
    let (mut t_loop, mut t_run) = (Vec::new(), Vec::new());
    let mut loop_t_lc = Vec::new();
    for _ in 0..REPS {
        let start = Instant::now();
        loop_t_lc = kmh.par_iter().map(|&v| lean.t_lc(v / 3.6)).collect();
        t_loop.push(start.elapsed().as_secs_f64());
        t_run.push(ridesweep_run(&bin, &sine, &sine_out));
    }
    let run_t_lc = read_t_lc(&sine_out);
    // The tight reference on every 10th speed.
    let every = 10;
    let sub: Vec<f64> = kmh.iter().copied().step_by(every).collect();
    let reference = tight_sine(&sub);
    let pick = |all: &[[f64; 4]]| -> Vec<[f64; 4]> { all.iter().copied().step_by(every).collect() };
    let (best_loop, spread_loop) = best_and_spread(&t_loop);
    let (best_run, spread_run) = best_and_spread(&t_run);
    let rate_loop = SPEEDS as f64 / best_loop;
    let rate_run = SPEEDS as f64 / best_run;
    println!(
        "reference: ridesweep's core at step 0.5 ms, 8 nodes, on every {every}th speed ({} speeds)\n",
        sub.len()
    );
    println!(
        "{:<40} {:>9} {:>8}  worst T_LC err s",
        "side", "sims/s", "spread"
    );
    println!(
        "{:<40} {rate_loop:>9.0} {spread_loop:>8.2}  {}",
        "lean RK4 loop, dt 1.5 ms, rayon",
        describe(&pick(&loop_t_lc), &reference, &sub)
    );
    println!(
        "{:<40} {rate_run:>9.0} {spread_run:>8.2}  {}",
        "ridesweep run, default (end to end)",
        describe(&pick(&run_t_lc), &reference, &sub)
    );
    println!(
        "ratio ridesweep run / lean loop: {:.2} (target: at least 5)",
        rate_run / rate_loop
    );

    println!(
        "\nrandom road: ISO 8608 class C, 60 km/h, t_max 5 s, correlated tracks, seeds 1-20, ridesweep run end to end (road set-up included), {THREADS} threads, best of {REPS}"
    );
    println!(
        "reference: the same tyre at a fixed step of 46.9 µs (128 per 0.1 m at 60 km/h), 8 nodes\n"
    );
    println!(
        "{:<40} {:>9} {:>8} {:>16} {:>14}",
        "tyre, solver", "sims/s", "spread", "worst T_LC err s", "cost in sine"
    );
    let mut costs = Vec::new();
    for envelope in [false, true] {
        let tyre = if envelope { "envelope 0.3 m" } else { "point" };
        let mut results = Vec::new();
        for tight in [true, false] {
            let study = tmp.join(format!("iso-{envelope}-{tight}.json"));
            iso_study(&study, envelope, tight);
            let out = tmp.join(format!("iso-{envelope}-{tight}"));
            let times: Vec<f64> = (0..if tight { 1 } else { REPS })
                .map(|_| ridesweep_run(&bin, &study, &out))
                .collect();
            let (best, spread) = best_and_spread(&times);
            results.push((tight, read_t_lc(&out), 20.0 / best, spread));
        }
        let reference = results[0].1.clone();
        for (tight, t_lc, rate, spread) in &results {
            let cost = rate_run / rate;
            let name = format!("{tyre}, {}", if *tight { "tightest" } else { "default" });
            println!(
                "{name:<40} {rate:>9.1} {spread:>8.2} {:>16.3e} {cost:>14.1}",
                worst(t_lc, &reference)
            );
            if !tight {
                costs.push((tyre, cost));
            }
        }
    }
    // The fixed cost of one invocation of 20 runs: a sine of zero height for 1 ms.
    let empty = tmp.join("empty.json");
    std::fs::write(
        &empty,
        r#"{ "name": "bench-empty", "vehicle": { "preset": "gaz66" },
  "road": { "kind": "sine", "amplitude_m": 0.0, "wavelength_m": 7, "start_s": 0 },
  "speed_kmh": 60, "t_max_s": 0.001,
  "sweep": [ { "grid": { "speed_kmh": { "linspace": [40, 90, 20] } } } ] }"#,
    )
    .expect("study written");
    let empty_out = tmp.join("empty");
    let fixed: Vec<f64> = (0..2 * REPS)
        .map(|_| ridesweep_run(&bin, &empty, &empty_out))
        .collect();
    let (fixed_s, fixed_spread) = best_and_spread(&fixed);
    let sine_run_s = 1.0 / rate_run;
    println!(
        "\nfixed cost of one `ridesweep run` of 20 runs (zero-height sine, 1 ms each): {:.1} ms (spread {fixed_spread:.2}), \
         {:.1} sine runs per run of 20",
        fixed_s * 1e3,
        fixed_s / 20.0 / sine_run_s
    );
    println!();
    for ((tyre, cost), target) in costs.iter().zip([15.0, 3.0]) {
        let net = cost - fixed_s / 20.0 / sine_run_s;
        println!(
            "an ISO class C run ({tyre}, default) costs {cost:.1} runs of the sine sweep, {net:.1} net of the fixed cost (target: at most {target})"
        );
    }
    std::fs::remove_dir_all(&tmp).ok();
}

//! Work-precision benchmark of the core solver (`make bench`).
//!
//! The sine road of the published table over 200 speeds from 40 to 90 km/h, `t_max` 5 s,
//! single thread. For each setting: simulations per second and the worst `T_LC` error over
//! all speeds and wheels against the solver's own tightest setting, all in one run. The
//! fixed-step RK4 baseline at `dt = 1e-4 s` is measured in the same run for comparison.
//! Then the ISO 8608 class C road at three step rules, and obstacle roads (kerbs, the
//! published parabolic pulse) with the jumps over level road against stepping through.

use std::time::Instant;

use ridesweep_core::published::SINE_ROAD;
use ridesweep_core::{
    Flat, Iso8608, IsoClass, ParabolicPulse, Road, RunInput, RunResult, Settings, Side, Sine,
    Solver, Step, Vehicle,
};

fn sweep(settings: Settings, speeds: &[f64]) -> (Vec<RunResult>, f64) {
    let mut solver = Solver::new(&Vehicle::gaz66(), settings).expect("valid settings");
    let (q, l, t0, t_max) = SINE_ROAD;
    let roads: Vec<Road> = speeds
        .iter()
        .map(|v| Road::both(Sine::new(q, l, v * t0).expect("valid road")))
        .collect();
    // Warm the propagator cache outside the timing, as a sweep would.
    let _ = solver.simulate(&RunInput {
        road: &roads[roads.len() / 2],
        speed_m_s: speeds[speeds.len() / 2],
        t_max_s: t_max,
    });
    best_of_three(&mut solver, speeds, &roads, t_max)
}

/// The runs of `roads` at `speeds` [m/s] with `solver`, three times: the results and the best
/// rate [sims/s].
fn best_of_three(
    solver: &mut Solver,
    speeds: &[f64],
    roads: &[Road],
    t_max: f64,
) -> (Vec<RunResult>, f64) {
    let mut best = f64::INFINITY;
    let mut out = Vec::new();
    for _ in 0..3 {
        let start = Instant::now();
        out = speeds
            .iter()
            .zip(roads)
            .map(|(&v, road)| {
                solver
                    .simulate(&RunInput {
                        road,
                        speed_m_s: v,
                        t_max_s: t_max,
                    })
                    .expect("run succeeds")
            })
            .collect();
        best = best.min(start.elapsed().as_secs_f64());
    }
    (out, speeds.len() as f64 / best)
}

fn worst_error(a: &[RunResult], reference: &[RunResult]) -> (f64, usize, usize) {
    let mut worst = (0.0, 0, 0);
    for (i, (x, y)) in a.iter().zip(reference).enumerate() {
        for j in 0..4 {
            let e = (x.wheels[j].t_lc_s - y.wheels[j].t_lc_s).abs();
            if e > worst.0 {
                worst = (e, i, j);
            }
        }
    }
    worst
}

fn main() {
    let n = 200;
    let speeds: Vec<f64> = (0..n)
        .map(|i| (40.0 + 50.0 * i as f64 / (n - 1) as f64) / 3.6)
        .collect();
    println!(
        "core solver: sine road (q = 0.065 m, L = 7 m, t0 = 0.5 s), 200 speeds 40..90 km/h, t_max = 5 s, 1 thread"
    );
    let (reference, _) = sweep(Settings::exponential(0.0005, 8), &speeds);
    println!("reference: exponential integrator, step 0.5 ms, 8 nodes\n");
    println!(
        "{:<38} {:>12} {:>16} {:>10} {:>8}",
        "setting", "sims/s", "worst T_LC err s", "at km/h", "steps"
    );
    let mut rows: Vec<(String, Settings)> = vec![
        (
            "exponential h=8 ms, 5 nodes (default)".into(),
            Settings::default(),
        ),
        (
            "exponential h=8 ms, 4 nodes".into(),
            Settings::exponential(0.008, 4),
        ),
        (
            "exponential h=8 ms, 3 nodes".into(),
            Settings::exponential(0.008, 3),
        ),
        (
            "exponential h=4 ms, 5 nodes".into(),
            Settings::exponential(0.004, 5),
        ),
        (
            "exponential h=2 ms, 6 nodes".into(),
            Settings::exponential(0.002, 6),
        ),
    ];
    rows.push((
        "baseline RK4 fixed dt=1e-4 s".into(),
        Settings::fixed_step(1e-4),
    ));
    rows.push((
        "baseline RK4 fixed dt=1e-3 s".into(),
        Settings::fixed_step(1e-3),
    ));
    for (name, settings) in rows {
        let (res, rate) = sweep(settings, &speeds);
        let (err, i, _) = worst_error(&res, &reference);
        let steps = res.iter().map(|r| r.stats.steps).sum::<u64>() / res.len() as u64;
        println!(
            "{name:<38} {rate:>12.0} {err:>16.3e} {:>10.2} {steps:>8}",
            speeds[i] * 3.6
        );
    }
    iso_class_c();
    level_road();
}

/// An obstacle case: its name, its speed range [km/h] and its road at a speed [m/s].
type Obstacle = (&'static str, f64, f64, fn(f64) -> Road);

/// Obstacle roads, 200 speeds, `t_max` 3 s, 1 thread: the default with its jumps over level
/// road (`solver/free.rs`) against the same setting stepping through, both against the tight
/// setting stepping through.
fn level_road() {
    let t_max = 3.0;
    let cases: [Obstacle; 3] = [
        ("kerb 0.1 m, left wheels", 5.0, 60.0, |_v| {
            Road::new(Box::new(Step::new(0.1, 2.0).expect("kerb")), Box::new(Flat))
        }),
        ("kerb 0.1 m, both tracks", 5.0, 60.0, |v| {
            Road::both(Step::new(0.1, v * 0.5).expect("kerb"))
        }),
        ("parabolic pulse 0.05/0.6 m", 5.0, 50.0, |v| {
            Road::both(ParabolicPulse::new(0.05, 0.6, v * 0.5).expect("pulse"))
        }),
    ];
    println!(
        "\nobstacle roads, 200 speeds, t_max 3 s, 1 thread; T_LC error against 0.5 ms / 8 nodes stepping through"
    );
    println!(
        "{:<28} {:<22} {:>8} {:>8} {:>16}",
        "road", "solver", "sims/s", "steps", "worst T_LC err s"
    );
    for (name, lo, hi, road) in cases {
        let speeds: Vec<f64> = (0..200)
            .map(|i| (lo + (hi - lo) * i as f64 / 199.0) / 3.6)
            .collect();
        let roads: Vec<Road> = speeds.iter().map(|&v| road(v)).collect();
        let run_all = |settings: Settings, stepping: bool| -> (Vec<RunResult>, f64) {
            let mut solver = Solver::new(&Vehicle::gaz66(), settings).expect("settings");
            if stepping {
                solver.force_stepping();
            }
            best_of_three(&mut solver, &speeds, &roads, t_max)
        };
        let (reference, _) = run_all(Settings::exponential(0.0005, 8), true);
        for (what, stepping) in [("default, jumps", false), ("default, stepping", true)] {
            let (res, rate) = run_all(Settings::default(), stepping);
            let (err, _, _) = worst_error(&res, &reference);
            let steps = res.iter().map(|r| r.stats.steps).sum::<u64>() / res.len() as u64;
            println!("{name:<28} {what:<22} {rate:>8.0} {steps:>8} {err:>16.3e}");
        }
    }
}

/// ISO 8608 class C random road (default band 0.01..10 cycles/m), 60 km/h, 5 s: the step
/// follows the road's effective wavelength (1.27 times the shortest, 0.1 m), so this is the
/// expensive case. Accuracy against the same solver at a fixed step of 128 per shortest
/// wavelength with 8 nodes.
fn iso_class_c() {
    let speed = 60.0 / 3.6;
    let t_max = 5.0;
    let seeds: Vec<u64> = (1..=10).collect();
    let start = Instant::now();
    let roads: Vec<Road> = seeds
        .iter()
        .map(|&s| {
            Iso8608::class(IsoClass::C)
                .road(s, speed * t_max + 10.0)
                .expect("valid road")
        })
        .collect();
    // Tables are built on first use.
    for r in &roads {
        let _ = (
            r.left.eval(1.0, Side::After),
            r.right.eval(1.0, Side::After),
        );
    }
    let setup_ms = start.elapsed().as_secs_f64() * 1e3 / roads.len() as f64;
    let run_all = |settings: Settings| -> (Vec<RunResult>, f64) {
        let mut solver = Solver::new(&Vehicle::gaz66(), settings).expect("settings");
        let start = Instant::now();
        let out: Vec<RunResult> = roads
            .iter()
            .map(|road| {
                solver
                    .simulate(&RunInput {
                        road,
                        speed_m_s: speed,
                        t_max_s: t_max,
                    })
                    .expect("run")
            })
            .collect();
        (out, roads.len() as f64 / start.elapsed().as_secs_f64())
    };
    let tight = Settings {
        points_per_wavelength: 1.0,
        ..Settings::exponential(0.1 / (128.0 * speed), 8)
    };
    let (reference, _) = run_all(tight);
    println!(
        "\nISO 8608 class C road, 60 km/h, t_max 5 s, 10 seeds, 1 thread (road tables built outside the timing)"
    );
    println!("reference: a fixed step of 128 per shortest wavelength, 8 nodes");
    println!("road set-up (harmonics and tables): {setup_ms:.2} ms per run");
    for ppw in [32.0, 16.0, 8.0] {
        let settings = Settings {
            points_per_wavelength: ppw,
            ..Settings::default()
        };
        let (res, rate) = run_all(settings);
        let (err, _, _) = worst_error(&res, &reference);
        let steps = res.iter().map(|r| r.stats.steps).sum::<u64>() / res.len() as u64;
        let name = if ppw == Settings::default().points_per_wavelength {
            format!("exponential, default ({ppw} steps/eff. wavelength)")
        } else {
            format!("exponential, {ppw} steps/eff. wavelength")
        };
        println!("{name:<44} {rate:>8.1} sims/s {err:>12.3e} s {steps:>8} steps");
    }
}

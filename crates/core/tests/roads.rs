//! The road profiles through the solver: a finely measured copy of the published sine road
//! gives its `T_LC`, obstacles and random roads run and keep their symmetries, and (ignored,
//! for the record) the cost and accuracy of the random road.
#![allow(clippy::print_stdout)]

use std::sync::Arc;
use std::time::Instant;

use ridesweep_core::published::SINE_ROAD;
use ridesweep_core::{
    Bump, Coherence, Interpolation, Iso8608, IsoClass, Measured, Pothole, PotholeShape, Profile,
    Road, RunInput, RunResult, Settings, Side, Sine, Solver, Step, Sum, TrackCorrelation, Vehicle,
};

fn simulate(road: &Road, speed_m_s: f64, t_max_s: f64) -> RunResult {
    let mut solver = Solver::new(&Vehicle::gaz66(), Settings::default()).unwrap();
    solver
        .simulate(&RunInput {
            road,
            speed_m_s,
            t_max_s,
        })
        .unwrap()
}

/// Flights of wheel `j` longer than a microsecond, as (lift-off, touch-down) times [s]; a
/// flight still on at the end has touch-down 0.
fn flights(r: &RunResult, j: usize) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    let mut up = None;
    for e in r.events.iter().filter(|e| e.wheel == j) {
        match (e.lift_off, up) {
            (true, _) => up = Some(e.t_s),
            (false, Some(t0)) => {
                if e.t_s - t0 > 1e-6 {
                    out.push((t0, e.t_s));
                }
                up = None;
            }
            (false, None) => {}
        }
    }
    if let Some(t0) = up {
        out.push((t0, 0.0));
    }
    out
}

/// The sine road of MODEL.md 9 sampled every `dx_m` from its start to past the end of the run.
fn measured_sine(speed_m_s: f64, dx_m: f64, interpolation: Interpolation) -> Road {
    let (q, l, t0, t_max) = SINE_ROAD;
    let sine = Sine::new(q, l, speed_m_s * t0).unwrap();
    let n = ((speed_m_s * (t_max - t0) + 1.0) / dx_m).ceil() as usize;
    let x: Vec<f64> = (0..=n).map(|i| sine.start_m + i as f64 * dx_m).collect();
    let z: Vec<f64> = x.iter().map(|&x| sine.eval(x, Side::After).0).collect();
    let m = Measured::new(x, z, interpolation).unwrap();
    Road::shared(Arc::new(m))
}

#[test]
fn a_finely_measured_sine_road_reproduces_its_t_lc() {
    let (q, l, t0, t_max) = SINE_ROAD;
    let v = 60.0 / 3.6;
    let exact = simulate(&Road::both(Sine::new(q, l, v * t0).unwrap()), v, t_max);
    let dx = 0.01;
    let t = Instant::now();
    let measured = simulate(&measured_sine(v, dx, Interpolation::Cubic), v, t_max);
    let secs = t.elapsed().as_secs_f64();
    let mut worst = 0.0f64;
    for j in 0..4 {
        let (a, b) = (exact.wheels[j].t_lc_s, measured.wheels[j].t_lc_s);
        println!(
            "wheel {}: T_LC sine {a:.6} s, spline through samples every {dx} m {b:.6} s, difference {:+.2e} s",
            j + 1,
            b - a
        );
        worst = worst.max((a - b).abs());
        assert!(a > 1.0, "the published case lifts off");
        // The same flights, to within the root tolerance. (The measured copy may add a
        // zero-length flight where the rear wheel, unloaded to Rbar = 0 by the body's pitch,
        // meets the start of the profile, a kink, at that very instant.)
        let (fa, fb) = (flights(&exact, j), flights(&measured, j));
        assert_eq!(fa.len(), fb.len(), "wheel {}: {fa:?} vs {fb:?}", j + 1);
        for (x, y) in fa.iter().zip(&fb) {
            assert!((x.0 - y.0).abs() < 1e-6 && (x.1 - y.1).abs() < 1e-6);
        }
    }
    println!(
        "worst difference {worst:.2e} s; {} steps, {:.2} s",
        measured.stats.steps, secs
    );
    assert!(worst < 1e-3, "{worst}");
}

#[test]
fn obstacles_and_sums_run_and_mirror() {
    let v = 30.0 / 3.6;
    // A kerb under the left wheels only, a pothole under the right, a bump on both.
    let left = Sum(vec![
        Box::new(Step::new(0.08, 5.0).unwrap()),
        Box::new(Bump::new(0.05, 0.8, 12.0).unwrap()),
    ]);
    let right = Sum(vec![
        Box::new(Pothole::new(0.06, 0.4, 7.0, PotholeShape::Rectangular).unwrap()),
        Box::new(Bump::new(0.05, 0.8, 12.0).unwrap()),
    ]);
    let road = Road::new(Box::new(left), Box::new(right));
    let r = simulate(&road, v, 3.0);
    assert!(r.is_finite());
    // The kerb lifts the left front wheel's load, the pothole unloads the right front.
    assert!(r.wheels[0].r_max_n > r.wheels[1].r_max_n);
    let m = simulate(&road.mirrored(), v, 3.0);
    for (a, b) in [(0, 1), (1, 0), (2, 3), (3, 2)] {
        assert_eq!(r.wheels[a].t_lc_s, m.wheels[b].t_lc_s);
        assert_eq!(r.wheels[a].r_max_n, m.wheels[b].r_max_n);
    }
}

#[test]
fn a_random_road_runs_with_lift_off_and_its_tracks_mirror() {
    let v = 60.0 / 3.6;
    let spec = Iso8608 {
        start_m: 2.0,
        band_cycles_per_m: [0.01, 3.0],
        tracks: TrackCorrelation::Correlated(Coherence::Isotropic { track_width_m: 1.8 }),
        ..Iso8608::class(IsoClass::E)
    };
    let road = spec.road(11, v * 3.0).unwrap();
    let r = simulate(&road, v, 3.0);
    assert!(r.is_finite());
    assert!(r.wheels.iter().any(|w| w.lift_offs > 0), "{:?}", r.wheels);
    let m = simulate(&road.mirrored(), v, 3.0);
    for (a, b) in [(0, 1), (1, 0), (2, 3), (3, 2)] {
        assert_eq!(r.wheels[a].t_lc_s, m.wheels[b].t_lc_s);
    }
    // Identical tracks: one shared table, and the same result as two separate copies.
    let same = Iso8608 {
        tracks: TrackCorrelation::Identical,
        ..spec
    };
    let shared = same.road(11, v * 3.0).unwrap();
    assert!(shared.tracks_identical());
    let (l, _) = same.tracks(11, v * 3.0).unwrap();
    let copies = Road::new(Box::new(l.clone()), Box::new(l));
    let (a, b) = (simulate(&shared, v, 3.0), simulate(&copies, v, 3.0));
    for j in 0..4 {
        assert_eq!(a.wheels[j].t_lc_s, b.wheels[j].t_lc_s);
        assert_eq!(a.wheels[j].r_max_n, b.wheels[j].r_max_n);
    }
    assert_eq!(a.wheels[0].t_lc_s, a.wheels[1].t_lc_s);
}

/// Cost of a class C road at 60 km/h for 5 s: building, one evaluation, one run; and the
/// accuracy of its table. `cargo test --release -p ridesweep-core --test roads -- --ignored
/// --nocapture`.
#[test]
#[ignore = "timing, run with --ignored --nocapture"]
fn random_road_cost() {
    let v = 60.0 / 3.6;
    let t_max = 5.0;
    let length = v * t_max + 1.0;
    for harmonics in [250, 500, 1000, 2000] {
        let spec = Iso8608 {
            harmonics,
            ..Iso8608::class(IsoClass::C)
        };
        let reps = 5;
        let t = Instant::now();
        for seed in 0..reps {
            std::hint::black_box(spec.tracks(seed, length).unwrap());
        }
        let build_ms = t.elapsed().as_secs_f64() * 1e3 / reps as f64;
        let (p, _) = spec.tracks(1, length).unwrap();
        // Scattered points (precomputed), and a forward sweep as the solver makes.
        let n = 1_000_000;
        let xs: Vec<f64> = (0..n)
            .map(|i| (i as f64 * 0.618_034) % (length - 1.0))
            .collect();
        let t = Instant::now();
        let mut acc = 0.0;
        for &x in &xs {
            acc += p.eval(x, Side::After).1;
        }
        let eval_ns = t.elapsed().as_secs_f64() * 1e9 / n as f64;
        let t = Instant::now();
        for i in 0..n {
            acc += p.eval(i as f64 * (length - 1.0) / n as f64, Side::After).1;
        }
        let sweep_ns = t.elapsed().as_secs_f64() * 1e9 / n as f64;
        let t = Instant::now();
        let m = 20_000;
        for i in 0..m {
            acc += p.exact(i as f64 * 0.004).1;
        }
        let exact_ns = t.elapsed().as_secs_f64() * 1e9 / m as f64;
        let road = spec.road(1, length).unwrap();
        let t = Instant::now();
        let r = simulate(&road, v, t_max);
        let run_ms = t.elapsed().as_secs_f64() * 1e3;
        println!(
            "N = {harmonics:4}: build {build_ms:.2} ms/track, eval {eval_ns:.1} ns scattered, {sweep_ns:.1} ns in order (direct sum {exact_ns:.0} ns), run {run_ms:.1} ms ({} steps, {} road evals, T_LC1 {:.4} s) [{acc:.1e}]",
            r.stats.steps, r.stats.road_evals, r.wheels[0].t_lc_s
        );
    }
}

/// A linear interpolant of the same samples delivers the road's curvature as slope jumps at
/// the samples (a saw-tooth in the tyre force); the solver stops at every sample and the
/// result still lands within 1e-3 s of the sine road.
#[test]
fn a_linearly_measured_sine_road_reproduces_its_t_lc_to_a_millisecond() {
    let (q, l, t0, t_max) = SINE_ROAD;
    let v = 60.0 / 3.6;
    let exact = simulate(&Road::both(Sine::new(q, l, v * t0).unwrap()), v, t_max);
    for dx in [0.01, 0.002] {
        let measured = simulate(&measured_sine(v, dx, Interpolation::Linear), v, t_max);
        for j in 0..4 {
            let (a, b) = (exact.wheels[j].t_lc_s, measured.wheels[j].t_lc_s);
            println!("linear every {dx} m, wheel {}: {b:.6} vs {a:.6} s", j + 1);
            assert!((a - b).abs() < 1e-3, "wheel {}: {b} vs {a}", j + 1);
        }
    }
}

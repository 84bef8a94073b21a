//! The road profiles through the solver: a finely measured copy of the published sine road
//! gives its `T_LC`, obstacles and random roads run and keep their symmetries, and (ignored,
//! for the record) the cost and accuracy of the random road; the tyre envelope of every road
//! kind equals a numerical moving average of the point-contact profile.
#![allow(clippy::print_stdout)]

use std::sync::Arc;
use std::time::Instant;

use ridesweep_core::published::SINE_ROAD;
use ridesweep_core::road::{EnvelopedHarmonic, MovingAverage, Ramp};
use ridesweep_core::{
    Bump, Coherence, Interpolation, Iso8608, IsoClass, Measured, ParabolicPulse, Pothole,
    PotholeShape, Profile, Road, RunInput, RunResult, Settings, Side, Sine, Solver, Step, Sum,
    TrackCorrelation, Vehicle,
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

/// `∫ f` over `[a, b]` by 5-point Gauss-Legendre on `panels` equal panels, each split further
/// at the `breaks` inside it (where `f` or a derivative jumps), so the rule is exact to
/// rounding for the piecewise polynomials and near it for the smooth pieces.
fn quadrature(f: &dyn Fn(f64) -> f64, a: f64, b: f64, breaks: &[f64], panels: usize) -> f64 {
    const X: [f64; 5] = [
        -0.906_179_845_938_664,
        -0.538_469_310_105_683,
        0.0,
        0.538_469_310_105_683,
        0.906_179_845_938_664,
    ];
    const W: [f64; 5] = [
        0.236_926_885_056_189,
        0.478_628_670_499_366,
        0.568_888_888_888_889,
        0.478_628_670_499_366,
        0.236_926_885_056_189,
    ];
    let mut edges: Vec<f64> = (0..=panels)
        .map(|i| a + (b - a) * i as f64 / panels as f64)
        .chain(breaks.iter().copied().filter(|&k| k > a && k < b))
        .collect();
    edges.sort_by(f64::total_cmp);
    edges
        .windows(2)
        .map(|w| {
            let (m, r) = (0.5 * (w[0] + w[1]), 0.5 * (w[1] - w[0]));
            r * X.iter().zip(W).map(|(x, w)| w * f(m + r * x)).sum::<f64>()
        })
        .sum()
}

/// Checks `env` against the numerical mean of `point` over `length_m` at `n` points from
/// `from_m` to `to_m` (height within `tol_m`), and its slope against a central difference of
/// its own heights (within `tol_slope`). `point_z` is the point-contact height to average.
#[allow(clippy::too_many_arguments)]
fn check_envelope(
    name: &str,
    env: &dyn Profile,
    point: &dyn Profile,
    point_z: &dyn Fn(f64) -> f64,
    length_m: f64,
    (from_m, to_m, n): (f64, f64, usize),
    tol_m: f64,
    tol_slope: f64,
) {
    let h = 0.5 * length_m;
    let mut breaks = vec![];
    point.kinks(from_m - 2.0 * h, to_m + 2.0 * h, &mut breaks);
    let (mut worst_z, mut worst_dz) = (0.0f64, 0.0f64);
    for i in 0..=n {
        // Off the grid of the kinks, so the central difference below straddles none.
        let x = from_m + (to_m - from_m) * (i as f64 + 0.3271) / (n as f64 + 1.0);
        let mean = quadrature(point_z, x - h, x + h, &breaks, 8) / length_m;
        let (z, dz) = env.eval(x, Side::After);
        worst_z = worst_z.max((z - mean).abs());
        let e = 1e-5;
        let mut near = vec![];
        env.kinks(x - 2.0 * e, x + 2.0 * e, &mut near);
        if near.is_empty() {
            let fd = (env.eval(x + e, Side::After).0 - env.eval(x - e, Side::After).0) / (2.0 * e);
            worst_dz = worst_dz.max((dz - fd).abs());
        }
    }
    println!("{name}: worst height {worst_z:.2e} m, worst slope {worst_dz:.2e}");
    assert!(worst_z <= tol_m, "{name}: height off by {worst_z:e} m");
    assert!(worst_dz <= tol_slope, "{name}: slope off by {worst_dz:e}");
}

/// The point-contact height of `p` as a function.
fn samples(p: &dyn Profile) -> impl Fn(f64) -> f64 + '_ {
    move |x: f64| p.eval(x, Side::After).0
}

#[test]
fn enveloped_roads_equal_a_numerical_moving_average() {
    let l = 0.3;
    // Measured: irregular samples, first one off zero (a step at the start), both
    // interpolations.
    let x: Vec<f64> = (0..60)
        .map(|i| 1.0 + 0.07 * i as f64 + 0.02 * ((i * 7 % 5) as f64))
        .collect();
    let z: Vec<f64> = (0..60)
        .map(|i| 0.01 + 0.02 * (0.9 * i as f64).sin() - 0.01 * ((i * 3 % 4) as f64 - 1.5))
        .collect();
    for interpolation in [Interpolation::Linear, Interpolation::Cubic] {
        let m = Measured::new(x.clone(), z.clone(), interpolation).unwrap();
        let env = MovingAverage::new(m.clone(), l).unwrap();
        check_envelope(
            &format!("measured {interpolation:?}"),
            &env,
            &m,
            &samples(&m),
            l,
            (0.5, 6.0, 700),
            1e-14,
            1e-6,
        );
    }
    // Obstacles, sine and pulse: closed forms against the quadrature.
    let shapes: Vec<(&str, Arc<dyn Profile>)> = vec![
        ("step", Arc::new(Step::new(0.1, 2.0).unwrap())),
        ("ramp", Arc::new(Ramp::new(0.1, 0.2, 2.0).unwrap())),
        ("bump", Arc::new(Bump::new(0.06, 0.5, 2.0).unwrap())),
        (
            "rectangular pothole",
            Arc::new(Pothole::new(0.05, 0.2, 2.0, PotholeShape::Rectangular).unwrap()),
        ),
        (
            "cosine pothole",
            Arc::new(Pothole::new(0.05, 0.6, 2.0, PotholeShape::Cosine).unwrap()),
        ),
        ("sine", Arc::new(Sine::new(0.065, 0.7, 2.0).unwrap())),
        (
            "pulse",
            Arc::new(ParabolicPulse::new(0.05, 0.4, 2.0).unwrap()),
        ),
        (
            "sum",
            Arc::new(Sum(vec![
                Box::new(Step::new(0.02, 2.1).unwrap()),
                Box::new(Sine::new(0.01, 0.45, 1.9).unwrap()),
            ])),
        ),
    ];
    for (name, p) in &shapes {
        let env = MovingAverage::new(Arc::clone(p), l).unwrap();
        check_envelope(
            name,
            &env,
            &**p,
            &samples(&**p),
            l,
            (1.5, 3.5, 500),
            1e-14,
            1e-6,
        );
    }
    // A step becomes a ramp over L centred on the edge, exactly.
    let step = MovingAverage::new(Step::new(0.1, 2.0).unwrap(), l).unwrap();
    let ramp = Ramp::new(0.1, l, 2.0 - 0.5 * l).unwrap();
    for i in 0..100 {
        let x = 1.8 + 0.004 * i as f64;
        let (a, b) = (step.eval(x, Side::After), ramp.eval(x, Side::After));
        assert!(
            (a.0 - b.0).abs() < 1e-15 && (a.1 - b.1).abs() < 1e-13,
            "{x}"
        );
    }
    // Harmonic (ISO 8608 class C, default band, correlated right track): the enveloped table
    // against the quadrature of the exact sum, across the start and along the road.
    let spec = Iso8608 {
        start_m: 1.0,
        tracks: TrackCorrelation::Correlated(Coherence::Isotropic { track_width_m: 1.8 }),
        ..Iso8608::class(IsoClass::C)
    };
    let (left, right) = spec.tracks(3, 40.0).unwrap();
    for track in [left, right.unwrap()] {
        let env = EnvelopedHarmonic::new(&track, l).unwrap();
        let exact = |x: f64| if x < 1.0 { 0.0 } else { track.exact(x).0 };
        let rms = (0..4000)
            .map(|i| track.exact(1.0 + 0.01 * i as f64).0.powi(2))
            .sum::<f64>()
            .sqrt()
            / 4000f64.sqrt();
        // The tables interpolate to 1e-6 of the RMS height (iso8608 module documentation).
        check_envelope(
            "harmonic, start",
            &env,
            &track,
            &exact,
            l,
            (0.6, 1.5, 300),
            1e-6 * rms,
            1e-3,
        );
        check_envelope(
            "harmonic",
            &env,
            &track,
            &exact,
            l,
            (1.5, 39.0, 300),
            1e-6 * rms,
            1e-3,
        );
        assert_eq!(env.zero_before_m(), 1.0 - 0.5 * l);
        assert_eq!(env.eval(0.84, Side::After), (0.0, 0.0));
    }
}

#[test]
fn an_enveloped_kerb_drives_as_a_ramp_over_the_contact_length() {
    let v = 30.0 / 3.6;
    let l = 0.3;
    let kerb = Road::both(Arc::new(
        MovingAverage::new(Step::new(0.08, 5.0).unwrap(), l).unwrap(),
    ));
    let ramp = Road::both(Ramp::new(0.08, l, 5.0 - 0.5 * l).unwrap());
    let (a, b) = (simulate(&kerb, v, 2.0), simulate(&ramp, v, 2.0));
    for j in 0..4 {
        let (wa, wb) = (&a.wheels[j], &b.wheels[j]);
        assert!((wa.r_max_n - wb.r_max_n).abs() < 1e-6 * wb.r_max_n, "{j}");
        assert!((wa.t_lc_s - wb.t_lc_s).abs() < 1e-9, "{j}");
    }
}

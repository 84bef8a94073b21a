//! Accuracy of `T_LC` against the solver's own tight setting: road kinks that coincide with
//! step ends or other stops to within rounding (issue 8, defect 1), and a seeded randomized
//! test over asymmetric tracks, obstacles, measured profiles and speeds of 5 to 120 km/h.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use ridesweep_core::{
    Bump, Interpolation, Measured, ParabolicPulse, Pothole, PotholeShape, Profile, Ramp, Road,
    RunInput, RunResult, Settings, Sine, Solver, Step, Sum, Vehicle,
};

fn simulate(settings: Settings, road: &Road, speed_m_s: f64, t_max_s: f64) -> RunResult {
    let mut solver = Solver::new(&Vehicle::gaz66(), settings).unwrap();
    solver
        .simulate(&RunInput {
            road,
            speed_m_s,
            t_max_s,
        })
        .unwrap()
}

/// Worst `T_LC` difference [s] between the default and the 0.5 ms / 8-node setting; panics
/// when the lift-off counts differ.
fn default_vs_tight(road: &Road, speed_m_s: f64, t_max_s: f64) -> f64 {
    let a = simulate(Settings::default(), road, speed_m_s, t_max_s);
    let b = simulate(Settings::exponential(0.0005, 8), road, speed_m_s, t_max_s);
    let mut worst = 0.0f64;
    for j in 0..4 {
        assert_eq!(
            a.wheels[j].lift_offs,
            b.wheels[j].lift_offs,
            "wheel {}",
            j + 1
        );
        worst = worst.max((a.wheels[j].t_lc_s - b.wheels[j].t_lc_s).abs());
    }
    worst
}

/// Issue 8's example: the right track starts 25 default steps (8 ms) after the left one, so
/// its kink falls on a step end to within rounding. It was off by 1.0e-4 s (first order).
#[test]
fn a_kink_on_the_step_grid_is_stepped_onto_exactly() {
    let v = 55.0 / 3.6;
    let road = Road::new(
        Box::new(Sine::new(0.065, 7.0, v * 0.5).unwrap()),
        Box::new(Sine::new(0.065, 7.0, v * 0.7).unwrap()),
    );
    let err = default_vs_tight(&road, v, 5.0);
    eprintln!("kink on the grid: worst T_LC error {err:e} s");
    assert!(err < 1e-6, "worst T_LC error {err:e} s");
}

/// Reported defect: a kerb that a wheel reaches exactly at `t_max` (40 default steps at 49.5
/// km/h) bent the last step's road input to the height past the kerb, so the rear wheel got a
/// peak load of 15.4 kN instead of 10.65 kN and a lift-off at `t_max`. A kink at `t_max` (or
/// within rounding of it, on or off the step grid) is after the run: the run must equal the
/// one that ends 1e-9 of its length earlier, before the kink, to 1e-6 (its last step is a
/// Taylor step instead of the propagator's).
#[test]
fn a_kink_at_the_end_of_the_run_is_after_it() {
    use ridesweep_core::metrics::Value;
    let da = Vehicle::gaz66().wheelbase_m();
    // (speed km/h, kink position m, the axle that meets it at t_max: 0 front, 1 rear, height)
    let cases = [
        (49.5, 1.1, 1, -0.05),
        (49.5, 1.1, 1, 0.08),
        (49.5, 3.3, 0, 0.08),
        (47.3, 1.234, 1, -0.05),
        (61.7, 2.71, 0, 0.06),
        (36.1, 0.0, 1, 0.1),
    ];
    for (kmh, x0, axle, q) in cases {
        let v = kmh / 3.6;
        let t_max = (x0 + if axle == 1 { da } else { 0.0 }) / v;
        let road = Road::new(
            Box::new(Step::new(q, x0).unwrap()),
            Box::new(Step::new(0.0, x0).unwrap()),
        );
        let at_kink = simulate(Settings::default(), &road, v, t_max);
        let before = simulate(Settings::default(), &road, v, t_max * (1.0 - 1e-9));
        let names = RunResult::columns();
        for ((a, b), c) in at_kink.values().iter().zip(before.values()).zip(&names) {
            let same = match (a, &b) {
                (Value::F64(Some(a)), Value::F64(Some(b))) => {
                    (a - b).abs() <= 1e-6 * b.abs().max(1.0)
                }
                (Value::U64(_), Value::U64(_)) => true,
                (a, b) => a == b,
            };
            assert!(
                same,
                "{kmh} km/h, kink at {x0} m reached at t_max {t_max} s: {} = {a:?} to the \
                 kink, {b:?} to just before it",
                c.name
            );
        }
    }
}

/// One generated case: a road, a speed and what it exercises.
struct Case {
    road: Road,
    speed_m_s: f64,
    what: String,
}

/// A profile of a random kind starting at `start_m`; `grid_m` is the distance of a number of
/// default steps, so that lengths of `k grid_m` put the profile's end kinks on the step grid.
fn profile(
    rng: &mut ChaCha8Rng,
    start_m: f64,
    grid_m: f64,
    on_grid: bool,
) -> (Box<dyn Profile>, String) {
    let length = |rng: &mut ChaCha8Rng, lo: f64, hi: f64| {
        if on_grid {
            let k = ((rng.random_range(lo..hi) / grid_m).round()).max(1.0);
            k * grid_m
        } else {
            rng.random_range(lo..hi)
        }
    };
    match rng.random_range(0..9) {
        0 | 1 => {
            let (q, l) = (rng.random_range(0.02..0.08), rng.random_range(2.0..10.0));
            (
                Box::new(Sine::new(q, l, start_m).unwrap()),
                format!("sine {q:.3}/{l:.2}"),
            )
        }
        2 => {
            let (q, l) = (rng.random_range(0.03..0.15), length(rng, 0.5, 4.0));
            (
                Box::new(ParabolicPulse::new(q, l, start_m).unwrap()),
                format!("pulse {q:.3}/{l:.3}"),
            )
        }
        3 => {
            let (q, l) = (rng.random_range(0.03..0.15), length(rng, 0.3, 3.0));
            (
                Box::new(Bump::new(q, l, start_m).unwrap()),
                format!("bump {q:.3}/{l:.3}"),
            )
        }
        4 => {
            let q = rng.random_range(-0.08..0.08);
            (
                Box::new(Step::new(q, start_m).unwrap()),
                format!("step {q:.3}"),
            )
        }
        5 => {
            let (d, l) = (rng.random_range(0.02..0.1), length(rng, 0.3, 2.0));
            let shape = if rng.random_bool(0.5) {
                PotholeShape::Rectangular
            } else {
                PotholeShape::Cosine
            };
            (
                Box::new(Pothole::new(d, l, start_m, shape).unwrap()),
                format!("pothole {d:.3}/{l:.3} {shape:?}"),
            )
        }
        6 => {
            let (q, l) = (rng.random_range(-0.15..0.15), length(rng, 0.3, 2.0));
            (
                Box::new(Ramp::new(q, l, start_m).unwrap()),
                format!("ramp {q:.3}/{l:.3}"),
            )
        }
        7 => {
            // A sine sampled every `dx` (on the grid: every default step's distance).
            let (q, l) = (rng.random_range(0.02..0.07), rng.random_range(3.0..10.0));
            let dx = if on_grid {
                grid_m
            } else {
                rng.random_range(0.05..0.5)
            };
            let interpolation = if rng.random_bool(0.5) {
                Interpolation::Linear
            } else {
                Interpolation::Cubic
            };
            let n = (60.0 / dx).ceil().min(4000.0) as usize;
            let x: Vec<f64> = (0..=n).map(|i| start_m + i as f64 * dx).collect();
            let z: Vec<f64> = x
                .iter()
                .map(|&x| q * (std::f64::consts::TAU * (x - start_m) / l).sin())
                .collect();
            (
                Box::new(Measured::new(x, z, interpolation).unwrap()),
                format!("measured sine {q:.3}/{l:.2} every {dx:.4} m {interpolation:?}"),
            )
        }
        _ => {
            let (q, l) = (rng.random_range(0.02..0.06), rng.random_range(3.0..8.0));
            let (b, bl) = (rng.random_range(0.03..0.1), length(rng, 0.5, 2.0));
            let sum = Sum(vec![
                Box::new(Sine::new(q, l, start_m).unwrap()),
                Box::new(Bump::new(b, bl, start_m + length(rng, 1.0, 5.0)).unwrap()),
            ]);
            (
                Box::new(sum),
                format!("sine {q:.3}/{l:.2} + bump {b:.3}/{bl:.3}"),
            )
        }
    }
}

fn case(rng: &mut ChaCha8Rng) -> Case {
    let h = ridesweep_core::solver::DEFAULT_STEP_S;
    let da = Vehicle::gaz66().wheelbase_m();
    let (speed_m_s, speed_what) = match rng.random_range(0..4) {
        // The rear axle meets each kink a whole number of default steps after the front.
        0 => {
            let (lo, hi) = (
                (da / (120.0 / 3.6 * h)).ceil(),
                (da / (5.0 / 3.6 * h)).floor(),
            );
            let k = rng.random_range(lo..=hi).round();
            (da / (k * h), format!("rear delay {k} steps"))
        }
        // Grazing: the published sine road near the speeds where the wheels begin to lift.
        1 => (
            rng.random_range(48.0..62.0) / 3.6,
            "near lift-off onset".into(),
        ),
        _ => (rng.random_range(5.0..120.0) / 3.6, "random speed".into()),
    };
    let grid_m = speed_m_s * h;
    let t_left = rng.random_range(0.05..0.8);
    let left_start = speed_m_s * t_left;
    let right_on_grid = rng.random_bool(0.6);
    let right_start = if right_on_grid {
        // A whole number of default steps after the left track's start kink.
        left_start + rng.random_range(0..60) as f64 * grid_m
    } else {
        speed_m_s * rng.random_range(0.05..0.8)
    };
    let on_grid = rng.random_bool(0.5);
    let (left, lw) = profile(rng, left_start, grid_m, on_grid);
    let (right, rw) = profile(rng, right_start, grid_m, on_grid);
    Case {
        road: Road::new(left, right),
        speed_m_s,
        what: format!(
            "{:.3} km/h ({speed_what}), left {lw} from {left_start:.4} m, right {rw} from \
             {right_start:.4} m{}{}",
            speed_m_s * 3.6,
            if right_on_grid {
                " (right start on the grid)"
            } else {
                ""
            },
            if on_grid { ", lengths on the grid" } else { "" },
        ),
    }
}

/// Generated cases (seeded): every default `T_LC` within 1e-6 s of the 0.5 ms / 8-node
/// setting, with the same lift-off counts.
#[test]
fn randomized_cases_match_the_tight_setting() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let mut default = Solver::new(&Vehicle::gaz66(), Settings::default()).unwrap();
    let mut tight = Solver::new(&Vehicle::gaz66(), Settings::exponential(0.0005, 8)).unwrap();
    let (mut worst, mut with_lift_off) = (0.0f64, 0);
    let n = 300;
    let t_max_s = 3.0;
    for i in 0..n {
        let c = case(&mut rng);
        let input = RunInput {
            road: &c.road,
            speed_m_s: c.speed_m_s,
            t_max_s,
        };
        let a = default.simulate(&input).unwrap();
        let b = tight.simulate(&input).unwrap();
        if a.wheels.iter().any(|w| w.lift_offs > 0) {
            with_lift_off += 1;
        }
        for j in 0..4 {
            let e = (a.wheels[j].t_lc_s - b.wheels[j].t_lc_s).abs();
            worst = worst.max(e);
            assert_eq!(
                a.wheels[j].lift_offs,
                b.wheels[j].lift_offs,
                "case {i} wheel {}: {}",
                j + 1,
                c.what
            );
            assert!(
                e < 1e-6,
                "case {i} wheel {}: error {e:e} s: {}",
                j + 1,
                c.what
            );
        }
    }
    eprintln!("{n} cases, {with_lift_off} with lift-off: worst T_LC error {worst:e} s");
    assert!(
        with_lift_off > n / 3,
        "only {with_lift_off} cases lift a wheel"
    );
}

/// The load and acceleration metrics of the generated cases (seeded) at the default setting
/// against the 0.5 ms / 8-node setting: the peak, the smallest and the RMS of every tyre load
/// within `bounds` (in static loads), the body's peak and RMS acceleration within `bounds`
/// (relative), and the largest dynamic load exactly the peak less the static load. Before the
/// loads came from the dense output, the peak was off by up to 11 static loads here (a
/// transient inside a step that the Hermite screen of its ends did not see), the RMS by 0.18,
/// the peak acceleration (then taken at step ends) by 1.6 %, and `dyn_load_max` was a Hermite
/// midpoint, not a value of the load. The RMS keeps the largest error: on the plain steps
/// after a touch-down its Hermite model misses part of the tyre's fast transient (8.6e-4
/// static loads while the second step after a touch-down or a kink was a plain one). The
/// body's peak and RMS acceleration were off by 1.9e-4 and 8.6e-5 while spans that start with
/// a transient took them from the cubic Hermite of their ends (revision 5). The
/// largest and smallest strokes and the peak pitch and roll stay within `bounds` [m, rad]:
/// from cubic Hermite models of step ends (revision 5) they were off by 1.7e-4 m and
/// 1.4e-6 rad, where the axle's fast transient after a touch-down turned inside a step.
#[test]
fn load_and_acceleration_metrics_match_the_tight_setting() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let mut default = Solver::new(&Vehicle::gaz66(), Settings::default()).unwrap();
    let mut tight = Solver::new(&Vehicle::gaz66(), Settings::exponential(0.0005, 8)).unwrap();
    let n = 300;
    let t_max_s = 3.0;
    // Worst errors: peak, smallest and RMS load [static loads], peak and RMS acceleration
    // [relative], largest and smallest stroke [m], peak pitch and roll [rad].
    let mut worst = [0.0f64; 7];
    let mut at = [0usize; 7];
    for i in 0..n {
        let c = case(&mut rng);
        let input = RunInput {
            road: &c.road,
            speed_m_s: c.speed_m_s,
            t_max_s,
        };
        let a = default.simulate(&input).unwrap();
        let b = tight.simulate(&input).unwrap();
        let mut note = |k: usize, e: f64| {
            if e > worst[k] {
                worst[k] = e;
                at[k] = i;
            }
        };
        for j in 0..4 {
            let (wa, wb) = (&a.wheels[j], &b.wheels[j]);
            let rs = wa.static_load_n;
            // The largest dynamic load is the peak load less the static one.
            assert_eq!(a.tyre[j].dyn_load_max_n, wa.r_max_n - rs, "case {i}");
            note(0, (wa.r_max_n - wb.r_max_n).abs() / rs);
            note(
                1,
                (a.tyre[j].dyn_load_min_n - b.tyre[j].dyn_load_min_n).abs() / rs,
            );
            note(
                2,
                (a.tyre[j].dyn_load_rms_n - b.tyre[j].dyn_load_rms_n).abs() / rs,
            );
            note(5, (wa.stroke_max_m - wb.stroke_max_m).abs());
            note(5, (wa.stroke_min_m - wb.stroke_min_m).abs());
        }
        note(6, (a.body.pitch_peak_rad - b.body.pitch_peak_rad).abs());
        note(6, (a.body.roll_peak_rad - b.body.roll_peak_rad).abs());
        let rel = |x: f64, y: f64| ((x - y) / y).abs();
        note(
            3,
            rel(a.body.accel_peak_m_per_s2, b.body.accel_peak_m_per_s2),
        );
        note(4, rel(a.body.accel_rms_m_per_s2, b.body.accel_rms_m_per_s2));
    }
    eprintln!(
        "worst errors over {n} cases (case): peak load {:.2e} ({}), smallest load {:.2e} ({}), \
               RMS load {:.2e} ({}) static loads; peak acceleration {:.2e} ({}), RMS {:.2e} ({}); \
               stroke {:.2e} m ({}); angle {:.2e} rad ({})",
        worst[0],
        at[0],
        worst[1],
        at[1],
        worst[2],
        at[2],
        worst[3],
        at[3],
        worst[4],
        at[4],
        worst[5],
        at[5],
        worst[6],
        at[6]
    );
    let bounds = [1e-4, 1e-4, 3e-4, 1e-4, 5e-5, 1e-6, 1e-8];
    for (k, what) in [
        "peak load",
        "smallest load",
        "RMS load",
        "peak acceleration",
        "RMS acceleration",
        "stroke",
        "angle",
    ]
    .iter()
    .enumerate()
    {
        assert!(
            worst[k] < bounds[k],
            "{what}: {:e} in case {}",
            worst[k],
            at[k]
        );
    }
}

/// ISO 8608 class C random roads with correlated tracks, point contact and the moving-average
/// envelope at 0.15 m and 0.3 m, at 60 and 90 km/h: the default setting stays within 1e-6 s
/// of 8 nodes at 128 steps per shortest wavelength.
#[test]
fn random_roads_match_the_tight_setting() {
    use ridesweep_core::Tyre;
    let vehicle = Vehicle::gaz66();
    let mut worst = 0.0f64;
    for kmh in [60.0, 90.0] {
        let v: f64 = kmh / 3.6;
        let tight = random_road_reference(v);
        let t_max = 5.0;
        let iso = class_c(&vehicle, v);
        for seed in [1, 2] {
            for tyre in [
                Tyre::Point,
                Tyre::MovingAverage { length_m: 0.15 },
                Tyre::MovingAverage { length_m: 0.3 },
            ] {
                let road = tyre_road(&iso, seed, v * t_max + 1.0, tyre);
                let a = simulate(Settings::default(), &road, v, t_max);
                let b = simulate(tight, &road, v, t_max);
                let err = (0..4)
                    .map(|j| (a.wheels[j].t_lc_s - b.wheels[j].t_lc_s).abs())
                    .fold(0.0, f64::max);
                eprintln!("{kmh} km/h, seed {seed}, {tyre:?}: worst T_LC error {err:e} s");
                assert!(b.wheels[0].t_lc_s > 0.0, "the case has flights");
                worst = worst.max(err);
            }
        }
    }
    assert!(worst < 1e-6, "worst T_LC error {worst:e} s");
}

/// The step rule of random roads follows their spectrum, not their amplitude: on ISO 8608
/// classes A, D and H (64 times apart in `Gd`), at 35 and 100 km/h (the steps of the rule fall
/// at other fractions of the 8 ms step), with a point contact and the 0.3 m envelope, three
/// seeds each, the default setting stays within 1e-6 s of a fixed 128 steps per shortest
/// wavelength with 8 nodes; and it takes fewer steps than 16 per shortest wavelength would
/// (the rule's reason to exist).
#[test]
fn random_road_steps_hold_on_every_class_and_speed() {
    use ridesweep_core::{IsoClass, Tyre};
    let vehicle = Vehicle::gaz66();
    let t_max = 3.0;
    let mut worst = (0.0f64, String::new());
    let (mut cases, mut with_flights) = (0, 0);
    for class in [IsoClass::A, IsoClass::D, IsoClass::H] {
        for kmh in [35.0, 100.0] {
            let v: f64 = kmh / 3.6;
            let iso = iso_class(class, &vehicle, v);
            let tight = random_road_reference(v);
            for tyre in [Tyre::Point, Tyre::MovingAverage { length_m: 0.3 }] {
                for seed in [11, 12, 13] {
                    let road = tyre_road(&iso, seed, v * t_max + 1.0, tyre);
                    let a = simulate(Settings::default(), &road, v, t_max);
                    let b = simulate(tight, &road, v, t_max);
                    cases += 1;
                    if b.wheels.iter().any(|w| w.t_lc_s > 0.0) {
                        with_flights += 1;
                    }
                    // 16 steps per 0.1 m, halved from 8 ms: the steps of the plain rule.
                    let mut h16 = 0.008;
                    while h16 > 0.1 / (16.0 * v) {
                        h16 *= 0.5;
                    }
                    let plain_steps = (t_max - 0.2) / h16;
                    assert!(
                        (a.stats.steps as f64) < plain_steps,
                        "{class:?} {kmh} km/h {tyre:?}: {} steps, the plain rule {plain_steps}",
                        a.stats.steps
                    );
                    for j in 0..4 {
                        let err = (a.wheels[j].t_lc_s - b.wheels[j].t_lc_s).abs();
                        if err > worst.0 {
                            worst = (
                                err,
                                format!(
                                    "{class:?} {kmh} km/h {tyre:?} seed {seed} wheel {}",
                                    j + 1
                                ),
                            );
                        }
                    }
                }
            }
        }
    }
    eprintln!(
        "{cases} cases, {with_flights} with flights: worst T_LC error {:e} s ({})",
        worst.0, worst.1
    );
    assert!(
        with_flights >= cases / 2,
        "only {with_flights} of {cases} cases have flights"
    );
    assert!(
        worst.0 < 1e-6,
        "worst T_LC error {:e} s ({})",
        worst.0,
        worst.1
    );
}

/// Steps much longer than a grazing flight or contact, on ISO 8608 class C (point contact,
/// correlated tracks, 60 km/h, 5 s): 1 ms steps (4 per shortest wavelength) and 2 ms steps
/// (3 per wavelength, 8 nodes) against 8 nodes at 128 steps per wavelength. Before the fix,
/// the root search sampled a step's `Rbar` at 8 points and missed a 28 µs flight of wheel 4
/// (seed 4) between two samples (2.8e-5 s), and the screen, a cubic Hermite of `Rbar` from
/// the step's ends, missed a 0.66 ms contact of wheel 3 (seed 3) that the road input's quartic
/// part made (6.6e-4 s).
#[test]
fn long_steps_still_catch_grazing_flights() {
    let vehicle = Vehicle::gaz66();
    let v: f64 = 60.0 / 3.6;
    let t_max = 5.0;
    let iso = class_c(&vehicle, v);
    let tight = random_road_reference(v);
    for (seed, step_s, nodes) in [(4, 0.001, 5), (3, 0.002, 8)] {
        let (l, r) = iso.tracks(seed, v * t_max + 1.0).unwrap();
        let road = Road::new(Box::new(l), Box::new(r.unwrap()));
        // The step itself, not the road's step rule: one step per shortest wavelength lets
        // `step_s` stand.
        let ppw = 0.1 / (v * step_s);
        let coarse = Settings {
            points_per_wavelength: 1.0,
            ..Settings::exponential(step_s, nodes)
        };
        let a = simulate(coarse, &road, v, t_max);
        let b = simulate(tight, &road, v, t_max);
        for j in 0..4 {
            let err = (a.wheels[j].t_lc_s - b.wheels[j].t_lc_s).abs();
            assert_eq!(
                a.wheels[j].lift_offs,
                b.wheels[j].lift_offs,
                "seed {seed}, {ppw} steps per wavelength, {nodes} nodes, wheel {}",
                j + 1
            );
            assert!(
                err < 1e-6,
                "seed {seed}, {ppw} steps per wavelength, {nodes} nodes, wheel {}: {err:e} s",
                j + 1
            );
        }
    }
}

/// ISO 8608 class C with correlated (isotropic) tracks, starting 0.2 s in at `v` [m/s].
fn class_c(vehicle: &Vehicle, v: f64) -> ridesweep_core::Iso8608 {
    iso_class(ridesweep_core::IsoClass::C, vehicle, v)
}

/// ISO 8608 `class` with correlated (isotropic) tracks, starting 0.2 s in at `v` [m/s].
fn iso_class(
    class: ridesweep_core::IsoClass,
    vehicle: &Vehicle,
    v: f64,
) -> ridesweep_core::Iso8608 {
    use ridesweep_core::{Coherence, Iso8608, TrackCorrelation};
    Iso8608 {
        tracks: TrackCorrelation::Correlated(Coherence::Isotropic {
            track_width_m: 2.0 * vehicle.b,
        }),
        start_m: 0.2 * v,
        ..Iso8608::class(class)
    }
}

/// Both tracks of `iso` for `seed` over `length_m`, under `tyre`.
fn tyre_road(
    iso: &ridesweep_core::Iso8608,
    seed: u64,
    length_m: f64,
    tyre: ridesweep_core::Tyre,
) -> Road {
    let (l, r) = iso.tracks(seed, length_m).unwrap();
    Road::new(
        Box::new(tyre.harmonic(l).unwrap()),
        Box::new(tyre.harmonic(r.unwrap()).unwrap()),
    )
}

/// The reference of the random-road tests at `v` [m/s]: 8 nodes, a fixed step of 128 per
/// shortest wavelength (0.1 m), whatever the step rule would choose.
fn random_road_reference(v: f64) -> Settings {
    Settings {
        points_per_wavelength: 1.0,
        ..Settings::exponential(0.1 / (128.0 * v), 8)
    }
}

/// The body's RMS acceleration at the default step: the square of the acceleration is
/// integrated over the cubic Hermite of the acceleration and its jerk. On the published sine
/// sweep it stays within 2e-5 (relative) of 0.5 ms steps with 8 nodes; the trapezoid it
/// replaced was off by up to 4.6e-4.
#[test]
fn body_rms_acceleration_holds_at_the_default_step() {
    let (q, l, t0, t_max) = ridesweep_core::published::SINE_ROAD;
    let mut worst = 0.0f64;
    for i in 0..40 {
        let v = (40.0 + 50.0 * i as f64 / 39.0) / 3.6;
        let road = Road::both(Sine::new(q, l, v * t0).unwrap());
        let a = simulate(Settings::default(), &road, v, t_max);
        let b = simulate(Settings::exponential(0.0005, 8), &road, v, t_max);
        let (x, y) = (a.body.accel_rms_m_per_s2, b.body.accel_rms_m_per_s2);
        worst = worst.max(((x - y) / y).abs());
    }
    eprintln!("worst relative error of the RMS body acceleration {worst:e}");
    assert!(worst < 2e-5, "worst relative error {worst:e}");
}

/// The ride metrics (ISO 2631-1 `Wk`-weighted RMS, VDV and crest factor at the centre of mass
/// and at a seat) of 60 generated cases at the default setting against the 0.5 ms / 8-node
/// setting, within 1e-4. At revision 5 the crest factor's peak was the largest weighted
/// acceleration at each step's start, middle and end (5.2e-3 off here, 1.3e-3 over the
/// `ride-comfort` study's audit; the vertex of the parabola through the three now counts), and
/// the filter took every span after a transient as one cubic Hermite of the acceleration from
/// its ends (Wk RMS 2.4e-4, VDV 2.7e-4 off; those spans now go in four parts between exact
/// state rates of the dense output).
#[test]
fn ride_metrics_match_the_tight_setting() {
    use ridesweep_core::ride::RideSettings;
    let ride = Some(RideSettings {
        seat_x_m: 1.2,
        seat_y_m: 0.4,
        window: None,
    });
    let mut rng = ChaCha8Rng::seed_from_u64(31);
    let mut default = Solver::new(
        &Vehicle::gaz66(),
        Settings {
            ride,
            ..Settings::default()
        },
    )
    .unwrap();
    let mut tight = Solver::new(
        &Vehicle::gaz66(),
        Settings {
            ride,
            ..Settings::exponential(0.0005, 8)
        },
    )
    .unwrap();
    // Worst relative errors: Wk RMS, VDV, crest factor.
    let mut worst = [0.0f64; 3];
    for _ in 0..60 {
        let c = case(&mut rng);
        let input = RunInput {
            road: &c.road,
            speed_m_s: c.speed_m_s,
            t_max_s: 3.0,
        };
        let a = default.simulate(&input).unwrap().ride.unwrap();
        let b = tight.simulate(&input).unwrap().ride.unwrap();
        let rel = |x: f64, y: f64| {
            if y == 0.0 {
                x.abs()
            } else {
                ((x - y) / y).abs()
            }
        };
        for (k, (x, y)) in [
            (a.wk_rms_cog_m_per_s2, b.wk_rms_cog_m_per_s2),
            (a.wk_rms_seat_m_per_s2, b.wk_rms_seat_m_per_s2),
            (a.vdv_cog_m_per_s1_75, b.vdv_cog_m_per_s1_75),
            (a.vdv_seat_m_per_s1_75, b.vdv_seat_m_per_s1_75),
            (a.crest_factor_cog, b.crest_factor_cog),
            (a.crest_factor_seat, b.crest_factor_seat),
        ]
        .into_iter()
        .enumerate()
        {
            worst[k / 2] = worst[k / 2].max(rel(x, y));
        }
    }
    eprintln!(
        "worst relative errors over 60 cases: Wk RMS {:.2e}, VDV {:.2e}, crest factor {:.2e}",
        worst[0], worst[1], worst[2]
    );
    assert!(worst[0] < 1e-4, "Wk RMS {:e}", worst[0]);
    assert!(worst[1] < 1e-4, "VDV {:e}", worst[1]);
    assert!(worst[2] < 1e-4, "crest factor {:e}", worst[2]);
}

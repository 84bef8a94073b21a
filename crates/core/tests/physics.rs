//! Physics checks of the solver against known answers: the published table (MODEL.md 9) and
//! the independent checks of MODEL.md 10 (linear frequency response, rest, convergence,
//! energy balance, mirror symmetry), plus root-location accuracy and SIMD/portable identity.
#![allow(clippy::needless_range_loop)]

use faer::Mat;
use ridesweep_core::model::{ContactState, MatrixForm, NQ};
use ridesweep_core::published::{self, SINE_ROAD, SINE_SPEEDS_KMH};
use ridesweep_core::solver::ContactModel;
use ridesweep_core::{
    Bump, ParabolicPulse, Profile, Road, RunInput, RunResult, Settings, Side, Sine, Solver, Step,
    Sum, Vehicle,
};

fn sine_road(speed_m_s: f64) -> Road {
    let (q, l, t0, _) = SINE_ROAD;
    Road::both(Sine::new(q, l, speed_m_s * t0).unwrap())
}

fn run(solver: &mut Solver, road: &Road, speed_m_s: f64, t_max_s: f64) -> RunResult {
    solver
        .simulate(&RunInput {
            road,
            speed_m_s,
            t_max_s,
        })
        .unwrap()
}

fn run_sine(solver: &mut Solver, kmh: f64) -> RunResult {
    let v = kmh / 3.6;
    run(solver, &sine_road(v), v, SINE_ROAD.3)
}

#[test]
fn published_sine_table_within_6_ms_and_zeros_exact() {
    let mut solver = Solver::new(&Vehicle::gaz66(), Settings::default()).unwrap();
    for (i, &kmh) in SINE_SPEEDS_KMH.iter().enumerate() {
        let r = run_sine(&mut solver, kmh);
        for j in 0..4 {
            let want = published::sine_t_lc_s(i, j);
            let got = r.wheels[j].t_lc_s;
            if want == 0.0 {
                // Exactly +0.0 (not -0.0, which tables would print as such).
                assert_eq!(got.to_bits(), 0, "{kmh} km/h wheel {}: {got}", j + 1);
                assert_eq!(r.wheels[j].lift_offs, 0);
            } else {
                assert!(
                    (got - want).abs() <= published::SINE_TOLERANCE_S,
                    "{kmh} km/h wheel {}: {got} vs {want}",
                    j + 1
                );
            }
        }
    }
}

/// Steady-state response `Q(w) = (K - w^2 M + i w C)^-1 F(w)` of the always-in-contact model to
/// per-wheel road inputs `z_Dj = q_j sin(w (t - t_j))`, as the real 14 x 14 system of real and
/// imaginary parts. Returns `(Re Q, Im Q)` with `q(t) = q0 + Im(Q e^{iwt})`.
fn frequency_response(v: &Vehicle, w: f64, q: [f64; 4], t_j: [f64; 4]) -> ([f64; NQ], [f64; NQ]) {
    let mf = MatrixForm::new(v, ContactState::ALL);
    let kl = [v.k_lf, v.k_lf, v.k_lr, v.k_lr];
    let cl = [v.c_lf, v.c_lf, v.c_lr, v.c_lr];
    // Complex force amplitudes per generalised coordinate: wheel j adds (k + i w c) Z_j with
    // Z_j = q_j e^{-i w t_j} to its axle's heave row and +-b times that to its roll row.
    let mut f_re = [0.0; NQ];
    let mut f_im = [0.0; NQ];
    for j in 0..4 {
        let (zr, zi) = (q[j] * (w * t_j[j]).cos(), -q[j] * (w * t_j[j]).sin());
        let (fr, fi) = (kl[j] * zr - w * cl[j] * zi, kl[j] * zi + w * cl[j] * zr);
        let (rz, rpsi) = if j < 2 { (3, 4) } else { (5, 6) };
        let sgn = if j % 2 == 0 { 1.0 } else { -1.0 };
        f_re[rz] += fr;
        f_im[rz] += fi;
        f_re[rpsi] += sgn * v.b * fr;
        f_im[rpsi] += sgn * v.b * fi;
    }
    let n = NQ;
    let a = Mat::from_fn(2 * n, 2 * n, |i, j| {
        let (bi, bj) = (i / n, j / n);
        let (ii, jj) = (i % n, j % n);
        let kmw = mf.k[ii][jj] - if ii == jj { w * w * mf.m[ii] } else { 0.0 };
        let wc = w * mf.c[ii][jj];
        match (bi, bj) {
            (0, 0) | (1, 1) => kmw,
            (0, 1) => -wc,
            _ => wc,
        }
    });
    let rhs: Vec<f64> = f_re.iter().chain(f_im.iter()).copied().collect();
    let sol = ridesweep_core::linalg::solve(&a, &rhs);
    (
        std::array::from_fn(|i| sol[i]),
        std::array::from_fn(|i| sol[n + i]),
    )
}

/// Reported defect: on a road begun before the run, the first sample (`t = 0`) held the state
/// before the switches made there at once: `R_D3` -14,924 N with `s_3 = 1`, while the events
/// record a lift-off at `t = 0`.
#[test]
fn the_first_sample_holds_the_state_after_the_switches_at_the_start() {
    let speed = 60.0 / 3.6;
    let road = Road::both(Sine::new(0.02, 7.0, -3.0 * speed).unwrap());
    let settings = Settings {
        series_dt_s: Some(0.01),
        ..Settings::default()
    };
    let mut solver = Solver::new(&Vehicle::gaz66(), settings).unwrap();
    let (result, series) = solver
        .simulate_with_series(&RunInput {
            road: &road,
            speed_m_s: speed,
            t_max_s: 1.0,
        })
        .unwrap();
    let series = series.unwrap();
    let at_start: Vec<usize> = result
        .events
        .iter()
        .filter(|e| e.t_s == 0.0 && e.lift_off)
        .map(|e| e.wheel)
        .collect();
    assert!(
        !at_start.is_empty(),
        "no lift-off at t = 0: {:?}",
        result.events
    );
    assert_eq!(series.t_s[0], 0.0);
    assert_eq!(series.t_s[1], 0.01);
    for k in 0..series.len() {
        for j in 0..4 {
            let (r_d, rbar, s) = (series.r_d_n[k][j], series.rbar_n[k][j], series.s[k][j]);
            assert!(r_d >= 0.0, "sample {k}, wheel {j}: R_D {r_d} N");
            assert_eq!(
                s == 1,
                rbar >= 0.0,
                "sample {k}, wheel {j}: s {s}, Rbar {rbar} N"
            );
        }
    }
    for j in at_start {
        assert_eq!(series.s[0][j], 0, "wheel {j} lifted off at t = 0");
    }
}

#[test]
fn always_in_contact_mode_reproduces_the_linear_frequency_response() {
    let v = Vehicle::gaz66();
    let speed = 60.0 / 3.6;
    let (ql, qr, lam) = (0.03, 0.012, 5.0);
    let (x0l, x0r) = (2.0, 3.1);
    let road = Road::new(
        Box::new(Sine::new(ql, lam, x0l).unwrap()),
        Box::new(Sine::new(qr, lam, x0r).unwrap()),
    );
    let t_max = 40.0;
    let settings = Settings {
        contact: ContactModel::Always,
        series_dt_s: Some(0.01),
        ..Settings::default()
    };
    let mut solver = Solver::new(&v, settings).unwrap();
    let (_, series) = solver
        .simulate_with_series(&RunInput {
            road: &road,
            speed_m_s: speed,
            t_max_s: t_max,
        })
        .unwrap();
    let series = series.unwrap();
    let w = std::f64::consts::TAU * speed / lam;
    let da = v.wheelbase_m();
    let t_j = [
        x0l / speed,
        x0r / speed,
        (x0l + da) / speed,
        (x0r + da) / speed,
    ];
    let (qre, qim) = frequency_response(&v, w, [ql, qr, ql, qr], t_j);
    let q0 = ridesweep_core::statics::equilibrium(&v);
    // Over the last two seconds, every coordinate and rate within 1e-6 of its amplitude.
    let mut worst = 0.0f64;
    for k in 0..series.len() {
        let t = series.t_s[k];
        if t < t_max - 2.0 {
            continue;
        }
        let (c, s) = ((w * t).cos(), (w * t).sin());
        for i in 0..NQ {
            let amp = (qre[i] * qre[i] + qim[i] * qim[i]).sqrt();
            let want = q0[i] + qre[i] * s + qim[i] * c;
            let want_rate = w * (qre[i] * c - qim[i] * s);
            worst = worst.max((series.q[k][i] - want).abs() / amp);
            worst = worst.max((series.qd[k][i] - want_rate).abs() / (w * amp));
        }
    }
    eprintln!("frequency response: worst relative deviation {worst:e}");
    assert!(worst < 1e-6, "worst relative deviation {worst:e}");
}

/// A level road that does not declare itself flat, so the solver really integrates it.
#[derive(Debug)]
struct Level;

impl Profile for Level {
    fn eval(&self, _x_m: f64, _side: Side) -> (f64, f64) {
        (0.0, 0.0)
    }
    fn kinks(&self, _from_m: f64, _to_m: f64, _out: &mut Vec<f64>) {}
}

#[test]
fn vehicle_at_rest_on_a_level_road_stays_at_q0() {
    let v = Vehicle::gaz66();
    let mut solver = Solver::new(&v, Settings::default()).unwrap();
    let road = Road::new(Box::new(Level), Box::new(Level));
    let settings = Settings {
        series_dt_s: Some(1.0),
        ..Settings::default()
    };
    let mut with_series = Solver::new(&v, settings).unwrap();
    let (r, series) = with_series
        .simulate_with_series(&RunInput {
            road: &road,
            speed_m_s: 20.0,
            t_max_s: 60.0,
        })
        .unwrap();
    let series = series.unwrap();
    let q0 = ridesweep_core::statics::equilibrium(&v);
    for k in 0..series.len() {
        for i in 0..NQ {
            assert!(
                (series.q[k][i] - q0[i]).abs() < 1e-14,
                "t {} q{i}",
                series.t_s[k]
            );
            assert!(series.qd[k][i].abs() < 1e-13);
        }
    }
    assert!(
        r.stats.steps > 1000,
        "the level road must be integrated, not skipped"
    );
    let statics = ridesweep_core::statics::static_wheel_loads(&v);
    for j in 0..4 {
        assert_eq!(r.wheels[j].t_lc_s, 0.0);
        assert!((r.wheels[j].r_max_n - statics[j]).abs() < 1e-8 * statics[j]);
    }
    assert!(r.body.accel_peak_m_per_s2 < 1e-10);
    // The same on a road that says it is flat (the solver may skip the rest).
    let flat = Road::both(ridesweep_core::Flat);
    let r2 = run(&mut solver, &flat, 20.0, 60.0);
    assert_eq!(r2.wheels[0].t_lc_s, 0.0);
    assert!((r2.wheels[0].r_max_n - statics[0]).abs() < 1e-8 * statics[0]);
}

#[test]
fn t_lc_converges_as_the_step_shrinks_with_the_order_of_the_interpolation() {
    let v = Vehicle::gaz66();
    // Speeds where lift-offs are long, short and grazing.
    let speeds = [52.0, 55.0, 57.3, 60.0, 90.0];
    let mut reference = Solver::new(&v, Settings::exponential(0.00025, 8)).unwrap();
    let refs: Vec<RunResult> = speeds
        .iter()
        .map(|&k| run_sine(&mut reference, k))
        .collect();
    let mut errors = Vec::new();
    for h in [0.008, 0.004, 0.002] {
        let mut solver = Solver::new(&v, Settings::exponential(h, 3)).unwrap();
        let mut worst = 0.0f64;
        for (k, r0) in speeds.iter().zip(&refs) {
            let r = run_sine(&mut solver, *k);
            for j in 0..4 {
                assert_eq!(
                    r.wheels[j].lift_offs, r0.wheels[j].lift_offs,
                    "{k} km/h h {h}"
                );
                worst = worst.max((r.wheels[j].t_lc_s - r0.wheels[j].t_lc_s).abs());
            }
        }
        errors.push(worst);
    }
    let orders: Vec<f64> = errors.windows(2).map(|e| (e[0] / e[1]).log2()).collect();
    eprintln!("3-node T_LC errors at h = 8, 4, 2 ms: {errors:?}; observed orders {orders:.2?}");
    for o in &orders {
        assert!(*o > 2.5, "order {o} (errors {errors:?})");
    }
    // The default setting is far inside 1e-6 s.
    let mut solver = Solver::new(&v, Settings::default()).unwrap();
    for (k, r0) in speeds.iter().zip(&refs) {
        let r = run_sine(&mut solver, *k);
        for j in 0..4 {
            assert!(
                (r.wheels[j].t_lc_s - r0.wheels[j].t_lc_s).abs() < 1e-7,
                "{k} km/h"
            );
        }
    }
}

#[test]
fn contact_switches_are_located_to_better_than_a_nanosecond() {
    let mut solver = Solver::new(&Vehicle::gaz66(), Settings::default()).unwrap();
    for kmh in [50.0, 55.0, 60.0, 90.0] {
        let r = run_sine(&mut solver, kmh);
        assert!(!r.events.is_empty());
        for e in &r.events {
            assert!(e.uncertainty_s < 1e-9, "{kmh} km/h {e:?}");
        }
    }
}

#[test]
fn road_work_balances_dissipation_and_energy_change() {
    let v = Vehicle::gaz66();
    let settings = Settings {
        energy_audit: true,
        ..Settings::default()
    };
    let mut solver = Solver::new(&v, settings).unwrap();
    let pulse = Road::both(ParabolicPulse::new(0.05, 0.6, 20.0 / 3.6 * 0.5).unwrap());
    let cases: Vec<(&str, Road, f64)> = vec![
        (
            "sine 40 km/h, no lift-off",
            sine_road(40.0 / 3.6),
            40.0 / 3.6,
        ),
        ("sine 60 km/h, lift-offs", sine_road(60.0 / 3.6), 60.0 / 3.6),
        ("pulse 20 km/h", pulse, 20.0 / 3.6),
    ];
    for (name, road, speed) in cases {
        let r = run(&mut solver, &road, speed, 3.0);
        let e = r.energy.unwrap();
        let scale = e.road_work_j.abs() + e.suspension_dissipation_j + e.tyre_dissipation_j;
        assert!(scale > 1.0, "{name}: {e:?}");
        eprintln!(
            "energy {name}: road work {:.3} J, residual {:.3e} J",
            e.road_work_j,
            e.residual_j()
        );
        assert!(
            e.residual_j().abs() < 1e-6 * scale,
            "{name}: residual {} of {scale}: {e:?}",
            e.residual_j()
        );
    }
}

#[test]
fn swapping_the_tracks_swaps_the_wheels_bit_for_bit() {
    let v = Vehicle::gaz66();
    let mut solver = Solver::new(&v, Settings::default()).unwrap();
    let speed = 62.0 / 3.6;
    let make = || {
        Road::new(
            Box::new(Sine::new(0.065, 7.0, speed * 0.5).unwrap()),
            Box::new(Sine::new(0.04, 5.5, speed * 0.61).unwrap()),
        )
    };
    let a = run(&mut solver, &make(), speed, 5.0);
    let b = run(&mut solver, &make().mirrored(), speed, 5.0);
    assert!(a.wheels[0].lift_offs > 0 && a.wheels[1].lift_offs > 0);
    assert_ne!(a.wheels[0].t_lc_s, a.wheels[1].t_lc_s);
    for (j, m) in [(0, 1), (1, 0), (2, 3), (3, 2)] {
        let (x, y) = (&a.wheels[j], &b.wheels[m]);
        assert_eq!(x.t_lc_s.to_bits(), y.t_lc_s.to_bits(), "wheel {}", j + 1);
        assert_eq!(x.r_max_n.to_bits(), y.r_max_n.to_bits());
        assert_eq!(x.lift_offs, y.lift_offs);
        assert_eq!(x.longest_flight_s.to_bits(), y.longest_flight_s.to_bits());
        assert_eq!(x.stroke_max_m.to_bits(), y.stroke_max_m.to_bits());
        assert_eq!(x.stroke_min_m.to_bits(), y.stroke_min_m.to_bits());
    }
    assert_eq!(
        a.body.accel_rms_m_per_s2.to_bits(),
        b.body.accel_rms_m_per_s2.to_bits()
    );
    assert_eq!(
        a.body.roll_peak_rad.to_bits(),
        b.body.roll_peak_rad.to_bits()
    );
    assert_eq!(
        a.body.pitch_peak_rad.to_bits(),
        b.body.pitch_peak_rad.to_bits()
    );
}

#[test]
fn simd_and_portable_builds_give_the_same_bits() {
    let v = Vehicle::gaz66();
    let mut fast = Solver::new(&v, Settings::default()).unwrap();
    let mut portable = Solver::new(&v, Settings::default()).unwrap();
    portable.force_portable();
    for kmh in [45.0, 55.0, 75.0] {
        let a = run_sine(&mut fast, kmh);
        let b = run_sine(&mut portable, kmh);
        assert_eq!(a, b, "{kmh} km/h");
    }
}

#[test]
fn fixed_step_baseline_agrees_with_the_exact_solver_to_its_own_accuracy() {
    let v = Vehicle::gaz66();
    let mut exact = Solver::new(&v, Settings::default()).unwrap();
    let mut rk4 = Solver::new(&v, Settings::fixed_step(2e-4)).unwrap();
    let a = run_sine(&mut exact, 70.0);
    let b = run_sine(&mut rk4, 70.0);
    for j in 0..4 {
        let d = (a.wheels[j].t_lc_s - b.wheels[j].t_lc_s).abs();
        assert!(d < 5e-3 && d > 0.0, "wheel {}: {d}", j + 1);
    }
}

#[test]
fn weighted_rms_in_steady_state_equals_the_filtered_frequency_response() {
    use ridesweep_core::comfort::WkFilter;
    use ridesweep_core::ride::RideSettings;
    let v = Vehicle::gaz66();
    let speed = 50.0 / 3.6;
    let (q, lam, x0) = (0.01, 4.0, 1.0);
    let road = Road::both(Sine::new(q, lam, x0).unwrap());
    let period = lam / speed;
    let t_a = 20.0;
    let cycles = 40u32;
    let t_max = t_a + f64::from(cycles) * period + 0.3;
    let (seat_x, seat_y) = (1.2, 0.4);
    let settings = Settings {
        contact: ContactModel::Always,
        ride: Some(RideSettings {
            seat_x_m: seat_x,
            seat_y_m: seat_y,
            window: Some((t_a, t_a + f64::from(cycles) * period, cycles)),
        }),
        ..Settings::default()
    };
    let mut solver = Solver::new(&v, settings).unwrap();
    let r = run(&mut solver, &road, speed, t_max);
    let ride = r.ride.unwrap();
    let w = std::f64::consts::TAU * speed / lam;
    let da = v.wheelbase_m();
    let t_j = [x0 / speed, x0 / speed, (x0 + da) / speed, (x0 + da) / speed];
    let (qre, qim) = frequency_response(&v, w, [q; 4], t_j);
    // Acceleration amplitude at the centre of mass and at the seat (roll is zero here).
    let amp = |c: [f64; 3]| {
        let re = c[0] * qre[0] + c[1] * qre[1] + c[2] * qre[2];
        let im = c[0] * qim[0] + c[1] * qim[1] + c[2] * qim[2];
        w * w * re.hypot(im)
    };
    let wk = WkFilter::wk().magnitude(w / std::f64::consts::TAU);
    let want_cog = wk * amp([1.0, 0.0, 0.0]) / 2f64.sqrt();
    let want_seat = wk * amp([1.0, seat_x, seat_y]) / 2f64.sqrt();
    let got_cog = ride.ss_wk_rms_cog_m_per_s2.unwrap();
    let got_seat = ride.ss_wk_rms_seat_m_per_s2.unwrap();
    eprintln!("Wk RMS steady state: cog {got_cog} vs {want_cog}, seat {got_seat} vs {want_seat}");
    assert!(
        (got_cog / want_cog - 1.0).abs() < 1e-4,
        "{got_cog} vs {want_cog}"
    );
    assert!(
        (got_seat / want_seat - 1.0).abs() < 1e-4,
        "{got_seat} vs {want_seat}"
    );
    // Crest factor of a sine is sqrt(2); over the whole run the transient raises it.
    assert!(ride.crest_factor_cog > 1.3);
    assert!(ride.vdv_cog_m_per_s1_75 > 0.0);
    // Dynamic tyre load: never in flight here, contact fraction 1.
    for j in 0..4 {
        assert_eq!(r.tyre[j].contact_fraction, 1.0);
        assert!(r.tyre[j].dyn_load_rms_n > 0.0);
    }
}

#[test]
fn a_stiffly_damped_tyre_halves_the_step_and_still_converges() {
    let mut v = Vehicle::gaz66();
    v.c_lf = 400_000.0;
    v.c_lr = 400_000.0;
    let mut solver = Solver::new(&v, Settings::default()).unwrap();
    let mut reference = Solver::new(&v, Settings::exponential(0.0001, 8)).unwrap();
    for kmh in [55.0, 80.0] {
        let a = run_sine(&mut solver, kmh);
        let b = run_sine(&mut reference, kmh);
        for j in 0..4 {
            assert!(
                (a.wheels[j].t_lc_s - b.wheels[j].t_lc_s).abs() < 1e-6,
                "{kmh} km/h wheel {}",
                j + 1
            );
        }
    }
}

/// Issue 8, defect 2: in the always-in-contact model every tyre-load metric describes the
/// bilateral model that is integrated (the summary clipped `R_D` at zero: 49,134 N RMS
/// against 69,312 N in the time series).
#[test]
fn always_in_contact_tyre_loads_are_not_clipped_at_zero() {
    use ridesweep_core::ride::RideSettings;
    let v = Vehicle::gaz66();
    let speed = 60.0 / 3.6;
    let (q, lam) = (0.01, 0.5);
    let road = Road::both(Sine::new(q, lam, 0.0).unwrap());
    let period = lam / speed;
    let (t_a, cycles) = (2.0, 90u32);
    let t_max = 5.0;
    let settings = Settings {
        contact: ContactModel::Always,
        series_dt_s: Some(0.0005),
        ride: Some(RideSettings {
            seat_x_m: 0.0,
            seat_y_m: 0.0,
            window: Some((t_a, t_a + f64::from(cycles) * period, cycles)),
        }),
        ..Settings::default()
    };
    let mut solver = Solver::new(&v, settings).unwrap();
    let (r, series) = solver
        .simulate_with_series(&RunInput {
            road: &road,
            speed_m_s: speed,
            t_max_s: t_max,
        })
        .unwrap();
    let series = series.unwrap();
    // Linear frequency response (MODEL.md 10): R_Dj - R_static = (k_L + i w c_L)(Z_j - Zt_j).
    let w = std::f64::consts::TAU * speed / lam;
    let da = v.wheelbase_m();
    let t_j = [0.0, 0.0, da / speed, da / speed];
    let (qre, qim) = frequency_response(&v, w, [q; 4], t_j);
    let statics = ridesweep_core::statics::static_wheel_loads(&v);
    for j in 0..4 {
        let (k, c) = if j < 2 {
            (v.k_lf, v.c_lf)
        } else {
            (v.k_lr, v.c_lr)
        };
        let (iz, ipsi) = if j < 2 { (3, 4) } else { (5, 6) };
        let sgn = if j % 2 == 0 { 1.0 } else { -1.0 };
        let (zr, zi) = (q * (w * t_j[j]).cos(), -q * (w * t_j[j]).sin());
        let dr = zr - (qre[iz] + sgn * v.b * qre[ipsi]);
        let di = zi - (qim[iz] + sgn * v.b * qim[ipsi]);
        let want_rms = (k * dr - w * c * di).hypot(k * di + w * c * dr) / 2f64.sqrt();
        // The time series of the same run: trapezoidal RMS and minimum of R_D - R_static.
        let d: Vec<f64> = series.r_d_n.iter().map(|r| r[j] - statics[j]).collect();
        let dt = series.dt_s;
        let mut sq = 0.0;
        for k in 1..d.len() {
            sq += 0.5 * dt * (d[k - 1] * d[k - 1] + d[k] * d[k]);
        }
        let series_rms = (sq / series.t_s[d.len() - 1]).sqrt();
        let series_min = d.iter().copied().fold(f64::INFINITY, f64::min);
        let t = &r.tyre[j];
        eprintln!(
            "wheel {}: dyn load RMS {:.0} N (series {series_rms:.0}, frequency response \
             {want_rms:.0}), steady state {:.0} N, min {:.0} N (series {series_min:.0})",
            j + 1,
            t.dyn_load_rms_n,
            t.ss_dyn_load_rms_n.unwrap(),
            t.dyn_load_min_n
        );
        // The steady state is the linear response; over the whole run the wheel is at rest
        // until the road starts under it at `t_j`, then the start transient decays.
        let ss = t.ss_dyn_load_rms_n.unwrap();
        assert!((ss / want_rms - 1.0).abs() < 1e-4, "wheel {}: {ss}", j + 1);
        let want_run = want_rms * ((t_max - t_j[j]) / t_max).sqrt();
        assert!((t.dyn_load_rms_n / want_run - 1.0).abs() < 2e-3);
        assert!((t.dyn_load_rms_n / series_rms - 1.0).abs() < 1e-3);
        // The tyre pulls: the minimum is below -R_static, as in the series (sampled every
        // 0.5 ms, 1/60 of a road cycle: within 0.5 % of the amplitude).
        assert!(t.dyn_load_min_n < -statics[j]);
        assert!((t.dyn_load_min_n - series_min).abs() < 5e-3 * want_rms * 2f64.sqrt());
        assert!(t.dyn_load_min_n <= series_min + 1e-6);
        // Peak reaction and its ratio, the dynamic load coefficient, the steady-state peak.
        let w_m = &r.wheels[j];
        assert_eq!(w_m.static_load_n, statics[j]);
        assert!((w_m.dynamic_load_coefficient - t.dyn_load_rms_n / statics[j]).abs() < 1e-12);
        assert!((w_m.peak_load_ratio - w_m.r_max_n / statics[j]).abs() < 1e-12);
        let ss_peak = t.ss_r_max_n.unwrap();
        let want_peak = statics[j] + want_rms * 2f64.sqrt();
        assert!(
            (ss_peak / want_peak - 1.0).abs() < 1e-4,
            "wheel {}: steady-state peak {ss_peak} vs {want_peak}",
            j + 1
        );
        assert!(ss_peak <= w_m.r_max_n);
    }
}

/// A sample that falls exactly on a step edge of the road held the state and loads from
/// before the edge while its road height (read on the after side) was after it: the row at
/// the front step edge (0.4 s at 29.7 km/h, a 0.12 m step) showed `z_d` = 0.12 m beside the
/// static `Rbar` and the wheel still in contact. Every sample is now of one side, the after one.
#[test]
fn a_sample_on_a_road_kink_holds_the_state_after_it() {
    let v = Vehicle::gaz66();
    let speed = 29.7 / 3.6;
    let edge_s = 0.4;
    let road = Road::new(
        Box::new(ridesweep_core::Step::new(0.12, edge_s * speed).unwrap()),
        Box::new(ridesweep_core::Step::new(-0.05, edge_s * speed).unwrap()),
    );
    let settings = Settings {
        series_dt_s: Some(0.001),
        ..Settings::default()
    };
    let mut solver = Solver::new(&v, settings).unwrap();
    let (_, series) = solver
        .simulate_with_series(&RunInput {
            road: &road,
            speed_m_s: speed,
            t_max_s: 0.5,
        })
        .unwrap();
    let series = series.unwrap();
    let k = series
        .t_s
        .iter()
        .position(|&t| t == edge_s)
        .expect("a sample at the edge");
    let (before, at) = (series.rbar_n[k - 1], series.rbar_n[k]);
    // Left front: the tyre is pressed by the whole step, k_L * 0.12 m more than before.
    let k_l = v.k_lf;
    assert!(
        (at[0] - before[0] - k_l * 0.12).abs() < 0.05 * k_l * 0.12,
        "Rbar_1 {} -> {} N",
        before[0],
        at[0]
    );
    // Right front: the road drops away, the wheel is in the air from the edge on.
    assert_eq!((series.s[k - 1][1], series.s[k][1]), (1, 0));
    assert!(at[1] < 0.0, "Rbar_2 {} N", at[1]);
    // The last sample is still at t_max.
    assert_eq!(*series.t_s.last().unwrap(), 0.5);
}

#[test]
fn the_chattering_guard_limits_events_per_second_not_per_run() {
    use ridesweep_core::error::SolveError;
    // The published sine at 90 km/h lifts every wheel off once a cycle (3.6 cycles/s): about
    // 29 events per second, some 280 in 10 s. A limit of 60 events stops no second of it (a
    // limit on the whole run stopped it at about 2 s, as a long run on a rough road was
    // stopped at 100,000 events with the default), and the results equal the default's.
    let v = Vehicle::gaz66();
    let kmh = 90.0;
    let speed = kmh / 3.6;
    let road = sine_road(speed);
    let mut default = Solver::new(&v, Settings::default()).unwrap();
    let mut tight = Solver::new(
        &v,
        Settings {
            max_events: 60,
            ..Settings::default()
        },
    )
    .unwrap();
    let a = run(&mut default, &road, speed, 10.0);
    assert!(a.stats.events > 200, "{} events", a.stats.events);
    let b = run(&mut tight, &road, speed, 10.0);
    assert_eq!(a.wheels[0].t_lc_s.to_bits(), b.wheels[0].t_lc_s.to_bits());
    assert_eq!(a.stats.events, b.stats.events);
    // With 4 (and 8 for each of the road's two kinks: 20 per second) it stops in the first
    // second of lift-offs (30 events from 0.58 s to 1.58 s).
    let mut strict = Solver::new(
        &v,
        Settings {
            max_events: 4,
            ..Settings::default()
        },
    )
    .unwrap();
    let err = strict
        .simulate(&RunInput {
            road: &road,
            speed_m_s: speed,
            t_max_s: 10.0,
        })
        .unwrap_err();
    match err {
        e @ SolveError::TooManyEvents {
            t_s,
            max_events,
            window_s,
            kinks,
        } => {
            assert_eq!((max_events, window_s, kinks), (4 + 8 * 2, 1.0, 2));
            assert!(t_s < 1.6, "stopped at {t_s} s");
            // The limit the message names is explained (it read 100008 for a limit of 100000).
            assert!(
                e.to_string().contains("more than 20 contact events within 1 s of simulated time (4 of the setting max_events and 16 for the road's 2 kinks, two switches per wheel at each)"),
                "{e}"
            );
        }
        e => panic!("{e}"),
    }
}

/// A raised stop flag abandons the run with `Stopped`; a lowered one changes no bit.
#[test]
fn a_stop_flag_abandons_the_run_and_changes_nothing_until_raised() {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicUsize, Ordering};
    let v = 60.0 / 3.6;
    let road = sine_road(v);
    let mut plain = Solver::new(&Vehicle::gaz66(), Settings::default()).unwrap();
    let want = run(&mut plain, &road, v, 5.0);
    let flag = Arc::new(AtomicUsize::new(0));
    let mut solver = Solver::new(&Vehicle::gaz66(), Settings::default()).unwrap();
    solver.set_stop(Some(flag.clone()));
    let got = run(&mut solver, &road, v, 5.0);
    // Debug prints every f64 to round trip: equal text, equal bits.
    assert_eq!(
        format!("{:?}", want.values()),
        format!("{:?}", got.values())
    );
    flag.store(15, Ordering::Relaxed);
    let e = solver
        .simulate(&RunInput {
            road: &road,
            speed_m_s: v,
            t_max_s: 5.0,
        })
        .unwrap_err();
    assert!(
        matches!(e, ridesweep_core::SolveError::Stopped { .. }),
        "{e}"
    );
}

/// Reported defect: a road begun before the run stood under the wheels at `t = 0` while the
/// vehicle started in equilibrium on level road, so each wheel met the road's height there as
/// a vertical step: on a kerb 0.1 m high begun 10 m behind the front axle (the truck rolling
/// on level road 0.1 m up for the whole run) `r_max_1` was 88,917 N (static + 0.1 m of tyre
/// spring) and every wheel lifted off. The vehicle now starts at rest in equilibrium on the
/// road under it (MODEL.md 5): a constant height under all four wheels shifts every position
/// and changes no force, so the run on the kerb plus a bump ahead equals the run on the bump
/// alone.
#[test]
fn a_road_begun_before_the_run_is_under_the_wheels_already() {
    let v = Vehicle::gaz66();
    let speed = 30.0 / 3.6;
    let bump = || Bump::new(0.05, 0.6, 8.0).unwrap();
    let kerb_and_bump = || -> Box<dyn Profile> {
        Box::new(Sum(vec![
            Box::new(Step::new(0.1, -10.0).unwrap()),
            Box::new(bump()),
        ]))
    };
    let on_kerb = Road::new(kerb_and_bump(), kerb_and_bump());
    let level = Road::both(bump());
    let run = |road: &Road| {
        let mut solver = Solver::new(&v, Settings::default()).unwrap();
        solver
            .simulate(&RunInput {
                road,
                speed_m_s: speed,
                t_max_s: 3.0,
            })
            .unwrap()
    };
    let (a, b) = (run(&on_kerb), run(&level));
    for j in 0..4 {
        let (wa, wb) = (&a.wheels[j], &b.wheels[j]);
        let scale = wb.static_load_n;
        for (x, y, what) in [
            (wa.r_max_n, wb.r_max_n, "r_max"),
            (
                a.tyre[j].dyn_load_min_n,
                b.tyre[j].dyn_load_min_n,
                "dyn_load_min",
            ),
            (
                a.tyre[j].dyn_load_rms_n,
                b.tyre[j].dyn_load_rms_n,
                "dyn_load_rms",
            ),
        ] {
            assert!(
                (x - y).abs() <= 1e-6 * scale,
                "wheel {j}: {what} {x} on the kerb against {y}"
            );
        }
        assert_eq!(wa.lift_offs, wb.lift_offs, "wheel {j}");
        assert!(
            (wa.t_lc_s - wb.t_lc_s).abs() <= 1e-9,
            "wheel {j}: T_LC {} against {}",
            wa.t_lc_s,
            wb.t_lc_s
        );
        assert!(
            (wa.stroke_max_m - wb.stroke_max_m).abs() <= 1e-9,
            "wheel {j}: stroke"
        );
    }
    // A road met at `t = 0` exactly (a kerb at the front axle's start) is still met there.
    let met = run(&Road::both(Step::new(0.1, 0.0).unwrap()));
    assert!(met.wheels[0].r_max_n > 2.0 * met.wheels[0].static_load_n);
}

/// Reported defect: a lift-off at a road kink at `t = 0` (a sine going down from the start)
/// recorded a time uncertainty of 4.93e-3 s, the residual of the violated start read as a
/// root; a switch at a kink is at that instant (the same lift-off at a later kink recorded 0).
#[test]
fn a_switch_at_a_kink_at_the_start_has_no_time_uncertainty() {
    let speed = 60.0 / 3.6;
    let road = Road::both(Sine::new(-0.05, 5.0, 0.0).unwrap());
    let mut solver = Solver::new(&Vehicle::gaz66(), Settings::default()).unwrap();
    let r = run(&mut solver, &road, speed, 1.0);
    let at_start: Vec<_> = r.events.iter().filter(|e| e.t_s == 0.0).collect();
    assert!(!at_start.is_empty(), "{:?}", r.events);
    for e in at_start {
        assert_eq!(e.uncertainty_s, 0.0, "{e:?}");
    }
}

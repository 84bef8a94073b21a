//! The random road through the linear model, in frequency: in always-in-contact mode the RMS
//! dynamic tyre load and body acceleration on a long class C run equal the spectral integral
//! `∫ |H(n)|² |E(n)|² Gd(n) dn` over the band, for a point contact and for the tyre envelope
//! (`H` the linear model's frequency response, MODEL.md 10; `E` the envelope's transfer).
//!
//! The road has identical tracks (coherence 1), so the four wheels see one profile, the rear
//! ones `d_a / V` later. The realisation is a sum of discrete harmonics of amplitudes `A_k`
//! (iso8608 module documentation), so three numbers are compared per quantity:
//!
//! - the simulated RMS over a window of the run;
//! - the same window's RMS of the steady-state superposition `Σ_k Im(A_k E_k X(n_k) e^{iωt})`
//!   (the run must match it sample by sample: this checks the solver and the envelope);
//! - the spectral integral (the expectation over realisations), against which the simulated
//!   RMS is within 2 % for this long run.
//!
//! The dynamic tyre loads are `Rbar_j - Rbar_j(0)` from the run's time series (the vehicle
//! starts at rest in equilibrium), not the summary column, so nothing is clipped.
#![allow(clippy::needless_range_loop, clippy::print_stdout)]

use std::f64::consts::TAU;
use std::sync::Arc;

use faer::Mat;
use ridesweep_core::model::{ContactState, MatrixForm, NQ};
use ridesweep_core::road::{EnvelopedHarmonic, Harmonic, Tyre};
use ridesweep_core::solver::ContactModel;
use ridesweep_core::{Iso8608, IsoClass, Profile, Road, RunInput, Settings, Solver, Vehicle};

/// Complex number as `(re, im)`.
type C = (f64, f64);

fn mul(a: C, b: C) -> C {
    (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0)
}

fn abs2(a: C) -> f64 {
    a.0 * a.0 + a.1 * a.1
}

/// Responses `[dynamic load of wheels 1..4, body heave acceleration]` of the always-in-contact
/// model to a unit wave `z = e^{i κ x}` of `n` cycles/m under both tracks at speed `v_m_s`,
/// the front wheels at `x = V t`, the rear ones `d_a` behind.
fn response(v: &Vehicle, mf: &MatrixForm, n: f64, v_m_s: f64) -> [C; 5] {
    let w = TAU * n * v_m_s;
    let kl = [v.k_lf, v.k_lf, v.k_lr, v.k_lr];
    let cl = [v.c_lf, v.c_lf, v.c_lr, v.c_lr];
    let lag = v.wheelbase_m() / v_m_s;
    let z: [C; 4] = std::array::from_fn(|j| {
        let t = if j < 2 { 0.0 } else { lag };
        ((w * t).cos(), -(w * t).sin())
    });
    let stiff: [C; 4] = std::array::from_fn(|j| (kl[j], w * cl[j]));
    let mut f = [(0.0, 0.0); NQ];
    for j in 0..4 {
        let fj = mul(stiff[j], z[j]);
        let (rz, rpsi) = if j < 2 { (3, 4) } else { (5, 6) };
        let sgn = if j.is_multiple_of(2) { 1.0 } else { -1.0 };
        f[rz] = (f[rz].0 + fj.0, f[rz].1 + fj.1);
        f[rpsi] = (f[rpsi].0 + sgn * v.b * fj.0, f[rpsi].1 + sgn * v.b * fj.1);
    }
    let a = Mat::from_fn(2 * NQ, 2 * NQ, |i, j| {
        let (ii, jj) = (i % NQ, j % NQ);
        let kmw = mf.k[ii][jj] - if ii == jj { w * w * mf.m[ii] } else { 0.0 };
        let wc = w * mf.c[ii][jj];
        match (i / NQ, j / NQ) {
            (0, 0) | (1, 1) => kmw,
            (0, 1) => -wc,
            _ => wc,
        }
    });
    let rhs: Vec<f64> = f.iter().map(|c| c.0).chain(f.iter().map(|c| c.1)).collect();
    let sol = ridesweep_core::linalg::solve(&a, &rhs);
    let q: [C; NQ] = std::array::from_fn(|i| (sol[i], sol[NQ + i]));
    let tyre_point = |j: usize| {
        let (h, r) = if j < 2 { (q[3], q[4]) } else { (q[5], q[6]) };
        let sgn = if j.is_multiple_of(2) { 1.0 } else { -1.0 };
        (h.0 + sgn * v.b * r.0, h.1 + sgn * v.b * r.1)
    };
    let mut out = [(0.0, 0.0); 5];
    for j in 0..4 {
        let t = tyre_point(j);
        out[j] = mul(stiff[j], (z[j].0 - t.0, z[j].1 - t.1));
    }
    out[4] = (-w * w * q[0].0, -w * w * q[0].1);
    out
}

/// `∫ |X(n)|² |E(n)|² Gd(n) dn` over the band for each output, by the trapezoid rule in
/// `ln n` on 20000 intervals.
fn spectral_integral(v: &Vehicle, road: &Iso8608, tyre: Tyre, v_m_s: f64) -> [f64; 5] {
    let mf = MatrixForm::new(v, ContactState::ALL);
    let [lo, hi] = road.band_cycles_per_m;
    let m = 20_000;
    let step = (hi / lo).ln() / m as f64;
    let mut sum = [0.0; 5];
    for i in 0..=m {
        let n = lo * (step * i as f64).exp();
        let weight = if i == 0 || i == m { 0.5 } else { 1.0 };
        let x = response(v, &mf, n, v_m_s);
        let g = road.gd_m3(n) * tyre.transfer(n).powi(2) * n * step * weight;
        for o in 0..5 {
            sum[o] += abs2(x[o]) * g;
        }
    }
    sum
}

/// RMS over `[t0, t_max]` of the simulated outputs and of the steady-state superposition of
/// the harmonics as the tyre sees them, and the worst sample-by-sample gap between the two
/// relative to the superposition's RMS.
fn simulated_and_superposed(
    v: &Vehicle,
    harmonics: &[Harmonic],
    road: &Road,
    start_m: f64,
    v_m_s: f64,
    (t0, t_max): (f64, f64),
) -> ([f64; 5], [f64; 5], [f64; 5]) {
    let settings = Settings {
        contact: ContactModel::Always,
        series_dt_s: Some(0.01),
        ..Settings::default()
    };
    let mut solver = Solver::new(v, settings).unwrap();
    let (_, series) = solver
        .simulate_with_series(&RunInput {
            road,
            speed_m_s: v_m_s,
            t_max_s: t_max,
        })
        .unwrap();
    let s = series.unwrap();
    let mf = MatrixForm::new(v, ContactState::ALL);
    // Complex amplitude of each harmonic's output: A e^{i(φ - κ x0)} X(n).
    let amps: Vec<(f64, [C; 5])> = harmonics
        .iter()
        .map(|h| {
            let x = response(v, &mf, h.cycles_per_m, v_m_s);
            let ph = h.phase_rad - TAU * h.cycles_per_m * start_m;
            let c = (h.amplitude_m * ph.cos(), h.amplitude_m * ph.sin());
            (TAU * h.cycles_per_m * v_m_s, x.map(|x| mul(c, x)))
        })
        .collect();
    let (mut sim2, mut sup2, mut worst) = ([0.0; 5], [0.0; 5], [0.0f64; 5]);
    let mut count = 0.0;
    let mut gaps = Vec::new();
    for k in 0..s.len() {
        let t = s.t_s[k];
        if t < t0 {
            continue;
        }
        let sim: [f64; 5] = std::array::from_fn(|o| {
            if o < 4 {
                s.rbar_n[k][o] - s.rbar_n[0][o]
            } else {
                s.qdd[k][0]
            }
        });
        let mut sup = [0.0; 5];
        for (w, c) in &amps {
            let (sn, cs) = (w * t).sin_cos();
            for o in 0..5 {
                sup[o] += c[o].0 * sn + c[o].1 * cs;
            }
        }
        for o in 0..5 {
            sim2[o] += sim[o] * sim[o];
            sup2[o] += sup[o] * sup[o];
        }
        gaps.push(std::array::from_fn::<f64, 5, _>(|o| {
            (sim[o] - sup[o]).abs()
        }));
        count += 1.0;
    }
    let rms = |a: [f64; 5]| a.map(|v| (v / count).sqrt());
    let (sim, sup) = (rms(sim2), rms(sup2));
    for g in gaps {
        for o in 0..5 {
            worst[o] = worst[o].max(g[o] / sup[o]);
        }
    }
    (sim, sup, worst)
}

#[test]
fn always_mode_rms_equals_the_spectral_integral_for_point_and_envelope() {
    let v = Vehicle::gaz66();
    let v_m_s = 60.0 / 3.6;
    let (t0, t_max) = (10.0, 100.0);
    let spec = Iso8608 {
        start_m: 1.0,
        ..Iso8608::class(IsoClass::C)
    };
    let (track, _) = spec.tracks(7, v_m_s * t_max + 2.0).unwrap();
    let names = ["R1", "R2", "R3", "R4", "body z''"];
    for tyre in [Tyre::Point, Tyre::MovingAverage { length_m: 0.3 }] {
        let (road, harmonics): (Road, Vec<Harmonic>) = match tyre {
            Tyre::Point => (
                Road::shared(Arc::new(track.clone()) as Arc<dyn Profile>),
                track.harmonics().to_vec(),
            ),
            Tyre::MovingAverage { length_m } => {
                let env = EnvelopedHarmonic::new(&track, length_m).unwrap();
                let h = env.harmonics().to_vec();
                (Road::shared(Arc::new(env)), h)
            }
        };
        let (sim, sup, worst) =
            simulated_and_superposed(&v, &harmonics, &road, spec.start_m, v_m_s, (t0, t_max));
        let integral = spectral_integral(&v, &spec, tyre, v_m_s).map(f64::sqrt);
        for o in 0..5 {
            let rel = sim[o] / integral[o] - 1.0;
            println!(
                "{tyre:?} {}: simulated RMS {:.6e}, superposition {:.6e}, spectral integral {:.6e} ({:+.2} %), worst sample gap {:.1e}",
                names[o],
                sim[o],
                sup[o],
                integral[o],
                100.0 * rel,
                worst[o]
            );
            assert!(worst[o] < 1e-4, "{tyre:?} {}: gap {:e}", names[o], worst[o]);
            assert!(rel.abs() < 0.02, "{tyre:?} {}: {rel:+e}", names[o]);
        }
    }
}

//! Jumps over level stretches (`solver/free.rs`): on obstacle roads (pulses, bumps, kerbs,
//! potholes, ramps, with a point contact and under the moving-average envelope, unilateral
//! and always in contact), the default setting with its jumps gives the same flights and
//! events as the same setting stepping through, bit for bit, and every metric stays as close
//! to the tight setting (stepping through) as stepping does.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use ridesweep_core::road::envelope::MovingAverage;
use ridesweep_core::solver::ContactModel;
use ridesweep_core::{
    Bump, ParabolicPulse, Pothole, PotholeShape, Profile, Ramp, Road, RunInput, RunResult,
    Settings, Solver, Step, Vehicle,
};

/// An obstacle of a random kind from `start_m`, under a 0.3 m envelope one time in three.
fn obstacle(rng: &mut ChaCha8Rng, start_m: f64) -> (Box<dyn Profile>, String) {
    let (p, what): (Box<dyn Profile>, String) = match rng.random_range(0..6) {
        0 => {
            let (q, l) = (rng.random_range(0.03..0.15), rng.random_range(0.4..4.0));
            (
                Box::new(ParabolicPulse::new(q, l, start_m).unwrap()),
                format!("pulse {q:.3}/{l:.2}"),
            )
        }
        1 => {
            let (q, l) = (rng.random_range(0.03..0.15), rng.random_range(0.3..3.0));
            (
                Box::new(Bump::new(q, l, start_m).unwrap()),
                format!("bump {q:.3}/{l:.2}"),
            )
        }
        2 => {
            let q = rng.random_range(-0.1..0.1);
            (
                Box::new(Step::new(q, start_m).unwrap()),
                format!("kerb {q:.3}"),
            )
        }
        3 | 4 => {
            let (d, l) = (rng.random_range(0.02..0.1), rng.random_range(0.3..2.0));
            let shape = if rng.random_bool(0.5) {
                PotholeShape::Rectangular
            } else {
                PotholeShape::Cosine
            };
            (
                Box::new(Pothole::new(d, l, start_m, shape).unwrap()),
                format!("pothole {d:.3}/{l:.2} {shape:?}"),
            )
        }
        _ => {
            let (q, l) = (rng.random_range(-0.12..0.12), rng.random_range(0.3..2.0));
            (
                Box::new(Ramp::new(q, l, start_m).unwrap()),
                format!("ramp {q:.3}/{l:.2}"),
            )
        }
    };
    if rng.random_bool(1.0 / 3.0) {
        (
            Box::new(MovingAverage::new(std::sync::Arc::<dyn Profile>::from(p), 0.3).unwrap()),
            format!("{what} under 0.3 m"),
        )
    } else {
        (p, what)
    }
}

fn solver(settings: Settings, contact: ContactModel, stepping: bool) -> Solver {
    let mut s = Solver::new(
        &Vehicle::gaz66(),
        Settings {
            contact,
            ..settings
        },
    )
    .unwrap();
    if stepping {
        s.force_stepping();
    }
    s
}

#[test]
fn jumps_over_level_road_change_no_flight_and_no_metric() {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let n = 160;
    let t_max_s = 3.0;
    // Worst differences against the tight setting, jumping / stepping through: T_LC [s],
    // peak and smallest load and RMS load [static loads], strokes [m], peak and RMS
    // acceleration, pitch and roll peaks [relative].
    let names = [
        "T_LC",
        "peak load",
        "smallest load",
        "RMS load",
        "stroke",
        "peak acceleration",
        "RMS acceleration",
        "pitch and roll peaks",
    ];
    let mut worst = [[0.0f64; 8]; 2];
    let (mut steps_jump, mut steps_stepping) = (0u64, 0u64);
    for i in 0..n {
        let contact = if rng.random_bool(0.5) {
            ContactModel::Unilateral
        } else {
            ContactModel::Always
        };
        let v = rng.random_range(5.0..110.0) / 3.6;
        let left_start = v * rng.random_range(0.05..0.6);
        let (left, lw) = obstacle(&mut rng, left_start);
        let (right, rw) = if rng.random_bool(0.5) {
            let right_start = v * rng.random_range(0.05..0.6);
            obstacle(&mut rng, right_start)
        } else {
            (
                Box::new(ridesweep_core::Flat) as Box<dyn Profile>,
                "level".into(),
            )
        };
        let road = Road::new(left, right);
        let what = format!(
            "case {i}: {:.1} km/h {contact:?}, left {lw}, right {rw}",
            v * 3.6
        );
        let input = RunInput {
            road: &road,
            speed_m_s: v,
            t_max_s,
        };
        let run = |settings: Settings, stepping: bool| -> RunResult {
            solver(settings, contact, stepping)
                .simulate(&input)
                .unwrap()
        };
        let jump = run(Settings::default(), false);
        let step = run(Settings::default(), true);
        let tight = run(Settings::exponential(0.0005, 8), true);
        steps_jump += jump.stats.steps;
        steps_stepping += step.stats.steps;
        // The same flights as stepping through, bit for bit: the jump only ever ends the run.
        for j in 0..4 {
            assert_eq!(
                (jump.wheels[j].lift_offs, jump.wheels[j].t_lc_s.to_bits()),
                (step.wheels[j].lift_offs, step.wheels[j].t_lc_s.to_bits()),
                "{what}: wheel {}",
                j + 1
            );
        }
        let times = |r: &RunResult| -> Vec<(u64, usize)> {
            r.events
                .iter()
                .map(|e| (e.t_s.to_bits(), e.wheel))
                .collect()
        };
        assert_eq!(times(&jump), times(&step), "{what}: events");
        for (k, r) in [&jump, &step].into_iter().enumerate() {
            let w = &mut worst[k];
            let mut note = |m: usize, e: f64| w[m] = w[m].max(e);
            let rel = |x: f64, y: f64| {
                if y == 0.0 {
                    x.abs()
                } else {
                    ((x - y) / y).abs()
                }
            };
            for j in 0..4 {
                let (a, b) = (&r.wheels[j], &tight.wheels[j]);
                let rs = a.static_load_n;
                note(0, (a.t_lc_s - b.t_lc_s).abs());
                note(1, (a.r_max_n - b.r_max_n).abs() / rs);
                note(
                    2,
                    (r.tyre[j].dyn_load_min_n - tight.tyre[j].dyn_load_min_n).abs() / rs,
                );
                note(
                    3,
                    (r.tyre[j].dyn_load_rms_n - tight.tyre[j].dyn_load_rms_n).abs() / rs,
                );
                note(4, (a.stroke_max_m - b.stroke_max_m).abs());
                note(4, (a.stroke_min_m - b.stroke_min_m).abs());
            }
            let (a, b) = (&r.body, &tight.body);
            note(5, rel(a.accel_peak_m_per_s2, b.accel_peak_m_per_s2));
            note(6, rel(a.accel_rms_m_per_s2, b.accel_rms_m_per_s2));
            note(7, rel(a.pitch_peak_rad, b.pitch_peak_rad));
            note(7, rel(a.roll_peak_rad, b.roll_peak_rad));
        }
    }
    eprintln!(
        "{n} cases: {steps_jump} steps with jumps, {steps_stepping} stepping through \
         ({:.2} times fewer)",
        steps_stepping as f64 / steps_jump as f64
    );
    for (m, name) in names.iter().enumerate() {
        eprintln!(
            "{name:>22}: jumping {:.2e}, stepping {:.2e}",
            worst[0][m], worst[1][m]
        );
    }
    // Jumping is as close to the tight setting as stepping through (to 1e-9 of the scale, or
    // better).
    for (m, name) in names.iter().enumerate() {
        assert!(
            worst[0][m] <= worst[1][m] * 1.001 + 1e-9,
            "{name}: jumping {:e} against stepping {:e}",
            worst[0][m],
            worst[1][m]
        );
    }
    // And the jumps save steps: these runs spend most of their 3 s on level road.
    assert!(
        steps_stepping as f64 > 2.0 * steps_jump as f64,
        "{steps_jump} steps with jumps, {steps_stepping} without"
    );
}

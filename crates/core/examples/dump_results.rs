//! Dumps every `RunResult` column (as exact bits), the solver statistics, the events, the
//! energy audit and a digest of the time series for a fixed set of runs on different roads,
//! methods and settings, on both the AVX2 and the portable build of the integrator. Diff the
//! output of two commits to show that a change keeps the results bit-identical:
//! `cargo run -p ridesweep-core --example dump_results > before.txt`.

#[path = "common/result_bits.rs"]
mod result_bits;

use ridesweep_core::ride::RideSettings;
use ridesweep_core::solver::ContactModel;
use ridesweep_core::{
    Bump, Coherence, Interpolation, Iso8608, IsoClass, Measured, ParabolicPulse, Pothole,
    PotholeShape, Ramp, Road, RunInput, Settings, Sine, Solver, Step, Sum, TimeSeries,
    TrackCorrelation, Vehicle,
};

fn roads(speed_m_s: f64) -> Vec<(String, Road)> {
    let mut out = vec![
        (
            "sine".to_owned(),
            Road::both(Sine::new(0.065, 7.0, speed_m_s * 0.5).expect("road")),
        ),
        (
            "pulse".to_owned(),
            Road::both(ParabolicPulse::new(0.05, 0.6, speed_m_s * 0.5).expect("road")),
        ),
        (
            "step|bump".to_owned(),
            Road::new(
                Box::new(Step::new(0.08, 5.0).expect("road")),
                Box::new(Bump::new(0.05, 0.8, 3.0).expect("road")),
            ),
        ),
        (
            "pothole|ramp".to_owned(),
            Road::new(
                Box::new(Pothole::new(0.06, 0.4, 4.0, PotholeShape::Rectangular).expect("road")),
                Box::new(Ramp::new(0.1, 0.3, 2.0).expect("road")),
            ),
        ),
        (
            "cosine pothole + bump".to_owned(),
            Road::shared(std::sync::Arc::new(Sum(vec![
                Box::new(Pothole::new(0.05, 0.6, 2.0, PotholeShape::Cosine).expect("road")),
                Box::new(Bump::new(0.05, 0.8, 12.0).expect("road")),
            ]))),
        ),
    ];
    for interpolation in [Interpolation::Linear, Interpolation::Cubic] {
        let dx = 0.1;
        let x: Vec<f64> = (0..=600).map(|i| 1.0 + i as f64 * dx).collect();
        let z: Vec<f64> = x
            .iter()
            .map(|&x| 0.04 * (std::f64::consts::TAU * (x - 1.0) / 4.0).sin())
            .collect();
        out.push((
            format!("measured {interpolation:?}"),
            Road::both(Measured::new(x, z, interpolation).expect("road")),
        ));
    }
    let iso = Iso8608 {
        start_m: 2.0,
        band_cycles_per_m: [0.01, 3.0],
        tracks: TrackCorrelation::Correlated(Coherence::Isotropic { track_width_m: 1.8 }),
        ..Iso8608::class(IsoClass::E)
    };
    out.push((
        "iso E correlated".to_owned(),
        iso.road(11, speed_m_s * 3.0 + 5.0).expect("road"),
    ));
    out
}

fn settings() -> Vec<(&'static str, Settings)> {
    let ride = RideSettings {
        seat_x_m: 0.5,
        seat_y_m: 0.3,
        window: Some((1.0, 2.0, 1)),
    };
    vec![
        ("default", Settings::default()),
        ("exp 2 ms 8 nodes", Settings::exponential(0.002, 8)),
        (
            "audit+series+ride",
            Settings {
                energy_audit: true,
                series_dt_s: Some(0.01),
                ride: Some(ride),
                ..Settings::default()
            },
        ),
        (
            "always",
            Settings {
                contact: ContactModel::Always,
                ..Settings::default()
            },
        ),
        ("rk4 1e-4", Settings::fixed_step(1e-4)),
    ]
}

fn series_digest(ts: &TimeSeries) -> String {
    // FNV-1a over every sample's bits.
    let mut h: u64 = 0xcbf29ce484222325;
    let mut eat = |x: f64| {
        for b in x.to_bits().to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x100000001b3);
        }
    };
    for i in 0..ts.len() {
        eat(ts.t_s[i]);
        ts.q[i]
            .iter()
            .chain(&ts.qd[i])
            .chain(&ts.qdd[i])
            .for_each(|&x| eat(x));
        ts.rbar_n[i]
            .iter()
            .chain(&ts.r_d_n[i])
            .chain(&ts.f_t_n[i])
            .for_each(|&x| eat(x));
        ts.s[i].iter().for_each(|&x| eat(x as f64));
    }
    format!("{} samples, fnv {h:016x}", ts.len())
}

fn main() {
    let vehicle = Vehicle::gaz66();
    for portable in [false, true] {
        for (sname, settings) in settings() {
            let mut solver = Solver::new(&vehicle, settings).expect("settings");
            if portable {
                solver.force_portable();
            }
            for kmh in [20.0, 45.0, 70.0] {
                let speed = kmh / 3.6;
                for (rname, road) in roads(speed) {
                    let label = format!("portable={portable} {sname} {rname} {kmh} km/h");
                    let res = solver.simulate_with_series(&RunInput {
                        road: &road,
                        speed_m_s: speed,
                        t_max_s: 3.0,
                    });
                    let (r, ts) = match res {
                        Ok(x) => x,
                        Err(e) => {
                            println!("{label}: error {e}");
                            continue;
                        }
                    };
                    result_bits::print_result(&label, &r);
                    if let Some(ts) = &ts {
                        println!("{label}: series {}", series_digest(ts));
                    }
                }
            }
        }
    }
}

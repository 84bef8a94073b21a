//! Times the parts of an ISO 8608 class C run (harmonics, tables, solver) and measures the
//! `T_LC` error of solver settings against a tight one, for profilers and for choosing
//! defaults: `cargo run --release -p ridesweep-core --example profile_iso -- [SEEDS]`;
//! `-- setup [SEEDS]` prints the set-up lines alone (best of 5 repetitions), `-- tlc SEEDS
//! ENVELOPE_M` the `T_LC` of every run and wheel at the default setting (to diff two builds),
//! `-- bits SEEDS` every result column (as exact bits), the solver statistics and the events
//! of point-contact and enveloped runs under several settings (to show that a change keeps
//! ISO results bit-identical: diff the output of two builds).

#[path = "common/result_bits.rs"]
mod result_bits;

use std::sync::Arc;
use std::time::Instant;

use ridesweep_core::solver::ContactModel;
use ridesweep_core::{
    Coherence, Iso8608, IsoClass, Road, RunInput, RunResult, Settings, Side, Solver,
    TrackCorrelation, Tyre, Vehicle,
};

fn roads(seeds: &[u64], tyre: Tyre, length_m: f64) -> Vec<Road> {
    let vehicle = Vehicle::gaz66();
    let iso = Iso8608 {
        tracks: TrackCorrelation::Correlated(Coherence::Isotropic {
            track_width_m: 2.0 * vehicle.b,
        }),
        start_m: 0.2 * 60.0 / 3.6,
        ..Iso8608::class(IsoClass::C)
    };
    seeds
        .iter()
        .map(|&s| {
            let (l, r) = iso.tracks(s, length_m).expect("road");
            let l: Arc<dyn ridesweep_core::Profile> = tyre.harmonic(l).expect("tyre");
            let r = tyre.harmonic(r.expect("two tracks")).expect("tyre");
            Road::new(Box::new(l), Box::new(r))
        })
        .collect()
}

/// Milliseconds per run to draw the harmonics of both tracks, and to set a road up with its
/// tables (built on first use, so evaluated once).
fn setup_ms(seeds: &[u64], tyre: Tyre, length_m: f64) -> (f64, f64) {
    let n = seeds.len() as f64;
    let t = Instant::now();
    let _ = roads(seeds, Tyre::Point, 0.0);
    let draw = t.elapsed().as_secs_f64() / n;
    let t = Instant::now();
    let rs = roads(seeds, tyre, length_m);
    for r in &rs {
        let _ = (
            r.left.eval(10.0, Side::After),
            r.right.eval(10.0, Side::After),
        );
    }
    (draw * 1e3, t.elapsed().as_secs_f64() / n * 1e3)
}

fn run_all(roads: &[Road], settings: Settings) -> (Vec<RunResult>, f64) {
    let mut solver = Solver::new(&Vehicle::gaz66(), settings).expect("settings");
    let start = Instant::now();
    let out: Vec<RunResult> = roads
        .iter()
        .map(|road| {
            solver
                .simulate(&RunInput {
                    road,
                    speed_m_s: 60.0 / 3.6,
                    t_max_s: 5.0,
                })
                .expect("run")
        })
        .collect();
    (out, start.elapsed().as_secs_f64() / roads.len() as f64)
}

fn worst(a: &[RunResult], b: &[RunResult]) -> String {
    let mut e: Vec<f64> = a
        .iter()
        .zip(b)
        .flat_map(|(x, y)| (0..4).map(move |j| (x.wheels[j].t_lc_s - y.wheels[j].t_lc_s).abs()))
        .collect();
    e.sort_by(f64::total_cmp);
    format!(
        "{:.3e} s (median {:.1e}, 2nd worst {:.1e})",
        e[e.len() - 1],
        e[e.len() / 2],
        e[e.len().saturating_sub(2)]
    )
}

/// Every result column as exact bits, the statistics and the events of each seed's run on
/// point-contact and enveloped (0.3 m, 1 m) tracks, correlated and uncorrelated, under
/// several settings.
fn print_bits(seeds: &[u64], length_m: f64) {
    let settings = [
        ("default", Settings::default()),
        (
            "exp 8 ms 7 nodes ppw 4",
            Settings {
                points_per_wavelength: 4.0,
                ..Settings::exponential(0.008, 7)
            },
        ),
        (
            "exp 8 ms 3 nodes ppw 32",
            Settings {
                points_per_wavelength: 32.0,
                ..Settings::exponential(0.008, 3)
            },
        ),
        (
            "always",
            Settings {
                contact: ContactModel::Always,
                ..Settings::default()
            },
        ),
        (
            "audit",
            Settings {
                energy_audit: true,
                ..Settings::default()
            },
        ),
        ("rk4 1 ms", Settings::fixed_step(1e-3)),
    ];
    let tyres = [
        ("point", Tyre::Point),
        ("envelope 0.3 m", Tyre::MovingAverage { length_m: 0.3 }),
        ("envelope 1 m", Tyre::MovingAverage { length_m: 1.0 }),
    ];
    for (tname, tyre) in tyres {
        let mut rs = roads(seeds, tyre, length_m);
        // One identical-track road per tyre too (the solver evaluates one track for both).
        let (l, _) = Iso8608 {
            start_m: 0.2 * 60.0 / 3.6,
            ..Iso8608::class(IsoClass::C)
        }
        .tracks(seeds[0], length_m)
        .expect("road");
        rs.push(Road::shared(tyre.harmonic(l).expect("tyre")));
        for (sname, s) in &settings {
            let mut solver = Solver::new(&Vehicle::gaz66(), *s).expect("settings");
            for (k, road) in rs.iter().enumerate() {
                let label = format!("{tname} {sname} road {k}");
                let r = match solver.simulate(&RunInput {
                    road,
                    speed_m_s: 60.0 / 3.6,
                    t_max_s: 5.0,
                }) {
                    Ok(r) => r,
                    Err(e) => {
                        println!("{label}: error {e}");
                        continue;
                    }
                };
                result_bits::print_result(&label, &r);
            }
        }
    }
}

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    // `setup SEEDS`: the set-up lines alone (best of 5), for timing the road tables.
    let setup_only = args.first().is_some_and(|a| a == "setup");
    // `tlc SEEDS ENVELOPE_M`: `T_LC` of every run and wheel at the default setting, to diff
    // two builds.
    let tlc = args.first().is_some_and(|a| a == "tlc");
    // `bits SEEDS`: every result as exact bits, to diff two builds.
    let dump = args.first().is_some_and(|a| a == "bits");
    if setup_only || tlc || dump {
        args.remove(0);
    }
    let args: Vec<f64> = args.iter().map(|a| a.parse().expect("numbers")).collect();
    let n = args.first().copied().unwrap_or(5.0) as u64;
    let seeds: Vec<u64> = (1..=n).collect();
    let length_m = 60.0 / 3.6 * 5.0 - 0.2 * 60.0 / 3.6 + 1.0;
    if dump {
        print_bits(&seeds, length_m);
        return;
    }
    if let (true, [_, envelope_m]) = (tlc, &args[..]) {
        let tyre = if *envelope_m > 0.0 {
            Tyre::MovingAverage {
                length_m: *envelope_m,
            }
        } else {
            Tyre::Point
        };
        let rs = roads(&seeds, tyre, length_m);
        let s = Settings {
            points_per_wavelength: 32.0,
            ..Settings::exponential(0.008, 5)
        };
        let (res, _) = run_all(&rs, s);
        for (seed, r) in seeds.iter().zip(&res) {
            let t: Vec<String> = r
                .wheels
                .iter()
                .map(|w| format!("{:.12}", w.t_lc_s))
                .collect();
            println!("seed {seed}: {}", t.join(" "));
        }
        return;
    }
    if let [_, ppw, nodes, envelope_m] = args[..] {
        // One setting, for callgrind: set-up and solver of every seed.
        let tyre = if envelope_m > 0.0 {
            Tyre::MovingAverage {
                length_m: envelope_m,
            }
        } else {
            Tyre::Point
        };
        let rs = roads(&seeds, tyre, length_m);
        let s = Settings {
            points_per_wavelength: ppw,
            ..Settings::exponential(0.008, nodes as usize)
        };
        let (res, dt) = run_all(&rs, s);
        let sum: f64 = res.iter().map(|r| r.wheels[0].t_lc_s).sum();
        println!("{:.2} ms/run (checksum {sum:.9})", dt * 1e3);
        return;
    }
    for (name, tyre) in [
        ("point", Tyre::Point),
        ("envelope 0.3 m", Tyre::MovingAverage { length_m: 0.3 }),
    ] {
        if setup_only {
            let (mut draw, mut setup) = (f64::INFINITY, f64::INFINITY);
            for _ in 0..5 {
                let (d, s) = setup_ms(&seeds, tyre, length_m);
                draw = draw.min(d);
                setup = setup.min(s);
            }
            println!(
                "{name}: harmonics {draw:.2} ms, set-up incl. tables {setup:.2} ms per run (best of 5)"
            );
            continue;
        }
        let (draw, setup) = setup_ms(&seeds, tyre, length_m);
        let rs = roads(&seeds, tyre, length_m);
        println!("{name}: harmonics {draw:.2} ms, set-up incl. tables {setup:.2} ms per run");
        // A fixed step of 128 per shortest wavelength (0.1 m at 60 km/h), whatever the
        // step rule would choose.
        let tight = Settings {
            points_per_wavelength: 1.0,
            ..Settings::exponential(0.1 / (128.0 * 60.0 / 3.6), 8)
        };
        let (reference, _) = run_all(&rs, tight);
        for (ppw, nodes) in [
            (32.0, 5),
            (16.0, 5),
            (16.0, 6),
            (8.0, 5),
            (6.0, 5),
            (4.0, 5),
            (4.0, 6),
            (3.0, 6),
            (2.0, 6),
            (2.0, 7),
        ] {
            let s = Settings {
                points_per_wavelength: ppw,
                ..Settings::exponential(0.008, nodes)
            };
            let (res, dt) = run_all(&rs, s);
            let steps = res.iter().map(|r| r.stats.steps).sum::<u64>() / n;
            let events = res.iter().map(|r| r.stats.events).sum::<u64>() / n;
            let rhs = res.iter().map(|r| r.stats.rhs_evals).sum::<u64>() / n;
            println!(
                "  ppw {ppw:>4} nodes {nodes}: solver {:.2} ms/run, {steps} steps, {events} events, {rhs} rhs, worst T_LC err {}",
                dt * 1e3,
                worst(&res, &reference)
            );
        }
    }
}

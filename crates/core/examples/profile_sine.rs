//! Runs the sine sweep of the benchmark repeatedly with one setting, for profilers:
//! `cargo run --release -p ridesweep-core --example profile_sine -- STEP_S NODES REPS`.

use ridesweep_core::published::SINE_ROAD;
use ridesweep_core::{Road, RunInput, Settings, Sine, Solver, Vehicle};

fn main() {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("numbers"))
        .collect();
    let step = args.first().copied().unwrap_or(0.004);
    let nodes = args.get(1).copied().unwrap_or(5.0) as usize;
    let reps = args.get(2).copied().unwrap_or(10.0) as usize;
    let mut solver =
        Solver::new(&Vehicle::gaz66(), Settings::exponential(step, nodes)).expect("settings");
    let (q, l, t0, t_max) = SINE_ROAD;
    let start = std::time::Instant::now();
    let mut total = 0.0;
    for _ in 0..reps {
        for i in 0..200 {
            let v = (40.0 + 50.0 * i as f64 / 199.0) / 3.6;
            let road = Road::both(Sine::new(q, l, v * t0).expect("road"));
            let r = solver
                .simulate(&RunInput {
                    road: &road,
                    speed_m_s: v,
                    t_max_s: t_max,
                })
                .expect("run");
            total += r.wheels[0].t_lc_s;
        }
    }
    let rate = (reps * 200) as f64 / start.elapsed().as_secs_f64();
    println!("{rate:.0} sims/s (checksum {total:.6})");
    for kmh in [45.0, 60.0, 90.0] {
        let v: f64 = kmh / 3.6;
        let road = Road::both(Sine::new(q, l, v * t0).expect("road"));
        let r = solver
            .simulate(&RunInput {
                road: &road,
                speed_m_s: v,
                t_max_s: t_max,
            })
            .expect("run");
        println!("{kmh} km/h: {:?}", r.stats);
    }
}

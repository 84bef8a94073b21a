//! Worst `T_LC` error and single-thread rate of one solver setting on the sine sweep of the
//! benchmark, against a tight setting (0.5 ms, 8 nodes):
//! `cargo run --release -p ridesweep-core --example step_accuracy -- STEP_S NODES [SPEEDS]`.

use ridesweep_core::published::SINE_ROAD;
use ridesweep_core::{Road, RunInput, Settings, Sine, Solver, Vehicle};

fn t_lc(solver: &mut Solver, kmh: f64) -> ([f64; 4], u64) {
    let (q, l, t0, t_max) = SINE_ROAD;
    let v = kmh / 3.6;
    let road = Road::both(Sine::new(q, l, v * t0).expect("road"));
    let r = solver
        .simulate(&RunInput {
            road: &road,
            speed_m_s: v,
            t_max_s: t_max,
        })
        .expect("run");
    (std::array::from_fn(|j| r.wheels[j].t_lc_s), r.stats.steps)
}

fn main() {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("numbers"))
        .collect();
    let step = args.first().copied().unwrap_or(0.008);
    let nodes = args.get(1).copied().unwrap_or(5.0) as usize;
    let n = args.get(2).copied().unwrap_or(400.0) as usize;
    let kmh: Vec<f64> = (0..n)
        .map(|i| 40.0 + 50.0 * (i as f64 + 0.37) / n as f64)
        .collect();
    let mut tight =
        Solver::new(&Vehicle::gaz66(), Settings::exponential(0.0005, 8)).expect("settings");
    let reference: Vec<[f64; 4]> = kmh.iter().map(|&k| t_lc(&mut tight, k).0).collect();
    let mut solver =
        Solver::new(&Vehicle::gaz66(), Settings::exponential(step, nodes)).expect("settings");
    let start = std::time::Instant::now();
    let mut worst = (0.0f64, 0.0);
    let mut steps = 0;
    for (k, r) in kmh.iter().zip(&reference) {
        let (got, s) = t_lc(&mut solver, *k);
        steps += s;
        for j in 0..4 {
            let e = (got[j] - r[j]).abs();
            if e > worst.0 {
                worst = (e, *k);
            }
        }
    }
    let rate = n as f64 / start.elapsed().as_secs_f64();
    println!(
        "step {step} nodes {nodes}: {rate:.0} sims/s, {:.0} steps/run, worst T_LC err {:.3e} s at {:.3} km/h",
        steps as f64 / n as f64,
        worst.0,
        worst.1
    );
}

//! Prints `T_LC` per wheel on the parabolic pulse of MODEL.md 9 (q = 0.05 m, L = 0.6 m,
//! t0 = 0.5 s) for 5..50 km/h with the default solver, a tight reference and the RK4
//! baseline: `cargo run --release -p ridesweep-core --example pulse_table`.

use ridesweep_core::{ParabolicPulse, Road, RunInput, Settings, Solver, Vehicle};

fn main() {
    let v = Vehicle::gaz66();
    let mut solvers = [
        (
            "default",
            Solver::new(&v, Settings::default()).expect("settings"),
        ),
        (
            "reference",
            Solver::new(&v, Settings::exponential(0.00025, 8)).expect("settings"),
        ),
        (
            "rk4 1e-5",
            Solver::new(&v, Settings::fixed_step(1e-5)).expect("settings"),
        ),
    ];
    for kmh in (1..=10).map(|k| 5.0 * k as f64) {
        let speed = kmh / 3.6;
        let road = Road::both(ParabolicPulse::new(0.05, 0.6, speed * 0.5).expect("road"));
        print!("{kmh:>4} km/h");
        for (name, s) in solvers.iter_mut() {
            let r = s
                .simulate(&RunInput {
                    road: &road,
                    speed_m_s: speed,
                    t_max_s: 3.0,
                })
                .expect("run");
            print!(
                "  {name}: {:.6} {:.6} ({} {})",
                r.wheels[0].t_lc_s,
                r.wheels[2].t_lc_s,
                r.wheels[0].lift_offs,
                r.wheels[2].lift_offs
            );
        }
        println!();
    }
}

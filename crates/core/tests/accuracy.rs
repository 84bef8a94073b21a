//! Accuracy of `T_LC` against the solver's own tight setting: road kinks that coincide with
//! step ends or other stops to within rounding (issue 8, defect 1).

use ridesweep_core::{Road, RunInput, RunResult, Settings, Sine, Solver, Vehicle};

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

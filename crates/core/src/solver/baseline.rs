//! Baseline in the spirit of the source's procedure: classical fixed-step RK4 with the contact
//! states frozen during each step and updated after it. Road kinks are stepped across; switch
//! times are interpolated linearly in `Rbar` between the two steps that bracket them.

use crate::error::SolveError;
use crate::metrics::{RunResult, SolverStats};
use crate::model::{self, ContactState, NQ, NX, axle_inputs};
use crate::road::Side;

use super::chatter::ChatterGuard;
use super::evaluate::Evaluator;
use super::plant::Plant;
use super::recorder::Recorder;
use super::settings::RunInput;

/// Runs the baseline at the step `dt` [s]; stops after `max_events` contact events within
/// one window of simulated time ([`ChatterGuard`]).
pub(crate) fn run(
    plant: &Plant,
    max_events: usize,
    run: &RunInput<'_>,
    dt: f64,
) -> Result<RunResult, SolveError> {
    let mut stats = SolverStats::default();
    let mut chatter = ChatterGuard::new(max_events, 0);
    let ev = Evaluator::new(plant, run);
    let vehicle = plant.vehicle;
    let wp = plant.wp;
    let t_max = run.t_max_s;
    let bounce_row = plant.system(ContactState(0)).a[NQ];
    let mut rec = Recorder::new(false, plant.r_static, None, None, false, bounce_row);
    let mut s = ContactState::ALL;
    let mut x = plant.start_state(&std::array::from_fn(|j| {
        ev.road_at(0.0, j, None, Side::Before).0
    }));
    let mut t = 0.0;
    let mut v0 = ev.wheel_inputs(0.0, None, Side::After, &mut stats);
    let mut pt = plant.point(s, &x, &v0, &[0.0; 4]);
    rec.point(t, &pt, s, &vehicle);
    let n = (t_max / dt).ceil() as u64;
    for k in 0..n {
        let t1 = ((k + 1) as f64 * dt).min(t_max);
        let tau = t1 - t;
        let sys = plant.system(s).clone();
        let f = |tt: f64, xx: &[f64; NX], stats: &mut SolverStats| {
            let v = ev.wheel_inputs(tt, None, Side::After, stats);
            stats.rhs_evals += 1;
            sys.derivative(xx, &axle_inputs(&v))
        };
        let add = |a: &[f64; NX], k: &[f64; NX], c: f64| -> [f64; NX] {
            std::array::from_fn(|i| a[i] + c * k[i])
        };
        let k1 = f(t, &x, &mut stats);
        let k2 = f(t + 0.5 * tau, &add(&x, &k1, 0.5 * tau), &mut stats);
        let k3 = f(t + 0.5 * tau, &add(&x, &k2, 0.5 * tau), &mut stats);
        let k4 = f(t1, &add(&x, &k3, tau), &mut stats);
        let x1: [f64; NX] = std::array::from_fn(|i| {
            x[i] + tau / 6.0 * ((k1[i] + 2.0 * k2[i]) + (2.0 * k3[i] + k4[i]))
        });
        stats.steps += 1;
        if !x1.iter().all(|v| v.is_finite()) {
            return Err(SolveError::NonFinite { t_s: t1 });
        }
        let v1 = ev.wheel_inputs(t1, None, Side::After, &mut stats);
        let p1 = plant.point(s, &x1, &v1, &[0.0; 4]);
        rec.interval(t, &pt, t1, tau, &p1, s, &vehicle, None);
        let mut s_new = s;
        for j in 0..4 {
            let violated = if s.touches(j) {
                p1.rbar[j] < 0.0
            } else {
                p1.rbar[j] >= 0.0
            };
            if violated {
                let (g0, g1) = (pt.rbar[j], p1.rbar[j]);
                let frac = if g0 != g1 {
                    (g0 / (g0 - g1)).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                let t_e = t + frac * tau;
                let delta = ev.road_at(t_e, j, None, Side::After).0
                    - model::tyre_points(&vehicle, &x1[..NQ])[j];
                rec.event(t_e, j, s.touches(j), delta, frac.min(1.0 - frac) * tau, &wp);
                stats.events += 1;
                s_new = s_new.flipped(j);
            }
        }
        chatter.record(t1, (s_new.0 ^ s.0).count_ones() as usize)?;
        s = s_new;
        t = t1;
        x = x1;
        v0 = v1;
        pt = plant.point(s, &x, &v0, &[0.0; 4]);
        rec.point(t, &pt, s, &vehicle);
    }
    let mut r = rec.finish(t_max, &plant.r_static);
    r.stats = stats;
    Ok(r)
}

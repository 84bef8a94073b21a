//! The stops of a run: instants at which the exponential method must end a step (the road's
//! kinks under every wheel with its axle delay, the ends of the steady-state window), merged
//! where they coincide to within rounding.

use crate::ride::RideSettings;
use crate::vehicle::Vehicle;

use super::settings::RunInput;

/// Stops closer than this [s] (times `max(1, t / 1 s)`) coincide: they are merged, and a
/// step that would end this close to a stop ends exactly at it.
pub(crate) const MIN_STEP_S: f64 = 1e-12;

/// Distance [s] below which two instants near `t_s` count as the same one: far above the
/// rounding of `t` (about `1e-16 t`) and of the road's `x = V t - offset` (an ulp of `x` is
/// `1e-16 V t`), far below anything the dynamics resolve.
pub(crate) fn coincide_s(t_s: f64) -> f64 {
    MIN_STEP_S * t_s.abs().max(1.0)
}

/// A time at which the integrator must stop, with the exact kink distance per wheel.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Stop {
    /// Time of the stop [s].
    pub t_s: f64,
    /// Wheels with a kink here, bit j.
    pub mask: u8,
    /// Exact kink distance per wheel (valid where `mask` is set).
    pub x_m: [f64; 4],
}

/// Kink stops of the road in `(0, t_max]`, grouped by exact time. A kink within rounding of
/// `t_max` (or exactly at it) is a stop at `t_max`, so that the last step lands on it and
/// reads the road before it: the road past the run's end never enters the run.
pub(crate) fn stops(
    vehicle: &Vehicle,
    ride: Option<RideSettings>,
    run: &RunInput<'_>,
) -> Vec<Stop> {
    let v = run.speed_m_s;
    let da = vehicle.wheelbase_m();
    let off = [0.0, 0.0, da, da];
    let t_max = run.t_max_s;
    let end = t_max + coincide_s(t_max);
    let mut raw: Vec<(f64, usize, f64)> = Vec::new();
    let mut buf = Vec::new();
    for j in 0..4 {
        buf.clear();
        run.road
            .track(j)
            .kinks(f64::NEG_INFINITY, v * end - off[j], &mut buf);
        for &x in &buf {
            let t = (x + off[j]) / v;
            if t > 0.0 && t <= end {
                raw.push((t.min(t_max), j, x));
            }
        }
    }
    raw.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    // Ends of the steady-state window are stops too (no wheel has a kink there), so that no
    // interval straddles them.
    if let Some((w0, w1, _)) = ride.and_then(|r| r.window) {
        for t in [w0, w1] {
            if t > 0.0 && t < t_max {
                raw.push((t, 4, 0.0));
            }
        }
        raw.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    }
    // Stops that coincide to within rounding (a left and a right kink, a front kink and a
    // rear kink `d_a / V` later, a pulse's end and another profile's start, a window end)
    // are one stop at the earliest of their times, with every wheel's exact kink distance.
    // A wheel with two kinks that close keeps them apart (one exact distance per stop).
    let mut stops: Vec<Stop> = Vec::new();
    for (t, j, x) in raw {
        let bit = if j < 4 { 1u8 << j } else { 0 };
        match stops.last_mut() {
            Some(s) if t - s.t_s <= coincide_s(t) && s.mask & bit == 0 => {
                s.mask |= bit;
                if j < 4 {
                    s.x_m[j] = x;
                }
            }
            _ => {
                let mut xs = [0.0; 4];
                if j < 4 {
                    xs[j] = x;
                }
                stops.push(Stop {
                    // Within rounding of the end: at it, where the last step lands.
                    t_s: if t_max - t <= coincide_s(t_max) {
                        t_max
                    } else {
                        t
                    },
                    mask: bit,
                    x_m: xs,
                });
            }
        }
    }
    stops
}

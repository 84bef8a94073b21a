//! Warnings for legal but costly or pointless values, gathered while every run is validated.
//!
//! Each estimate is an upper bound a user can check by hand:
//!
//! - **Integration steps** per run: `t_max_s / h`, with `h` the default step (8 ms) halved
//!   until `h <= λ_min / (32 V)` (the solver's rule; `λ_min` the shortest wavelength of a sine
//!   or random road). Above [`LONG_RUN_STEPS`] a run takes minutes.
//! - **Contact events** per window of the solver's chatter guard (1 s of simulated time) on a
//!   sine road: at most one lift-off and one touch-down per wheel and cycle, `8 V / L` per
//!   second. Above the solver's limit (100 000 per window) such runs stop with "contact
//!   chattering".
//! - **Random-road table**: `(V t_max + margin) / (λ_min / 10)` nodes per track, 24 bytes
//!   each; past [`ridesweep_core::road::iso8608::MAX_TABLE_NODES`] the road is summed
//!   harmonic by harmonic, hundreds of times slower.
//! - **Unreached road objects**: a sine, pulse or obstacle that starts past the front axle's
//!   last position `V t_max` leaves the run on a flat road.
//! - **Steep analytic roads**: a sine (`2π |q| / L`), parabolic pulse (`4 |q| / L`), bump
//!   (`π |h| / L`), ramp (`|h| / L`) or cosine pothole (`π d / L`) whose peak slope exceeds
//!   the 10 m/m a measured profile may have between samples ([`limits::MAX_SLOPE`]). Such a
//!   road is run as given (a step or a rectangular pothole is a vertical edge by design), but
//!   the point contact climbs it at that slope, so strokes and loads grow without bound as
//!   the slope does (a 1 m sine of 1 cm wavelength gave 178 m strokes).
//! - **No steady state**: a `ride.settle_s` not below a run's `t_max_s` leaves no window for
//!   the steady-state ride metrics, which are then NaN.

use std::fmt;

use ridesweep_core::error::Shown;
use ridesweep_core::road::iso8608::{MAX_TABLE_NODES, NODES_PER_WAVELENGTH};
use ridesweep_core::solver::EVENT_WINDOW_S;
use ridesweep_core::{Settings, Tyre};

use super::{RoadSpec, RunSpec, TrackSpec, limits};

/// Integration steps per run above which a warning is given.
pub const LONG_RUN_STEPS: f64 = 1e7;

/// Bytes of the time series of a study above which a warning is given (256 MB).
pub const LARGE_SERIES_BYTES: f64 = 256e6;

/// A legal value that will cost much or do nothing, with the estimate.
#[derive(Debug, Clone, PartialEq)]
pub struct Warning {
    /// Key path the warning is about (`t_max_s`, `road.start_s`, `outputs.time_series`).
    pub key: String,
    /// What was found and what it implies.
    pub message: String,
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.key, self.message)
    }
}

/// The worst case of one kind over the runs: the largest estimate, its run and how many runs
/// are affected.
#[derive(Debug, Clone, Copy, Default)]
struct Worst {
    runs: u64,
    run_id: u64,
    value: f64,
}

impl Worst {
    fn add(&mut self, run_id: u64, value: f64) {
        if self.runs == 0 || value > self.value {
            self.value = value;
            self.run_id = run_id;
        }
        self.runs += 1;
    }

    /// `later`'s runs after this one's, as if added one by one in order.
    fn merge(&mut self, later: Worst) {
        if later.runs > 0 && (self.runs == 0 || later.value > self.value) {
            self.value = later.value;
            self.run_id = later.run_id;
        }
        self.runs += later.runs;
    }
}

/// Estimates of every run, accumulated in run order.
#[derive(Debug, Clone, Default)]
pub(crate) struct Costs {
    steps: Worst,
    events: Worst,
    table: Worst,
    unreached: Worst,
    /// Runs with an analytic road object steeper than [`limits::MAX_SLOPE`], by peak slope.
    steep: Worst,
    /// The run with the least time after its `ride.settle_s` among runs with ride metrics
    /// (the first of equal ones): its id, `t_max_s` and `settle_s` [s].
    shortest_ride: Option<(u64, f64, f64)>,
    /// Longest `t_max_s` of any run [s].
    pub(crate) max_t_max_s: f64,
}

/// Shortest wavelength [m] of a sine or random road object and its parts; `inf` if none.
fn min_wavelength_m(road: &RoadSpec) -> f64 {
    match road {
        RoadSpec::Tracks { left, right, .. } => {
            let w = |t: &super::TrackSpec| match t {
                super::TrackSpec::Sine(s) => s.wavelength_m,
                _ => f64::INFINITY,
            };
            w(left).min(w(right))
        }
        RoadSpec::Iso8608 { road, .. } => 1.0 / road.band_cycles_per_m[1],
        RoadSpec::Measured { .. } => f64::INFINITY,
        RoadSpec::Sum(parts) => parts
            .iter()
            .map(min_wavelength_m)
            .fold(f64::INFINITY, f64::min),
    }
}

/// Peak slope [m/m] of one track of an analytic road object under `tyre`; with a point
/// contact 0 for a step and a rectangular pothole, whose vertical edges are what they are
/// (their height on the tyre spring at once, no damper impulse). Under a moving-average
/// envelope of length `L` an edge of height `h` is a ramp of slope `|h| / L` (a 1 mm envelope
/// on a 0.1 m kerb: 100 m/m, and the tyre damper's force `c_L V |h| / L`); the smooth objects'
/// slopes are bounded by their point-contact ones.
fn peak_slope(t: &TrackSpec, tyre: Tyre) -> f64 {
    use std::f64::consts::{PI, TAU};
    let edge = |h: f64| match tyre {
        Tyre::Point => 0.0,
        Tyre::MovingAverage { length_m } => h.abs() / length_m,
    };
    match t {
        TrackSpec::Sine(s) => TAU * s.amplitude_m.abs() / s.wavelength_m,
        TrackSpec::ParabolicPulse(p) => 4.0 * p.height_m.abs() / p.length_m,
        TrackSpec::Bump(b) => PI * b.height_m.abs() / b.length_m,
        TrackSpec::Ramp(r) => r.height_m.abs() / r.length_m,
        TrackSpec::Pothole(p) => match p.shape {
            ridesweep_core::PotholeShape::Cosine => PI * p.depth_m / p.length_m,
            ridesweep_core::PotholeShape::Rectangular => edge(p.depth_m),
        },
        TrackSpec::Step(st) => edge(st.height_m),
    }
}

/// Visits every road object of a run, parts of sums included.
fn each_object(road: &RoadSpec, f: &mut impl FnMut(&RoadSpec)) {
    f(road);
    if let RoadSpec::Sum(parts) = road {
        for p in parts {
            each_object(p, f);
        }
    }
}

/// The integrator's step [s] for `run`, about: its `solver.step_s` halved until
/// `solver.points_per_wavelength` steps cover the road's shortest wavelength (the solver's
/// rule for a single wavelength; random roads take somewhat longer steps).
pub(crate) fn step_estimate_s(run: &RunSpec) -> f64 {
    let lambda = min_wavelength_m(&run.road);
    let mut h = run.step_s;
    if lambda.is_finite() {
        let floor = h / 4096.0;
        while h > lambda / (run.speed_m_s * run.points_per_wavelength) && h > floor {
            h *= 0.5;
        }
    }
    h
}

impl Costs {
    /// The estimates of `later`, whose runs all come after this one's.
    pub(crate) fn merge(&mut self, later: Costs) {
        self.steps.merge(later.steps);
        self.events.merge(later.events);
        self.table.merge(later.table);
        self.unreached.merge(later.unreached);
        self.steep.merge(later.steep);
        if let Some(later) = later.shortest_ride
            && self
                .shortest_ride
                .is_none_or(|r| later.2 - later.1 > r.2 - r.1)
        {
            self.shortest_ride = Some(later);
        }
        self.max_t_max_s = self.max_t_max_s.max(later.max_t_max_s);
    }

    /// Adds the estimates of one run.
    pub(crate) fn add(&mut self, run: &RunSpec) {
        let v = run.speed_m_s;
        let travel_m = v * run.t_max_s;
        self.max_t_max_s = self.max_t_max_s.max(run.t_max_s);
        if let Some(settle_s) = run.settle_s
            && self
                .shortest_ride
                .is_none_or(|(_, t, s)| settle_s - run.t_max_s > s - t)
        {
            self.shortest_ride = Some((run.run_id, run.t_max_s, settle_s));
        }
        let steps = run.t_max_s / step_estimate_s(run);
        if steps > LONG_RUN_STEPS {
            self.steps.add(run.run_id, steps);
        }
        let max_events = Settings::default().max_events as f64;
        let mut events = 0.0;
        let mut table = 0.0f64;
        let mut unreached = false;
        let mut slope = 0.0f64;
        each_object(&run.road, &mut |o| match o {
            RoadSpec::Tracks { left, right, .. } => {
                for t in [left, right] {
                    slope = slope.max(peak_slope(t, run.tyre));
                    if t.start_m() > travel_m {
                        unreached = true;
                    }
                    if let super::TrackSpec::Sine(s) = t {
                        // The travel within one window of the chatter guard.
                        let window_m = (travel_m - s.start_m).min(v * EVENT_WINDOW_S);
                        events += 4.0 * (window_m / s.wavelength_m).max(0.0);
                    }
                }
            }
            RoadSpec::Iso8608 { road, length_m, .. } => {
                let grid_m = 1.0 / (road.band_cycles_per_m[1] * NODES_PER_WAVELENGTH);
                table = table.max(length_m / grid_m);
                if road.start_m > travel_m {
                    unreached = true;
                }
            }
            RoadSpec::Measured { .. } | RoadSpec::Sum(_) => {}
        });
        if events > max_events {
            self.events.add(run.run_id, events);
        }
        if table > MAX_TABLE_NODES as f64 {
            self.table.add(run.run_id, table);
        }
        if unreached {
            self.unreached.add(run.run_id, 0.0);
        }
        if slope > limits::MAX_SLOPE {
            self.steep.add(run.run_id, slope);
        }
    }

    /// The warnings, one per kind, each with its worst run.
    pub(crate) fn warnings(&self) -> Vec<Warning> {
        let runs = |w: &Worst| {
            if w.runs == 1 {
                format!("run {}", w.run_id)
            } else {
                format!("{} runs (worst: run {})", w.runs, w.run_id)
            }
        };
        let mut out = Vec::new();
        if self.steps.runs > 0 {
            out.push(Warning {
                key: "t_max_s".into(),
                message: format!(
                    "{}: up to {:.1e} integration steps per run (t_max_s / step): expect a minute or more per run; `ridesweep check` estimates the wall time",
                    runs(&self.steps),
                    self.steps.value
                ),
            });
        }
        if self.events.runs > 0 {
            out.push(Warning {
                key: "road.wavelength_m".into(),
                message: format!(
                    "{}: up to {:.1e} contact events per {EVENT_WINDOW_S} s of simulated time (8 per road cycle), more than the solver's limit of {}: a run that lifts off every cycle stops with contact chattering. This is an upper bound: runs whose wheels lift off less often pass (a run of `check` or of the sweep tells); where runs fail so, lower the speed or lengthen the wavelength",
                    runs(&self.events),
                    self.events.value,
                    Settings::default().max_events
                ),
            });
        }
        if self.table.runs > 0 {
            out.push(Warning {
                key: "road".into(),
                message: format!(
                    "{}: the random road needs {:.1e} table nodes per track, more than {}: past them it is summed harmonic by harmonic, hundreds of times slower (the wall-time estimate of `check`, timed over the start of the runs, does not see it); shorten t_max_s or lower the speed",
                    runs(&self.table),
                    self.table.value,
                    MAX_TABLE_NODES
                ),
            });
        }
        if self.unreached.runs > 0 {
            out.push(Warning {
                key: "road".into(),
                message: format!(
                    "{}: a road object starts past the front axle's last position (speed x t_max_s), so no wheel reaches it: give a later t_max_s or an earlier start",
                    runs(&self.unreached)
                ),
            });
        }
        if self.steep.runs > 0 {
            out.push(Warning {
                key: "road".into(),
                message: format!(
                    "{}: a road object rises at a peak slope of {} m/m, steeper than the {} m/m a measured profile may have between samples: the tyre climbs it at that slope, so strokes and loads are not physical; lower the height or amplitude, lengthen the wavelength, the obstacle or the tyre's contact length, or give an edge as the `step` kind with a point contact (its height on the tyre spring at once, without the damper impulse that ever steeper ramps tend to)",
                    runs(&self.steep),
                    Shown((self.steep.value * 10.0).round() / 10.0),
                    Shown(limits::MAX_SLOPE)
                ),
            });
        }
        if let Some((run_id, t_max_s, settle_s)) = self.shortest_ride
            && settle_s >= t_max_s
        {
            out.push(Warning {
                key: "ride.settle_s".into(),
                message: format!(
                    "{} s is not below t_max_s, {} s (run {run_id}, the run with the least time after settle_s): the steady-state ride metrics (ss_wk_*) of such runs will be NaN; give a smaller settle_s or a longer t_max_s",
                    Shown(settle_s),
                    Shown(t_max_s)
                ),
            });
        }
        out
    }
}

/// The warning for a value given more than once in one axis of a block: its runs are
/// computed twice.
pub(crate) fn repeated_value(r: &crate::definition::expand::Repeat) -> Warning {
    let others = match r.others {
        0 => String::new(),
        1 => " (and 1 other value more than once)".to_owned(),
        n => format!(" (and {n} other values more than once)"),
    };
    Warning {
        key: r.key.clone(),
        message: format!(
            "{} is given {} times{others}, so its runs are repeated with identical results: remove the repeated values",
            r.value, r.times
        ),
    }
}

#[cfg(test)]
mod merge_tests {
    use super::Worst;

    /// Blocks merged in order give the worst run that adding them one by one gives (the first
    /// of equal values), whatever the split.
    #[test]
    fn merged_blocks_equal_the_sequential_worst() {
        let values = [3.0, 7.0, 7.0, 1.0, 9.0, 9.0, 2.0, 9.0];
        let mut one_by_one = Worst::default();
        for (id, v) in values.iter().enumerate() {
            one_by_one.add(id as u64, *v);
        }
        for split in 0..=values.len() {
            let mut merged = Worst::default();
            for block in [&values[..split], &values[split..]] {
                let mut w = Worst::default();
                let first = if block.as_ptr() == values.as_ptr() {
                    0
                } else {
                    split
                };
                for (k, v) in block.iter().enumerate() {
                    w.add((first + k) as u64, *v);
                }
                merged.merge(w);
            }
            assert_eq!(
                (merged.runs, merged.run_id, merged.value),
                (one_by_one.runs, one_by_one.run_id, one_by_one.value),
                "split at {split}"
            );
        }
        assert_eq!((one_by_one.run_id, one_by_one.value), (4, 9.0));
    }
}

//! Pure, deterministic solver of the 7-DOF spatial truck model with loss of wheel-road contact.
//!
//! The physics is MODEL.md: three rigid masses (body, front axle, rear axle) on linear
//! suspensions and tyres that can push but not pull. [`Solver`] integrates one run exactly
//! between contact switches (per-contact-state matrix exponentials, road input interpolated
//! to high order within a step), stops at the road's kinks and locates every contact switch
//! as a root of `Rbar_j(t) = 0`.
//!
//! **Invariant:** this crate does no I/O, printing, threading, clock or environment access;
//! the same inputs give the same bits.
#![deny(missing_docs)]
#![deny(clippy::print_stdout, clippy::print_stderr)]
#![warn(unused_crate_dependencies)]
// Index loops mirror the matrix equations they implement and fix the summation order.
#![allow(clippy::needless_range_loop)]

pub mod comfort;
pub mod error;
pub mod linalg;
pub mod metrics;
pub mod model;
pub mod modes;
pub mod published;
pub mod ride;
pub mod road;
pub mod solver;
pub mod statics;
pub mod vehicle;

pub use error::{ParamError, SolveError};
pub use metrics::{
    BodyMetrics, Column, ColumnKind, ContactEvent, EnergyAudit, RunResult, SolverStats, Value,
    WheelMetrics,
};
pub use model::ContactState;
pub use road::{
    Bump, Coherence, HarmonicProfile, Interpolation, Iso8608, IsoClass, Measured, MeasuredError,
    Pothole, PotholeShape, Ramp, Step, Sum, TrackCorrelation,
};
pub use road::{Flat, ParabolicPulse, Profile, Road, Side, Sine, Tyre};
pub use solver::series::{self, TimeSeries};
pub use solver::{Method, RunInput, Settings, Solver};
pub use vehicle::Vehicle;

/// The revision of the numbers this solver gives: raised whenever a change makes an unchanged
/// run (same road, vehicle and settings as written) give other results than a bit-identical
/// rounding would, e.g. a new default or a new root search. A sweep directory records it, and
/// resuming a sweep refuses to add rows of another revision, so that one table never mixes
/// the numbers of two solvers.
///
/// - 1: the solver up to 2026-12-18 (default 32 steps per shortest wavelength).
/// - 2: a dip of `Rbar` between the root search's samples is found, the step screen adds the
///   part of the road input that a cubic misses, 16 steps per shortest wavelength by default
///   (random roads, bumps, potholes and measured profiles change; the sine road does not);
///   ISO 8608 tables summed octave by octave.
/// - 3: the step on sums of harmonics (ISO 8608 roads, their envelopes) follows their
///   spectrum (`λ_eff`, see the solver's step rule) and divides the 8 ms step instead of
///   halving it (random roads change); the body's RMS acceleration integrates the square of
///   the cubic Hermite of the acceleration and its jerk instead of the trapezoid
///   (`accel_rms` changes on every road: on the sine sweep it moves to within 8.2e-6 of the
///   tight setting, from 4.6e-4).
/// - 4: the tyre loads of every step whose dense output is built (switches, kinks, steps a
///   Hermite screen flags, and steps where a peak or a trough could pass the recorded one) come
///   from that dense output: the peak and the smallest load by a search on it, the RMS by
///   Gauss-Legendre; `dyn_load_max` is the peak less the static load, `dyn_load_min` the
///   smallest load less it; the body's peak acceleration includes the interior extrema of
///   its cubic Hermite. `r_max`, `peak_load_ratio`, `dyn_load_*`, `dlc`, `ss_r_max`,
///   `ss_dyn_load_rms` and `body_accel_peak` change on every road; `T_LC` and the events do
///   not.
/// - 5: past its last road kink, a run on level road (every wheel on a stretch of constant
///   height, in contact) jumps to `t_max` in one step once a bound on the free response's
///   modes proves that no switch, peak, trough, stroke or angle recorded so far can change on
///   the rest of it (`solver/free.rs`); the RMS integrals over the jump are exact. After
///   kerbs, bumps, pulses, potholes and ramps `steps` falls (2.95 times on the generated
///   cases of `tests/free_response.rs`) and `dlc`, `dyn_load_rms`, `body_accel_rms` move by
///   the Hermite models' error over the steps no longer taken, the extrema by at most 1e-12
///   of their scale beyond that error; `T_LC` and the events do not change (bit for bit),
///   nor does anything on sine and random roads.
/// - 6: the largest and smallest strokes and the peak pitch and roll come from the dense
///   output on the spans that start with a fast transient (at a switch or a kink), and from
///   a quintic Hermite of the step's ends (values, rates and accelerations) on the others,
///   where a cubic Hermite of values and rates missed the axle's fast transient after a
///   touch-down by up to 1.7e-4 m of stroke and 1.4e-6 rad of roll (now 2.3e-7 m and
///   1.2e-9 rad against the tight setting on the generated cases of `tests/accuracy.rs`).
///   The second step after a touch-down or a kink also takes its tyre loads from the dense
///   output (the tyre's fast transient is still e^-5 of its start there): the RMS load's
///   worst error on those cases falls from 8.6e-4 to 9.8e-5 static loads. On the spans that
///   start with a transient the body's acceleration (its peak and `∫ a²`) comes from the
///   dense output too: worst errors 1.9e-4 -> 2.2e-5 (peak) and 8.6e-5 -> 1.1e-5 (RMS),
///   relative. The ride metrics' `Wk` filter takes those spans in four parts between exact
///   state rates of the dense output, and the crest factor's peak includes the vertex of the
///   parabola through each interval's start, middle and end: Wk RMS 2.4e-4 -> 1.6e-5, VDV
///   2.7e-4 -> 3.8e-5, crest factor 5.2e-3 -> 5.6e-5 (relative, `ride_metrics_match_the_tight_setting`).
///   The stroke and angle columns change on every road, the tyre-load columns (`r_max`,
///   `peak_load_ratio`, `dyn_load_*`, `dlc`, `ss_*`), `body_accel_peak`/`_rms` and the ride
///   metrics on roads with touch-downs or kinks, the crest factors on every road;
///   `T_LC`, the events and the steps stay the same bits.
/// - 7: a road kink at `t_max`, or within rounding of it, is after the run (the last step
///   lands on it and reads the road before it); a kink reached exactly at the end used to
///   bend the last step's road input to the height past it (a kerb at `t_max` gave a peak
///   load 45 % high and a lift-off at `t_max`). Only runs with such a kink change; the sine
///   sweep keeps its bits.
/// - 8: a road begun before the run (not at zero height under a wheel just before `t = 0`)
///   is under the wheels already: the vehicle starts at rest in equilibrium on it, not in
///   the equilibrium of level road with each wheel meeting the road's height at `t = 0` as a
///   vertical step (a kerb begun behind the truck gave `r_max` 88,917 N instead of the
///   static 8,917 N). Only runs whose road begins before them change; and a switch at a
///   road kink at `t = 0` records no time uncertainty (it recorded the violated start's
///   residual, up to 5e-3 s).
pub const RESULTS_REVISION: u32 = 8;

#[cfg(test)]
use rand as _;
#[cfg(test)]
use rand_chacha as _;

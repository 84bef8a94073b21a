//! The event-driven exponential integrator: the run loop of one run as a [`Run`] state.
//!
//! Between contact switches the model is `x' = A(s) x + B(s) u(t) + g` (see [`crate::model`]).
//! Within a step of length `h` the road input `u` is replaced by its interpolating
//! polynomial through `m` Gauss-Lobatto nodes; the step is then exact for that input:
//!
//! `x(t + h) = Φ x(t) + Σ_i W_i u(t + θ_i h) + g_h`,
//!
//! with `Φ = exp(A h)` and `W_i`, `g_h` read off one matrix exponential of the augmented
//! matrix `[[A, B, 0..], [0, 0, I, ..], .., [0 ..]] h` per contact state (computed lazily,
//! cached per [`Solver`]). There is no stability limit on `h`; it is set by accuracy alone
//! (the interpolation error is `O(h^m)` in the road input).
//!
//! The integrator stops exactly at every kink of the road (start and end of a profile, for
//! every wheel with its axle delay) and at `t_max`. After each step it checks every wheel: a
//! sign change of `Rbar_j` (or a dip that a cubic Hermite model of `Rbar_j` predicts between
//! the ends) is located on the Taylor expansion of the step ([`crate::taylor`]) to rounding,
//! the step is cut there, the contact state flips, and integration restarts from the switch.
//! `T_LC` is the sum of the located flight intervals.
//!
//! A run is a sequence of [`Run::cross_stop`] (at a road kink: right-hand limits, immediate
//! switches) and [`Run::step`] (one step to the next stop or by `h`); a step either ends in a
//! located switch ([`Run::locate_event`], [`Run::take_event`]) or is accepted
//! ([`Run::accept_step`]).

use std::sync::atomic::{AtomicUsize, Ordering};

use crate::error::SolveError;
use crate::metrics::{RunResult, SolverStats};
use crate::model::{self, ContactState, LinearSystem, NQ, NU, NX};
use crate::ride::RideRecorder;
use crate::road::Side;

use super::chatter::ChatterGuard;
use super::evaluate::{Evaluator, NodeInputs, poly_rate};
use super::free::{FreeModes, FreeSlot, Plan};
use super::hermite::dips_with_input;
use super::plant::{Plant, Point};
use super::propagator::{Propagators, propagate};
use super::recorder::{Recorder, dense_loads, extremum_possible, mechanical_energy};
use super::series::TimeSeries;
use super::settings::{ContactModel, RunInput, Settings};
use super::stops::{Stop, coincide_s, stops};
use super::taylor::{MAX_NODES, Taylor};

/// What one solver lends to a run of the exponential method.
pub(crate) struct Parts<'a> {
    /// The vehicle.
    pub plant: &'a Plant,
    /// The settings.
    pub settings: &'a Settings,
    /// The propagator cache.
    pub props: &'a mut Propagators,
    /// Largest `|λ|` of the in-contact state matrix [1/s].
    pub spectral_radius_per_s: f64,
    /// Whether the AVX2 build of the loop may be used.
    pub allow_simd: bool,
    /// The modes for jumps over level stretches; `None` when jumps are off.
    pub free: Option<&'a mut FreeSlot>,
    /// A flag that abandons the run when it becomes nonzero (read between steps).
    pub stop: Option<&'a AtomicUsize>,
}

/// Runs the exponential integrator with step `h` [s] and `nodes` interpolation nodes, on the
/// AVX2 build of the loop where the CPU has it.
///
/// Both builds perform the same IEEE operations in the same order (Rust never contracts
/// `a * b + c` into a fused multiply-add), so they give the same bits; only the width of
/// the SIMD lanes differs. `tests/physics.rs` checks this.
pub(crate) fn run(
    parts: Parts<'_>,
    run: &RunInput<'_>,
    h: f64,
    nodes: usize,
) -> Result<(RunResult, Option<TimeSeries>), SolveError> {
    #[cfg(target_arch = "x86_64")]
    if parts.allow_simd && std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2, checked just above.
        return unsafe { run_avx2(parts, run, h, nodes) };
    }
    run_impl(parts, run, h, nodes)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn run_avx2(
    parts: Parts<'_>,
    run: &RunInput<'_>,
    h: f64,
    nodes: usize,
) -> Result<(RunResult, Option<TimeSeries>), SolveError> {
    run_impl(parts, run, h, nodes)
}

/// The run loop; every function it calls in the hot path is `#[inline(always)]` so that the
/// AVX2 build above compiles all of it for AVX2.
#[inline(always)]
fn run_impl(
    parts: Parts<'_>,
    run: &RunInput<'_>,
    h: f64,
    nodes: usize,
) -> Result<(RunResult, Option<TimeSeries>), SolveError> {
    let stop = parts.stop;
    let mut r = Run::new(parts, run, h, nodes);
    while r.t < r.t_max {
        if let Some(flag) = stop
            && flag.load(Ordering::Relaxed) != 0
        {
            return Err(SolveError::Stopped { t_s: r.t });
        }
        if let Some(st) = r.stops.get(r.next_stop).copied()
            && st.t_s <= r.t
        {
            r.next_stop += 1;
            r.cross_stop(st);
            continue;
        }
        if r.t >= r.free_check_at && r.free_jump() {
            continue;
        }
        if !r.step()? {
            break;
        }
    }
    r.finish()
}

/// The first wait [s] before the last stretch is tried again for a jump when the response
/// has yet to reach its equilibrium's range (doubled at every try).
const FREE_FIRST_WAIT_S: f64 = 0.05;

/// The fewest steps per shortest wavelength a random road's step allows, whatever its
/// spectrum (coarser steps were not measured).
const MIN_POINTS_PER_WAVELENGTH: f64 = 6.0;

/// The step `h` [s] refined for a run: shortened until the Taylor dense output converges for
/// the fastest mode and until every track's road input is resolved (see [`road_step_m`]).
///
/// The Taylor limit halves `h`. So does the road's limit on deterministic profiles, so that
/// few step lengths, and so few propagators, occur across a sweep. On random roads
/// (sums of harmonics, whose limit follows their spectrum) the step is `h / k`, the longest
/// such step within the limit: halving would leave up to twice the steps needed.
fn refined_step(
    h: f64,
    run: &RunInput<'_>,
    settings: &Settings,
    spectral_radius_per_s: f64,
    nodes: usize,
) -> f64 {
    let (dl, harmonic_l) = road_step_m(run.road.left.as_ref(), settings, nodes);
    let (dr, harmonic_r) = road_step_m(run.road.right.as_ref(), settings, nodes);
    let (d, harmonic) = if dl <= dr {
        (dl, harmonic_l)
    } else {
        (dr, harmonic_r)
    };
    let mut h = h;
    // The dense output is a Taylor series: keep |λ h| <= 6 for the fastest mode so that it
    // converges without cancellation (GAZ-66: 634 1/s, 8 ms steps stay).
    while h * spectral_radius_per_s > 6.0 && h > 1e-6 {
        h *= 0.5;
    }
    if d.is_finite() {
        let need = (d / run.speed_m_s).max(1e-6);
        if harmonic {
            h /= step_divisor((h / need).ceil().max(1.0));
        } else {
            while h > need && h > 1e-6 {
                h *= 0.5;
            }
        }
    }
    h
}

/// The divisor of the step on a random road for the least divisor `k` the road needs: `k` up
/// to 32, above it the next multiple of `2^(⌊log2 k⌋ - 4)` (at most 6 % more steps than
/// needed), so that a sweep over speeds meets at most 16 step lengths per octave of `k`
/// (each with its own propagators).
fn step_divisor(k: f64) -> f64 {
    if k <= 32.0 {
        return k;
    }
    let s = (k.log2().floor() - 4.0).exp2();
    (k / s).ceil() * s
}

/// The longest stretch of road [m] one step may cover on `track`, whose input is interpolated
/// within a step by a polynomial through `nodes` points, and whether the track is a sum of
/// harmonics.
///
/// - A profile in general: `λ_min / points_per_wavelength`, its shortest wavelength resolved
///   by `points_per_wavelength` steps.
/// - A sum of harmonics (random roads, their envelopes): `λ_eff / points_per_wavelength`,
///   with the wavelength `λ_eff = 2π (C_0 / C_m)^(1/m)`, `C_j` the
///   [`Profile::harmonic_content`] of order `j` and `m = nodes`. Over a stretch `d` the
///   interpolation error of the slope is about `C_m d^m`, and the rate at which the tyre
///   load crosses zero scales with `C_0`, so the timing error of a lift-off follows
///   `(d / λ_eff)^m` as a single harmonic's follows `(d / λ)^m`. `λ_eff` lies between
///   `λ_min` and the longer waves: ISO 8608 roads have `λ_eff = 1.27 λ_min` with a point
///   contact and `1.78 λ_min` under the 0.3 m envelope (5 nodes, whatever the class), whose
///   shortest waves are small beside the longer ones. The stretch stays within
///   `λ_min / MIN_POINTS_PER_WAVELENGTH`.
fn road_step_m(track: &dyn crate::road::Profile, settings: &Settings, nodes: usize) -> (f64, bool) {
    let ppw = settings.points_per_wavelength;
    let lambda_min = track.min_wavelength_m();
    let plain = lambda_min / ppw;
    let (Some(c_m), Some(c_0)) = (
        track.harmonic_content(nodes as u32),
        track.harmonic_content(0),
    ) else {
        return (plain, false);
    };
    if !(plain.is_finite() && c_m > 0.0 && c_0 > 0.0) {
        return (plain, false);
    }
    let lambda_eff = std::f64::consts::TAU * (c_0 / c_m).powf(1.0 / nodes as f64);
    let coarsest = lambda_min / MIN_POINTS_PER_WAVELENGTH.min(ppw);
    ((lambda_eff / ppw).clamp(plain, coarsest), true)
}

/// The step in progress: where it ends and what it lands on.
#[derive(Clone, Copy)]
struct Target {
    /// Step length [s].
    tau: f64,
    /// Whether the step ends exactly at the next stop (or `t_max`).
    lands: bool,
    /// Time of the next stop, or `t_max` [s].
    t_stop: f64,
    /// The next stop, `None` for `t_max`.
    stop: Option<Stop>,
    /// Distance within which instants near `t_stop` coincide [s].
    near: f64,
}

/// A located switch inside a step: at `θ`, of the wheels in `mask`, with the time
/// uncertainty per wheel [s].
struct Switch {
    theta: f64,
    mask: u8,
    residual: [f64; 4],
}

/// The state of one run of the exponential method.
struct Run<'a> {
    plant: &'a Plant,
    props: &'a mut Propagators,
    ev: Evaluator<'a>,
    stops: Vec<Stop>,
    next_stop: usize,
    theta: [f64; MAX_NODES],
    vinv: [[f64; MAX_NODES]; MAX_NODES],
    h: f64,
    nodes: usize,
    /// The always-in-contact model.
    always: bool,
    t_max: f64,
    /// The event limit per window of simulated time: the setting plus two switches per wheel
    /// and kink.
    chatter: ChatterGuard,
    t: f64,
    x: [f64; NX],
    /// Contact state of the dynamics.
    s: ContactState,
    /// Sign state of `Rbar_j` (equal to `s` in the unilateral model; in the always-in-contact
    /// model `s` stays all-in-contact).
    c: ContactState,
    /// Wheel inputs at the start of the step: v_j [N].
    v_start: [f64; 4],
    /// Wheels whose Rbar may have a transient (start or kink).
    fresh: u8,
    /// Wheels that switched at the start of the step.
    just_switched: u8,
    /// Wheels that touched down, or met a kink, at the start of the previous step: their
    /// tyre transient is still e^-5 of its start at the default step, more than the Hermite
    /// of the ends models.
    transient_before: u8,
    pt: Point,
    rec: Recorder,
    series: Option<TimeSeries>,
    tay: Box<Taylor>,
    stats: SolverStats,
    /// The modes for jumps over level stretches (`None`: no jumps in this run).
    free: Option<&'a mut FreeSlot>,
    /// No jump is tried before this time [s].
    free_check_at: f64,
    /// The wait [s] before the next try after [`Plan::NotYet`].
    free_backoff_s: f64,
}

impl<'a> Run<'a> {
    /// The run at `t = 0` (or where the first profile starts), its first point recorded.
    #[inline(always)]
    fn new(parts: Parts<'a>, run: &RunInput<'a>, h: f64, nodes: usize) -> Self {
        let Parts {
            plant,
            settings,
            props,
            spectral_radius_per_s,
            free,
            ..
        } = parts;
        let mut stats = SolverStats::default();
        let h = refined_step(h, run, settings, spectral_radius_per_s, nodes);
        let always = settings.contact == ContactModel::Always;
        let stops = stops(&plant.vehicle, settings.ride, run);
        let ev = Evaluator::new(plant, run);
        let t_max = run.t_max_s;
        let mut t = 0.0;
        // On the road as it is just before `t = 0` (a road begun before the run is under the
        // wheels already; a kink at 0 is met at 0).
        let x = plant.start_state(&std::array::from_fn(|j| {
            ev.road_at(0.0, j, None, Side::Before).0
        }));
        let s = ContactState::ALL;
        let ride_rows: [[f64; NX]; 3] =
            std::array::from_fn(|k| plant.system(ContactState(0)).a[NQ + k]);
        let mut rec = Recorder::new(
            settings.energy_audit,
            plant.r_static,
            settings.ride.map(|r| RideRecorder::new(r, h, ride_rows)),
            settings.ride.and_then(|r| r.window),
            always,
            ride_rows[0],
        );
        if let Some(e) = rec.energy.as_mut() {
            let z_road: [f64; 4] = std::array::from_fn(|j| ev.road_at(0.0, j, None, Side::After).0);
            let (ke, pe) = mechanical_energy(&plant.vehicle, &x, s, &z_road, &plant.wp);
            e.kinetic_change_j = -ke;
            e.potential_change_j = -pe;
        }
        let mut series = settings.series_dt_s.map(|dt| TimeSeries::new(dt, t_max));
        // The jump records no time series, energy or ride filter states.
        let free =
            free.filter(|_| series.is_none() && !settings.energy_audit && settings.ride.is_none());
        let v_start = ev.wheel_inputs(t, None, Side::After, &mut stats);
        let pt = plant.point(s, &x, &v_start, &[0.0; 4]);
        rec.point(t, &pt, s, &plant.vehicle);
        if let Some(ts) = series.as_mut() {
            ts.push(t, &pt, s, &plant.vehicle, &plant.wp);
        }
        // A vehicle at rest on a road that is still flat under every wheel stays at rest
        // (MODEL.md 10): jump to where the first profile starts.
        if series.is_none() {
            let da = plant.vehicle.wheelbase_m();
            let quiet = (0..4)
                .map(|j| {
                    (run.road.track(j).zero_before_m() + if j < 2 { 0.0 } else { da })
                        / run.speed_m_s
                })
                .fold(f64::INFINITY, f64::min);
            if quiet > 0.0 {
                t = quiet.min(t_max);
            }
        }
        // Every kink may legitimately switch every wheel twice.
        let chatter = ChatterGuard::new(settings.max_events, stops.len());
        Self {
            plant,
            theta: props.theta,
            vinv: props.vinv,
            props,
            ev,
            stops,
            next_stop: 0,
            h,
            nodes,
            always,
            t_max,
            chatter,
            t,
            x,
            s,
            c: ContactState::ALL,
            v_start,
            fresh: 0b1111,
            just_switched: 0,
            transient_before: 0,
            pt,
            rec,
            series,
            tay: Taylor::boxed(),
            stats,
            free_check_at: if free.is_some() { 0.0 } else { f64::INFINITY },
            free_backoff_s: FREE_FIRST_WAIT_S,
            free,
        }
    }

    /// Jumps to `t_max` when the run is past its last stop on a level stretch and the free
    /// response provably changes no recorded value on the rest of it (`solver/free.rs`);
    /// `false` when it does not (the next try is then put off for as long as the bound says).
    #[inline(never)]
    fn free_jump(&mut self) -> bool {
        let plant = self.plant;
        // In contact (or the always-in-contact model), past the transients of kinks and
        // switches, which the next step handles.
        if self.s != ContactState::ALL
            || (!self.always && self.c != ContactState::ALL)
            || self.fresh != 0
            || self.just_switched != 0
        {
            return false;
        }
        let Some(slot) = self.free.as_mut() else {
            self.free_check_at = f64::INFINITY;
            return false;
        };
        // Only the last stretch, which ends the run: the trajectory after a jump is never
        // used, so `T_LC` and the events are those of stepping through, bit for bit.
        // (A kink at `t_max` is after the run: the stretch up to it is the last one.)
        if let Some(st) = self.stops.get(self.next_stop)
            && st.t_s < self.t_max
        {
            self.free_check_at = st.t_s;
            return false;
        }
        let t_end = self.t_max;
        if t_end - self.t <= self.h {
            return false;
        }
        // Level under every wheel up to `t_max`.
        match self.ev.level_until_s(self.t) {
            Some(level) if level >= t_end - coincide_s(t_end) => {}
            _ => {
                self.free_check_at = t_end;
                return false;
            }
        }
        let Some(modes) = slot.get(plant) else {
            self.free_check_at = f64::INFINITY;
            return false;
        };
        let now = FreeModes::outputs(&plant.vehicle, &self.x, &self.pt.rbar, self.pt.dx[NQ]);
        let start = modes.start(&self.pt.dx, &now);
        let sign = std::array::from_fn(|j| if self.c.touches(j) { 1.0 } else { -1.0 });
        match modes.plan(&start, &self.rec.recorded(sign), &plant.r_static) {
            Plan::NotYet => {
                // Tried again after twice the last wait.
                self.free_check_at = self.t + self.free_backoff_s;
                self.free_backoff_s *= 2.0;
                false
            }
            Plan::Wait(delay) => {
                self.free_check_at = self.t + delay.max(self.h);
                false
            }
            Plan::Jump => {
                let jump = modes.jump(&start, &self.x, t_end - self.t, &plant.r_static);
                self.rec
                    .free_interval(self.t, t_end, &jump.sq_dev, jump.accel_sq);
                self.stats.steps += 1;
                self.t = t_end;
                self.x = jump.x;
                self.pt = plant.point(self.s, &self.x, &self.v_start, &[0.0; 4]);
                self.rec.point(self.t, &self.pt, self.s, &plant.vehicle);
                true
            }
        }
    }

    /// Past the kink `st` at `t`: right-hand limits of the road, immediate switches.
    #[inline(always)]
    fn cross_stop(&mut self, st: Stop) {
        let (plant, t, x) = (self.plant, self.t, self.x);
        let c = self.c;
        self.v_start =
            self.ev
                .wheel_inputs(t, Some((st.mask, st.x_m)), Side::After, &mut self.stats);
        let pt = plant.point(self.s, &x, &self.v_start, &[0.0; 4]);
        let mut c_new = c;
        for j in 0..4 {
            let violated = if c.touches(j) {
                pt.rbar[j] < 0.0
            } else {
                pt.rbar[j] >= 0.0
            };
            if violated {
                c_new = c_new.flipped(j);
                let delta = self.ev.road_at(t, j, None, Side::After).0
                    - model::tyre_points(&plant.vehicle, &x[..NQ])[j];
                let delta = if self.always { 0.0 } else { delta };
                self.rec.event(t, j, c.touches(j), delta, 0.0, &plant.wp);
                self.stats.events += 1;
                self.just_switched |= 1 << j;
            }
        }
        self.c = c_new;
        self.s = if self.always {
            ContactState::ALL
        } else {
            c_new
        };
        self.pt = plant.point(self.s, &x, &self.v_start, &[0.0; 4]);
        self.rec.point(t, &self.pt, self.s, &plant.vehicle);
        if let Some(ts) = self.series.as_mut() {
            ts.restate(t, &self.pt, self.s, &plant.vehicle);
        }
        self.fresh = st.mask | 0b1111;
    }

    /// Where the next step ends; `None` when a stop lies within rounding of `t` (the run
    /// then moves onto it).
    #[inline(always)]
    fn target(&mut self) -> Option<Target> {
        let (t_stop, stop) = match self.stops.get(self.next_stop) {
            Some(st) => (st.t_s, Some(*st)),
            None => (self.t_max, None),
        };
        let remaining = t_stop - self.t;
        let near = coincide_s(t_stop);
        if remaining < near && stop.is_some() {
            // A stop within rounding of where the last step or event ended (e.g. a wheel's
            // second kink a few ulps after its first): move onto it; the state changes by
            // O(1e-12 s) there.
            self.t = t_stop;
            return None;
        }
        // A step whose end would fall within rounding of the stop (a kink `k h` after
        // another one, on either side of `t + h`) ends exactly at it, with the exact,
        // before-the-kink road input at its last node. When the step length differs from
        // `h` by rounding only, the cached propagator of `h` serves (an `O(1e-12 s)`
        // change of the step, far below its accuracy).
        let h = self.h;
        let lands = remaining <= h + near;
        let tau = if !lands || (remaining - h).abs() <= near {
            h
        } else {
            remaining
        };
        Some(Target {
            tau,
            lands,
            t_stop,
            stop,
            near,
        })
    }

    /// Whether the step starts with a fast transient: at a switch or a kink.
    #[inline(always)]
    fn starts_with_transient(&self) -> bool {
        self.just_switched != 0 || self.fresh != 0
    }

    /// Builds the Taylor expansion of the step from `x` unless `have` says it is built.
    #[inline(always)]
    fn ensure_taylor(
        &mut self,
        alpha: &[[f64; NU]; MAX_NODES],
        tau: f64,
        have: &mut bool,
    ) -> Result<(), SolveError> {
        if !*have {
            let sys = self.plant.system(self.s);
            build_taylor(
                sys,
                &self.x,
                alpha,
                self.nodes,
                tau,
                &mut self.tay,
                &mut self.stats,
            )?;
            *have = true;
        }
        Ok(())
    }

    /// One step from `t`; `false` when the run has reached `t_max`.
    #[inline(always)]
    fn step(&mut self) -> Result<bool, SolveError> {
        let Some(tg) = self.target() else {
            return Ok(true);
        };
        let (plant, t, nodes, tau) = (self.plant, self.t, self.nodes, tg.tau);
        // Road inputs at the nodes.
        let end = if tg.lands {
            (tg.stop.map(|st| (st.mask, st.x_m)), Side::Before)
        } else {
            (None, Side::After)
        };
        let inp = NodeInputs::new(
            &mut self.ev,
            &self.theta,
            &self.vinv,
            nodes,
            t,
            tau,
            self.v_start,
            end,
            &mut self.stats,
        );
        let mut have_taylor = false;
        let x_end = if tau == self.h {
            let p = self
                .props
                .get(plant, self.s, self.h, nodes, &mut self.stats);
            propagate(p, &self.x, &inp.un, nodes)
        } else {
            self.ensure_taylor(&inp.alpha, tau, &mut have_taylor)?;
            self.tay.eval(1.0)
        };
        self.stats.steps += 1;
        let vdot_start = poly_rate(&inp.vpoly, nodes, 0.0, tau);
        let vdot_end = poly_rate(&inp.vpoly, nodes, 1.0, tau);
        let pt_end = plant.point(self.s, &x_end, &inp.v_end, &vdot_end);
        self.stats.rhs_evals += 1;
        if !pt_end.x.iter().all(|v| v.is_finite()) {
            return Err(SolveError::NonFinite { t_s: t + tau });
        }
        // Start-point rates with this step's input polynomial.
        let rbar_dot_start = plant.rbar_rate(&self.pt.dx, &vdot_start);
        let check = self.wheels_to_check(&pt_end, &rbar_dot_start, &inp, tau);
        if check != 0 {
            self.ensure_taylor(&inp.alpha, tau, &mut have_taylor)?;
            if let Some(sw) = self.locate_event(check, &inp, tau) {
                self.take_event(&tg, &inp, sw, rbar_dot_start)?;
                return Ok(true);
            }
        }
        self.accept_step(&tg, &inp, &pt_end, rbar_dot_start, have_taylor)?;
        Ok(!(tg.lands && tg.stop.is_none()))
    }

    /// The wheels whose step needs the dense check: a violated end, a fresh start, or a dip
    /// towards zero that the model of `Rbar_j` predicts (a cubic Hermite from the ends plus the
    /// part of the road input that a cubic misses, which is known exactly), bit j.
    #[inline(always)]
    fn wheels_to_check(
        &self,
        pt_end: &Point,
        rbar_dot_start: &[f64; 4],
        inp: &NodeInputs,
        tau: f64,
    ) -> u8 {
        let (c, pt) = (self.c, &self.pt);
        let mut check = 0u8;
        for j in 0..4 {
            let sign = if c.touches(j) { 1.0 } else { -1.0 };
            let g1 = sign * pt_end.rbar[j];
            let violated = if c.touches(j) {
                pt_end.rbar[j] < 0.0
            } else {
                pt_end.rbar[j] >= 0.0
            };
            let switched = self.just_switched & (1 << j) != 0;
            let d0 = sign * rbar_dot_start[j] * tau;
            // Right after a switch `g0` is zero by construction: what matters there is
            // that `g` leaves zero in the consistent direction and does not come back.
            let suspicious = self.fresh & (1 << j) != 0
                || (switched && d0 <= 0.0)
                || dips_with_input(
                    (sign * pt.rbar[j]).max(0.0),
                    d0,
                    g1,
                    sign * pt_end.rbar_dot[j] * tau,
                    if switched { 0.0 } else { 0.25 },
                    &inp.vpoly[j],
                    self.nodes,
                    sign,
                );
            if violated || suspicious {
                check |= 1 << j;
            }
        }
        check
    }

    /// The first switch inside the step among the wheels in `check`, located on the Taylor
    /// expansion (built) to rounding.
    #[inline(always)]
    fn locate_event(&self, check: u8, inp: &NodeInputs, tau: f64) -> Option<Switch> {
        let (c, tay, nodes) = (self.c, &*self.tay, self.nodes);
        let mut first = f64::INFINITY;
        let mut roots = [f64::INFINITY; 4];
        let mut residual = [0.0; 4];
        for j in 0..4 {
            if check & (1 << j) == 0 {
                continue;
            }
            let mut p = self.plant.rbar_poly(tay, j, &inp.vpoly[j][..nodes]);
            if !c.touches(j) {
                // Airborne: violation is Rbar >= 0, i.e. -Rbar <= 0. Shift by the
                // smallest amount so that `first_negative` catches Rbar = 0 exactly.
                for c in p.c.iter_mut().take(p.len) {
                    *c = -*c;
                }
                p.c[0] -= f64::MIN_POSITIVE;
            }
            let start_bad = self.just_switched & (1 << j) == 0 && p.eval(0.0) < 0.0;
            let root = if start_bad {
                Some(0.0)
            } else {
                p.first_negative(0.0)
            };
            if let Some(r) = root {
                roots[j] = r;
                first = first.min(r);
                // Time uncertainty of the located root: |Rbar| / |dRbar/dt| there; none for a
                // violation at the step's start (a kink at `t = 0` that no stop marks): the
                // switch is at that instant.
                let (val, der) = p.eval2(r);
                residual[j] = if der != 0.0 && !start_bad {
                    (val / der).abs() * tau
                } else {
                    0.0
                };
            }
        }
        if !first.is_finite() {
            return None;
        }
        let mut mask = 0u8;
        for j in 0..4 {
            if roots[j] <= first + 1e-12 {
                mask |= 1 << j;
                residual[j] += (roots[j] - first) * tau;
            }
        }
        Some(Switch {
            theta: first,
            mask,
            residual,
        })
    }

    /// Cuts the step at the switch `sw`, records the interval up to it and flips the
    /// switching wheels; integration restarts there.
    #[inline(always)]
    fn take_event(
        &mut self,
        tg: &Target,
        inp: &NodeInputs,
        sw: Switch,
        rbar_dot_start: [f64; 4],
    ) -> Result<(), SolveError> {
        let (plant, t, nodes, tau) = (self.plant, self.t, self.nodes, tg.tau);
        let (s, c) = (self.s, self.c);
        let Switch {
            theta: theta_e,
            mask,
            residual,
        } = sw;
        let tay = &*self.tay;
        let x_e = tay.eval(theta_e);
        let t_e = t + theta_e * tau;
        // A switch within rounding of the stop this step lands on happens at the stop,
        // with the road's exact limit before its kinks; the stop then follows at once.
        let (t_e, v_e) = if tg.lands && tg.t_stop - t_e <= tg.near {
            let exact = tg.stop.map(|st| (st.mask, st.x_m));
            (
                tg.t_stop,
                self.ev
                    .wheel_inputs(tg.t_stop, exact, Side::Before, &mut self.stats),
            )
        } else {
            (
                t_e,
                self.ev
                    .wheel_inputs(t_e, None, Side::After, &mut self.stats),
            )
        };
        let vdot_e = poly_rate(&inp.vpoly, nodes, theta_e, tau);
        let pt_e = plant.point(s, &x_e, &v_e, &vdot_e);
        let p0 = Point {
            rbar_dot: rbar_dot_start,
            ..self.pt
        };
        // The span up to the switch starts with a transient where the step started with one.
        let transient = self.starts_with_transient().then_some(&self.rec);
        let loads = dense_loads(
            plant,
            tay,
            s,
            theta_e,
            &inp.vpoly,
            nodes,
            self.always,
            transient,
        );
        self.rec.interval(
            t,
            &p0,
            t_e,
            theta_e * tau,
            &pt_e,
            s,
            &plant.vehicle,
            Some(&loads),
        );
        if self.rec.energy.is_some() {
            self.rec.energy_segment(
                tay,
                theta_e,
                &inp.vpoly,
                nodes,
                &plant.vehicle,
                &plant.wp,
                s,
                &self.ev,
                t,
            );
        }
        if let Some(ts) = self.series.as_mut() {
            ts.fill(
                t,
                tau,
                t_e,
                tay,
                s,
                &plant.vehicle,
                &plant.wp,
                &inp.vpoly,
                nodes,
            );
        }
        let mut c_new = c;
        for j in 0..4 {
            if mask & (1 << j) != 0 {
                c_new = c_new.flipped(j);
                let delta = self.ev.road_at(t_e, j, None, Side::After).0
                    - model::tyre_points(&plant.vehicle, &x_e[..NQ])[j];
                let delta = if self.always { 0.0 } else { delta };
                self.rec
                    .event(t_e, j, c.touches(j), delta, residual[j], &plant.wp);
                self.stats.events += 1;
            }
        }
        self.chatter.record(t_e, mask.count_ones() as usize)?;
        self.c = c_new;
        self.s = if self.always {
            ContactState::ALL
        } else {
            c_new
        };
        self.t = t_e;
        self.x = x_e;
        self.v_start = v_e;
        self.pt = plant.point(self.s, &self.x, &self.v_start, &vdot_e);
        self.rec.point(self.t, &self.pt, self.s, &plant.vehicle);
        if let Some(ts) = self.series.as_mut() {
            ts.restate(self.t, &self.pt, self.s, &plant.vehicle);
        }
        self.just_switched = mask;
        self.fresh = 0;
        Ok(())
    }

    /// Accepts the step without a switch: records its interval and end point, refines peaks
    /// where they could exceed the recorded ones, and feeds the energy audit and the series.
    #[inline(always)]
    fn accept_step(
        &mut self,
        tg: &Target,
        inp: &NodeInputs,
        pt_end: &Point,
        rbar_dot_start: [f64; 4],
        mut have_taylor: bool,
    ) -> Result<(), SolveError> {
        let (plant, t, nodes, tau, s) = (self.plant, self.t, self.nodes, tg.tau, self.s);
        let t_new = if tg.lands { tg.t_stop } else { t + tau };
        let p0 = Point {
            rbar_dot: rbar_dot_start,
            ..self.pt
        };
        // The tyre loads from the dense output where it is built, or where the Hermite
        // models of the ends say a peak or a trough could pass the recorded ones.
        let refine = have_taylor
            || self.just_switched != 0
            || self.transient_before != 0
            || extremum_possible(
                &self.rec,
                s,
                &self.pt,
                pt_end,
                &rbar_dot_start,
                tau,
                (t, t_new),
            );
        let loads = if refine {
            self.ensure_taylor(&inp.alpha, tau, &mut have_taylor)?;
            Some(dense_loads(
                plant,
                &self.tay,
                s,
                1.0,
                &inp.vpoly,
                nodes,
                self.always,
                self.starts_with_transient().then_some(&self.rec),
            ))
        } else {
            None
        };
        self.rec.interval(
            t,
            &p0,
            t_new,
            tau,
            pt_end,
            s,
            &plant.vehicle,
            loads.as_ref(),
        );
        self.rec.point(t_new, pt_end, s, &plant.vehicle);
        if self.rec.energy.is_some() || self.series.is_some() {
            self.ensure_taylor(&inp.alpha, tau, &mut have_taylor)?;
            let tay = &*self.tay;
            if self.rec.energy.is_some() {
                self.rec.energy_segment(
                    tay,
                    1.0,
                    &inp.vpoly,
                    nodes,
                    &plant.vehicle,
                    &plant.wp,
                    s,
                    &self.ev,
                    t,
                );
            }
            if let Some(ts) = self.series.as_mut() {
                ts.fill(
                    t,
                    tau,
                    t_new,
                    tay,
                    s,
                    &plant.vehicle,
                    &plant.wp,
                    &inp.vpoly,
                    nodes,
                );
            }
        }
        self.t = t_new;
        self.x = pt_end.x;
        self.pt = *pt_end;
        // Touch-downs (the wheel now in contact) and kinks; a lift-off leaves no tyre
        // transient, nor does a sign change of the always-in-contact model.
        let touched = if self.always {
            0
        } else {
            self.just_switched & self.c.0
        };
        self.transient_before = touched | self.fresh;
        self.just_switched = 0;
        self.fresh = 0;
        self.v_start = inp.v_end;
        Ok(())
    }

    /// The result of the run: the recorder's metrics, the energy balance at `t_max` and the
    /// statistics.
    fn finish(self) -> Result<(RunResult, Option<TimeSeries>), SolveError> {
        let plant = self.plant;
        let mut result = self.rec.finish(self.t_max, &plant.r_static);
        if let Some(e) = result.energy.as_mut() {
            // The road at the end, before a kink there (at its exact distance).
            let exact = self
                .stops
                .last()
                .filter(|st| st.t_s == self.t_max)
                .map(|st| (st.mask, st.x_m));
            let z_road: [f64; 4] =
                std::array::from_fn(|j| self.ev.road_at(self.t_max, j, exact, Side::Before).0);
            let (ke, pe) = mechanical_energy(&plant.vehicle, &self.x, self.s, &z_road, &plant.wp);
            e.kinetic_change_j += ke;
            e.potential_change_j += pe;
        }
        result.stats = self.stats;
        if !result.is_finite() {
            return Err(SolveError::NonFinite { t_s: self.t_max });
        }
        Ok((result, self.series))
    }
}

/// Expands the step of length `tau` from `x` into `out`.
#[inline(always)]
fn build_taylor(
    sys: &LinearSystem,
    x: &[f64; NX],
    alpha: &[[f64; NU]; MAX_NODES],
    nodes: usize,
    tau: f64,
    out: &mut Taylor,
    stats: &mut SolverStats,
) -> Result<(), SolveError> {
    if !out.build(sys, x, alpha, nodes, tau) {
        return Err(SolveError::Setup {
            state: 0,
            reason: "the Taylor series of a step did not converge; use a smaller step_s",
        });
    }
    stats.rhs_evals += out.len as u64;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::road::{Harmonic, HarmonicProfile, Sine, Sum};

    fn harmonics(h: &[(f64, f64)]) -> HarmonicProfile {
        let hs: Vec<Harmonic> = h
            .iter()
            .map(|&(n, a)| Harmonic {
                cycles_per_m: n,
                amplitude_m: a,
                phase_rad: 0.3,
            })
            .collect();
        HarmonicProfile::new(&hs, 0.0, 10.0).unwrap()
    }

    /// The step divisor keeps `k` up to 32 and rounds it up to 16 values per octave above,
    /// never by more than 1/16.
    #[test]
    fn step_divisors_are_few_per_octave() {
        assert_eq!(step_divisor(1.0), 1.0);
        assert_eq!(step_divisor(17.0), 17.0);
        assert_eq!(step_divisor(32.0), 32.0);
        assert_eq!(step_divisor(33.0), 34.0);
        assert_eq!(step_divisor(1000.0), 1024.0);
        let mut seen = std::collections::BTreeSet::new();
        for k in 33..=4096u32 {
            let d = step_divisor(f64::from(k));
            assert!(
                d >= f64::from(k) && d <= f64::from(k) * (1.0 + 1.0 / 16.0),
                "{k} -> {d}"
            );
            seen.insert(d as u64);
        }
        // Seven octaves above 32, 16 values each at most.
        assert!(seen.len() <= 7 * 16 + 1, "{} divisors", seen.len());
    }

    /// One harmonic is its own effective wavelength (`(C_0 / C_m)^(1/m) = 1 / κ`): the rule
    /// gives the general rule's stretch, whatever the amplitude.
    #[test]
    fn one_harmonic_gets_the_general_rule() {
        let s = Settings::default();
        for (n, a) in [(10.0, 1e-5), (2.0, 0.05), (0.5, 0.3)] {
            let p = harmonics(&[(n, a)]);
            let (d, harmonic) = road_step_m(&p, &s, 5);
            assert!(harmonic);
            let plain = 1.0 / n / s.points_per_wavelength;
            assert!((d - plain).abs() <= 1e-12 * plain, "{d} vs {plain}");
        }
        // A sine, a bump or any other profile: the general rule, flagged as such.
        let sine = Sine::new(0.065, 7.0, 1.0).unwrap();
        assert_eq!(road_step_m(&sine, &s, 5), (7.0 / 16.0, false));
    }

    /// Two harmonics, the shorter one small: the effective wavelength is longer than the
    /// shortest, by the weights `(A κ^(m+1))²` against `(A κ)²`, computed here by hand; it
    /// does not depend on the overall amplitude; a sum of the two as parts gives the same;
    /// a sum with a part that is no sum of harmonics falls back to the general rule.
    #[test]
    fn the_effective_wavelength_weighs_each_wave_by_its_size() {
        let s = Settings::default();
        let tau = std::f64::consts::TAU;
        let (n1, a1, n2, a2) = (1.0, 0.01, 10.0, 1e-5);
        let m = 5;
        let c = |j: i32| {
            ((a1 * (tau * n1).powi(j + 1)).powi(2) + (a2 * (tau * n2).powi(j + 1)).powi(2)).sqrt()
        };
        let lambda_eff = tau * (c(0) / c(m)).powf(1.0 / m as f64);
        assert!(lambda_eff > 0.1 && lambda_eff < 1.0, "{lambda_eff}");
        let want = (lambda_eff / 16.0).clamp(0.1 / 16.0, 0.1 / MIN_POINTS_PER_WAVELENGTH);
        let (d, _) = road_step_m(&harmonics(&[(n1, a1), (n2, a2)]), &s, m as usize);
        assert!((d - want).abs() < 1e-12, "{d} vs {want}");
        let (d10, _) = road_step_m(&harmonics(&[(n1, 10.0 * a1), (n2, 10.0 * a2)]), &s, 5);
        assert!((d10 - d).abs() < 1e-12 * d);
        let parts = Sum(vec![
            Box::new(harmonics(&[(n1, a1)])),
            Box::new(harmonics(&[(n2, a2)])),
        ]);
        let (dp, harmonic) = road_step_m(&parts, &s, 5);
        assert!(harmonic && (dp - d).abs() < 1e-12 * d);
        let mixed = Sum(vec![
            Box::new(harmonics(&[(n1, a1), (n2, a2)])),
            Box::new(Sine::new(0.01, 3.0, 0.0).unwrap()),
        ]);
        assert_eq!(road_step_m(&mixed, &s, 5), (0.1 / 16.0, false));
    }
}

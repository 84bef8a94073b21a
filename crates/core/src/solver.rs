//! The event-driven exponential integrator and the run loop.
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

use faer::Mat;

use crate::error::SolveError;
use crate::linalg;
use crate::metrics::{ContactEvent, EnergyAudit, RunResult, SolverStats};
use crate::model::{self, ContactState, LinearSystem, NQ, NU, NX, WheelParams, axle_inputs};
use crate::ride::{RideRecorder, RideSettings, TyreLoadRecorder};
use crate::road::{Road, Side};
use crate::series::TimeSeries;
use crate::statics;
use crate::taylor::{MAX_NODES, Poly, Taylor};
use crate::vehicle::Vehicle;

/// Default step of the exponential integrator [s].
pub const DEFAULT_STEP_S: f64 = 0.008;
/// Stops closer than this [s] (times `max(1, t / 1 s)`) coincide: they are merged, and a
/// step that would end this close to a stop ends exactly at it.
const MIN_STEP_S: f64 = 1e-12;

/// Distance [s] below which two instants near `t_s` count as the same one: far above the
/// rounding of `t` (about `1e-16 t`) and of the road's `x = V t - offset` (an ulp of `x` is
/// `1e-16 V t`), far below anything the dynamics resolve.
fn coincide_s(t_s: f64) -> f64 {
    MIN_STEP_S * t_s.abs().max(1.0)
}
/// Default number of road interpolation nodes per step.
pub const DEFAULT_NODES: usize = 5;

/// Integration method.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Method {
    /// Exact-propagation exponential integrator with located events (the default).
    Exponential {
        /// Step length `h` [s], at most 10 ms.
        step_s: f64,
        /// Road interpolation nodes per step, 2 to 8 (error `O(h^nodes)`).
        nodes: usize,
    },
    /// Baseline in the spirit of the source: classical RK4 at a fixed step, contact states
    /// frozen during a step and updated after it, no stops at road kinks, switch times
    /// interpolated linearly between steps.
    FixedStepRk4 {
        /// Step [s].
        dt_s: f64,
    },
}

/// How the tyre meets the road.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContactModel {
    /// The tyre can push but not pull: `R_Dj = max(0, Rbar_j)` (MODEL.md, the default).
    Unilateral,
    /// The classic always-in-contact linear model: `R_Dj = Rbar_j`, the tyre may pull.
    /// `T_LC` still reports the time during which `Rbar_j < 0`.
    Always,
}

/// Solver settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// The integration method.
    pub method: Method,
    /// Contact model.
    pub contact: ContactModel,
    /// Minimum steps per shortest road wavelength (exponential method): the step is halved
    /// from `step_s` until `step <= λ_min / (V · points_per_wavelength)`.
    pub points_per_wavelength: f64,
    /// Upper limit on contact events in one run (guards against chattering).
    pub max_events: usize,
    /// Compute the energy audit (slower; for checks).
    pub energy_audit: bool,
    /// Record a time series sampled at this step [s] (exponential method only).
    pub series_dt_s: Option<f64>,
    /// Compute the ride metrics (ISO 2631-1 `Wk`, VDV, crest factor, steady state) with these
    /// settings (exponential method only); `None` leaves them out.
    pub ride: Option<RideSettings>,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            method: Method::Exponential {
                step_s: DEFAULT_STEP_S,
                nodes: DEFAULT_NODES,
            },
            contact: ContactModel::Unilateral,
            points_per_wavelength: 32.0,
            max_events: 100_000,
            energy_audit: false,
            series_dt_s: None,
            ride: None,
        }
    }
}

impl Settings {
    /// Exponential integrator with step `step_s` and `nodes` interpolation nodes.
    pub fn exponential(step_s: f64, nodes: usize) -> Self {
        Self {
            method: Method::Exponential { step_s, nodes },
            ..Self::default()
        }
    }

    /// Fixed-step RK4 baseline.
    pub fn fixed_step(dt_s: f64) -> Self {
        Self {
            method: Method::FixedStepRk4 { dt_s },
            ..Self::default()
        }
    }

    fn validate(&self) -> Result<(), SolveError> {
        use crate::error::ParamError::Setting;
        match self.method {
            Method::Exponential { step_s, nodes } => {
                if !(step_s.is_finite() && step_s > 0.0 && step_s <= 0.01) {
                    return Err(Setting {
                        name: "step_s",
                        value: step_s,
                        expected: "a step in (0, 0.01] s",
                    }
                    .into());
                }
                if !(2..=MAX_NODES).contains(&nodes) {
                    return Err(Setting {
                        name: "nodes",
                        value: nodes as f64,
                        expected: "2 to 8 interpolation nodes",
                    }
                    .into());
                }
            }
            Method::FixedStepRk4 { dt_s } => {
                if !(dt_s.is_finite() && dt_s > 0.0 && dt_s <= 0.01) {
                    return Err(Setting {
                        name: "dt_s",
                        value: dt_s,
                        expected: "a step in (0, 0.01] s",
                    }
                    .into());
                }
            }
        }
        if let Some(dt) = self.series_dt_s
            && !(dt.is_finite() && dt > 0.0)
        {
            return Err(Setting {
                name: "sample_dt_s",
                value: dt,
                expected: "a positive sampling step in seconds",
            }
            .into());
        }
        Ok(())
    }
}

/// What to simulate: a road driven at constant speed for `t_max`.
#[derive(Debug, Clone, Copy)]
pub struct RunInput<'a> {
    /// The road, both tracks.
    pub road: &'a Road,
    /// Vehicle speed `V` [m/s], positive.
    pub speed_m_s: f64,
    /// End of the simulation `t_max` [s], positive.
    pub t_max_s: f64,
}

/// Precomputed discrete propagator of one contact state for the step `h`.
struct Propagator {
    /// `Φ` transposed: `phi_t[j][r] = Φ[r][j]`.
    phi_t: [[f64; NX]; NX],
    /// `W_i` per node, 14 x 4.
    w_t: [[[f64; NX]; NU]; MAX_NODES],
    gh: [f64; NX],
}

/// A time at which the integrator must stop, with the exact kink distance per wheel.
#[derive(Debug, Clone, Copy)]
struct Stop {
    t_s: f64,
    /// Wheels with a kink here, bit j.
    mask: u8,
    /// Exact kink distance per wheel (valid where `mask` is set).
    x_m: [f64; 4],
}

/// The solver for one vehicle: holds the per-contact-state propagators. Create one per
/// thread and reuse it for many runs; results do not depend on what it computed before.
pub struct Solver {
    vehicle: Vehicle,
    wp: WheelParams,
    settings: Settings,
    x0: [f64; NX],
    r_static: [f64; 4],
    /// Gauss-Lobatto nodes in `[0, 1]`.
    theta: [f64; MAX_NODES],
    /// `vinv[k][i]`: θ^k coefficient of the Lagrange polynomial of node i.
    vinv: [[f64; MAX_NODES]; MAX_NODES],
    /// Propagators per step length (bits of `h`) and contact state, built on first use.
    props: Vec<(u64, [Option<Box<Propagator>>; 16])>,
    /// `A(s)`, `B(s)`, `g` of all 16 contact states.
    systems: Box<[LinearSystem; 16]>,
    /// Whether the AVX2 build of the integrator may be used.
    allow_simd: bool,
    /// Largest `|λ|` of the in-contact state matrix [1/s]; bounds the step of the Taylor
    /// dense output.
    spectral_radius_per_s: f64,
}

/// Gauss-Lobatto nodes on `[0, 1]` for `m` points.
fn lobatto_nodes(m: usize) -> Vec<f64> {
    // Interior nodes are the roots of P'_{m-1}; found by Newton from Chebyshev guesses.
    let n = m - 1;
    let mut out = vec![-1.0];
    for k in 1..n {
        let mut x = -(std::f64::consts::PI * k as f64 / n as f64).cos();
        for _ in 0..100 {
            // Legendre P_n and derivatives by recurrence.
            let (mut p0, mut p1) = (1.0, x);
            for l in 2..=n {
                let p2 = ((2 * l - 1) as f64 * x * p1 - (l - 1) as f64 * p0) / l as f64;
                p0 = p1;
                p1 = p2;
            }
            let dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
            let d2p = (2.0 * x * dp - (n * (n + 1)) as f64 * p1) / (1.0 - x * x);
            let dx = dp / d2p;
            x -= dx;
            if dx.abs() < 1e-16 {
                break;
            }
        }
        out.push(x);
    }
    out.push(1.0);
    out.iter().map(|x| 0.5 * (x + 1.0)).collect()
}

impl Solver {
    /// Prepares a solver for `vehicle` (validated) with `settings`.
    pub fn new(vehicle: &Vehicle, settings: Settings) -> Result<Self, SolveError> {
        vehicle.validate()?;
        settings.validate()?;
        let nodes = match settings.method {
            Method::Exponential { nodes, .. } => nodes,
            Method::FixedStepRk4 { .. } => 2,
        };
        let th = lobatto_nodes(nodes);
        let mut theta = [0.0; MAX_NODES];
        theta[..nodes].copy_from_slice(&th);
        let vand = Mat::from_fn(nodes, nodes, |i, k| th[i].powi(k as i32));
        let mut vinv = [[0.0; MAX_NODES]; MAX_NODES];
        for i in 0..nodes {
            let e: Vec<f64> = (0..nodes).map(|r| if r == i { 1.0 } else { 0.0 }).collect();
            let col = linalg::solve(&vand, &e);
            for k in 0..nodes {
                vinv[k][i] = col[k];
            }
        }
        let in_contact = LinearSystem::new(vehicle, ContactState::ALL);
        let a = Mat::from_fn(NX, NX, |i, j| in_contact.a[i][j]);
        let spectral_radius_per_s = a
            .eigenvalues()
            .map_err(|_| SolveError::Setup {
                state: ContactState::ALL.0,
                reason: "the eigenvalues of the state matrix did not converge",
            })?
            .iter()
            .map(|l| (l.re * l.re + l.im * l.im).sqrt())
            .fold(0.0, f64::max);
        Ok(Self {
            vehicle: *vehicle,
            spectral_radius_per_s,
            wp: WheelParams::of(vehicle),
            settings,
            x0: statics::initial_state(vehicle),
            r_static: statics::static_wheel_loads(vehicle),
            theta,
            vinv,
            props: Vec::new(),
            allow_simd: true,
            systems: Box::new(std::array::from_fn(|bits| {
                LinearSystem::new(vehicle, ContactState(bits as u8))
            })),
        })
    }

    /// The vehicle this solver was prepared for.
    pub fn vehicle(&self) -> &Vehicle {
        &self.vehicle
    }

    /// The settings in use.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// Changes the ride metrics of the following runs (they do not affect the propagators).
    pub fn set_ride(&mut self, ride: Option<RideSettings>) {
        self.settings.ride = ride;
    }

    /// Static reactions `R_Dj,static` [N].
    pub fn static_wheel_loads_n(&self) -> [f64; 4] {
        self.r_static
    }

    /// Simulates one run.
    pub fn simulate(&mut self, run: &RunInput<'_>) -> Result<RunResult, SolveError> {
        self.simulate_with_series(run).map(|(r, _)| r)
    }

    /// Simulates one run and returns its time series when `series_dt_s` is set.
    pub fn simulate_with_series(
        &mut self,
        run: &RunInput<'_>,
    ) -> Result<(RunResult, Option<TimeSeries>), SolveError> {
        use crate::error::ParamError::Setting;
        if !(run.speed_m_s.is_finite() && run.speed_m_s > 0.0) {
            return Err(Setting {
                name: "speed_m_s",
                value: run.speed_m_s,
                expected: "a finite speed greater than zero",
            }
            .into());
        }
        if !(run.t_max_s.is_finite() && run.t_max_s > 0.0) {
            return Err(Setting {
                name: "t_max_s",
                value: run.t_max_s,
                expected: "a finite duration greater than zero",
            }
            .into());
        }
        match self.settings.method {
            Method::Exponential { step_s, nodes } => self.run_exponential(run, step_s, nodes),
            Method::FixedStepRk4 { dt_s } => {
                crate::baseline::run(self, run, dt_s).map(|r| (r, None))
            }
        }
    }

    pub(crate) fn wheel_params(&self) -> &WheelParams {
        &self.wp
    }

    pub(crate) fn initial_state(&self) -> [f64; NX] {
        self.x0
    }

    pub(crate) fn system(&self, s: ContactState) -> &LinearSystem {
        &self.systems[s.0 as usize]
    }

    fn propagator(
        &mut self,
        s: ContactState,
        h: f64,
        nodes: usize,
        stats: &mut SolverStats,
    ) -> &Propagator {
        let level = match self.props.iter().position(|(hb, _)| *hb == h.to_bits()) {
            Some(i) => i,
            None => {
                self.props.push((h.to_bits(), Default::default()));
                self.props.len() - 1
            }
        };
        if self.props[level].1[s.0 as usize].is_none() {
            stats.propagators_built += 1;
            let sys = self.systems[s.0 as usize].clone();
            let n = NX + NU * nodes + 1;
            let gcol = NX + NU * nodes;
            let z = Mat::from_fn(n, n, |i, j| {
                let v = if i < NX {
                    if j < NX {
                        sys.a[i][j]
                    } else if j < NX + NU {
                        sys.b[i][j - NX]
                    } else if j == gcol {
                        sys.g[i]
                    } else {
                        0.0
                    }
                } else if i < gcol && j == i + NU && j < gcol {
                    1.0
                } else {
                    0.0
                };
                v * h
            });
            let e = linalg::expm(&z);
            let mut phi_t = [[0.0; NX]; NX];
            let mut gh = [0.0; NX];
            for i in 0..NX {
                for j in 0..NX {
                    phi_t[j][i] = e[(i, j)];
                }
                gh[i] = e[(i, gcol)];
            }
            // W_i = Σ_k G_k k! vinv[k][i] / h^k, G_k = e[0..14, 14 + 4k ..].
            let mut w = [[[0.0; NU]; NX]; MAX_NODES];
            for (i, wi) in w.iter_mut().enumerate().take(nodes) {
                for (r, row) in wi.iter_mut().enumerate() {
                    for (c, cell) in row.iter_mut().enumerate() {
                        let mut acc = 0.0;
                        let mut fact = 1.0;
                        for k in 0..nodes {
                            if k > 0 {
                                fact *= k as f64 / h;
                            }
                            acc += e[(r, NX + NU * k + c)] * (fact * self.vinv[k][i]);
                        }
                        *cell = acc;
                    }
                }
            }
            let mut w_t = [[[0.0; NX]; NU]; MAX_NODES];
            for i in 0..nodes {
                for r in 0..NX {
                    for c in 0..NU {
                        w_t[i][c][r] = w[i][r][c];
                    }
                }
            }
            self.props[level].1[s.0 as usize] = Some(Box::new(Propagator { phi_t, w_t, gh }));
        }
        self.props[level].1[s.0 as usize]
            .as_deref()
            .expect("just built")
    }

    /// Kink stops of the road in `(0, t_max)`, grouped by exact time.
    fn stops(&self, run: &RunInput<'_>) -> Vec<Stop> {
        let v = run.speed_m_s;
        let da = self.vehicle.wheelbase_m();
        let off = [0.0, 0.0, da, da];
        let mut raw: Vec<(f64, usize, f64)> = Vec::new();
        let mut buf = Vec::new();
        for j in 0..4 {
            buf.clear();
            run.road
                .track(j)
                .kinks(f64::NEG_INFINITY, v * run.t_max_s - off[j], &mut buf);
            for &x in &buf {
                let t = (x + off[j]) / v;
                if t > 0.0 && t < run.t_max_s {
                    raw.push((t, j, x));
                }
            }
        }
        raw.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        // Ends of the steady-state window are stops too (no wheel has a kink there), so that no
        // interval straddles them.
        if let Some((w0, w1, _)) = self.settings.ride.and_then(|r| r.window) {
            for t in [w0, w1] {
                if t > 0.0 && t < run.t_max_s {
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
                        t_s: t,
                        mask: bit,
                        x_m: xs,
                    });
                }
            }
        }
        stops
    }

    /// Runs the exponential integrator, on the AVX2 build of the loop where the CPU has it.
    ///
    /// Both builds perform the same IEEE operations in the same order (Rust never contracts
    /// `a * b + c` into a fused multiply-add), so they give the same bits; only the width of
    /// the SIMD lanes differs. `tests/physics.rs` checks this.
    fn run_exponential(
        &mut self,
        run: &RunInput<'_>,
        h: f64,
        nodes: usize,
    ) -> Result<(RunResult, Option<TimeSeries>), SolveError> {
        #[cfg(target_arch = "x86_64")]
        if self.allow_simd && std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above.
            return unsafe { self.run_exponential_avx2(run, h, nodes) };
        }
        self.run_exponential_impl(run, h, nodes)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn run_exponential_avx2(
        &mut self,
        run: &RunInput<'_>,
        h: f64,
        nodes: usize,
    ) -> Result<(RunResult, Option<TimeSeries>), SolveError> {
        self.run_exponential_impl(run, h, nodes)
    }

    /// Uses only the portable (baseline SSE2) build of the integrator. For checking that the
    /// SIMD build gives the same bits.
    #[doc(hidden)]
    pub fn force_portable(&mut self) {
        self.allow_simd = false;
    }

    #[inline(always)]
    fn run_exponential_impl(
        &mut self,
        run: &RunInput<'_>,
        h: f64,
        nodes: usize,
    ) -> Result<(RunResult, Option<TimeSeries>), SolveError> {
        let mut stats = SolverStats::default();
        // The road input is interpolated within a step: keep at least `points_per_wavelength`
        // steps per shortest wavelength, halving `h` (so that few step lengths, and so few
        // propagators, occur across a sweep).
        let lambda = run
            .road
            .left
            .min_wavelength_m()
            .min(run.road.right.min_wavelength_m());
        let mut h = h;
        // The dense output is a Taylor series: keep |λ h| <= 6 for the fastest mode so that it
        // converges without cancellation (GAZ-66: 634 1/s, 8 ms steps stay).
        while h * self.spectral_radius_per_s > 6.0 && h > 1e-6 {
            h *= 0.5;
        }
        if lambda.is_finite() {
            let need = lambda / (run.speed_m_s * self.settings.points_per_wavelength);
            while h > need && h > 1e-6 {
                h *= 0.5;
            }
        }
        let always = self.settings.contact == ContactModel::Always;
        let stops = self.stops(run);
        let ev = Evaluator::new(self, run);
        let t_max = run.t_max_s;
        let mut t = 0.0;
        let mut x = self.x0;
        // `s`: contact state of the dynamics; `c`: sign state of `Rbar_j` (equal to `s` in the
        // unilateral model; in the always-in-contact model `s` stays all-in-contact).
        let mut s = ContactState::ALL;
        let mut c = ContactState::ALL;
        let ride_rows: [[f64; NX]; 3] = std::array::from_fn(|k| self.systems[0].a[NQ + k]);
        let mut rec = Recorder::new(
            self.settings.energy_audit,
            self.r_static,
            self.settings
                .ride
                .map(|r| RideRecorder::new(r, h, ride_rows)),
            self.settings.ride.and_then(|r| r.window),
            always,
        );
        if let Some(e) = rec.energy.as_mut() {
            let z_road: [f64; 4] = std::array::from_fn(|j| ev.road_at(0.0, j, None, Side::After).0);
            let (ke, pe) = mechanical_energy(&self.vehicle, &x, s, &z_road, &self.wp);
            e.kinetic_change_j = -ke;
            e.potential_change_j = -pe;
        }
        let mut series = self
            .settings
            .series_dt_s
            .map(|dt| TimeSeries::new(dt, t_max));
        let mut next_stop = 0usize;
        // Wheel inputs at the start of the step: v_j [N] and their channels.
        let mut v_start = ev.wheel_inputs(t, None, Side::After, &mut stats);
        let mut fresh = 0b1111u8; // wheels whose Rbar may have a transient (start or kink)
        let mut just_switched = 0u8;
        let mut pt = self.point(s, &x, &v_start, &[0.0; 4]);
        rec.point(t, &pt, s, &self.vehicle);
        if let Some(ts) = series.as_mut() {
            ts.push(t, &pt, s, &self.vehicle, &self.wp);
        }
        // A vehicle at rest on a road that is still flat under every wheel stays at rest
        // (MODEL.md 10): jump to where the first profile starts.
        if series.is_none() {
            let da = self.vehicle.wheelbase_m();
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
        let theta = self.theta;
        let vinv = self.vinv;
        let mut tay = Taylor::boxed();
        // Every kink may legitimately switch every wheel twice.
        let max_events = self.settings.max_events + 8 * stops.len();
        while t < t_max {
            if let Some(st) = stops.get(next_stop).copied()
                && st.t_s <= t
            {
                next_stop += 1;
                // Past the kink: right-hand limits of the road, immediate switches.
                v_start = ev.wheel_inputs(t, Some((st.mask, st.x_m)), Side::After, &mut stats);
                pt = self.point(s, &x, &v_start, &[0.0; 4]);
                let mut c_new = c;
                for j in 0..4 {
                    let violated = if c.touches(j) {
                        pt.rbar[j] < 0.0
                    } else {
                        pt.rbar[j] >= 0.0
                    };
                    if violated {
                        c_new = c_new.flipped(j);
                        let delta = ev.road_at(t, j, None, Side::After).0
                            - model::tyre_points(&self.vehicle, &x[..NQ])[j];
                        let delta = if always { 0.0 } else { delta };
                        rec.event(t, j, c.touches(j), delta, 0.0, &self.wp);
                        stats.events += 1;
                        just_switched |= 1 << j;
                    }
                }
                c = c_new;
                s = if always { ContactState::ALL } else { c };
                pt = self.point(s, &x, &v_start, &[0.0; 4]);
                rec.point(t, &pt, s, &self.vehicle);
                fresh = st.mask | 0b1111;
                continue;
            }
            let (t_stop, stop) = match stops.get(next_stop) {
                Some(st) => (st.t_s, Some(*st)),
                None => (t_max, None),
            };
            let remaining = t_stop - t;
            let near = coincide_s(t_stop);
            if remaining < near && stop.is_some() {
                // A stop within rounding of where the last step or event ended (e.g. a wheel's
                // second kink a few ulps after its first): move onto it; the state changes by
                // O(1e-12 s) there.
                t = t_stop;
                continue;
            }
            // A step whose end would fall within rounding of the stop (a kink `k h` after
            // another one, on either side of `t + h`) ends exactly at it, with the exact,
            // before-the-kink road input at its last node. When the step length differs from
            // `h` by rounding only, the cached propagator of `h` serves (an `O(1e-12 s)`
            // change of the step, far below its accuracy).
            let lands = remaining <= h + near;
            let tau = if !lands || (remaining - h).abs() <= near {
                h
            } else {
                remaining
            };
            // Road inputs at the nodes.
            let mut vn = [[0.0f64; 4]; MAX_NODES];
            vn[0] = v_start;
            for i in 1..nodes {
                let ti = if i == nodes - 1 {
                    t + tau
                } else {
                    t + theta[i] * tau
                };
                let (exact, side) = if i == nodes - 1 && lands {
                    (stop.map(|st| (st.mask, st.x_m)), Side::Before)
                } else {
                    (None, Side::After)
                };
                vn[i] = ev.wheel_inputs(ti, exact, side, &mut stats);
            }
            let un: [[f64; NU]; MAX_NODES] = std::array::from_fn(|i| {
                if i < nodes {
                    axle_inputs(&vn[i])
                } else {
                    [0.0; NU]
                }
            });
            // θ-basis coefficients of the channels and of the wheel inputs.
            let mut alpha = [[0.0; NU]; MAX_NODES];
            let mut vpoly = [[0.0; MAX_NODES]; 4];
            for k in 0..nodes {
                for i in 0..nodes {
                    let wk = vinv[k][i];
                    for c in 0..NU {
                        alpha[k][c] += wk * un[i][c];
                    }
                }
                vpoly[0][k] = alpha[k][0] + alpha[k][1];
                vpoly[1][k] = alpha[k][0] - alpha[k][1];
                vpoly[2][k] = alpha[k][2] + alpha[k][3];
                vpoly[3][k] = alpha[k][2] - alpha[k][3];
            }
            let mut have_taylor = false;
            let x_end = if tau == h {
                let p = self.propagator(s, h, nodes, &mut stats);
                propagate(p, &x, &un, nodes)
            } else {
                let sys = &self.systems[s.0 as usize];
                build_taylor(sys, &x, &alpha, nodes, tau, &mut tay, &mut stats)?;
                have_taylor = true;
                tay.eval(1.0)
            };
            stats.steps += 1;
            let v_end = vn[nodes - 1];
            let vdot_start = poly_rate(&vpoly, nodes, 0.0, tau);
            let vdot_end = poly_rate(&vpoly, nodes, 1.0, tau);
            let pt_end = self.point(s, &x_end, &v_end, &vdot_end);
            stats.rhs_evals += 1;
            if !pt_end.x.iter().all(|v| v.is_finite()) {
                return Err(SolveError::NonFinite { t_s: t + tau });
            }
            // Start-point rates with this step's input polynomial.
            let rbar_dot_start = self.rbar_rate(&pt.dx, &vdot_start);
            // Decide per wheel whether the step needs the dense check.
            let mut check = 0u8;
            for j in 0..4 {
                let sign = if c.touches(j) { 1.0 } else { -1.0 };
                let g1 = sign * pt_end.rbar[j];
                let violated = if c.touches(j) {
                    pt_end.rbar[j] < 0.0
                } else {
                    pt_end.rbar[j] >= 0.0
                };
                let switched = just_switched & (1 << j) != 0;
                let d0 = sign * rbar_dot_start[j] * tau;
                // Right after a switch `g0` is zero by construction: what matters there is
                // that `g` leaves zero in the consistent direction and does not come back.
                let suspicious = fresh & (1 << j) != 0
                    || (switched && d0 <= 0.0)
                    || hermite_dips(
                        (sign * pt.rbar[j]).max(0.0),
                        d0,
                        g1,
                        sign * pt_end.rbar_dot[j] * tau,
                        if switched { 0.0 } else { 0.25 },
                    );
                if violated || suspicious {
                    check |= 1 << j;
                }
            }
            let mut event: Option<(f64, u8, [f64; 4])> = None;
            if check != 0 {
                if !have_taylor {
                    let sys = &self.systems[s.0 as usize];
                    build_taylor(sys, &x, &alpha, nodes, tau, &mut tay, &mut stats)?;
                    have_taylor = true;
                }
                let tay = &*tay;
                let mut first = f64::INFINITY;
                let mut roots = [f64::INFINITY; 4];
                let mut residual = [0.0; 4];
                for j in 0..4 {
                    if check & (1 << j) == 0 {
                        continue;
                    }
                    let mut p = self.rbar_poly(tay, j, &vpoly[j][..nodes]);
                    if !c.touches(j) {
                        // Airborne: violation is Rbar >= 0, i.e. -Rbar <= 0. Shift by the
                        // smallest amount so that `first_negative` catches Rbar = 0 exactly.
                        for c in p.c.iter_mut().take(p.len) {
                            *c = -*c;
                        }
                        p.c[0] -= f64::MIN_POSITIVE;
                    }
                    let start_bad = just_switched & (1 << j) == 0 && p.eval(0.0) < 0.0;
                    let root = if start_bad {
                        Some(0.0)
                    } else {
                        p.first_negative(0.0, 8)
                    };
                    if let Some(r) = root {
                        roots[j] = r;
                        first = first.min(r);
                        // Time uncertainty of the located root: |Rbar| / |dRbar/dt| there.
                        let (val, der) = p.eval2(r);
                        residual[j] = if der != 0.0 {
                            (val / der).abs() * tau
                        } else {
                            0.0
                        };
                    }
                }
                if first.is_finite() {
                    let mut mask = 0u8;
                    for j in 0..4 {
                        if roots[j] <= first + 1e-12 {
                            mask |= 1 << j;
                            residual[j] += (roots[j] - first) * tau;
                        }
                    }
                    event = Some((first, mask, residual));
                }
            }
            if let Some((theta_e, mask, residual)) = event {
                let tay = &*tay;
                let x_e = tay.eval(theta_e);
                let t_e = t + theta_e * tau;
                // A switch within rounding of the stop this step lands on happens at the stop,
                // with the road's exact limit before its kinks; the stop then follows at once.
                let (t_e, v_e) = if lands && t_stop - t_e <= near {
                    let exact = stop.map(|st| (st.mask, st.x_m));
                    (
                        t_stop,
                        ev.wheel_inputs(t_stop, exact, Side::Before, &mut stats),
                    )
                } else {
                    (t_e, ev.wheel_inputs(t_e, None, Side::After, &mut stats))
                };
                let vdot_e = poly_rate(&vpoly, nodes, theta_e, tau);
                let pt_e = self.point(s, &x_e, &v_e, &vdot_e);
                let p0 = Point {
                    rbar_dot: rbar_dot_start,
                    ..pt
                };
                rec.interval(t, &p0, t_e, theta_e * tau, &pt_e, s, &self.vehicle);
                self.track_peaks(
                    &mut rec,
                    tay,
                    s,
                    &pt,
                    &pt_e,
                    theta_e,
                    &vpoly,
                    nodes,
                    (t, t_e),
                );
                if rec.energy.is_some() {
                    rec.energy_segment(
                        tay,
                        theta_e,
                        &vpoly,
                        nodes,
                        &self.vehicle,
                        &self.wp,
                        s,
                        &ev,
                        t,
                    );
                }
                if let Some(ts) = series.as_mut() {
                    ts.fill(t, tau, t_e, tay, s, &self.vehicle, &self.wp, &vpoly, nodes);
                }
                let mut c_new = c;
                for j in 0..4 {
                    if mask & (1 << j) != 0 {
                        c_new = c_new.flipped(j);
                        let delta = ev.road_at(t_e, j, None, Side::After).0
                            - model::tyre_points(&self.vehicle, &x_e[..NQ])[j];
                        let delta = if always { 0.0 } else { delta };
                        rec.event(t_e, j, c.touches(j), delta, residual[j], &self.wp);
                        stats.events += 1;
                    }
                }
                if stats.events as usize > max_events {
                    return Err(SolveError::TooManyEvents {
                        t_s: t_e,
                        max_events,
                    });
                }
                c = c_new;
                s = if always { ContactState::ALL } else { c };
                t = t_e;
                x = x_e;
                v_start = v_e;
                pt = self.point(s, &x, &v_start, &vdot_e);
                rec.point(t, &pt, s, &self.vehicle);
                just_switched = mask;
                fresh = 0;
                continue;
            }
            // Accept the step.
            let t_new = if lands { t_stop } else { t + tau };
            let p0 = Point {
                rbar_dot: rbar_dot_start,
                ..pt
            };
            rec.interval(t, &p0, t_new, tau, &pt_end, s, &self.vehicle);
            rec.point(t_new, &pt_end, s, &self.vehicle);
            if have_taylor {
                self.track_peaks(
                    &mut rec,
                    &tay,
                    s,
                    &pt,
                    &pt_end,
                    1.0,
                    &vpoly,
                    nodes,
                    (t, t_new),
                );
            } else if peak_possible(&rec, s, &pt, &pt_end, &rbar_dot_start, tau, (t, t_new)) {
                let sys = &self.systems[s.0 as usize];
                build_taylor(sys, &x, &alpha, nodes, tau, &mut tay, &mut stats)?;
                have_taylor = true;
                self.track_peaks(
                    &mut rec,
                    &tay,
                    s,
                    &pt,
                    &pt_end,
                    1.0,
                    &vpoly,
                    nodes,
                    (t, t_new),
                );
            }
            if rec.energy.is_some() || series.is_some() {
                if !have_taylor {
                    let sys = &self.systems[s.0 as usize];
                    build_taylor(sys, &x, &alpha, nodes, tau, &mut tay, &mut stats)?;
                }
                let tay = &*tay;
                if rec.energy.is_some() {
                    rec.energy_segment(tay, 1.0, &vpoly, nodes, &self.vehicle, &self.wp, s, &ev, t);
                }
                if let Some(ts) = series.as_mut() {
                    ts.fill(
                        t,
                        tau,
                        t_new,
                        tay,
                        s,
                        &self.vehicle,
                        &self.wp,
                        &vpoly,
                        nodes,
                    );
                }
            }
            t = t_new;
            x = pt_end.x;
            pt = pt_end;
            just_switched = 0;
            fresh = 0;
            v_start = v_end;
            if lands && stop.is_none() {
                break;
            }
        }
        let mut result = rec.finish(t_max, &self.r_static);
        if let Some(e) = result.energy.as_mut() {
            let z_road: [f64; 4] =
                std::array::from_fn(|j| ev.road_at(t_max, j, None, Side::Before).0);
            let (ke, pe) = mechanical_energy(&self.vehicle, &x, s, &z_road, &self.wp);
            e.kinetic_change_j += ke;
            e.potential_change_j += pe;
        }
        result.stats = stats;
        if !result.is_finite() {
            return Err(SolveError::NonFinite { t_s: t_max });
        }
        Ok((result, series))
    }

    /// State, derivative and tyre quantities at a point.
    pub(crate) fn point(
        &self,
        s: ContactState,
        x: &[f64; NX],
        v: &[f64; 4],
        vdot: &[f64; 4],
    ) -> Point {
        let u = axle_inputs(v);
        let dx = self.system(s).derivative(x, &u);
        let rbar = self.rbar(x, v);
        let rbar_dot = self.rbar_rate(&dx, vdot);
        Point {
            x: *x,
            dx,
            rbar,
            rbar_dot,
        }
    }

    /// `Rbar_j = v_j - (k_L z_j' + c_L z_j'')`.
    pub(crate) fn rbar(&self, x: &[f64; NX], v: &[f64; 4]) -> [f64; 4] {
        let b = self.vehicle.b;
        let zt = [
            x[3] + b * x[4],
            x[3] - b * x[4],
            x[5] + b * x[6],
            x[5] - b * x[6],
        ];
        let vt = [
            x[10] + b * x[11],
            x[10] - b * x[11],
            x[12] + b * x[13],
            x[12] - b * x[13],
        ];
        std::array::from_fn(|j| v[j] - (self.wp.k_l[j] * zt[j] + self.wp.c_l[j] * vt[j]))
    }

    fn rbar_rate(&self, dx: &[f64; NX], vdot: &[f64; 4]) -> [f64; 4] {
        self.rbar(dx, vdot)
    }

    /// θ-polynomial of `Rbar_j` over a step.
    fn rbar_poly(&self, tay: &Taylor, j: usize, vpoly: &[f64]) -> Poly {
        let b = self.vehicle.b;
        let sgn = if j.is_multiple_of(2) { 1.0 } else { -1.0 };
        let (iz, ipsi) = if j < 2 { (3, 4) } else { (5, 6) };
        let (k, c) = (self.wp.k_l[j], self.wp.c_l[j]);
        let w = [
            (iz, k),
            (ipsi, k * sgn * b),
            (NQ + iz, c),
            (NQ + ipsi, c * sgn * b),
        ];
        tay.scalar(&w, vpoly)
    }

    /// Refines the peak reaction force inside a step from its Taylor expansion.
    #[allow(clippy::too_many_arguments)]
    fn track_peaks(
        &self,
        rec: &mut Recorder,
        tay: &Taylor,
        s: ContactState,
        p0: &Point,
        p1: &Point,
        theta_end: f64,
        vpoly: &[[f64; MAX_NODES]; 4],
        nodes: usize,
        (t0, t1): (f64, f64),
    ) {
        for j in 0..4 {
            if !s.touches(j) {
                continue;
            }
            if p0.rbar_dot[j] > 0.0 && p1.rbar_dot[j] < 0.0 {
                let p = self.rbar_poly(tay, j, &vpoly[j][..nodes]);
                // Guess from the linear zero of the rate.
                let g = theta_end * p0.rbar_dot[j] / (p0.rbar_dot[j] - p1.rbar_dot[j]);
                if let Some(m) = p.stationary_max(g) {
                    rec.r_peak(j, m, t0, t1);
                }
            }
        }
    }
}

/// Whether the cubic Hermite model of `Rbar` could exceed the recorded peak inside the step.
#[allow(clippy::too_many_arguments)]
fn peak_possible(
    rec: &Recorder,
    s: ContactState,
    p0: &Point,
    p1: &Point,
    d0: &[f64; 4],
    tau: f64,
    (t0, t1): (f64, f64),
) -> bool {
    (0..4).any(|j| {
        s.touches(j) && d0[j] > 0.0 && p1.rbar_dot[j] < 0.0 && {
            let est = p0.rbar[j].max(p1.rbar[j]) + 0.25 * tau * (d0[j] - p1.rbar_dot[j]);
            let ss = rec.tyre.ss_peak_in(j, t0, t1).unwrap_or(f64::INFINITY);
            est > rec.wheels[j].r_max_n.min(ss)
        }
    })
}

/// Whether a cubic with values `g0, g1 >= 0` and scaled slopes `d0, d1` (`dg/dθ`) comes
/// within `margin_fraction` of its larger end value of zero inside `(0, 1)`.
fn hermite_dips(g0: f64, d0: f64, g1: f64, d1: f64, margin_fraction: f64) -> bool {
    if g0 < 0.0 || g1 < 0.0 {
        return true;
    }
    let margin = margin_fraction * g0.max(g1);
    hermite_stationary_values(g0, d0, g1, d1)
        .iter()
        .any(|&v| v < margin)
}

/// Values of the cubic Hermite interpolant (values `y0, y1`, scaled slopes `d0, d1`) at its
/// stationary points inside `(0, 1)`; NaN where there is none.
fn hermite_stationary_values(y0: f64, d0: f64, y1: f64, d1: f64) -> [f64; 2] {
    // p(θ) = h00 y0 + h10 d0 + h01 y1 + h11 d1; p'(θ) = aθ² + bθ + c.
    let a = 6.0 * y0 + 3.0 * d0 - 6.0 * y1 + 3.0 * d1;
    let b = -6.0 * y0 - 4.0 * d0 + 6.0 * y1 - 2.0 * d1;
    let c = d0;
    let p = |t: f64| {
        let t2 = t * t;
        let t3 = t2 * t;
        (2.0 * t3 - 3.0 * t2 + 1.0) * y0
            + (t3 - 2.0 * t2 + t) * d0
            + (-2.0 * t3 + 3.0 * t2) * y1
            + (t3 - t2) * d1
    };
    let roots = if a.abs() < 1e-300 {
        [if b != 0.0 { -c / b } else { f64::NAN }, f64::NAN]
    } else {
        let disc = b * b - 4.0 * a * c;
        if disc >= 0.0 {
            let sq = disc.sqrt();
            [(-b - sq) / (2.0 * a), (-b + sq) / (2.0 * a)]
        } else {
            [f64::NAN; 2]
        }
    };
    roots.map(|r| if r > 0.0 && r < 1.0 { p(r) } else { f64::NAN })
}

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

/// `d v_j / dt` at `θ` from the θ-polynomials of the wheel inputs (θ = 0 and 1 directly).
fn poly_rate(vpoly: &[[f64; MAX_NODES]; 4], nodes: usize, theta: f64, tau: f64) -> [f64; 4] {
    std::array::from_fn(|j| {
        let p = &vpoly[j];
        let d = if theta == 0.0 {
            p[1]
        } else if theta == 1.0 {
            let mut d = 0.0;
            for (k, pk) in p.iter().enumerate().take(nodes).skip(1) {
                d += k as f64 * pk;
            }
            d
        } else {
            let mut d = 0.0;
            for k in (1..nodes).rev() {
                d = d * theta + k as f64 * p[k];
            }
            d
        };
        d / tau
    })
}

/// One full step with the precomputed propagator.
#[inline(always)]
fn propagate(
    p: &Propagator,
    x: &[f64; NX],
    un: &[[f64; NU]; MAX_NODES],
    nodes: usize,
) -> [f64; NX] {
    // Column-wise so that rows run in SIMD lanes; per row the sums keep the order
    // Σ_j Φ_rj x_j, then Σ_i ((W u)_0 + (W u)_1) + ((W u)_2 + (W u)_3).
    let mut acc = [0.0; NX];
    for j in 0..NX {
        let xj = x[j];
        let col = &p.phi_t[j];
        for r in 0..NX {
            acc[r] += col[r] * xj;
        }
    }
    let mut inp = [0.0; NX];
    for i in 0..nodes {
        let w = &p.w_t[i];
        let u = &un[i];
        for r in 0..NX {
            inp[r] += (w[0][r] * u[0] + w[1][r] * u[1]) + (w[2][r] * u[2] + w[3][r] * u[3]);
        }
    }
    std::array::from_fn(|r| acc[r] + inp[r] + p.gh[r])
}

/// State and derived quantities at one instant.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Point {
    pub x: [f64; NX],
    pub dx: [f64; NX],
    pub rbar: [f64; 4],
    pub rbar_dot: [f64; 4],
}

/// Evaluates the road under the four wheels.
pub(crate) struct Evaluator<'a> {
    road: &'a Road,
    speed: f64,
    off: [f64; 4],
    k_l: [f64; 4],
    c_l: [f64; 4],
    identical: bool,
}

impl<'a> Evaluator<'a> {
    pub fn new(solver: &Solver, run: &RunInput<'a>) -> Self {
        let da = solver.vehicle.wheelbase_m();
        Self {
            road: run.road,
            speed: run.speed_m_s,
            off: [0.0, 0.0, da, da],
            k_l: solver.wp.k_l,
            c_l: solver.wp.c_l,
            identical: run.road.tracks_identical(),
        }
    }

    /// Road height [m] and vertical velocity [m/s] under wheel `j` at time `t`.
    pub fn road_at(
        &self,
        t: f64,
        j: usize,
        exact: Option<(u8, [f64; 4])>,
        side: Side,
    ) -> (f64, f64) {
        let x = match exact {
            Some((mask, xs)) if mask & (1 << j) != 0 => xs[j],
            _ => self.speed * t - self.off[j],
        };
        let (z, dz) = self.road.track(j).eval(x, side);
        (z, self.speed * dz)
    }

    /// Wheel input forces `v_j = k_L z_D + c_L z_D'` [N].
    pub fn wheel_inputs(
        &self,
        t: f64,
        exact: Option<(u8, [f64; 4])>,
        side: Side,
        stats: &mut SolverStats,
    ) -> [f64; 4] {
        let one = |j: usize| {
            let (z, zd) = self.road_at(t, j, exact, side);
            self.k_l[j] * z + self.c_l[j] * zd
        };
        if self.identical {
            // Same profile on both tracks, same tyre per axle: the right wheels see exactly
            // what the left ones see.
            stats.road_evals += 2;
            let (front, rear) = (one(0), one(2));
            [front, front, rear, rear]
        } else {
            stats.road_evals += 4;
            std::array::from_fn(one)
        }
    }
}

/// One flight of a wheel: lift-off at `t0`, touch-down at `t1` (or the end of the run).
#[derive(Debug, Clone, Copy)]
struct Flight {
    t0: f64,
    u0: f64,
    t1: f64,
    u1: f64,
    /// Whether it ended with a touch-down (else at `t_max`).
    closed: bool,
}

/// Accumulates the metrics of a run from points, intervals and events.
pub(crate) struct Recorder {
    pub wheels: [crate::metrics::WheelMetrics; 4],
    /// Start time and location uncertainty of the flight in progress, per wheel.
    flight_start: [Option<(f64, f64)>; 4],
    accel_sq_integral: f64,
    pub body: crate::metrics::BodyMetrics,
    pub energy: Option<EnergyAudit>,
    events: Vec<ContactEvent>,
    flights: [Vec<Flight>; 4],
    tyre: TyreLoadRecorder,
    ride: Option<RideRecorder>,
    /// The always-in-contact model: `R_Dj = Rbar_j`, never clipped at zero.
    bilateral: bool,
}

impl Recorder {
    pub fn new(
        audit: bool,
        r_static: [f64; 4],
        ride: Option<RideRecorder>,
        window: Option<(f64, f64, u32)>,
        bilateral: bool,
    ) -> Self {
        let mut wheels = [crate::metrics::WheelMetrics::default(); 4];
        for w in &mut wheels {
            w.stroke_max_m = f64::NEG_INFINITY;
            w.stroke_min_m = f64::INFINITY;
        }
        Self {
            wheels,
            flight_start: [None; 4],
            accel_sq_integral: 0.0,
            body: Default::default(),
            energy: audit.then(EnergyAudit::default),
            events: Vec::new(),
            flights: Default::default(),
            tyre: TyreLoadRecorder::new(r_static, window, bilateral),
            ride,
            bilateral,
        }
    }

    /// A value `r` [N] of the road reaction of wheel `j` inside `[t0, t1]` [s].
    pub fn r_peak(&mut self, j: usize, r: f64, t0: f64, t1: f64) {
        if r > self.wheels[j].r_max_n {
            self.wheels[j].r_max_n = r;
        }
        self.tyre.peak(j, r, t0, t1);
    }

    pub fn point(&mut self, t: f64, p: &Point, s: ContactState, v: &Vehicle) {
        for j in 0..4 {
            if s.touches(j) {
                let r = if self.bilateral {
                    p.rbar[j]
                } else {
                    p.rbar[j].max(0.0)
                };
                self.r_peak(j, r, t, t);
            }
        }
        let st = model::strokes(v, &p.x[..NQ]);
        for j in 0..4 {
            let w = &mut self.wheels[j];
            w.stroke_max_m = w.stroke_max_m.max(st[j]);
            w.stroke_min_m = w.stroke_min_m.min(st[j]);
        }
        let b = &mut self.body;
        b.accel_peak_m_per_s2 = b.accel_peak_m_per_s2.max(p.dx[NQ].abs());
        b.pitch_peak_rad = b.pitch_peak_rad.max(p.x[1].abs());
        b.roll_peak_rad = b.roll_peak_rad.max(p.x[2].abs());
    }

    /// Contributions of the interval `[t0, t1]` with end points `p0`, `p1`.
    #[allow(clippy::too_many_arguments)]
    pub fn interval(
        &mut self,
        t0: f64,
        p0: &Point,
        t1: f64,
        tau: f64,
        p1: &Point,
        s: ContactState,
        v: &Vehicle,
    ) {
        let dt = t1 - t0;
        let touches = std::array::from_fn(|j| s.touches(j));
        self.tyre.interval(
            t0,
            t1,
            tau,
            &p0.rbar,
            &p0.rbar_dot,
            &p1.rbar,
            &p1.rbar_dot,
            touches,
        );
        if let Some(r) = self.ride.as_mut() {
            r.interval(t0, t1, tau, &p0.dx, &p1.dx);
        }
        let (a0, a1) = (p0.dx[NQ], p1.dx[NQ]);
        self.accel_sq_integral += 0.5 * dt * (a0 * a0 + a1 * a1);
        // Interior extrema of slow quantities from cubic Hermite models.
        let st0 = model::strokes(v, &p0.x[..NQ]);
        let st1 = model::strokes(v, &p1.x[..NQ]);
        let sr0 = model::strokes(v, &p0.x[NQ..]);
        let sr1 = model::strokes(v, &p1.x[NQ..]);
        for j in 0..4 {
            let (lo, hi) = hermite_extrema(st0[j], sr0[j] * dt, st1[j], sr1[j] * dt);
            let w = &mut self.wheels[j];
            w.stroke_max_m = w.stroke_max_m.max(hi);
            w.stroke_min_m = w.stroke_min_m.min(lo);
        }
        for (k, slot) in [(1usize, 0usize), (2, 1)] {
            let (lo, hi) = hermite_extrema(p0.x[k], p0.x[NQ + k] * dt, p1.x[k], p1.x[NQ + k] * dt);
            let peak = lo.abs().max(hi.abs());
            if slot == 0 {
                self.body.pitch_peak_rad = self.body.pitch_peak_rad.max(peak);
            } else {
                self.body.roll_peak_rad = self.body.roll_peak_rad.max(peak);
            }
        }
    }

    /// A contact switch of wheel `j` at `t`; `delta_m` is the tyre deflection `z_D - z_j'`.
    pub fn event(
        &mut self,
        t: f64,
        j: usize,
        lift_off: bool,
        delta_m: f64,
        uncertainty_s: f64,
        wp: &WheelParams,
    ) {
        if lift_off {
            self.flight_start[j] = Some((t, uncertainty_s));
        } else if let Some((t0, u0)) = self.flight_start[j].take() {
            self.flights[j].push(Flight {
                t0,
                u0,
                t1: t,
                u1: uncertainty_s,
                closed: true,
            });
        }
        if let Some(e) = self.energy.as_mut() {
            // Tyre spring energy: released when the wheel leaves, taken up when it lands.
            let pe = 0.5 * wp.k_l[j] * delta_m * delta_m;
            e.switch_release_j += if lift_off { pe } else { -pe };
        }
    }

    pub fn finish(mut self, t_max: f64, r_static: &[f64; 4]) -> RunResult {
        let mut spans: [Vec<(f64, f64)>; 4] = Default::default();
        for j in 0..4 {
            if let Some((t0, u0)) = self.flight_start[j].take() {
                self.flights[j].push(Flight {
                    t0,
                    u0,
                    t1: t_max,
                    u1: 0.0,
                    closed: false,
                });
            }
            // A flight of zero length (the wheel lifts and lands at one instant, e.g. a
            // switch located at a road kink that the kink reverses) is no lift-off, and a
            // contact of zero length does not end a flight.
            let mut merged: Vec<Flight> = Vec::new();
            for f in self.flights[j].drain(..) {
                if f.t1 <= f.t0 && f.closed {
                    continue;
                }
                match merged.last_mut() {
                    Some(last) if last.t1 >= f.t0 => {
                        last.t1 = f.t1;
                        last.u1 = f.u1;
                        last.closed = f.closed;
                    }
                    _ => merged.push(f),
                }
            }
            let w = &mut self.wheels[j];
            w.lift_offs = merged.len() as u32;
            w.first_lift_off_s = merged.first().map(|f| f.t0);
            w.t_lc_s = merged.iter().fold(0.0, |acc, f| acc + (f.t1 - f.t0));
            w.longest_flight_s = merged.iter().map(|f| f.t1 - f.t0).fold(0.0, f64::max);
            w.static_load_n = r_static[j];
            w.peak_load_ratio = w.r_max_n / r_static[j];
            for f in &merged {
                self.events.push(ContactEvent {
                    t_s: f.t0,
                    wheel: j,
                    lift_off: true,
                    uncertainty_s: f.u0,
                });
                if f.closed {
                    self.events.push(ContactEvent {
                        t_s: f.t1,
                        wheel: j,
                        lift_off: false,
                        uncertainty_s: f.u1,
                    });
                }
            }
            spans[j] = merged.iter().map(|f| (f.t0, f.t1)).collect();
        }
        self.events
            .sort_by(|a, b| a.t_s.total_cmp(&b.t_s).then(a.wheel.cmp(&b.wheel)));
        self.body.accel_rms_m_per_s2 = (self.accel_sq_integral / t_max).sqrt();
        let t_lc = self.wheels.map(|w| w.t_lc_s);
        let tyre = self.tyre.finish(t_max, &t_lc, &spans);
        for (w, t) in self.wheels.iter_mut().zip(&tyre) {
            w.dynamic_load_coefficient = t.dyn_load_rms_n / w.static_load_n;
        }
        RunResult {
            tyre,
            ride: self.ride.as_ref().map(|r| r.finish(t_max)),
            wheels: self.wheels,
            body: self.body,
            stats: SolverStats::default(),
            energy: self.energy,
            events: self.events,
        }
    }

    /// Integrates the power terms over `[t, t + θ_end τ]` with 8-point Gauss-Legendre on the
    /// dense output.
    #[allow(clippy::too_many_arguments)]
    pub fn energy_segment(
        &mut self,
        tay: &Taylor,
        theta_end: f64,
        vpoly: &[[f64; MAX_NODES]; 4],
        nodes: usize,
        v: &Vehicle,
        wp: &WheelParams,
        s: ContactState,
        ev: &Evaluator<'_>,
        t0: f64,
    ) {
        let _ = v;
        const GL_X: [f64; 4] = [
            0.1834346424956498,
            0.525532409916329,
            0.7966664774136267,
            0.9602898564975363,
        ];
        const GL_W: [f64; 4] = [
            0.362683783378362,
            0.3137066458778873,
            0.2223810344533745,
            0.1012285362903763,
        ];
        let len = theta_end * tay.tau;
        let e = self.energy.as_mut().expect("audit on");
        for (xi, wi) in GL_X.iter().zip(GL_W) {
            for sgn in [-1.0, 1.0] {
                let theta = theta_end * 0.5 * (1.0 + sgn * xi);
                let x = tay.eval(theta);
                let t = t0 + theta * tay.tau;
                let weight = 0.5 * len * wi;
                // Suspension damper dissipation.
                let vr = model::strokes(v, &x[NQ..]);
                for j in 0..4 {
                    e.suspension_dissipation_j += weight * wp.c_t[j] * vr[j] * vr[j];
                }
                // Tyres: with the interpolated input v_j, R = v_j - k z' - c z'_dot.
                let zt = model::tyre_points(v, &x[..NQ]);
                let vt = model::tyre_points(v, &x[NQ..]);
                for j in 0..4 {
                    if !s.touches(j) {
                        continue;
                    }
                    let mut vj = 0.0;
                    for k in (0..nodes).rev() {
                        vj = vj * theta + vpoly[j][k];
                    }
                    let r = vj - (wp.k_l[j] * zt[j] + wp.c_l[j] * vt[j]);
                    let (_, zd_road) = ev.road_at(t, j, None, Side::After);
                    e.road_work_j += weight * r * zd_road;
                    let rel = zd_road - vt[j];
                    e.tyre_dissipation_j += weight * wp.c_l[j] * rel * rel;
                }
            }
        }
    }
}

/// Kinetic and potential energy [J]; tyre springs count only for wheels in contact.
fn mechanical_energy(
    v: &Vehicle,
    x: &[f64; NX],
    s: ContactState,
    z_road: &[f64; 4],
    wp: &WheelParams,
) -> (f64, f64) {
    let m = [v.m_b, v.j_by, v.j_bx, v.m_c1, v.j_c1, v.m_c2, v.j_c2];
    let ke: f64 = (0..NQ).map(|i| 0.5 * m[i] * x[NQ + i] * x[NQ + i]).sum();
    let g = model::G_M_PER_S2;
    let mut pe = g * (v.m_b * x[0] + v.m_c1 * x[3] + v.m_c2 * x[5]);
    let st = model::strokes(v, &x[..NQ]);
    for j in 0..4 {
        pe += 0.5 * wp.k_t[j] * st[j] * st[j];
    }
    let zt = model::tyre_points(v, &x[..NQ]);
    for j in 0..4 {
        if s.touches(j) {
            let d = z_road[j] - zt[j];
            pe += 0.5 * wp.k_l[j] * d * d;
        }
    }
    (ke, pe)
}

/// Minimum and maximum of the cubic Hermite interpolant with values `y0, y1` and scaled
/// slopes `d0, d1` (`dy/dθ`) on `[0, 1]`, ends included.
fn hermite_extrema(y0: f64, d0: f64, y1: f64, d1: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (y0.min(y1), y0.max(y1));
    if d0 * d1 > 0.0 {
        // Same slope sign at both ends: the step has no interior extremum worth resolving.
        return (lo, hi);
    }
    for y in hermite_stationary_values(y0, d0, y1, d1) {
        if y.is_finite() {
            lo = lo.min(y);
            hi = hi.max(y);
        }
    }
    (lo, hi)
}

//! The recorder of a run's metrics: peaks and strokes at points and inside intervals (from
//! cubic Hermite models and, where they could matter, the dense output), flights from the
//! located events, the tyre-load and ride recorders, and the energy audit.

use crate::metrics::{ContactEvent, EnergyAudit, RunResult, SolverStats};
use crate::model::{self, ContactState, NQ, NX, WheelParams};
use crate::ride::{RideRecorder, TyreLoadRecorder};
use crate::road::Side;
use crate::vehicle::Vehicle;

use super::evaluate::Evaluator;
use super::free::Recorded;
use super::hermite::{hermite_extrema, hermite_square_integral, quintic_hermite_extrema};
use super::plant::{Plant, Point, SHAPES, shapes};
use super::taylor::{GL_NODES, GL_WEIGHTS, MAX_NODES, Taylor};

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
    /// Row of `A` for the body's bounce acceleration (the same in every contact state): the
    /// jerk `z_b''' = row · x'`.
    bounce_row: [f64; NX],
    pub body: crate::metrics::BodyMetrics,
    pub energy: Option<EnergyAudit>,
    events: Vec<ContactEvent>,
    flights: [Vec<Flight>; 4],
    pub tyre: TyreLoadRecorder,
    /// Static road reactions `R_Dj,static` [N].
    r_static: [f64; 4],
    /// Smallest road reaction `R_Dj` so far [N] (0 once the wheel has flown).
    r_min_n: [f64; 4],
    ride: Option<RideRecorder>,
    /// The always-in-contact model: `R_Dj = Rbar_j`, never clipped at zero.
    bilateral: bool,
}

impl Recorder {
    /// An empty record; `audit` switches on the energy audit.
    pub fn new(
        audit: bool,
        r_static: [f64; 4],
        ride: Option<RideRecorder>,
        window: Option<(f64, f64, u32)>,
        bilateral: bool,
        bounce_row: [f64; NX],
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
            bounce_row,
            body: Default::default(),
            energy: audit.then(EnergyAudit::default),
            events: Vec::new(),
            flights: Default::default(),
            tyre: TyreLoadRecorder::new(r_static, window),
            r_static,
            r_min_n: [f64::INFINITY; 4],
            ride,
            bilateral,
        }
    }

    /// A value `r` [N] of the road reaction of wheel `j` inside `[t0, t1]` [s].
    #[inline(always)]
    pub fn r_peak(&mut self, j: usize, r: f64, t0: f64, t1: f64) {
        if r > self.wheels[j].r_max_n {
            self.wheels[j].r_max_n = r;
        }
        self.tyre.peak(j, r, t0, t1);
    }

    /// A value `r` [N] of the road reaction of wheel `j`, towards its smallest.
    #[inline(always)]
    fn r_trough(&mut self, j: usize, r: f64) {
        self.r_min_n[j] = self.r_min_n[j].min(r);
    }

    /// The smallest road reaction of wheel `j` so far [N].
    pub fn r_min_n(&self, j: usize) -> f64 {
        self.r_min_n[j]
    }

    /// What is recorded so far, for the bound of a jump over a level stretch; `sign` is the
    /// sign each wheel's `Rbar_j` keeps.
    pub fn recorded(&self, sign: [f64; 4]) -> Recorded {
        let w = &self.wheels;
        Recorded {
            r_max_n: std::array::from_fn(|j| w[j].r_max_n),
            r_min_n: self.r_min_n,
            sign,
            stroke_max_m: std::array::from_fn(|j| w[j].stroke_max_m),
            stroke_min_m: std::array::from_fn(|j| w[j].stroke_min_m),
            accel_peak: self.body.accel_peak_m_per_s2,
            pitch_peak: self.body.pitch_peak_rad,
            roll_peak: self.body.roll_peak_rad,
        }
    }

    /// The interval `[t0, t1]` of a jump over a level stretch, on which no extremum passes
    /// the recorded ones: the integrals of `(R_j - R_j,static)²` [N² s] and of the body's
    /// squared acceleration [m²/s³].
    pub fn free_interval(&mut self, t0: f64, t1: f64, sq_dev: &[f64; 4], accel_sq: f64) {
        self.tyre.interval(t0, t1, sq_dev);
        self.accel_sq_integral += accel_sq;
    }

    /// The metrics at one instant.
    #[inline(always)]
    pub fn point(&mut self, t: f64, p: &Point, s: ContactState, v: &Vehicle) {
        for j in 0..4 {
            if s.touches(j) {
                let r = if self.bilateral {
                    p.rbar[j]
                } else {
                    p.rbar[j].max(0.0)
                };
                self.r_peak(j, r, t, t);
                self.r_trough(j, r);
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

    /// Contributions of the interval `[t0, t1]` (of the step length `tau`, for the ride
    /// recorder's cached filter maps) with end points `p0`, `p1`; `dense` holds the
    /// road reactions over it from the step's dense output where it was built (the wheels in
    /// contact), else they come from cubic Hermite models of the ends.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub fn interval(
        &mut self,
        t0: f64,
        p0: &Point,
        t1: f64,
        tau: f64,
        p1: &Point,
        s: ContactState,
        v: &Vehicle,
        dense: Option<&DenseStep>,
    ) {
        let dt = t1 - t0;
        let mut sq_dev = [0.0; 4];
        for j in 0..4 {
            let rs = self.r_static[j];
            if let Some(d) = dense.and_then(|d| d.loads[j]) {
                sq_dev[j] = d.sq_dev;
                self.r_peak(j, d.max_n, t0, t1);
                self.r_trough(j, d.min_n);
            } else if s.touches(j) {
                // The cubic Hermite of R_Dj - R_Dj,static from its ends' values and rates.
                let clip = |r: f64| if self.bilateral { r } else { r.max(0.0) };
                sq_dev[j] = dt
                    * hermite_square_integral(
                        clip(p0.rbar[j]) - rs,
                        p0.rbar_dot[j] * dt,
                        clip(p1.rbar[j]) - rs,
                        p1.rbar_dot[j] * dt,
                    );
            } else {
                // In flight: R_Dj = 0.
                sq_dev[j] = dt * rs * rs;
                self.r_trough(j, 0.0);
            }
        }
        self.tyre.interval(t0, t1, &sq_dev);
        if let Some(r) = self.ride.as_mut() {
            match dense.and_then(|d| d.ride_rates.as_ref()) {
                Some(mid) => {
                    // The span in parts between exact state rates from the dense output.
                    let part = tau / RIDE_PARTS as f64;
                    let (mut ta, mut dxa) = (t0, p0.dx);
                    for k in 0..RIDE_PARTS {
                        let (tb, dxb) = if k + 1 < RIDE_PARTS {
                            (t0 + dt * (k + 1) as f64 / RIDE_PARTS as f64, mid[k])
                        } else {
                            (t1, p1.dx)
                        };
                        r.interval(ta, tb, part, &dxa, &dxb);
                        (ta, dxa) = (tb, dxb);
                    }
                }
                None => r.interval(t0, t1, tau, &p0.dx, &p1.dx),
            }
        }
        // The body acceleration over the interval, ∫ a² and its peak: from the dense output on
        // spans that start with a transient, else from its cubic Hermite from its values and
        // its rate (the jerk, exact from the state rate: the road acts on the axles only) at
        // the ends.
        let jerk = |dx: &[f64; NX]| {
            let mut acc = 0.0;
            for j in 0..NX {
                acc += self.bounce_row[j] * dx[j];
            }
            acc
        };
        let (lo, hi) = match dense.and_then(|d| d.accel) {
            Some((lo, hi, sq)) => {
                self.accel_sq_integral += sq;
                (lo, hi)
            }
            None => {
                let (a0, a1) = (p0.dx[NQ], p1.dx[NQ]);
                let (d0, d1) = (jerk(&p0.dx) * dt, jerk(&p1.dx) * dt);
                self.accel_sq_integral += dt * hermite_square_integral(a0, d0, a1, d1);
                hermite_extrema(a0, d0, a1, d1)
            }
        };
        self.body.accel_peak_m_per_s2 = self.body.accel_peak_m_per_s2.max(lo.abs()).max(hi.abs());
        // Interior extrema of the strokes and angles from the dense output where it was
        // built, else from quintic Hermite models of the ends (values, rates, accelerations).
        let dense_shapes = dense.and_then(|d| d.shapes);
        let (y0, y1) = (shapes(v, &p0.x[..NQ]), shapes(v, &p1.x[..NQ]));
        let (r0, r1) = (shapes(v, &p0.x[NQ..]), shapes(v, &p1.x[NQ..]));
        let (a0, a1) = (shapes(v, &p0.dx[NQ..]), shapes(v, &p1.dx[NQ..]));
        let dt2 = dt * dt;
        for k in 0..SHAPES {
            let (lo, hi) = match dense_shapes {
                Some(sh) => sh[k],
                None => quintic_hermite_extrema(
                    (y0[k], r0[k] * dt, a0[k] * dt2),
                    (y1[k], r1[k] * dt, a1[k] * dt2),
                ),
            };
            match k {
                0..4 => {
                    let w = &mut self.wheels[k];
                    w.stroke_max_m = w.stroke_max_m.max(hi);
                    w.stroke_min_m = w.stroke_min_m.min(lo);
                }
                4 => self.body.pitch_peak_rad = self.body.pitch_peak_rad.max(-lo).max(hi),
                _ => self.body.roll_peak_rad = self.body.roll_peak_rad.max(-lo).max(hi),
            }
        }
    }

    /// The range each shape output ([`shapes`]) has covered so far: the strokes' smallest and
    /// largest values [m], `±` the peak pitch and roll [rad].
    pub fn shape_range(&self) -> [(f64, f64); SHAPES] {
        let w = &self.wheels;
        let (p, r) = (self.body.pitch_peak_rad, self.body.roll_peak_rad);
        [
            (w[0].stroke_min_m, w[0].stroke_max_m),
            (w[1].stroke_min_m, w[1].stroke_max_m),
            (w[2].stroke_min_m, w[2].stroke_max_m),
            (w[3].stroke_min_m, w[3].stroke_max_m),
            (-p, p),
            (-r, r),
        ]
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

    /// The metrics of the run that ends at `t_max` [s].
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
        let load_range = std::array::from_fn(|j| {
            let lo = self.r_min_n[j];
            let lo = if lo.is_finite() { lo } else { r_static[j] };
            (lo, self.wheels[j].r_max_n)
        });
        let tyre = self.tyre.finish(t_max, &t_lc, &spans, &load_range);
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
        let len = theta_end * tay.tau;
        let e = self.energy.as_mut().expect("audit on");
        for (xi, wi) in GL_NODES.iter().zip(GL_WEIGHTS) {
            let theta = theta_end * 0.5 * (1.0 + xi);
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

/// Whether the cubic Hermite model of `Rbar` could pass the recorded peak, or the recorded
/// trough, inside the step: the step then needs its dense output for its tyre loads.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn extremum_possible(
    rec: &Recorder,
    s: ContactState,
    p0: &Point,
    p1: &Point,
    d0: &[f64; 4],
    tau: f64,
    (t0, t1): (f64, f64),
) -> bool {
    (0..4).any(|j| {
        let bulge = 0.25 * tau * (d0[j] - p1.rbar_dot[j]);
        s.touches(j)
            && ((d0[j] > 0.0 && p1.rbar_dot[j] < 0.0 && {
                let est = p0.rbar[j].max(p1.rbar[j]) + bulge;
                let ss = rec.tyre.ss_peak_in(j, t0, t1).unwrap_or(f64::INFINITY);
                est > rec.wheels[j].r_max_n.min(ss)
            }) || (d0[j] < 0.0
                && p1.rbar_dot[j] > 0.0
                && p0.rbar[j].min(p1.rbar[j]) + bulge < rec.r_min_n(j)))
    })
}

/// The road reaction of one wheel over a span of a step, from the step's dense output.
#[derive(Debug, Clone, Copy)]
pub(crate) struct DenseLoad {
    /// Smallest `R_Dj` over the span [N].
    pub min_n: f64,
    /// Largest `R_Dj` over the span [N].
    pub max_n: f64,
    /// `∫ (R_Dj - R_Dj,static)² dt` over the span [N² s].
    pub sq_dev: f64,
}

/// The parts a span that starts with a transient is cut into for the ride metrics' filter.
pub(crate) const RIDE_PARTS: usize = 4;

/// What the dense output of a step says over a span of it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct DenseStep {
    /// The road reactions of the wheels in contact (`None` for those in flight).
    pub loads: [Option<DenseLoad>; 4],
    /// Smallest and largest value of each shape output ([`shapes`]) over the span: the
    /// strokes [m], the pitch and the roll [rad]; `None` where the quintic Hermite of the
    /// ends serves (a span without a fresh transient).
    pub shapes: Option<[(f64, f64); SHAPES]>,
    /// The body's vertical acceleration over the span on the same spans as `shapes`: its
    /// smallest and largest value [m/s²] and `∫ a² dt` [m²/s³]; `None` where the cubic Hermite
    /// of its values and jerks at the ends serves.
    pub accel: Option<(f64, f64, f64)>,
    /// The state rate `x'` at `θ_end k / RIDE_PARTS`, `k = 1 .. RIDE_PARTS - 1`, on the same
    /// spans when the ride metrics are recorded: their weighting filter then takes the span
    /// in `RIDE_PARTS` parts, each a cubic Hermite of the acceleration from exact ends.
    pub ride_rates: Option<[[f64; NX]; RIDE_PARTS - 1]>,
}

/// The road reactions over `[0, θ_end]` of the step expanded in `tay`, for the wheels in
/// contact (`None` for those in flight), and with `transient` (the recorder, on spans that
/// start with a fast transient at a switch or a kink, which the Hermites of the ends miss)
/// the strokes, angles, body acceleration and ride filter's state rates ([`DenseStep`]):
/// extrema by [`Poly::extrema`](super::taylor::Poly),
/// `∫ (R - R_static)² dt` by 8-point Gauss-Legendre on the same samples (`R` is smooth over the
/// step: exact to about `(|λ| τ / 2)^16 / 16!` of its fastest mode). `R = max(Rbar, 0)`, or
/// `Rbar` in the always-in-contact model (`bilateral`).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn dense_loads(
    plant: &Plant,
    tay: &Taylor,
    s: ContactState,
    theta_end: f64,
    vpoly: &[[f64; MAX_NODES]; 4],
    nodes: usize,
    bilateral: bool,
    transient: Option<&Recorder>,
) -> DenseStep {
    let shape_range = transient.map(Recorder::shape_range);
    let ride = transient.is_some_and(|rec| rec.ride.is_some());
    let loads = std::array::from_fn(|j| {
        if !s.touches(j) {
            return None;
        }
        let clip = |r: f64| if bilateral { r } else { r.max(0.0) };
        let rs = plant.r_static[j];
        let mut p = plant.rbar_poly(tay, j, &vpoly[j][..nodes]);
        // Terms below 1e-12 static loads on [0, 1] change no value that is recorded.
        p.trim(1e-12 * rs);
        let ((lo, hi), at_nodes) = p.extrema(theta_end);
        let mut sq = 0.0;
        for (r, w) in at_nodes.iter().zip(GL_WEIGHTS) {
            let d = clip(*r) - rs;
            sq += w * d * d;
        }
        Some(DenseLoad {
            min_n: clip(lo),
            max_n: clip(hi),
            sq_dev: 0.5 * theta_end * tay.tau * sq,
        })
    });
    let shapes = shape_range.map(|range| {
        std::array::from_fn(|k| {
            let mut p = plant.shape_poly(tay, k);
            // Terms below 1e-13 m (or rad) on [0, 1] change no recorded value.
            p.trim(1e-13);
            // Off `[c_0 - Σ|c_n|, c_0 + Σ|c_n|]` (`θ <= 1`) within the covered range, the span
            // cannot extend it: its start (recorded already) stands for it.
            let (lo, hi) = range[k];
            let swing: f64 = p.c[1..p.len].iter().map(|c| c.abs()).sum();
            if p.c[0] - swing >= lo && p.c[0] + swing <= hi {
                (p.c[0], p.c[0])
            } else {
                p.extrema(theta_end).0
            }
        })
    });
    // The body's acceleration is a fixed row of the state plus gravity (the road acts on
    // the axles only): `Taylor::scalar` gives `extra - Σ w x`, so the row is negated.
    let accel = shape_range.map(|_| {
        let sys = plant.system(s);
        let w: [(usize, f64); NX] = std::array::from_fn(|i| (i, -sys.a[NQ][i]));
        let mut p = tay.scalar(&w, &[sys.g[NQ]]);
        // Terms below 1e-12 m/s² on [0, 1] change no recorded value.
        p.trim(1e-12);
        let ((lo, hi), at_nodes) = p.extrema(theta_end);
        let sq: f64 = at_nodes
            .iter()
            .zip(GL_WEIGHTS)
            .map(|(a, w)| w * a * a)
            .sum();
        (lo, hi, 0.5 * theta_end * tay.tau * sq)
    });
    let ride_rates = ride.then(|| {
        std::array::from_fn(|k| tay.eval_rate(theta_end * (k + 1) as f64 / RIDE_PARTS as f64))
    });
    DenseStep {
        loads,
        shapes,
        accel,
        ride_rates,
    }
}

/// Kinetic and potential energy [J]; tyre springs count only for wheels in contact.
pub(crate) fn mechanical_energy(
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

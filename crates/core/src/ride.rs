//! Ride and road-holding metrics accumulated over a run: ISO 2631-1 `Wk`-weighted RMS
//! acceleration, VDV and crest factor of the body at its centre of mass and at a seat point,
//! the dynamic tyre load per wheel, and the same over a steady-state window of whole road
//! cycles.
//!
//! Integrals of the weighted accelerations over a solver interval use Simpson's rule on the
//! interval's ends and midpoint, the filter state at the midpoint propagated exactly (see
//! [`crate::comfort`]). The tyre loads' integrals and extrema per interval come from the
//! solver's recorder (from the step's dense output where it is built).

use crate::comfort::{self, NW, StepMap, WkFilter};
use crate::model::{NQ, NX};

/// What the ride metrics need besides the run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RideSettings {
    /// Seat point on the body, ahead of the centre of mass [m].
    pub seat_x_m: f64,
    /// Seat point on the body, to the left of the centre of mass [m].
    pub seat_y_m: f64,
    /// Steady-state window `[t0, t1]` [s] of whole road cycles, and how many cycles it holds;
    /// `None` for no steady-state metrics (non-periodic roads).
    pub window: Option<(f64, f64, u32)>,
}

/// Ride results of one run.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RideMetrics {
    /// `Wk`-weighted RMS vertical acceleration at the centre of mass [m/s^2].
    pub wk_rms_cog_m_per_s2: f64,
    /// `Wk`-weighted RMS vertical acceleration at the seat point [m/s^2].
    pub wk_rms_seat_m_per_s2: f64,
    /// Vibration dose value at the centre of mass `(∫ a_w^4 dt)^(1/4)` [m/s^1.75].
    pub vdv_cog_m_per_s1_75: f64,
    /// Vibration dose value at the seat point [m/s^1.75].
    pub vdv_seat_m_per_s1_75: f64,
    /// Crest factor at the centre of mass, peak over RMS of `a_w` [-].
    pub crest_factor_cog: f64,
    /// Crest factor at the seat point [-].
    pub crest_factor_seat: f64,
    /// Steady state: `Wk` RMS at the centre of mass over the window [m/s^2].
    pub ss_wk_rms_cog_m_per_s2: Option<f64>,
    /// Steady state: `Wk` RMS at the seat over the window [m/s^2].
    pub ss_wk_rms_seat_m_per_s2: Option<f64>,
}

/// Per-wheel dynamic tyre load `R_Dj - R_Dj,static` statistics.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TyreLoadMetrics {
    /// RMS of the dynamic tyre load over the run [N].
    pub dyn_load_rms_n: f64,
    /// Smallest dynamic load [N] (`-R_static` while airborne; in the always-in-contact model
    /// `Rbar - R_static`, which may be below `-R_static`).
    pub dyn_load_min_n: f64,
    /// Largest dynamic load [N].
    pub dyn_load_max_n: f64,
    /// Fraction of `[0, t_max]` in contact (`Rbar_j >= 0`) [-].
    pub contact_fraction: f64,
    /// Steady state: RMS dynamic load over the window [N].
    pub ss_dyn_load_rms_n: Option<f64>,
    /// Steady state: peak road reaction `max R_Dj` over the window [N] (on a sine road the
    /// peak of the whole run comes from the road's start kink).
    pub ss_r_max_n: Option<f64>,
    /// Steady state: loss-of-contact time per road cycle in the window [s].
    pub ss_t_lc_per_cycle_s: Option<f64>,
}

/// A filter with its integrals.
#[derive(Debug, Clone)]
struct Channel {
    w: [f64; NW],
    sq: f64,
    quad: f64,
    peak: f64,
    ss_sq: f64,
}

impl Channel {
    fn new() -> Self {
        Self {
            w: [0.0; NW],
            sq: 0.0,
            quad: 0.0,
            peak: 0.0,
            ss_sq: 0.0,
        }
    }
}

/// Accumulates ride metrics interval by interval.
#[derive(Debug, Clone)]
pub(crate) struct RideRecorder {
    settings: RideSettings,
    filter: WkFilter,
    full: (f64, StepMap, StepMap),
    /// Body rows of `A` (z_B'', phi_B'', psi_B''), to get jerks from state rates.
    body_rows: [[f64; NX]; 3],
    cog: Channel,
    seat: Channel,
}

/// The largest `|y|` over an interval from `y` at its start, middle and end: the three values
/// and, where the parabola through them turns inside the interval, its vertex. The vertex is
/// `O(h³)` from the true turn where the samples alone are `O(h²)` (over an 8 ms step of a 6 Hz
/// weighted acceleration, a few 1e-4 against 3e-3 of its amplitude).
fn interval_peak(y0: f64, ym: f64, y1: f64) -> f64 {
    let mut peak = y0.abs().max(ym.abs()).max(y1.abs());
    // p(θ) = y0 + b θ + c θ² through θ = 0, 1/2, 1.
    let c = 2.0 * (y0 - 2.0 * ym + y1);
    let b = -3.0 * y0 + 4.0 * ym - y1;
    if c != 0.0 {
        let theta = -b / (2.0 * c);
        if theta > 0.0 && theta < 1.0 {
            peak = peak.max((y0 - b * b / (4.0 * c)).abs());
        }
    }
    peak
}

impl RideRecorder {
    pub fn new(settings: RideSettings, h: f64, body_rows: [[f64; NX]; 3]) -> Self {
        let filter = WkFilter::wk();
        let full = (h, StepMap::new(&filter, h), StepMap::new(&filter, 0.5 * h));
        Self {
            settings,
            filter,
            full,
            body_rows,
            cog: Channel::new(),
            seat: Channel::new(),
        }
    }

    /// Body vertical accelerations at the centre of mass and the seat, and their rates, from a
    /// state rate `dx`.
    fn accel_and_jerk(&self, dx: &[f64; NX]) -> ([f64; 2], [f64; 2]) {
        let jerk: [f64; 3] = std::array::from_fn(|k| {
            let mut acc = 0.0;
            for j in 0..NX {
                acc += self.body_rows[k][j] * dx[j];
            }
            acc
        });
        let (x, y) = (self.settings.seat_x_m, self.settings.seat_y_m);
        let a = [dx[NQ], dx[NQ] + x * dx[NQ + 1] + y * dx[NQ + 2]];
        let j = [jerk[0], jerk[0] + x * jerk[1] + y * jerk[2]];
        (a, j)
    }

    /// One interval `[t0, t1]` of length `tau` (`t1 - t0` up to rounding) with state rates
    /// at its ends.
    #[inline(always)]
    pub fn interval(&mut self, t0: f64, t1: f64, tau: f64, dx0: &[f64; NX], dx1: &[f64; NX]) {
        if tau <= 0.0 {
            return;
        }
        let (a0, j0) = self.accel_and_jerk(dx0);
        let (a1, j1) = self.accel_and_jerk(dx1);
        let in_window = self
            .settings
            .window
            .is_some_and(|(w0, w1, _)| t0 >= w0 && t1 <= w1);
        let full = tau == self.full.0;
        for (k, ch) in [&mut self.cog, &mut self.seat].into_iter().enumerate() {
            let p = comfort::hermite_coefficients(a0[k], j0[k], a1[k], j1[k], tau);
            let ph = comfort::first_half(&p);
            let am = p[0] + 0.5 * (p[1] + 0.5 * (p[2] + 0.5 * p[3]));
            let (wm, w1) = if full {
                (self.full.2.apply(&ch.w, &ph), self.full.1.apply(&ch.w, &p))
            } else {
                (
                    comfort::propagate_taylor(&self.filter, &ch.w, &ph, 0.5 * tau),
                    comfort::propagate_taylor(&self.filter, &ch.w, &p, tau),
                )
            };
            let y0 = self.filter.output(&ch.w, a0[k]);
            let ym = self.filter.output(&wm, am);
            let y1 = self.filter.output(&w1, a1[k]);
            let simpson = |f: fn(f64) -> f64| tau / 6.0 * (f(y0) + 4.0 * f(ym) + f(y1));
            let sq = simpson(|y| y * y);
            ch.sq += sq;
            ch.quad += simpson(|y| (y * y) * (y * y));
            ch.peak = ch.peak.max(interval_peak(y0, ym, y1));
            if in_window {
                ch.ss_sq += sq;
            }
            ch.w = w1;
        }
    }

    pub fn finish(&self, t_max: f64) -> RideMetrics {
        let rms = |c: &Channel| (c.sq / t_max).sqrt();
        let crest = |c: &Channel| if c.sq > 0.0 { c.peak / rms(c) } else { 0.0 };
        let ss = |c: &Channel| {
            self.settings
                .window
                .map(|(w0, w1, _)| (c.ss_sq / (w1 - w0)).sqrt())
        };
        RideMetrics {
            wk_rms_cog_m_per_s2: rms(&self.cog),
            wk_rms_seat_m_per_s2: rms(&self.seat),
            vdv_cog_m_per_s1_75: self.cog.quad.powf(0.25),
            vdv_seat_m_per_s1_75: self.seat.quad.powf(0.25),
            crest_factor_cog: crest(&self.cog),
            crest_factor_seat: crest(&self.seat),
            ss_wk_rms_cog_m_per_s2: ss(&self.cog),
            ss_wk_rms_seat_m_per_s2: ss(&self.seat),
        }
    }
}

/// Dynamic tyre load statistics of the four wheels, accumulated interval by interval from the
/// integrals and extrema that the solver's recorder finds for each interval.
#[derive(Debug, Clone)]
pub(crate) struct TyreLoadRecorder {
    r_static: [f64; 4],
    window: Option<(f64, f64, u32)>,
    /// Peak reaction inside the window [N].
    ss_max: [f64; 4],
    /// `∫ (R_Dj - R_Dj,static)² dt` over the run [N² s].
    sq: [f64; 4],
    /// The same over the window [N² s].
    ss_sq: [f64; 4],
}

impl TyreLoadRecorder {
    pub fn new(r_static: [f64; 4], window: Option<(f64, f64, u32)>) -> Self {
        Self {
            r_static,
            window,
            ss_max: [f64::NEG_INFINITY; 4],
            sq: [0.0; 4],
            ss_sq: [0.0; 4],
        }
    }

    /// Whether `[t0, t1]` lies in the steady-state window.
    fn in_window(&self, t0: f64, t1: f64) -> bool {
        self.window.is_some_and(|(w0, w1, _)| t0 >= w0 && t1 <= w1)
    }

    /// A value `r` [N] of the road reaction of wheel `j` inside `[t0, t1]`: counts towards
    /// the steady-state peak when the interval lies in the window.
    #[inline(always)]
    pub fn peak(&mut self, j: usize, r: f64, t0: f64, t1: f64) {
        if self.in_window(t0, t1) && r > self.ss_max[j] {
            self.ss_max[j] = r;
        }
    }

    /// The steady-state peak so far [N] when `[t0, t1]` lies in the window, else `None`.
    pub fn ss_peak_in(&self, j: usize, t0: f64, t1: f64) -> Option<f64> {
        self.in_window(t0, t1).then_some(self.ss_max[j])
    }

    /// One interval `[t0, t1]` with `sq_dev[j] = ∫ (R_Dj - R_Dj,static)² dt` [N² s] over it.
    #[inline(always)]
    pub fn interval(&mut self, t0: f64, t1: f64, sq_dev: &[f64; 4]) {
        let in_window = self.in_window(t0, t1);
        for j in 0..4 {
            self.sq[j] += sq_dev[j];
            if in_window {
                self.ss_sq[j] += sq_dev[j];
            }
        }
    }

    /// Results; `flights[j]` are the wheel's flight intervals and `load_range[j]` the
    /// smallest and largest road reaction `R_Dj` [N] over the run.
    pub fn finish(
        &self,
        t_max: f64,
        t_lc: &[f64; 4],
        flights: &[Vec<(f64, f64)>; 4],
        load_range: &[(f64, f64); 4],
    ) -> [TyreLoadMetrics; 4] {
        std::array::from_fn(|j| {
            let ss_t_lc = self.window.map(|(w0, w1, cycles)| {
                let inside = flights[j]
                    .iter()
                    .fold(0.0, |acc, &(a, b)| acc + (b.min(w1) - a.max(w0)).max(0.0));
                inside / f64::from(cycles.max(1))
            });
            TyreLoadMetrics {
                dyn_load_rms_n: (self.sq[j] / t_max).sqrt(),
                dyn_load_min_n: load_range[j].0 - self.r_static[j],
                dyn_load_max_n: load_range[j].1 - self.r_static[j],
                contact_fraction: 1.0 - t_lc[j] / t_max,
                ss_dyn_load_rms_n: self
                    .window
                    .map(|(w0, w1, _)| (self.ss_sq[j] / (w1 - w0)).sqrt()),
                ss_r_max_n: self.window.map(|_| {
                    if self.ss_max[j].is_finite() {
                        self.ss_max[j]
                    } else {
                        0.0
                    }
                }),
                ss_t_lc_per_cycle_s: ss_t_lc,
            }
        })
    }
}

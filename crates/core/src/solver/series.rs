//! Time series of one run sampled at a fixed step from the solver's dense output.

use crate::model::{self, ContactState, NQ, NX, WheelParams};
use crate::vehicle::Vehicle;

use super::plant::Point;
use super::taylor::{MAX_NODES, Taylor};

/// Samples of one run at `t = k dt_s`, `k = 0, 1, ...` up to `t_max`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TimeSeries {
    /// Sampling step [s].
    pub dt_s: f64,
    /// Sample times [s].
    pub t_s: Vec<f64>,
    /// Coordinates `q` per sample (order of [`model::COORDINATES`]) [m, rad].
    pub q: Vec<[f64; NQ]>,
    /// Rates `q'` [m/s, rad/s].
    pub qd: Vec<[f64; NQ]>,
    /// Accelerations `q''` [m/s^2, rad/s^2].
    pub qdd: Vec<[f64; NQ]>,
    /// Tyre test quantities `Rbar_j` [N].
    pub rbar_n: Vec<[f64; 4]>,
    /// Road reactions `R_Dj = s_j Rbar_j` [N].
    pub r_d_n: Vec<[f64; 4]>,
    /// Suspension forces `F_Tj` [N].
    pub f_t_n: Vec<[f64; 4]>,
    /// Contact states `s_j` (1 = in contact).
    pub s: Vec<[u8; 4]>,
    next_k: u64,
    t_max_s: f64,
}

impl TimeSeries {
    pub(crate) fn new(dt_s: f64, t_max_s: f64) -> Self {
        Self {
            dt_s,
            t_max_s,
            ..Self::default()
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    fn record(
        &mut self,
        t: f64,
        x: &[f64; NX],
        dx: &[f64; NX],
        rbar: [f64; 4],
        s: ContactState,
        v: &Vehicle,
    ) {
        let mut q = [0.0; NQ];
        let mut qd = [0.0; NQ];
        let mut qdd = [0.0; NQ];
        q.copy_from_slice(&x[..NQ]);
        qd.copy_from_slice(&x[NQ..]);
        qdd.copy_from_slice(&dx[NQ..]);
        self.t_s.push(t);
        self.q.push(q);
        self.qd.push(qd);
        self.qdd.push(qdd);
        self.rbar_n.push(rbar);
        self.r_d_n.push(std::array::from_fn(|j| s.s(j) * rbar[j]));
        self.f_t_n.push(model::suspension_forces(v, &q, &qd));
        self.s.push(std::array::from_fn(|j| s.touches(j) as u8));
        self.next_k += 1;
    }

    pub(crate) fn push(
        &mut self,
        t: f64,
        p: &Point,
        s: ContactState,
        v: &Vehicle,
        _wp: &WheelParams,
    ) {
        self.record(t, &p.x, &p.dx, p.rbar, s, v);
    }

    /// Records the point `p` at `t` again when the last sample is at `t`: the run's first
    /// sample is taken before the switches that a road begun before the run makes at once
    /// (`R_Dj` negative with `s_j = 1`); like the samples of [`TimeSeries::fill`] at a switch,
    /// it then holds the state after them.
    pub(crate) fn restate(&mut self, t: f64, p: &Point, s: ContactState, v: &Vehicle) {
        if self.t_s.last() != Some(&t) {
            return;
        }
        self.t_s.pop();
        self.q.pop();
        self.qd.pop();
        self.qdd.pop();
        self.rbar_n.pop();
        self.r_d_n.pop();
        self.f_t_n.pop();
        self.s.pop();
        self.next_k -= 1;
        self.record(t, &p.x, &p.dx, p.rbar, s, v);
    }

    /// Samples due in `(t0, t1)` from the dense output of a step that starts at `t0` and has
    /// length `tau`, and at `t1` itself when the run ends there. A sample at a step's end is
    /// left to the next step, which starts there: at a kink of the road or a contact switch the
    /// sample then holds the state after it, as the road height `z_d` of its row does (the
    /// road is read on its after side), so one row never mixes the two sides.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn fill(
        &mut self,
        t0: f64,
        tau: f64,
        t1: f64,
        tay: &Taylor,
        s: ContactState,
        v: &Vehicle,
        wp: &WheelParams,
        vpoly: &[[f64; MAX_NODES]; 4],
        nodes: usize,
    ) {
        let ends_run = t1 >= self.t_max_s * (1.0 - 1e-12);
        loop {
            let t = self.next_k as f64 * self.dt_s;
            if t > t1 || (t == t1 && !ends_run) || t > self.t_max_s * (1.0 + 1e-12) {
                break;
            }
            let theta = ((t - t0) / tau).clamp(0.0, 1.0);
            let x = tay.eval(theta);
            let dx = tay.eval_rate(theta);
            let b = v.b;
            let zt = model::tyre_points(v, &x[..NQ]);
            let vt = model::tyre_points(v, &x[NQ..]);
            let _ = b;
            let rbar: [f64; 4] = std::array::from_fn(|j| {
                let mut vj = 0.0;
                for k in (0..nodes).rev() {
                    vj = vj * theta + vpoly[j][k];
                }
                vj - (wp.k_l[j] * zt[j] + wp.c_l[j] * vt[j])
            });
            self.record(t, &x, &dx, rbar, s, v);
        }
    }
}

//! The free response on level road. Where every wheel rolls on a level stretch (constant
//! height, zero slope) and stays in contact, the model is linear with a constant input, and
//! its solution is the equilibrium plus a sum of decaying modes,
//! `x(t) = x_eq + Σ_k v_k z_k e^(λ_k t)` (the eigenvalues `λ_k` and eigenvectors `v_k` of
//! the in-contact state matrix `A`). Every recorded quantity `y = r · x + const` (the tyre
//! test forces, the strokes, the body's acceleration, pitch and roll) then stays within
//! `Σ_k |r · v_k| |z_k| e^(Re λ_k t)` of its equilibrium value.
//!
//! [`FreeModes::plan`] uses that bound to prove that nothing recorded can change on the rest
//! of the run: no wheel switches, and no peak, trough, stroke or angle passes the one
//! recorded so far (to within 1e-12 of its scale). The run then jumps to `t_max` in one step
//! ([`FreeModes::jump`]): the state from the modes, and the integrals of the squared tyre
//! load deviations and body acceleration as exact sums over pairs of modes. Where the bound
//! does not hold yet, it says how long the modes must decay first. The run loop jumps only
//! over the last stretch (past the last road kink), so the trajectory after a jump is never
//! used: `T_LC` and the events are those of stepping through, bit for bit.

use faer::{Mat, c64};

use crate::model::{LinearSystem, NQ, NX, strokes};
use crate::vehicle::Vehicle;

use super::plant::Plant;

/// The outputs bounded over a jump: `Rbar_j` (0-3), strokes (4-7), the body's bounce
/// acceleration (8), pitch (9) and roll (10).
const NOUT: usize = 11;
const RBAR: usize = 0;
const STROKE: usize = 4;
const ACCEL: usize = 8;
const PITCH: usize = 9;
const ROLL: usize = 10;

/// Largest accepted condition number `|V| |V^-1|` of the eigenvector matrix: the modal sums
/// are then exact to about `1e-8` of their terms, which the bound's margin covers.
const MAX_CONDITION: f64 = 1e8;

/// Relative margin on the modal bound (covers the rounding of the decomposition).
const BOUND_MARGIN: f64 = 1e-6;

/// The modes of the in-contact vehicle and the recorded outputs' shares in them.
pub(crate) struct FreeModes {
    lambda: [c64; NX],
    /// Eigenvectors as columns: `v[i][k]` is component `i` of `v_k`.
    v: [[c64; NX]; NX],
    /// `V^-1`, scaled by `1 / λ_k` per row: `z = vinv_l · ẋ` (as `x - x_eq = A^-1 ẋ`).
    vinv_l: [[c64; NX]; NX],
    /// `w[o][k] = r_o · v_k`.
    w: [[c64; NX]; NOUT],
    /// The slowest decay rate `min_k -Re λ_k` [1/s].
    slowest_per_s: f64,
}

/// What the recorder holds so far, against which a stretch is checked.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Recorded {
    /// Per wheel: the largest and smallest road reaction [N].
    pub r_max_n: [f64; 4],
    pub r_min_n: [f64; 4],
    /// Per wheel: the sign that `Rbar_j` must keep (`1` in contact, `-1` below zero in the
    /// always-in-contact model).
    pub sign: [f64; 4],
    /// Per wheel: the largest and smallest stroke [m].
    pub stroke_max_m: [f64; 4],
    pub stroke_min_m: [f64; 4],
    /// The body's peak `|acceleration|` [m/s²], `|pitch|` and `|roll|` [rad].
    pub accel_peak: f64,
    pub pitch_peak: f64,
    pub roll_peak: f64,
}

/// The outcome of [`FreeModes::plan`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Plan {
    /// The rest of the stretch can be jumped now.
    Jump,
    /// Not before the modes have decayed for this long [s].
    Wait(f64),
    /// Not now, whatever the decay: an equilibrium value lies outside what was recorded
    /// (the response has yet to reach it; the recorded range may grow to include it).
    NotYet,
}

/// The modes of a solver's vehicle, decomposed on first use (a run that never reaches a
/// level stretch does not pay for the decomposition).
#[derive(Default)]
pub(crate) struct FreeSlot(Option<Option<FreeModes>>);

impl FreeSlot {
    /// The modes of `plant` (the vehicle the slot's solver was made for), or `None` when the
    /// free response cannot be bounded for it.
    pub fn get(&mut self, plant: &Plant) -> Option<&FreeModes> {
        self.0.get_or_insert_with(|| FreeModes::new(plant)).as_ref()
    }
}

/// The state's modal form at the start of a stretch.
pub(crate) struct Start {
    z: [c64; NX],
    /// `y_eq`, the equilibrium value of every output.
    eq: [f64; NOUT],
    /// `|w_ok z_k|`.
    size: [[f64; NX]; NOUT],
}

/// The results of a jump over `dt` seconds.
pub(crate) struct Jump {
    /// The state at the end.
    pub x: [f64; NX],
    /// `∫ (R_j - R_j,static)² dt` [N² s].
    pub sq_dev: [f64; 4],
    /// `∫ a² dt` of the body's bounce acceleration [m²/s³].
    pub accel_sq: f64,
}

impl FreeModes {
    /// The modes of the in-contact state of `plant`; `None` when `A` is not stable or its
    /// eigenvectors are too ill-conditioned for the bound (the run then steps through).
    pub fn new(plant: &Plant) -> Option<Self> {
        let sys: &LinearSystem = plant.system(crate::model::ContactState::ALL);
        let a = Mat::from_fn(NX, NX, |i, j| sys.a[i][j]);
        let eig = a.eigen().ok()?;
        let (s, u) = (eig.S().column_vector(), eig.U());
        let lambda: [c64; NX] = std::array::from_fn(|k| s[k]);
        let stable = |l: &c64| l.re < 0.0 && l.im.is_finite();
        if !lambda.iter().all(stable) {
            return None;
        }
        let v: [[c64; NX]; NX] = std::array::from_fn(|i| std::array::from_fn(|k| u[(i, k)]));
        let vinv = invert(&v)?;
        let norm = |m: &[[c64; NX]; NX]| {
            m.iter()
                .map(|r| r.iter().map(|c| c.norm()).sum::<f64>())
                .fold(0.0, f64::max)
        };
        let condition = norm(&v) * norm(&vinv);
        if condition.is_nan() || condition > MAX_CONDITION {
            return None;
        }
        let vinv_l = std::array::from_fn(|k| std::array::from_fn(|i| vinv[k][i] / lambda[k]));
        let rows = output_rows(plant, &sys.a[NQ]);
        let w = std::array::from_fn(|o| {
            std::array::from_fn(|k| (0..NX).map(|i| v[i][k] * rows[o][i]).sum::<c64>())
        });
        let slowest_per_s = lambda.iter().map(|l| -l.re).fold(f64::INFINITY, f64::min);
        Some(Self {
            lambda,
            v,
            vinv_l,
            w,
            slowest_per_s,
        })
    }

    /// The modal form of the state `x` with rate `dx` (in contact, on level road) whose
    /// outputs are `now` (`Rbar`, strokes, acceleration, pitch, roll).
    pub fn start(&self, dx: &[f64; NX], now: &[f64; NOUT]) -> Start {
        let z: [c64; NX] =
            std::array::from_fn(|k| (0..NX).map(|i| self.vinv_l[k][i] * dx[i]).sum::<c64>());
        let mut eq = [0.0; NOUT];
        let mut size = [[0.0; NX]; NOUT];
        for o in 0..NOUT {
            let mut dev = c64::new(0.0, 0.0);
            for k in 0..NX {
                let a = self.w[o][k] * z[k];
                dev += a;
                size[o][k] = a.norm();
            }
            eq[o] = now[o] - dev.re;
        }
        Start { z, eq, size }
    }

    /// The outputs of a point, in the order of the bound.
    pub fn outputs(v: &Vehicle, x: &[f64; NX], rbar: &[f64; 4], accel: f64) -> [f64; NOUT] {
        let st = strokes(v, &x[..NQ]);
        let mut y = [0.0; NOUT];
        y[RBAR..RBAR + 4].copy_from_slice(rbar);
        y[STROKE..STROKE + 4].copy_from_slice(&st);
        y[ACCEL] = accel;
        y[PITCH] = x[1];
        y[ROLL] = x[2];
        y
    }

    /// Whether the rest of the stretch from `start` can be jumped now, given what is
    /// `rec`orded and the static loads `r_static` (for the tolerances).
    pub fn plan(&self, start: &Start, rec: &Recorded, r_static: &[f64; 4]) -> Plan {
        // The room each output has before it would change a recorded value, plus a
        // tolerance far below every metric's accuracy.
        let mut room = [0.0; NOUT];
        for j in 0..4 {
            let y = start.eq[RBAR + j];
            let (peak, trough) = (rec.r_max_n[j] - y, y - rec.r_min_n[j]);
            // No switch: `Rbar_j` keeps its sign, strictly.
            let switch = rec.sign[j] * y * (1.0 - 1e-9);
            room[RBAR + j] = (peak.min(trough) + 1e-12 * r_static[j]).min(switch);
            let s = start.eq[STROKE + j];
            room[STROKE + j] = (rec.stroke_max_m[j] - s).min(s - rec.stroke_min_m[j]) + 1e-12;
        }
        room[ACCEL] = rec.accel_peak - start.eq[ACCEL].abs() + 1e-11;
        room[PITCH] = rec.pitch_peak - start.eq[PITCH].abs() + 1e-12;
        room[ROLL] = rec.roll_peak - start.eq[ROLL].abs() + 1e-12;
        if !room.iter().all(|r| *r > 0.0) {
            return Plan::NotYet;
        }
        let fits = |delay: f64| {
            let decay: [f64; NX] = std::array::from_fn(|k| (self.lambda[k].re * delay).exp());
            (0..NOUT).all(|o| {
                let b: f64 = (0..NX).map(|k| start.size[o][k] * decay[k]).sum();
                b * (1.0 + BOUND_MARGIN) <= room[o]
            })
        };
        if fits(0.0) {
            return Plan::Jump;
        }
        // Every mode decays at least at the slowest rate: past `hi` the bound fits.
        let hi = (0..NOUT)
            .map(|o| {
                let b: f64 = start.size[o].iter().sum::<f64>() * (1.0 + BOUND_MARGIN);
                (b / room[o]).ln().max(0.0) / self.slowest_per_s
            })
            .fold(0.0, f64::max);
        if !hi.is_finite() {
            return Plan::NotYet;
        }
        let (mut lo, mut hi) = (0.0, hi * (1.0 + 1e-9));
        for _ in 0..16 {
            let mid = 0.5 * (lo + hi);
            if fits(mid) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        Plan::Wait(hi)
    }

    /// The state `dt` seconds after `x` (modal form `start`) and the integrals over the jump;
    /// `r_static` are the static loads.
    pub fn jump(&self, start: &Start, x: &[f64; NX], dt: f64, r_static: &[f64; 4]) -> Jump {
        let z = &start.z;
        // x(dt) = x + Re Σ v_k z_k (e^(λ_k dt) - 1).
        let change: [c64; NX] = std::array::from_fn(|k| z[k] * expm1(self.lambda[k] * dt));
        let x_end: [f64; NX] = std::array::from_fn(|i| {
            x[i] + (0..NX).map(|k| self.v[i][k] * change[k]).sum::<c64>().re
        });
        // ∫ e^(λ_k t) dt and ∫ e^((λ_k + λ_l) t) dt over [0, dt].
        let e1: [c64; NX] = std::array::from_fn(|k| integral_of_exp(self.lambda[k], dt));
        let mut e2 = [[c64::new(0.0, 0.0); NX]; NX];
        for k in 0..NX {
            for l in k..NX {
                let v = integral_of_exp(self.lambda[k] + self.lambda[l], dt);
                e2[k][l] = v;
                e2[l][k] = v;
            }
        }
        // ∫ (d + y(t))² = d² dt + 2 d ∫ y + ∫ y², y = Σ a_k e^(λ_k t), a_k = w_k z_k.
        let square = |o: usize, d: f64| {
            let a: [c64; NX] = std::array::from_fn(|k| self.w[o][k] * z[k]);
            let lin: c64 = (0..NX).map(|k| a[k] * e1[k]).sum();
            let mut quad = c64::new(0.0, 0.0);
            for k in 0..NX {
                let row: c64 = (0..NX).map(|l| a[l] * e2[k][l]).sum();
                quad += a[k] * row;
            }
            (d * d * dt + 2.0 * d * lin.re + quad.re).max(0.0)
        };
        let sq_dev = std::array::from_fn(|j| square(RBAR + j, start.eq[RBAR + j] - r_static[j]));
        let accel_sq = square(ACCEL, start.eq[ACCEL]);
        Jump {
            x: x_end,
            sq_dev,
            accel_sq,
        }
    }
}

/// The rows `r_o` of the outputs as linear functions of the state (the input's share is
/// constant on level road and drops out of the deviations): `Rbar_j`, strokes, the body's
/// acceleration (its row of `A`, `accel_row`), pitch and roll.
fn output_rows(plant: &Plant, accel_row: &[f64; NX]) -> [[f64; NX]; NOUT] {
    let mut rows = [[0.0; NX]; NOUT];
    let zero = [0.0; NX];
    let r0 = plant.rbar(&zero, &[0.0; 4]);
    let s0 = strokes(&plant.vehicle, &zero[..NQ]);
    for i in 0..NX {
        let mut e = [0.0; NX];
        e[i] = 1.0;
        let r = plant.rbar(&e, &[0.0; 4]);
        let s = strokes(&plant.vehicle, &e[..NQ]);
        for j in 0..4 {
            rows[RBAR + j][i] = r[j] - r0[j];
            rows[STROKE + j][i] = s[j] - s0[j];
        }
    }
    rows[ACCEL] = *accel_row;
    rows[PITCH][1] = 1.0;
    rows[ROLL][2] = 1.0;
    rows
}

/// `e^w - 1`, accurate for small `|w|` too.
fn expm1(w: c64) -> c64 {
    if w.norm() < 1e-2 {
        // Taylor series to w^7: the first dropped term is below 1e-16 |w|.
        let mut term = w;
        let mut sum = w;
        for n in 2..=7 {
            term = term * w / n as f64;
            sum += term;
        }
        sum
    } else {
        w.exp() - 1.0
    }
}

/// `∫_0^T e^(μ t) dt = (e^(μT) - 1) / μ`.
fn integral_of_exp(mu: c64, t: f64) -> c64 {
    let w = mu * t;
    if w.norm() < 1e-2 {
        // T (1 + w/2 + w²/6 + ...), the series of expm1(w) / w.
        let mut term = c64::new(1.0, 0.0);
        let mut sum = term;
        for n in 2..=8 {
            term = term * w / n as f64;
            sum += term;
        }
        sum * t
    } else {
        expm1(w) / mu
    }
}

/// The inverse of a complex matrix by Gauss-Jordan elimination with partial pivoting; `None`
/// when it is singular.
fn invert(m: &[[c64; NX]; NX]) -> Option<[[c64; NX]; NX]> {
    let mut a = *m;
    let mut inv = [[c64::new(0.0, 0.0); NX]; NX];
    for (i, row) in inv.iter_mut().enumerate() {
        row[i] = c64::new(1.0, 0.0);
    }
    for col in 0..NX {
        let p = (col..NX).max_by(|&r, &s| a[r][col].norm().total_cmp(&a[s][col].norm()))?;
        if a[p][col].norm() == 0.0 {
            return None;
        }
        a.swap(col, p);
        inv.swap(col, p);
        let d = a[col][col];
        for k in 0..NX {
            a[col][k] /= d;
            inv[col][k] /= d;
        }
        for r in 0..NX {
            if r != col {
                let f = a[r][col];
                if f != c64::new(0.0, 0.0) {
                    for k in 0..NX {
                        let (ack, ick) = (a[col][k], inv[col][k]);
                        a[r][k] -= f * ack;
                        inv[r][k] -= f * ick;
                    }
                }
            }
        }
    }
    Some(inv)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ContactState;

    /// The modal jump equals the exact propagator `e^(A dt)` of the in-contact system, and
    /// its integral of the squared acceleration equals a fine quadrature of the same solution.
    #[test]
    fn the_jump_is_the_exact_free_response() {
        let v = Vehicle::gaz66();
        let plant = Plant::new(&v);
        let modes = FreeModes::new(&plant).expect("the in-contact truck is stable");
        let sys = plant.system(ContactState::ALL);
        // A disturbed state on level road: the static state plus a push on every coordinate.
        let mut x = plant.x0;
        for (i, xi) in x.iter_mut().enumerate() {
            *xi += 0.01 * ((i as f64 * 1.7).sin());
        }
        let (vin, u) = ([0.0; 4], [0.0; crate::model::NU]);
        let dx = sys.derivative(&x, &u);
        let pt = plant.point(ContactState::ALL, &x, &vin, &[0.0; 4]);
        let now = FreeModes::outputs(&v, &x, &pt.rbar, dx[NQ]);
        let start = modes.start(&dx, &now);
        let dt = 0.37;
        let jump = modes.jump(&start, &x, dt, &plant.r_static);
        // Reference: e^(A dt) on the deviation from the equilibrium, by faer's expm.
        let a = Mat::from_fn(NX, NX, |i, j| sys.a[i][j]);
        let e = crate::linalg::expm(&Mat::from_fn(NX, NX, |i, j| a[(i, j)] * dt));
        let x_eq: Vec<f64> = {
            let ainv_dx = crate::linalg::solve(&a, &dx);
            (0..NX).map(|i| x[i] - ainv_dx[i]).collect()
        };
        for i in 0..NX {
            let want: f64 = x_eq[i] + (0..NX).map(|k| e[(i, k)] * (x[k] - x_eq[k])).sum::<f64>();
            assert!(
                (jump.x[i] - want).abs() <= 1e-10 * (1.0 + want.abs()),
                "x[{i}]: {} vs {want}",
                jump.x[i]
            );
        }
        // ∫ a² = e0ᵀ W e0 with the Gramian W(T) = ∫ e^(Aᵀs) r rᵀ e^(As) ds over [0, T]: on
        // T = dt / 64 by Van Loan's block exponential (expm([[-Aᵀ, r rᵀ], [0, A]] T) =
        // [[., F12], [0, F22]], W = F22ᵀ F12), then doubled six times with
        // W(2T) = W(T) + e^(AᵀT) W(T) e^(AT).
        let r = &sys.a[NQ];
        let tau = dt / 64.0;
        let big = Mat::from_fn(2 * NX, 2 * NX, |i, j| {
            let v = match (i < NX, j < NX) {
                (true, true) => -sys.a[j][i],
                (true, false) => r[i] * r[j - NX],
                (false, true) => 0.0,
                (false, false) => sys.a[i - NX][j - NX],
            };
            v * tau
        });
        let f = crate::linalg::expm(&big);
        let mut gram = Mat::from_fn(NX, NX, |p, q| {
            (0..NX)
                .map(|m| f[(NX + m, NX + p)] * f[(m, NX + q)])
                .sum::<f64>()
        });
        let mut step = Mat::from_fn(NX, NX, |i, j| f[(NX + i, NX + j)]);
        for _ in 0..6 {
            gram = &gram + step.transpose() * &gram * &step;
            step = &step * &step;
        }
        let e0: Vec<f64> = (0..NX).map(|k| x[k] - x_eq[k]).collect();
        let mut gramian_form = 0.0;
        for p in 0..NX {
            for q in 0..NX {
                gramian_form += e0[p] * gram[(p, q)] * e0[q];
            }
        }
        assert!(
            (jump.accel_sq - gramian_form).abs() <= 1e-8 * gramian_form,
            "∫a²: {} vs {gramian_form}",
            jump.accel_sq
        );
    }

    /// The bound holds: over a free response sampled finely, no output leaves
    /// `eq ± Σ |w z|`, and the bound is tight within a factor of a few.
    #[test]
    fn the_modal_bound_holds_on_a_sampled_response() {
        let v = Vehicle::gaz66();
        let plant = Plant::new(&v);
        let modes = FreeModes::new(&plant).expect("stable");
        let sys = plant.system(ContactState::ALL);
        let mut x = plant.x0;
        x[NQ + 3] += 0.5; // the front axle moving up at 0.5 m/s
        x[1] += 0.01;
        let u = [0.0; crate::model::NU];
        let dx = sys.derivative(&x, &u);
        let pt = plant.point(ContactState::ALL, &x, &[0.0; 4], &[0.0; 4]);
        let start = modes.start(&dx, &FreeModes::outputs(&v, &x, &pt.rbar, dx[NQ]));
        let mut worst = [0.0f64; NOUT];
        for i in 1..=2000 {
            let t = i as f64 * 1e-3;
            let j = modes.jump(&start, &x, t, &plant.r_static);
            let dxj = sys.derivative(&j.x, &u);
            let p = plant.point(ContactState::ALL, &j.x, &[0.0; 4], &[0.0; 4]);
            let y = FreeModes::outputs(&v, &j.x, &p.rbar, dxj[NQ]);
            for o in 0..NOUT {
                let bound: f64 = start.size[o].iter().sum();
                let dev = (y[o] - start.eq[o]).abs();
                assert!(
                    dev <= bound * (1.0 + 1e-9) + 1e-12,
                    "output {o} at {t}: {dev} > {bound}"
                );
                if bound > 0.0 {
                    worst[o] = worst[o].max(dev / bound);
                }
            }
        }
        // The front tyre's test force does use most of its bound.
        assert!(worst[RBAR] > 0.3, "{worst:?}");
    }
}

//! Dense output of one step: the Taylor expansion of the exact solution of
//! `x' = A x + B u(t) + g` for a polynomial input `u`, in the normalised time `θ = s / τ`.
//!
//! With `x(t + θ τ) = Σ_n b_n θ^n` and the input `u(t + θ τ) = Σ_n α_n θ^n` (degree below the
//! node count), the coefficients follow `b_0 = x`,
//! `b_{n+1} = τ / (n + 1) (A b_n + B α_n + [n = 0] g)`. The series is summed until two
//! consecutive terms are below rounding in every component. Steps are at most a few
//! milliseconds and the solver keeps `|λ τ| <= 6` for the fastest mode, so at most about 50
//! terms are needed.

use crate::model::{LinearSystem, NQ, NU, NX};

/// Largest number of Taylor terms; past it the step is too long for the series.
pub const MAX_TERMS: usize = 96;
/// Largest number of input interpolation nodes.
pub const MAX_NODES: usize = 8;

/// Taylor coefficients of one step in `θ ∈ [0, 1]`.
#[derive(Clone)]
pub struct Taylor {
    /// `b_n`, `n < len`.
    pub b: [[f64; NX]; MAX_TERMS],
    /// Number of terms in use.
    pub len: usize,
    /// Step length `τ` [s].
    pub tau: f64,
}

impl Taylor {
    /// A zeroed buffer to expand into.
    pub fn boxed() -> Box<Self> {
        Box::new(Taylor {
            b: [[0.0; NX]; MAX_TERMS],
            len: 0,
            tau: 0.0,
        })
    }

    /// Expands the solution from `x` over a step of length `tau` with input coefficients
    /// `alpha[n][channel]` (θ-basis, `n < nodes`) into `self`, reusing its storage. Returns
    /// `false` when the series does not converge within [`MAX_TERMS`] terms.
    #[inline(always)]
    pub fn build(
        &mut self,
        sys: &LinearSystem,
        x: &[f64; NX],
        alpha: &[[f64; NU]; MAX_NODES],
        nodes: usize,
        tau: f64,
    ) -> bool {
        let t = self;
        t.tau = tau;
        t.len = 0;
        t.b[0] = *x;
        let mut scale = x.map(f64::abs);
        let mut quiet = 0;
        for n in 0..MAX_TERMS - 1 {
            let prev = t.b[n];
            let f = tau / (n as f64 + 1.0);
            let mut next = [0.0; NX];
            for i in 0..NQ {
                next[i] = f * prev[NQ + i];
            }
            let acc = sys.accel_rows(&prev, if n < nodes { Some(&alpha[n]) } else { None });
            for i in 0..NQ {
                let a = if n == 0 {
                    acc[i] + sys.g[NQ + i]
                } else {
                    acc[i]
                };
                next[NQ + i] = f * a;
            }
            t.b[n + 1] = next;
            let mut small = true;
            for i in 0..NX {
                let a = next[i].abs();
                if a > scale[i] {
                    scale[i] = a;
                }
                if a > 1e-17 * scale[i] {
                    small = false;
                }
            }
            if small && n + 1 >= nodes {
                quiet += 1;
                if quiet == 2 {
                    t.len = n + 2;
                    return true;
                }
            } else {
                quiet = 0;
            }
        }
        false
    }

    /// State at `θ` (`s = θ τ`).
    #[inline(always)]
    pub fn eval(&self, theta: f64) -> [f64; NX] {
        let mut out = self.b[self.len - 1];
        for n in (0..self.len - 1).rev() {
            for i in 0..NX {
                out[i] = out[i] * theta + self.b[n][i];
            }
        }
        out
    }

    /// Time derivative `dx/ds` at `θ` [per second].
    pub fn eval_rate(&self, theta: f64) -> [f64; NX] {
        let mut out = [0.0; NX];
        for n in (1..self.len).rev() {
            for i in 0..NX {
                out[i] = out[i] * theta + n as f64 * self.b[n][i];
            }
        }
        out.map(|v| v / self.tau)
    }

    /// Coefficients of a scalar linear functional `Σ_i w_i x_i` plus a polynomial `extra`.
    pub fn scalar(&self, weights: &[(usize, f64)], extra: &[f64]) -> Poly {
        let mut p = Poly {
            c: [0.0; MAX_TERMS],
            len: self.len.max(extra.len()),
        };
        for n in 0..p.len {
            let mut acc = if n < extra.len() { extra[n] } else { 0.0 };
            if n < self.len {
                let mut lin = 0.0;
                for &(i, w) in weights {
                    lin += w * self.b[n][i];
                }
                acc -= lin;
            }
            p.c[n] = acc;
        }
        p
    }
}

/// A scalar polynomial in `θ ∈ [0, 1]`.
#[derive(Clone)]
pub struct Poly {
    /// Coefficients, lowest degree first.
    pub c: [f64; MAX_TERMS],
    /// Number in use.
    pub len: usize,
}

impl Poly {
    /// Value and derivative `d/dθ` at `θ`.
    pub fn eval2(&self, theta: f64) -> (f64, f64) {
        let mut v = self.c[self.len - 1];
        let mut d = 0.0;
        for n in (0..self.len - 1).rev() {
            d = d * theta + v;
            v = v * theta + self.c[n];
        }
        (v, d)
    }

    /// Value at `θ`.
    pub fn eval(&self, theta: f64) -> f64 {
        self.eval2(theta).0
    }

    /// The first `θ` in `(lo, 1]` at which the polynomial becomes negative, given that it is
    /// non-negative at `lo`, searched on `samples` subintervals and refined by safeguarded
    /// Newton iteration to rounding. `None` if it stays non-negative.
    ///
    /// A dip narrower than a subinterval (a wheel that grazes the road for a few microseconds
    /// inside a millisecond step) leaves both ends non-negative; it is found from the slope:
    /// where the polynomial falls at the left end of a subinterval and rises at the right
    /// end, its minimum in between is located and tested.
    pub fn first_negative(&self, lo: f64, samples: usize) -> Option<f64> {
        let mut a = lo;
        let (_, mut da) = self.eval2(lo);
        for k in 1..=samples {
            let b = lo + (1.0 - lo) * k as f64 / samples as f64;
            let (vb, db) = self.eval2(b);
            if vb < 0.0 {
                return Some(self.refine_root(a, b));
            }
            if da < 0.0 && db > 0.0 {
                let m = self.local_min(a, b);
                if self.eval(m) < 0.0 {
                    return Some(self.refine_root(a, m));
                }
            }
            a = b;
            da = db;
        }
        None
    }

    /// The point of `[a, b]` where the slope, negative at `a` and positive at `b`, changes
    /// sign: bisection on the sign of the slope, to rounding.
    fn local_min(&self, a0: f64, b0: f64) -> f64 {
        let (mut a, mut b) = (a0, b0);
        while b - a > 4.0 * f64::EPSILON * b.abs().max(1e-3) {
            let m = 0.5 * (a + b);
            if m <= a || m >= b {
                break;
            }
            if self.eval2(m).1 < 0.0 { a = m } else { b = m }
        }
        0.5 * (a + b)
    }

    /// Root in `[a, b]` with `p(a) >= 0 > p(b)`: Newton from the middle, checked by a bracket
    /// of `1e-13` around its limit, else bisection to rounding. Returns a point where the
    /// polynomial is already negative, so the switch is consistent with the new state.
    fn refine_root(&self, a0: f64, b0: f64) -> f64 {
        let mut x = 0.5 * (a0 + b0);
        for _ in 0..40 {
            let (v, d) = self.eval2(x);
            if d == 0.0 {
                break;
            }
            let next = x - v / d;
            if !(next >= a0 && next <= b0) {
                break;
            }
            let done = (next - x).abs() <= 1e-15;
            x = next;
            if done {
                break;
            }
        }
        let (lo, hi) = ((x - 1e-13).max(a0), (x + 1e-13).min(b0));
        if self.eval(lo) >= 0.0 && self.eval(hi) < 0.0 {
            let (mut a, mut b) = (lo, hi);
            while b - a > 4.0 * f64::EPSILON {
                let m = 0.5 * (a + b);
                if self.eval(m) < 0.0 { b = m } else { a = m }
            }
            return b;
        }
        let (mut a, mut b) = (a0, b0);
        for _ in 0..200 {
            if b - a <= 4.0 * f64::EPSILON {
                break;
            }
            let m = 0.5 * (a + b);
            if self.eval(m) < 0.0 { b = m } else { a = m }
        }
        b
    }

    /// The maximum of the polynomial on `[0, 1]` near a stationary point in `(0, 1)`, found by
    /// Newton on the derivative from `guess`; `None` if it does not converge inside.
    pub fn stationary_max(&self, guess: f64) -> Option<f64> {
        let mut d = Poly {
            c: [0.0; MAX_TERMS],
            len: self.len.saturating_sub(1).max(1),
        };
        for n in 1..self.len {
            d.c[n - 1] = n as f64 * self.c[n];
        }
        let mut x = guess.clamp(0.0, 1.0);
        for _ in 0..30 {
            let (v, dv) = d.eval2(x);
            if dv == 0.0 {
                break;
            }
            let next = (x - v / dv).clamp(0.0, 1.0);
            if (next - x).abs() < 1e-14 {
                x = next;
                break;
            }
            x = next;
        }
        Some(self.eval(x))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn poly(c: &[f64]) -> Poly {
        let mut p = Poly {
            c: [0.0; MAX_TERMS],
            len: c.len(),
        };
        p.c[..c.len()].copy_from_slice(c);
        p
    }

    /// `(θ - 0.3)² - 1e-6`: negative only on `(0.299, 0.301)`, between the samples at 0.25 and
    /// 0.375 (a wheel grazing the road for 2 µs of a millisecond step). Sampling alone found
    /// no root.
    #[test]
    fn a_dip_between_two_samples_is_found() {
        let p = poly(&[0.09 - 1e-6, -0.6, 1.0]);
        let r = p.first_negative(0.0, 8).expect("the dip is found");
        assert!((r - 0.299).abs() < 1e-12, "root {r}");
        assert!(p.eval(r) < 0.0);
        // A minimum that stays above zero is no root.
        let q = poly(&[0.09 + 1e-6, -0.6, 1.0]);
        assert_eq!(q.first_negative(0.0, 8), None);
    }

    /// The dip after a start inside the interval: the search from `lo` finds the first root.
    #[test]
    fn the_first_of_two_dips_is_found_from_lo() {
        // (θ - 0.3)² (θ - 0.7)² - 1e-8: dips at 0.3 and 0.7, each 1e-4 / 0.16 wide.
        let (a, b) = (0.3f64, 0.7f64);
        let c = [
            a * a * b * b - 1e-8,
            -2.0 * a * b * (a + b),
            a * a + b * b + 4.0 * a * b,
            -2.0 * (a + b),
            1.0,
        ];
        let p = poly(&c);
        let r = p.first_negative(0.0, 8).expect("first dip");
        assert!((r - 0.3).abs() < 1e-3 && r < 0.3, "root {r}");
        let r2 = p.first_negative(0.5, 8).expect("second dip");
        assert!((r2 - 0.7).abs() < 1e-3 && r2 < 0.7, "root {r2}");
    }
}

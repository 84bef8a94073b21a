//! ISO 2631-1 frequency weighting `Wk` (vertical whole-body vibration) as a realisable filter
//! integrated with the run, and the ride metrics built on it (weighted RMS, VDV, crest factor).
//!
//! `H(s) = Hh Hl Ht Hs` with (ISO 2631-1:1997 Annex A, ISO 8041):
//!
//! - band limiting, high pass `Hh = s² / (s² + ω1 s / Q1 + ω1²)`, `f1 = 0.4 Hz`, `Q1 = 1/√2`
//! - band limiting, low pass `Hl = ω2² / (s² + ω2 s / Q2 + ω2²)`, `f2 = 100 Hz`, `Q2 = 1/√2`
//! - acceleration-velocity transition `Ht = (1 + s/ω3) / (1 + s/(Q4 ω4) + s²/ω4²)`,
//!   `f3 = f4 = 12.5 Hz`, `Q4 = 0.63`
//! - upward step `Hs = (s² + ω5 s / Q5 + ω5²) / (s² + ω6 s / Q6 + ω6²)`, i.e.
//!   `(ω5/ω6)² (1 + s/(Q5 ω5) + s²/ω5²) / (1 + s/(Q6 ω6) + s²/ω6²)`,
//!   `f5 = 2.37 Hz`, `Q5 = 0.91`, `f6 = 3.35 Hz`, `Q6 = 0.91`
//!
//! realised as a cascade of four biquads in controllable canonical form (8 states). Within a
//! solver step the filter input (body acceleration at a point) is the cubic Hermite
//! polynomial through its values and rates (jerks) at the step ends, and the filter is
//! propagated exactly for that input: with precomputed matrices for the full step and its
//! half, by a Taylor series for partial steps.

use faer::Mat;

use crate::linalg;

/// Number of filter states.
pub const NW: usize = 8;

/// Continuous state space `w' = F w + G a`, `y = C w + D a` of the `Wk` weighting.
#[derive(Debug, Clone, PartialEq)]
pub struct WkFilter {
    /// State matrix.
    pub f: [[f64; NW]; NW],
    /// Input vector.
    pub g: [f64; NW],
    /// Output row.
    pub c: [f64; NW],
    /// Feed-through.
    pub d: f64,
}

/// Biquad `(b2 s² + b1 s + b0) / (s² + a1 s + a0)`.
struct Biquad {
    b: [f64; 3],
    a: [f64; 2],
}

fn biquads() -> [Biquad; 4] {
    use std::f64::consts::{FRAC_1_SQRT_2, TAU};
    let w = |f: f64| TAU * f;
    let (w1, w2, w3, w4, w5, w6) = (w(0.4), w(100.0), w(12.5), w(12.5), w(2.37), w(3.35));
    let (q1, q2, q4, q5, q6) = (FRAC_1_SQRT_2, FRAC_1_SQRT_2, 0.63, 0.91, 0.91);
    [
        Biquad {
            b: [0.0, 0.0, 1.0],
            a: [w1 * w1, w1 / q1],
        },
        Biquad {
            b: [w2 * w2, 0.0, 0.0],
            a: [w2 * w2, w2 / q2],
        },
        Biquad {
            b: [w4 * w4, w4 * w4 / w3, 0.0],
            a: [w4 * w4, w4 / q4],
        },
        Biquad {
            b: [w5 * w5, w5 / q5, 1.0],
            a: [w6 * w6, w6 / q6],
        },
    ]
}

impl WkFilter {
    /// The `Wk` weighting of ISO 2631-1.
    pub fn wk() -> Self {
        let mut f = [[0.0; NW]; NW];
        let mut g = [0.0; NW];
        // Input of stage i is `u_i = C_i w + D_i a`, built up stage by stage.
        let mut cu = [0.0; NW];
        let mut du = 1.0;
        for (i, q) in biquads().iter().enumerate() {
            let (s1, s2) = (2 * i, 2 * i + 1);
            // w1' = w2; w2' = -a0 w1 - a1 w2 + u.
            f[s1][s2] = 1.0;
            f[s2][s1] = -q.a[0];
            f[s2][s2] = -q.a[1];
            for (j, cj) in cu.iter().enumerate() {
                f[s2][j] += cj;
            }
            g[s2] += du;
            // y = (b0 - b2 a0) w1 + (b1 - b2 a1) w2 + b2 u.
            let mut cy = [0.0; NW];
            for j in 0..NW {
                cy[j] = q.b[2] * cu[j];
            }
            cy[s1] += q.b[0] - q.b[2] * q.a[0];
            cy[s2] += q.b[1] - q.b[2] * q.a[1];
            cu = cy;
            du *= q.b[2];
        }
        Self { f, g, c: cu, d: du }
    }

    /// `|H(i 2π f)|` of the realisation, from its state space.
    pub fn magnitude(&self, f_hz: f64) -> f64 {
        let w = std::f64::consts::TAU * f_hz;
        // (iw I - F) x = G as a real 2n system: [[-F, -wI],[wI, -F]] [xr; xi] = [G; 0].
        let n = NW;
        let a = Mat::from_fn(2 * n, 2 * n, |i, j| {
            let (bi, bj, ii, jj) = (i / n, j / n, i % n, j % n);
            let fij = -self.f[ii][jj];
            let eye = if ii == jj { w } else { 0.0 };
            match (bi, bj) {
                (0, 0) | (1, 1) => fij,
                (0, 1) => -eye,
                _ => eye,
            }
        });
        let rhs: Vec<f64> = self
            .g
            .iter()
            .copied()
            .chain(std::iter::repeat_n(0.0, n))
            .collect();
        let x = linalg::solve(&a, &rhs);
        let re: f64 = self.d + (0..n).map(|i| self.c[i] * x[i]).sum::<f64>();
        let im: f64 = (0..n).map(|i| self.c[i] * x[n + i]).sum::<f64>();
        re.hypot(im)
    }

    /// Output `y = C w + D a`.
    #[inline]
    pub fn output(&self, w: &[f64; NW], a: f64) -> f64 {
        let mut y = self.d * a;
        for i in 0..NW {
            y += self.c[i] * w[i];
        }
        y
    }
}

/// Exact propagation of the filter over a step of length `h` for a cubic input
/// `a(θ h) = Σ_k p_k θ^k`: `w(h) = E w + Σ_k Γ_k p_k`.
#[derive(Debug, Clone)]
pub struct StepMap {
    e: [[f64; NW]; NW],
    gamma: [[f64; NW]; 4],
}

impl StepMap {
    /// Matrices for the step `h` [s], from one matrix exponential of the augmented system.
    pub fn new(filter: &WkFilter, h: f64) -> Self {
        // Augmented [w; v0..v3] with v_k' = v_{k+1}, input a = Σ v_k(0) s^k / k!.
        let n = NW + 4;
        let z = Mat::from_fn(n, n, |i, j| {
            let v = if i < NW {
                if j < NW {
                    filter.f[i][j]
                } else if j == NW {
                    filter.g[i]
                } else {
                    0.0
                }
            } else if j == i + 1 && j < n {
                1.0
            } else {
                0.0
            };
            v * h
        });
        let x = linalg::expm(&z);
        let mut e = [[0.0; NW]; NW];
        let mut gamma = [[0.0; NW]; 4];
        for i in 0..NW {
            for j in 0..NW {
                e[i][j] = x[(i, j)];
            }
            // θ^k = (s/h)^k = k! / h^k * s^k / k!.
            let mut fact = 1.0;
            for k in 0..4 {
                if k > 0 {
                    fact *= k as f64 / h;
                }
                gamma[k][i] = x[(i, NW + k)] * fact;
            }
        }
        Self { e, gamma }
    }

    /// `E w + Σ_k Γ_k p_k`.
    #[inline]
    pub fn apply(&self, w: &[f64; NW], p: &[f64; 4]) -> [f64; NW] {
        std::array::from_fn(|i| {
            let mut acc = 0.0;
            for j in 0..NW {
                acc += self.e[i][j] * w[j];
            }
            acc + (self.gamma[0][i] * p[0] + self.gamma[1][i] * p[1])
                + (self.gamma[2][i] * p[2] + self.gamma[3][i] * p[3])
        })
    }
}

/// Propagates the filter over `τ` for the cubic input `p` (θ-basis over `τ`) by its Taylor
/// series; for the partial steps of the solver.
pub fn propagate_taylor(filter: &WkFilter, w0: &[f64; NW], p: &[f64; 4], tau: f64) -> [f64; NW] {
    let mut term = *w0;
    let mut sum = *w0;
    for n in 0..200 {
        let f = tau / (n as f64 + 1.0);
        let mut next = [0.0; NW];
        for i in 0..NW {
            let mut acc = 0.0;
            for j in 0..NW {
                acc += filter.f[i][j] * term[j];
            }
            if n < 4 {
                acc += filter.g[i] * p[n];
            }
            next[i] = f * acc;
        }
        let mut small = n >= 4;
        for i in 0..NW {
            sum[i] += next[i];
            if next[i].abs() > 1e-17 * sum[i].abs().max(1e-300) {
                small = false;
            }
        }
        term = next;
        if small {
            break;
        }
    }
    sum
}

/// θ-basis coefficients of the cubic Hermite polynomial with values `y0, y1` and rates
/// `r0, r1` [per second] over a step of length `tau`.
#[inline]
pub fn hermite_coefficients(y0: f64, r0: f64, y1: f64, r1: f64, tau: f64) -> [f64; 4] {
    let (d0, d1) = (r0 * tau, r1 * tau);
    [
        y0,
        d0,
        3.0 * (y1 - y0) - 2.0 * d0 - d1,
        2.0 * (y0 - y1) + d0 + d1,
    ]
}

/// The same cubic on the first half of the step, in the θ-basis of the half.
#[inline]
pub fn first_half(p: &[f64; 4]) -> [f64; 4] {
    [p[0], 0.5 * p[1], 0.25 * p[2], 0.125 * p[3]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wk_magnitude_matches_the_tabulated_weights_of_iso_2631_1() {
        // ISO 2631-1:1997 Table 3, Wk, factor x 1000: 1 Hz 482, 6.3 Hz 1054, 80 Hz 132.
        let wk = WkFilter::wk();
        for (f, want) in [(1.0, 0.482), (6.3, 1.054), (80.0, 0.132)] {
            let got = wk.magnitude(f);
            assert!((got / want - 1.0).abs() < 0.01, "{f} Hz: {got} vs {want}");
        }
    }

    #[test]
    fn step_map_and_taylor_agree_for_a_cubic_input() {
        let wk = WkFilter::wk();
        let h = 0.008;
        let map = StepMap::new(&wk, h);
        let w0 = [0.1, -0.2, 0.05, 0.3, -0.1, 0.02, 0.0, 0.01];
        let p = [0.3, -1.0, 0.5, 0.2];
        let a = map.apply(&w0, &p);
        let b = propagate_taylor(&wk, &w0, &p, h);
        for i in 0..NW {
            assert!(
                (a[i] - b[i]).abs() < 1e-12 * (1.0 + a[i].abs()),
                "{i}: {} vs {}",
                a[i],
                b[i]
            );
        }
    }

    #[test]
    fn hermite_coefficients_reproduce_ends_and_rates() {
        let p = hermite_coefficients(1.0, 2.0, -0.5, 3.0, 0.01);
        let at = |t: f64| p[0] + t * (p[1] + t * (p[2] + t * p[3]));
        assert!((at(0.0) - 1.0).abs() < 1e-15 && (at(1.0) + 0.5).abs() < 1e-15);
        let rate1 = (p[1] + 2.0 * p[2] + 3.0 * p[3]) / 0.01;
        assert!((rate1 - 3.0).abs() < 1e-12);
    }
}

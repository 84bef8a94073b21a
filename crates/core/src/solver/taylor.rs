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

use super::hermite::stationary_point;

/// Largest number of Taylor terms; past it the step is too long for the series.
pub const MAX_TERMS: usize = 96;
/// Largest number of input interpolation nodes.
pub const MAX_NODES: usize = 8;
/// Subintervals on which [`Poly::first_negative`] samples a step.
pub const SAMPLES: usize = 8;
/// Levels of a bisection resolved per round of [`bisect`].
const BISECT_LEVELS: usize = 3;
/// Midpoints evaluated per round of [`bisect`]: every midpoint of `BISECT_LEVELS` levels.
const BISECT_POINTS: usize = (1 << BISECT_LEVELS) - 1;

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
        let ([v], [d]) = self.eval2_at([theta]);
        (v, d)
    }

    /// Value at `θ`.
    pub fn eval(&self, theta: f64) -> f64 {
        self.eval_at([theta])[0]
    }

    /// Values and derivatives `d/dθ` at `K` points at once by Horner's rule, the `K` chains
    /// interleaved so that they run in parallel instead of one after another; each point gets
    /// the operations of [`Poly::eval2`] at that point alone (so the same bits).
    #[inline(always)]
    fn eval2_at<const K: usize>(&self, x: [f64; K]) -> ([f64; K], [f64; K]) {
        let mut v = [self.c[self.len - 1]; K];
        let mut d = [0.0; K];
        for n in (0..self.len - 1).rev() {
            let c = self.c[n];
            for k in 0..K {
                d[k] = d[k] * x[k] + v[k];
                v[k] = v[k] * x[k] + c;
            }
        }
        (v, d)
    }

    /// Values at `K` points at once, the value chain of [`Poly::eval2_at`] alone (the same
    /// bits as [`Poly::eval`]).
    #[inline(always)]
    fn eval_at<const K: usize>(&self, x: [f64; K]) -> [f64; K] {
        let mut v = [self.c[self.len - 1]; K];
        for n in (0..self.len - 1).rev() {
            let c = self.c[n];
            for k in 0..K {
                v[k] = v[k] * x[k] + c;
            }
        }
        v
    }

    /// The first `θ` in `(lo, 1]` at which the polynomial becomes negative, given that it is
    /// non-negative at `lo`, searched on [`SAMPLES`] subintervals and refined by safeguarded
    /// Newton iteration to rounding. `None` if it stays non-negative.
    ///
    /// A dip narrower than a subinterval (a wheel that grazes the road for a few microseconds
    /// inside a millisecond step) leaves both ends non-negative; it is found from the slope:
    /// where the polynomial falls at the left end of a subinterval and rises at the right
    /// end, its minimum in between is located and tested.
    ///
    /// The samples are evaluated together ([`Poly::eval2_at`]); the search then reads them in
    /// order, so the result is the one of a sample-by-sample search.
    pub fn first_negative(&self, lo: f64) -> Option<f64> {
        let points: [f64; SAMPLES + 1] = std::array::from_fn(|k| {
            if k == 0 {
                lo
            } else {
                lo + (1.0 - lo) * k as f64 / SAMPLES as f64
            }
        });
        let (v, d) = self.eval2_at(points);
        for k in 1..=SAMPLES {
            let (a, b) = (points[k - 1], points[k]);
            if v[k] < 0.0 {
                return Some(self.refine_root(a, b));
            }
            if d[k - 1] < 0.0 && d[k] > 0.0 {
                let m = self.local_min(a, b);
                if self.eval(m) < 0.0 {
                    return Some(self.refine_root(a, m));
                }
            }
        }
        None
    }

    /// The point of `[a, b]` where the slope, negative at `a` and positive at `b`, changes
    /// sign: bisection on the sign of the slope, to rounding.
    fn local_min(&self, a0: f64, b0: f64) -> f64 {
        let (a, b) = bisect(
            a0,
            b0,
            usize::MAX,
            |a, b| b - a > 4.0 * f64::EPSILON * b.abs().max(1e-3),
            |m| self.eval2_at(m).1.map(|d| d.is_nan() || d >= 0.0),
        );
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
        let negative = |m: [f64; BISECT_POINTS]| self.eval_at(m).map(|v| v < 0.0);
        let wide = |a: f64, b: f64| b - a > 4.0 * f64::EPSILON;
        let (lo, hi) = ((x - 1e-13).max(a0), (x + 1e-13).min(b0));
        let [v_lo, v_hi] = self.eval_at([lo, hi]);
        if v_lo >= 0.0 && v_hi < 0.0 {
            return bisect(lo, hi, usize::MAX, wide, negative).1;
        }
        bisect(a0, b0, 200, wide, negative).1
    }

    /// The smallest and the largest value on `[0, end]`, `end <= 1`: the polynomial sampled
    /// at the 8 Gauss-Legendre points of `[0, end]` and at both ends (with the slopes there),
    /// and refined by [`Poly::stationary_value`] around every sample that is a local maximum
    /// or minimum of the samples (between its neighbours; at an end, towards its neighbour
    /// where the end's slope points inwards). Also returns the values at the Gauss-Legendre
    /// points, for integrals over the span.
    ///
    /// An extremum is missed only where the polynomial turns twice between two samples (at
    /// most `0.18 end` apart); over a step of the dense output (`|λ τ| <= 6`) the fastest
    /// mode changes by a factor `e` over `end / 6`. Every value returned is a value of the
    /// polynomial.
    pub fn extrema(&self, end: f64) -> ((f64, f64), [f64; GL_POINTS]) {
        let at_gl: [f64; GL_POINTS] = std::array::from_fn(|k| 0.5 * end * (1.0 + GL_NODES[k]));
        let g = self.eval_at(at_gl);
        let ([v0, v1], [d0, d1]) = self.eval2_at([0.0, end]);
        let n = GL_POINTS + 2;
        let point = |k: usize| match k {
            0 => 0.0,
            k if k == n - 1 => end,
            k => at_gl[k - 1],
        };
        let value = |k: usize| match k {
            0 => v0,
            k if k == n - 1 => v1,
            k => g[k - 1],
        };
        let (mut lo, mut hi) = (v0.min(v1), v0.max(v1));
        for k in 0..n {
            let v = value(k);
            lo = lo.min(v);
            hi = hi.max(v);
            // The bracket of a turn near sample k: its neighbours, or towards the neighbour
            // at an end whose slope points inwards (rising at 0, falling at `end` for a max).
            let (a, b, top, bottom) = if k == 0 {
                (0, 1, d0 > 0.0, d0 < 0.0)
            } else if k == n - 1 {
                (n - 2, n - 1, d1 < 0.0, d1 > 0.0)
            } else {
                let (l, r) = (value(k - 1), value(k + 1));
                (k - 1, k + 1, v >= l && v >= r, v <= l && v <= r)
            };
            let edge = k == 0 || k == n - 1;
            if top && (!edge || v >= value(if k == 0 { 1 } else { n - 2 })) {
                hi = hi.max(self.stationary_value(point(a), point(b), true));
            }
            if bottom && (!edge || v <= value(if k == 0 { 1 } else { n - 2 })) {
                lo = lo.min(self.stationary_value(point(a), point(b), false));
            }
        }
        ((lo, hi), g)
    }

    /// Drops the highest terms while each is at most `tol` in size (on `[0, 1]`, `|c_n θ^n|
    /// <= |c_n|`), keeping at least one.
    pub fn trim(&mut self, tol: f64) {
        while self.len > 1 && self.c[self.len - 1].abs() <= tol {
            self.len -= 1;
        }
    }

    /// The value at the stationary point in `[a, b]`, where the slope changes sign (from
    /// positive to negative when `rising`): Newton on the slope, kept inside a bracket that
    /// shrinks on every iterate (bisection where Newton leaves it), until the point is known
    /// to `1e-9` of the step, where the value is off by `O(1e-18)` of its curvature.
    fn stationary_value(&self, a0: f64, b0: f64, rising: bool) -> f64 {
        self.eval(stationary_point(a0, b0, rising, 1e-9, |x| self.slope2(x)))
    }

    /// Slope `d/dθ` and curvature `d²/dθ²` at `θ`.
    fn slope2(&self, theta: f64) -> (f64, f64) {
        let mut v = self.c[self.len - 1];
        let mut d = 0.0;
        let mut dd = 0.0;
        for n in (0..self.len - 1).rev() {
            dd = dd * theta + 2.0 * d;
            d = d * theta + v;
            v = v * theta + self.c[n];
        }
        (d, dd)
    }
}

/// Points of the Gauss-Legendre rule of [`GL_NODES`].
pub const GL_POINTS: usize = 8;
/// Nodes of the 8-point Gauss-Legendre rule on `[-1, 1]`, ascending.
pub const GL_NODES: [f64; GL_POINTS] = [
    -0.960_289_856_497_536_3,
    -0.796_666_477_413_626_7,
    -0.525_532_409_916_329,
    -0.183_434_642_495_649_8,
    0.183_434_642_495_649_8,
    0.525_532_409_916_329,
    0.796_666_477_413_626_7,
    0.960_289_856_497_536_3,
];
/// Weights of [`GL_NODES`] (they sum to 2).
pub const GL_WEIGHTS: [f64; GL_POINTS] = [
    0.101_228_536_290_376_3,
    0.222_381_034_453_374_5,
    0.313_706_645_877_887_3,
    0.362_683_783_378_362,
    0.362_683_783_378_362,
    0.313_706_645_877_887_3,
    0.222_381_034_453_374_5,
    0.101_228_536_290_376_3,
];

/// Bisection of `[a, b]`: at most `max_levels` halvings, while `wide(a, b)`;
/// `left(m)` says per midpoint whether the sought point lies left of it (`b = m`) or not
/// (`a = m`).
///
/// Each round evaluates the midpoints of the next [`BISECT_LEVELS`] levels at once (the tree
/// of every interval the halvings can reach, each midpoint `0.5 (a + b)` as the one-by-one
/// bisection forms it) and then walks down the tree: the same midpoints, the same decisions
/// and the same result as halving one level at a time, at the latency of one evaluation per
/// round instead of per level.
#[inline(always)]
fn bisect(
    mut a: f64,
    mut b: f64,
    max_levels: usize,
    wide: impl Fn(f64, f64) -> bool,
    left: impl Fn([f64; BISECT_POINTS]) -> [bool; BISECT_POINTS],
) -> (f64, f64) {
    let mut levels = 0;
    loop {
        // Node i holds the interval (lo_i, hi_i); its children 2i + 1 and 2i + 2 its halves.
        let mut lo = [a; BISECT_POINTS];
        let mut hi = [b; BISECT_POINTS];
        let mut mid = [0.0; BISECT_POINTS];
        for i in 0..BISECT_POINTS {
            mid[i] = 0.5 * (lo[i] + hi[i]);
            let (l, r) = (2 * i + 1, 2 * i + 2);
            if r < BISECT_POINTS {
                (lo[l], hi[l]) = (lo[i], mid[i]);
                (lo[r], hi[r]) = (mid[i], hi[i]);
            }
        }
        let go_left = left(mid);
        let mut i = 0;
        for _ in 0..BISECT_LEVELS {
            if levels >= max_levels || !wide(a, b) {
                return (a, b);
            }
            let m = mid[i];
            if m <= a || m >= b {
                return (a, b);
            }
            levels += 1;
            if go_left[i] {
                b = m;
                i = 2 * i + 1;
            } else {
                a = m;
                i = 2 * i + 2;
            }
        }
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
        let r = p.first_negative(0.0).expect("the dip is found");
        assert!((r - 0.299).abs() < 1e-12, "root {r}");
        assert!(p.eval(r) < 0.0);
        // A minimum that stays above zero is no root.
        let q = poly(&[0.09 + 1e-6, -0.6, 1.0]);
        assert_eq!(q.first_negative(0.0), None);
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
        let r = p.first_negative(0.0).expect("first dip");
        assert!((r - 0.3).abs() < 1e-3 && r < 0.3, "root {r}");
        let r2 = p.first_negative(0.5).expect("second dip");
        assert!((r2 - 0.7).abs() < 1e-3 && r2 < 0.7, "root {r2}");
    }

    /// The extrema of a fast transient plus a slow wave, `e^{-6θ} - 0.4 sin(2π θ)`-like
    /// (a step of the dense output at its limit), and of a narrow peak between two samples,
    /// match a search on 200,001 points; the Gauss-Legendre values are the polynomial's.
    #[test]
    fn extrema_match_a_dense_search() {
        let mut c = [0.0; 40];
        let mut f = 1.0;
        for (n, c) in c.iter_mut().enumerate() {
            // e^{-6θ} + 0.4 sin(2π θ + 0.3), from their Taylor series at 0.
            let w = std::f64::consts::TAU;
            let phase = 0.3 + n as f64 * std::f64::consts::FRAC_PI_2;
            *c = (-6.0f64).powi(n as i32) / f + 0.4 * w.powi(n as i32) * phase.sin() / f;
            f *= (n + 1) as f64;
        }
        // (θ - 0.62)² shifted: a narrow maximum at 0.62, between GL points 0.5 and 0.76.
        let narrow = poly(&[-0.62 * 0.62 * 400.0 + 1.0, 2.0 * 0.62 * 400.0, -400.0]);
        for (p, end) in [(poly(&c), 1.0), (poly(&c), 0.37), (narrow, 1.0)] {
            let ((lo, hi), at_gl) = p.extrema(end);
            let (mut dlo, mut dhi) = (f64::INFINITY, f64::NEG_INFINITY);
            for k in 0..=200_000 {
                let v = p.eval(end * k as f64 / 200_000.0);
                dlo = dlo.min(v);
                dhi = dhi.max(v);
            }
            assert!((lo - dlo).abs() < 1e-12 && lo <= dlo, "min {lo} vs {dlo}");
            assert!((hi - dhi).abs() < 1e-12 && hi >= dhi, "max {hi} vs {dhi}");
            for (k, v) in at_gl.iter().enumerate() {
                assert_eq!(*v, p.eval(0.5 * end * (1.0 + GL_NODES[k])));
            }
        }
    }

    /// The tree bisection takes the same decisions as halving one level at a time: the same
    /// bits for roots anywhere in the interval, with and without a level cap, and with the
    /// stop rule of the minimum search (relative to `b`).
    #[test]
    fn tree_bisection_equals_one_level_at_a_time() {
        // The stop rules of the root search (absolute) and of the minimum search (relative).
        let wide = |rel: bool| {
            move |a: f64, b: f64| {
                b - a > 4.0 * f64::EPSILON * if rel { b.abs().max(1e-3) } else { 1.0 }
            }
        };
        let sequential = |mut a: f64, mut b: f64, cap: usize, rel: bool, root: f64| {
            for _ in 0..cap {
                if !wide(rel)(a, b) {
                    break;
                }
                let m = 0.5 * (a + b);
                if m < root { a = m } else { b = m }
            }
            (a, b)
        };
        let mut checked = 0;
        for k in 0..500 {
            let root = (k as f64 * 0.618_033_988_749_895) % 1.0;
            for (a, b) in [(0.0, 1.0), (0.125, 0.25), (root - 1e-13, root + 3e-13)] {
                if !(a < root && root < b) {
                    continue;
                }
                for (cap, rel) in [
                    (usize::MAX, false),
                    (200, false),
                    (5, false),
                    (usize::MAX, true),
                ] {
                    let tree = bisect(a, b, cap, wide(rel), |m| m.map(|m| m >= root));
                    assert_eq!(
                        tree,
                        sequential(a, b, cap, rel, root),
                        "root {root} in [{a}, {b}]"
                    );
                    checked += 1;
                }
            }
        }
        assert!(checked > 1000);
    }
}

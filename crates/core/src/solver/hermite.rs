//! Cubic Hermite models of a quantity over one step from its end values and slopes: the cheap
//! screens that decide whether a step needs its dense output (a dip of `Rbar_j` towards zero,
//! a peak above the recorded one) and the interior extrema of slow quantities.

/// Whether a cubic with values `g0, g1 >= 0` and scaled slopes `d0, d1` (`dg/dθ`) comes
/// within `margin_fraction` of its larger end value of zero inside `(0, 1)`.
#[inline(always)]
pub(crate) fn hermite_dips(g0: f64, d0: f64, g1: f64, d1: f64, margin_fraction: f64) -> bool {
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
#[inline(always)]
pub(crate) fn hermite_stationary_values(y0: f64, d0: f64, y1: f64, d1: f64) -> [f64; 2] {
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

/// Minimum and maximum of the cubic Hermite interpolant with values `y0, y1` and scaled
/// slopes `d0, d1` (`dy/dθ`) on `[0, 1]`, ends included.
#[inline(always)]
pub(crate) fn hermite_extrema(y0: f64, d0: f64, y1: f64, d1: f64) -> (f64, f64) {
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

/// Minimum and maximum of the quintic Hermite interpolant with values `y0, y1`, scaled
/// slopes `d0, d1` (`dy/dθ`) and scaled curvatures `s0, s1` (`d²y/dθ²`) on `[0, 1]`, ends
/// included. Its error on a smooth `y` is `O(h^6)` against the cubic's `O(h^4)` (over an 8 ms
/// step of a 10 Hz cosine, at most 3.5e-7 of its amplitude against 1.7e-4, and 3e-7 at its
/// crest). Like [`hermite_extrema`], a step whose slope has the same sign at both ends has no
/// interior extremum worth resolving; otherwise one stationary point is resolved, the root of
/// the slope between the ends (Newton kept inside a shrinking bracket). A quintic may turn more
/// than once inside a step; on the smooth steps this serves (none starts with a transient) it
/// turns once.
#[inline(always)]
pub(crate) fn quintic_hermite_extrema(
    (y0, d0, s0): (f64, f64, f64),
    (y1, d1, s1): (f64, f64, f64),
) -> (f64, f64) {
    let (mut lo, mut hi) = (y0.min(y1), y0.max(y1));
    if d0 * d1 > 0.0 || d0 == d1 {
        return (lo, hi);
    }
    let a = y1 - y0 - d0 - 0.5 * s0;
    let b = d1 - d0 - s0;
    let c = s1 - s0;
    let k = [
        y0,
        d0,
        0.5 * s0,
        10.0 * a - 4.0 * b + 0.5 * c,
        -15.0 * a + 7.0 * b - c,
        6.0 * a - 3.0 * b + 0.5 * c,
    ];
    let value = |t: f64| k[0] + t * (k[1] + t * (k[2] + t * (k[3] + t * (k[4] + t * k[5]))));
    let slope = |t: f64| {
        let d = k[1] + t * (2.0 * k[2] + t * (3.0 * k[3] + t * (4.0 * k[4] + t * 5.0 * k[5])));
        let dd = 2.0 * k[2] + t * (6.0 * k[3] + t * (12.0 * k[4] + t * 20.0 * k[5]));
        (d, dd)
    };
    // The slope goes from the sign of d0 at 0 to that of d1 at 1.
    let rising = d0 > 0.0 || (d0 == 0.0 && d1 < 0.0);
    let t = stationary_point(0.0, 1.0, rising, 1e-10, slope);
    let y = value(t);
    lo = lo.min(y);
    hi = hi.max(y);
    (lo, hi)
}

/// The stationary point in `[a0, b0]` of a function whose slope and curvature `slope2` gives,
/// where the slope changes sign (from positive to negative when `rising`): Newton kept inside
/// a bracket that shrinks on every iterate (bisection where Newton leaves it), until the point
/// is known to `tol`.
#[inline(always)]
pub(crate) fn stationary_point(
    a0: f64,
    b0: f64,
    rising: bool,
    tol: f64,
    slope2: impl Fn(f64) -> (f64, f64),
) -> f64 {
    let (mut a, mut b) = (a0, b0);
    let mut x = 0.5 * (a + b);
    for _ in 0..60 {
        let (s, ds) = slope2(x);
        // The stationary point lies right of `x` while the slope has its sign at `a0`.
        if (s > 0.0) == rising {
            a = x;
        } else {
            b = x;
        }
        let newton = x - s / ds;
        let next = if ds != 0.0 && newton > a && newton < b {
            newton
        } else {
            0.5 * (a + b)
        };
        let done = (next - x).abs() <= tol || b - a <= tol;
        x = next;
        if done {
            break;
        }
    }
    x
}

/// `∫_0^1 H(θ)² dθ` of the cubic Hermite `H` with values `y0, y1` and scaled slopes `d0, d1`
/// (`dy/dθ`) at `θ = 0, 1`: the quadratic form of the Hermite basis' Gram matrix (entries
/// 13/35, 9/70, 11/210, 13/420, 1/105, 1/140). Exact for cubics; for a smooth `y` its error is
/// `O(h^4)` against the trapezoid's `O(h^2)`.
#[inline(always)]
pub(crate) fn hermite_square_integral(y0: f64, d0: f64, y1: f64, d1: f64) -> f64 {
    13.0 / 35.0 * (y0 * y0 + y1 * y1)
        + 9.0 / 35.0 * y0 * y1
        + 11.0 / 105.0 * (y0 * d0 - y1 * d1)
        + 13.0 / 210.0 * (y1 * d0 - y0 * d1)
        + 1.0 / 105.0 * (d0 * d0 + d1 * d1)
        - 1.0 / 70.0 * d0 * d1
}

/// Power-basis coefficients `[c0, c1, c2, c3]` of the cubic Hermite with values `y0, y1` and
/// scaled slopes `d0, d1` (`dy/dθ`) at `θ = 0, 1`.
fn hermite_coefficients(y0: f64, d0: f64, y1: f64, d1: f64) -> [f64; 4] {
    [
        y0,
        d0,
        3.0 * (y1 - y0) - 2.0 * d0 - d1,
        2.0 * (y0 - y1) + d0 + d1,
    ]
}

/// The part of a step's input polynomial that its cubic Hermite misses: the power-basis
/// coefficients of `V(θ) - H_V(θ)`, where `V = Σ_k p_k θ^k` (`p` the input's θ-coefficients,
/// `n` of them) and `H_V` the cubic Hermite of `V` from its end values and slopes, with a
/// bound on its size: `|V - H_V| <= bound θ²(1-θ)²` on `[0, 1]` (the difference has double
/// roots at both ends). Zero for inputs of degree three or less.
pub(crate) fn input_residual<const N: usize>(p: &[f64; N], n: usize) -> ([f64; N], f64) {
    let mut e = [0.0; N];
    if n <= 4 {
        return (e, 0.0);
    }
    if n == 5 {
        // V - H_V = p_4 θ² (1 - θ)².
        e[2] = p[4];
        e[3] = -2.0 * p[4];
        e[4] = p[4];
        return (e, p[4].abs());
    }
    let v0 = p[0];
    let d0 = p[1];
    let v1: f64 = p[..n].iter().sum();
    let d1: f64 = p[..n].iter().enumerate().map(|(k, c)| k as f64 * c).sum();
    let h = hermite_coefficients(v0, d0, v1, d1);
    for k in 0..n {
        e[k] = p[k] - if k < 4 { h[k] } else { 0.0 };
    }
    (e, residual_bound(&e, n))
}

/// `Σ |q_k|` of `Q = E / (θ² (1 - θ)²)`, by division of `E / θ²` by `θ² - 2θ + 1`.
fn residual_bound<const N: usize>(e: &[f64; N], n: usize) -> f64 {
    let mut rem = [0.0; N];
    rem[..n - 2].copy_from_slice(&e[2..n]);
    let mut bound = 0.0;
    for k in (2..n - 2).rev() {
        let q = rem[k];
        rem[k - 1] += 2.0 * q;
        rem[k - 2] -= q;
        bound += q.abs();
    }
    bound
}

/// Whether `g(θ) = H(θ) + σ E(θ)` comes within `margin_fraction` of its larger end value of
/// zero inside `(0, 1)`, where `H` is the cubic Hermite from `g0, d0, g1, d1` and `E` the
/// residual of the road input `p` (`n` θ-coefficients) that [`input_residual`] gives, `σ = ±1`
/// its sign in `g`: the screen of a step whose road input has more shape than a cubic (short
/// waves under a point contact). The residual is known exactly, so it is added to the Hermite
/// model rather than guessed from the ends; when it is negligible (below 1e-3 of the larger
/// end value) this is [`hermite_dips`].
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn dips_with_input<const N: usize>(
    g0: f64,
    d0: f64,
    g1: f64,
    d1: f64,
    margin_fraction: f64,
    p: &[f64; N],
    n: usize,
    sigma: f64,
) -> bool {
    if hermite_dips(g0, d0, g1, d1, margin_fraction) {
        return true;
    }
    if n <= 4 {
        return false;
    }
    let scale = g0.max(g1);
    // A cheap bound first: |p_4| is the whole residual for five nodes.
    if n == 5 && p[4].abs() / 16.0 <= 1e-3 * scale {
        return false;
    }
    let (e, bound) = input_residual(p, n);
    if bound / 16.0 <= 1e-3 * scale {
        return false;
    }
    let margin = margin_fraction * scale;
    let c = hermite_coefficients(g0, d0, g1, d1);
    let mut poly = [0.0; N];
    for k in 0..n.max(4) {
        poly[k] = sigma * e[k] + if k < 4 { c[k] } else { 0.0 };
    }
    (1..16).any(|i| {
        let th = i as f64 / 16.0;
        let mut v = 0.0;
        for k in (0..n.max(4)).rev() {
            v = v * th + poly[k];
        }
        v < margin
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A quintic's extrema come back from its ends' values, slopes and curvatures; a 10 Hz
    /// cosine's crest inside an 8 ms step to well within what a cubic Hermite gives.
    #[test]
    fn the_quintic_hermite_finds_the_turn_of_a_quintic_and_of_a_cosine() {
        // A quintic is its own quintic Hermite: its extrema come back to rounding.
        let c = [0.3, 1.7, -2.0, -4.1, 2.2, 0.9];
        let p = |t: f64| c.iter().rev().fold(0.0, |acc, &k| acc * t + k);
        let dp = |t: f64| (1..6).rev().fold(0.0, |acc, n| acc * t + n as f64 * c[n]);
        let ddp = |t: f64| {
            (2..6)
                .rev()
                .fold(0.0, |acc, n| acc * t + (n * (n - 1)) as f64 * c[n])
        };
        let (lo, hi) =
            quintic_hermite_extrema((p(0.0), dp(0.0), ddp(0.0)), (p(1.0), dp(1.0), ddp(1.0)));
        let dense = (0..=100_000).map(|i| p(i as f64 / 100_000.0));
        let (dlo, dhi) = dense.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
        assert!(
            (lo - dlo).abs() < 1e-12 && (hi - dhi).abs() < 1e-9,
            "{lo} {hi} vs {dlo} {dhi}"
        );
        // A 10 Hz cosine of 5 cm over an 8 ms step across its crest: within 5e-8 m, where the
        // cubic Hermite is off by more than 1e-6 m.
        let (a, w, h, t0) = (0.05, std::f64::consts::TAU * 10.0, 0.008, -0.003);
        let y = |t: f64| a * (w * t).cos();
        let dy = |t: f64| -a * w * (w * t).sin() * h;
        let ddy = |t: f64| -a * w * w * (w * t).cos() * h * h;
        let (t1, exact) = (t0 + h, a);
        let (_, hi5) = quintic_hermite_extrema((y(t0), dy(t0), ddy(t0)), (y(t1), dy(t1), ddy(t1)));
        let (_, hi3) = hermite_extrema(y(t0), dy(t0), y(t1), dy(t1));
        assert!((hi5 - exact).abs() < 5e-8, "quintic {:e}", hi5 - exact);
        assert!((hi3 - exact).abs() > 1e-7, "cubic {:e}", hi3 - exact);
    }

    /// The integral of a squared cubic from its end values and slopes equals the integral of
    /// its square summed term by term (`∫ θ^k = 1 / (k + 1)`), for several cubics; for `cos θ`
    /// it is 40 times closer than the trapezoid.
    #[test]
    fn the_square_of_a_cubic_is_integrated_exactly() {
        for c in [
            [1.0, 0.0, 0.0, 0.0],
            [0.3, -2.0, 1.5, 0.7],
            [-1.0, 4.0, -6.0, 2.5],
            [2.0, 0.1, -0.2, -3.0],
        ] {
            let y = |t: f64| c[0] + t * (c[1] + t * (c[2] + t * c[3]));
            let dy = |t: f64| c[1] + t * (2.0 * c[2] + t * 3.0 * c[3]);
            let mut exact = 0.0;
            for i in 0..4 {
                for j in 0..4 {
                    exact += c[i] * c[j] / (i + j + 1) as f64;
                }
            }
            let got = hermite_square_integral(y(0.0), dy(0.0), y(1.0), dy(1.0));
            assert!(
                (got - exact).abs() < 1e-13 * exact.abs().max(1.0),
                "{got} vs {exact}"
            );
        }
        // cos θ on [0, 1]: ∫ cos² = 1/2 + sin(2)/4; the trapezoid is off by 8e-2.
        let exact = 0.5 + 2f64.sin() / 4.0;
        let (c1, s1) = (1f64.cos(), 1f64.sin());
        let got = hermite_square_integral(1.0, 0.0, c1, -s1);
        let trapezoid = 0.5 * (1.0 + c1 * c1);
        assert!((got - exact).abs() < 2.5e-3, "{got} vs {exact}");
        assert!((got - exact).abs() < 0.05 * (trapezoid - exact).abs());
    }

    /// A quartic input `1 + 2θ + 3θ² + 4θ³ + 5θ⁴` differs from its cubic Hermite by exactly
    /// `5 θ² (1 - θ)²`.
    #[test]
    fn the_residual_of_a_quartic_is_its_leading_term_times_the_double_roots() {
        let p = [1.0, 2.0, 3.0, 4.0, 5.0, 0.0, 0.0, 0.0];
        let (e, bound) = input_residual(&p, 5);
        assert_eq!(e[..5], [0.0, 0.0, 5.0, -10.0, 5.0]);
        assert_eq!(bound, 5.0);
        // The general path (as if the input had six nodes with a zero top coefficient).
        let (e6, bound6) = input_residual(&p, 6);
        assert_eq!(e6[..6], [0.0, 0.0, 5.0, -10.0, 5.0, 0.0]);
        assert_eq!(bound6, 5.0);
        // Degree three or less: nothing is missed.
        assert_eq!(input_residual(&[1.0, 2.0, 3.0, 4.0, 0.0, 0.0], 4).1, 0.0);
    }

    /// Degree 7 (8 nodes): the bound holds at every point of the step.
    #[test]
    fn the_residual_bound_holds_for_eight_nodes() {
        let p = [0.3, -1.0, 2.0, 5.0, -7.0, 3.0, 1.5, -0.5];
        let (e, bound) = input_residual(&p, 8);
        for i in 0..=100 {
            let t = i as f64 / 100.0;
            let v: f64 = e.iter().rev().fold(0.0, |acc, c| acc * t + c);
            assert!(
                v.abs() <= bound * t * t * (1.0 - t) * (1.0 - t) + 1e-12,
                "θ {t}"
            );
        }
    }

    /// `Rbar` level at both ends with level slopes (the Hermite sees a constant 10), and a road
    /// input whose quartic part pulls it down by 16 in the middle: only the screen with the
    /// input's residual sees the dip.
    #[test]
    fn a_dip_made_by_the_road_input_is_seen() {
        let p = [0.0, 0.0, 0.0, 0.0, -256.0, 0.0, 0.0, 0.0];
        assert!(!hermite_dips(10.0, 0.0, 10.0, 0.0, 0.25));
        assert!(dips_with_input(10.0, 0.0, 10.0, 0.0, 0.25, &p, 5, 1.0));
        // In flight the sign flips: the same input lifts `-Rbar`, no dip.
        assert!(!dips_with_input(10.0, 0.0, 10.0, 0.0, 0.25, &p, 5, -1.0));
        // The same input written with eight nodes goes through the general residual.
        assert!(dips_with_input(10.0, 0.0, 10.0, 0.0, 0.25, &p, 8, 1.0));
    }
}

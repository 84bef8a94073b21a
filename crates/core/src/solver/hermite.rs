//! Cubic Hermite models of a quantity over one step from its end values and slopes: the cheap
//! screens that decide whether a step needs its dense output (a dip of `Rbar_j` towards zero,
//! a peak above the recorded one) and the interior extrema of slow quantities.

/// Whether a cubic with values `g0, g1 >= 0` and scaled slopes `d0, d1` (`dg/dθ`) comes
/// within `margin_fraction` of its larger end value of zero inside `(0, 1)`.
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

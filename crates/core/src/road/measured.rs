//! A measured track: heights at sample distances, interpolated in between.
//!
//! With samples `(x_i, z_i)`, `x_0 < x_1 < ... < x_{N-1}`, the profile is
//!
//! ```text
//! z_D(x) = 0              x < x_0
//! z_D(x) = p_i(x)         x_i <= x <= x_{i+1}
//! z_D(x) = z_{N-1}        x > x_{N-1}
//! ```
//!
//! with `p_i` the chosen [`Interpolation`] between samples `i` and `i + 1`:
//!
//! - [`Interpolation::Linear`]: `p_i(x) = z_i + (z_{i+1} - z_i) (x - x_i) / (x_{i+1} - x_i)`.
//! - [`Interpolation::Cubic`]: the natural cubic spline through the samples (`C²`: height,
//!   slope and curvature continuous at the samples, zero curvature at both ends).
//!
//! **Linear is the default (the data as measured); cubic is offered.** The tyre of MODEL.md has
//! a damper, so the road reaches the wheel through its velocity `V dz_D/dx`. A linear
//! interpolant has no curvature between samples and a slope jump at every sample: the road's
//! curvature arrives as a saw-tooth in `Rbar_j` (jumps of `c_L V Δ(dz/dx)` at the samples, the
//! missing `c_L V² z''` in between), which near lift-off makes the wheel leave and land at
//! many samples. The solver stops at every sample and resolves that exactly; the spline keeps
//! the road velocity continuous instead. Both reproduce the published sine road from 1 cm
//! samples (`tests/roads.rs`).
//!
//! **Outside the samples.** Before the first sample the road is the level plane `z_D = 0` on
//! which the vehicle starts at rest (MODEL.md section 5), so a first sample off zero is a step
//! at `x_0`; after the last sample the road stays level at the last height, so the end of the
//! data does not add a step of its own.
//!
//! Every sample is a kink (for the spline: the third derivative jumps), declared to the
//! solver, which stops at each. Between samples the profile is a polynomial of degree at most
//! three, which the solver's default 5-node input interpolation represents exactly, so
//! [`Profile::min_wavelength_m`] is `inf`.

use std::sync::Arc;

use thiserror::Error;

use super::{Profile, Side};

/// Why samples cannot make a measured profile. Sample numbers count from 1.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum MeasuredError {
    /// Fewer than two samples.
    #[error("{count} sample{}: give at least two", if *.count == 1 { "" } else { "s" })]
    TooFew {
        /// Number of samples given.
        count: usize,
    },
    /// A height column has another length than `x_m`.
    #[error("`{column}` has {len} values but `x_m` has {x_len}: give one of each per sample")]
    Lengths {
        /// The height column.
        column: &'static str,
        /// Its length.
        len: usize,
        /// Length of `x_m`.
        x_len: usize,
    },
    /// A value is NaN or infinite.
    #[error("sample {sample}: `{column}` = {value} is not a finite number")]
    NonFinite {
        /// Sample number, from 1.
        sample: usize,
        /// Column of the value (`x_m`, `z_left_m`, ...).
        column: &'static str,
        /// The value.
        value: f64,
    },
    /// `x_m` does not increase strictly from one sample to the next.
    #[error(
        "sample {sample}: x_m = {x_m} is not greater than x_m = {previous_m} of the sample before: sort the samples by x_m and remove duplicates"
    )]
    NotIncreasing {
        /// Sample number, from 1.
        sample: usize,
        /// Its distance [m].
        x_m: f64,
        /// Distance of the sample before [m].
        previous_m: f64,
    },
    /// A height beyond `±MAX_HEIGHT_M`, or a segment steeper than `MAX_SLOPE`.
    #[error("sample {sample}: `{column}` {what}")]
    OutOfRange {
        /// Sample number, from 1.
        sample: usize,
        /// Column of the value.
        column: &'static str,
        /// What is wrong, with the value and the limit.
        what: String,
    },
}

/// Largest height of a measured sample [m] (the limit of every road height).
pub const MAX_HEIGHT_M: f64 = 1.0;

/// Steepest segment between two samples [m/m]: a rise of 10 m per m (84°). Steeper
/// "profiles" are vertical edges, for which the tyre damper's force grows without bound
/// (1e16 N at samples 1e-12 m apart); a kerb is the `step` obstacle.
pub const MAX_SLOPE: f64 = 10.0;

/// How a measured profile runs between its samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Interpolation {
    /// Straight lines: the slope jumps at every sample (the default).
    #[default]
    Linear,
    /// The natural cubic spline: continuous slope and curvature.
    Cubic,
}

/// One measured track: samples `(x_i, z_i)` and their interpolation (see the module
/// documentation).
#[derive(Clone, PartialEq)]
pub struct Measured {
    x: Arc<[f64]>,
    z: Arc<[f64]>,
    interpolation: Interpolation,
    /// Per interval `i`, with `t = x - x_i`: `z = z_i + t (b_i + t (c_i + t d_i))`.
    b: Vec<f64>,
    c: Vec<f64>,
    d: Vec<f64>,
    /// `∫ z ds` from `x_0` to `x_i` [m²], per sample.
    integral: Vec<f64>,
}

impl std::fmt::Debug for Measured {
    // A measured track can hold millions of samples: show its extent, not its content.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Measured")
            .field("samples", &self.x.len())
            .field("from_m", &self.x[0])
            .field("to_m", &self.x[self.x.len() - 1])
            .field("interpolation", &self.interpolation)
            .finish()
    }
}

/// Checks that `x` increases strictly and that `x` and every height column are finite and of
/// equal length.
pub(crate) fn check_samples(
    x: &[f64],
    columns: &[(&'static str, &[f64])],
) -> Result<(), MeasuredError> {
    if x.len() < 2 {
        return Err(MeasuredError::TooFew { count: x.len() });
    }
    for &(column, z) in columns {
        if z.len() != x.len() {
            return Err(MeasuredError::Lengths {
                column,
                len: z.len(),
                x_len: x.len(),
            });
        }
    }
    for i in 0..x.len() {
        let bad = |column, value: f64| MeasuredError::NonFinite {
            sample: i + 1,
            column,
            value,
        };
        if !x[i].is_finite() {
            return Err(bad("x_m", x[i]));
        }
        for &(column, z) in columns {
            if !z[i].is_finite() {
                return Err(bad(column, z[i]));
            }
        }
        if i > 0 && x[i] <= x[i - 1] {
            return Err(MeasuredError::NotIncreasing {
                sample: i + 1,
                x_m: x[i],
                previous_m: x[i - 1],
            });
        }
        for &(column, z) in columns {
            let range = |what: String| MeasuredError::OutOfRange {
                sample: i + 1,
                column,
                what,
            };
            if z[i].abs() > MAX_HEIGHT_M {
                return Err(range(format!(
                    "= {} m: expected a height from -1 to 1 m",
                    crate::error::Shown(z[i])
                )));
            }
            if i > 0 {
                let slope = (z[i] - z[i - 1]) / (x[i] - x[i - 1]);
                if slope.abs() > MAX_SLOPE {
                    return Err(range(format!(
                        "rises by {} m over {} m from the sample before (slope {}): expected a slope of at most 10 m/m; a vertical edge is the `step` obstacle",
                        crate::error::Shown(z[i] - z[i - 1]),
                        crate::error::Shown(x[i] - x[i - 1]),
                        crate::error::Shown(slope)
                    )));
                }
            }
        }
    }
    Ok(())
}

/// Checks the columns of a measured road as [`Measured::pair`] does, without building it:
/// `x_m` strictly increasing, every value finite, equal lengths, at least two samples.
pub fn check_columns(
    x_m: &[f64],
    z_left_m: &[f64],
    z_right_m: &[f64],
) -> Result<(), MeasuredError> {
    check_samples(x_m, &[("z_left_m", z_left_m), ("z_right_m", z_right_m)])
}

impl Measured {
    /// A measured track from distances `x_m` [m] (strictly increasing) and heights `z_m` [m].
    pub fn new(
        x_m: impl Into<Arc<[f64]>>,
        z_m: impl Into<Arc<[f64]>>,
        interpolation: Interpolation,
    ) -> Result<Self, MeasuredError> {
        let (x, z) = (x_m.into(), z_m.into());
        check_samples(&x, &[("z_m", &z)])?;
        Ok(Self::unchecked(x, z, interpolation))
    }

    /// Both tracks of a measured road sharing one distance column; errors name `x_m`,
    /// `z_left_m` or `z_right_m`.
    pub fn pair(
        x_m: impl Into<Arc<[f64]>>,
        z_left_m: impl Into<Arc<[f64]>>,
        z_right_m: impl Into<Arc<[f64]>>,
        interpolation: Interpolation,
    ) -> Result<(Self, Self), MeasuredError> {
        let (x, l, r) = (x_m.into(), z_left_m.into(), z_right_m.into());
        check_samples(&x, &[("z_left_m", &l), ("z_right_m", &r)])?;
        Ok((
            Self::unchecked(Arc::clone(&x), l, interpolation),
            Self::unchecked(x, r, interpolation),
        ))
    }

    fn unchecked(x: Arc<[f64]>, z: Arc<[f64]>, interpolation: Interpolation) -> Self {
        let n = x.len();
        let h: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
        let slope: Vec<f64> = z
            .windows(2)
            .zip(&h)
            .map(|(z, h)| (z[1] - z[0]) / h)
            .collect();
        // Second derivatives at the samples: zero for lines and at the spline's ends.
        let mut m = vec![0.0; n];
        if interpolation == Interpolation::Cubic && n > 2 {
            // h_{i-1} M_{i-1} + 2 (h_{i-1} + h_i) M_i + h_i M_{i+1}
            //     = 6 (slope_i - slope_{i-1}),  i = 1 .. n - 2, by the Thomas algorithm.
            let mut diag = vec![0.0; n];
            let mut rhs = vec![0.0; n];
            for i in 1..n - 1 {
                diag[i] = 2.0 * (h[i - 1] + h[i]);
                rhs[i] = 6.0 * (slope[i] - slope[i - 1]);
                if i > 1 {
                    let w = h[i - 1] / diag[i - 1];
                    diag[i] -= w * h[i - 1];
                    rhs[i] -= w * rhs[i - 1];
                }
            }
            for i in (1..n - 1).rev() {
                m[i] = (rhs[i] - h[i] * m[i + 1]) / diag[i];
            }
        }
        let b: Vec<f64> = (0..n - 1)
            .map(|i| slope[i] - h[i] * (2.0 * m[i] + m[i + 1]) / 6.0)
            .collect();
        let c: Vec<f64> = (0..n - 1).map(|i| 0.5 * m[i]).collect();
        let d: Vec<f64> = (0..n - 1)
            .map(|i| (m[i + 1] - m[i]) / (6.0 * h[i]))
            .collect();
        let mut integral = vec![0.0; n];
        for i in 0..n - 1 {
            integral[i + 1] = integral[i] + piece_integral(z[i], b[i], c[i], d[i], h[i]);
        }
        Self {
            x,
            z,
            interpolation,
            b,
            c,
            d,
            integral,
        }
    }

    /// Distances of the samples [m].
    pub fn x_m(&self) -> &[f64] {
        &self.x
    }

    /// Heights of the samples [m].
    pub fn z_m(&self) -> &[f64] {
        &self.z
    }

    /// The interpolation between samples.
    pub fn interpolation(&self) -> Interpolation {
        self.interpolation
    }
}

/// `∫ z_i + b s + c s² + d s³ ds` from 0 to `t`.
#[inline]
fn piece_integral(z: f64, b: f64, c: f64, d: f64, t: f64) -> f64 {
    t * (z + t * (0.5 * b + t * (c / 3.0 + t * 0.25 * d)))
}

impl Profile for Measured {
    fn eval(&self, x_m: f64, side: Side) -> (f64, f64) {
        let (x, z) = (&*self.x, &*self.z);
        let last = x.len() - 1;
        if x_m < x[0] || (x_m == x[0] && side == Side::Before) {
            return (0.0, 0.0);
        }
        if x_m > x[last] || (x_m == x[last] && side == Side::After) {
            return (z[last], 0.0);
        }
        // The interval [x_i, x_{i+1}] holding x_m; at a sample, the one `side` asks for.
        let i = match side {
            Side::After => x.partition_point(|&v| v <= x_m),
            Side::Before => x.partition_point(|&v| v < x_m),
        } - 1;
        if self.interpolation == Interpolation::Linear {
            // Exact at both samples: (1 - t) z_i + t z_{i+1}.
            let t = (x_m - x[i]) / (x[i + 1] - x[i]);
            return ((1.0 - t) * z[i] + t * z[i + 1], self.b[i]);
        }
        let t = x_m - x[i];
        let (b, c, d) = (self.b[i], self.c[i], self.d[i]);
        (
            z[i] + t * (b + t * (c + t * d)),
            b + t * (2.0 * c + t * 3.0 * d),
        )
    }

    fn kinks(&self, from_m: f64, to_m: f64, out: &mut Vec<f64>) {
        let lo = self.x.partition_point(|&v| v <= from_m);
        let hi = self.x.partition_point(|&v| v <= to_m);
        if lo < hi {
            out.extend_from_slice(&self.x[lo..hi]);
        }
    }

    fn zero_before_m(&self) -> f64 {
        if self.z.iter().all(|&z| z == 0.0) {
            f64::INFINITY
        } else {
            self.x[0]
        }
    }

    /// The exact integral of the interpolant from `x_0` (0 before it, the last height times
    /// the distance past the last sample).
    fn integral_m2(&self, x_m: f64) -> Option<f64> {
        let (x, z) = (&*self.x, &*self.z);
        let last = x.len() - 1;
        if x_m <= x[0] {
            return Some(0.0);
        }
        if x_m >= x[last] {
            return Some(self.integral[last] + z[last] * (x_m - x[last]));
        }
        let i = x.partition_point(|&v| v <= x_m) - 1;
        let t = x_m - x[i];
        Some(self.integral[i] + piece_integral(z[i], self.b[i], self.c[i], self.d[i], t))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 5 m height and a 0.1 m rise over 1e-12 m (which gave tyre loads of 1e16 N) are
    /// refused naming the sample and column; a rise of 10 m/m is still a profile.
    #[test]
    fn heights_and_slopes_beyond_a_road_are_refused() {
        let lin = Interpolation::Linear;
        let e = Measured::new(vec![0.0, 1.0], vec![0.0, 5.0], lin).unwrap_err();
        assert!(
            matches!(
                &e,
                MeasuredError::OutOfRange {
                    sample: 2,
                    column: "z_m",
                    ..
                }
            ),
            "{e}"
        );
        assert!(
            e.to_string()
                .contains("= 5 m: expected a height from -1 to 1 m"),
            "{e}"
        );
        let e = Measured::pair(vec![0.0, 1e-12], vec![0.0, 0.1], vec![0.0, 0.0], lin).unwrap_err();
        assert!(
            e.to_string()
                .contains("`z_left_m` rises by 0.1 m over 1e-12 m"),
            "{e}"
        );
        assert!(Measured::new(vec![0.0, 0.01], vec![0.0, 0.1], lin).is_ok());
    }

    #[test]
    fn interpolates_linearly_and_takes_sides_at_samples() {
        let m = Measured::new(
            vec![1.0, 2.0, 4.0],
            vec![0.0, 0.1, -0.1],
            Interpolation::Linear,
        )
        .unwrap();
        assert_eq!(m.eval(0.5, Side::After), (0.0, 0.0));
        assert_eq!(m.eval(1.0, Side::Before), (0.0, 0.0));
        assert_eq!(m.eval(1.0, Side::After), (0.0, 0.1));
        let (z, dz) = m.eval(1.5, Side::After);
        assert!((z - 0.05).abs() < 1e-16 && dz == 0.1);
        assert_eq!(m.eval(2.0, Side::Before), (0.1, 0.1));
        assert_eq!(m.eval(2.0, Side::After), (0.1, -0.1));
        let (z, dz) = m.eval(3.0, Side::After);
        assert!(z.abs() < 1e-16 && dz == -0.1);
        assert_eq!(m.eval(4.0, Side::Before), (-0.1, -0.1));
        assert_eq!(m.eval(4.0, Side::After), (-0.1, 0.0));
        assert_eq!(m.eval(100.0, Side::After), (-0.1, 0.0));
        let mut k = vec![];
        m.kinks(f64::NEG_INFINITY, 3.0, &mut k);
        assert_eq!(k, [1.0, 2.0]);
        k.clear();
        m.kinks(1.0, 10.0, &mut k);
        assert_eq!(k, [2.0, 4.0]);
        assert_eq!(m.zero_before_m(), 1.0);
        assert_eq!(m.min_wavelength_m(), f64::INFINITY);
    }

    #[test]
    fn the_cubic_spline_is_smooth_and_close_to_a_smooth_profile() {
        let x: Vec<f64> = (0..=200).map(|i| i as f64 * 0.05).collect();
        let f = |x: f64| 0.03 * (0.9 * x).sin() + 0.01 * (2.3 * x).cos();
        let df = |x: f64| 0.027 * (0.9 * x).cos() - 0.023 * (2.3 * x).sin();
        let z: Vec<f64> = x.iter().map(|&x| f(x)).collect();
        let m = Measured::new(x.clone(), z, Interpolation::Cubic).unwrap();
        // Through the samples, slope continuous at them.
        for i in 1..200 {
            let (zb, db) = m.eval(x[i], Side::Before);
            let (za, da) = m.eval(x[i], Side::After);
            assert!((zb - f(x[i])).abs() < 1e-15 && za == f(x[i]), "{i}");
            assert!((db - da).abs() < 1e-12, "{i}: {db} {da}");
        }
        // Away from the natural ends, O(h^4) close to the function and O(h^3) in slope.
        for i in 0..1000 {
            let x = 1.0 + i as f64 * 0.008;
            let (z, dz) = m.eval(x, Side::After);
            assert!((z - f(x)).abs() < 1e-7 && (dz - df(x)).abs() < 1e-5, "{x}");
        }
        // Two samples: the spline is the line.
        let two = Measured::new(vec![0.0, 2.0], vec![0.0, 0.1], Interpolation::Cubic).unwrap();
        let (z, dz) = two.eval(1.0, Side::After);
        assert!((z - 0.05).abs() < 1e-16 && (dz - 0.05).abs() < 1e-16);
    }

    #[test]
    fn a_first_sample_off_zero_is_a_step() {
        let m = Measured::new(vec![0.0, 1.0], vec![0.02, 0.02], Interpolation::Cubic).unwrap();
        assert_eq!(m.eval(0.0, Side::Before), (0.0, 0.0));
        assert_eq!(m.eval(0.0, Side::After), (0.02, 0.0));
    }

    #[test]
    fn bad_samples_are_refused_with_their_number() {
        let e =
            Measured::new(vec![0.0, 1.0, 1.0], vec![0.0; 3], Interpolation::Linear).unwrap_err();
        assert_eq!(
            e,
            MeasuredError::NotIncreasing {
                sample: 3,
                x_m: 1.0,
                previous_m: 1.0
            }
        );
        assert!(e.to_string().contains("sort the samples"), "{e}");
        let e = Measured::new(vec![0.0, 2.0, 1.0], vec![0.0; 3], Interpolation::Cubic).unwrap_err();
        assert!(matches!(e, MeasuredError::NotIncreasing { sample: 3, .. }));
        let e = Measured::pair(
            vec![0.0, 1.0],
            vec![0.0, f64::NAN],
            vec![0.0, 0.0],
            Interpolation::Cubic,
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "sample 2: `z_left_m` = NaN is not a finite number"
        );
        let e = Measured::new(
            vec![0.0, f64::INFINITY],
            vec![0.0, 0.0],
            Interpolation::Cubic,
        )
        .unwrap_err();
        assert!(matches!(
            e,
            MeasuredError::NonFinite {
                sample: 2,
                column: "x_m",
                ..
            }
        ));
        let e = Measured::pair(
            vec![0.0, 1.0],
            vec![0.0],
            vec![0.0, 0.0],
            Interpolation::Cubic,
        )
        .unwrap_err();
        assert!(matches!(
            e,
            MeasuredError::Lengths {
                column: "z_left_m",
                ..
            }
        ));
        assert_eq!(
            Measured::new(vec![0.0], vec![0.0], Interpolation::Linear).unwrap_err(),
            MeasuredError::TooFew { count: 1 }
        );
    }
}

//! Single obstacles on a level road: half-sine bump, step (kerb), pothole and ramp.
//!
//! With `u = x - x0` the distance past the obstacle's start `x0`:
//!
//! | obstacle | `z_D` on the obstacle | after it | kinks |
//! |---|---|---|---|
//! | [`Bump`] | `h/2 (1 - cos(2 pi u / L))`, `0 <= u <= L` | 0 | `x0`, `x0 + L` (curvature jumps) |
//! | [`Step`] | `h` for `u >= 0` | `h` | `x0` (height jumps) |
//! | [`Pothole`], rectangular | `-d` for `0 <= u < L` | 0 | `x0`, `x0 + L` (height jumps) |
//! | [`Pothole`], cosine | `-d/2 (1 - cos(2 pi u / L))` | 0 | `x0`, `x0 + L` (curvature jumps) |
//! | [`Ramp`] | `h u / L`, `0 <= u <= L` | `h` | `x0`, `x0 + L` (slope jumps) |
//!
//! Every obstacle is 0 before `x0`. Where the height jumps (a step, the edges of a rectangular
//! pothole) the profile gives the height of each side and zero slope on both: the point-contact
//! tyre's spring sees the jump at once, and the impulse its damper would take from an
//! infinitely steep edge is not modelled (use a [`Ramp`] for a finite edge slope). At a jump
//! the solver stops, as at any kink, and restarts from the height after it.

use super::{Profile, Side, before, finite, level_outside, positive, push_in, sin_cos};
use crate::error::ParamError;

const HEIGHT: &str = "a finite height in metres";
const LENGTH: &str = "a finite length greater than zero";
const START: &str = "a finite distance in metres";

/// Half-sine (cosine) bump of height `h` and length `L` from `x0`:
/// `z_D = h/2 (1 - cos(2 pi (x - x0) / L))` on `[x0, x0 + L]`, 0 elsewhere.
///
/// Height and slope are continuous; the curvature jumps at both ends, which are declared as
/// kinks. Its shortest wavelength is `L`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bump {
    /// Height `h` [m]; negative is a dip.
    pub height_m: f64,
    /// Length `L` [m], positive.
    pub length_m: f64,
    /// Start distance `x0` [m].
    pub start_m: f64,
}

impl Bump {
    /// A validated bump; errors name `height_m`, `length_m` or `start_m`.
    pub fn new(height_m: f64, length_m: f64, start_m: f64) -> Result<Self, ParamError> {
        Ok(Self {
            height_m: finite("height_m", height_m, HEIGHT)?,
            length_m: positive("length_m", length_m, LENGTH)?,
            start_m: finite("start_m", start_m, START)?,
        })
    }
}

/// `h/2 (1 - cos(2 pi u / L))` and its slope, for `0 <= u <= L`.
fn cosine_pulse(h: f64, l: f64, u: f64) -> (f64, f64) {
    let k = std::f64::consts::TAU / l;
    let (s, c) = sin_cos(k * u);
    (0.5 * h * (1.0 - c), 0.5 * h * k * s)
}

/// `∫ h/2 (1 - cos(2 pi s / L)) ds` from 0 to `u` clipped to `[0, L]`:
/// `h/2 (u - sin(2 pi u / L) L / (2 pi))`, `h L / 2` past the end.
fn cosine_pulse_integral(h: f64, l: f64, u: f64) -> f64 {
    if u <= 0.0 {
        return 0.0;
    }
    if u >= l {
        return 0.5 * h * l;
    }
    let k = std::f64::consts::TAU / l;
    let (s, _) = sin_cos(k * u);
    0.5 * h * (u - s / k)
}

/// Whether `x` lies past the end `x1` of an obstacle (at `x1` itself: after it, from after).
#[inline]
fn past(x_m: f64, x1_m: f64, side: Side) -> bool {
    x_m > x1_m || (x_m == x1_m && side == Side::After)
}

impl Profile for Bump {
    fn eval(&self, x_m: f64, side: Side) -> (f64, f64) {
        let end = self.start_m + self.length_m;
        if before(x_m, self.start_m, side) || past(x_m, end, side) {
            return (0.0, 0.0);
        }
        cosine_pulse(self.height_m, self.length_m, x_m - self.start_m)
    }

    fn kinks(&self, from_m: f64, to_m: f64, out: &mut Vec<f64>) {
        if self.height_m != 0.0 {
            push_in(out, self.start_m, from_m, to_m);
            push_in(out, self.start_m + self.length_m, from_m, to_m);
        }
    }

    fn zero_before_m(&self) -> f64 {
        if self.height_m == 0.0 {
            f64::INFINITY
        } else {
            self.start_m
        }
    }

    fn flat_until_m(&self, x_m: f64) -> Option<f64> {
        let end = self.start_m + self.length_m;
        level_outside(x_m, self.start_m, end, self.height_m == 0.0)
    }

    fn min_wavelength_m(&self) -> f64 {
        if self.height_m == 0.0 {
            f64::INFINITY
        } else {
            self.length_m
        }
    }

    fn integral_m2(&self, x_m: f64) -> Option<f64> {
        Some(cosine_pulse_integral(
            self.height_m,
            self.length_m,
            x_m - self.start_m,
        ))
    }
}

/// Step (kerb) of height `h` at `x0`: `z_D = 0` before, `h` from `x0` on; negative `h` is a
/// step down.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// Height `h` [m] of the road after the step relative to before it.
    pub height_m: f64,
    /// Distance `x0` [m] of the edge.
    pub start_m: f64,
}

impl Step {
    /// A validated step; errors name `height_m` or `start_m`.
    pub fn new(height_m: f64, start_m: f64) -> Result<Self, ParamError> {
        Ok(Self {
            height_m: finite("height_m", height_m, HEIGHT)?,
            start_m: finite("start_m", start_m, START)?,
        })
    }
}

impl Profile for Step {
    fn eval(&self, x_m: f64, side: Side) -> (f64, f64) {
        if before(x_m, self.start_m, side) {
            (0.0, 0.0)
        } else {
            (self.height_m, 0.0)
        }
    }

    fn kinks(&self, from_m: f64, to_m: f64, out: &mut Vec<f64>) {
        if self.height_m != 0.0 {
            push_in(out, self.start_m, from_m, to_m);
        }
    }

    fn zero_before_m(&self) -> f64 {
        if self.height_m == 0.0 {
            f64::INFINITY
        } else {
            self.start_m
        }
    }

    fn flat_until_m(&self, x_m: f64) -> Option<f64> {
        level_outside(x_m, self.start_m, self.start_m, self.height_m == 0.0)
    }

    fn integral_m2(&self, x_m: f64) -> Option<f64> {
        Some(self.height_m * (x_m - self.start_m).max(0.0))
    }
}

/// Cross-section of a [`Pothole`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PotholeShape {
    /// Vertical edges and a flat bottom: `z_D = -d` over the whole length (the default).
    #[default]
    Rectangular,
    /// A smooth dip `z_D = -d/2 (1 - cos(2 pi u / L))`, deepest at the middle.
    Cosine,
}

/// Pothole of depth `d` and length `L` from `x0` (a negative pulse).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pothole {
    /// Depth `d` [m], zero or more (the bottom lies at `z_D = -d`).
    pub depth_m: f64,
    /// Length `L` [m] along the road, positive.
    pub length_m: f64,
    /// Distance `x0` [m] of its near edge.
    pub start_m: f64,
    /// Cross-section.
    pub shape: PotholeShape,
}

impl Pothole {
    /// A validated pothole; errors name `depth_m`, `length_m` or `start_m`.
    pub fn new(
        depth_m: f64,
        length_m: f64,
        start_m: f64,
        shape: PotholeShape,
    ) -> Result<Self, ParamError> {
        if !(depth_m.is_finite() && depth_m >= 0.0) {
            return Err(ParamError::Setting {
                name: "depth_m",
                value: depth_m,
                expected: "a finite depth of zero or more metres (a raised obstacle is a bump or a step)",
            });
        }
        Ok(Self {
            depth_m,
            length_m: positive("length_m", length_m, LENGTH)?,
            start_m: finite("start_m", start_m, START)?,
            shape,
        })
    }
}

impl Profile for Pothole {
    fn eval(&self, x_m: f64, side: Side) -> (f64, f64) {
        let end = self.start_m + self.length_m;
        if before(x_m, self.start_m, side) || past(x_m, end, side) {
            return (0.0, 0.0);
        }
        match self.shape {
            PotholeShape::Rectangular => (-self.depth_m, 0.0),
            PotholeShape::Cosine => cosine_pulse(-self.depth_m, self.length_m, x_m - self.start_m),
        }
    }

    fn kinks(&self, from_m: f64, to_m: f64, out: &mut Vec<f64>) {
        if self.depth_m != 0.0 {
            push_in(out, self.start_m, from_m, to_m);
            push_in(out, self.start_m + self.length_m, from_m, to_m);
        }
    }

    fn zero_before_m(&self) -> f64 {
        if self.depth_m == 0.0 {
            f64::INFINITY
        } else {
            self.start_m
        }
    }

    fn flat_until_m(&self, x_m: f64) -> Option<f64> {
        let end = self.start_m + self.length_m;
        let inside = x_m >= self.start_m && x_m < end;
        if inside && self.shape == PotholeShape::Rectangular {
            return Some(end);
        }
        level_outside(x_m, self.start_m, end, self.depth_m == 0.0)
    }

    fn min_wavelength_m(&self) -> f64 {
        match self.shape {
            PotholeShape::Cosine if self.depth_m != 0.0 => self.length_m,
            _ => f64::INFINITY,
        }
    }

    fn integral_m2(&self, x_m: f64) -> Option<f64> {
        let u = x_m - self.start_m;
        Some(match self.shape {
            PotholeShape::Rectangular => -self.depth_m * u.clamp(0.0, self.length_m),
            PotholeShape::Cosine => cosine_pulse_integral(-self.depth_m, self.length_m, u),
        })
    }
}

/// Ramp: a linear rise of `h` over the length `L` from `x0`, level at `h` after it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ramp {
    /// Rise `h` [m]; negative goes down.
    pub height_m: f64,
    /// Length `L` [m] of the incline, positive.
    pub length_m: f64,
    /// Start distance `x0` [m] of the incline.
    pub start_m: f64,
}

impl Ramp {
    /// A validated ramp; errors name `height_m`, `length_m` or `start_m`.
    pub fn new(height_m: f64, length_m: f64, start_m: f64) -> Result<Self, ParamError> {
        Ok(Self {
            height_m: finite("height_m", height_m, HEIGHT)?,
            length_m: positive("length_m", length_m, LENGTH)?,
            start_m: finite("start_m", start_m, START)?,
        })
    }
}

impl Profile for Ramp {
    fn eval(&self, x_m: f64, side: Side) -> (f64, f64) {
        let end = self.start_m + self.length_m;
        if before(x_m, self.start_m, side) {
            return (0.0, 0.0);
        }
        if past(x_m, end, side) {
            return (self.height_m, 0.0);
        }
        let slope = self.height_m / self.length_m;
        (slope * (x_m - self.start_m), slope)
    }

    fn kinks(&self, from_m: f64, to_m: f64, out: &mut Vec<f64>) {
        if self.height_m != 0.0 {
            push_in(out, self.start_m, from_m, to_m);
            push_in(out, self.start_m + self.length_m, from_m, to_m);
        }
    }

    fn zero_before_m(&self) -> f64 {
        if self.height_m == 0.0 {
            f64::INFINITY
        } else {
            self.start_m
        }
    }

    fn flat_until_m(&self, x_m: f64) -> Option<f64> {
        let end = self.start_m + self.length_m;
        level_outside(x_m, self.start_m, end, self.height_m == 0.0)
    }

    /// `h u² / (2 L)` on the incline, `h (u - L / 2)` after it (`u = x - x0`).
    fn integral_m2(&self, x_m: f64) -> Option<f64> {
        let u = (x_m - self.start_m).max(0.0);
        let l = self.length_m;
        Some(if u <= l {
            self.height_m * u * u / (2.0 * l)
        } else {
            self.height_m * (u - 0.5 * l)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kinks(p: &dyn Profile) -> Vec<f64> {
        let mut k = vec![];
        p.kinks(f64::NEG_INFINITY, 1e9, &mut k);
        k
    }

    /// Central difference of the height, against the slope the profile reports.
    fn check_slope(p: &dyn Profile, x: f64) {
        let e = 1e-6;
        let (z1, _) = p.eval(x - e, Side::After);
        let (z2, _) = p.eval(x + e, Side::After);
        let (_, dz) = p.eval(x, Side::After);
        assert!(((z2 - z1) / (2.0 * e) - dz).abs() < 1e-6, "{p:?} at {x}");
    }

    #[test]
    fn bump_is_a_smooth_half_sine_with_declared_ends() {
        let b = Bump::new(0.1, 2.0, 5.0).unwrap();
        assert_eq!(b.eval(5.0, Side::Before), (0.0, 0.0));
        assert_eq!(b.eval(5.0, Side::After), (0.0, 0.0));
        let (z, dz) = b.eval(6.0, Side::After);
        assert!((z - 0.1).abs() < 1e-15 && dz.abs() < 1e-15);
        let (z, dz) = b.eval(5.5, Side::After);
        assert!((z - 0.05).abs() < 1e-15);
        assert!((dz - 0.05 * std::f64::consts::PI).abs() < 1e-14);
        let (z, dz) = b.eval(7.0, Side::Before);
        assert!(z.abs() < 1e-15 && dz.abs() < 1e-14);
        assert_eq!(b.eval(7.0, Side::After), (0.0, 0.0));
        for x in [5.3, 6.2, 6.9] {
            check_slope(&b, x);
        }
        assert_eq!(kinks(&b), [5.0, 7.0]);
        assert_eq!((b.zero_before_m(), b.min_wavelength_m()), (5.0, 2.0));
        let flat = Bump::new(0.0, 2.0, 5.0).unwrap();
        assert!(kinks(&flat).is_empty() && flat.zero_before_m() == f64::INFINITY);
    }

    #[test]
    fn step_jumps_at_its_edge() {
        let s = Step::new(0.12, 3.0).unwrap();
        assert_eq!(s.eval(3.0, Side::Before), (0.0, 0.0));
        assert_eq!(s.eval(3.0, Side::After), (0.12, 0.0));
        assert_eq!(s.eval(100.0, Side::After), (0.12, 0.0));
        assert_eq!(s.eval(2.999, Side::After), (0.0, 0.0));
        assert_eq!(kinks(&s), [3.0]);
        let down = Step::new(-0.05, 3.0).unwrap();
        assert_eq!(down.eval(4.0, Side::After), (-0.05, 0.0));
        assert_eq!(s.zero_before_m(), 3.0);
        assert_eq!(s.min_wavelength_m(), f64::INFINITY);
    }

    #[test]
    fn potholes_dip_by_their_depth() {
        let r = Pothole::new(0.08, 0.5, 10.0, PotholeShape::Rectangular).unwrap();
        assert_eq!(r.eval(10.0, Side::Before), (0.0, 0.0));
        assert_eq!(r.eval(10.0, Side::After), (-0.08, 0.0));
        assert_eq!(r.eval(10.25, Side::After), (-0.08, 0.0));
        assert_eq!(r.eval(10.5, Side::Before), (-0.08, 0.0));
        assert_eq!(r.eval(10.5, Side::After), (0.0, 0.0));
        assert_eq!(kinks(&r), [10.0, 10.5]);
        assert_eq!(r.min_wavelength_m(), f64::INFINITY);
        let c = Pothole::new(0.08, 0.5, 10.0, PotholeShape::Cosine).unwrap();
        let (z, dz) = c.eval(10.25, Side::After);
        assert!((z + 0.08).abs() < 1e-15 && dz.abs() < 1e-13);
        check_slope(&c, 10.1);
        assert_eq!(kinks(&c), [10.0, 10.5]);
        assert_eq!(c.min_wavelength_m(), 0.5);
    }

    #[test]
    fn ramp_rises_linearly_then_stays() {
        let r = Ramp::new(0.2, 4.0, 1.0).unwrap();
        assert_eq!(r.eval(1.0, Side::Before), (0.0, 0.0));
        assert_eq!(r.eval(1.0, Side::After), (0.0, 0.05));
        assert_eq!(r.eval(3.0, Side::After), (0.1, 0.05));
        assert_eq!(r.eval(5.0, Side::Before), (0.2, 0.05));
        assert_eq!(r.eval(5.0, Side::After), (0.2, 0.0));
        assert_eq!(r.eval(50.0, Side::After), (0.2, 0.0));
        assert_eq!(kinks(&r), [1.0, 5.0]);
        let mut k = vec![];
        r.kinks(1.0, 5.0, &mut k);
        assert_eq!(k, [5.0], "kinks are reported in (from, to]");
    }

    #[test]
    fn bad_parameters_are_named() {
        let name = |e: ParamError| match e {
            ParamError::Setting { name, .. } => name,
            other => panic!("{other:?}"),
        };
        assert_eq!(name(Bump::new(f64::NAN, 1.0, 0.0).unwrap_err()), "height_m");
        assert_eq!(name(Bump::new(0.1, 0.0, 0.0).unwrap_err()), "length_m");
        assert_eq!(
            name(Bump::new(0.1, 1.0, f64::INFINITY).unwrap_err()),
            "start_m"
        );
        assert_eq!(name(Step::new(f64::INFINITY, 0.0).unwrap_err()), "height_m");
        let e = Pothole::new(-0.1, 1.0, 0.0, PotholeShape::Cosine).unwrap_err();
        assert!(
            e.to_string()
                .contains("`depth_m` = -0.1: expected a finite depth"),
            "{e}"
        );
        assert_eq!(
            name(Pothole::new(0.1, -1.0, 0.0, PotholeShape::Cosine).unwrap_err()),
            "length_m"
        );
        assert_eq!(name(Ramp::new(0.1, f64::NAN, 0.0).unwrap_err()), "length_m");
    }
}

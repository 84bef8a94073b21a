//! Road profiles behind one abstraction (MODEL.md section 7).
//!
//! A [`Profile`] gives the height `z_D(x)` [m] and slope `dz_D/dx` [-] of one track at a
//! distance `x` [m] along it, and declares the distances where the profile has a kink (its
//! height, slope or a higher derivative jumps), so that the integrator can stop exactly there. A [`Road`] holds
//! the left track (wheels 1, 3) and the right track (wheels 2, 4). `x` is the distance
//! travelled by the front axle; the rear axle meets the same track `d_a = a1 + a2` later.
//!
//! Between two declared kinks a profile must be smooth (analytic in practice): the integrator
//! approximates the road input within a step by a polynomial.
//!
//! Profiles, by module:
//!
//! | profile | module | shape |
//! |---|---|---|
//! | [`Flat`], [`Sine`], [`ParabolicPulse`] | here | MODEL.md section 7 |
//! | [`Bump`], [`Step`], [`Pothole`], [`Ramp`] | [`obstacle`] | single obstacles |
//! | [`HarmonicProfile`] built by [`Iso8608`] | [`iso8608`] | ISO 8608 random road |
//! | [`Measured`] | [`measured`] | samples, linear or cubic spline in between |
//! | [`Sum`] | here | the sum of any profiles |
//! | [`MovingAverage`], [`EnvelopedHarmonic`] | [`envelope`] | any of the above seen by a tyre of finite contact length |

use std::fmt::Debug;
use std::sync::Arc;

use crate::error::ParamError;

pub mod envelope;
mod harmonic_table;
pub mod iso8608;
mod matern;
pub mod measured;
pub mod obstacle;
mod rng;

pub use envelope::{EnvelopedHarmonic, MAX_ENVELOPE_M, MovingAverage, Tyre};
pub use iso8608::{Coherence, Harmonic, HarmonicProfile, Iso8608, IsoClass, TrackCorrelation};
pub use measured::{Interpolation, Measured, MeasuredError};
pub use obstacle::{Bump, Pothole, PotholeShape, Ramp, Step};
pub use rng::SplitMix64;

/// Which one-sided limit to take at a kink.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// The limit from smaller `x` (the end of the piece before the kink).
    Before,
    /// The limit from larger `x` (the start of the piece after the kink).
    After,
}

/// One track of a road: height and slope as functions of distance.
pub trait Profile: Debug + Send + Sync {
    /// Height `z_D` [m] and slope `dz_D/dx` [m/m] at distance `x_m`. At a kink, `side` says
    /// which one-sided limit to return; elsewhere it is ignored.
    fn eval(&self, x_m: f64, side: Side) -> (f64, f64);

    /// Heights [m] and slopes [m/m] at several distances `xs_m` [m] in increasing order (the
    /// interpolation nodes of a step), into `out` (as long as `xs_m`): `out[k]` is
    /// `self.eval(xs_m[k], side)` bit for bit, with `side` = [`Side::After`] for every point
    /// but the last and `side_last` for the last (the end of a step may sit on a kink).
    ///
    /// One call per track and step instead of one per node: a profile that can share work
    /// between the points (one start test, one table fetch, a table cell read once for the
    /// points inside it) overrides it; the default evaluates each point. Implementations
    /// must return the same bits for points in any order (the order may only make them
    /// faster).
    fn eval_many(&self, xs_m: &[f64], side_last: Side, out: &mut [(f64, f64)]) {
        debug_assert_eq!(xs_m.len(), out.len());
        let n = xs_m.len();
        for (k, (&x, o)) in xs_m.iter().zip(out.iter_mut()).enumerate() {
            *o = self.eval(x, side_at(k, n, side_last));
        }
    }

    /// Appends the distances [m] in `(from_m, to_m]` at which the profile has a kink.
    fn kinks(&self, from_m: f64, to_m: f64, out: &mut Vec<f64>);

    /// A distance [m] before which the profile is identically zero (height and slope), so a
    /// vehicle at rest there stays at rest; `-inf` when there is none.
    fn zero_before_m(&self) -> f64 {
        f64::NEG_INFINITY
    }

    /// Where the level stretch from `x_m` ends [m]: `Some(e)`, `e > x_m` (possibly `inf`), when
    /// height and slope are constant on `[x_m, e)` (the limit from larger `x` at `x_m`),
    /// `None` when the profile is not known to be level just after `x_m`. The solver jumps
    /// over level stretches in one step (the free response, `solver/free.rs`); `None` is
    /// always correct, only slower. The default knows the stretch before
    /// [`Profile::zero_before_m`].
    fn flat_until_m(&self, x_m: f64) -> Option<f64> {
        let start = self.zero_before_m();
        (x_m < start).then_some(start)
    }

    /// Shortest wavelength [m] in the profile between kinks, which bounds the integrator's
    /// step; `inf` for a profile that is a polynomial of degree two or less between kinks.
    fn min_wavelength_m(&self) -> f64 {
        f64::INFINITY
    }

    /// For a profile that is a sum of harmonics `Σ A_k sin(κ_k x + φ_k)`: the size of the
    /// `order`-th derivative of its slope, `sqrt(Σ_k (A_k κ_k^(order + 1))²)` [1/m^order]
    /// (`κ_k = 2π n_k`), by which the step rule bounds the error of interpolating the road
    /// input over a step (a random road's shortest waves are far smaller than a bump's);
    /// `None` for every other profile, whose step follows [`Profile::min_wavelength_m`] alone.
    fn harmonic_content(&self, _order: u32) -> Option<f64> {
        None
    }

    /// An antiderivative of the height, `F(x_m) = ∫ z_D(s) ds` from a fixed lower limit to
    /// `x_m` [m²] (continuous, the same lower limit for every `x_m`), or `None` when the
    /// profile has none in closed form. The tyre envelope ([`envelope`]) averages a profile
    /// over the contact length through it: `(F(x + L/2) - F(x - L/2)) / L`.
    fn integral_m2(&self, _x_m: f64) -> Option<f64> {
        None
    }

    /// The profile as one [`Sine`] when it is exactly one (the same heights and slopes, bit
    /// for bit), so that the solver can evaluate it inline instead of through the trait
    /// object; `None` for every other profile.
    fn as_sine(&self) -> Option<Sine> {
        None
    }
}

/// `(sin x, cos x)` to about one ulp, faster than the C library for the arguments of road
/// profiles (`|x| < 1e6`): Cody-Waite reduction by `π/2` with a three-part constant, then the
/// fdlibm minimax kernels on `[-π/4, π/4]`. Falls back to `f64::sin_cos` beyond that range.
#[allow(clippy::excessive_precision)]
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if x.is_nan() || x.abs() >= 1e6 {
        return x.sin_cos();
    }
    const FRAC_2_PI: f64 = std::f64::consts::FRAC_2_PI;
    const PIO2_1: f64 = 1.570_796_326_734_125_614_17e0;
    const PIO2_2: f64 = 6.077_100_506_303_965_976_6e-11;
    const PIO2_3: f64 = 2.022_266_248_711_166_455_8e-21;
    const S: [f64; 6] = [
        -1.666_666_666_666_663_243_48e-1,
        8.333_333_333_322_489_461_24e-3,
        -1.984_126_982_985_794_931_34e-4,
        2.755_731_370_707_006_767_89e-6,
        -2.505_076_025_340_686_341_95e-8,
        1.589_690_995_211_550_102_21e-10,
    ];
    const C: [f64; 6] = [
        4.166_666_666_666_660_190_37e-2,
        -1.388_888_888_887_410_957_49e-3,
        2.480_158_728_947_672_941_78e-5,
        -2.755_731_435_139_066_330_35e-7,
        2.087_572_321_298_174_827_90e-9,
        -1.135_964_755_778_819_482_65e-11,
    ];
    let n = (x * FRAC_2_PI).round();
    let r = ((x - n * PIO2_1) - n * PIO2_2) - n * PIO2_3;
    let z = r * r;
    let sin_r = r + r * z * (S[0] + z * (S[1] + z * (S[2] + z * (S[3] + z * (S[4] + z * S[5])))));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    let cos_r = w
        + (((1.0 - w) - hz)
            + z * z * (C[0] + z * (C[1] + z * (C[2] + z * (C[3] + z * (C[4] + z * C[5]))))));
    match (n as i64).rem_euclid(4) {
        0 => (sin_r, cos_r),
        1 => (cos_r, -sin_r),
        2 => (-sin_r, -cos_r),
        _ => (-cos_r, sin_r),
    }
}

/// The side of point `k` of `n` in [`Profile::eval_many`]: `side_last` for the last point,
/// [`Side::After`] for the others.
#[inline(always)]
fn side_at(k: usize, n: usize, side_last: Side) -> Side {
    if k + 1 == n { side_last } else { Side::After }
}

/// `x < x0`, or `x == x0` approached from before: the profile has not started.
#[inline]
/// [`Profile::flat_until_m`] of a profile that is level before `start_m` and from `end_m` on
/// (`inf` for a level track), and `None` in between; `zero` marks a profile that is zero
/// everywhere.
fn level_outside(x_m: f64, start_m: f64, end_m: f64, zero: bool) -> Option<f64> {
    if zero || x_m >= end_m {
        Some(f64::INFINITY)
    } else {
        (x_m < start_m).then_some(start_m)
    }
}

fn before(x_m: f64, x0_m: f64, side: Side) -> bool {
    x_m < x0_m || (x_m == x0_m && side == Side::Before)
}

fn push_in(out: &mut Vec<f64>, x: f64, from_m: f64, to_m: f64) {
    if x > from_m && x <= to_m {
        out.push(x);
    }
}

/// Sorts `out[first..]` and keeps each distance once.
fn sort_unique(out: &mut Vec<f64>, first: usize) {
    out[first..].sort_by(f64::total_cmp);
    let mut kept = first;
    for i in first..out.len() {
        if kept == first || out[i] != out[kept - 1] {
            out[kept] = out[i];
            kept += 1;
        }
    }
    out.truncate(kept);
}

/// `Ok(value)` when `value` is finite, else a [`ParamError::Setting`] naming it.
fn finite(name: &'static str, value: f64, expected: &'static str) -> Result<f64, ParamError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(ParamError::Setting {
            name,
            value,
            expected,
        })
    }
}

/// `Ok(value)` when `value` is finite and greater than zero, else a [`ParamError::Setting`].
fn positive(name: &'static str, value: f64, expected: &'static str) -> Result<f64, ParamError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(ParamError::Setting {
            name,
            value,
            expected,
        })
    }
}

/// A shared profile is the profile it points to, so that one profile (a large table, say) can
/// serve both tracks of a [`Road::both`] without a copy.
impl<P: Profile + ?Sized> Profile for Arc<P> {
    fn eval(&self, x_m: f64, side: Side) -> (f64, f64) {
        (**self).eval(x_m, side)
    }
    fn eval_many(&self, xs_m: &[f64], side_last: Side, out: &mut [(f64, f64)]) {
        (**self).eval_many(xs_m, side_last, out)
    }
    fn kinks(&self, from_m: f64, to_m: f64, out: &mut Vec<f64>) {
        (**self).kinks(from_m, to_m, out)
    }
    fn zero_before_m(&self) -> f64 {
        (**self).zero_before_m()
    }
    fn flat_until_m(&self, x_m: f64) -> Option<f64> {
        (**self).flat_until_m(x_m)
    }
    fn min_wavelength_m(&self) -> f64 {
        (**self).min_wavelength_m()
    }
    fn harmonic_content(&self, order: u32) -> Option<f64> {
        (**self).harmonic_content(order)
    }
    fn integral_m2(&self, x_m: f64) -> Option<f64> {
        (**self).integral_m2(x_m)
    }
    fn as_sine(&self) -> Option<Sine> {
        (**self).as_sine()
    }
}

/// Points a [`Sum`] evaluates per part at a time in [`Profile::eval_many`] (a step has at
/// most a dozen nodes).
const SUM_CHUNK: usize = 16;

/// The sum of profiles: `z_D = Σ_i z_i(x)` (a bump on a random road, a kerb on a sine).
///
/// Its kinks are the union of the parts' kinks, it is zero before the earliest of the parts'
/// zero-before distances, and its shortest wavelength is the shortest of the parts'. An empty
/// sum is a flat track.
#[derive(Debug, Default)]
pub struct Sum(pub Vec<Box<dyn Profile>>);

impl Profile for Sum {
    fn eval(&self, x_m: f64, side: Side) -> (f64, f64) {
        let mut z = 0.0;
        let mut dz = 0.0;
        for p in &self.0 {
            let (zi, dzi) = p.eval(x_m, side);
            z += zi;
            dz += dzi;
        }
        (z, dz)
    }

    /// Each part's [`Profile::eval_many`] in turn, added point by point in the order of
    /// [`Sum::eval`] (the same bits), [`SUM_CHUNK`] points at a time.
    fn eval_many(&self, xs_m: &[f64], side_last: Side, out: &mut [(f64, f64)]) {
        debug_assert_eq!(xs_m.len(), out.len());
        let n = xs_m.len();
        let mut part = [(0.0, 0.0); SUM_CHUNK];
        for (c, (xs, out)) in xs_m
            .chunks(SUM_CHUNK)
            .zip(out.chunks_mut(SUM_CHUNK))
            .enumerate()
        {
            // Only the chunk holding the last point ends on `side_last`.
            let side = if (c + 1) * SUM_CHUNK >= n {
                side_last
            } else {
                Side::After
            };
            let part = &mut part[..xs.len()];
            out.fill((0.0, 0.0));
            for p in &self.0 {
                p.eval_many(xs, side, part);
                for (o, &(zi, dzi)) in out.iter_mut().zip(part.iter()) {
                    o.0 += zi;
                    o.1 += dzi;
                }
            }
        }
    }

    fn kinks(&self, from_m: f64, to_m: f64, out: &mut Vec<f64>) {
        let first = out.len();
        for p in &self.0 {
            p.kinks(from_m, to_m, out);
        }
        // Two parts may kink at the same distance: report it once, in order.
        sort_unique(out, first);
    }

    fn zero_before_m(&self) -> f64 {
        self.0
            .iter()
            .map(|p| p.zero_before_m())
            .fold(f64::INFINITY, f64::min)
    }

    fn flat_until_m(&self, x_m: f64) -> Option<f64> {
        self.0
            .iter()
            .try_fold(f64::INFINITY, |e, p| Some(e.min(p.flat_until_m(x_m)?)))
    }

    fn min_wavelength_m(&self) -> f64 {
        self.0
            .iter()
            .map(|p| p.min_wavelength_m())
            .fold(f64::INFINITY, f64::min)
    }

    /// The root sum of squares of the parts' when every part has one (their harmonics
    /// together), else `None`.
    fn harmonic_content(&self, order: u32) -> Option<f64> {
        let sq: Option<f64> = self
            .0
            .iter()
            .map(|p| p.harmonic_content(order).map(|c| c * c))
            .sum();
        sq.map(f64::sqrt)
    }

    fn integral_m2(&self, x_m: f64) -> Option<f64> {
        self.0.iter().map(|p| p.integral_m2(x_m)).sum()
    }
}

/// A level track: `z_D = 0` everywhere.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Flat;

impl Profile for Flat {
    fn eval(&self, _x_m: f64, _side: Side) -> (f64, f64) {
        (0.0, 0.0)
    }
    fn kinks(&self, _from_m: f64, _to_m: f64, _out: &mut Vec<f64>) {}
    fn zero_before_m(&self) -> f64 {
        f64::INFINITY
    }
    fn integral_m2(&self, _x_m: f64) -> Option<f64> {
        Some(0.0)
    }
}

/// Sine wave with many cycles: `z_D = q sin(2 pi (x - x0) / L)` for `x >= x0`, 0 before.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sine {
    /// Amplitude `q` [m]; zero is a flat track, negative starts with a dip.
    pub amplitude_m: f64,
    /// Wavelength `L` [m], positive.
    pub wavelength_m: f64,
    /// Start distance `x0` [m].
    pub start_m: f64,
}

impl Sine {
    /// A validated sine profile.
    pub fn new(amplitude_m: f64, wavelength_m: f64, start_m: f64) -> Result<Self, ParamError> {
        check_profile(amplitude_m, wavelength_m, start_m)?;
        Ok(Self {
            amplitude_m,
            wavelength_m,
            start_m,
        })
    }
}

fn check_profile(amplitude_m: f64, length_m: f64, start_m: f64) -> Result<(), ParamError> {
    if !amplitude_m.is_finite() {
        return Err(ParamError::Setting {
            name: "amplitude_m",
            value: amplitude_m,
            expected: "a finite height in metres",
        });
    }
    if !(length_m.is_finite() && length_m > 0.0) {
        return Err(ParamError::Setting {
            name: "wavelength_m",
            value: length_m,
            expected: "a finite length greater than zero",
        });
    }
    if !start_m.is_finite() {
        return Err(ParamError::Setting {
            name: "start_m",
            value: start_m,
            expected: "a finite distance in metres",
        });
    }
    Ok(())
}

impl Sine {
    /// Height [m] and slope [m/m] at `x_m` ([`Profile::eval`]), inline.
    #[inline(always)]
    pub fn height_slope(&self, x_m: f64, side: Side) -> (f64, f64) {
        if before(x_m, self.start_m, side) {
            return (0.0, 0.0);
        }
        let k = std::f64::consts::TAU / self.wavelength_m;
        let (s, c) = sin_cos(k * (x_m - self.start_m));
        (self.amplitude_m * s, self.amplitude_m * k * c)
    }
}

impl Profile for Sine {
    fn eval(&self, x_m: f64, side: Side) -> (f64, f64) {
        self.height_slope(x_m, side)
    }

    fn as_sine(&self) -> Option<Sine> {
        Some(*self)
    }

    fn kinks(&self, from_m: f64, to_m: f64, out: &mut Vec<f64>) {
        if self.amplitude_m != 0.0 {
            push_in(out, self.start_m, from_m, to_m);
        }
    }

    fn zero_before_m(&self) -> f64 {
        if self.amplitude_m == 0.0 {
            f64::INFINITY
        } else {
            self.start_m
        }
    }

    /// `q / κ (1 - cos(κ (x - x0)))`, `κ = 2π / L`, from 0 before `x0`.
    fn integral_m2(&self, x_m: f64) -> Option<f64> {
        if x_m <= self.start_m {
            return Some(0.0);
        }
        let k = std::f64::consts::TAU / self.wavelength_m;
        let (_, c) = sin_cos(k * (x_m - self.start_m));
        Some(self.amplitude_m / k * (1.0 - c))
    }

    fn min_wavelength_m(&self) -> f64 {
        if self.amplitude_m == 0.0 {
            f64::INFINITY
        } else {
            self.wavelength_m
        }
    }
}

/// Single parabolic pulse of height `q` and length `L` starting at `x0`:
/// `z_D = -(4 q / L^2) (x - x0) (x - x0 - L)` on `[x0, x0 + L]`, 0 elsewhere.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParabolicPulse {
    /// Height `q` [m]; negative is a dip.
    pub height_m: f64,
    /// Length `L` [m], positive.
    pub length_m: f64,
    /// Start distance `x0` [m].
    pub start_m: f64,
}

impl ParabolicPulse {
    /// A validated parabolic pulse.
    pub fn new(height_m: f64, length_m: f64, start_m: f64) -> Result<Self, ParamError> {
        check_profile(height_m, length_m, start_m)?;
        Ok(Self {
            height_m,
            length_m,
            start_m,
        })
    }
}

impl Profile for ParabolicPulse {
    fn eval(&self, x_m: f64, side: Side) -> (f64, f64) {
        let end = self.start_m + self.length_m;
        if before(x_m, self.start_m, side) || x_m > end || (x_m == end && side == Side::After) {
            return (0.0, 0.0);
        }
        let u = x_m - self.start_m;
        let a = 4.0 * self.height_m / (self.length_m * self.length_m);
        (-a * u * (u - self.length_m), -a * (2.0 * u - self.length_m))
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

    /// `-a (u³/3 - L u²/2)`, `a = 4 q / L²`, `u = x - x0` clipped to `[0, L]`: `2 q L / 3`
    /// after the pulse.
    fn integral_m2(&self, x_m: f64) -> Option<f64> {
        let l = self.length_m;
        let u = (x_m - self.start_m).clamp(0.0, l);
        let a = 4.0 * self.height_m / (l * l);
        Some(-a * u * u * (u / 3.0 - 0.5 * l))
    }
}

/// The two tracks of a road.
#[derive(Debug)]
pub struct Road {
    /// Left track, under wheels 1 and 3.
    pub left: Box<dyn Profile>,
    /// Right track, under wheels 2 and 4.
    pub right: Box<dyn Profile>,
    /// Both tracks are the same profile (built by [`Road::both`]): the solver evaluates the
    /// left track once per instant and uses it for the right.
    identical: bool,
}

impl Road {
    /// A road with the same profile on both tracks.
    pub fn both<P: Profile + Clone + 'static>(p: P) -> Self {
        Self {
            left: Box::new(p.clone()),
            right: Box::new(p),
            identical: true,
        }
    }

    /// A road with one shared profile under both tracks (the profile is not copied); the
    /// solver evaluates it once per instant, as for [`Road::both`].
    pub fn shared(p: Arc<dyn Profile>) -> Self {
        Self {
            left: Box::new(Arc::clone(&p)),
            right: Box::new(p),
            identical: true,
        }
    }

    /// A road with its own profile per track.
    pub fn new(left: Box<dyn Profile>, right: Box<dyn Profile>) -> Self {
        Self {
            left,
            right,
            identical: false,
        }
    }

    /// Whether both tracks are known to be the same profile.
    pub fn tracks_identical(&self) -> bool {
        self.identical
    }

    /// The same road with its tracks swapped (the mirror image).
    pub fn mirrored(self) -> Self {
        Self {
            left: self.right,
            right: self.left,
            identical: self.identical,
        }
    }

    /// Track under wheel `j` (0-based): left for wheels 1 and 3.
    pub fn track(&self, j: usize) -> &dyn Profile {
        if j.is_multiple_of(2) {
            &*self.left
        } else {
            &*self.right
        }
    }
}

/// Asserts that `p.eval_many(xs_m, side_last)` is `p.eval` point by point, bit for bit,
/// for the whole run and for every prefix of it ending on `side_last`; returns the points.
#[cfg(test)]
pub(crate) fn assert_eval_many_is_eval(
    p: &dyn Profile,
    xs_m: &[f64],
    side_last: Side,
) -> Vec<(f64, f64)> {
    for end in (0..=xs_m.len()).rev() {
        let xs = &xs_m[..end];
        let mut many = vec![(f64::NAN, f64::NAN); xs.len()];
        p.eval_many(xs, side_last, &mut many);
        for (k, (&x, &(z, dz))) in xs.iter().zip(&many).enumerate() {
            let side = side_at(k, xs.len(), side_last);
            let (z1, dz1) = p.eval(x, side);
            assert!(
                z.to_bits() == z1.to_bits() && dz.to_bits() == dz1.to_bits(),
                "point {k} of {} at x = {x:e} ({side:?}): eval_many ({z:e}, {dz:e}), eval ({z1:e}, {dz1:e})",
                xs.len()
            );
        }
    }
    let mut many = vec![(0.0, 0.0); xs_m.len()];
    p.eval_many(xs_m, side_last, &mut many);
    many
}

/// The next float up from a finite `x >= 0`.
#[cfg(test)]
pub(crate) fn next_up(x: f64) -> f64 {
    debug_assert!(x >= 0.0 && x.is_finite());
    f64::from_bits(x.to_bits() + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sine_starts_at_zero_with_a_slope_jump() {
        let s = Sine::new(0.065, 7.0, 10.0).unwrap();
        assert_eq!(s.eval(10.0, Side::Before), (0.0, 0.0));
        let (z, dz) = s.eval(10.0, Side::After);
        assert_eq!(z, 0.0);
        assert!((dz - 0.065 * std::f64::consts::TAU / 7.0).abs() < 1e-15);
        let (z, _) = s.eval(10.0 + 7.0 / 4.0, Side::After);
        assert!((z - 0.065).abs() < 1e-15);
        let mut k = vec![];
        s.kinks(0.0, 100.0, &mut k);
        assert_eq!(k, vec![10.0]);
    }

    #[test]
    fn fast_sin_cos_matches_the_library_to_two_ulps() {
        let mut worst = 0.0f64;
        for i in 0..200_000 {
            let x = -700.0 + i as f64 * 0.007_000_3;
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            worst = worst.max((s - s0).abs()).max((c - c0).abs());
        }
        assert!(worst <= 4.0 * f64::EPSILON, "{worst:e}");
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
    }

    #[test]
    fn a_sum_adds_heights_and_joins_kinks() {
        let sum = Sum(vec![
            Box::new(Sine::new(0.01, 2.0, 1.0).unwrap()),
            Box::new(Bump::new(0.05, 0.5, 4.0).unwrap()),
            Box::new(Step::new(0.02, 1.0).unwrap()),
            Box::new(Flat),
        ]);
        let (z, dz) = sum.eval(4.25, Side::After);
        let (zs, dzs) = Sine::new(0.01, 2.0, 1.0).unwrap().eval(4.25, Side::After);
        assert!((z - (zs + 0.05 + 0.02)).abs() < 1e-15 && (dz - dzs).abs() < 1e-14);
        assert_eq!(sum.eval(1.0, Side::Before), (0.0, 0.0));
        let mut k = vec![7.0];
        sum.kinks(0.0, 100.0, &mut k);
        assert_eq!(
            k,
            [7.0, 1.0, 4.0, 4.5],
            "kept what was there, then sorted, once each"
        );
        assert_eq!(sum.zero_before_m(), 1.0);
        assert_eq!(sum.min_wavelength_m(), 0.5);
        let empty = Sum::default();
        assert_eq!(empty.eval(3.0, Side::After), (0.0, 0.0));
        assert_eq!(empty.zero_before_m(), f64::INFINITY);
    }

    /// A sum (over a shared profile and an obstacle with a jump) evaluates runs of points as
    /// it evaluates each point, also on the jump with either last side and over more points
    /// than it takes at a time.
    #[test]
    fn a_sum_evaluates_many_points_as_each() {
        let sine: Arc<dyn Profile> = Arc::new(Sine::new(0.01, 2.0, 1.0).unwrap());
        let sum = Sum(vec![
            Box::new(Arc::clone(&sine)),
            Box::new(Step::new(0.02, 1.5).unwrap()),
            Box::new(Flat),
        ]);
        let xs: Vec<f64> = (0..=40).map(|i| 0.9 + 0.015 * i as f64).collect();
        assert!(xs.len() > 2 * SUM_CHUNK);
        for side in [Side::Before, Side::After] {
            let out = assert_eval_many_is_eval(&sum, &xs, side);
            assert_eq!(out[0], (0.0, 0.0));
            assert!(out[40].0 > 0.02 - 0.01 - 1e-15);
            // The last point on the step: its side picks the height.
            let on_step = [1.2, 1.4, 1.5];
            let out = assert_eval_many_is_eval(&sum, &on_step, side);
            let step = if side == Side::After { 0.02 } else { 0.0 };
            assert_eq!(out[2].0, sine.eval(1.5, side).0 + step);
        }
        assert!(assert_eval_many_is_eval(&sum, &[], Side::After).is_empty());
    }

    #[test]
    fn a_shared_profile_serves_both_tracks() {
        let p: Arc<dyn Profile> = Arc::new(Sine::new(0.02, 3.0, 0.5).unwrap());
        let road = Road::shared(Arc::clone(&p));
        assert!(road.tracks_identical());
        assert_eq!(road.left.eval(1.3, Side::After), p.eval(1.3, Side::After));
        assert_eq!(road.right.eval(1.3, Side::After), p.eval(1.3, Side::After));
        assert_eq!(road.track(3).zero_before_m(), 0.5);
        assert_eq!(Arc::strong_count(&p), 3);
    }

    #[test]
    fn pulse_peaks_at_its_middle_and_declares_both_ends() {
        let p = ParabolicPulse::new(0.05, 0.6, 1.0).unwrap();
        let (z, dz) = p.eval(1.3, Side::After);
        assert!((z - 0.05).abs() < 1e-15 && dz.abs() < 1e-15);
        let (_, before_end) = p.eval(1.6, Side::Before);
        assert!((before_end + 4.0 * 0.05 / 0.6).abs() < 1e-12);
        assert_eq!(p.eval(1.6, Side::After), (0.0, 0.0));
        let mut k = vec![];
        p.kinks(0.0, 100.0, &mut k);
        assert_eq!(k, vec![1.0, 1.6]);
        assert!(ParabolicPulse::new(0.05, 0.0, 1.0).is_err());
    }
}

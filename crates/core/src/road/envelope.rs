//! Tyre enveloping: the road seen by a tyre of finite contact length.
//!
//! The tyre of MODEL.md touches the road at a point. A real tyre envelops waves shorter than
//! its contact patch; the simplest model of it, and the one ISO 8608 and the IRI's 250 mm
//! moving average point to, is that each wheel sees the mean of its track over a contact
//! length `L` centred under it:
//!
//! ```text
//! z_E(x) = (1/L) ∫ z_D(s) ds over [x - L/2, x + L/2] = (F(x + L/2) - F(x - L/2)) / L
//! dz_E/dx = (z_D(x + L/2) - z_D(x - L/2)) / L
//! ```
//!
//! with `F` an antiderivative of the profile ([`Profile::integral_m2`]; every built-in profile
//! has one in closed form, so the envelope is exact, not a quadrature). In frequency the
//! moving average multiplies each wave of `n` cycles/m by `E(n) = sin(π n L) / (π n L)`
//! ([`Tyre::transfer`]): a wave of the contact length or its multiples vanishes, shorter waves
//! pass at most `1 / (π n L)` of their amplitude.
//!
//! What the envelope does to the profile:
//!
//! - **kinks**: each kink `k` of `z_D` becomes two, at `k - L/2` and `k + L/2` (the wheel's
//!   contact patch starts and stops covering it), one order smoother: a step becomes a ramp
//!   over `L`, a slope jump a curvature jump;
//! - **zero before**: the flat prefix ends `L/2` earlier (the patch reaches the profile's
//!   start before its centre does);
//! - **shortest wavelength**: the same (the harmonics are attenuated, not removed).
//!
//! [`MovingAverage`] envelops any profile through its antiderivative. [`EnvelopedHarmonic`]
//! envelops an ISO 8608 [`HarmonicProfile`] exactly and as fast as the point-contact one: past
//! `x0 + L/2` it is a new table of the same harmonics, each scaled by `E(n_k)`, with the
//! original constant offset; within `L/2` of the start (where the patch straddles the start
//! of the random road) it is summed term by term from the antiderivative.
//!
//! **One-sided limits.** At an envelope kink `x = k ± L/2` the profile underneath is evaluated
//! at `x ∓ L/2`, which rounding may move off `k` by an ulp; where `z_D` jumps (a step) that
//! would pick the wrong side. The evaluation points are therefore nudged by a few ulps towards
//! the side asked for (an error of the slope times 1e-15 of the distance elsewhere).

use std::sync::Arc;

use super::iso8608::{Harmonic, HarmonicProfile};
use super::{Profile, Side, before, side_at, sort_unique};
use crate::error::ParamError;

/// Longest contact length [m] of [`Tyre::MovingAverage`]: a truck tyre's contact patch is some
/// 0.2 to 0.35 m long; a metre is well past any tyre.
pub const MAX_ENVELOPE_M: f64 = 1.0;

/// How a wheel sees the road under it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Tyre {
    /// A point contact (MODEL.md, the published model; the default).
    #[default]
    Point,
    /// The mean of the track over the contact length centred under the wheel.
    MovingAverage {
        /// Contact length `L` [m], greater than 0 and at most [`MAX_ENVELOPE_M`].
        length_m: f64,
    },
}

/// `sin(x) / x`, 1 at 0.
fn sinc(x: f64) -> f64 {
    if x == 0.0 { 1.0 } else { x.sin() / x }
}

/// `Ok(length_m)` when it is a contact length [`Tyre::MovingAverage`] takes.
fn check_length(length_m: f64) -> Result<f64, ParamError> {
    if length_m.is_finite() && length_m > 0.0 && length_m <= MAX_ENVELOPE_M {
        Ok(length_m)
    } else {
        Err(ParamError::Setting {
            name: "length_m",
            value: length_m,
            expected: "a tyre contact length greater than 0 and at most 1 m (truck tyres: 0.2 to 0.35 m)",
        })
    }
}

impl Tyre {
    /// Checks the contact length; the error names `length_m`.
    pub fn validate(&self) -> Result<(), ParamError> {
        match *self {
            Tyre::Point => Ok(()),
            Tyre::MovingAverage { length_m } => check_length(length_m).map(|_| ()),
        }
    }

    /// The contact length [m], `None` for a point contact.
    pub fn length_m(&self) -> Option<f64> {
        match *self {
            Tyre::Point => None,
            Tyre::MovingAverage { length_m } => Some(length_m),
        }
    }

    /// Transfer `E(n)` [-] of the envelope for a wave of `n` cycles/m: 1 for a point contact,
    /// `sin(π n L) / (π n L)` for the moving average.
    pub fn transfer(&self, n_cycles_per_m: f64) -> f64 {
        match *self {
            Tyre::Point => 1.0,
            Tyre::MovingAverage { length_m } => {
                sinc(std::f64::consts::PI * n_cycles_per_m * length_m)
            }
        }
    }

    /// The profile this tyre sees on `p`: `p` itself for a point contact, else its
    /// [`MovingAverage`]. Errors name `length_m`.
    pub fn profile(&self, p: Arc<dyn Profile>) -> Result<Arc<dyn Profile>, ParamError> {
        match *self {
            Tyre::Point => Ok(p),
            Tyre::MovingAverage { length_m } => Ok(Arc::new(MovingAverage::new(p, length_m)?)),
        }
    }

    /// The profile this tyre sees on the random track `p`: `p` itself for a point contact,
    /// else its [`EnvelopedHarmonic`] (tabulated as fast). Errors name `length_m`.
    pub fn harmonic(&self, p: HarmonicProfile) -> Result<Arc<dyn Profile>, ParamError> {
        match *self {
            Tyre::Point => Ok(Arc::new(p)),
            Tyre::MovingAverage { length_m } => Ok(Arc::new(EnvelopedHarmonic::new(&p, length_m)?)),
        }
    }
}

/// A few ulps of `x` (and of `l`) towards `side`: see "One-sided limits" in the module
/// documentation.
#[inline]
fn nudge(x_m: f64, l_m: f64, side: Side) -> f64 {
    let eps = 4.0 * f64::EPSILON * (x_m.abs() + l_m);
    match side {
        Side::After => eps,
        Side::Before => -eps,
    }
}

/// Appends the kinks of an envelope of half-length `h` over a profile whose kinks `inner`
/// reports: each kink shifted by `+h` and by `-h`, those in `(from_m, to_m]`, sorted, once
/// each.
fn shifted_kinks(
    inner: impl Fn(f64, f64, &mut Vec<f64>),
    h: f64,
    from_m: f64,
    to_m: f64,
    out: &mut Vec<f64>,
) {
    let first = out.len();
    inner(from_m - h, to_m - h, out);
    out[first..].iter_mut().for_each(|k| *k += h);
    let mid = out.len();
    inner(from_m + h, to_m + h, out);
    out[mid..].iter_mut().for_each(|k| *k -= h);
    // Rounding of the shift may carry a kink just across an end of the range.
    let mut kept = first;
    for i in first..out.len() {
        if out[i] > from_m && out[i] <= to_m {
            out[kept] = out[i];
            kept += 1;
        }
    }
    out.truncate(kept);
    sort_unique(out, first);
    // Two kinks a contact length apart meet at one distance up to rounding: keep the first
    // (the evaluation's nudge reaches both).
    let mut kept = first;
    for i in first..out.len() {
        if kept == first || out[i] - out[kept - 1] > 0.5 * nudge(out[i], 2.0 * h, Side::After) {
            out[kept] = out[i];
            kept += 1;
        }
    }
    out.truncate(kept);
}

/// The moving average of a profile over a contact length (module documentation), exact
/// through the profile's antiderivative.
#[derive(Debug, Clone)]
pub struct MovingAverage<P> {
    inner: P,
    length_m: f64,
}

impl<P: Profile> MovingAverage<P> {
    /// The moving average of `inner` over `length_m` [m]. Errors name `length_m` (out of
    /// range, or a profile without an antiderivative, [`Profile::integral_m2`]).
    pub fn new(inner: P, length_m: f64) -> Result<Self, ParamError> {
        let length_m = check_length(length_m)?;
        if inner.integral_m2(0.0).is_none() {
            return Err(ParamError::Setting {
                name: "length_m",
                value: length_m,
                expected: "a point contact: this road profile has no antiderivative to envelop (every built-in profile has one)",
            });
        }
        Ok(Self { inner, length_m })
    }

    /// The profile under the envelope.
    pub fn inner(&self) -> &P {
        &self.inner
    }

    /// Contact length `L` [m].
    pub fn length_m(&self) -> f64 {
        self.length_m
    }

    fn integral(&self, x_m: f64) -> f64 {
        self.inner
            .integral_m2(x_m)
            .expect("checked in new: the profile has an antiderivative")
    }
}

impl<P: Profile> Profile for MovingAverage<P> {
    fn eval(&self, x_m: f64, side: Side) -> (f64, f64) {
        let l = self.length_m;
        let h = 0.5 * l;
        let z = (self.integral(x_m + h) - self.integral(x_m - h)) / l;
        let e = nudge(x_m, l, side);
        let (z_ahead, _) = self.inner.eval(x_m + h + e, side);
        let (z_behind, _) = self.inner.eval(x_m - h + e, side);
        (z, (z_ahead - z_behind) / l)
    }

    fn kinks(&self, from_m: f64, to_m: f64, out: &mut Vec<f64>) {
        shifted_kinks(
            |a, b, o| self.inner.kinks(a, b, o),
            0.5 * self.length_m,
            from_m,
            to_m,
            out,
        );
    }

    fn zero_before_m(&self) -> f64 {
        self.inner.zero_before_m() - 0.5 * self.length_m
    }

    /// Level from `x` to `e` when the profile under it is level from `x - L/2` to `e + L/2`.
    fn flat_until_m(&self, x_m: f64) -> Option<f64> {
        let h = 0.5 * self.length_m;
        let end = self.inner.flat_until_m(x_m - h)? - h;
        (end > x_m).then_some(end)
    }

    fn min_wavelength_m(&self) -> f64 {
        self.inner.min_wavelength_m()
    }
}

/// The moving average of an ISO 8608 random track (module documentation): a table of the
/// harmonics scaled by `E(n_k)` past `x0 + L/2`, the exact antiderivative within `L/2` of the
/// start.
#[derive(Debug, Clone)]
pub struct EnvelopedHarmonic {
    /// The point-contact track tabulated over the contact length: for the start.
    raw: HarmonicProfile,
    /// `Σ E(n_k) A_k sin(2π n_k (x - x0) + φ_k) - Σ A_k sin φ_k`, tabulated as the original.
    smooth: HarmonicProfile,
    length_m: f64,
}

impl EnvelopedHarmonic {
    /// The moving average of `track` over `length_m` [m], tabulated over the same length as
    /// `track`. Errors name `length_m`.
    pub fn new(track: &HarmonicProfile, length_m: f64) -> Result<Self, ParamError> {
        let length_m = check_length(length_m)?;
        let tyre = Tyre::MovingAverage { length_m };
        let scaled: Vec<Harmonic> = track
            .harmonics()
            .iter()
            .map(|h| Harmonic {
                amplitude_m: h.amplitude_m * tyre.transfer(h.cycles_per_m),
                ..*h
            })
            .collect();
        let x0 = track.start_m();
        let table_m = track.table_end_m() - x0;
        Ok(Self {
            // Tabulated over the contact length (some thirty nodes, built on first use).
            raw: HarmonicProfile::tabulated(
                track.harmonics(),
                x0,
                length_m + 2.0 * track.grid_m(),
                None,
            ),
            smooth: HarmonicProfile::tabulated(&scaled, x0, table_m, Some(track.offset_m())),
            length_m,
        })
    }

    /// Contact length `L` [m].
    pub fn length_m(&self) -> f64 {
        self.length_m
    }

    /// The harmonics as the tyre sees them: amplitudes scaled by `E(n_k)`.
    pub fn harmonics(&self) -> &[Harmonic] {
        self.smooth.harmonics()
    }
}

impl Profile for EnvelopedHarmonic {
    fn eval(&self, x_m: f64, side: Side) -> (f64, f64) {
        let l = self.length_m;
        let h = 0.5 * l;
        let x0 = self.raw.start_m();
        if before(x_m, x0 - h, side) {
            return (0.0, 0.0);
        }
        if before(x_m, x0 + h, side) {
            // The patch straddles the start: the part behind x0 is level at zero, and the
            // track's height is continuous there.
            // The exact mean of the table's interpolant (the profile the wheel sees once
            // the patch is past the start is the table of the scaled harmonics).
            let f = self
                .raw
                .table_integral_m2(x_m + h)
                .or_else(|| self.raw.integral_m2(x_m + h))
                .expect("harmonic profiles have one");
            let (z_ahead, _) = self.raw.eval(x_m + h, Side::After);
            return (f / l, z_ahead / l);
        }
        self.smooth.eval(x_m, side)
    }

    /// The trailing run of points past the straddled start (`x0 + L/2`) from the table in
    /// one [`Profile::eval_many`] of it, the points before (a step at the start, once per
    /// run) one by one: the same bits as [`EnvelopedHarmonic::eval`].
    fn eval_many(&self, xs_m: &[f64], side_last: Side, out: &mut [(f64, f64)]) {
        debug_assert_eq!(xs_m.len(), out.len());
        let n = xs_m.len();
        let past = self.raw.start_m() + 0.5 * self.length_m;
        if xs_m.iter().all(|&x| x > past) {
            // Every point past the straddled start whatever its side: the usual step.
            self.smooth.eval_many(xs_m, side_last, out);
            return;
        }
        // From the end: the points past the start that no later point precedes.
        let mut first = n;
        while first > 0 && !before(xs_m[first - 1], past, side_at(first - 1, n, side_last)) {
            first -= 1;
        }
        for (k, (&x, o)) in xs_m[..first].iter().zip(&mut out[..first]).enumerate() {
            *o = self.eval(x, side_at(k, n, side_last));
        }
        self.smooth
            .eval_many(&xs_m[first..], side_last, &mut out[first..]);
    }

    fn kinks(&self, from_m: f64, to_m: f64, out: &mut Vec<f64>) {
        let first = out.len();
        let h = 0.5 * self.length_m;
        let x0 = self.raw.start_m();
        for k in [x0 - h, x0 + h] {
            if k > from_m && k <= to_m {
                out.push(k);
            }
        }
        let end = self.smooth.table_end_m();
        if end > x0 && end > from_m && end <= to_m {
            out.push(end);
        }
        sort_unique(out, first);
    }

    fn zero_before_m(&self) -> f64 {
        self.raw.start_m() - 0.5 * self.length_m
    }

    /// The shortest harmonic's wavelength. (Counting it twice for the step when the envelope
    /// attenuates it to a quarter or less was tried: 6.2e-9 s on 20 class C seeds drawn one
    /// way, 1.7e-5 s on one of 20 drawn by a study; so the enveloped road keeps the step of
    /// the point contact.)
    fn min_wavelength_m(&self) -> f64 {
        self.smooth.min_wavelength_m()
    }

    /// That of the harmonics as the tyre sees them (scaled by `E(n_k)`). Within `L/2` of
    /// the start the wheel sees a ramp into the road, which the start's kinks bound.
    fn harmonic_content(&self, order: u32) -> Option<f64> {
        self.smooth.harmonic_content(order)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::road::{Measured, Step};

    #[test]
    fn a_step_becomes_a_ramp_over_the_contact_length() {
        let env = MovingAverage::new(Step::new(0.1, 2.0).unwrap(), 0.4).unwrap();
        assert_eq!(env.eval(1.7, Side::After), (0.0, 0.0));
        let (z, dz) = env.eval(2.1, Side::After);
        assert!(
            (z - 0.075).abs() < 1e-15 && (dz - 0.25).abs() < 1e-15,
            "{z} {dz}"
        );
        let (z, dz) = env.eval(2.3, Side::After);
        assert!((z - 0.1).abs() < 1e-15 && dz == 0.0);
        // One-sided slopes at both ends of the ramp, though 2.2 - 0.2 need not round to 2.
        for end in [1.8, 2.2] {
            let mut k = vec![];
            env.kinks(0.0, 10.0, &mut k);
            let x = k.iter().copied().find(|k| (k - end).abs() < 1e-12).unwrap();
            let (_, before) = env.eval(x, Side::Before);
            let (_, after) = env.eval(x, Side::After);
            let inside = if end < 2.0 { after } else { before };
            let outside = if end < 2.0 { before } else { after };
            assert!((inside - 0.25).abs() < 1e-15 && outside == 0.0, "{end}");
        }
        assert!((env.zero_before_m() - 1.8).abs() < 1e-15);
    }

    #[test]
    fn kinks_are_shifted_both_ways_sorted_and_kept_in_range() {
        let m = Measured::new(
            vec![0.0, 1.0, 1.2, 3.0],
            vec![0.0, 0.1, 0.0, 0.0],
            crate::road::Interpolation::Linear,
        )
        .unwrap();
        let env = MovingAverage::new(m, 0.2).unwrap();
        let mut k = vec![-5.0];
        env.kinks(0.0, 3.0, &mut k);
        let want = [-5.0, 0.1, 0.9, 1.1, 1.3, 2.9];
        assert_eq!(k.len(), want.len(), "{k:?}");
        for (a, b) in k.iter().zip(want) {
            assert!((a - b).abs() < 1e-12, "{k:?}");
        }
    }

    /// The enveloped track's own table (the harmonics scaled by `E(n)`, octave-grouped like
    /// the point-contact one) against the exact sum of the scaled harmonics past the start,
    /// and its height against the exact moving average of the point-contact harmonics.
    #[test]
    fn enveloped_table_matches_the_exact_sums() {
        use crate::road::{Coherence, Iso8608, IsoClass, SplitMix64, TrackCorrelation};
        let road = Iso8608 {
            tracks: TrackCorrelation::Correlated(Coherence::Isotropic { track_width_m: 1.8 }),
            start_m: 2.0,
            ..Iso8608::class(IsoClass::C)
        };
        let (l, r) = road.tracks(21, 80.0).unwrap();
        for track in [l, r.unwrap()] {
            let l_m = 0.3;
            let env = EnvelopedHarmonic::new(&track, l_m).unwrap();
            let exact = MovingAverage::new(track.clone(), l_m).unwrap();
            let hs = env.harmonics();
            let (rz, rs) = crate::road::harmonic_table::rms_height_slope(hs);
            let (x0, end) = (2.0 + 0.5 * l_m, 2.0 + 80.0);
            let mut g = SplitMix64::new(5);
            let (mut ez, mut es, mut em) = (0.0f64, 0.0f64, 0.0f64);
            for _ in 0..4000 {
                let x = x0 + (end - x0) * g.next_f64();
                let (z, dz) = env.eval(x, Side::After);
                let (mut zx, mut dzx) = (-track.offset_m(), 0.0);
                for h in hs {
                    let k = std::f64::consts::TAU * h.cycles_per_m;
                    let (s, c) = (k * (x - 2.0) + h.phase_rad).sin_cos();
                    zx += h.amplitude_m * s;
                    dzx += h.amplitude_m * k * c;
                }
                ez = ez.max((z - zx).abs());
                es = es.max((dz - dzx).abs());
                em = em.max((z - exact.eval(x, Side::After).0).abs());
            }
            #[allow(clippy::print_stdout)]
            {
                println!(
                    "enveloped table: height {:.1e} of RMS {rz:.3e} m, slope {:.1e} of RMS {rs:.3e}, moving average {:.1e}",
                    ez / rz,
                    es / rs,
                    em / rz
                );
            }
            // The table's floors (harmonic_table): 1e-8 of the RMS height, 1e-6 of the RMS
            // slope, as RMS errors; the largest errors here are 2.5e-8 and 3.0e-6.
            assert!(ez < 1e-7 * rz, "{ez:e} vs RMS {rz:e}");
            assert!(es < 1e-5 * rs, "{es:e} vs RMS {rs:e}");
            assert!(em < 1e-7 * rz, "{em:e} vs RMS {rz:e}");
        }
    }

    /// `eval_many` of an enveloped track is its `eval` bit for bit: runs that start before
    /// the patch reaches the track, straddle its start (summed from the antiderivative) and
    /// run on into the table, runs across the table's cells and its end, on either side.
    #[test]
    fn enveloped_eval_many_is_eval_bit_for_bit() {
        use crate::road::{
            Coherence, Iso8608, IsoClass, TrackCorrelation, assert_eval_many_is_eval,
        };
        let road = Iso8608 {
            tracks: TrackCorrelation::Correlated(Coherence::Isotropic { track_width_m: 1.8 }),
            start_m: 2.0,
            ..Iso8608::class(IsoClass::C)
        };
        let (l, r) = road.tracks(4, 10.0).unwrap();
        for track in [l, r.unwrap()] {
            let l_m = 0.3;
            let env = EnvelopedHarmonic::new(&track, l_m).unwrap();
            let (x0, g) = (track.start_m(), track.grid_m());
            let end = env.smooth.table_end_m();
            let mut first = x0 - 0.5 * l_m - 3.0 * g;
            while first < end + 2.0 * g {
                let xs: Vec<f64> = (0..5).map(|k| first + k as f64 * 0.2 * g).collect();
                for side in [Side::After, Side::Before] {
                    assert_eval_many_is_eval(&env, &xs, side);
                }
                first += 0.37 * g;
            }
            // The kinks of the start, each the last point from either side.
            for k in [x0 - 0.5 * l_m, x0 + 0.5 * l_m, end] {
                for side in [Side::After, Side::Before] {
                    assert_eval_many_is_eval(&env, &[k - 1.3 * g, k - 0.4 * g, k], side);
                }
            }
            // Out of order across the start: each point its own value.
            let xs = [x0 + 1.0, x0, x0 + 0.5 * l_m + 0.01, x0 - 0.01];
            assert_eval_many_is_eval(&env, &xs, Side::After);
        }
    }

    #[test]
    fn contact_lengths_are_checked() {
        for bad in [0.0, -0.1, 1.5, f64::NAN] {
            let e = Tyre::MovingAverage { length_m: bad }
                .validate()
                .unwrap_err();
            assert!(e.to_string().starts_with("`length_m` ="), "{e}");
        }
        assert!(Tyre::MovingAverage { length_m: 1.0 }.validate().is_ok());
        assert_eq!(Tyre::Point.transfer(3.0), 1.0);
        let t = Tyre::MovingAverage { length_m: 0.25 };
        assert!(
            t.transfer(4.0).abs() < 1e-16,
            "a wave of the contact length vanishes"
        );
        assert!((t.transfer(2.0) - 2.0 / std::f64::consts::PI).abs() < 1e-15);
    }
}

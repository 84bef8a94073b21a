//! ISO 8608 random roads by harmonic superposition, with correlated left and right tracks.
//!
//! # Spectrum
//!
//! ISO 8608 gives the displacement power spectral density of a road class as
//! `Gd(n) = Gd(n0) (n / n0)^-w`, `n0 = 0.1` cycles/m, waviness `w = 2`, with the geometric-mean
//! `Gd(n0)` of classes A to H equal to 16, 64, 256, 1024, 4096, 16384, 65536 and 262144
//! x 1e-6 m^3 ([`IsoClass::gd_n0_m3`]). A user `Gd(n0)` and `w` may replace the class.
//!
//! # Harmonic superposition
//!
//! The band `[n_lo, n_hi]` (default 0.01 to 10 cycles/m) is cut into `N` bins of equal width on
//! a log scale, edges `e_k = n_lo (n_hi / n_lo)^(k / N)`. Bin `k` holds one harmonic at a
//! frequency `n_k` drawn uniformly in `[e_k, e_{k+1})`, of amplitude
//! `A_k = sqrt(2 Gd(n_k) (e_{k+1} - e_k))` and phase `φ_k` uniform in `[0, 2π)`. Then
//!
//! ```text
//! z_L(x) = Σ_k A_k [sin(2π n_k (x - x0) + φ_k) - sin φ_k]      x >= x0,    0 before.
//! ```
//!
//! Drawing the frequency inside its bin makes the expected spectrum exactly `Gd(n)` over the band
//! (a fixed frequency grid would make it a comb) and keeps the profile from repeating. The
//! log-spaced bins give every octave the same number of harmonics: with the default `N = 1000`
//! there are 100 per octave (a bin 0.7 % wide), so the narrowest resonance of the reference
//! truck (body bounce near 2.8 Hz, half-power bandwidth about 0.43 Hz, i.e. 0.026 cycles/m
//! around 0.17 cycles/m at 60 km/h) spans some twenty harmonics, and the heights are close to
//! Gaussian (no harmonic carries more than 0.7 % of the variance). Fewer harmonics cost less
//! to tabulate (the cost of the table grows about in proportion to `N`): 250 still give
//! five per resonance bandwidth.
//!
//! **Start.** Subtracting `Σ A_k sin φ_k` makes the profile start at height zero where the
//! vehicle leaves the level road at `x0`; it shifts the whole road by a constant and leaves its
//! spectrum untouched. The slope jumps at `x0`, which is declared as a kink.
//!
//! # Left and right tracks ([`TrackCorrelation`])
//!
//! The right track uses the same frequencies and amplitudes, with
//!
//! ```text
//! z_R(x) = Σ_k A_k [γ_k sin(θ_k + φ_k) + sqrt(1 - γ_k²) sin(θ_k + ψ_k)] - (its value at x0),
//! ```
//!
//! `θ_k = 2π n_k (x - x0)` and phases `ψ_k` independent of the `φ_k`. Its expected spectrum is
//! again `Gd(n)` and the cross-spectrum of the tracks is `γ(n) Gd(n)`: `γ` is their coherence
//! (the real coherency, whose square is the squared coherence). `identical` is `γ = 1`,
//! `independent` `γ = 0`, and `correlated` the coherence of a homogeneous isotropic road
//! surface ([`Coherence::Isotropic`]).
//!
//! **The band and the point-contact tyre.** The tyre of MODEL.md touches the road at a point
//! through a spring and a damper (`c_L` = 62 kN s/m on the reference truck), so the road's
//! slope reaches the wheel as a force `c_L V dz/dx`, and the ISO spectrum's slope is white:
//! every octave of short waves adds as much of it as every octave of long ones. The upper end
//! of the band therefore governs lift-off. Class C at 60 km/h, correlated tracks, three seeds,
//! `T_LC` of the front wheels over 5 s: about 0, 0.37, 0.92, 1.67 and 2.57 s for an upper end
//! of 1, 2, 3, 5 and 10 cycles/m. A real tyre envelops waves shorter than its contact patch
//! (some 0.2 to 0.3 m): [`super::envelope`] models that (each harmonic scaled by
//! `sin(π n L) / (π n L)`, [`super::EnvelopedHarmonic`]), else choose the band for the
//! question, e.g. `[0.01, 3]`.
//!
//! # Random numbers
//!
//! One [`SplitMix64`] generator seeded with the run's seed draws, for `k = 0 .. N` in order,
//! `u_k` (position in the bin), `φ_k / 2π` and `ψ_k / 2π`, each as
//! [`SplitMix64::next_f64`]. So the left track does not depend on the right track's model, and
//! one seed gives one road, bit for bit. The seed is the caller's: the study layer derives a
//! run's seed from the study seed (ridesweep-study documents how).
//!
//! # Evaluation
//!
//! Summing `N` sines per evaluation would cost microseconds, and a run evaluates the road some
//! 10^5 times. [`HarmonicProfile`] therefore tabulates the height and its first two derivatives,
//! summed exactly, on a uniform grid of [`NODES_PER_WAVELENGTH`] nodes per shortest wavelength
//! (1 cm for the default band) over the length the caller asks for, and evaluates by quintic
//! Hermite interpolation of those values: `C²` (so the solver's polynomial model of the input
//! within a step stays accurate), with an interpolation error of order
//! `(2π h / λ)^6 / 46080` of the shortest harmonic, below 1e-6 of the profile's RMS height and
//! below 1e-4 of its RMS slope (tests measure it). The table is built octave by octave
//! ([`super::harmonic_table`]): each harmonic is summed on the coarsest power-of-two multiple
//! of the grid that keeps 10 nodes per its wavelength and the table's estimated error within
//! a quarter of one fine grid's, and the coarse sums are folded into the fine table through their own quintic
//! Hermite, so evaluation still reads one table. For the default band that sums some 250
//! harmonics per fine node instead of 1000, with an error of 4.9e-8 of the RMS height and
//! 7.2e-6 of the RMS slope on class C (one fine grid: 4.3e-8 and 7.1e-6); the set-up of a
//! 5-s class C run at 60 km/h (two 81-m tracks, harmonics and tables) takes some 7 to 16 ms
//! instead of 39 to 57 ms on the README's shared 2-core machine (`examples/profile_iso.rs`,
//! `setup 5`), the harmonics some 1 ms of it. Past the table the
//! profile is summed directly (correct, slow); the end of the table is declared as a kink so
//! that the switch happens at a solver stop.

use std::sync::{Arc, OnceLock};

pub use super::harmonic_table::Harmonic;
use super::harmonic_table::{
    self, Group, Terms, cell, cell_integral, quintic, quintic_with, slope_coefficients,
};
use super::matern::{Matern, matern};
use super::{Profile, Road, Side, SplitMix64, before, push_in, sin_cos};
use crate::error::ParamError;

/// The reference spatial frequency of ISO 8608, `n0` [cycles/m].
pub const N0_CYCLES_PER_M: f64 = 0.1;

/// Default harmonic band [cycles/m]: wavelengths from 100 m to 0.1 m.
pub const DEFAULT_BAND_CYCLES_PER_M: [f64; 2] = [0.01, 10.0];

/// Default number of harmonics (100 per octave over the default band).
pub const DEFAULT_HARMONICS: usize = 1000;

/// Largest RMS height [m] of a random road over its band.
const MAX_RMS_HEIGHT_M: f64 = 1.0;

/// Most harmonics a road may have.
pub const MAX_HARMONICS: usize = 100_000;

/// Table nodes per shortest wavelength of the profile.
pub const NODES_PER_WAVELENGTH: f64 = 10.0;

/// Most table nodes of one track (past them the profile is summed directly).
pub const MAX_TABLE_NODES: usize = 1 << 22;

/// Road class of ISO 8608.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum IsoClass {
    /// `Gd(n0) = 16e-6 m^3`.
    A,
    /// `Gd(n0) = 64e-6 m^3`.
    B,
    /// `Gd(n0) = 256e-6 m^3`.
    C,
    /// `Gd(n0) = 1024e-6 m^3`.
    D,
    /// `Gd(n0) = 4096e-6 m^3`.
    E,
    /// `Gd(n0) = 16384e-6 m^3`.
    F,
    /// `Gd(n0) = 65536e-6 m^3`.
    G,
    /// `Gd(n0) = 262144e-6 m^3`.
    H,
}

impl IsoClass {
    /// Every class, from A (smoothest) to H.
    pub const ALL: [IsoClass; 8] = [
        IsoClass::A,
        IsoClass::B,
        IsoClass::C,
        IsoClass::D,
        IsoClass::E,
        IsoClass::F,
        IsoClass::G,
        IsoClass::H,
    ];

    /// Geometric-mean displacement PSD at `n0 = 0.1` cycles/m [m^3]: `16e-6 * 4^i` for the
    /// `i`-th class from A.
    pub fn gd_n0_m3(self) -> f64 {
        16e-6 * f64::from(4u32.pow(self as u32))
    }

    /// The class's letter, `"A"` to `"H"`.
    pub fn letter(self) -> &'static str {
        ["A", "B", "C", "D", "E", "F", "G", "H"][self as usize]
    }
}

/// Coherence model `γ(n)` between the left and right tracks of a random road.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Coherence {
    /// Homogeneous isotropic road surface (Dodds and Robson, "The description of road surface
    /// roughness", J. Sound Vib. 31(2), 1973; Kamash and Robson, "The application of isotropy
    /// in road surface modelling", J. Sound Vib. 57(1), 1978): every direction on the surface
    /// has the same statistics, so the cross-spectrum of two tracks a distance `B` apart
    /// follows from the one-track spectrum. For `Gd ∝ n^-w` the surface spectrum is
    /// `∝ κ^-(w+1)` and
    ///
    /// `γ(n) = 2^(1-ν) / Γ(ν) · ξ^ν K_ν(ξ)`, `ν = w / 2`, `ξ = 2π n B`,
    ///
    /// with `K_ν` the modified Bessel function of the second kind: `ξ K_1(ξ)` for `w = 2`,
    /// exactly `exp(-2π n B)` for `w = 1`. Long waves are common to both tracks, waves much
    /// shorter than `B` independent.
    Isotropic {
        /// Distance `B` between the two wheel tracks [m] (`2 b` of the vehicle).
        track_width_m: f64,
    },
}

impl Coherence {
    /// `γ(n)` at spatial frequency `n` [cycles/m] for waviness `w`, in `[0, 1]`.
    pub fn gamma(&self, n_cycles_per_m: f64, exponent: f64) -> f64 {
        match *self {
            Coherence::Isotropic { track_width_m } => {
                let xi = std::f64::consts::TAU * n_cycles_per_m * track_width_m;
                matern(xi, 0.5 * exponent)
            }
        }
    }

    /// `γ` as a function of the spatial frequency for waviness `w`, with what does not
    /// depend on the frequency (`ln Γ(w / 2)`, Temme's `Γ` terms) computed once: the same
    /// bits as [`Coherence::gamma`], for a road's thousand harmonics.
    fn gamma_fn(&self, exponent: f64) -> impl Fn(f64) -> f64 + use<> {
        let m = Matern::new(0.5 * exponent);
        let Coherence::Isotropic { track_width_m } = *self;
        move |n_cycles_per_m| {
            let xi = std::f64::consts::TAU * n_cycles_per_m * track_width_m;
            m.at(xi)
        }
    }
}

/// How the right track relates to the left one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TrackCorrelation {
    /// The same profile under both tracks (`γ = 1`): pure bounce and pitch.
    Identical,
    /// Independent phases on the right (`γ = 0`).
    Independent,
    /// Phases mixed so that the coherence of the tracks is the model's.
    Correlated(Coherence),
}

/// An ISO 8608 random road, before its seed is chosen (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Iso8608 {
    /// `Gd(n0)` [m^3] at `n0 = 0.1` cycles/m, positive.
    pub gd_n0_m3: f64,
    /// Waviness `w` [-]: `Gd(n) = Gd(n0) (n / n0)^-w`; 2 in ISO 8608.
    pub exponent: f64,
    /// Band `[n_lo, n_hi]` of the harmonics [cycles/m], `0 < n_lo < n_hi`.
    pub band_cycles_per_m: [f64; 2],
    /// Number of harmonics `N`.
    pub harmonics: usize,
    /// Left-right relation.
    pub tracks: TrackCorrelation,
    /// Start distance `x0` [m]: level road before, height zero at it.
    pub start_m: f64,
}

impl Iso8608 {
    /// A road of class `class` with the defaults: `w = 2`, band 0.01 to 10 cycles/m, 1000
    /// harmonics, identical tracks, start at 0.
    pub fn class(class: IsoClass) -> Self {
        Self {
            gd_n0_m3: class.gd_n0_m3(),
            exponent: 2.0,
            band_cycles_per_m: DEFAULT_BAND_CYCLES_PER_M,
            harmonics: DEFAULT_HARMONICS,
            tracks: TrackCorrelation::Identical,
            start_m: 0.0,
        }
    }

    /// Checks every parameter; the error names the first bad one.
    pub fn validate(&self) -> Result<(), ParamError> {
        let bad = |name, value, expected| {
            Err(ParamError::Setting {
                name,
                value,
                expected,
            })
        };
        if !(self.gd_n0_m3.is_finite() && self.gd_n0_m3 > 0.0) {
            return bad(
                "gd_n0_m3",
                self.gd_n0_m3,
                "a finite spectral density greater than zero in m^3",
            );
        }
        if !(self.exponent.is_finite() && self.exponent > 0.0 && self.exponent <= 10.0) {
            return bad(
                "exponent",
                self.exponent,
                "a waviness greater than 0 and at most 10 (ISO 8608 uses 2)",
            );
        }
        let [lo, hi] = self.band_cycles_per_m;
        if !(lo.is_finite() && lo > 0.0) {
            return bad(
                "band_cycles_per_m[0]",
                lo,
                "a finite lowest frequency greater than zero in cycles/m",
            );
        }
        if !(hi.is_finite() && hi > lo) {
            return bad(
                "band_cycles_per_m[1]",
                hi,
                "a finite highest frequency greater than the lowest, in cycles/m",
            );
        }
        // A band reaching down to tiny frequencies makes the road's height (and the
        // harmonics' amplitudes) overflow: keep its RMS height within 1 m.
        let rms = self.rms_height_m();
        if !rms.is_finite() || rms > MAX_RMS_HEIGHT_M {
            return bad(
                "band_cycles_per_m[0]",
                lo,
                "a lowest frequency that keeps the road's RMS height within 1 m (ISO 8608's band starts at 0.011 cycles/m)",
            );
        }
        if !(1..=MAX_HARMONICS).contains(&self.harmonics) {
            return bad(
                "harmonics",
                self.harmonics as f64,
                "a number of harmonics from 1 to 100000",
            );
        }
        if let TrackCorrelation::Correlated(Coherence::Isotropic { track_width_m }) = self.tracks
            && !(track_width_m.is_finite() && track_width_m > 0.0)
        {
            return bad(
                "track_width_m",
                track_width_m,
                "a finite distance between the tracks greater than zero",
            );
        }
        if !self.start_m.is_finite() {
            return bad("start_m", self.start_m, "a finite distance in metres");
        }
        Ok(())
    }

    /// The RMS height [m] of the road over its band, `sqrt(∫ Gd(n) dn)`, in closed form
    /// (in logarithms, so that it is `inf` rather than NaN where it overflows).
    pub fn rms_height_m(&self) -> f64 {
        let [lo, hi] = self.band_cycles_per_m;
        let w = self.exponent;
        // ∫ n^-w dn over [lo, hi] = (hi^(1-w) - lo^(1-w)) / (1 - w), or ln(hi / lo) at w = 1.
        let ln_scale = self.gd_n0_m3.ln() + w * N0_CYCLES_PER_M.ln();
        let ln_integral = if (w - 1.0).abs() < 1e-12 {
            (hi / lo).ln().ln()
        } else {
            // The larger end term dominates; the other is a factor (1 - e^(-|d|)).
            let (a, b) = ((1.0 - w) * hi.ln(), (1.0 - w) * lo.ln());
            let (big, small) = if a > b { (a, b) } else { (b, a) };
            big + (-(small - big).exp()).ln_1p() - (1.0 - w).abs().ln()
        };
        (0.5 * (ln_scale + ln_integral)).exp()
    }

    /// `Gd(n)` [m^3] at spatial frequency `n` [cycles/m].
    pub fn gd_m3(&self, n_cycles_per_m: f64) -> f64 {
        let r = N0_CYCLES_PER_M / n_cycles_per_m;
        if self.exponent == 2.0 {
            self.gd_n0_m3 * r * r
        } else {
            self.gd_n0_m3 * r.powf(self.exponent)
        }
    }

    /// The two tracks for `seed`, tabulated over `length_m` [m] from the start (see the
    /// module documentation); `None` on the right for identical tracks.
    pub fn tracks(
        &self,
        seed: u64,
        length_m: f64,
    ) -> Result<(HarmonicProfile, Option<HarmonicProfile>), ParamError> {
        self.validate()?;
        if !(length_m.is_finite() && length_m >= 0.0) {
            // Checked before drawing anything.
            return Err(ParamError::Setting {
                name: "length_m",
                value: length_m,
                expected: "a finite length of road to tabulate, zero or more metres",
            });
        }
        let n = self.harmonics;
        let [lo, hi] = self.band_cycles_per_m;
        let ln_ratio = (hi / lo).ln();
        let edge = |k: usize| {
            if k == n {
                hi
            } else {
                lo * (ln_ratio * k as f64 / n as f64).exp()
            }
        };
        let mut g = SplitMix64::new(seed);
        let mut left = Vec::with_capacity(n);
        let mut right = Vec::with_capacity(n);
        let tau = std::f64::consts::TAU;
        let gamma_of = match self.tracks {
            TrackCorrelation::Correlated(c) => Some(c.gamma_fn(self.exponent)),
            _ => None,
        };
        for k in 0..n {
            let (e0, e1) = (edge(k), edge(k + 1));
            let u = g.next_f64();
            let phi = tau * g.next_f64();
            let psi = tau * g.next_f64();
            let f = e0 + u * (e1 - e0);
            let a = (2.0 * self.gd_m3(f) * (e1 - e0)).sqrt();
            left.push(Harmonic {
                cycles_per_m: f,
                amplitude_m: a,
                phase_rad: phi,
            });
            let gamma = match self.tracks {
                TrackCorrelation::Identical => continue,
                TrackCorrelation::Independent => 0.0,
                TrackCorrelation::Correlated(_) => gamma_of.as_ref().expect("correlated")(f),
            };
            // γ sin(θ + φ) + s sin(θ + ψ) = R sin(θ + χ).
            let s = (1.0 - gamma * gamma).max(0.0).sqrt();
            let (sp, cp) = sin_cos(phi);
            let (sq, cq) = sin_cos(psi);
            let (rs, rc) = (gamma * sp + s * sq, gamma * cp + s * cq);
            right.push(Harmonic {
                cycles_per_m: f,
                amplitude_m: a * rs.hypot(rc),
                phase_rad: rs.atan2(rc),
            });
        }
        let left = HarmonicProfile::new(&left, self.start_m, length_m)?;
        let right = match self.tracks {
            TrackCorrelation::Identical => None,
            _ => Some(HarmonicProfile::new(&right, self.start_m, length_m)?),
        };
        Ok((left, right))
    }

    /// The road for `seed`, tabulated over `length_m` [m] from the start; identical tracks
    /// share one table.
    pub fn road(&self, seed: u64, length_m: f64) -> Result<Road, ParamError> {
        Ok(match self.tracks(seed, length_m)? {
            (left, None) => Road::shared(Arc::new(left)),
            (left, Some(right)) => Road::new(Box::new(left), Box::new(right)),
        })
    }
}

/// A sum of harmonics from a start distance, tabulated for fast evaluation (see the module
/// documentation): `z(x) = Σ A_k [sin(2π n_k (x - x0) + φ_k) - sin φ_k]` for `x >= x0`, 0
/// before.
#[derive(Clone)]
pub struct HarmonicProfile {
    harmonics: Vec<Harmonic>,
    /// All the harmonics, for the exact sum.
    terms: Terms,
    /// The harmonics by table grid, coarsest first ([`harmonic_table::groups`]).
    groups: Vec<Group>,
    start_m: f64,
    /// `Σ A_k sin φ_k` [m], subtracted so that the profile starts at zero.
    offset_m: f64,
    /// Grid step `h` [m] and its inverse.
    grid_m: f64,
    inv_grid: f64,
    /// Number of table nodes.
    nodes: usize,
    /// `(z, z' h, z'' h²)` at the nodes `x0 + j h`, `z` with the offset subtracted; built on
    /// the first evaluation (an enveloped track reads only the harmonics of its point-contact
    /// track, so that table is never built).
    table: OnceLock<Vec<[f64; 3]>>,
    min_wavelength_m: f64,
}

impl HarmonicProfile {
    /// The profile of `harmonics` from `start_m`, tabulated over `length_m` [m] (at most
    /// [`MAX_TABLE_NODES`] nodes). Errors name `cycles_per_m` (finite, positive),
    /// `amplitude_m` or `phase_rad` (finite), `start_m` or `length_m`.
    pub fn new(harmonics: &[Harmonic], start_m: f64, length_m: f64) -> Result<Self, ParamError> {
        let bad = |name, value, expected| {
            Err(ParamError::Setting {
                name,
                value,
                expected,
            })
        };
        for h in harmonics {
            if !(h.cycles_per_m.is_finite() && h.cycles_per_m > 0.0) {
                return bad(
                    "cycles_per_m",
                    h.cycles_per_m,
                    "a finite spatial frequency greater than zero",
                );
            }
            if !h.amplitude_m.is_finite() {
                return bad("amplitude_m", h.amplitude_m, "a finite amplitude in metres");
            }
            if !h.phase_rad.is_finite() {
                return bad("phase_rad", h.phase_rad, "a finite phase in radians");
            }
        }
        if !start_m.is_finite() {
            return bad("start_m", start_m, "a finite distance in metres");
        }
        if !(length_m.is_finite() && length_m >= 0.0) {
            return bad(
                "length_m",
                length_m,
                "a finite length of road to tabulate, zero or more metres",
            );
        }
        Ok(Self::tabulated(harmonics, start_m, length_m, None))
    }

    /// The profile of checked `harmonics`, tabulated over `length_m`, with `offset_m`
    /// subtracted from the height (`None`: `Σ A_k sin φ_k`, so that it starts at zero).
    pub(crate) fn tabulated(
        harmonics: &[Harmonic],
        start_m: f64,
        length_m: f64,
        offset_m: Option<f64>,
    ) -> Self {
        let terms = Terms::new(harmonics);
        let n_max = harmonics.iter().map(|h| h.cycles_per_m).fold(0.0, f64::max);
        let min_wavelength_m = if n_max > 0.0 {
            1.0 / n_max
        } else {
            f64::INFINITY
        };
        let grid_m = if n_max > 0.0 {
            min_wavelength_m / NODES_PER_WAVELENGTH
        } else {
            1.0
        };
        let nodes = if length_m > 0.0 {
            // In floating point first: a length beyond `usize` must not overflow.
            ((length_m / grid_m).ceil() + 1.0).min(MAX_TABLE_NODES as f64) as usize
        } else {
            0
        };
        let groups = harmonic_table::groups(harmonics, grid_m, nodes);
        // Summed as the table sums node 0, so that the table starts at exactly zero.
        let offset_m = offset_m.unwrap_or_else(|| harmonic_table::start_sum(&groups));
        Self {
            harmonics: harmonics.to_vec(),
            terms,
            groups,
            start_m,
            offset_m,
            grid_m,
            inv_grid: 1.0 / grid_m,
            nodes,
            table: OnceLock::new(),
            min_wavelength_m,
        }
    }

    /// The harmonics, in order.
    pub fn harmonics(&self) -> &[Harmonic] {
        &self.harmonics
    }

    /// The table, built on first use.
    fn table(&self) -> &[[f64; 3]] {
        self.table.get_or_init(|| {
            harmonic_table::tabulate(&self.groups, self.grid_m, self.nodes, self.offset_m)
        })
    }

    /// `∫_{x0}^{x} z dx` [m²] of the table's interpolant (what [`Profile::eval`] returns),
    /// integrated exactly cell by cell from the start, for `x_m` from `x0` to the end of the
    /// table; `None` elsewhere. Costs a dozen operations per cell between `x0` and `x_m`: for
    /// the first metre of a profile (the tyre envelope's start), where summing the harmonics
    /// ([`Profile::integral_m2`]) would cost thousands of sines per call.
    pub(crate) fn table_integral_m2(&self, x_m: f64) -> Option<f64> {
        let u = (x_m - self.start_m) * self.inv_grid;
        let last = self.nodes.saturating_sub(1);
        if !(u >= 0.0 && u <= last as f64 && last > 0) {
            return None;
        }
        let table = self.table();
        let i = (u as usize).min(last - 1);
        let mut sum = 0.0;
        for k in 0..i {
            sum += cell_integral(&cell(table, k), 1.0);
        }
        sum += cell_integral(&cell(table, i), u - i as f64);
        Some(sum * self.grid_m)
    }

    /// Step of the table [m].
    pub fn grid_m(&self) -> f64 {
        self.grid_m
    }

    /// End of the table [m]: past it the profile is summed directly.
    pub fn table_end_m(&self) -> f64 {
        self.start_m + self.nodes.saturating_sub(1) as f64 * self.grid_m
    }

    /// `Σ A_k sin φ_k` [m]: the constant subtracted from the sum of the harmonics.
    pub fn offset_m(&self) -> f64 {
        self.offset_m
    }

    /// Start distance `x0` [m].
    pub fn start_m(&self) -> f64 {
        self.start_m
    }

    /// Height [m], slope and curvature [1/m] at `x_m >= x0`, summed term by term (no table).
    pub fn exact(&self, x_m: f64) -> (f64, f64, f64) {
        let [z, dz, ddz] = self.terms.sums_at(x_m - self.start_m);
        (z - self.offset_m, dz, ddz)
    }
}

/// Equal when the definition is: the table is a function of it, built or not.
impl PartialEq for HarmonicProfile {
    fn eq(&self, other: &Self) -> bool {
        self.harmonics == other.harmonics
            && self.start_m.to_bits() == other.start_m.to_bits()
            && self.offset_m.to_bits() == other.offset_m.to_bits()
            && self.grid_m.to_bits() == other.grid_m.to_bits()
            && self.nodes == other.nodes
    }
}

impl std::fmt::Debug for HarmonicProfile {
    // The table runs to megabytes: show its size, not its content.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HarmonicProfile")
            .field("harmonics", &self.harmonics.len())
            .field("start_m", &self.start_m)
            .field("offset_m", &self.offset_m)
            .field("grid_m", &self.grid_m)
            .field("table_nodes", &self.nodes)
            .field("min_wavelength_m", &self.min_wavelength_m)
            .finish()
    }
}

impl Profile for HarmonicProfile {
    fn eval(&self, x_m: f64, side: Side) -> (f64, f64) {
        if before(x_m, self.start_m, side) {
            return (0.0, 0.0);
        }
        let u = (x_m - self.start_m) * self.inv_grid;
        let last = self.nodes.saturating_sub(1);
        let in_table = u < last as f64 || (u == last as f64 && side == Side::Before && last > 0);
        if !in_table {
            let (z, dz, _) = self.exact(x_m);
            return (z, dz);
        }
        let i = (u as usize).min(last - 1);
        let (z, dz) = quintic(&cell(self.table(), i), u - i as f64);
        (z, dz * self.inv_grid)
    }

    /// [`HarmonicProfile::eval`]'s operations point by point (the same bits), with the table
    /// fetched once and each table cell's polynomial built once for the run of points inside
    /// it ([`Cursor`]).
    fn eval_many(&self, xs_m: &[f64], side_last: Side, out: &mut [(f64, f64)]) {
        debug_assert_eq!(xs_m.len(), out.len());
        let mut cur = Cursor::new(self);
        // Every point but the last from after (a constant side for the compiler to fold).
        if let Some(((&x_last, xs), (o_last, os))) = xs_m.split_last().zip(out.split_last_mut()) {
            for (&x, o) in xs.iter().zip(os) {
                *o = cur.eval(x, Side::After);
            }
            *o_last = cur.eval(x_last, side_last);
        }
    }

    fn kinks(&self, from_m: f64, to_m: f64, out: &mut Vec<f64>) {
        push_in(out, self.start_m, from_m, to_m);
        if self.nodes > 1 {
            push_in(out, self.table_end_m(), from_m, to_m);
        }
    }

    fn zero_before_m(&self) -> f64 {
        self.start_m
    }

    fn min_wavelength_m(&self) -> f64 {
        self.min_wavelength_m
    }

    fn harmonic_content(&self, order: u32) -> Option<f64> {
        Some(harmonic_table::content(&self.harmonics, order))
    }

    /// `Σ A_k (cos φ_k - cos(2π n_k u + φ_k)) / (2π n_k) - u · offset`, `u = x - x0`, from 0
    /// before `x0`; summed term by term (a microsecond per thousand harmonics).
    fn integral_m2(&self, x_m: f64) -> Option<f64> {
        if x_m <= self.start_m {
            return Some(0.0);
        }
        let u = x_m - self.start_m;
        let sum: f64 = self
            .harmonics
            .iter()
            .map(|h| {
                let k = std::f64::consts::TAU * h.cycles_per_m;
                let (_, c) = sin_cos(k * u + h.phase_rad);
                let (_, c0) = sin_cos(h.phase_rad);
                h.amplitude_m * (c0 - c) / k
            })
            .sum();
        Some(sum - u * self.offset_m)
    }
}

/// [`HarmonicProfile::eval`] at a run of points ([`Profile::eval_many`]), keeping the table
/// and the last cell's polynomial between them.
///
/// The cell index is walked forward from the previous point's (the next cell, for points in
/// increasing order a fraction of a cell apart) and computed as `eval` computes it for any
/// other point: the same index either way (`floor(u)` clipped to `last - 1`), without a
/// float-to-integer conversion per point, and the same operations on it, so the same bits.
struct Cursor<'a> {
    profile: &'a HarmonicProfile,
    /// Last node's index, and as a float.
    last: usize,
    last_f: f64,
    /// The table, fetched (and built, as by `eval`) at the first point inside it.
    table: Option<&'a [[f64; 3]]>,
    /// The cell in hand: its index, the index as a float (exact; `inf` before the first
    /// cell), its polynomial and its slope coefficients.
    i: usize,
    lo: f64,
    c: [f64; 6],
    d: [f64; 3],
}

impl<'a> Cursor<'a> {
    #[inline(always)]
    fn new(profile: &'a HarmonicProfile) -> Self {
        let last = profile.nodes.saturating_sub(1);
        Self {
            profile,
            last,
            last_f: last as f64,
            table: None,
            i: 0,
            lo: f64::INFINITY,
            c: [0.0; 6],
            d: [0.0; 3],
        }
    }

    /// `profile.eval(x_m, side)`, bit for bit.
    #[inline(always)]
    fn eval(&mut self, x_m: f64, side: Side) -> (f64, f64) {
        let p = self.profile;
        if before(x_m, p.start_m, side) {
            return (0.0, 0.0);
        }
        let (last, last_f) = (self.last, self.last_f);
        let u = (x_m - p.start_m) * p.inv_grid;
        let in_table = u < last_f || (u == last_f && side == Side::Before && last > 0);
        if !in_table {
            let (z, dz, _) = p.exact(x_m);
            return (z, dz);
        }
        // Here `0 <= u <= last`.
        let (i, lo) = (self.i, self.lo);
        let same = u >= lo && (u < lo + 1.0 || i + 1 == last);
        if !same {
            let next = u >= lo + 1.0 && i + 1 < last && (u < lo + 2.0 || i + 2 == last);
            if next {
                self.i = i + 1;
                self.lo = lo + 1.0;
            } else {
                self.i = (u as usize).min(last - 1);
                self.lo = self.i as f64;
            }
            let table = *self.table.get_or_insert_with(|| p.table());
            self.c = cell(table, self.i);
            self.d = slope_coefficients(&self.c);
        }
        let (z, dz) = quintic_with(&self.c, &self.d, u - self.lo);
        (z, dz * p.inv_grid)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::road::matern::ln_gamma;

    /// In-place radix-2 FFT of `(re, im)`, length a power of two.
    fn fft(re: &mut [f64], im: &mut [f64]) {
        let n = re.len();
        let mut j = 0;
        for i in 1..n {
            let mut bit = n >> 1;
            while j & bit != 0 {
                j ^= bit;
                bit >>= 1;
            }
            j |= bit;
            if i < j {
                re.swap(i, j);
                im.swap(i, j);
            }
        }
        let mut len = 2;
        while len <= n {
            let w = -std::f64::consts::TAU / len as f64;
            for start in (0..n).step_by(len) {
                for k in 0..len / 2 {
                    let (ws, wc) = (w * k as f64).sin_cos();
                    let (a, b) = (start + k, start + k + len / 2);
                    let tr = re[b] * wc - im[b] * ws;
                    let ti = re[b] * ws + im[b] * wc;
                    re[b] = re[a] - tr;
                    im[b] = im[a] - ti;
                    re[a] += tr;
                    im[a] += ti;
                }
            }
            len <<= 1;
        }
    }

    const DX: f64 = 0.05;
    const SEG: usize = 2048;

    /// Welch estimates, Hann window, 50 % overlap, segment mean removed: one-sided auto
    /// spectra of `a` and `b` [m^3] and the real part of their cross-spectrum, at the
    /// frequencies `m / (SEG DX)`, `m = 0 .. SEG / 2`.
    fn welch(a: &[f64], b: &[f64]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let w: Vec<f64> = (0..SEG)
            .map(|i| 0.5 - 0.5 * (std::f64::consts::TAU * i as f64 / SEG as f64).cos())
            .collect();
        let u: f64 = w.iter().map(|w| w * w).sum();
        let (mut gaa, mut gbb, mut gab) =
            (vec![0.0; SEG / 2], vec![0.0; SEG / 2], vec![0.0; SEG / 2]);
        let mut count = 0;
        let mut start = 0;
        while start + SEG <= a.len() {
            let spec = |x: &[f64]| {
                let mean = x.iter().sum::<f64>() / SEG as f64;
                let mut re: Vec<f64> = x.iter().zip(&w).map(|(x, w)| (x - mean) * w).collect();
                let mut im = vec![0.0; SEG];
                fft(&mut re, &mut im);
                (re, im)
            };
            let (ar, ai) = spec(&a[start..start + SEG]);
            let (br, bi) = spec(&b[start..start + SEG]);
            for m in 0..SEG / 2 {
                let k = 2.0 * DX / u;
                gaa[m] += k * (ar[m] * ar[m] + ai[m] * ai[m]);
                gbb[m] += k * (br[m] * br[m] + bi[m] * bi[m]);
                gab[m] += k * (ar[m] * br[m] + ai[m] * bi[m]);
            }
            count += 1;
            start += SEG / 2;
        }
        for g in [&mut gaa, &mut gbb, &mut gab] {
            g.iter_mut().for_each(|v| *v /= count as f64);
        }
        (gaa, gbb, gab)
    }

    fn samples(p: &dyn Profile, from_m: f64, n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| p.eval(from_m + i as f64 * DX, Side::After).0)
            .collect()
    }

    /// Least-squares fit of `ln G = ln Gd(n0) - w ln(n / n0)` over `[lo, hi]` cycles/m:
    /// `(Gd(n0), w)`.
    fn fit(g: &[f64], lo: f64, hi: f64) -> (f64, f64) {
        let df = 1.0 / (SEG as f64 * DX);
        let pts: Vec<(f64, f64)> = (1..g.len())
            .map(|m| (m as f64 * df, g[m]))
            .filter(|&(n, _)| n >= lo && n <= hi)
            .map(|(n, g)| ((n / N0_CYCLES_PER_M).ln(), g.ln()))
            .collect();
        let k = pts.len() as f64;
        let (mx, my) = pts
            .iter()
            .fold((0.0, 0.0), |(a, b), (x, y)| (a + x / k, b + y / k));
        let sxy: f64 = pts.iter().map(|(x, y)| (x - mx) * (y - my)).sum();
        let sxx: f64 = pts.iter().map(|(x, _)| (x - mx) * (x - mx)).sum();
        let slope = sxy / sxx;
        ((my - slope * mx).exp(), -slope)
    }

    /// Welch PSD over 1000 m at 0.05 m, averaged over 8 seeds, fitted over 0.05 .. 2
    /// cycles/m: `Gd(n0)` within 10 % and `w` within 2 ± 0.1.
    fn psd_fits(class: IsoClass) {
        let road = Iso8608::class(class);
        let n = 20_000;
        let mut avg = vec![0.0; SEG / 2];
        let seeds = 8;
        // Eight seeds of its own per class: independent evidence for each.
        for seed in (class as u64 * seeds)..(class as u64 + 1) * seeds {
            let (p, _) = road.tracks(seed, n as f64 * DX).unwrap();
            let z = samples(&p, 0.0, n);
            let (g, _, _) = welch(&z, &z);
            for (a, g) in avg.iter_mut().zip(g) {
                *a += g / seeds as f64;
            }
        }
        let (gd, w) = fit(&avg, 0.05, 2.0);
        let rel = gd / class.gd_n0_m3() - 1.0;
        // Printed for the record (`cargo test -- --nocapture`).
        #[allow(clippy::print_stdout)]
        {
            println!(
                "class {}: Gd(n0) fit {gd:.4e} m^3 ({:+.2} %), w fit {w:.4}",
                class.letter(),
                100.0 * rel
            );
        }
        assert!(rel.abs() < 0.10, "class {}: Gd(n0) {gd:e}", class.letter());
        assert!((w - 2.0).abs() < 0.1, "class {}: w {w}", class.letter());
    }

    #[test]
    fn psd_of_class_a() {
        psd_fits(IsoClass::A);
    }
    #[test]
    fn psd_of_class_b() {
        psd_fits(IsoClass::B);
    }
    #[test]
    fn psd_of_class_c() {
        psd_fits(IsoClass::C);
    }
    #[test]
    fn psd_of_class_d() {
        psd_fits(IsoClass::D);
    }
    #[test]
    fn psd_of_class_e() {
        psd_fits(IsoClass::E);
    }
    #[test]
    fn psd_of_class_f() {
        psd_fits(IsoClass::F);
    }
    #[test]
    fn psd_of_class_g() {
        psd_fits(IsoClass::G);
    }
    #[test]
    fn psd_of_class_h() {
        psd_fits(IsoClass::H);
    }

    #[test]
    fn class_values_follow_iso_8608() {
        let want = [
            16.0, 64.0, 256.0, 1024.0, 4096.0, 16384.0, 65536.0, 262144.0,
        ];
        for (c, w) in IsoClass::ALL.iter().zip(want) {
            assert_eq!(c.gd_n0_m3(), w * 1e-6);
        }
        let r = Iso8608::class(IsoClass::C);
        assert_eq!(r.gd_m3(0.1), 256e-6);
        assert!((r.gd_m3(1.0) - 2.56e-6).abs() < 1e-18);
    }

    #[test]
    fn a_seed_gives_one_profile_bit_for_bit() {
        let road = Iso8608 {
            tracks: TrackCorrelation::Independent,
            start_m: 3.0,
            ..Iso8608::class(IsoClass::D)
        };
        let (a, ar) = road.tracks(42, 50.0).unwrap();
        let (b, br) = road.tracks(42, 80.0).unwrap();
        let (c, _) = road.tracks(43, 50.0).unwrap();
        let (ar, br) = (ar.unwrap(), br.unwrap());
        let mut differs = 0;
        for i in 0..5000 {
            let x = 3.0 + i as f64 * 0.00997;
            assert_eq!(a.eval(x, Side::After), b.eval(x, Side::After), "at {x}");
            assert_eq!(ar.eval(x, Side::After), br.eval(x, Side::After), "at {x}");
            if a.eval(x, Side::After) != c.eval(x, Side::After) {
                differs += 1;
            }
        }
        assert!(differs > 4990, "{differs}");
        assert_eq!(a.harmonics(), b.harmonics());
        assert_ne!(a.harmonics(), ar.harmonics());
        // The left track is the same whatever the right track's model.
        let (same, none) = Iso8608 {
            tracks: TrackCorrelation::Identical,
            ..road
        }
        .tracks(42, 50.0)
        .unwrap();
        assert!(none.is_none());
        assert_eq!(same, a);
        // Pinned: a change to the generator would change every stored road. Phases are pure
        // IEEE arithmetic on the generator's output; frequencies and heights also go through
        // the platform's `exp` and `ln`, so they are pinned to a relative 1e-12.
        let close = |got: f64, bits: u64| {
            let want = f64::from_bits(bits);
            assert!((got / want - 1.0).abs() < 1e-12, "{got} vs {want}");
        };
        let (first, last) = (a.harmonics()[0], a.harmonics()[999]);
        assert_eq!(first.phase_rad.to_bits(), 0x3ff01371340ddce0);
        assert_eq!(last.phase_rad.to_bits(), 0x3fee192cac4b8679);
        close(first.cycles_per_m, 0x3f8495d4732f8365);
        close(first.amplitude_m, 0x3f6eb52b28dc384c);
        close(last.cycles_per_m, 0x4023ff4d1f27cd91);
        close(last.amplitude_m, 0x3f1f215a41bb434a);
        // The exact sum, and the table within its accuracy of it (1e-6 of the RMS height,
        // 0.035 m for class D; the octave-grouped table of issue 11 moved this value by
        // 2.2e-10 m from the one-grid table's 0xbf862ddde7c0625a).
        close(a.exact(10.0).0, 0xbf862ddde77b4ae4);
        close(a.eval(10.0, Side::After).0, 0xbf862ddde04c2392);
        assert!((a.eval(10.0, Side::After).0 - a.exact(10.0).0).abs() < 1e-6 * 0.035);
    }

    #[test]
    #[cfg(target_arch = "x86_64")]
    fn the_avx2_table_has_the_portable_bits() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        let (p, _) = Iso8608::class(IsoClass::C).tracks(5, 30.0).unwrap();
        let portable = harmonic_table::tabulate_impl(&p.groups, p.grid_m, p.nodes, p.offset_m);
        assert_eq!(portable, p.table());
    }

    #[test]
    fn starts_at_zero_with_its_kinks_declared() {
        let road = Iso8608 {
            start_m: 5.0,
            ..Iso8608::class(IsoClass::C)
        };
        let (p, _) = road.tracks(1, 20.0).unwrap();
        assert_eq!(p.eval(5.0, Side::Before), (0.0, 0.0));
        let (z, dz) = p.eval(5.0, Side::After);
        assert_eq!(z, 0.0);
        assert!(dz != 0.0);
        assert_eq!(p.eval(4.0, Side::After), (0.0, 0.0));
        let mut k = vec![];
        p.kinks(f64::NEG_INFINITY, 1e9, &mut k);
        assert_eq!(k, [5.0, p.table_end_m()]);
        assert!(p.table_end_m() >= 25.0 && p.table_end_m() < 25.0 + p.grid_m() * 1.5);
        assert_eq!(p.zero_before_m(), 5.0);
        let n_max = p
            .harmonics()
            .iter()
            .map(|h| h.cycles_per_m)
            .fold(0.0, f64::max);
        assert!(n_max <= 10.0 && n_max > 9.9);
        assert_eq!(p.min_wavelength_m(), 1.0 / n_max);
        // Past the table the profile is summed directly, continuous to rounding.
        let end = p.table_end_m();
        let (zb, db) = p.eval(end, Side::Before);
        let (za, da) = p.eval(end, Side::After);
        assert!(
            (zb - za).abs() < 1e-9 && (db - da).abs() < 1e-6,
            "{zb} {za} {db} {da}"
        );
        let (z, _) = p.eval(end + 3.3, Side::After);
        assert_eq!(z, p.exact(end + 3.3).0);
    }

    /// Accuracy of the table against the exact sum, in units of the profile's RMS height
    /// and slope; printed for the record.
    /// The integral of the table's interpolant (the tyre envelope's start) against the
    /// harmonics' exact antiderivative, over the first metre; `None` outside the table.
    #[test]
    fn table_integral_matches_the_exact_antiderivative() {
        let road = Iso8608 {
            start_m: 2.0,
            ..Iso8608::class(IsoClass::C)
        };
        let (p, _) = road.tracks(3, 1.2).unwrap();
        let mut worst = 0.0f64;
        for i in 0..=997 {
            let x = 2.0 + i as f64 * 0.001_003;
            let a = p.table_integral_m2(x).unwrap();
            let b = p.integral_m2(x).unwrap();
            worst = worst.max((a - b).abs());
        }
        // The height is some 1e-2 m here: its integral over a metre within 1e-9 m².
        assert!(worst < 1e-9, "{worst:e}");
        assert!(worst > 0.0, "the table is an interpolant, not the sum");
        assert_eq!(p.table_integral_m2(1.9), None);
        assert_eq!(p.table_integral_m2(p.table_end_m() + 0.01), None);
        assert_eq!(p.table_integral_m2(2.0), Some(0.0));
    }

    #[test]
    fn table_matches_the_exact_sum() {
        let road = Iso8608::class(IsoClass::C);
        let (p, _) = road.tracks(7, 100.0).unwrap();
        let (mut ez, mut ed, mut rz, mut rd) = (0.0f64, 0.0f64, 0.0, 0.0);
        let n = 20_000;
        for i in 0..n {
            // Off-grid points spread over the cells.
            let x = 0.5 + i as f64 * 0.004_987_3;
            let (z, dz) = p.eval(x, Side::After);
            let (zx, dzx, _) = p.exact(x);
            ez = ez.max((z - zx).abs());
            ed = ed.max((dz - dzx).abs());
            rz += zx * zx / n as f64;
            rd += dzx * dzx / n as f64;
        }
        let (rz, rd) = (rz.sqrt(), rd.sqrt());
        #[allow(clippy::print_stdout)]
        {
            println!(
                "table error: height {ez:.2e} m ({:.1e} of RMS {rz:.3e} m), slope {ed:.2e} ({:.1e} of RMS {rd:.3e})",
                ez / rz,
                ed / rd
            );
        }
        // The module's contract is 1e-6 and 1e-4; the octave-grouped table gives 4.9e-8 and
        // 7.2e-6 here (one fine grid gave 4.3e-8 and 7.1e-6), so hold it to twice that.
        assert!(ez < 1e-7 * rz, "{ez:e} vs RMS {rz:e}");
        assert!(ed < 1.5e-5 * rd, "{ed:e} vs RMS {rd:e}");
        // The variance is that of the spectrum: ∫ Gd = Gd(n0) n0² (1/lo - 1/hi).
        let var = 256e-6 * 0.01 * (1.0 / 0.01 - 1.0 / 10.0);
        let total: f64 = p
            .harmonics()
            .iter()
            .map(|h| h.amplitude_m.powi(2) / 2.0)
            .sum();
        assert!((total / var - 1.0).abs() < 0.02, "{total} vs {var}");
    }

    #[test]
    fn isotropic_coherence_has_its_closed_forms() {
        // w = 1: exp(-ξ); w = 2: ξ K_1(ξ), K_1(1) = 0.601907230197234574737540.
        for xi in [0.01, 0.3, 1.0, 2.5, 10.0] {
            assert!((matern(xi, 0.5) - (-xi).exp()).abs() < 1e-12, "{xi}");
        }
        assert!((matern(1.0, 1.0) - 0.601_907_230_197_234_6).abs() < 1e-12);
        assert!((ln_gamma(0.5) - 0.5 * std::f64::consts::PI.ln()).abs() < 1e-13);
        assert!((ln_gamma(1.75) - (-0.084_401_121_020_485_55f64)).abs() < 1e-12);
        assert!((ln_gamma(4.0) - 6.0f64.ln()).abs() < 1e-12);
        assert_eq!(matern(0.0, 1.0), 1.0);
        let c = Coherence::Isotropic { track_width_m: 1.8 };
        let mut last = 1.0;
        for i in 0..100 {
            let g = c.gamma(0.001 * 1.1f64.powi(i), 2.0);
            assert!(g <= last && (0.0..=1.0).contains(&g));
            last = g;
        }
        assert!(last < 1e-6);
    }

    #[test]
    fn correlated_tracks_have_the_model_coherence() {
        let b = 1.8;
        let coherence = Coherence::Isotropic { track_width_m: b };
        let road = Iso8608 {
            tracks: TrackCorrelation::Correlated(coherence),
            ..Iso8608::class(IsoClass::C)
        };
        let n = 20_000;
        let (mut gll, mut grr, mut glr) =
            (vec![0.0; SEG / 2], vec![0.0; SEG / 2], vec![0.0; SEG / 2]);
        for seed in 100..116 {
            let (l, r) = road.tracks(seed, n as f64 * DX).unwrap();
            let (zl, zr) = (samples(&l, 0.0, n), samples(&r.unwrap(), 0.0, n));
            let (a, b, c) = welch(&zl, &zr);
            for m in 0..SEG / 2 {
                gll[m] += a[m];
                grr[m] += b[m];
                glr[m] += c[m];
            }
        }
        let df = 1.0 / (SEG as f64 * DX);
        for n_want in [0.03, 0.06, 0.1, 0.2, 0.4] {
            let m = (n_want / df).round() as usize;
            // Average a few bins (5 % of the frequency either side) for a steadier estimate.
            let (mut ll, mut rr, mut lr) = (0.0, 0.0, 0.0);
            let w = (m / 20).max(1);
            for k in m - w..=m + w {
                ll += gll[k];
                rr += grr[k];
                lr += glr[k];
            }
            let got = lr / (ll * rr).sqrt();
            let want = coherence.gamma(m as f64 * df, 2.0);
            #[allow(clippy::print_stdout)]
            {
                println!(
                    "coherence at {:.3} cycles/m: {got:.3} (model {want:.3})",
                    m as f64 * df
                );
            }
            assert!((got - want).abs() < 0.1, "at {n_want}: {got} vs {want}");
            assert!(
                (rr / ll - 1.0).abs() < 0.3,
                "right spectrum at {n_want}: {}",
                rr / ll
            );
        }
    }

    #[test]
    fn harmonic_profiles_check_their_terms() {
        let ok = Harmonic {
            cycles_per_m: 1.0,
            amplitude_m: 0.01,
            phase_rad: 0.3,
        };
        let name =
            |h: Harmonic, start: f64, len: f64| match HarmonicProfile::new(&[ok, h], start, len) {
                Err(ParamError::Setting { name, .. }) => name,
                other => panic!("{other:?}"),
            };
        assert_eq!(
            name(
                Harmonic {
                    cycles_per_m: 0.0,
                    ..ok
                },
                0.0,
                1.0
            ),
            "cycles_per_m"
        );
        assert_eq!(
            name(
                Harmonic {
                    amplitude_m: f64::NAN,
                    ..ok
                },
                0.0,
                1.0
            ),
            "amplitude_m"
        );
        assert_eq!(
            name(
                Harmonic {
                    phase_rad: f64::INFINITY,
                    ..ok
                },
                0.0,
                1.0
            ),
            "phase_rad"
        );
        assert_eq!(name(ok, f64::NAN, 1.0), "start_m");
        assert_eq!(name(ok, 0.0, -1.0), "length_m");
        // One harmonic: the table follows the sine it is, within the quintic Hermite bound
        // (2π h / λ)^6 / 46080 = 1.3e-6 of its amplitude at 10 nodes per wavelength.
        let p = HarmonicProfile::new(&[ok], 2.0, 10.0).unwrap();
        assert_eq!(p.grid_m(), 0.1);
        for i in 0..1000 {
            let x = 2.0 + i as f64 * 0.009_73;
            let want = 0.01 * ((std::f64::consts::TAU * (x - 2.0) + 0.3).sin() - 0.3f64.sin());
            assert!(
                (p.eval(x, Side::After).0 - want).abs() < 1.3e-6 * 0.01,
                "{x}"
            );
            assert!((p.exact(x).0 - want).abs() < 1e-15, "{x}");
        }
        // A length whose node count does not fit `usize` caps the table (it overflowed).
        let far = HarmonicProfile::new(&[ok], 0.0, 1e30).unwrap();
        assert_eq!(far.table_end_m(), (MAX_TABLE_NODES - 1) as f64 * 0.1);
        let x = 1e6 + 0.25;
        let want = 0.01 * ((std::f64::consts::TAU * x + 0.3).sin() - 0.3f64.sin());
        assert!(
            (far.eval(x, Side::After).0 - want).abs() < 1e-9,
            "past the table"
        );
    }

    /// `eval_many` is `eval` bit for bit on a class C track: runs of step-like points
    /// across the whole table (one to two cells per run, so the cursor keeps, walks and
    /// re-indexes cells), every cell boundary of a stretch and the floats either side of
    /// it, the start with either side, the table's end with either side and past it (the
    /// exact sum), and runs out of order.
    #[test]
    fn eval_many_is_eval_bit_for_bit() {
        use crate::road::{assert_eval_many_is_eval, next_up};
        let (p, _) = Iso8608 {
            start_m: 1.5,
            ..Iso8608::class(IsoClass::C)
        }
        .tracks(3, 12.0)
        .unwrap();
        let (x0, g, end) = (p.start_m(), p.grid_m(), p.table_end_m());
        let mut rng = SplitMix64::new(9);
        // Runs of 4 points 0.15 cells apart (a step of 0.6 cells, as the solver's), and
        // further apart (the next cell or one beyond), from before the start to past the end.
        for spacing in [0.15, 0.6, 1.3, 2.4] {
            let mut first = x0 - 2.0 * g;
            while first < end + g {
                let xs: Vec<f64> = (0..4).map(|k| first + k as f64 * spacing * g).collect();
                for side in [Side::After, Side::Before] {
                    assert_eval_many_is_eval(&p, &xs, side);
                }
                first += (0.3 + 0.7 * rng.next_f64()) * g;
            }
        }
        // Cell boundaries and their neighbours, in one increasing run.
        let mut xs = vec![];
        for j in 1..60 {
            let b = x0 + j as f64 * g;
            let below = f64::from_bits(b.to_bits() - 1);
            xs.extend([below, b, next_up(b)]);
        }
        let out = assert_eval_many_is_eval(&p, &xs, Side::After);
        assert!(out.iter().any(|&(z, _)| z != 0.0));
        // The start: before, at it from either side, and just after.
        for side in [Side::Before, Side::After] {
            assert_eval_many_is_eval(&p, &[x0 - 0.5 * g, x0], side);
            assert_eval_many_is_eval(&p, &[x0, next_up(x0), x0 + 0.5 * g], side);
        }
        // The end of the table: from before (the last cell, clipped) or after (the sum).
        let before_end = f64::from_bits(end.to_bits() - 1);
        for side in [Side::Before, Side::After] {
            let out = assert_eval_many_is_eval(
                &p,
                &[end - 2.2 * g, end - 1.1 * g, end - 0.4 * g, before_end, end],
                side,
            );
            if side == Side::After {
                let (z, dz, _) = p.exact(end);
                assert_eq!(out[4], (z, dz), "past the table: the exact sum");
            }
            assert_eval_many_is_eval(&p, &[end - 0.3 * g, end, end + 0.2 * g], side);
        }
        // Out of order and repeated: still each point's own value.
        let xs = [
            x0 + 7.3 * g,
            x0 + 2.1 * g,
            x0 + 2.1 * g,
            x0 + 9.9 * g,
            x0 + 9.2 * g,
        ];
        assert_eval_many_is_eval(&p, &xs, Side::After);
    }

    /// The closed-form RMS height equals a fine quadrature of `Gd` over the band, and a band
    /// down to 1e-300 cycles/m (whose harmonics overflowed to infinite amplitudes and
    /// panicked every run) is refused naming its lowest frequency.
    #[test]
    fn the_rms_height_is_the_spectral_integral_and_bounds_the_band() {
        for (exponent, band) in [
            (2.0, [0.011, 2.83]),
            (1.5, [0.05, 10.0]),
            (1.0, [0.01, 1.0]),
        ] {
            let iso = Iso8608 {
                exponent,
                band_cycles_per_m: band,
                ..Iso8608::class(IsoClass::D)
            };
            // Trapezoid in ln n with 200,000 points.
            let (a, b) = (band[0].ln(), band[1].ln());
            let m = 200_000;
            let mut sum = 0.0;
            for k in 0..=m {
                let u = a + (b - a) * k as f64 / m as f64;
                let w = if k == 0 || k == m { 0.5 } else { 1.0 };
                sum += w * iso.gd_m3(u.exp()) * u.exp();
            }
            let numeric = (sum * (b - a) / m as f64).sqrt();
            let closed = iso.rms_height_m();
            assert!(
                (closed - numeric).abs() < 1e-8 * numeric,
                "{closed} vs {numeric}"
            );
        }
        let tiny = Iso8608 {
            band_cycles_per_m: [1e-300, 2e-300],
            ..Iso8608::class(IsoClass::C)
        };
        assert!(matches!(
            tiny.validate(),
            Err(ParamError::Setting {
                name: "band_cycles_per_m[0]",
                ..
            })
        ));
        assert!(Iso8608::class(IsoClass::H).validate().is_ok());
    }

    #[test]
    fn bad_parameters_are_named() {
        let name = |r: Iso8608| match r.validate().unwrap_err() {
            ParamError::Setting { name, .. } => name,
            other => panic!("{other:?}"),
        };
        let c = Iso8608::class(IsoClass::B);
        assert_eq!(name(Iso8608 { gd_n0_m3: 0.0, ..c }), "gd_n0_m3");
        assert_eq!(
            name(Iso8608 {
                exponent: f64::NAN,
                ..c
            }),
            "exponent"
        );
        assert_eq!(
            name(Iso8608 {
                band_cycles_per_m: [0.0, 1.0],
                ..c
            }),
            "band_cycles_per_m[0]"
        );
        assert_eq!(
            name(Iso8608 {
                band_cycles_per_m: [1.0, 1.0],
                ..c
            }),
            "band_cycles_per_m[1]"
        );
        assert_eq!(name(Iso8608 { harmonics: 0, ..c }), "harmonics");
        assert_eq!(
            name(Iso8608 {
                tracks: TrackCorrelation::Correlated(Coherence::Isotropic {
                    track_width_m: -1.0
                }),
                ..c
            }),
            "track_width_m"
        );
        assert_eq!(
            name(Iso8608 {
                start_m: f64::NAN,
                ..c
            }),
            "start_m"
        );
        assert!(c.tracks(0, f64::NAN).is_err());
    }
}

//! Modes of the in-contact vehicle: undamped natural frequencies and shapes from `K φ = ω² M φ`,
//! damped frequencies and damping ratios from the eigenvalues of the state matrix `A`.
//!
//! Each mode is named for the coordinate that holds most of its kinetic energy `m_i |φ_i|²`
//! (body bounce, pitch and roll; axle hop and tramp). A real eigenvalue of `A` is an
//! overdamped mode: it has no frequency, only a decay rate `-λ` [1/s] (time constant `-1/λ`).

use faer::Mat;

use crate::model::{ContactState, LinearSystem, MatrixForm, NQ, NX};
use crate::vehicle::Vehicle;

/// The name of the mode dominated by coordinate `k` of `q` (`body bounce`, `front axle hop`, ...).
pub fn mode_name(k: usize) -> &'static str {
    const NAMES: [&str; NQ] = [
        "body bounce",
        "body pitch",
        "body roll",
        "front axle hop",
        "front axle tramp",
        "rear axle hop",
        "rear axle tramp",
    ];
    NAMES[k]
}

/// The coordinate holding the largest share of `Σ m_i |φ_i|²`, and that share (0 to 1).
fn dominant(mass: &[f64; NQ], magnitude_sq: impl Fn(usize) -> f64) -> (usize, f64) {
    let shares = energy_shares(mass, magnitude_sq);
    let (k, e) = shares
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .expect("seven coordinates");
    (k, *e)
}

/// Shares (summing to 1) of `m_i |φ_i|²` per coordinate.
fn energy_shares(mass: &[f64; NQ], magnitude_sq: impl Fn(usize) -> f64) -> [f64; NQ] {
    let energy: [f64; NQ] = std::array::from_fn(|i| mass[i] * magnitude_sq(i));
    let total = energy.iter().fold(0.0, |a, e| a + e);
    energy.map(|e| if total > 0.0 { e / total } else { 0.0 })
}

/// A second coordinate counts in a mode's name when it holds at least this share.
const COUPLED_SHARE: f64 = 0.25;

/// One undamped mode.
#[derive(Debug, Clone, PartialEq)]
pub struct UndampedMode {
    /// Natural frequency [Hz].
    pub frequency_hz: f64,
    /// Mode shape in the coordinates of `q`, scaled so that its largest entry is +1.
    pub shape: [f64; NQ],
}

impl UndampedMode {
    /// The coordinate (index into `q`) holding the largest share of the mode's kinetic energy
    /// `m_i φ_i²`, and that share (0 to 1), for the vehicle `v` the mode belongs to.
    pub fn dominant_coordinate(&self, v: &Vehicle) -> (usize, f64) {
        let mass = MatrixForm::new(v, ContactState::ALL).m;
        dominant(&mass, |i| self.shape[i] * self.shape[i])
    }
}

/// One damped mode (a complex pair, or a real overdamped root).
#[derive(Debug, Clone, PartialEq)]
pub struct DampedMode {
    /// Damped frequency `|Im λ| / 2π` [Hz]; 0 for a real root.
    pub frequency_hz: f64,
    /// Damping ratio `-Re λ / |λ|` [-]; 1 for a real root.
    pub damping_ratio: f64,
    /// Decay rate `-Re λ` [1/s].
    pub decay_rate_per_s: f64,
    /// Whether the root is real: the mode decays without oscillating.
    pub overdamped: bool,
    /// Index into `q` of the coordinate with the largest share of `Σ m_i |φ_i|²` over the
    /// displacement part `φ` of the eigenvector.
    pub dominant_coordinate: usize,
    /// That share (0 to 1).
    pub dominant_share: f64,
    /// The coordinate with the next largest share when it holds at least a quarter (a
    /// coupled mode, e.g. the slow overdamped root of an axle that moves with the body).
    pub coupled_coordinate: Option<usize>,
}

impl DampedMode {
    /// The mode's name from its dominant coordinate, e.g. `front axle hop`, or for a coupled
    /// mode both names, e.g. `rear axle tramp + body roll`.
    pub fn name(&self) -> String {
        match self.coupled_coordinate {
            Some(k) => format!("{} + {}", mode_name(self.dominant_coordinate), mode_name(k)),
            None => mode_name(self.dominant_coordinate).to_owned(),
        }
    }

    /// Time constant `1 / decay rate` [s].
    pub fn time_constant_s(&self) -> f64 {
        1.0 / self.decay_rate_per_s
    }
}

/// Modes of the vehicle with all wheels on the road.
#[derive(Debug, Clone, PartialEq)]
pub struct Modes {
    /// Undamped modes, by increasing frequency.
    pub undamped: Vec<UndampedMode>,
    /// Damped modes, by increasing `|λ|`; one entry per complex-conjugate pair.
    pub damped: Vec<DampedMode>,
}

/// Computes the modes of the in-contact system.
pub fn modes(v: &Vehicle) -> Modes {
    let mf = MatrixForm::new(v, ContactState::ALL);
    let inv_sqrt_m: [f64; NQ] = std::array::from_fn(|i| 1.0 / mf.m[i].sqrt());
    let sym = Mat::from_fn(NQ, NQ, |i, j| inv_sqrt_m[i] * mf.k[i][j] * inv_sqrt_m[j]);
    let evd = sym
        .self_adjoint_eigen(faer::Side::Lower)
        .expect("symmetric eigen-decomposition of a 7x7 matrix converges");
    let (s, u) = (evd.S(), evd.U());
    let mut undamped: Vec<UndampedMode> = (0..NQ)
        .map(|k| {
            let w2 = s.column_vector()[k].max(0.0);
            let mut shape: [f64; NQ] = std::array::from_fn(|i| u[(i, k)] * inv_sqrt_m[i]);
            let big = shape
                .iter()
                .copied()
                .fold(0.0f64, |m, x| if x.abs() > m.abs() { x } else { m });
            for x in &mut shape {
                *x /= big;
            }
            UndampedMode {
                frequency_hz: w2.sqrt() / std::f64::consts::TAU,
                shape,
            }
        })
        .collect();
    undamped.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));

    let sys = LinearSystem::new(v, ContactState::ALL);
    let a = Mat::from_fn(NX, NX, |i, j| sys.a[i][j]);
    let eig = a
        .eigen()
        .expect("eigen-decomposition of a 14x14 matrix converges");
    let (values, vectors) = (eig.S().column_vector(), eig.U());
    let mut damped: Vec<DampedMode> = (0..NX)
        .filter(|&k| values[k].im >= 0.0)
        .map(|k| {
            let l = values[k];
            let mag = (l.re * l.re + l.im * l.im).sqrt();
            let magnitude_sq = |i: usize| {
                let u = vectors[(i, k)];
                u.re * u.re + u.im * u.im
            };
            let (coordinate, share) = dominant(&mf.m, magnitude_sq);
            let shares = energy_shares(&mf.m, magnitude_sq);
            let coupled = (0..NQ)
                .filter(|&i| i != coordinate && shares[i] >= COUPLED_SHARE)
                .max_by(|&a, &b| shares[a].total_cmp(&shares[b]));
            DampedMode {
                frequency_hz: l.im / std::f64::consts::TAU,
                damping_ratio: -l.re / mag,
                decay_rate_per_s: -l.re,
                overdamped: l.im == 0.0,
                dominant_coordinate: coordinate,
                dominant_share: share,
                coupled_coordinate: coupled,
            }
        })
        .collect();
    damped.sort_by(|a, b| {
        let ma = a
            .decay_rate_per_s
            .hypot(a.frequency_hz * std::f64::consts::TAU);
        let mb = b
            .decay_rate_per_s
            .hypot(b.frequency_hz * std::f64::consts::TAU);
        ma.total_cmp(&mb)
    });
    Modes { undamped, damped }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaz66_modes_solve_the_eigenproblem_and_look_like_a_truck() {
        let v = Vehicle::gaz66();
        let m = modes(&v);
        assert_eq!(m.undamped.len(), 7);
        let mf = MatrixForm::new(&v, ContactState::ALL);
        for mode in &m.undamped {
            // K φ = ω² M φ, to rounding.
            let w2 = (std::f64::consts::TAU * mode.frequency_hz).powi(2);
            let scale = (0..NQ)
                .flat_map(|i| (0..NQ).map(move |j| (i, j)))
                .map(|(i, j)| (mf.k[i][j] * mode.shape[j]).abs())
                .fold(0.0, f64::max);
            for i in 0..NQ {
                let kphi: f64 = (0..NQ).map(|j| mf.k[i][j] * mode.shape[j]).sum();
                assert!(
                    (kphi - w2 * mf.m[i] * mode.shape[i]).abs() <= 1e-9 * scale,
                    "{mode:?}"
                );
            }
        }
        // Three body modes (bounce, pitch, roll) between 2 and 5 Hz (a stiffly sprung truck),
        // four axle modes (hop and tramp) above 8 Hz.
        for k in 0..3 {
            let f = m.undamped[k].frequency_hz;
            assert!(f > 2.0 && f < 5.0, "{:?}", m.undamped[k]);
        }
        // The lowest is body bounce, the next body roll.
        assert_eq!(m.undamped[0].shape[0], 1.0);
        assert_eq!(m.undamped[1].shape[2].abs(), 1.0);
        for k in 3..7 {
            assert!(m.undamped[k].frequency_hz > 8.0, "{:?}", m.undamped[k]);
        }
        // The fastest decay is the tyre-damped axle roll, about 634 1/s (issue text).
        let fastest = m
            .damped
            .iter()
            .map(|d| d.decay_rate_per_s)
            .fold(0.0, f64::max);
        assert!(fastest > 600.0 && fastest < 670.0, "{fastest}");
        assert!(m.damped.iter().all(|d| d.decay_rate_per_s > 0.0));
    }

    #[test]
    fn damped_modes_are_named_and_overdamped_roots_flagged() {
        let v = Vehicle::gaz66();
        let m = modes(&v);
        // 14 states: 3 lightly damped body pairs and 8 real roots (the heavily tyre-damped
        // axle modes split into pairs of real roots).
        let oscillatory: Vec<_> = m.damped.iter().filter(|d| !d.overdamped).collect();
        assert_eq!(oscillatory.len(), 3, "{:?}", m.damped);
        assert_eq!(m.damped.len() - oscillatory.len(), 8);
        for d in &m.damped {
            assert_eq!(d.overdamped, d.frequency_hz == 0.0);
            assert!(d.dominant_share > 0.3 && d.dominant_share <= 1.0, "{d:?}");
            if d.overdamped {
                assert_eq!(d.damping_ratio, 1.0);
            }
        }
        let mut body: Vec<_> = oscillatory.iter().map(|d| d.name()).collect();
        body.sort_unstable();
        assert_eq!(body, ["body bounce", "body pitch", "body roll"]);
        // The four fast real roots are the tyre-damped hop and tramp of each axle, each owned
        // by one axle coordinate; the four slow ones are axles creeping with the body.
        let mut fast: Vec<_> = m
            .damped
            .iter()
            .filter(|d| d.decay_rate_per_s > 100.0)
            .collect();
        assert_eq!(fast.len(), 4);
        fast.sort_by_key(|d| d.dominant_coordinate);
        for (d, k) in fast.iter().zip(3..NQ) {
            assert!(d.overdamped && d.dominant_share > 0.99, "{d:?}");
            assert_eq!(d.dominant_coordinate, k);
            assert_eq!(d.name(), mode_name(k));
        }
        let slow = m
            .damped
            .iter()
            .filter(|d| d.overdamped && d.decay_rate_per_s < 100.0);
        assert!(
            slow.clone().all(|d| d.coupled_coordinate.is_some()),
            "{:?}",
            m.damped
        );
        // A real root λ of A satisfies det(A - λ I) = 0: its eigenvector's decay is the
        // root of the axle-roll equation for the front axle tramp, `J λ² - c λ + k = 0` with
        // the tyre and suspension terms, when the body is held (a check computed another way,
        // to 5 %: the body couples weakly through the suspension).
        let j = v.j_c1;
        let c = 2.0 * v.c_tf * v.c * v.c + 2.0 * v.c_lf * v.b * v.b;
        let k = 2.0 * v.k_tf * v.c * v.c + 2.0 * v.k_lf * v.b * v.b;
        let disc = (c * c - 4.0 * j * k).sqrt();
        let fast = (c + disc) / (2.0 * j);
        let tramp = m
            .damped
            .iter()
            .filter(|d| d.dominant_coordinate == 4 && d.coupled_coordinate.is_none())
            .map(|d| d.decay_rate_per_s)
            .fold(0.0, f64::max);
        assert!((tramp - fast).abs() < 0.05 * fast, "{tramp} vs {fast}");
    }
}

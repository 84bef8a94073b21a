//! Modes of the in-contact vehicle: undamped natural frequencies and shapes from `K φ = ω² M φ`,
//! damped frequencies and damping ratios from the eigenvalues of the state matrix `A`.

use faer::Mat;

use crate::model::{ContactState, LinearSystem, MatrixForm, NQ, NX};
use crate::vehicle::Vehicle;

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
        let energy: [f64; NQ] = std::array::from_fn(|i| mass[i] * self.shape[i] * self.shape[i]);
        let total = energy.iter().fold(0.0, |a, e| a + e);
        let (k, e) = energy
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .expect("seven coordinates");
        (k, e / total)
    }
}

/// One damped mode (a complex pair, or a real overdamped root).
#[derive(Debug, Clone, PartialEq)]
pub struct DampedMode {
    /// Damped frequency `|Im λ| / 2π` [Hz]; 0 for a real root.
    pub frequency_hz: f64,
    /// Damping ratio `-Re λ / |λ|` [-].
    pub damping_ratio: f64,
    /// Decay rate `-Re λ` [1/s].
    pub decay_rate_per_s: f64,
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
        .eigenvalues()
        .expect("eigenvalues of a 14x14 matrix converge");
    let mut damped: Vec<DampedMode> = eig
        .iter()
        .filter(|l| l.im >= 0.0)
        .map(|l| {
            let mag = (l.re * l.re + l.im * l.im).sqrt();
            DampedMode {
                frequency_hz: l.im / std::f64::consts::TAU,
                damping_ratio: -l.re / mag,
                decay_rate_per_s: -l.re,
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
}

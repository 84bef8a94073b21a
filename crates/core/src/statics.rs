//! Static equilibrium `q0 = K(1,1,1,1)^-1 F0` (MODEL.md section 5) and static wheel loads.

use faer::Mat;

use crate::linalg;
use crate::model::{self, ContactState, MatrixForm, NQ, NX};
use crate::vehicle::Vehicle;

/// Static equilibrium coordinates `q0` [m, rad] on a level road with all wheels in contact.
pub fn equilibrium(v: &Vehicle) -> [f64; NQ] {
    let mf = MatrixForm::new(v, ContactState::ALL);
    let k = Mat::from_fn(NQ, NQ, |i, j| mf.k[i][j]);
    let f0 = MatrixForm::excitation(v, ContactState::ALL, &[0.0; 4], &[0.0; 4]);
    let q = linalg::solve(&k, &f0);
    std::array::from_fn(|i| q[i])
}

/// The change of the static equilibrium per metre of road height under each wheel: column
/// `j` is `K^-1 (F(e_j) - F(0))`, the positions' shift [m or rad per m] when wheel `j`'s road
/// stands 1 m higher, all wheels in contact. The equilibrium on road heights `z` is
/// `q0 + Σ_j z_j shift[j]` (the model is linear).
pub fn road_shift(v: &Vehicle) -> [[f64; NQ]; 4] {
    let mf = MatrixForm::new(v, ContactState::ALL);
    let k = Mat::from_fn(NQ, NQ, |i, j| mf.k[i][j]);
    let f0 = MatrixForm::excitation(v, ContactState::ALL, &[0.0; 4], &[0.0; 4]);
    std::array::from_fn(|j| {
        let mut z = [0.0; 4];
        z[j] = 1.0;
        let f = MatrixForm::excitation(v, ContactState::ALL, &z, &[0.0; 4]);
        let df: Vec<f64> = f.iter().zip(&f0).map(|(a, b)| a - b).collect();
        let q = linalg::solve(&k, &df);
        std::array::from_fn(|i| q[i])
    })
}

/// The initial state `x0 = [q0, 0]`.
pub fn initial_state(v: &Vehicle) -> [f64; NX] {
    let mut x = [0.0; NX];
    x[..NQ].copy_from_slice(&equilibrium(v));
    x
}

/// Static road reactions `R_Dj,static` [N] at `q0`.
pub fn static_wheel_loads(v: &Vehicle) -> [f64; 4] {
    let q0 = equilibrium(v);
    model::tyre_test_forces(v, &q0, &[0.0; NQ], &[0.0; 4], &[0.0; 4])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaz66_equilibrium_matches_model_md_to_four_decimals() {
        let q0 = equilibrium(&Vehicle::gaz66());
        let want = [-0.0351, 0.0005, 0.0, -0.0111, 0.0, -0.0099, 0.0];
        for i in 0..NQ {
            assert!(
                (q0[i] - want[i]).abs() < 0.5e-4,
                "q0[{i}] = {} vs {}",
                q0[i],
                want[i]
            );
        }
    }

    #[test]
    fn static_loads_carry_the_weight() {
        let v = Vehicle::gaz66();
        let r = static_wheel_loads(&v);
        let total: f64 = r.iter().sum();
        let weight = (v.m_b + v.m_c1 + v.m_c2) * model::G_M_PER_S2;
        assert!(
            (total - weight).abs() < 1e-8 * weight,
            "{total} vs {weight}"
        );
        assert_eq!(r[0], r[1]);
        let x0 = initial_state(&v);
        let acc = model::accelerations(
            &v,
            ContactState::ALL,
            &x0[..NQ],
            &[0.0; NQ],
            &[0.0; 4],
            &[0.0; 4],
        );
        assert!(acc.iter().all(|a| a.abs() < 1e-9), "{acc:?}");
    }
}

//! Dense linear algebra for setting up the solver, on faer: matrix exponential, solves.
//!
//! Only used outside the hot loop (static equilibrium, modes, the per-contact-state
//! propagators). The time-stepping itself works on fixed-size arrays.

use faer::Mat;
use faer::prelude::*;

/// Matrix exponential `exp(A)` by scaling and squaring with the degree-13 Padé approximant
/// (Higham, "The scaling and squaring method for the matrix exponential revisited", 2005).
///
/// Every operation is sign-symmetric, so `exp(D A D) = D exp(A) D` holds bit for bit for a
/// diagonal `D` of `±1`: that is what keeps the left/right mirror symmetry of the solver exact.
pub fn expm(a: &Mat<f64>) -> Mat<f64> {
    const B: [f64; 14] = [
        64764752532480000.0,
        32382376266240000.0,
        7771770303897600.0,
        1187353796428800.0,
        129060195264000.0,
        10559470521600.0,
        670442572800.0,
        33522128640.0,
        1323241920.0,
        40840800.0,
        960960.0,
        16380.0,
        182.0,
        1.0,
    ];
    const THETA_13: f64 = 5.371920351148152;
    let n = a.nrows();
    let norm1 = (0..n)
        .map(|j| (0..n).map(|i| a[(i, j)].abs()).sum::<f64>())
        .fold(0.0f64, f64::max);
    let s = if norm1 > THETA_13 {
        (norm1 / THETA_13).log2().ceil() as i32
    } else {
        0
    };
    let scale = 2f64.powi(-s);
    let a1 = Mat::from_fn(n, n, |i, j| a[(i, j)] * scale);
    let a2 = &a1 * &a1;
    let a4 = &a2 * &a2;
    let a6 = &a4 * &a2;
    let ident = Mat::<f64>::identity(n, n);
    let comb = |c6: f64, c4: f64, c2: f64, c0: f64| {
        Mat::from_fn(n, n, |i, j| {
            c6 * a6[(i, j)] + c4 * a4[(i, j)] + c2 * a2[(i, j)] + c0 * ident[(i, j)]
        })
    };
    let u_inner = &a6 * &comb(B[13], B[11], B[9], 0.0) + comb(B[7], B[5], B[3], B[1]);
    let u = &a1 * &u_inner;
    let v = &a6 * &comb(B[12], B[10], B[8], 0.0) + comb(B[6], B[4], B[2], B[0]);
    let p = &v + &u;
    let q = &v - &u;
    let mut r = q.partial_piv_lu().solve(&p);
    for _ in 0..s {
        r = &r * &r;
    }
    r
}

/// Solves `A x = b` for a square `A` by LU with partial pivoting.
pub fn solve(a: &Mat<f64>, b: &[f64]) -> Vec<f64> {
    let rhs = Mat::from_fn(b.len(), 1, |i, _| b[i]);
    let x = a.partial_piv_lu().solve(&rhs);
    (0..b.len()).map(|i| x[(i, 0)]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn expm_of_a_rotation_generator_is_a_rotation() {
        let w = 3.0;
        let a = Mat::from_fn(2, 2, |i, j| match (i, j) {
            (0, 1) => -w,
            (1, 0) => w,
            _ => 0.0,
        });
        let e = expm(&a);
        assert!((e[(0, 0)] - w.cos()).abs() < 1e-14);
        assert!((e[(1, 0)] - w.sin()).abs() < 1e-14);
    }

    #[test]
    fn expm_of_a_stiff_diagonal_matrix_matches_scalar_exponentials() {
        let d = [-700.0 * 0.005, -0.1, 2.0, -30.0];
        let a = Mat::from_fn(4, 4, |i, j| if i == j { d[i] } else { 0.0 });
        let e = expm(&a);
        for (i, di) in d.iter().enumerate() {
            let want: f64 = di.exp();
            assert!((e[(i, i)] - want).abs() <= 1e-14 * want.max(1.0), "{i}");
        }
    }
}

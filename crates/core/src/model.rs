//! Equations of motion of the 7-DOF model in force form and in matrix form (MODEL.md 2-4).
//!
//! Generalised coordinates `q = [z_B, phi_B, psi_B, z_C1, psi_C1, z_C2, psi_C2]` (m, rad),
//! measured from the natural position; the state is `x = [q, q']`. Wheels are 1 front-left,
//! 2 front-right, 3 rear-left, 4 rear-right, and index `j = 0..4` in code.
//!
//! Suspension force (pushes the body up): `F_Tj = k_Tj (z_{j+4} - z_j) + c_Tj (z'_{j+4} - z'_j)`.
//! Tyre test quantity: `Rbar_j = k_Lj (z_Dj - z_j') + c_Lj (z_Dj' - z_j'')`, reaction
//! `R_Dj = s_j Rbar_j` with the contact state `s_j`.
//!
//! Between contact switches the model is linear and time-invariant in the state:
//! `x' = A(s) x + B(s) u(t) + g`, where the road enters only through the wheel input forces
//! `v_j = k_Lj z_Dj + c_Lj z_Dj'` [N]. To keep left/right mirror symmetry exact in floating
//! point, the inputs are taken per axle as a symmetric and an antisymmetric part,
//! `u = [(v1+v2)/2, (v1-v2)/2, (v3+v4)/2, (v3-v4)/2]` (see [`axle_inputs`]).
#![allow(non_snake_case)]

use crate::vehicle::Vehicle;

/// Gravitational acceleration [m/s^2] (MODEL.md section 5).
pub const G_M_PER_S2: f64 = 9.81;
/// Number of generalised coordinates.
pub const NQ: usize = 7;
/// Number of state variables `[q, q']`.
pub const NX: usize = 14;
/// Number of road input channels of [`LinearSystem`].
pub const NU: usize = 4;

/// Names of the generalised coordinates with their units, in the order of `q`.
pub const COORDINATES: [(&str, &str); NQ] = [
    ("z_b", "m"),
    ("phi_b", "rad"),
    ("psi_b", "rad"),
    ("z_c1", "m"),
    ("psi_c1", "rad"),
    ("z_c2", "m"),
    ("psi_c2", "rad"),
];

/// Wheel names for people, index `j = 0..4`.
pub const WHEEL_NAMES: [&str; 4] = ["front-left", "front-right", "rear-left", "rear-right"];

/// Contact state of the four wheels: bit `j` set means wheel `j + 1` touches the road.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ContactState(pub u8);

impl ContactState {
    /// All four wheels on the road.
    pub const ALL: Self = Self(0b1111);

    /// `s_j` as 0 or 1.
    pub fn s(self, j: usize) -> f64 {
        f64::from((self.0 >> j) & 1)
    }

    /// Whether wheel `j` (0-based) is on the road.
    pub fn touches(self, j: usize) -> bool {
        (self.0 >> j) & 1 == 1
    }

    /// The state with wheel `j` flipped.
    pub fn flipped(self, j: usize) -> Self {
        Self(self.0 ^ (1 << j))
    }
}

/// Per-wheel stiffness and damping arrays of the vehicle, wheel order 1..4.
#[derive(Debug, Clone, Copy)]
pub(crate) struct WheelParams {
    pub k_t: [f64; 4],
    pub c_t: [f64; 4],
    pub k_l: [f64; 4],
    pub c_l: [f64; 4],
}

impl WheelParams {
    pub fn of(v: &Vehicle) -> Self {
        Self {
            k_t: [v.k_tf, v.k_tf, v.k_tr, v.k_tr],
            c_t: [v.c_tf, v.c_tf, v.c_tr, v.c_tr],
            k_l: [v.k_lf, v.k_lf, v.k_lr, v.k_lr],
            c_l: [v.c_lf, v.c_lf, v.c_lr, v.c_lr],
        }
    }
}

/// Vertical positions of the body attachment points 1-4 (`z_1..z_4`) [m] for coordinates `q`
/// (works for velocities too: the map is linear).
pub fn body_points(v: &Vehicle, q: &[f64]) -> [f64; 4] {
    let (zb, phi, psi) = (q[0], q[1], q[2]);
    let front = zb + v.a1 * phi;
    let rear = zb - v.a2 * phi;
    [
        front + v.c * psi,
        front - v.c * psi,
        rear + v.c * psi,
        rear - v.c * psi,
    ]
}

/// Vertical positions of the axle attachment points 5-8 [m] (or their velocities).
pub fn axle_points(v: &Vehicle, q: &[f64]) -> [f64; 4] {
    [
        q[3] + v.c * q[4],
        q[3] - v.c * q[4],
        q[5] + v.c * q[6],
        q[5] - v.c * q[6],
    ]
}

/// Vertical positions of the tyre points 1'-4' on the axles [m] (or their velocities).
#[inline(always)]
pub fn tyre_points(v: &Vehicle, q: &[f64]) -> [f64; 4] {
    [
        q[3] + v.b * q[4],
        q[3] - v.b * q[4],
        q[5] + v.b * q[6],
        q[5] - v.b * q[6],
    ]
}

/// Suspension forces `F_Tj` [N], positive when pushing the body up.
pub fn suspension_forces(v: &Vehicle, q: &[f64], qd: &[f64]) -> [f64; 4] {
    let p = WheelParams::of(v);
    let (zb, za) = (body_points(v, q), axle_points(v, q));
    let (vb, va) = (body_points(v, qd), axle_points(v, qd));
    std::array::from_fn(|j| p.k_t[j] * (za[j] - zb[j]) + p.c_t[j] * (va[j] - vb[j]))
}

/// Suspension strokes `z_{j+4} - z_j` [m] (positive when compressed from the natural length).
#[inline(always)]
pub fn strokes(v: &Vehicle, q: &[f64]) -> [f64; 4] {
    let (zb, za) = (body_points(v, q), axle_points(v, q));
    std::array::from_fn(|j| za[j] - zb[j])
}

/// Tyre test quantities `Rbar_j` [N] for road heights `z_d` [m] and road vertical velocities
/// `zd_d` [m/s] under the wheels.
pub fn tyre_test_forces(
    v: &Vehicle,
    q: &[f64],
    qd: &[f64],
    z_d: &[f64; 4],
    zd_d: &[f64; 4],
) -> [f64; 4] {
    let p = WheelParams::of(v);
    let (zt, vt) = (tyre_points(v, q), tyre_points(v, qd));
    std::array::from_fn(|j| p.k_l[j] * (z_d[j] - zt[j]) + p.c_l[j] * (zd_d[j] - vt[j]))
}

/// Accelerations `q''` from Newton's law on the three masses (MODEL.md section 4), the force
/// form, for a given contact state. This is the authority the matrix form is checked against.
pub fn accelerations(
    v: &Vehicle,
    s: ContactState,
    q: &[f64],
    qd: &[f64],
    z_d: &[f64; 4],
    zd_d: &[f64; 4],
) -> [f64; NQ] {
    let g = G_M_PER_S2;
    let ft = suspension_forces(v, q, qd);
    let rbar = tyre_test_forces(v, q, qd, z_d, zd_d);
    let r: [f64; 4] = std::array::from_fn(|j| s.s(j) * rbar[j]);
    [
        ((ft[0] + ft[1]) + (ft[2] + ft[3]) - v.m_b * g) / v.m_b,
        (v.a1 * (ft[0] + ft[1]) - v.a2 * (ft[2] + ft[3])) / v.j_by,
        (v.c * ((ft[0] - ft[1]) + (ft[2] - ft[3]))) / v.j_bx,
        (-(ft[0] + ft[1]) + (r[0] + r[1]) - v.m_c1 * g) / v.m_c1,
        (-v.c * (ft[0] - ft[1]) + v.b * (r[0] - r[1])) / v.j_c1,
        (-(ft[2] + ft[3]) + (r[2] + r[3]) - v.m_c2 * g) / v.m_c2,
        (-v.c * (ft[2] - ft[3]) + v.b * (r[2] - r[3])) / v.j_c2,
    ]
}

/// The matrix form `M q'' + C(s) q' + K(s) q = F(s, t)` of MODEL.md section 4.
#[derive(Debug, Clone, PartialEq)]
pub struct MatrixForm {
    /// Diagonal of the mass matrix `M` [kg, kg m^2].
    pub m: [f64; NQ],
    /// Damping matrix `C(s)`.
    pub c: [[f64; NQ]; NQ],
    /// Stiffness matrix `K(s)`.
    pub k: [[f64; NQ]; NQ],
}

/// Builds `K(s)` (pass stiffnesses) or `C(s)` (pass dampings) from the per-axle values.
fn structural_matrix(
    v: &Vehicle,
    s: ContactState,
    kTf: f64,
    kTr: f64,
    kLf: f64,
    kLr: f64,
) -> [[f64; NQ]; NQ] {
    let (a1, a2, b, c) = (v.a1, v.a2, v.b, v.c);
    let (s1, s2, s3, s4) = (s.s(0), s.s(1), s.s(2), s.s(3));
    let c2 = c * c;
    [
        [
            2.0 * (kTf + kTr),
            2.0 * (a1 * kTf - a2 * kTr),
            0.0,
            -2.0 * kTf,
            0.0,
            -2.0 * kTr,
            0.0,
        ],
        [
            2.0 * (a1 * kTf - a2 * kTr),
            2.0 * (a1 * a1 * kTf + a2 * a2 * kTr),
            0.0,
            -2.0 * a1 * kTf,
            0.0,
            2.0 * a2 * kTr,
            0.0,
        ],
        [
            0.0,
            0.0,
            2.0 * c2 * (kTf + kTr),
            0.0,
            -2.0 * c2 * kTf,
            0.0,
            -2.0 * c2 * kTr,
        ],
        [
            -2.0 * kTf,
            -2.0 * a1 * kTf,
            0.0,
            2.0 * kTf + (s1 + s2) * kLf,
            b * (s1 - s2) * kLf,
            0.0,
            0.0,
        ],
        [
            0.0,
            0.0,
            -2.0 * c2 * kTf,
            b * (s1 - s2) * kLf,
            2.0 * c2 * kTf + b * b * (s1 + s2) * kLf,
            0.0,
            0.0,
        ],
        [
            -2.0 * kTr,
            2.0 * a2 * kTr,
            0.0,
            0.0,
            0.0,
            2.0 * kTr + (s3 + s4) * kLr,
            b * (s3 - s4) * kLr,
        ],
        [
            0.0,
            0.0,
            -2.0 * c2 * kTr,
            0.0,
            0.0,
            b * (s3 - s4) * kLr,
            2.0 * c2 * kTr + b * b * (s3 + s4) * kLr,
        ],
    ]
}

impl MatrixForm {
    /// `M`, `C(s)` and `K(s)` of the vehicle in contact state `s`.
    pub fn new(v: &Vehicle, s: ContactState) -> Self {
        Self {
            m: [v.m_b, v.j_by, v.j_bx, v.m_c1, v.j_c1, v.m_c2, v.j_c2],
            c: structural_matrix(v, s, v.c_tf, v.c_tr, v.c_lf, v.c_lr),
            k: structural_matrix(v, s, v.k_tf, v.k_tr, v.k_lf, v.k_lr),
        }
    }

    /// The excitation vector `F(s, t)` [N, N m] for road heights and velocities under the
    /// wheels.
    pub fn excitation(v: &Vehicle, s: ContactState, z_d: &[f64; 4], zd_d: &[f64; 4]) -> [f64; NQ] {
        let p = WheelParams::of(v);
        let f: [f64; 4] =
            std::array::from_fn(|j| s.s(j) * (p.k_l[j] * z_d[j] + p.c_l[j] * zd_d[j]));
        let g = G_M_PER_S2;
        [
            -v.m_b * g,
            0.0,
            0.0,
            -v.m_c1 * g + f[0] + f[1],
            v.b * (f[0] - f[1]),
            -v.m_c2 * g + f[2] + f[3],
            v.b * (f[2] - f[3]),
        ]
    }

    /// `q'' = M^-1 (F - C q' - K q)`.
    pub fn accelerations(&self, q: &[f64], qd: &[f64], f: &[f64; NQ]) -> [f64; NQ] {
        std::array::from_fn(|i| {
            let mut acc = f[i];
            for j in 0..NQ {
                acc -= self.c[i][j] * qd[j] + self.k[i][j] * q[j];
            }
            acc / self.m[i]
        })
    }
}

/// Splits wheel input forces `v_j` into the per-axle symmetric and antisymmetric channels
/// `u = [(v1+v2)/2, (v1-v2)/2, (v3+v4)/2, (v3-v4)/2]`; swapping left and right flips only the
/// sign of the antisymmetric channels, exactly.
#[inline]
pub fn axle_inputs(v: &[f64; 4]) -> [f64; NU] {
    [
        0.5 * (v[0] + v[1]),
        0.5 * (v[0] - v[1]),
        0.5 * (v[2] + v[3]),
        0.5 * (v[2] - v[3]),
    ]
}

/// First-order form `x' = A x + B u + g` in one contact state, with `u` from [`axle_inputs`].
#[derive(Debug, Clone, PartialEq)]
pub struct LinearSystem {
    /// State matrix `A(s)` (14 x 14), row-major.
    pub a: [[f64; NX]; NX],
    /// Input matrix `B(s)` (14 x 4), row-major, for the channels of [`axle_inputs`].
    pub b: [[f64; NU]; NX],
    /// Constant gravity term `g` (14) [m/s^2, rad/s^2].
    pub g: [f64; NX],
    /// Acceleration rows of `A` transposed and padded to 8: `a_low_t[j][i] = A[7 + i][j]`,
    /// so that the hot loops run across rows in SIMD lanes with the same summation order.
    pub(crate) a_low_t: [[f64; 8]; NX],
    /// Acceleration rows of `B` transposed and padded: `b_low_t[c][i] = B[7 + i][c]`.
    pub(crate) b_low_t: [[f64; 8]; NU],
}

impl LinearSystem {
    /// The first-order system of the vehicle in contact state `s`.
    pub fn new(v: &Vehicle, s: ContactState) -> Self {
        let mf = MatrixForm::new(v, s);
        let mut a = [[0.0; NX]; NX];
        for i in 0..NQ {
            a[i][NQ + i] = 1.0;
            for j in 0..NQ {
                a[NQ + i][j] = -mf.k[i][j] / mf.m[i];
                a[NQ + i][NQ + j] = -mf.c[i][j] / mf.m[i];
            }
        }
        // u_sym contributes (s1 + s2) to the axle force and b (s1 - s2) to its roll moment;
        // u_anti contributes (s1 - s2) and b (s1 + s2).
        let mut b = [[0.0; NU]; NX];
        for (axle, (rz, rpsi)) in [(3usize, 4usize), (5, 6)].into_iter().enumerate() {
            let (sl, sr) = (s.s(2 * axle), s.s(2 * axle + 1));
            let (mz, mpsi) = (mf.m[rz], mf.m[rpsi]);
            b[NQ + rz][2 * axle] = (sl + sr) / mz;
            b[NQ + rz][2 * axle + 1] = (sl - sr) / mz;
            b[NQ + rpsi][2 * axle] = v.b * (sl - sr) / mpsi;
            b[NQ + rpsi][2 * axle + 1] = v.b * (sl + sr) / mpsi;
        }
        let mut g = [0.0; NX];
        g[NQ] = -G_M_PER_S2;
        g[NQ + 3] = -G_M_PER_S2;
        g[NQ + 5] = -G_M_PER_S2;
        let mut a_low_t = [[0.0; 8]; NX];
        let mut b_low_t = [[0.0; 8]; NU];
        for i in 0..NQ {
            for j in 0..NX {
                a_low_t[j][i] = a[NQ + i][j];
            }
            for c in 0..NU {
                b_low_t[c][i] = b[NQ + i][c];
            }
        }
        Self {
            a,
            b,
            g,
            a_low_t,
            b_low_t,
        }
    }

    /// `A_low x + B_low u` for the acceleration rows (padded to 8), summed over `j` in order.
    #[inline(always)]
    pub(crate) fn accel_rows(&self, x: &[f64; NX], u: Option<&[f64; NU]>) -> [f64; 8] {
        let mut acc = [0.0; 8];
        for j in 0..NX {
            let xj = x[j];
            let col = &self.a_low_t[j];
            for i in 0..8 {
                acc[i] += col[i] * xj;
            }
        }
        if let Some(u) = u {
            let bt = &self.b_low_t;
            for i in 0..8 {
                acc[i] += (bt[0][i] * u[0] + bt[1][i] * u[1]) + (bt[2][i] * u[2] + bt[3][i] * u[3]);
            }
        }
        acc
    }

    /// `x' = A x + B u + g`.
    #[inline(always)]
    pub fn derivative(&self, x: &[f64; NX], u: &[f64; NU]) -> [f64; NX] {
        let mut dx = [0.0; NX];
        dx[..NQ].copy_from_slice(&x[NQ..]);
        let acc = self.accel_rows(x, Some(u));
        for i in 0..NQ {
            dx[NQ + i] = acc[i] + self.g[NQ + i];
        }
        dx
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn close(a: f64, b: f64, scale: f64) -> bool {
        (a - b).abs() <= 1e-11 * scale.max(1.0)
    }

    /// The road acts on the axles only: the body's rows of `B` are zero and its rows of `A`
    /// are the same in every contact state, so the body's jerk is `A_body x'` whatever the
    /// contacts (the recorder integrates the squared acceleration with it).
    #[test]
    fn the_body_rows_do_not_depend_on_the_road_or_the_contacts() {
        let v = Vehicle::gaz66();
        let free = LinearSystem::new(&v, ContactState(0));
        for bits in 0..16u8 {
            let sys = LinearSystem::new(&v, ContactState(bits));
            for k in 0..3 {
                assert_eq!(sys.b[NQ + k], [0.0; NU], "state {bits}, row {k}");
                assert_eq!(sys.a[NQ + k], free.a[NQ + k], "state {bits}, row {k}");
            }
        }
    }

    #[test]
    fn matrix_form_and_first_order_form_agree_with_force_form_in_all_16_states() {
        let v = Vehicle::gaz66();
        let p = WheelParams::of(&v);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for bits in 0..16u8 {
            let s = ContactState(bits);
            let mf = MatrixForm::new(&v, s);
            let sys = LinearSystem::new(&v, s);
            for _ in 0..50 {
                let q: [f64; NQ] = std::array::from_fn(|_| rng.random_range(-0.1..0.1));
                let qd: [f64; NQ] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
                let z_d: [f64; 4] = std::array::from_fn(|_| rng.random_range(-0.1..0.1));
                let zd_d: [f64; 4] = std::array::from_fn(|_| rng.random_range(-2.0..2.0));
                let want = accelerations(&v, s, &q, &qd, &z_d, &zd_d);
                let f = MatrixForm::excitation(&v, s, &z_d, &zd_d);
                let got = mf.accelerations(&q, &qd, &f);
                let mut x = [0.0; NX];
                x[..NQ].copy_from_slice(&q);
                x[NQ..].copy_from_slice(&qd);
                let vin: [f64; 4] = std::array::from_fn(|j| p.k_l[j] * z_d[j] + p.c_l[j] * zd_d[j]);
                let dx = sys.derivative(&x, &axle_inputs(&vin));
                for i in 0..NQ {
                    let scale = want.iter().fold(0.0f64, |m, a| m.max(a.abs()));
                    assert!(
                        close(got[i], want[i], scale),
                        "state {bits:04b} row {i}: {} vs {}",
                        got[i],
                        want[i]
                    );
                    assert!(
                        close(dx[NQ + i], want[i], scale),
                        "state {bits:04b} row {i}: {} vs {}",
                        dx[NQ + i],
                        want[i]
                    );
                    assert_eq!(dx[i], qd[i]);
                }
            }
        }
    }

    #[test]
    fn stiffness_and_damping_matrices_are_symmetric() {
        let v = Vehicle::gaz66();
        for bits in 0..16u8 {
            let mf = MatrixForm::new(&v, ContactState(bits));
            for i in 0..NQ {
                for j in 0..NQ {
                    assert_eq!(mf.k[i][j], mf.k[j][i]);
                    assert_eq!(mf.c[i][j], mf.c[j][i]);
                }
            }
        }
    }
}

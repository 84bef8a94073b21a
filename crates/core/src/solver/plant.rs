//! The vehicle as the integrators see it: its linear system per contact state, the static
//! start, and the state, derivative and tyre test quantities `Rbar_j` at one instant.

use crate::model::{ContactState, LinearSystem, NQ, NX, WheelParams, axle_inputs};
use crate::statics;
use crate::vehicle::Vehicle;

use super::taylor::{Poly, Taylor};

/// State and derived quantities at one instant.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Point {
    /// State `x = (q, q')`.
    pub x: [f64; NX],
    /// `x'`.
    pub dx: [f64; NX],
    /// `Rbar_j` [N].
    pub rbar: [f64; 4],
    /// `d Rbar_j / dt` [N/s].
    pub rbar_dot: [f64; 4],
}

/// One vehicle prepared for integration.
pub(crate) struct Plant {
    /// The vehicle.
    pub vehicle: Vehicle,
    /// Per-wheel tyre and suspension parameters.
    pub wp: WheelParams,
    /// Static equilibrium, the initial state.
    pub x0: [f64; NX],
    /// Static reactions `R_Dj,static` [N].
    pub r_static: [f64; 4],
    /// The equilibrium's shift per metre of road height under each wheel
    /// ([`statics::road_shift`]).
    road_shift: [[f64; NQ]; 4],
    /// `A(s)`, `B(s)`, `g` of all 16 contact states.
    systems: Box<[LinearSystem; 16]>,
    /// The shape outputs as weights on the positions, `Σ_i w_ki q_i`, their nonzero weights:
    /// the suspension strokes of the four wheels [m] (each corner's axle point minus its body
    /// point), then the body's pitch and roll [rad].
    shape_weights: [[(usize, f64); 5]; SHAPES],
}

impl Plant {
    /// Prepares a (validated) vehicle.
    pub fn new(vehicle: &Vehicle) -> Self {
        Self {
            vehicle: *vehicle,
            wp: WheelParams::of(vehicle),
            x0: statics::initial_state(vehicle),
            r_static: statics::static_wheel_loads(vehicle),
            road_shift: statics::road_shift(vehicle),
            systems: Box::new(std::array::from_fn(|bits| {
                LinearSystem::new(vehicle, ContactState(bits as u8))
            })),
            shape_weights: shape_weights(vehicle),
        }
    }

    /// The state at `t = 0` on road heights `z0` [m] under the wheels (MODEL.md 5): the
    /// static equilibrium on them, at rest. `x0` where the road is still level at zero under
    /// every wheel, as it is unless the road begins before the run: the vehicle is then on
    /// the road already, not dropped onto it at `t = 0`.
    pub fn start_state(&self, z0: &[f64; 4]) -> [f64; NX] {
        let mut x = self.x0;
        for (j, shift) in self.road_shift.iter().enumerate() {
            if z0[j] != 0.0 {
                for (xi, d) in x[..NQ].iter_mut().zip(shift) {
                    *xi += z0[j] * d;
                }
            }
        }
        x
    }

    /// The linear system of contact state `s`.
    pub fn system(&self, s: ContactState) -> &LinearSystem {
        &self.systems[s.0 as usize]
    }

    /// State, derivative and tyre quantities at a point.
    #[inline(always)]
    pub fn point(&self, s: ContactState, x: &[f64; NX], v: &[f64; 4], vdot: &[f64; 4]) -> Point {
        let u = axle_inputs(v);
        let dx = self.system(s).derivative(x, &u);
        let rbar = self.rbar(x, v);
        let rbar_dot = self.rbar_rate(&dx, vdot);
        Point {
            x: *x,
            dx,
            rbar,
            rbar_dot,
        }
    }

    /// `Rbar_j = v_j - (k_L z_j' + c_L z_j'')`.
    #[inline(always)]
    pub fn rbar(&self, x: &[f64; NX], v: &[f64; 4]) -> [f64; 4] {
        let b = self.vehicle.b;
        let zt = [
            x[3] + b * x[4],
            x[3] - b * x[4],
            x[5] + b * x[6],
            x[5] - b * x[6],
        ];
        let vt = [
            x[10] + b * x[11],
            x[10] - b * x[11],
            x[12] + b * x[13],
            x[12] - b * x[13],
        ];
        std::array::from_fn(|j| v[j] - (self.wp.k_l[j] * zt[j] + self.wp.c_l[j] * vt[j]))
    }

    #[inline(always)]
    pub fn rbar_rate(&self, dx: &[f64; NX], vdot: &[f64; 4]) -> [f64; 4] {
        self.rbar(dx, vdot)
    }

    /// θ-polynomial of shape output `k` over a step: the stroke of wheel `k` [m] for `k < 4`,
    /// the pitch (4) and the roll (5) [rad].
    pub fn shape_poly(&self, tay: &Taylor, k: usize) -> Poly {
        // `Taylor::scalar` gives `extra - Σ w x`: the output with the weights negated.
        let w = self.shape_weights[k].map(|(i, w)| (i, -w));
        tay.scalar(&w, &[])
    }

    /// θ-polynomial of `Rbar_j` over a step.
    pub fn rbar_poly(&self, tay: &Taylor, j: usize, vpoly: &[f64]) -> Poly {
        let b = self.vehicle.b;
        let sgn = if j.is_multiple_of(2) { 1.0 } else { -1.0 };
        let (iz, ipsi) = if j < 2 { (3, 4) } else { (5, 6) };
        let (k, c) = (self.wp.k_l[j], self.wp.c_l[j]);
        let w = [
            (iz, k),
            (ipsi, k * sgn * b),
            (NQ + iz, c),
            (NQ + ipsi, c * sgn * b),
        ];
        tay.scalar(&w, vpoly)
    }
}

/// The shape outputs of [`Plant::shape_poly`]: four strokes, pitch and roll.
pub(crate) const SHAPES: usize = 6;

/// The shape outputs at a state `x` (positions first): strokes [m], pitch and roll [rad].
#[inline(always)]
pub(crate) fn shapes(v: &Vehicle, q: &[f64]) -> [f64; SHAPES] {
    let st = crate::model::strokes(v, q);
    [st[0], st[1], st[2], st[3], q[1], q[2]]
}

/// The weights of [`Plant::shape_poly`]: [`shapes`] is linear in the positions, so its
/// weights are its values at the unit positions (at most 5 per output: a stroke depends on
/// the body's heave, pitch and roll and the axle's heave and roll; the rest are zero).
fn shape_weights(vehicle: &Vehicle) -> [[(usize, f64); 5]; SHAPES] {
    let columns: [[f64; SHAPES]; NQ] = std::array::from_fn(|i| {
        let mut q = [0.0; NQ];
        q[i] = 1.0;
        shapes(vehicle, &q)
    });
    std::array::from_fn(|k| {
        let mut w = [(0, 0.0); 5];
        let mut n = 0;
        for (i, col) in columns.iter().enumerate() {
            if col[k] != 0.0 {
                assert!(n < 5, "a shape output depends on at most five positions");
                w[n] = (i, col[k]);
                n += 1;
            }
        }
        w
    })
}

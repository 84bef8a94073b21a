//! Road inputs of a run: the road under the four wheels at any instant ([`Evaluator`]), and
//! within a step the inputs at the interpolation nodes with their θ-polynomials
//! ([`NodeInputs`]).

use crate::metrics::SolverStats;
use crate::model::{NU, axle_inputs};
use crate::road::{Road, Side, Sine};

use super::plant::Plant;
use super::settings::RunInput;
use super::taylor::MAX_NODES;

/// Evaluates the road under the four wheels.
pub(crate) struct Evaluator<'a> {
    road: &'a Road,
    speed: f64,
    off: [f64; 4],
    k_l: [f64; 4],
    c_l: [f64; 4],
    identical: bool,
    /// The track under every wheel when both tracks are one sine each (the published road):
    /// evaluated inline, with the same bits as through [`crate::road::Profile::eval`].
    sines: Option<[Sine; 4]>,
}

impl<'a> Evaluator<'a> {
    /// The road of `run` under the wheels of `plant`.
    pub fn new(plant: &Plant, run: &RunInput<'a>) -> Self {
        let da = plant.vehicle.wheelbase_m();
        Self {
            road: run.road,
            speed: run.speed_m_s,
            off: [0.0, 0.0, da, da],
            k_l: plant.wp.k_l,
            c_l: plant.wp.c_l,
            identical: run.road.tracks_identical(),
            sines: match (run.road.left.as_sine(), run.road.right.as_sine()) {
                (Some(l), Some(r)) => Some([l, r, l, r]),
                _ => None,
            },
        }
    }

    /// Road height [m] and vertical velocity [m/s] under wheel `j` at time `t`.
    #[inline(always)]
    pub fn road_at(
        &self,
        t: f64,
        j: usize,
        exact: Option<(u8, [f64; 4])>,
        side: Side,
    ) -> (f64, f64) {
        let x = match exact {
            Some((mask, xs)) if mask & (1 << j) != 0 => xs[j],
            _ => self.speed * t - self.off[j],
        };
        let (z, dz) = match &self.sines {
            Some(s) => s[j].height_slope(x, side),
            None => self.road.track(j).eval(x, side),
        };
        (z, self.speed * dz)
    }

    /// Wheel input forces `v_j = k_L z_D + c_L z_D'` [N].
    #[inline(always)]
    pub fn wheel_inputs(
        &self,
        t: f64,
        exact: Option<(u8, [f64; 4])>,
        side: Side,
        stats: &mut SolverStats,
    ) -> [f64; 4] {
        let one = |j: usize| {
            let (z, zd) = self.road_at(t, j, exact, side);
            self.k_l[j] * z + self.c_l[j] * zd
        };
        if self.identical {
            // Same profile on both tracks, same tyre per axle: the right wheels see exactly
            // what the left ones see.
            stats.road_evals += 2;
            let (front, rear) = (one(0), one(2));
            [front, front, rear, rear]
        } else {
            stats.road_evals += 4;
            std::array::from_fn(one)
        }
    }
}

/// Road inputs of one step of length `tau` at the Gauss-Lobatto nodes `t + θ_i tau`.
pub(crate) struct NodeInputs {
    /// Axle input channels `u` at the nodes (zero past `nodes`).
    pub un: [[f64; NU]; MAX_NODES],
    /// θ-basis coefficients of the channels.
    pub alpha: [[f64; NU]; MAX_NODES],
    /// θ-basis coefficients of the wheel inputs `v_j`.
    pub vpoly: [[f64; MAX_NODES]; 4],
    /// Wheel inputs at the end of the step [N].
    pub v_end: [f64; 4],
}

impl NodeInputs {
    /// Evaluates the road at the nodes of the step `[t, t + tau]` that starts with the wheel
    /// inputs `v_start`; `end` gives the exact kink distances and the side of the road at the
    /// last node.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub fn new(
        ev: &Evaluator<'_>,
        theta: &[f64; MAX_NODES],
        vinv: &[[f64; MAX_NODES]; MAX_NODES],
        nodes: usize,
        t: f64,
        tau: f64,
        v_start: [f64; 4],
        end: (Option<(u8, [f64; 4])>, Side),
        stats: &mut SolverStats,
    ) -> Self {
        // Road inputs at the nodes.
        let mut vn = [[0.0f64; 4]; MAX_NODES];
        vn[0] = v_start;
        for i in 1..nodes {
            let ti = if i == nodes - 1 {
                t + tau
            } else {
                t + theta[i] * tau
            };
            let (exact, side) = if i == nodes - 1 {
                end
            } else {
                (None, Side::After)
            };
            vn[i] = ev.wheel_inputs(ti, exact, side, stats);
        }
        let un: [[f64; NU]; MAX_NODES] = std::array::from_fn(|i| {
            if i < nodes {
                axle_inputs(&vn[i])
            } else {
                [0.0; NU]
            }
        });
        // θ-basis coefficients of the channels and of the wheel inputs.
        let mut alpha = [[0.0; NU]; MAX_NODES];
        let mut vpoly = [[0.0; MAX_NODES]; 4];
        for k in 0..nodes {
            for i in 0..nodes {
                let wk = vinv[k][i];
                for c in 0..NU {
                    alpha[k][c] += wk * un[i][c];
                }
            }
            vpoly[0][k] = alpha[k][0] + alpha[k][1];
            vpoly[1][k] = alpha[k][0] - alpha[k][1];
            vpoly[2][k] = alpha[k][2] + alpha[k][3];
            vpoly[3][k] = alpha[k][2] - alpha[k][3];
        }
        Self {
            un,
            alpha,
            vpoly,
            v_end: vn[nodes - 1],
        }
    }
}

/// `d v_j / dt` at `θ` from the θ-polynomials of the wheel inputs (θ = 0 and 1 directly).
pub(crate) fn poly_rate(
    vpoly: &[[f64; MAX_NODES]; 4],
    nodes: usize,
    theta: f64,
    tau: f64,
) -> [f64; 4] {
    std::array::from_fn(|j| {
        let p = &vpoly[j];
        let d = if theta == 0.0 {
            p[1]
        } else if theta == 1.0 {
            let mut d = 0.0;
            for (k, pk) in p.iter().enumerate().take(nodes).skip(1) {
                d += k as f64 * pk;
            }
            d
        } else {
            let mut d = 0.0;
            for k in (1..nodes).rev() {
                d = d * theta + k as f64 * p[k];
            }
            d
        };
        d / tau
    })
}

//! Road inputs of a run: the road under the four wheels at any instant ([`Evaluator`]), and
//! within a step the inputs at the interpolation nodes with their θ-polynomials
//! ([`NodeInputs`]).

use crate::metrics::SolverStats;
use crate::model::{NU, axle_inputs};
use crate::road::{Road, Side, Sine, sin_cos};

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
    /// `(cos δ, sin δ)` of the phase advance `δ = κ V θ_i τ` of the left and the right sine
    /// from the start of a step to its node `i`, for the step length whose bits are cached.
    rotations: Option<(u64, Rotations)>,
}

/// `(cos δ, sin δ)` per track (left, right) and node.
type Rotations = [[(f64, f64); MAX_NODES]; 2];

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
            rotations: None,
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

    /// The time [s] up to which every wheel rolls on a level stretch of its track from `t`
    /// (`inf` for ever; [`Profile::flat_until_m`](crate::road::Profile::flat_until_m)), or
    /// `None` when some wheel is not on one.
    pub fn level_until_s(&self, t: f64) -> Option<f64> {
        (0..4).try_fold(f64::INFINITY, |end: f64, j| {
            let x = self.speed * t - self.off[j];
            let e = self.road.track(j).flat_until_m(x)?;
            Some(end.min((e + self.off[j]) / self.speed))
        })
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

impl Evaluator<'_> {
    /// Wheel inputs [N] at the nodes `t + θ_i tau`, `i = 1 .. nodes` (the last exactly at
    /// `t + tau`, with the exact kink distances and side of `end`), into `vn[i]`.
    ///
    /// On a sine road with every wheel past its start, the sine is evaluated once per wheel at
    /// `t` and rotated to the nodes by the cached phase advances (one `sin_cos` per wheel and
    /// step instead of one per node; the same values up to rounding); with a kink in the
    /// step, node by node. On any other road each wheel's track is evaluated at all the nodes
    /// in one call ([`Evaluator::track_node_inputs`]: the same bits as node by node).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub fn node_inputs(
        &mut self,
        theta: &[f64; MAX_NODES],
        nodes: usize,
        t: f64,
        tau: f64,
        end: (Option<(u8, [f64; 4])>, Side),
        vn: &mut [[f64; 4]; MAX_NODES],
        stats: &mut SolverStats,
    ) {
        if let Some(sines) = self.sines
            && end.0.is_none()
        {
            let x: [f64; 4] = std::array::from_fn(|j| self.speed * t - self.off[j]);
            if (0..4).all(|j| x[j] > sines[j].start_m) {
                let rot = *self.rotations(&sines, theta, nodes, tau);
                let wheels: &[usize] = if self.identical {
                    &[0, 2]
                } else {
                    &[0, 1, 2, 3]
                };
                for &j in wheels {
                    let sn = sines[j];
                    let k = std::f64::consts::TAU / sn.wavelength_m;
                    let (s0, c0) = sin_cos(k * (x[j] - sn.start_m));
                    for i in 1..nodes {
                        let (cd, sd) = rot[j % 2][i];
                        let (s, c) = (s0 * cd + c0 * sd, c0 * cd - s0 * sd);
                        let (z, dz) = (sn.amplitude_m * s, sn.amplitude_m * k * c);
                        vn[i][j] = self.k_l[j] * z + self.c_l[j] * (self.speed * dz);
                        if self.identical {
                            vn[i][j + 1] = vn[i][j];
                        }
                    }
                }
                stats.road_evals += (wheels.len() * (nodes - 1)) as u64;
                return;
            }
        }
        if self.sines.is_some() {
            // A sine road in a step with a kink or a wheel before its start: node by node,
            // inline.
            for i in 1..nodes {
                let (exact, side) = if i == nodes - 1 {
                    end
                } else {
                    (None, Side::After)
                };
                vn[i] = self.wheel_inputs(node_time(theta, nodes, t, tau, i), exact, side, stats);
            }
            return;
        }
        self.track_node_inputs(theta, nodes, t, tau, end, vn, stats);
    }

    /// [`Evaluator::node_inputs`] on any road but a sine: each wheel's track evaluated at all
    /// the nodes in one [`crate::road::Profile::eval_many`] (one dynamic call per wheel and
    /// step instead of one per node), the right wheels copied from the left ones when the
    /// tracks are identical. The same distances, sides and arithmetic as
    /// [`Evaluator::wheel_inputs`] node by node, so the same bits.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn track_node_inputs(
        &self,
        theta: &[f64; MAX_NODES],
        nodes: usize,
        t: f64,
        tau: f64,
        end: (Option<(u8, [f64; 4])>, Side),
        vn: &mut [[f64; 4]; MAX_NODES],
        stats: &mut SolverStats,
    ) {
        let m = nodes.saturating_sub(1);
        let ti: [f64; MAX_NODES] = std::array::from_fn(|i| node_time(theta, nodes, t, tau, i));
        let wheels: &[usize] = if self.identical {
            &[0, 2]
        } else {
            &[0, 1, 2, 3]
        };
        let mut xs = [0.0f64; MAX_NODES];
        let mut zs = [(0.0f64, 0.0f64); MAX_NODES];
        for &j in wheels {
            for i in 1..nodes {
                xs[i - 1] = match end.0 {
                    Some((mask, exact)) if i + 1 == nodes && mask & (1 << j) != 0 => exact[j],
                    _ => self.speed * ti[i] - self.off[j],
                };
            }
            self.road.track(j).eval_many(&xs[..m], end.1, &mut zs[..m]);
            for i in 1..nodes {
                let (z, dz) = zs[i - 1];
                vn[i][j] = self.k_l[j] * z + self.c_l[j] * (self.speed * dz);
                if self.identical {
                    vn[i][j + 1] = vn[i][j];
                }
            }
        }
        stats.road_evals += (wheels.len() * m) as u64;
    }

    /// The cached phase advances of the step length `tau` (computed on its first use).
    #[inline(always)]
    fn rotations(
        &mut self,
        sines: &[Sine; 4],
        theta: &[f64; MAX_NODES],
        nodes: usize,
        tau: f64,
    ) -> &Rotations {
        if self.rotations.is_none_or(|(bits, _)| bits != tau.to_bits()) {
            {
                let mut r = [[(1.0, 0.0); MAX_NODES]; 2];
                for (track, rt) in r.iter_mut().enumerate() {
                    let k = std::f64::consts::TAU / sines[track].wavelength_m;
                    for i in 1..nodes {
                        let th = if i == nodes - 1 { 1.0 } else { theta[i] };
                        let (s, c) = sin_cos(k * self.speed * (th * tau));
                        rt[i] = (c, s);
                    }
                }
                self.rotations = Some((tau.to_bits(), r));
            }
        }
        &self.rotations.as_ref().expect("just cached").1
    }
}

/// The time [s] of node `i` of the step `[t, t + tau]`: `t + θ_i tau`, the last exactly
/// `t + tau`.
#[inline(always)]
fn node_time(theta: &[f64; MAX_NODES], nodes: usize, t: f64, tau: f64, i: usize) -> f64 {
    if i + 1 == nodes {
        t + tau
    } else {
        t + theta[i] * tau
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
        ev: &mut Evaluator<'_>,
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
        ev.node_inputs(theta, nodes, t, tau, end, &mut vn, stats);
        let mut un = [[0.0; NU]; MAX_NODES];
        for i in 0..nodes {
            un[i] = axle_inputs(&vn[i]);
        }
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
#[inline(always)]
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
            for k in 1..nodes {
                d += k as f64 * p[k];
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::road::Sine;
    use crate::solver::propagator::lobatto_nodes;
    use crate::vehicle::Vehicle;

    /// On random roads (two tracks; one shared track; enveloped) the node inputs from one
    /// `eval_many` per wheel are the inputs evaluated node by node, bit for bit, and count the
    /// same road evaluations: steps inside the road, over its start, and ending on exact
    /// kink distances from before.
    #[test]
    fn track_node_inputs_equal_wheel_inputs_bit_for_bit() {
        use crate::road::{Coherence, Iso8608, IsoClass, TrackCorrelation, Tyre};
        let plant = Plant::new(&Vehicle::gaz66());
        let iso = Iso8608 {
            tracks: TrackCorrelation::Correlated(Coherence::Isotropic { track_width_m: 1.8 }),
            start_m: 2.0,
            ..Iso8608::class(IsoClass::C)
        };
        let (l, r) = iso.tracks(5, 60.0).unwrap();
        let r = r.unwrap();
        let env = Tyre::MovingAverage { length_m: 0.3 };
        let roads = [
            Road::new(Box::new(l.clone()), Box::new(r.clone())),
            Road::shared(std::sync::Arc::new(l.clone())),
            Road::new(
                Box::new(env.harmonic(l).unwrap()),
                Box::new(env.harmonic(r).unwrap()),
            ),
        ];
        let speed = 16.0;
        for road in &roads {
            let run = RunInput {
                road,
                speed_m_s: speed,
                t_max_s: 5.0,
            };
            let mut ev = Evaluator::new(&plant, &run);
            let da = plant.vehicle.wheelbase_m();
            for nodes in [3, 5, 8] {
                let mut theta = [0.0; MAX_NODES];
                theta[..nodes].copy_from_slice(&lobatto_nodes(nodes));
                let tau = 0.0004;
                // Steps before and over the start (front and rear), and inside the road.
                let starts = [
                    0.0,
                    1.99 / speed,
                    2.0 / speed,
                    (2.0 + da) / speed - 1e-4,
                    2.5,
                ];
                for (s, &t) in starts.iter().enumerate() {
                    let x_end: [f64; 4] =
                        std::array::from_fn(|j| speed * (t + tau) - [0.0, 0.0, da, da][j]);
                    let ends = [
                        (None, Side::After),
                        (Some((0b0101, x_end)), Side::Before),
                        (Some((0b1010, x_end)), Side::After),
                        // On the kinks of the start (point contact, envelope) from either side.
                        (Some((0b1111, [2.0, 1.85, 2.15, 2.0])), Side::Before),
                        (Some((0b1111, [2.0, 1.85, 2.15, 2.0])), Side::After),
                    ];
                    for end in ends {
                        let (mut s1, mut s2) = (SolverStats::default(), SolverStats::default());
                        let mut vn = [[0.0; 4]; MAX_NODES];
                        ev.node_inputs(&theta, nodes, t, tau, end, &mut vn, &mut s1);
                        for i in 1..nodes {
                            let (ti, (exact, side)) = if i == nodes - 1 {
                                (t + tau, end)
                            } else {
                                (t + theta[i] * tau, (None, Side::After))
                            };
                            let direct = ev.wheel_inputs(ti, exact, side, &mut s2);
                            assert_eq!(
                                vn[i].map(f64::to_bits),
                                direct.map(f64::to_bits),
                                "step {s}, node {i} of {nodes}"
                            );
                        }
                        assert_eq!(s1.road_evals, s2.road_evals);
                        if s == 4 {
                            assert!(vn[1].iter().all(|&v| v != 0.0), "on the road");
                        }
                    }
                }
            }
        }
    }

    /// The sine road's node inputs by rotation equal the inputs evaluated node by node, to
    /// rounding, on both tracks (different sines, so not identical) and for two step lengths
    /// (the cache follows the step).
    #[test]
    fn rotated_sine_nodes_equal_direct_evaluation() {
        let plant = Plant::new(&Vehicle::gaz66());
        let road = Road::new(
            Box::new(Sine::new(0.065, 7.0, 3.0).unwrap()),
            Box::new(Sine::new(0.04, 2.3, 5.0).unwrap()),
        );
        let run = RunInput {
            road: &road,
            speed_m_s: 19.0,
            t_max_s: 5.0,
        };
        let mut ev = Evaluator::new(&plant, &run);
        let nodes = 6;
        let mut theta = [0.0; MAX_NODES];
        theta[..nodes].copy_from_slice(&lobatto_nodes(nodes));
        let mut stats = SolverStats::default();
        let mut worst = 0.0f64;
        for (t, tau) in [(1.0, 0.008), (2.7, 0.008), (3.3, 0.0013), (4.9, 0.008)] {
            let mut vn = [[0.0; 4]; MAX_NODES];
            ev.node_inputs(
                &theta,
                nodes,
                t,
                tau,
                (None, Side::After),
                &mut vn,
                &mut stats,
            );
            for i in 1..nodes {
                let ti = if i == nodes - 1 {
                    t + tau
                } else {
                    t + theta[i] * tau
                };
                let direct = ev.wheel_inputs(ti, None, Side::After, &mut stats);
                for j in 0..4 {
                    let scale = plant.wp.k_l[j] * 0.065;
                    worst = worst.max((vn[i][j] - direct[j]).abs() / scale);
                }
            }
        }
        assert!(worst < 1e-12, "worst relative difference {worst:e}");
        assert!(worst > 0.0, "the rotation path ran (it rounds differently)");
    }
}

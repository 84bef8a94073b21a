//! Discrete propagators of the exponential method: for a contact state and a step `h`, `Φ`,
//! the node weights `W_i` and `g_h` read off one matrix exponential of the augmented matrix
//! (see [`super::exponential`]), cached per step length and contact state.

use faer::Mat;

use crate::linalg;
use crate::metrics::SolverStats;
use crate::model::{ContactState, NU, NX};

use super::plant::Plant;
use super::taylor::MAX_NODES;

/// Step lengths whose propagators one solver keeps (at most some 5 KB per contact state each).
const MAX_STEP_LENGTHS: usize = 64;

/// Precomputed discrete propagator of one contact state for the step `h`.
pub(crate) struct Propagator {
    /// `Φ` transposed: `phi_t[j][r] = Φ[r][j]`.
    phi_t: [[f64; NX]; NX],
    /// `W_i` per node, 14 x 4.
    w_t: [[[f64; NX]; NU]; MAX_NODES],
    gh: [f64; NX],
}

/// The propagators of one solver, per step length (bits of `h`) and contact state, with the
/// interpolation basis they are built for.
pub(crate) struct Propagators {
    /// Gauss-Lobatto nodes in `[0, 1]`.
    pub theta: [f64; MAX_NODES],
    /// `vinv[k][i]`: θ^k coefficient of the Lagrange polynomial of node i.
    pub vinv: [[f64; MAX_NODES]; MAX_NODES],
    props: Vec<(u64, [Option<Box<Propagator>>; 16])>,
}

impl Propagators {
    /// An empty cache for the nodes `theta` and their Lagrange basis `vinv`.
    pub fn new(theta: [f64; MAX_NODES], vinv: [[f64; MAX_NODES]; MAX_NODES]) -> Self {
        Self {
            theta,
            vinv,
            props: Vec::new(),
        }
    }

    /// The propagator of contact state `s` for the step `h` [s], built on first use.
    pub fn get(
        &mut self,
        systems: &Plant,
        s: ContactState,
        h: f64,
        nodes: usize,
        stats: &mut SolverStats,
    ) -> &Propagator {
        let level = match self.props.iter().position(|(hb, _)| *hb == h.to_bits()) {
            Some(i) => i,
            None => {
                // A bounded cache: the oldest step length goes (its propagators are rebuilt,
                // the same bits, if it comes back).
                if self.props.len() >= MAX_STEP_LENGTHS {
                    self.props.remove(0);
                }
                self.props.push((h.to_bits(), Default::default()));
                self.props.len() - 1
            }
        };
        if self.props[level].1[s.0 as usize].is_none() {
            stats.propagators_built += 1;
            let sys = systems.system(s).clone();
            let n = NX + NU * nodes + 1;
            let gcol = NX + NU * nodes;
            let z = Mat::from_fn(n, n, |i, j| {
                let v = if i < NX {
                    if j < NX {
                        sys.a[i][j]
                    } else if j < NX + NU {
                        sys.b[i][j - NX]
                    } else if j == gcol {
                        sys.g[i]
                    } else {
                        0.0
                    }
                } else if i < gcol && j == i + NU && j < gcol {
                    1.0
                } else {
                    0.0
                };
                v * h
            });
            let e = linalg::expm(&z);
            let mut phi_t = [[0.0; NX]; NX];
            let mut gh = [0.0; NX];
            for i in 0..NX {
                for j in 0..NX {
                    phi_t[j][i] = e[(i, j)];
                }
                gh[i] = e[(i, gcol)];
            }
            // W_i = Σ_k G_k k! vinv[k][i] / h^k, G_k = e[0..14, 14 + 4k ..].
            let mut w = [[[0.0; NU]; NX]; MAX_NODES];
            for (i, wi) in w.iter_mut().enumerate().take(nodes) {
                for (r, row) in wi.iter_mut().enumerate() {
                    for (c, cell) in row.iter_mut().enumerate() {
                        let mut acc = 0.0;
                        let mut fact = 1.0;
                        for k in 0..nodes {
                            if k > 0 {
                                fact *= k as f64 / h;
                            }
                            acc += e[(r, NX + NU * k + c)] * (fact * self.vinv[k][i]);
                        }
                        *cell = acc;
                    }
                }
            }
            let mut w_t = [[[0.0; NX]; NU]; MAX_NODES];
            for i in 0..nodes {
                for r in 0..NX {
                    for c in 0..NU {
                        w_t[i][c][r] = w[i][r][c];
                    }
                }
            }
            self.props[level].1[s.0 as usize] = Some(Box::new(Propagator { phi_t, w_t, gh }));
        }
        self.props[level].1[s.0 as usize]
            .as_deref()
            .expect("just built")
    }
}

/// One full step with the precomputed propagator.
#[inline(always)]
pub(crate) fn propagate(
    p: &Propagator,
    x: &[f64; NX],
    un: &[[f64; NU]; MAX_NODES],
    nodes: usize,
) -> [f64; NX] {
    // Column-wise so that rows run in SIMD lanes; per row the sums keep the order
    // Σ_j Φ_rj x_j, then Σ_i ((W u)_0 + (W u)_1) + ((W u)_2 + (W u)_3).
    let mut acc = [0.0; NX];
    for j in 0..NX {
        let xj = x[j];
        let col = &p.phi_t[j];
        for r in 0..NX {
            acc[r] += col[r] * xj;
        }
    }
    let mut inp = [0.0; NX];
    for i in 0..nodes {
        let w = &p.w_t[i];
        let u = &un[i];
        for r in 0..NX {
            inp[r] += (w[0][r] * u[0] + w[1][r] * u[1]) + (w[2][r] * u[2] + w[3][r] * u[3]);
        }
    }
    std::array::from_fn(|r| acc[r] + inp[r] + p.gh[r])
}

/// Gauss-Lobatto nodes on `[0, 1]` for `m` points.
pub(crate) fn lobatto_nodes(m: usize) -> Vec<f64> {
    // Interior nodes are the roots of P'_{m-1}; found by Newton from Chebyshev guesses.
    let n = m - 1;
    let mut out = vec![-1.0];
    for k in 1..n {
        let mut x = -(std::f64::consts::PI * k as f64 / n as f64).cos();
        for _ in 0..100 {
            // Legendre P_n and derivatives by recurrence.
            let (mut p0, mut p1) = (1.0, x);
            for l in 2..=n {
                let p2 = ((2 * l - 1) as f64 * x * p1 - (l - 1) as f64 * p0) / l as f64;
                p0 = p1;
                p1 = p2;
            }
            let dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
            let d2p = (2.0 * x * dp - (n * (n + 1)) as f64 * p1) / (1.0 - x * x);
            let dx = dp / d2p;
            x -= dx;
            if dx.abs() < 1e-16 {
                break;
            }
        }
        out.push(x);
    }
    out.push(1.0);
    out.iter().map(|x| 0.5 * (x + 1.0)).collect()
}

//! Morris's one-at-a-time design: `r` trajectories of `D + 1` points on a `p`-level grid.
//!
//! # The exact algorithm
//!
//! The grid of the unit cube has the levels `0, 1/(p-1), .., 1` (`p` even, at least 2) and the
//! step is `Δ = p / (2 (p - 1))` (Morris 1991). Trajectory `t` draws from
//! `ChaCha8Rng::seed_from_u64(seed)` on stream `t`, with `next_u64`, in this order: for every
//! factor `j` its base level `l_j = (next_u64() * (p/2)) >> 64` (so `x*_j = l_j / (p - 1)` and
//! `x*_j + Δ <= 1`) and its direction (`+Δ` when the next `next_u64()` is even, `-Δ`
//! otherwise); then the factor order by Fisher-Yates as in `crate::definition::sample`. The trajectory
//! starts at `x*_j` for factors going up and at `x*_j + Δ` for factors going down, and point
//! `s` (`1..=D`) moves the `s`-th factor of the order by its step. Row `t (D + 1) + s` of the
//! design is point `s` of trajectory `t`: the layout of SALib's Morris sampler.

use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// One trajectory: where it starts, which factor each step moves and in which direction.
#[derive(Debug, Clone)]
struct Trajectory {
    /// Start point, per factor, as a level index (`0 .. levels`): a value is `level /
    /// (levels - 1)`, so each level is one number however the trajectory reached it.
    start: Vec<u64>,
    /// Factor moved by step `s` (1-based) at `order[s - 1]`.
    order: Vec<u32>,
    /// Step at which each factor moves (1-based).
    step_of: Vec<u32>,
    /// Whether each factor goes up.
    up: Vec<bool>,
}

/// A Morris design (module doc).
#[derive(Debug, Clone)]
pub struct Morris {
    levels: u64,
    trajectories: Vec<Trajectory>,
}

/// `u64 -> 0..n` by the 128-bit product.
fn below(x: u64, n: u64) -> u64 {
    ((u128::from(x) * u128::from(n)) >> 64) as u64
}

impl Morris {
    /// The design of `r >= 1` trajectories over `d >= 1` factors on `levels` (even, `>= 2`).
    pub fn new(r: u64, d: usize, levels: u64, seed: u64) -> Self {
        let base = ChaCha8Rng::seed_from_u64(seed);
        let jump = levels / 2; // Δ in levels
        let trajectories = (0..r)
            .map(|t| {
                let mut rng = base.clone();
                rng.set_stream(t);
                let mut start = Vec::with_capacity(d);
                let mut up = Vec::with_capacity(d);
                for _ in 0..d {
                    let l = below(rng.next_u64(), levels / 2);
                    let going_up = rng.next_u64() % 2 == 0;
                    start.push(if going_up { l } else { l + jump });
                    up.push(going_up);
                }
                let mut order: Vec<u32> = (0..d as u32).collect();
                for i in (1..d).rev() {
                    let j = below(rng.next_u64(), i as u64 + 1) as usize;
                    order.swap(i, j);
                }
                let mut step_of = vec![0u32; d];
                for (s, &j) in order.iter().enumerate() {
                    step_of[j as usize] = s as u32 + 1;
                }
                Trajectory {
                    start,
                    order,
                    step_of,
                    up,
                }
            })
            .collect();
        Self {
            levels,
            trajectories,
        }
    }

    /// `Δ = p / (2 (p - 1))` for `p` levels.
    pub fn delta_of(levels: u64) -> f64 {
        levels as f64 / (2.0 * (levels - 1) as f64)
    }

    /// The step `Δ` in the unit cube.
    pub fn delta(&self) -> f64 {
        Self::delta_of(self.levels)
    }

    /// Number of trajectories `r`.
    pub fn trajectories(&self) -> u64 {
        self.trajectories.len() as u64
    }

    /// Number of factors `D`.
    pub fn factors(&self) -> usize {
        self.trajectories.first().map_or(0, |t| t.start.len())
    }

    /// Number of rows, `r (D + 1)`.
    pub fn len(&self) -> u64 {
        self.trajectories() * (self.factors() as u64 + 1)
    }

    /// Whether the design has no rows (never: `r >= 1`).
    pub fn is_empty(&self) -> bool {
        self.trajectories.is_empty()
    }

    /// The factor that step `s` (`1..=D`) of trajectory `t` moves, and whether it goes up.
    pub fn step(&self, t: u64, s: usize) -> (usize, bool) {
        let tr = &self.trajectories[t as usize];
        let j = tr.order[s - 1] as usize;
        (j, tr.up[j])
    }

    /// Factor `k` of design row `row` in the unit cube.
    pub fn unit(&self, k: usize, row: u64) -> f64 {
        let per = self.factors() as u64 + 1;
        let tr = &self.trajectories[(row / per) as usize];
        let s = (row % per) as u32;
        let level = tr.start[k];
        let level = if tr.step_of[k] > s {
            level
        } else if tr.up[k] {
            level + self.levels / 2
        } else {
            level - self.levels / 2
        };
        level as f64 / (self.levels - 1) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trajectories_move_one_factor_at_a_time_on_the_grid() {
        let (r, d, p) = (30, 5, 4);
        let m = Morris::new(r, d, p, 5);
        assert_eq!(m.len(), 30 * 6);
        assert!((m.delta() - 2.0 / 3.0).abs() < 1e-15);
        let mut moved = vec![0u32; d];
        for t in 0..r {
            for s in 1..=d {
                let (j, up) = m.step(t, s);
                let row = t * (d as u64 + 1) + s as u64;
                for k in 0..d {
                    let (before, after) = (m.unit(k, row - 1), m.unit(k, row));
                    if k == j {
                        let want = if up { m.delta() } else { -m.delta() };
                        assert!((after - before - want).abs() < 1e-12);
                    } else {
                        assert_eq!(before, after);
                    }
                    // On the grid 0, 1/3, 2/3, 1.
                    let level = after * (p - 1) as f64;
                    assert!((level - level.round()).abs() < 1e-12 && (0.0..=1.0).contains(&after));
                }
                moved[j] += 1;
            }
        }
        assert!(moved.iter().all(|&c| c == r as u32));
        // Both directions and every base level occur.
        let ups = (0..r).filter(|&t| m.step(t, 1).1).count();
        assert!(ups > 5 && ups < 25, "{ups}");
        assert_eq!(Morris::new(r, d, p, 5).unit(2, 17), m.unit(2, 17));
    }

    /// A level reached from below and from above was two numbers (2/3 as 0 + Δ and as 1/3 + Δ
    /// less rounding), so `check` counted 5 values of a 4-level axis.
    #[test]
    fn each_level_is_one_number() {
        for p in [4, 6, 8] {
            let m = Morris::new(40, 6, p, 11);
            let mut values: Vec<u64> = (0..m.len())
                .flat_map(|row| (0..6).map(move |k| (k, row)))
                .map(|(k, row)| m.unit(k, row).to_bits())
                .collect();
            values.sort_unstable();
            values.dedup();
            assert_eq!(values.len(), p as usize, "levels {p}");
        }
    }
}

//! The table behind a [`HarmonicProfile`](super::HarmonicProfile): height, slope and
//! curvature of a sum of harmonics at the nodes of one uniform grid, built octave by octave.
//!
//! # One grid per octave, one table to read
//!
//! The profile is read from one table of `(z, z' h, z'' h²)` at the nodes `x0 + j h`
//! (`h` = [`NODES_PER_WAVELENGTH`](super::iso8608::NODES_PER_WAVELENGTH) nodes per shortest
//! wavelength) by quintic Hermite interpolation. Summing every harmonic at every node costs
//! `N` sines per node, but a harmonic of a lower octave needs no such fine grid. So the
//! harmonics are grouped by level: harmonic `k` may go on the grid `2^j h` for the largest
//! `j` with `n_k 2^j <= n_max` (still at least 10 nodes per its wavelength). Each group is
//! summed on its own grid, coarsest first, and each coarse table is folded into the next
//! finer one by evaluating its quintic Hermite (value, slope, curvature) at the finer
//! nodes. Folding is exact up to rounding: a finer cell lies inside one coarse cell, and a
//! quintic Hermite reproduces a quintic from its values and two derivatives at both ends.
//! So the interpolant of the final table is the sum, over groups, of each group's
//! interpolant on its own grid, and evaluation reads one table as before.
//!
//! # Accuracy budget
//!
//! On a grid of step `g` a harmonic `A sin(κ x + φ)` is interpolated with an error of at
//! most `A (κ g)^6 / 46080` in height (the Hermite remainder `f⁽⁶⁾ t³ (1 - t)³ g⁶ / 720`,
//! largest mid-cell) and `7.46e-5 A κ (κ g)^5` in slope. At 10 nodes per wavelength that is
//! 1.3e-6 of each harmonic's height, and the low octaves carry most of the height: with
//! `w = 2` the lowest octave of the default band alone would err by some 3e-7 of the
//! profile's RMS height. Each group's RMS error (those bounds summed in quadrature over its
//! harmonics) is therefore estimated, and the group whose error weighs most is moved to the
//! next finer grid until the groups together err by at most [`HEIGHT_BUDGET`] of the RMS
//! height and [`SLOPE_BUDGET`] of the RMS slope, or by twice the estimate for the single fine
//! grid if that is larger (a spectrum whose shortest waves dominate). For class C on the
//! default band that refines the octaves below the fourth from the top once: about 2.3 times
//! the cost of the top octave instead of the ten of one fine grid, plus the folds (two
//! quintic evaluations per fine node).
//!
//! # Summing a group on its grid
//!
//! Nodes come in blocks of [`BLOCK`], whose per-node, per-lane sums stay in L1. Within a
//! block each lane group of [`LANES`] harmonics is rotated from node to node, its even and
//! odd nodes as two independent rotations by `2 κ g` (one chain of dependent multiplications
//! would leave the arithmetic units waiting on each result), and from block to block by an
//! exact `sin_cos(κ · 128 g)` (so the start of each block costs four multiplications, not a
//! `sin_cos`; rounding drifts by some 1e-16 of the amplitude per block, 3e-12 over the
//! longest table, against an interpolation error of 1e-6).
//!
//! # Determinism
//!
//! A node's value is the sum of its lanes in a fixed order, the groups, levels and fold order
//! are functions of the harmonics alone, and the AVX2 build runs the same IEEE operations in
//! the same order (Rust never fuses `a * b + c`), so a table is the same bits however long
//! it is and on whatever CPU.

use super::iso8608::Harmonic;
use super::sin_cos;

/// Harmonics summed together in the table, in independent lanes.
pub(super) const LANES: usize = 8;
/// Half of [`LANES`]: one AVX2 register.
const HALF: usize = LANES / 2;

/// Nodes per block of the table: a block's per-node, per-lane sums stay in L1.
const BLOCK: usize = 128;

/// Coarsest level a group may take (a grid of `2^40` fine steps).
const MAX_LEVEL: u32 = 40;

/// RMS height error the groups may have together, as a fraction of the profile's RMS height
/// (the table's maximal error is some four times its RMS error; the contract is 1e-6).
pub(super) const HEIGHT_BUDGET: f64 = 5e-8;

/// RMS slope error the groups may have together, as a fraction of the RMS slope (the
/// contract is 1e-4 for the maximal error).
pub(super) const SLOPE_BUDGET: f64 = 5e-6;

/// Height interpolation error of a harmonic on a grid, per `A (κ g)^6`: `1 / 46080`.
/// The groups may err this many times the estimate for one fine grid, where that is more
/// than the budgets (spectra whose shortest waves dominate the error, `w` below 2).
const FINE_FACTOR: f64 = 1.25;

const HEIGHT_ERROR: f64 = 1.0 / 46080.0;

/// Slope interpolation error of a harmonic on a grid, per `A κ (κ g)^5`: the largest
/// `|d/dt t³ (1 - t)³| / 720 = 0.053666 / 720`.
const SLOPE_ERROR: f64 = 0.053_665_631_459_994_95 / 720.0;

/// Harmonics in structure-of-arrays form, padded with silent terms to a multiple of
/// [`LANES`] so that sums run in lanes in a fixed order.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Terms {
    /// `κ = 2π n` [rad/m].
    kappa: Vec<f64>,
    /// `A` [m].
    a: Vec<f64>,
    /// `A κ`.
    a_k: Vec<f64>,
    /// `-A κ²`.
    a_kk: Vec<f64>,
    /// `φ` [rad].
    phase: Vec<f64>,
}

impl Terms {
    pub(super) fn new(h: &[Harmonic]) -> Self {
        let len = h.len().div_ceil(LANES) * LANES;
        let mut t = Terms {
            kappa: vec![0.0; len],
            a: vec![0.0; len],
            a_k: vec![0.0; len],
            a_kk: vec![0.0; len],
            phase: vec![0.0; len],
        };
        for (i, h) in h.iter().enumerate() {
            let k = std::f64::consts::TAU * h.cycles_per_m;
            t.kappa[i] = k;
            t.a[i] = h.amplitude_m;
            t.a_k[i] = h.amplitude_m * k;
            t.a_kk[i] = -h.amplitude_m * k * k;
            t.phase[i] = h.phase_rad;
        }
        t
    }

    /// `(Σ A sin, Σ A κ cos, -Σ A κ² sin)` of the given `(sin, cos)` per term, lane by lane
    /// in the order of [`tabulate_grid`], so that node 0 of a grid's table is these sums
    /// exactly.
    fn sums(&self, s: &[f64], c: &[f64]) -> [f64; 3] {
        let mut acc = [[0.0f64; LANES]; 3];
        for g in (0..self.a.len()).step_by(LANES) {
            for l in 0..LANES {
                acc[0][l] += self.a[g + l] * s[g + l];
                acc[1][l] += self.a_k[g + l] * c[g + l];
                acc[2][l] += self.a_kk[g + l] * s[g + l];
            }
        }
        acc.map(lane_sum)
    }

    /// The sums at distance `u` [m] past the start, each term by `sin_cos`.
    pub(super) fn sums_at(&self, u: f64) -> [f64; 3] {
        let (s, c): (Vec<f64>, Vec<f64>) = self
            .kappa
            .iter()
            .zip(&self.phase)
            .map(|(&k, &p)| sin_cos(k * u + p))
            .unzip();
        self.sums(&s, &c)
    }
}

/// Harmonics summed on the grid `2^level h`.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Group {
    /// The grid is `2^level` fine steps.
    pub(super) level: u32,
    pub(super) terms: Terms,
}

/// Nodes of the grid `2^level h` that cover `nodes` fine nodes.
fn nodes_at(nodes: usize, level: u32) -> usize {
    if nodes == 0 {
        0
    } else {
        (nodes - 1).div_ceil(1usize << level) + 1
    }
}

/// `(e / b)²`, 0 for no error (so that a zero budget asks nothing).
fn weight(e: f64, b: f64) -> f64 {
    if e == 0.0 { 0.0 } else { (e / b).powi(2) }
}

/// The groups of `harmonics` for a table of `nodes` nodes of step `h` [m], coarsest first,
/// the last of level 0 (see the module documentation): each harmonic at the coarsest level
/// with 10 nodes per its wavelength, then groups moved finer, the heaviest error first,
/// until the estimated error is within the budget.
pub(super) fn groups(harmonics: &[Harmonic], h: f64, nodes: usize) -> Vec<Group> {
    groups_within(harmonics, h, nodes, HEIGHT_BUDGET, SLOPE_BUDGET)
}

/// [`groups`] for the given budgets.
fn groups_within(
    harmonics: &[Harmonic],
    h: f64,
    nodes: usize,
    height_budget: f64,
    slope_budget: f64,
) -> Vec<Group> {
    let n_max = harmonics.iter().map(|h| h.cycles_per_m).fold(0.0, f64::max);
    // No level whose grid is longer than the table (it keeps two nodes or more).
    let cap = if nodes > 2 {
        (usize::BITS - 1 - (nodes - 1).leading_zeros()).min(MAX_LEVEL)
    } else {
        0
    };
    // Natural levels: `n 2^j <= n_max`, exact (a power of two scales exactly).
    let natural = |n: f64| {
        let mut j = 0;
        while j < cap && n * 2f64.powi(j as i32 + 1) <= n_max {
            j += 1;
        }
        j
    };
    let mut by_level: Vec<Vec<Harmonic>> = vec![Vec::new(); cap as usize + 1];
    for hm in harmonics {
        by_level[natural(hm.cycles_per_m) as usize].push(*hm);
    }
    // RMS errors of each natural group on its own grid, and the profile's RMS height and
    // slope.
    let (mut var_z, mut var_s) = (0.0, 0.0);
    let mut est: Vec<(u32, f64, f64)> = Vec::new(); // (level, height error, slope error)
    for (j, group) in by_level.iter().enumerate() {
        let g = h * 2f64.powi(j as i32);
        let (mut ez, mut es) = (0.0, 0.0);
        for hm in group {
            let k = std::f64::consts::TAU * hm.cycles_per_m;
            let a = hm.amplitude_m;
            let kg5 = (k * g).powi(5);
            ez += (a * kg5 * k * g).powi(2) / 2.0;
            es += (a * k * kg5).powi(2) / 2.0;
            var_z += a * a / 2.0;
            var_s += (a * k).powi(2) / 2.0;
        }
        est.push((j as u32, HEIGHT_ERROR * ez.sqrt(), SLOPE_ERROR * es.sqrt()));
    }
    // At level m < j a group errs 2^(6 (j - m)) less in height, 2^(5 (j - m)) in slope.
    let at = |j: usize, m: u32| {
        let (_, ez, es) = est[j];
        let d = j as i32 - m as i32;
        (ez * 2f64.powi(-6 * d), es * 2f64.powi(-5 * d))
    };
    let fine = (0..est.len())
        .map(|j| at(j, 0))
        .fold((0.0f64, 0.0f64), |(z, s), (ez, es)| {
            (z + ez * ez, s + es * es)
        });
    let budget_z = (height_budget * var_z.sqrt()).max(FINE_FACTOR * fine.0.sqrt());
    let budget_s = (slope_budget * var_s.sqrt()).max(FINE_FACTOR * fine.1.sqrt());
    let mut level: Vec<u32> = (0..est.len() as u32).collect();
    loop {
        let (mut tz, mut ts) = (0.0, 0.0);
        let mut heaviest: Option<(usize, f64)> = None;
        for (j, &m) in level.iter().enumerate() {
            let (ez, es) = at(j, m);
            tz += ez * ez;
            ts += es * es;
            let w = weight(ez, budget_z) + weight(es, budget_s);
            if m > 0 && heaviest.is_none_or(|(_, best)| w > best) {
                heaviest = Some((j, w));
            }
        }
        if tz <= budget_z * budget_z && ts <= budget_s * budget_s {
            break;
        }
        match heaviest {
            Some((j, _)) => level[j] -= 1,
            None => break,
        }
    }
    // One group per level taken, its harmonics in the order of their natural levels.
    let mut out = Vec::new();
    for m in (0..=cap).rev() {
        let members: Vec<Harmonic> = (0..by_level.len())
            .filter(|&j| level[j] == m)
            .flat_map(|j| by_level[j].iter().copied())
            .collect();
        if !members.is_empty() || m == 0 {
            out.push(Group {
                level: m,
                terms: Terms::new(&members),
            });
        }
    }
    out
}

/// `Σ A_k sin φ_k` over the groups, added in the order the table adds them at node 0
/// (coarsest last), so that the table minus it is exactly zero at the start.
pub(super) fn start_sum(groups: &[Group]) -> f64 {
    groups
        .iter()
        .map(|g| g.terms.sums_at(0.0)[0])
        .fold(None, |coarse: Option<f64>, own| {
            Some(match coarse {
                Some(c) => own + c,
                None => own,
            })
        })
        .unwrap_or(0.0)
}

/// The table `(z - offset, z' h, z'' h²)` at `nodes` nodes `j h` of `groups` (from
/// [`groups`]).
pub(super) fn tabulate(groups: &[Group], h: f64, nodes: usize, offset_m: f64) -> Vec<[f64; 3]> {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2, checked just above.
        return unsafe { tabulate_avx2(groups, h, nodes, offset_m) };
    }
    tabulate_impl(groups, h, nodes, offset_m)
}

/// [`tabulate`] built for AVX2: the same IEEE operations in the same order, in wider
/// registers, so the same bits.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn tabulate_avx2(groups: &[Group], h: f64, nodes: usize, offset_m: f64) -> Vec<[f64; 3]> {
    tabulate_impl(groups, h, nodes, offset_m)
}

/// [`tabulate`] for any CPU.
#[inline(always)]
pub(super) fn tabulate_impl(
    groups: &[Group],
    h: f64,
    nodes: usize,
    offset_m: f64,
) -> Vec<[f64; 3]> {
    let mut carried: Option<(u32, Vec<[f64; 3]>)> = None;
    for g in groups {
        let step = h * 2f64.powi(g.level as i32);
        let mut table = tabulate_grid(&g.terms, step, nodes_at(nodes, g.level));
        if let Some((coarse_level, coarse)) = &carried {
            fold(coarse, coarse_level - g.level, &mut table);
        }
        carried = Some((g.level, table));
    }
    let (level, mut table) = carried.expect("groups end with level 0");
    debug_assert_eq!(level, 0);
    table.iter_mut().for_each(|n| n[0] -= offset_m);
    table
}

/// Adds the quintic Hermite of `coarse` (step `2^d` times that of `fine`) at the nodes of
/// `fine`: values, and slopes and curvatures per fine step.
#[inline(always)]
fn fold(coarse: &[[f64; 3]], d: u32, fine: &mut [[f64; 3]]) {
    let r = 1usize << d;
    let inv = 1.0 / r as f64;
    let inv2 = inv * inv;
    for (c, node) in coarse.iter().enumerate() {
        let base = c << d;
        if base >= fine.len() {
            break;
        }
        let f = &mut fine[base];
        f[0] += node[0];
        f[1] += node[1] * inv;
        f[2] += node[2] * inv2;
        if c + 1 == coarse.len() {
            break;
        }
        let [p0, m0, c2, c3, c4, c5] = cell(coarse, c);
        for k in 1..r.min(fine.len() - base) {
            let t = k as f64 * inv;
            let z = p0 + t * (m0 + t * (c2 + t * (c3 + t * (c4 + t * c5))));
            let dz = m0 + t * (2.0 * c2 + t * (3.0 * c3 + t * (4.0 * c4 + t * 5.0 * c5)));
            let ddz = 2.0 * c2 + t * (6.0 * c3 + t * (12.0 * c4 + t * 20.0 * c5));
            let f = &mut fine[base + k];
            f[0] += z;
            f[1] += dz * inv;
            f[2] += ddz * inv2;
        }
    }
}

/// `(Σ A sin, Σ A κ cos h, -Σ A κ² sin h²)` of `terms` at `nodes` nodes `j h`.
///
/// Within a block, a lane group's even and odd nodes are two independent rotations by
/// `2 κ h` (the odd one started from the even one by one rotation by `κ h`): the rotation
/// is a chain of dependent multiplications and additions, and two chains keep the CPU's
/// arithmetic units busy where one would wait on each result.
#[inline(always)]
fn tabulate_grid(terms: &Terms, h: f64, nodes: usize) -> Vec<[f64; 3]> {
    let len = terms.kappa.len();
    debug_assert!(len.is_multiple_of(LANES));
    let rot: Vec<(f64, f64)> = terms.kappa.iter().map(|&k| sin_cos(k * h)).collect();
    let rot2: Vec<(f64, f64)> = terms
        .kappa
        .iter()
        .map(|&k| sin_cos(k * (2.0 * h)))
        .collect();
    let jump: Vec<(f64, f64)> = terms
        .kappa
        .iter()
        .map(|&k| sin_cos(k * (BLOCK as f64 * h)))
        .collect();
    // (sin, cos) of each harmonic at the block's first node.
    let mut start: Vec<(f64, f64)> = terms.phase.iter().map(|&p| sin_cos(p)).collect();
    let mut table = Vec::with_capacity(nodes);
    let mut acc = vec![[[0.0f64; LANES]; 3]; BLOCK];
    for first in (0..nodes).step_by(BLOCK) {
        let count = BLOCK.min(nodes - first);
        let acc = &mut acc[..count];
        acc.iter_mut().for_each(|a| *a = [[0.0; LANES]; 3]);
        for g in (0..len).step_by(LANES) {
            let lane = |v: &[f64]| -> [f64; LANES] { std::array::from_fn(|l| v[g + l]) };
            let (a, ak, akk) = (lane(&terms.a), lane(&terms.a_k), lane(&terms.a_kk));
            let sd: [f64; LANES] = std::array::from_fn(|l| rot[g + l].0);
            let cd: [f64; LANES] = std::array::from_fn(|l| rot[g + l].1);
            let sd2: [f64; LANES] = std::array::from_fn(|l| rot2[g + l].0);
            let cd2: [f64; LANES] = std::array::from_fn(|l| rot2[g + l].1);
            let s: [f64; LANES] = std::array::from_fn(|l| start[g + l].0);
            let c: [f64; LANES] = std::array::from_fn(|l| start[g + l].1);
            for l in 0..LANES {
                let ((s0, c0), (sj, cj)) = (start[g + l], jump[g + l]);
                start[g + l] = (s0 * cj + c0 * sj, c0 * cj - s0 * sj);
            }
            // Lanes are independent: half a group at a time keeps its rotation state and
            // coefficients in registers (all eight spill), with every lane's operations in
            // the same order, so the same bits.
            for half in [0, HALF] {
                let lanes = half..half + HALF;
                let sub =
                    |v: &[f64; LANES]| -> [f64; HALF] { std::array::from_fn(|l| v[half + l]) };
                let (a, ak, akk) = (sub(&a), sub(&ak), sub(&akk));
                let (sd2, cd2) = (sub(&sd2), sub(&cd2));
                let (sd, cd) = (sub(&sd), sub(&cd));
                let (mut s0, mut c0) = (sub(&s), sub(&c));
                let mut s1: [f64; HALF] = std::array::from_fn(|l| s0[l] * cd[l] + c0[l] * sd[l]);
                let mut c1: [f64; HALF] = std::array::from_fn(|l| c0[l] * cd[l] - s0[l] * sd[l]);
                let pairs = count / 2;
                for p in 0..pairs {
                    let (even, odd) = acc[2 * p..2 * p + 2].split_at_mut(1);
                    let [z0, dz0, ddz0] = &mut even[0];
                    let [z1, dz1, ddz1] = &mut odd[0];
                    let (z0, dz0, ddz0) = (
                        &mut z0[lanes.clone()],
                        &mut dz0[lanes.clone()],
                        &mut ddz0[lanes.clone()],
                    );
                    let (z1, dz1, ddz1) = (
                        &mut z1[lanes.clone()],
                        &mut dz1[lanes.clone()],
                        &mut ddz1[lanes.clone()],
                    );
                    for l in 0..HALF {
                        z0[l] += a[l] * s0[l];
                        dz0[l] += ak[l] * c0[l];
                        ddz0[l] += akk[l] * s0[l];
                        z1[l] += a[l] * s1[l];
                        dz1[l] += ak[l] * c1[l];
                        ddz1[l] += akk[l] * s1[l];
                        let (s, c) = (s0[l], c0[l]);
                        s0[l] = s * cd2[l] + c * sd2[l];
                        c0[l] = c * cd2[l] - s * sd2[l];
                        let (s, c) = (s1[l], c1[l]);
                        s1[l] = s * cd2[l] + c * sd2[l];
                        c1[l] = c * cd2[l] - s * sd2[l];
                    }
                }
                if count % 2 == 1 {
                    let [z, dz, ddz] = &mut acc[count - 1];
                    for l in 0..HALF {
                        z[half + l] += a[l] * s0[l];
                        dz[half + l] += ak[l] * c0[l];
                        ddz[half + l] += akk[l] * s0[l];
                    }
                }
            }
        }
        for node in acc.iter() {
            let [z, dz, ddz] = node.map(lane_sum);
            table.push([z, dz * h, ddz * h * h]);
        }
    }
    table
}

/// The quintic Hermite of table cell `i` in Taylor form on `[0, 1]`, `[p0, m0, c2, c3, c4, c5]`:
/// values, slopes and curvatures match the nodes at both ends.
#[inline(always)]
pub(super) fn cell(table: &[[f64; 3]], i: usize) -> [f64; 6] {
    let [p0, m0, a0] = table[i];
    let [p1, m1, a1] = table[i + 1];
    let d = p1 - p0;
    let c3 = 10.0 * d - 6.0 * m0 - 4.0 * m1 - 0.5 * (3.0 * a0 - a1);
    let c4 = -15.0 * d + 8.0 * m0 + 7.0 * m1 + 0.5 * (3.0 * a0 - 2.0 * a1);
    let c5 = 6.0 * d - 3.0 * m0 - 3.0 * m1 - 0.5 * (a0 - a1);
    let c2 = 0.5 * a0;
    [p0, m0, c2, c3, c4, c5]
}

/// `∫_0^t` of the cell polynomial `c` (Taylor form on `[0, 1]`).
#[inline(always)]
pub(super) fn cell_integral(c: &[f64; 6], t: f64) -> f64 {
    t * (c[0]
        + t * (c[1] / 2.0
            + t * (c[2] / 3.0 + t * (c[3] / 4.0 + t * (c[4] / 5.0 + t * c[5] / 6.0)))))
}

/// The sum of the lanes in a fixed pairwise order.
#[inline(always)]
fn lane_sum(v: [f64; LANES]) -> f64 {
    ((v[0] + v[1]) + (v[2] + v[3])) + ((v[4] + v[5]) + (v[6] + v[7]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::road::{
        Coherence, HarmonicProfile, Iso8608, IsoClass, Profile, Side, SplitMix64, TrackCorrelation,
    };

    /// Nodes of the table of `p`.
    fn nodes(p: &HarmonicProfile) -> usize {
        ((p.table_end_m() - p.start_m()) / p.grid_m()).round() as usize + 1
    }

    /// The largest `|table - exact sum|` of height and of slope over 5,000 random points
    /// and, for every group, its grid's nodes, points a hair past them and its quarter and
    /// mid cells (every 7th cell), in units of the harmonics' RMS height and RMS slope.
    fn worst_error(p: &HarmonicProfile, seed: u64) -> (f64, f64) {
        let (x0, end) = (p.start_m(), p.table_end_m());
        let mut g = SplitMix64::new(seed);
        let mut xs: Vec<f64> = (0..5_000).map(|_| x0 + (end - x0) * g.next_f64()).collect();
        let n = nodes(p);
        for grp in groups(p.harmonics(), p.grid_m(), n) {
            let step = p.grid_m() * 2f64.powi(grp.level as i32);
            for i in (0..nodes_at(n, grp.level)).step_by(7) {
                for f in [0.0, 1e-9, 0.25, 0.5] {
                    xs.push(x0 + (i as f64 + f) * step);
                }
            }
        }
        let (mut ez, mut es) = (0.0f64, 0.0f64);
        for x in xs.into_iter().filter(|&x| x < end) {
            let (z, dz) = p.eval(x, Side::After);
            let (zx, dzx, _) = p.exact(x);
            ez = ez.max((z - zx).abs());
            es = es.max((dz - dzx).abs());
        }
        let hs = p.harmonics();
        let rz = hs
            .iter()
            .map(|h| h.amplitude_m.powi(2) / 2.0)
            .sum::<f64>()
            .sqrt();
        let rs = hs
            .iter()
            .map(|h| (h.amplitude_m * std::f64::consts::TAU * h.cycles_per_m).powi(2) / 2.0)
            .sum::<f64>()
            .sqrt();
        (ez / rz, es / rs)
    }

    /// Random roads of several spectra and bands, both tracks: the grouped table is within
    /// the module's accuracy of the exact sum everywhere, across every group's grid. A group
    /// on too coarse a grid (5 nodes per wavelength: 64 times the error) or a wrong fold
    /// (errors of the coarse groups' size, 1e-3 and more) fails it.
    #[test]
    fn grouped_table_matches_the_exact_sum_across_all_octaves() {
        let c = Iso8608 {
            tracks: TrackCorrelation::Correlated(Coherence::Isotropic { track_width_m: 1.8 }),
            ..Iso8608::class(IsoClass::C)
        };
        // (name, road, height bound): the module's 1e-6 of the RMS height, 3e-7 where the
        // long waves carry the height (w >= 2; the one-grid table erred by 4.3e-8 on class
        // C). With w = 1 the shortest waves dominate and one fine grid already errs by
        // 5.3e-7 (the groups may add a quarter to its estimate).
        let roads = [
            ("class C", c, 3e-7),
            ("w = 1", Iso8608 { exponent: 1.0, ..c }, 1e-6),
            ("w = 3", Iso8608 { exponent: 3.0, ..c }, 3e-7),
            (
                "17 octaves",
                Iso8608 {
                    band_cycles_per_m: [0.001, 10.0],
                    harmonics: 1700,
                    ..c
                },
                3e-7,
            ),
            (
                "to 3 cycles/m",
                Iso8608 {
                    band_cycles_per_m: [0.01, 3.0],
                    harmonics: 300,
                    start_m: 4.0,
                    ..c
                },
                3e-7,
            ),
        ];
        for (seed, &(name, road, bound)) in roads.iter().enumerate() {
            let (l, r) = road.tracks(seed as u64 + 11, 120.0).unwrap();
            for (side, p) in [("left", l), ("right", r.unwrap())] {
                let (ez, es) = worst_error(&p, seed as u64);
                #[allow(clippy::print_stdout)]
                {
                    println!("{name} {side}: height {ez:.1e} of RMS, slope {es:.1e} of RMS");
                }
                assert!(ez < bound, "{name} {side}: height {ez:e}");
                assert!(es < 3e-5, "{name} {side}: slope {es:e}");
            }
        }
    }

    /// One harmonic on each octave boundary `8 / 2^j` cycles/m (exactly 10 nodes per its
    /// wavelength on its natural grid) and one mid-octave, 13 octaves: each goes on a grid
    /// with at least 10 nodes per its wavelength, and the table's error is within the sum of
    /// the harmonics' Hermite bounds `A (κ g)^6 / 46080` (height) and
    /// `0.0537 / 720 A κ (κ g)^5` (slope) on their groups' grids.
    #[test]
    fn octave_boundaries_keep_the_hermite_bound() {
        let mut hs = Vec::new();
        for j in 0..13 {
            let n = 8.0 * 0.5f64.powi(j);
            for (f, phase) in [(1.0, 0.3), (0.7, 2.1)] {
                hs.push(Harmonic {
                    cycles_per_m: n * f,
                    amplitude_m: 0.01 * (1.0 + j as f64),
                    phase_rad: phase + j as f64,
                });
            }
        }
        let p = HarmonicProfile::new(&hs, 1.0, 600.0).unwrap();
        assert_eq!(p.grid_m(), 1.0 / 80.0);
        let grps = groups(&hs, p.grid_m(), nodes(&p));
        assert_eq!(grps.last().unwrap().level, 0);
        let (mut bz, mut bs) = (0.0, 0.0);
        let mut seen = 0;
        for grp in &grps {
            let g = p.grid_m() * 2f64.powi(grp.level as i32);
            for (k, a) in grp.terms.kappa.iter().zip(&grp.terms.a) {
                if *a == 0.0 {
                    continue; // padding
                }
                seen += 1;
                let per_wavelength = std::f64::consts::TAU / (k * g);
                assert!(per_wavelength >= 10.0 - 1e-12, "{per_wavelength}");
                bz += a * (k * g).powi(6) * HEIGHT_ERROR;
                bs += a * k * (k * g).powi(5) * SLOPE_ERROR;
            }
        }
        assert_eq!(seen, hs.len());
        // The boundary harmonic of octave 3 (1 cycle/m) sits on 2^3 fine steps at most.
        let mut g = SplitMix64::new(3);
        let (mut ez, mut es) = (0.0f64, 0.0f64);
        for i in 0..40_000 {
            let x = if i % 2 == 0 {
                1.0 + 599.0 * g.next_f64()
            } else {
                // Mid-cells of the fine grid.
                1.0 + ((i / 2) as f64 + 0.5) * p.grid_m()
            };
            let (z, dz) = p.eval(x, Side::After);
            let (zx, dzx, _) = p.exact(x);
            ez = ez.max((z - zx).abs());
            es = es.max((dz - dzx).abs());
        }
        #[allow(clippy::print_stdout)]
        {
            println!("height {ez:.2e} m (bound {bz:.2e}), slope {es:.2e} (bound {bs:.2e})");
        }
        assert!(ez <= bz * (1.0 + 1e-6) + 1e-14, "{ez:e} vs {bz:e}");
        assert!(es <= bs * (1.0 + 1e-6) + 1e-12, "{es:e} vs {bs:e}");
        // And the bound is not vacuous: the table is an interpolant, within a tenth of it.
        assert!(ez > 0.05 * bz, "{ez:e} vs {bz:e}");
    }

    #[test]
    fn grids_are_coarse_where_the_error_allows() {
        let (p, _) = Iso8608::class(IsoClass::C).tracks(7, 100.0).unwrap();
        let grps = groups(p.harmonics(), p.grid_m(), nodes(&p));
        // Harmonic-nodes summed, per fine node: the one-grid table summed all 1000.
        let cost: f64 = grps
            .iter()
            .map(|g| g.terms.a.len() as f64 * 0.5f64.powi(g.level as i32))
            .sum();
        let levels: Vec<u32> = grps.iter().map(|g| g.level).collect();
        assert_eq!(levels, [8, 7, 6, 5, 4, 3, 2, 1, 0]);
        assert!(cost < 250.0, "{cost}");
        // Node 0 is exactly the start sum, so the profile starts at height zero.
        let table = tabulate(&grps, p.grid_m(), nodes(&p), start_sum(&grps));
        assert_eq!(table[0][0], 0.0);
        assert_eq!(start_sum(&grps), p.offset_m());
    }
}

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
//! 1.3e-6 of each harmonic's height; the low octaves carry most of the height (with `w = 2`
//! the lowest octave of the default band, at 10 nodes per wavelength, would err by some 3e-7
//! of the profile's RMS height, seven times the one-grid table), and on its natural grid
//! each octave adds half the slope error variance of the one above. So each harmonic's RMS
//! errors are
//! estimated, and while the table's estimated RMS error in height or in slope exceeds
//! [`FINE_FACTOR`] times that of one fine grid (which the top octave sets; but never less
//! than [`HEIGHT_FLOOR`] of the RMS height and [`SLOPE_FLOOR`] of the RMS slope), the harmonic
//! whose move one level finer removes the most of the exceeded errors per added cost moves
//! (a heap, ties by index). The grouped table thus keeps the accuracy of the one-grid table
//! within a quarter, or the floors (an enveloped track's table, whose short waves are
//! attenuated, errs by 2.5e-8 of its RMS height and 3e-6 of its RMS slope, about as a
//! point-contact one: 289 harmonics per fine node without the floors, 237 with). For class C on the default band it sums some 250 harmonics per fine
//! node instead of 1000 (the top octave, and the upper part of each lower octave one level
//! finer than its natural grid), plus the folds (a quintic evaluation per fine node and
//! level). Absolute budgets (5e-8 of the RMS height, 5e-6 of the RMS slope) cost 220 but
//! moved `T_LC` of 20 class C runs by up to 2e-6 s from a 40-node-per-wavelength table,
//! where the one-grid table and this plan stay within 7.6e-7 s.
//!
//! # Summing a group on its grid
//!
//! Nodes come in blocks of [`BLOCK`], whose per-node, per-lane sums stay in L1. Within a
//! block each harmonic is carried as `S = A sin θ`, `C = A κ cos θ` and rotated from node to
//! node (10 operations per harmonic and node); two lane groups of [`LANES`] harmonics add
//! into the same sums per pass, so the sums are loaded and stored once per two harmonics and
//! the two rotations are independent chains (one chain of dependent multiplications and
//! additions would leave the arithmetic units waiting on each result). From block to block
//! each harmonic is rotated by an exact `sin_cos(κ · 128 g)` (four multiplications, not a
//! `sin_cos`; rounding drifts by some 1e-16 of the amplitude per block, 3e-12 over the
//! longest table, against an interpolation error of 1e-6).

//! # Determinism
//!
//! A node's value is the sum of its lanes in a fixed order, the groups, levels and fold order
//! are functions of the harmonics alone, and the AVX2 build runs the same IEEE operations in
//! the same order (Rust never fuses `a * b + c`), so a table is the same bits however long
//! it is and on whatever CPU.

use super::sin_cos;

/// One term `A sin(2π n (x - x0) + φ)` of a harmonic profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Harmonic {
    /// Spatial frequency `n` [cycles/m].
    pub cycles_per_m: f64,
    /// Amplitude `A` [m].
    pub amplitude_m: f64,
    /// Phase `φ` [rad] at the start.
    pub phase_rad: f64,
}

/// `sqrt(Σ_k (A_k κ_k^(order + 1))²)` [1/m^order], `κ_k = 2π n_k`: the size of the
/// `order`-th derivative of the slope of a sum of harmonics (see
/// [`super::Profile::harmonic_content`]).
pub(crate) fn content(harmonics: &[Harmonic], order: u32) -> f64 {
    harmonics
        .iter()
        .map(|h| {
            let k = std::f64::consts::TAU * h.cycles_per_m;
            let c = h.amplitude_m * k.powi(order as i32 + 1);
            c * c
        })
        .sum::<f64>()
        .sqrt()
}

/// RMS height [m] and RMS slope of a sum of harmonics, `sqrt(Σ A²/2)` and `sqrt(Σ (A κ)²/2)`:
/// the scales of the tables' accuracy tests.
#[cfg(test)]
pub(super) fn rms_height_slope(hs: &[Harmonic]) -> (f64, f64) {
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
    (rz, rs)
}

/// Harmonics summed together in the table, in independent lanes.
pub(super) const LANES: usize = 8;
/// Half of [`LANES`]: one AVX2 register.
const HALF: usize = LANES / 2;

/// Nodes per block of the table: a block's per-node, per-lane sums stay in L1.
const BLOCK: usize = 128;

/// Coarsest level a group may take (a grid of `2^40` fine steps).
const MAX_LEVEL: u32 = 40;

/// The grouped table may err this many times the estimated RMS error of one fine grid, in
/// height and in slope.
const FINE_FACTOR: f64 = 1.25;

/// RMS height error, as a fraction of the RMS height, that the table may always have (about
/// what one fine grid gives a point-contact class C road): a profile whose shortest waves are
/// small, as under the tyre envelope, is not tabulated more accurately than that.
const HEIGHT_FLOOR: f64 = 1e-8;

/// RMS slope error, as a fraction of the RMS slope, that the table may always have (see
/// [`HEIGHT_FLOOR`]; one fine grid gives class C about 2e-6).
const SLOPE_FLOOR: f64 = 1e-6;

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

/// `2^e`, exactly, for `e` in `-1022 ..= 1023`.
fn pow2(e: i32) -> f64 {
    debug_assert!((-1022..=1023).contains(&e));
    f64::from_bits(((1023 + e) as u64) << 52)
}

/// A harmonic that may move one level finer, and what that buys per fine node of cost.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Candidate {
    gain: f64,
    k: usize,
}

impl Eq for Candidate {}

impl PartialOrd for Candidate {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Candidate {
    /// By gain, then the lower index first: a total order, so the plan is deterministic.
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.gain
            .total_cmp(&other.gain)
            .then_with(|| other.k.cmp(&self.k))
    }
}

/// The groups of `harmonics` for a table of `nodes` nodes of step `h` [m], coarsest first,
/// the last of level 0 (see the module documentation): each harmonic starts at the coarsest
/// level with 10 nodes per its wavelength; then, while the estimated RMS error in height or
/// slope exceeds [`FINE_FACTOR`] times that of one fine grid, the harmonic whose move one
/// level finer removes the most of the exceeded errors per unit of added cost moves.
pub(super) fn groups(harmonics: &[Harmonic], h: f64, nodes: usize) -> Vec<Group> {
    let n_max = harmonics.iter().map(|h| h.cycles_per_m).fold(0.0, f64::max);
    // No level whose grid is longer than the table (it keeps two nodes or more).
    let cap = if nodes > 2 {
        (usize::BITS - 1 - (nodes - 1).leading_zeros()).min(MAX_LEVEL)
    } else {
        0
    };
    // Natural levels (`n 2^j <= n_max`, exact: doubling is exact), and each harmonic's RMS
    // errors in height and slope there.
    let mut level = Vec::with_capacity(harmonics.len());
    let mut err = Vec::with_capacity(harmonics.len());
    for hm in harmonics {
        let (mut j, mut n2) = (0, hm.cycles_per_m * 2.0);
        while j < cap && n2 <= n_max {
            j += 1;
            n2 *= 2.0;
        }
        let kg = std::f64::consts::TAU * hm.cycles_per_m * h * pow2(j as i32);
        let k = std::f64::consts::TAU * hm.cycles_per_m;
        let a = hm.amplitude_m.abs() * std::f64::consts::FRAC_1_SQRT_2;
        level.push(j);
        err.push((
            HEIGHT_ERROR * a * kg.powi(6),
            SLOPE_ERROR * a * k * kg.powi(5),
            j,
        ));
    }
    // At level m below the natural j, the errors shrink by 2^(6 (j - m)) and 2^(5 (j - m)).
    let at = |k: usize, m: u32| {
        let (ez, es, j) = err[k];
        let d = j as i32 - m as i32;
        (ez * pow2(-6 * d), es * pow2(-5 * d))
    };
    let sq = |v: (f64, f64)| (v.0 * v.0, v.1 * v.1);
    let total = |level: &[u32]| {
        (0..level.len())
            .map(|k| sq(at(k, level[k])))
            .fold((0.0, 0.0), |t, e| (t.0 + e.0, t.1 + e.1))
    };
    let fine = total(&vec![0; harmonics.len()]);
    let (var_z, var_s) = harmonics.iter().fold((0.0, 0.0), |(z, s), hm| {
        let a2 = hm.amplitude_m * hm.amplitude_m / 2.0;
        let k = std::f64::consts::TAU * hm.cycles_per_m;
        (z + a2, s + a2 * k * k)
    });
    let budget = (
        (FINE_FACTOR.powi(2) * fine.0).max(HEIGHT_FLOOR.powi(2) * var_z),
        (FINE_FACTOR.powi(2) * fine.1).max(SLOPE_FLOOR.powi(2) * var_s),
    );
    let (mut tz, mut ts) = total(&level);
    // Each pass weighs only the errors still over budget; a pass ends when that set changes.
    loop {
        let over = (tz > budget.0, ts > budget.1);
        if !(over.0 || over.1) {
            break;
        }
        let gain = |k: usize, m: u32| {
            let (now, finer) = (sq(at(k, m)), sq(at(k, m - 1)));
            let mut g = 0.0;
            if over.0 {
                g += (now.0 - finer.0) / budget.0;
            }
            if over.1 {
                g += (now.1 - finer.1) / budget.1;
            }
            // Moving from 2^-m to 2^-(m-1) of the fine nodes adds 2^-m.
            g * pow2(m as i32)
        };
        let mut heap: std::collections::BinaryHeap<Candidate> = (0..harmonics.len())
            .filter(|&k| level[k] > 0)
            .map(|k| Candidate {
                gain: gain(k, level[k]),
                k,
            })
            .collect();
        let mut moved = false;
        while let Some(Candidate { k, .. }) = heap.pop() {
            let (now, finer) = (sq(at(k, level[k])), sq(at(k, level[k] - 1)));
            tz += finer.0 - now.0;
            ts += finer.1 - now.1;
            level[k] -= 1;
            moved = true;
            if level[k] > 0 {
                heap.push(Candidate {
                    gain: gain(k, level[k]),
                    k,
                });
            }
            if (tz > budget.0, ts > budget.1) != over {
                break;
            }
        }
        if !moved {
            break;
        }
        // Rounding of the running sums must not keep the loop going.
        (tz, ts) = total(&level);
    }
    // One group per level taken, its harmonics in their order.
    let mut out = Vec::new();
    for m in (0..=cap).rev() {
        let members: Vec<Harmonic> = (0..harmonics.len())
            .filter(|&k| level[k] == m)
            .map(|k| harmonics[k])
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
        let step = h * pow2(g.level as i32);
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
/// Each harmonic is carried as its scaled state `S = A sin θ`, `C = A κ cos θ`, rotated by
/// `S' = S cos κh + C sin(κh) / κ`, `C' = C cos κh - S κ sin κh`, so that a node adds `S`,
/// `C` and `-κ² S`. Two lane groups (16 harmonics) at a time add into the same per-node,
/// per-lane sums, half a group's lanes at a time: the sums are loaded and stored once for
/// two harmonics each, the two groups' rotations are independent chains, and their state
/// and coefficients stay in registers.
#[inline(always)]
fn tabulate_grid(terms: &Terms, h: f64, nodes: usize) -> Vec<[f64; 3]> {
    let len = terms.kappa.len();
    debug_assert!(len.is_multiple_of(LANES));
    // Per harmonic: cos κh, sin(κh) / κ (h for a padding term), κ sin κh, -κ².
    let mut coef = vec![[0.0f64; 4]; len];
    for (i, c) in coef.iter_mut().enumerate() {
        let k = terms.kappa[i];
        let (sd, cd) = sin_cos(k * h);
        *c = [cd, if k == 0.0 { h } else { sd / k }, k * sd, -k * k];
    }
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
        let mut g = 0;
        while g < len {
            if g + 2 * LANES <= len {
                for half in [0, HALF] {
                    add_groups::<2>(acc, terms, &coef, &start, [g, g + LANES], half);
                }
                g += 2 * LANES;
            } else {
                for half in [0, HALF] {
                    add_groups::<1>(acc, terms, &coef, &start, [g], half);
                }
                g += LANES;
            }
        }
        for (st, &(sj, cj)) in start.iter_mut().zip(&jump) {
            let (s0, c0) = *st;
            *st = (s0 * cj + c0 * sj, c0 * cj - s0 * sj);
        }
        for node in acc.iter() {
            let [z, dz, ddz] = node.map(lane_sum);
            table.push([z, dz * h, ddz * h * h]);
        }
    }
    table
}

/// Adds `G` lane groups starting at `groups`, lanes `half .. half + HALF` of each, into the
/// lanes `half .. half + HALF` of the block's sums `acc`, from their states at the block's
/// first node (see [`tabulate_grid`]).
#[inline(always)]
fn add_groups<const G: usize>(
    acc: &mut [[[f64; LANES]; 3]],
    terms: &Terms,
    coef: &[[f64; 4]],
    start: &[(f64, f64)],
    groups: [usize; G],
    half: usize,
) {
    let at = |g: usize, l: usize| g + half + l;
    let cd: [[f64; HALF]; G] =
        std::array::from_fn(|i| std::array::from_fn(|l| coef[at(groups[i], l)][0]));
    let sk: [[f64; HALF]; G] =
        std::array::from_fn(|i| std::array::from_fn(|l| coef[at(groups[i], l)][1]));
    let ks: [[f64; HALF]; G] =
        std::array::from_fn(|i| std::array::from_fn(|l| coef[at(groups[i], l)][2]));
    let kk: [[f64; HALF]; G] =
        std::array::from_fn(|i| std::array::from_fn(|l| coef[at(groups[i], l)][3]));
    let mut s: [[f64; HALF]; G] = std::array::from_fn(|i| {
        std::array::from_fn(|l| terms.a[at(groups[i], l)] * start[at(groups[i], l)].0)
    });
    let mut c: [[f64; HALF]; G] = std::array::from_fn(|i| {
        std::array::from_fn(|l| terms.a_k[at(groups[i], l)] * start[at(groups[i], l)].1)
    });
    let lanes = half..half + HALF;
    for node in acc.iter_mut() {
        let [z, dz, ddz] = node;
        let (z, dz, ddz) = (
            &mut z[lanes.clone()],
            &mut dz[lanes.clone()],
            &mut ddz[lanes.clone()],
        );
        for i in 0..G {
            for l in 0..HALF {
                z[l] += s[i][l];
                dz[l] += c[i][l];
                ddz[l] += kk[i][l] * s[i][l];
                let (s0, c0) = (s[i][l], c[i][l]);
                s[i][l] = s0 * cd[i][l] + c0 * sk[i][l];
                c[i][l] = c0 * cd[i][l] - s0 * ks[i][l];
            }
        }
    }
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

/// Value and slope per cell (`d/dt`) at `t` of the cell polynomial `c` (Taylor form on
/// `[0, 1]`, from [`cell`]), by Horner's rule: the operations every evaluation of a
/// [`HarmonicProfile`](super::HarmonicProfile) runs, in one place.
#[inline(always)]
pub(super) fn quintic(c: &[f64; 6], t: f64) -> (f64, f64) {
    quintic_with(c, &slope_coefficients(c), t)
}

/// `[2 c2, 3 c3, 4 c4]` of the cell polynomial `c`: the slope's coefficients that do not
/// depend on `t`, for a cell evaluated at several points ([`quintic_with`]).
#[inline(always)]
pub(super) fn slope_coefficients(c: &[f64; 6]) -> [f64; 3] {
    [2.0 * c[2], 3.0 * c[3], 4.0 * c[4]]
}

/// [`quintic`] with the slope coefficients `d` of `c` from [`slope_coefficients`]: the same
/// operations, so the same bits.
#[inline(always)]
pub(super) fn quintic_with(c: &[f64; 6], d: &[f64; 3], t: f64) -> (f64, f64) {
    let [p0, m0, c2, c3, c4, c5] = *c;
    let z = p0 + t * (m0 + t * (c2 + t * (c3 + t * (c4 + t * c5))));
    let dz = m0 + t * (d[0] + t * (d[1] + t * (d[2] + t * 5.0 * c5)));
    (z, dz)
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
        let (rz, rs) = rms_height_slope(p.harmonics());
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
        assert!(cost < 260.0, "{cost}");
        // Every harmonic once, at no coarser a level than its natural one.
        let mut all: Vec<f64> = grps
            .iter()
            .flat_map(|g| g.terms.a.iter().copied().filter(|&a| a != 0.0))
            .collect();
        let mut want: Vec<f64> = p.harmonics().iter().map(|h| h.amplitude_m).collect();
        all.sort_by(f64::total_cmp);
        want.sort_by(f64::total_cmp);
        assert_eq!(all, want);
        // Node 0 is exactly the start sum, so the profile starts at height zero.
        let table = tabulate(&grps, p.grid_m(), nodes(&p), start_sum(&grps));
        assert_eq!(table[0][0], 0.0);
        assert_eq!(start_sum(&grps), p.offset_m());
        // The plan is a function of the harmonics: the same groups for the same input.
        assert_eq!(groups(p.harmonics(), p.grid_m(), nodes(&p)), grps);
    }
}

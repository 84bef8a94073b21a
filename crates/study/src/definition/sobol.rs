//! The scrambled Sobol' sequence (Joe-Kuo directions) and Saltelli's design built on it.
//!
//! # The sequence
//!
//! Dimension `k` has 64-bit direction integers `v_k[0..64]` made from the Joe-Kuo table
//! (`crate::definition::joe_kuo`) by Bratley and Fox's recurrence, exactly as SciPy's `qmc.Sobol` makes
//! them. Point `i` of dimension `k`, unscrambled, is the XOR of `v_k[b]` over the bits `b` set
//! in the Gray code `i ^ (i >> 1)` (the order SciPy generates), read as a fraction of `2^64`.
//!
//! **Scramble** (seeded, as SciPy's `scramble=True`: Matoušek's linear matrix scramble plus a
//! digital shift): for each dimension a random lower-triangular 64 x 64 bit matrix with unit
//! diagonal multiplies every direction integer (bit 63, the most significant, is row 0), and a
//! random 64-bit shift is XORed into every point. The bits come from
//! `ChaCha8Rng::seed_from_u64(seed)` on stream `k` (rows of the matrix then the shift, each one
//! `next_u64`). A point in `[0, 1)` is `(x >> 11) 2^-53`.
//!
//! # Saltelli's design
//!
//! With `D` parameters, `A` is dimensions `0..D` and `B` dimensions `D..2D` of a `2D`
//! dimensional sequence, base row `i` being point `i`. The design lists, for each base row, the
//! rows `A_i`, `AB_i^(j)` for `j = 0..D` (`A_i` with column `j` from `B_i`), with second order
//! `BA_i^(j)` (`B_i` with column `j` from `A_i`), then `B_i`: `D + 2` (or `2D + 2`) rows per
//! base row, the layout of SALib's Saltelli sampler.

use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::definition::joe_kuo;

/// Most parameters of a Sobol' design (`2D` dimensions of the table).
pub const MAX_PARAMETERS: usize = joe_kuo::DIMS / 2;

/// The direction integers of one dimension (unscrambled), most significant bit first.
fn directions(k: usize) -> [u64; 64] {
    let mut v = [0u64; 64];
    let (poly, init) = joe_kuo::TABLE[k];
    if k == 0 {
        v.fill(1);
    } else {
        let m = (32 - poly.leading_zeros() - 1) as usize;
        v[..m].copy_from_slice(&init[..m].iter().map(|&x| u64::from(x)).collect::<Vec<_>>());
        for j in m..64 {
            let mut new = v[j - m];
            let mut pow2 = 1u64;
            for t in 0..m {
                pow2 <<= 1;
                if (poly >> (m - 1 - t)) & 1 == 1 {
                    new ^= pow2.wrapping_mul(v[j - t - 1]);
                }
            }
            v[j] = new;
        }
    }
    // v[j] is an odd integer below 2^(j+1): shift it so that it is a fraction of 2^64.
    for (j, x) in v.iter_mut().enumerate() {
        *x <<= 63 - j;
    }
    v
}

/// A (scrambled) Sobol' sequence of a fixed dimension, with random access to its points.
#[derive(Debug, Clone)]
pub struct Sobol {
    /// Direction integers per dimension (scrambled when seeded).
    v: Vec<[u64; 64]>,
    /// Digital shift per dimension.
    shift: Vec<u64>,
}

impl Sobol {
    /// The sequence of `dims` (`1 ..= 256`) dimensions; `seed: None` is the plain sequence.
    pub fn new(dims: usize, seed: Option<u64>) -> Self {
        assert!((1..=joe_kuo::DIMS).contains(&dims), "1 to 256 dimensions");
        let mut v: Vec<[u64; 64]> = (0..dims).map(directions).collect();
        let mut shift = vec![0u64; dims];
        if let Some(seed) = seed {
            let base = ChaCha8Rng::seed_from_u64(seed);
            for (k, (vk, sk)) in v.iter_mut().zip(&mut shift).enumerate() {
                let mut rng = base.clone();
                rng.set_stream(k as u64);
                // Row r of L (r = 0 for the most significant bit): column r set, columns
                // c < r (the more significant input bits) random, the others clear.
                let mut rows = [0u64; 64];
                for (r, row) in rows.iter_mut().enumerate() {
                    let diag = 1u64 << (63 - r);
                    let above = if r == 0 { 0 } else { !((1u64 << (64 - r)) - 1) };
                    *row = (rng.next_u64() & above) | diag;
                }
                for x in vk.iter_mut() {
                    let mut out = 0u64;
                    for (r, row) in rows.iter().enumerate() {
                        if (row & *x).count_ones() & 1 == 1 {
                            out |= 1u64 << (63 - r);
                        }
                    }
                    *x = out;
                }
                *sk = rng.next_u64();
            }
        }
        Self { v, shift }
    }

    /// Coordinate `k` of point `i`, in `[0, 1)`.
    pub fn point(&self, i: u64, k: usize) -> f64 {
        let mut gray = i ^ (i >> 1);
        let mut x = self.shift[k];
        let v = &self.v[k];
        while gray != 0 {
            let b = gray.trailing_zeros() as usize;
            x ^= v[b];
            gray &= gray - 1;
        }
        (x >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

/// What a row of a Saltelli design is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SaltelliRow {
    /// `A_i`.
    A,
    /// `AB_i^(j)`: `A_i` with column `j` from `B_i`.
    AB(usize),
    /// `BA_i^(j)`: `B_i` with column `j` from `A_i` (second order only).
    BA(usize),
    /// `B_i`.
    B,
}

/// Saltelli's design of `n` base rows over `d` parameters (module doc).
#[derive(Debug, Clone)]
pub struct Saltelli {
    n: u64,
    d: usize,
    second_order: bool,
    sequence: Sobol,
}

impl Saltelli {
    /// The design; `d` in `1 ..= MAX_PARAMETERS`, `n >= 1`.
    pub fn new(n: u64, d: usize, second_order: bool, seed: u64) -> Self {
        Self {
            n,
            d,
            second_order,
            sequence: Sobol::new(2 * d, Some(seed)),
        }
    }

    /// Rows per base row: `D + 2`, or `2D + 2` with second order.
    pub fn rows_per_base(&self) -> u64 {
        if self.second_order {
            2 * self.d as u64 + 2
        } else {
            self.d as u64 + 2
        }
    }

    /// Number of base rows `n`.
    pub fn base_rows(&self) -> u64 {
        self.n
    }

    /// Number of parameters `D`.
    pub fn parameters(&self) -> usize {
        self.d
    }

    /// Whether the design has the `BA` rows.
    pub fn second_order(&self) -> bool {
        self.second_order
    }

    /// Number of rows.
    pub fn len(&self) -> u64 {
        self.n * self.rows_per_base()
    }

    /// Whether the design has no rows (never: `n >= 1`).
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Base row and kind of design row `row`.
    pub fn row(&self, row: u64) -> (u64, SaltelliRow) {
        let per = self.rows_per_base();
        let (i, p) = (row / per, (row % per) as usize);
        let d = self.d;
        let kind = if p == 0 {
            SaltelliRow::A
        } else if p <= d {
            SaltelliRow::AB(p - 1)
        } else if self.second_order && p <= 2 * d {
            SaltelliRow::BA(p - 1 - d)
        } else {
            SaltelliRow::B
        };
        (i, kind)
    }

    /// Parameter `k` of design row `row` in the unit cube.
    pub fn unit(&self, k: usize, row: u64) -> f64 {
        let (i, kind) = self.row(row);
        let from_b = match kind {
            SaltelliRow::A => false,
            SaltelliRow::B => true,
            SaltelliRow::AB(j) => j == k,
            SaltelliRow::BA(j) => j != k,
        };
        self.sequence.point(i, if from_b { self.d + k } else { k })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_plain_sequence_is_scipys() {
        // SciPy 1.x `qmc.Sobol(d=256, scramble=False).random(16)`, columns 39 and 255, row 11.
        let s = Sobol::new(256, None);
        let col = |k: usize| (0..16).map(|i| s.point(i, k)).collect::<Vec<_>>();
        assert_eq!(
            col(39),
            [
                0.0, 0.5, 0.25, 0.75, 0.875, 0.375, 0.625, 0.125, 0.5625, 0.0625, 0.8125, 0.3125,
                0.4375, 0.9375, 0.1875, 0.6875
            ]
        );
        assert_eq!(
            col(255),
            [
                0.0, 0.5, 0.75, 0.25, 0.375, 0.875, 0.625, 0.125, 0.4375, 0.9375, 0.6875, 0.1875,
                0.0625, 0.5625, 0.8125, 0.3125
            ]
        );
        let row: Vec<f64> = (0..6).map(|k| s.point(11, k)).collect();
        assert_eq!(row, [0.4375, 0.5625, 0.1875, 0.6875, 0.8125, 0.0625]);
    }

    #[test]
    fn scrambled_points_keep_the_net_property() {
        // A scramble keeps (0, m, 1)-net strata: the first 2^m points of each dimension hit
        // every interval [k 2^-m, (k+1) 2^-m) once.
        let s = Sobol::new(8, Some(7));
        let m = 7;
        for k in 0..8 {
            let mut hits = [0u32; 128];
            for i in 0..(1u64 << m) {
                let x = s.point(i, k);
                assert!((0.0..1.0).contains(&x));
                hits[(x * 128.0) as usize] += 1;
            }
            assert!(hits.iter().all(|&h| h == 1), "dimension {k}");
        }
        // Dimensions 0 and 1 form a (0, 2)-sequence, and the scramble keeps it: 16 x 8 boxes,
        // one point each.
        let mut boxes = [0u32; 128];
        for i in 0..128 {
            let (x, y) = (s.point(i, 0), s.point(i, 1));
            boxes[(x * 16.0) as usize * 8 + (y * 8.0) as usize] += 1;
        }
        assert!(boxes.iter().all(|&h| h == 1));
        let other = Sobol::new(8, Some(8));
        assert_ne!(s.point(3, 2), other.point(3, 2));
        assert_eq!(s.point(3, 2), Sobol::new(8, Some(7)).point(3, 2));
    }

    #[test]
    fn saltelli_rows_follow_salibs_layout() {
        let d = Saltelli::new(4, 3, true, 1);
        assert_eq!(d.rows_per_base(), 8);
        assert_eq!(d.len(), 32);
        assert_eq!(d.row(8), (1, SaltelliRow::A));
        assert_eq!(d.row(10), (1, SaltelliRow::AB(1)));
        assert_eq!(d.row(13), (1, SaltelliRow::BA(1)));
        assert_eq!(d.row(15), (1, SaltelliRow::B));
        let a = |k| d.unit(k, 8);
        let b = |k| d.unit(k, 15);
        assert_eq!(
            [d.unit(0, 10), d.unit(1, 10), d.unit(2, 10)],
            [a(0), b(1), a(2)]
        );
        assert_eq!(
            [d.unit(0, 13), d.unit(1, 13), d.unit(2, 13)],
            [b(0), a(1), b(2)]
        );
        assert_ne!(a(0), b(0));
        let first = Saltelli::new(4, 3, false, 1);
        assert_eq!(first.rows_per_base(), 5);
        assert_eq!(first.row(9), (1, SaltelliRow::B));
    }
}

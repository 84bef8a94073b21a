//! The estimators of `ridesweep analyze` (see [`crate::analyze::sensitivity`] for their
//! formulas): streaming sums of Sobol' indices with Poisson-bootstrap half-widths, Morris
//! statistics with multinomial bootstrap, and the normal quantile. Pure arithmetic: no files.

// The estimators index several parallel arrays by parameter, as the formulas do.
#![allow(clippy::needless_range_loop)]

use rand::RngCore;
use rand_chacha::ChaCha8Rng;

/// The standard normal quantile (Acklam's rational approximation, relative error < 1.2e-9).
pub fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.38357751867269e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e1,
        1.615858368580409e2,
        -1.556989798598866e2,
        6.680131188771972e1,
        -1.328068155288572e1,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549732539343734,
        4.374664141464968,
        2.938163982698783,
    ];
    const D: [f64; 4] = [
        7.784695709041462e-3,
        3.224671290700398e-1,
        2.445134137142996,
        3.754408661907416,
    ];
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < 0.02425 {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - 0.02425 {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

/// Sample standard deviation (`n - 1` denominator); NaN for fewer than two values.
fn sd(values: &[f64]) -> f64 {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
}

/// Weighted sums of one output over base rows, from which the Sobol' indices follow.
#[derive(Debug, Clone)]
pub struct SobolSums {
    d: usize,
    w: f64,
    sa: f64,
    sb: f64,
    sq: f64,
    first: Vec<f64>,
    total: Vec<f64>,
    /// `sum(BA_j AB_k - A B)` for `j < k`, row-major over the full `D x D` square.
    second: Vec<f64>,
}

/// Indices from [`SobolSums`]: `S1`, `ST` per parameter and `S2` (row-major `D x D`, `j < k`).
#[derive(Debug, Clone, PartialEq)]
pub struct SobolIndices {
    /// First order.
    pub s1: Vec<f64>,
    /// Total order.
    pub st: Vec<f64>,
    /// Second order (zero where not estimated).
    pub s2: Vec<f64>,
}

impl SobolSums {
    /// Empty sums for `d` parameters; `second_order` keeps the `S2` sums.
    pub fn new(d: usize, second_order: bool) -> Self {
        Self {
            d,
            w: 0.0,
            sa: 0.0,
            sb: 0.0,
            sq: 0.0,
            first: vec![0.0; d],
            total: vec![0.0; d],
            second: if second_order {
                vec![0.0; d * d]
            } else {
                Vec::new()
            },
        }
    }

    /// Adds base row (`A`, `B`, `AB_j`, `BA_j` outputs, already centred) with weight `w`.
    pub fn add(&mut self, w: f64, a: f64, b: f64, ab: &[f64], ba: &[f64]) {
        self.w += w;
        self.sa += w * a;
        self.sb += w * b;
        self.sq += w * (a * a + b * b);
        for j in 0..self.d {
            self.first[j] += w * b * (ab[j] - a);
            self.total[j] += w * (a - ab[j]).powi(2);
        }
        if !self.second.is_empty() {
            for j in 0..self.d {
                for k in j + 1..self.d {
                    self.second[j * self.d + k] += w * (ba[j] * ab[k] - a * b);
                }
            }
        }
    }

    /// The indices; `None` when the variance of `A ∪ B` vanishes (the output is constant on
    /// these rows, so no index is defined; SALib gives NaN).
    pub fn indices(&self) -> Option<SobolIndices> {
        let d = self.d;
        let m = (self.sa + self.sb) / (2.0 * self.w);
        let var = self.sq / (2.0 * self.w) - m * m;
        if var.is_nan() || var <= f64::EPSILON {
            return None;
        }
        let s1: Vec<f64> = self.first.iter().map(|f| f / self.w / var).collect();
        let st = self.total.iter().map(|t| 0.5 * t / self.w / var).collect();
        let mut s2 = vec![0.0; self.second.len()];
        if !s2.is_empty() {
            for j in 0..d {
                for k in j + 1..d {
                    s2[j * d + k] = self.second[j * d + k] / self.w / var - s1[j] - s1[k];
                }
            }
        }
        Some(SobolIndices { s1, st, s2 })
    }

    /// The indices, all 0 where the output is constant on these rows: how a bootstrap resample
    /// without variance counts in the spread of the indices.
    fn indices_or_zero(&self) -> SobolIndices {
        self.indices().unwrap_or_else(|| SobolIndices {
            s1: vec![0.0; self.d],
            st: vec![0.0; self.d],
            s2: vec![0.0; self.second.len()],
        })
    }
}

/// SplitMix64.
fn splitmix(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    x ^ (x >> 31)
}

/// The Poisson(1) weight of base row `i` in resample `b`.
fn poisson_weight(seed: u64, i: u64, b: u64) -> f64 {
    let h = splitmix(splitmix(splitmix(seed) ^ i) ^ b);
    let u = (h >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
    let (mut k, mut p) = (0u32, (-1.0f64).exp());
    let mut cum = p;
    while u > cum && k < 30 {
        k += 1;
        p /= f64::from(k);
        cum += p;
    }
    f64::from(k)
}

/// Sobol' analysis of one output, fed base row by base row.
#[derive(Debug, Clone)]
pub struct SobolEstimator {
    /// Base-row limits of the sums (`n/4`, `n/2`, `n`) and their means.
    levels: Vec<(u64, f64, SobolSums)>,
    boot: Vec<SobolSums>,
    seed: u64,
}

impl SobolEstimator {
    /// An estimator for `d` parameters; `levels` are `(base rows, mean of the output over
    /// their rows)`, the last one the whole design (with `resamples` bootstrap sums).
    pub fn new(
        d: usize,
        second_order: bool,
        levels: &[(u64, f64)],
        resamples: u64,
        seed: u64,
    ) -> Self {
        Self {
            levels: levels
                .iter()
                .map(|&(m, mean)| (m, mean, SobolSums::new(d, second_order)))
                .collect(),
            boot: (0..resamples)
                .map(|_| SobolSums::new(d, second_order))
                .collect(),
            seed,
        }
    }

    /// Adds base row `i` with raw outputs `a`, `b`, `ab`, `ba` (`ba` empty without second
    /// order).
    pub fn add(&mut self, i: u64, a: f64, b: f64, ab: &[f64], ba: &[f64]) {
        let last = self.levels.len() - 1;
        for (l, (m, mean, sums)) in self.levels.iter_mut().enumerate() {
            if i >= *m {
                continue;
            }
            let c = |v: &[f64]| v.iter().map(|x| x - *mean).collect::<Vec<f64>>();
            let (abc, bac) = (c(ab), c(ba));
            sums.add(1.0, a - *mean, b - *mean, &abc, &bac);
            if l == last {
                for (r, boot) in self.boot.iter_mut().enumerate() {
                    let w = poisson_weight(self.seed, i, r as u64);
                    if w > 0.0 {
                        boot.add(w, a - *mean, b - *mean, &abc, &bac);
                    }
                }
            }
        }
    }

    /// Point estimates per level (`None` where the output is constant on the level's rows),
    /// and the confidence half-widths (`S1`, `ST`, `S2`) of the last level for quantile `z`.
    pub fn finish(&self, z: f64) -> (Vec<(u64, Option<SobolIndices>)>, SobolIndices) {
        let points = self
            .levels
            .iter()
            .map(|(m, _, s)| (*m, s.indices()))
            .collect::<Vec<_>>();
        let boots: Vec<SobolIndices> = self.boot.iter().map(SobolSums::indices_or_zero).collect();
        let spread = |get: &dyn Fn(&SobolIndices) -> &Vec<f64>, len: usize| {
            (0..len)
                .map(|j| z * sd(&boots.iter().map(|b| get(b)[j]).collect::<Vec<_>>()))
                .collect::<Vec<f64>>()
        };
        let (d, d2) = (self.levels[0].2.d, self.levels[0].2.second.len());
        let conf = SobolIndices {
            s1: spread(&|b| &b.s1, d),
            st: spread(&|b| &b.st, d),
            s2: spread(&|b| &b.s2, d2),
        };
        (points, conf)
    }
}

/// Morris statistics of elementary effects `ee[t]` of one factor: `mu`, `mu_star`, `sigma`,
/// `mu_star_conf`. `sigma` and `mu_star_conf` are NaN with one trajectory (no spread is
/// defined; the bootstrap of one effect gave a half-width of rounding, 1.4e-14); the tables
/// write them as null.
pub fn morris_statistics(ee: &[f64], resamples: u64, z: f64, rng: &mut ChaCha8Rng) -> [f64; 4] {
    let r = ee.len() as f64;
    let mu = ee.iter().sum::<f64>() / r;
    let mu_star = ee.iter().map(|e| e.abs()).sum::<f64>() / r;
    let sigma = sd(ee);
    let n = ee.len() as u64;
    let boot: Vec<f64> = (0..resamples)
        .map(|_| {
            (0..n)
                .map(|_| ee[((u128::from(rng.next_u64()) * u128::from(n)) >> 64) as usize].abs())
                .sum::<f64>()
                / r
        })
        .collect();
    let conf = if n < 2 { f64::NAN } else { z * sd(&boot) };
    [mu, mu_star, sigma, conf]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::definition::sobol::Saltelli;
    use rand::SeedableRng;

    /// Ishigami's function (a = 7, b = 0.1) on `[-pi, pi]^3`.
    fn ishigami(x: [f64; 3]) -> f64 {
        x[0].sin() + 7.0 * x[1].sin().powi(2) + 0.1 * x[2].powi(4) * x[0].sin()
    }

    /// Analytic indices of Ishigami's function.
    const S1: [f64; 3] = [0.313_905_2, 0.442_411_1, 0.0];
    const ST: [f64; 3] = [0.557_588_9, 0.442_411_1, 0.243_683_7];
    const S13: f64 = ST[0] - S1[0];

    /// Runs Ishigami's function through the real Saltelli design and estimator.
    fn estimate(n: u64, resamples: u64) -> (SobolIndices, SobolIndices) {
        let design = Saltelli::new(n, 3, true, 11);
        let per = design.rows_per_base();
        let y: Vec<f64> = (0..design.len())
            .map(|row| {
                let x = [0, 1, 2].map(|k| {
                    -std::f64::consts::PI + 2.0 * std::f64::consts::PI * design.unit(k, row)
                });
                ishigami(x)
            })
            .collect();
        let mean = y.iter().sum::<f64>() / y.len() as f64;
        let mut e = SobolEstimator::new(3, true, &[(n, mean)], resamples, 3);
        for i in 0..n {
            let rows = &y[(i * per) as usize..((i + 1) * per) as usize];
            e.add(i, rows[0], rows[7], &rows[1..4], &rows[4..7]);
        }
        let (mut points, conf) = e.finish(normal_quantile(0.975));
        (
            points.pop().unwrap().1.expect("Ishigami's output varies"),
            conf,
        )
    }

    #[test]
    fn ishigami_indices_converge_to_the_analytic_values() {
        let error = |s: &SobolIndices| {
            let mut worst: f64 = 0.0;
            for j in 0..3 {
                worst = worst
                    .max((s.s1[j] - S1[j]).abs())
                    .max((s.st[j] - ST[j]).abs());
            }
            worst
                .max((s.s2[2] - S13).abs())
                .max(s.s2[1].abs())
                .max(s.s2[5].abs())
        };
        let (coarse, _) = estimate(64, 2);
        let (mid, _) = estimate(1024, 2);
        let (fine, conf) = estimate(16384, 100);
        let (e1, e2, e3) = (error(&coarse), error(&mid), error(&fine));
        assert!(e3 < 0.01, "n = 16384: worst error {e3}, {fine:?}");
        assert!(
            e3 < e2 && e2 < e1,
            "errors {e1} {e2} {e3} do not fall with n"
        );
        // The 95 % half-widths cover the analytic values and are small at this n.
        for j in 0..3 {
            assert!(
                (fine.s1[j] - S1[j]).abs() < 3.0 * conf.s1[j].max(1e-3),
                "S1 {j}"
            );
            assert!(conf.st[j] < 0.05 && conf.st[j] > 0.0, "{conf:?}");
        }
    }

    #[test]
    fn the_normal_quantile_is_right() {
        assert!((normal_quantile(0.975) - 1.959_963_984_540_054).abs() < 1e-8);
        assert!((normal_quantile(0.5)).abs() < 1e-12);
        assert!((normal_quantile(0.001) + 3.090_232_306_167_813_5).abs() < 1e-8);
    }

    #[test]
    fn morris_statistics_of_known_effects() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let [mu, mu_star, sigma, conf] =
            morris_statistics(&[1.0, -3.0, 2.0, 4.0], 200, 1.96, &mut rng);
        assert_eq!((mu, mu_star), (1.0, 2.5));
        assert!((sigma - (26.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert!(conf > 0.2 && conf < 2.5, "{conf}");
        let [_, _, _, zero] = morris_statistics(&[2.0, -2.0, 2.0], 50, 1.96, &mut rng);
        assert_eq!(zero, 0.0);
        // One trajectory: no spread, so neither sigma nor a half-width (it gave 1.4e-14).
        let [mu, _, sigma, conf] = morris_statistics(&[0.3], 50, 1.96, &mut rng);
        assert_eq!(mu, 0.3);
        assert!(sigma.is_nan() && conf.is_nan());
    }
}

//! Seeded random designs of a `sample` block: Latin hypercube (`lhs`) and independent uniform
//! points, with random access to any point.
//!
//! # The exact algorithm
//!
//! The points depend only on `seed`, `n`, `method` and, per dimension, its axis path and
//! `[lo, hi]`: not on the other dimensions, their order, the block or the thread count.
//!
//! For a dimension with axis path `p` (e.g. `"speed_kmh"`):
//!
//! 1. `m` = the first 8 bytes of SHA-256(`p` as UTF-8), read as a little-endian `u64`, shifted
//!    right by one bit. The dimension uses two ChaCha streams of the generator
//!    `ChaCha8Rng::seed_from_u64(seed)` (rand_chacha 0.9; `seed_from_u64` expands the seed
//!    with PCG32 as documented by rand_core): stream `2m` for its permutation and stream
//!    `2m + 1` for its offsets.
//! 2. Offset of point `i` (`0 <= i < n`): the `u64` made of words `2i` and `2i + 1` of the
//!    offset stream (what `next_u64` returns after `set_word_pos(2i)`), `x`, gives
//!    `u_i = (x >> 11) * 2^-53`, uniform in `[0, 1)`.
//! 3. `uniform`: value of point `i` is `lo + u_i (hi - lo)`.
//! 4. `lhs`: the permutation `perm` of `0 .. n` is made by Fisher-Yates on the permutation
//!    stream read from word 0 with `next_u64`: start from the identity, and for `i` from
//!    `n - 1` down to 1 swap `perm[i]` with `perm[j]`, `j = (next_u64() * (i + 1)) >> 64`
//!    (128-bit product). The value of point `i` is `lo + (perm[i] + u_i) / n (hi - lo)`, so
//!    each of the `n` strata `[lo + k (hi - lo) / n, lo + (k + 1) (hi - lo) / n)` holds
//!    exactly one point per dimension.
//!
//! Permutations are stored (`n` `u32` per dimension); offsets are recomputed on access.
//!
//! `sobol` and `morris` designs are those of [`crate::definition::sobol`] and [`crate::definition::morris`] over the
//! ranges in file order, scaled as `lo + u (hi - lo)`.

use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sha2::{Digest, Sha256};

use crate::definition::error::Problem;
use crate::definition::file::{SampleFile, SampleMethod};
use crate::definition::morris::Morris;
use crate::definition::sobol::Saltelli;

/// Most points one sample block may have (also the most runs of a study).
pub const MAX_SAMPLE_POINTS: u64 = crate::definition::spec::limits::MAX_RUNS;

/// One sampled dimension: its interval and random streams.
#[derive(Debug, Clone)]
pub(crate) struct Dimension {
    lo: f64,
    hi: f64,
    /// Generator positioned on the offset stream.
    offsets: ChaCha8Rng,
    /// Stratum of each point (LHS only).
    perm: Vec<u32>,
}

/// A sample design with random access to its points.
#[derive(Debug, Clone)]
pub(crate) struct Design {
    n: u64,
    method: SampleMethod,
    dims: Vec<Dimension>,
    structured: Structured,
}

/// The design of a sensitivity method, if the sample is one.
#[derive(Debug, Clone)]
pub(crate) enum Structured {
    /// `lhs` or `uniform`.
    Random,
    /// `sobol`.
    Sobol(Saltelli),
    /// `morris`.
    Morris(Morris),
    /// A `centered` block (not a `sample`, but a design of the same kind).
    Centered(crate::centered::Centered),
}

impl Structured {
    /// The design's name as the study file spells it: `random`, `sobol`, `morris`, `centered`.
    pub(crate) fn name(&self) -> &'static str {
        match self {
            Structured::Random => "random",
            Structured::Sobol(_) => "sobol",
            Structured::Morris(_) => "morris",
            Structured::Centered(_) => "centered",
        }
    }
}

/// The stream pair index `m` of an axis path (step 1 of the module doc).
fn stream_pair(path: &str) -> u64 {
    let digest = Sha256::digest(path.as_bytes());
    let mut first = [0u8; 8];
    first.copy_from_slice(&digest[..8]);
    u64::from_le_bytes(first) >> 1
}

/// The Fisher-Yates permutation of `0 .. n` (step 4 of the module doc).
fn permutation(rng: &mut ChaCha8Rng, n: u64) -> Vec<u32> {
    let mut perm: Vec<u32> = (0..n).map(|i| i as u32).collect();
    for i in (1..n as usize).rev() {
        let j = ((u128::from(rng.next_u64()) * (i as u128 + 1)) >> 64) as usize;
        perm.swap(i, j);
    }
    perm
}

/// Checks the keys and sizes of a `sample` block for its method; `with_axes` says whether the
/// block also has a grid or a zip. The error names the key below `sample` (`.n`, `""`, ...).
pub(crate) fn check(s: &SampleFile, with_axes: bool) -> Result<(), (String, Problem)> {
    let method = s.method.as_str();
    let (allowed, needed): (&'static str, &[&'static str]) = match s.method {
        SampleMethod::Lhs | SampleMethod::Uniform => ("n, method, seed, ranges", &["n"]),
        SampleMethod::Sobol => ("n, method, seed, second_order, ranges", &["n"]),
        SampleMethod::Morris => (
            "trajectories, levels, method, seed, ranges",
            &["trajectories", "levels"],
        ),
    };
    let given = [
        ("n", s.n.is_some()),
        ("second_order", s.second_order.is_some()),
        ("trajectories", s.trajectories.is_some()),
        ("levels", s.levels.is_some()),
    ];
    for (key, is_given) in given {
        if is_given && !allowed.split(", ").any(|a| a == key) {
            let problem = Problem::NotForMethod {
                key,
                method,
                allowed,
            };
            return Err((format!(".{key}"), problem));
        }
    }
    for &key in needed {
        if !given.iter().any(|&(k, g)| k == key && g) {
            return Err((String::new(), Problem::MissingSampleKey { method, key }));
        }
    }
    // The limit of every seed of a study (`road.seed`): a seed stays the same integer in
    // every reader of the stored study document, JSON parsers that read numbers as doubles too.
    if s.seed > crate::definition::spec::MAX_SEED as u64 {
        let problem = Problem::WholeOutOfRange {
            value: s.seed,
            expected: "a whole number from 0 to 2^53 (9007199254740992)",
        };
        return Err((".seed".into(), problem));
    }
    let structured = matches!(s.method, SampleMethod::Sobol | SampleMethod::Morris);
    if structured && with_axes {
        return Err((String::new(), Problem::DesignNotAlone { method }));
    }
    let d = s.ranges.0.len() as u64;
    let (key, count, rows) = match s.method {
        SampleMethod::Lhs | SampleMethod::Uniform => (".n", s.n.unwrap_or(0), s.n.unwrap_or(0)),
        SampleMethod::Sobol => {
            let n = s.n.unwrap_or(0);
            let per = if s.second_order == Some(true) {
                2 * d + 2
            } else {
                d + 2
            };
            if d as usize > crate::definition::sobol::MAX_PARAMETERS {
                let problem = Problem::TooManyParameters {
                    count: d as usize,
                    max: crate::definition::sobol::MAX_PARAMETERS,
                };
                return Err((".ranges".into(), problem));
            }
            (".n", n, n.saturating_mul(per))
        }
        SampleMethod::Morris => {
            let levels = s.levels.unwrap_or(0);
            if levels < 2 || levels % 2 == 1 {
                return Err((".levels".into(), Problem::BadLevels { levels }));
            }
            let r = s.trajectories.unwrap_or(0);
            (".trajectories", r, r.saturating_mul(d + 1))
        }
    };
    if count == 0 {
        let what = match s.method {
            SampleMethod::Morris => "trajectories >= 1",
            _ => "n >= 1 points",
        };
        return Err((key.into(), Problem::ZeroSample { what }));
    }
    if rows > MAX_SAMPLE_POINTS {
        let problem = Problem::TooManyValues {
            count: rows,
            max: MAX_SAMPLE_POINTS,
        };
        return Err((key.into(), problem));
    }
    Ok(())
}

impl Design {
    /// The design of `n` points over `(path, [lo, hi])` dimensions. `n` must be in
    /// `1 ..= MAX_SAMPLE_POINTS` (checked by the caller).
    pub(crate) fn new(n: u64, method: SampleMethod, seed: u64, dims: &[(&str, [f64; 2])]) -> Self {
        debug_assert!((1..=MAX_SAMPLE_POINTS).contains(&n));
        let base = ChaCha8Rng::seed_from_u64(seed);
        let dims = dims
            .iter()
            .map(|&(path, [lo, hi])| {
                let m = stream_pair(path);
                let perm = match method {
                    SampleMethod::Lhs => {
                        let mut rng = base.clone();
                        rng.set_stream(2 * m);
                        rng.set_word_pos(0);
                        permutation(&mut rng, n)
                    }
                    _ => Vec::new(),
                };
                let mut offsets = base.clone();
                offsets.set_stream(2 * m + 1);
                Dimension {
                    lo,
                    hi,
                    offsets,
                    perm,
                }
            })
            .collect();
        Self {
            n,
            method,
            dims,
            structured: Structured::Random,
        }
    }

    /// A sensitivity design over `(path, [lo, hi])` dimensions (checked by the caller).
    pub(crate) fn structured(structured: Structured, dims: &[(&str, [f64; 2])]) -> Self {
        let (n, method) = match &structured {
            Structured::Random => unreachable!("random designs are made by `Design::new`"),
            Structured::Sobol(s) => (s.len(), SampleMethod::Sobol),
            Structured::Morris(m) => (m.len(), SampleMethod::Morris),
            Structured::Centered(c) => (c.len(), SampleMethod::Uniform),
        };
        let mut design = Design::new(1, SampleMethod::Uniform, 0, dims);
        design.n = n;
        design.method = method;
        design.structured = structured;
        design
    }

    /// The design of a checked `sample` block (see [`check`]) over its ranges.
    pub(crate) fn of(s: &SampleFile, dims: &[(&str, [f64; 2])]) -> Self {
        match s.method {
            SampleMethod::Lhs | SampleMethod::Uniform => {
                Design::new(s.n.expect("checked"), s.method, s.seed, dims)
            }
            SampleMethod::Sobol => Design::structured(
                Structured::Sobol(Saltelli::new(
                    s.n.expect("checked"),
                    dims.len(),
                    s.second_order.unwrap_or(false),
                    s.seed,
                )),
                dims,
            ),
            SampleMethod::Morris => Design::structured(
                Structured::Morris(Morris::new(
                    s.trajectories.expect("checked"),
                    dims.len(),
                    s.levels.expect("checked"),
                    s.seed,
                )),
                dims,
            ),
        }
    }

    /// The sensitivity design, if any.
    pub(crate) fn kind(&self) -> &Structured {
        &self.structured
    }

    /// Number of points.
    pub(crate) fn len(&self) -> u64 {
        self.n
    }

    /// Value of dimension `k` at point `i < n` (steps 2 to 4 of the module doc).
    pub(crate) fn value(&self, k: usize, i: u64) -> f64 {
        let d = &self.dims[k];
        match &self.structured {
            Structured::Random => {}
            Structured::Sobol(s) => return d.lo + s.unit(k, i) * (d.hi - d.lo),
            Structured::Morris(m) => return d.lo + m.unit(k, i) * (d.hi - d.lo),
            Structured::Centered(c) => return c.value(k, i),
        }
        let mut rng = d.offsets.clone();
        rng.set_word_pos(2 * u128::from(i));
        let u = (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
        let t = match self.method {
            SampleMethod::Uniform => u,
            SampleMethod::Lhs => (f64::from(d.perm[i as usize]) + u) / self.n as f64,
            SampleMethod::Sobol | SampleMethod::Morris => unreachable!("structured above"),
        };
        d.lo + t * (d.hi - d.lo)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn points(d: &Design, k: usize) -> Vec<f64> {
        (0..d.len()).map(|i| d.value(k, i)).collect()
    }

    #[test]
    fn an_empty_sample_names_the_key_it_lacks() {
        let check_of = |json: &str| {
            let s: SampleFile = serde_json::from_str(json).unwrap();
            let (key, problem) = check(&s, false).unwrap_err();
            format!("{key}: {problem}")
        };
        assert_eq!(
            check_of(
                r#"{"method": "morris", "trajectories": 0, "levels": 4, "seed": 1, "ranges": {"speed_kmh": [20, 80]}}"#
            ),
            ".trajectories: a sample needs trajectories >= 1, got 0: give at least 1"
        );
        assert_eq!(
            check_of(r#"{"method": "lhs", "n": 0, "seed": 1, "ranges": {"speed_kmh": [20, 80]}}"#),
            ".n: a sample needs n >= 1 points, got 0: give at least 1"
        );
        // Reported: seeds past 2^53 were taken here (the README's limit, refused for
        // `road.seed`); 2^53 itself is the largest.
        for seed in ["9007199254740993", "18446744073709551615"] {
            assert_eq!(
                check_of(&format!(
                    r#"{{"method": "lhs", "n": 4, "seed": {seed}, "ranges": {{"speed_kmh": [20, 80]}}}}"#
                )),
                format!(
                    ".seed: {seed} is out of range: expected a whole number from 0 to 2^53 (9007199254740992)"
                )
            );
        }
        let s: SampleFile = serde_json::from_str(
            r#"{"method": "sobol", "n": 4, "seed": 9007199254740992, "ranges": {"speed_kmh": [20, 80]}}"#,
        )
        .unwrap();
        assert!(check(&s, false).is_ok());
    }

    #[test]
    fn lhs_hits_every_stratum_once_per_dimension() {
        let n = 257;
        let d = Design::new(
            n,
            SampleMethod::Lhs,
            7,
            &[
                ("speed_kmh", [20.0, 100.0]),
                ("road.amplitude_m", [-0.1, 0.1]),
            ],
        );
        for (k, (lo, hi)) in [(0, (20.0, 100.0)), (1, (-0.1, 0.1))] {
            let mut hits = vec![0u32; n as usize];
            for v in points(&d, k) {
                assert!((lo..hi).contains(&v), "{v} outside [{lo}, {hi})");
                let stratum = ((v - lo) / (hi - lo) * n as f64).floor() as usize;
                hits[stratum] += 1;
            }
            assert!(hits.iter().all(|&h| h == 1), "dimension {k}: {hits:?}");
        }
    }

    #[test]
    fn the_same_seed_gives_the_same_points_whatever_else_changes() {
        let a = Design::new(
            50,
            SampleMethod::Lhs,
            42,
            &[("speed_kmh", [20.0, 100.0]), ("vehicle.k_tf", [1e5, 4e5])],
        );
        let b = Design::new(
            50,
            SampleMethod::Lhs,
            42,
            &[
                ("vehicle.k_tf", [1e5, 4e5]),
                ("t_max_s", [1.0, 2.0]),
                ("speed_kmh", [20.0, 100.0]),
            ],
        );
        assert_eq!(points(&a, 0), points(&b, 2));
        assert_eq!(points(&a, 1), points(&b, 0));
        let c = Design::new(50, SampleMethod::Lhs, 43, &[("speed_kmh", [20.0, 100.0])]);
        assert_ne!(points(&a, 0), points(&c, 0));
        // Pinned values: a change of algorithm or of a dependency's stream shows up here.
        let u = Design::new(3, SampleMethod::Uniform, 7, &[("speed_kmh", [0.0, 1.0])]);
        assert_eq!(
            points(&u, 0),
            [0.9033037212983586, 0.35438606470429934, 0.5834433124174857]
        );
        let l = Design::new(4, SampleMethod::Lhs, 7, &[("speed_kmh", [0.0, 1.0])]);
        assert_eq!(
            points(&l, 0),
            [
                0.9758259303245896,
                0.5885965161760749,
                0.3958608281043714,
                0.12345605185654629
            ]
        );
    }

    #[test]
    fn random_access_matches_sequential_generation() {
        let d = Design::new(10, SampleMethod::Uniform, 1, &[("speed_kmh", [0.0, 1.0])]);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        rng.set_stream(2 * stream_pair("speed_kmh") + 1);
        for i in 0..10 {
            let u = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
            assert_eq!(d.value(0, i), u);
        }
    }

    #[test]
    fn uniform_points_are_spread_over_the_range() {
        let d = Design::new(4000, SampleMethod::Uniform, 3, &[("t_max_s", [1.0, 3.0])]);
        let v = points(&d, 0);
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        assert!((mean - 2.0).abs() < 0.05, "{mean}");
        assert!(v.iter().all(|x| (1.0..3.0).contains(x)));
    }

    #[test]
    fn sensitivity_samples_take_their_own_keys() {
        let msg = |json: &str, axes: bool| {
            let s: SampleFile = serde_json::from_str(json).unwrap();
            check(&s, axes).map_err(|(k, p)| format!("{k}: {p}"))
        };
        let r = r#""ranges": {"speed_kmh": [20, 100], "t_max_s": [1, 2]}"#;
        assert!(
            msg(
                &format!(r#"{{"method": "sobol", "n": 8, "seed": 1, {r}}}"#),
                false
            )
            .is_ok()
        );
        let m = msg(
            &format!(r#"{{"method": "sobol", "n": 8, "seed": 1, {r}}}"#),
            true,
        );
        assert!(m.unwrap_err().contains("move `grid` and `zip`"));
        let m = msg(
            &format!(r#"{{"method": "morris", "n": 8, "seed": 1, {r}}}"#),
            false,
        );
        assert!(
            m.unwrap_err()
                .starts_with(".n: `n` is not a setting of a `morris` sample")
        );
        let m = msg(
            &format!(r#"{{"method": "morris", "trajectories": 4, "levels": 3, "seed": 1, {r}}}"#),
            false,
        );
        assert!(m.unwrap_err().contains("levels must be even"));
        let m = msg(
            &format!(r#"{{"method": "morris", "levels": 4, "seed": 1, {r}}}"#),
            false,
        );
        assert!(
            m.unwrap_err()
                .contains("a `morris` sample needs `trajectories`")
        );
        let m = msg(
            &format!(r#"{{"method": "lhs", "n": 8, "second_order": true, "seed": 1, {r}}}"#),
            false,
        );
        assert!(
            m.unwrap_err()
                .contains("`second_order` is not a setting of a `lhs` sample")
        );
        // Run counts: n (2D + 2) and r (D + 1).
        let s: SampleFile = serde_json::from_str(&format!(
            r#"{{"method": "sobol", "n": 8, "second_order": true, "seed": 1, {r}}}"#
        ))
        .unwrap();
        let dims = [("speed_kmh", [20.0, 100.0]), ("t_max_s", [1.0, 2.0])];
        let d = Design::of(&s, &dims);
        assert_eq!(d.len(), 8 * 6);
        assert!((0..d.len()).all(|i| (20.0..100.0).contains(&d.value(0, i))));
        let s: SampleFile = serde_json::from_str(&format!(
            r#"{{"method": "morris", "trajectories": 5, "levels": 4, "seed": 1, {r}}}"#
        ))
        .unwrap();
        let d = Design::of(&s, &dims);
        assert_eq!(d.len(), 15);
        // Morris values sit on the 4-level grid of each range.
        for i in 0..15 {
            let level = (d.value(1, i) - 1.0) * 3.0;
            assert!((level - level.round()).abs() < 1e-9, "{level}");
        }
    }
}

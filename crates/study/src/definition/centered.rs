//! Centered parameter studies (Dakota's `centered_parameter_study`): one parameter at a time
//! around a centre, and the local slopes that `ridesweep analyze` reports (computed here from
//! the outputs; reading the summary and writing `centered.parquet` is `analyze`'s).
//!
//! # The block and its runs
//!
//! `{"centered": {"center": {"speed_kmh": 60, "vehicle.k_tf": 246000}, "steps": 3,
//! "step_fraction": 0.1}}` has `D` parameters `x_j` with centres `c_j` and steps
//! `h_j = step_fraction · |c_j|` (in the parameter's own unit). Its `1 + 2 · steps · D` runs
//! are, in `run_id` order:
//!
//! - local run 0: the centre (every parameter at `c_j`);
//! - then for each parameter `j` in file order, `2 · steps` runs in increasing value of `x_j`:
//!   `c_j - steps·h_j, ..., c_j - h_j, c_j + h_j, ..., c_j + steps·h_j`, the other parameters at
//!   their centres. Local run `1 + 2·steps·j + m` (`0 <= m < 2·steps`) sets
//!   `x_j = c_j + k·h_j` with `k = m - steps` for `m < steps` and `k = m - steps + 1` otherwise.
//!
//! A zero centre has no relative step and is refused (give a centre away from zero, or sweep
//! the parameter with a `grid`). A centered block is the whole block (no `grid`, `zip` or
//! `sample` beside it).
//!
//! # The slopes
//!
//! With `y_0` the output at the centre and `y_{±k}` at `c_j ± k·h_j`: `slope = (y_{+1} -
//! y_{-1}) / (2 h_j)` (central difference, exact for a quadratic), `slope_minus = (y_0 -
//! y_{-1}) / h_j`, `slope_plus = (y_{+1} - y_0) / h_j` (one-sided), `slope_per_unit_fraction =
//! slope · c_j` (the change of `y` per unit relative change of `x_j`) and `elasticity =
//! slope · c_j / y_0` (null when `y_0 = 0`), the percent change of `y` per percent of `x_j`.

use schemars::JsonSchema;
use serde::Deserialize;

use crate::definition::error::Problem;
use crate::definition::file::AxisMap;

/// Most steps on each side of the centre.
pub const MAX_STEPS: u64 = 1000;

/// `centered`: a centre, the steps on each side and the step as a fraction of the centre.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CenteredFile {
    /// Axis path mapped to its centre value (not zero), in the order the parameters are varied.
    pub center: AxisMap<f64>,
    /// Steps on each side of the centre, `1 ..= 1000`.
    pub steps: u64,
    /// Step as a fraction of `|center|`, in `(0, 1]`.
    pub step_fraction: f64,
}

/// A checked centered design: centres, steps and step sizes.
#[derive(Debug, Clone, PartialEq)]
pub struct Centered {
    centers: Vec<f64>,
    steps: u64,
    /// `h_j` in the parameter's unit.
    h: Vec<f64>,
}

/// Checks a `centered` block; the error names the key below `centered` (`.steps`, ...).
pub(crate) fn check(c: &CenteredFile) -> Result<(), (String, Problem)> {
    if c.center.0.is_empty() {
        return Err((".center".into(), Problem::NoCenter));
    }
    if !(1..=MAX_STEPS).contains(&c.steps) {
        return Err((
            ".steps".into(),
            Problem::BadCenteredSteps {
                steps: c.steps,
                max: MAX_STEPS,
            },
        ));
    }
    if !(c.step_fraction > 0.0 && c.step_fraction <= 1.0) {
        return Err((
            ".step_fraction".into(),
            Problem::BadStepFraction {
                fraction: c.step_fraction,
            },
        ));
    }
    for (path, v) in &c.center.0 {
        if !v.is_finite() || *v == 0.0 {
            return Err((
                format!(".center.{path}"),
                Problem::ZeroCenter {
                    axis: path.clone(),
                    value: *v,
                },
            ));
        }
    }
    // Every value of the design, as `Centered::value` computes it, must lie the step it
    // stands for from the centre: a step below the rounding of the centre gives equal values
    // (a slope of 0) or steps that are mostly rounding.
    for (path, v) in &c.center.0 {
        let v = *v;
        let h = c.step_fraction * v.abs();
        let steps = c.steps as i64;
        let exact = (-steps..=steps).filter(|&k| k != 0).all(|k| {
            let step = k as f64 * h;
            let realised = (v + step) - v;
            step != 0.0 && (realised - step).abs() <= STEP_TOLERANCE * step.abs()
        });
        if !exact {
            return Err((
                ".step_fraction".into(),
                Problem::StepBelowRounding {
                    axis: path.clone(),
                    center: v,
                    fraction: c.step_fraction,
                },
            ));
        }
    }
    Ok(())
}

/// Largest relative difference between a step of a centered design and the step its values
/// realise after rounding (`(c + k h) - c` against `k h`).
const STEP_TOLERANCE: f64 = 1e-6;

impl Centered {
    /// The design of a checked block (see [`check`]).
    pub fn of(c: &CenteredFile) -> Self {
        let centers: Vec<f64> = c.center.0.iter().map(|(_, v)| *v).collect();
        let h = centers.iter().map(|v| c.step_fraction * v.abs()).collect();
        Self {
            centers,
            steps: c.steps,
            h,
        }
    }

    /// Number of runs, `1 + 2 · steps · D`.
    pub fn len(&self) -> u64 {
        1 + 2 * self.steps * self.centers.len() as u64
    }

    /// Whether the design has no runs (never: the centre is always run).
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Number of parameters `D`.
    pub fn parameters(&self) -> usize {
        self.centers.len()
    }

    /// Steps on each side.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Centre of parameter `j`.
    pub fn center(&self, j: usize) -> f64 {
        self.centers[j]
    }

    /// Step `h_j` of parameter `j`.
    pub fn step(&self, j: usize) -> f64 {
        self.h[j]
    }

    /// Which parameter local run `i` moves and by how many steps `k` (`None` at the centre).
    pub fn row(&self, i: u64) -> Option<(usize, i64)> {
        if i == 0 {
            return None;
        }
        let per = 2 * self.steps;
        let j = ((i - 1) / per) as usize;
        let m = ((i - 1) % per) as i64;
        let s = self.steps as i64;
        Some((j, if m < s { m - s } else { m - s + 1 }))
    }

    /// Local run of parameter `j` at `k` steps (`k != 0`, `|k| <= steps`).
    pub fn index(&self, j: usize, k: i64) -> u64 {
        let s = self.steps as i64;
        let m = if k < 0 { k + s } else { k + s - 1 };
        1 + 2 * self.steps * j as u64 + m as u64
    }

    /// Value of parameter `k` at local run `i`.
    pub fn value(&self, k: usize, i: u64) -> f64 {
        match self.row(i) {
            Some((j, steps)) if j == k => self.centers[k] + steps as f64 * self.h[k],
            _ => self.centers[k],
        }
    }

    /// The slopes of one output from its values `y` at every local run.
    pub fn slopes(&self, y: &[f64]) -> Vec<Slopes> {
        let y0 = y[0];
        (0..self.parameters())
            .map(|j| {
                let h = self.h[j];
                let (lo, hi) = (y[self.index(j, -1) as usize], y[self.index(j, 1) as usize]);
                let slope = (hi - lo) / (2.0 * h);
                let c = self.centers[j];
                Slopes {
                    slope,
                    slope_minus: (y0 - lo) / h,
                    slope_plus: (hi - y0) / h,
                    slope_per_unit_fraction: slope * c,
                    elasticity: (y0 != 0.0).then(|| slope * c / y0),
                    y_center: y0,
                }
            })
            .collect()
    }
}

/// The local slopes of one output with respect to one parameter (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slopes {
    /// Central difference at one step, per unit of the parameter.
    pub slope: f64,
    /// One-sided difference below the centre.
    pub slope_minus: f64,
    /// One-sided difference above the centre.
    pub slope_plus: f64,
    /// `slope · center`.
    pub slope_per_unit_fraction: f64,
    /// `slope · center / y(center)`, `None` when `y(center) = 0`.
    pub elasticity: Option<f64>,
    /// The output at the centre.
    pub y_center: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn block(json: &str) -> CenteredFile {
        serde_json::from_str(json).unwrap()
    }

    #[test]
    fn the_runs_are_the_centre_then_each_parameter_in_increasing_order() {
        let c = Centered::of(&block(
            r#"{"center": {"speed_kmh": 60, "vehicle.k_tf": -200}, "steps": 2, "step_fraction": 0.1}"#,
        ));
        assert_eq!(c.len(), 1 + 2 * 2 * 2);
        let rows: Vec<[f64; 2]> = (0..c.len())
            .map(|i| [c.value(0, i), c.value(1, i)])
            .collect();
        let expected = [
            [60.0, -200.0],
            [48.0, -200.0],
            [54.0, -200.0],
            [66.0, -200.0],
            [72.0, -200.0],
            [60.0, -240.0],
            [60.0, -220.0],
            [60.0, -180.0],
            [60.0, -160.0],
        ];
        for (got, want) in rows.iter().zip(&expected) {
            assert!((got[0] - want[0]).abs() < 1e-9 && (got[1] - want[1]).abs() < 1e-9);
        }
        for i in 1..c.len() {
            let (j, k) = c.row(i).unwrap();
            assert_eq!(c.index(j, k), i);
        }
    }

    #[test]
    fn a_linear_function_gives_its_exact_slopes() {
        // y = 3 + 2 x0 - 0.5 x1 + 1e-4 x2 through the real design.
        let c = Centered::of(&block(
            r#"{"center": {"a": 60, "b": -8, "c": 246000}, "steps": 3, "step_fraction": 0.05}"#,
        ));
        let b = [2.0, -0.5, 1e-4];
        let f = |i: u64| 3.0 + (0..3).map(|k| b[k] * c.value(k, i)).sum::<f64>();
        let y: Vec<f64> = (0..c.len()).map(f).collect();
        let y0 = 3.0 + 2.0 * 60.0 + 4.0 + 24.6;
        for (j, s) in c.slopes(&y).iter().enumerate() {
            for got in [s.slope, s.slope_minus, s.slope_plus] {
                assert!(
                    (got - b[j]).abs() < 1e-9 * b[j].abs().max(1.0),
                    "{j}: {s:?}"
                );
            }
            let center = [60.0, -8.0, 246000.0][j];
            assert!((s.slope_per_unit_fraction - b[j] * center).abs() < 1e-6);
            assert!((s.elasticity.unwrap() - b[j] * center / y0).abs() < 1e-9);
        }
    }

    #[test]
    fn central_and_one_sided_slopes_differ_on_a_curve() {
        // y = x^2 at x = 10, h = 1: central 20, one-sided 19 and 21.
        let c = Centered::of(&block(
            r#"{"center": {"a": 10}, "steps": 1, "step_fraction": 0.1}"#,
        ));
        let y: Vec<f64> = (0..c.len()).map(|i| c.value(0, i).powi(2)).collect();
        let s = c.slopes(&y)[0];
        assert!((s.slope - 20.0).abs() < 1e-9);
        assert!((s.slope_minus - 19.0).abs() < 1e-9);
        assert!((s.slope_plus - 21.0).abs() < 1e-9);
        assert!((s.elasticity.unwrap() - 2.0).abs() < 1e-9);
    }

    #[test]
    fn bad_blocks_are_refused() {
        let msg = |json: &str| {
            check(&block(json))
                .map_err(|(k, p)| format!("{k}: {p}"))
                .unwrap_err()
        };
        let m = msg(r#"{"center": {"a": 0}, "steps": 1, "step_fraction": 0.1}"#);
        assert!(m.starts_with(".center.a: "), "{m}");
        assert!(m.contains("zero"), "{m}");
        let m = msg(r#"{"center": {"a": 1}, "steps": 0, "step_fraction": 0.1}"#);
        assert!(m.starts_with(".steps: "), "{m}");
        let m = msg(r#"{"center": {"a": 1}, "steps": 2, "step_fraction": 0}"#);
        assert!(m.starts_with(".step_fraction: "), "{m}");
        let m = msg(r#"{"center": {}, "steps": 2, "step_fraction": 0.1}"#);
        assert!(m.starts_with(".center: "), "{m}");
        // Steps below the rounding of the centre: equal values, or steps of a few ulps.
        for fraction in ["1e-320", "1e-17", "1e-14"] {
            let m = msg(&format!(
                r#"{{"center": {{"a": 0.05}}, "steps": 2, "step_fraction": {fraction}}}"#
            ));
            assert!(m.starts_with(".step_fraction: centre 0.05 of `a`"), "{m}");
        }
        // A large centre with many steps: the far values are rounded more coarsely.
        assert!(
            check(&block(
                r#"{"center": {"a": 1}, "steps": 1000, "step_fraction": 1e-9}"#
            ))
            .is_ok()
        );
    }
}

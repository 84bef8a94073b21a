//! Solver settings (method, contact model, step refinement, optional outputs) and the input of
//! one run.

use crate::error::SolveError;
use crate::ride::RideSettings;
use crate::road::Road;

use super::taylor::MAX_NODES;

/// Default step of the exponential integrator [s].
pub const DEFAULT_STEP_S: f64 = 0.008;
/// Default number of road interpolation nodes per step.
pub const DEFAULT_NODES: usize = 5;

/// Shortest step [s] a setting may ask for (`step_s`, `dt_s`): 1 µs, some 1600 times below
/// the fastest time constant of a truck's tyre damper; shorter steps only cost time.
pub const MIN_STEP_S: f64 = 1e-6;

/// Longest step [s] a setting may ask for.
pub const MAX_STEP_S: f64 = 0.01;

/// Integration method.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Method {
    /// Exact-propagation exponential integrator with located events (the default).
    Exponential {
        /// Step length `h` [s], at most 10 ms.
        step_s: f64,
        /// Road interpolation nodes per step, 2 to 8 (error `O(h^nodes)`).
        nodes: usize,
    },
    /// Baseline in the spirit of the source: classical RK4 at a fixed step, contact states
    /// frozen during a step and updated after it, no stops at road kinks, switch times
    /// interpolated linearly between steps.
    FixedStepRk4 {
        /// Step [s].
        dt_s: f64,
    },
}

/// How the tyre meets the road.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContactModel {
    /// The tyre can push but not pull: `R_Dj = max(0, Rbar_j)` (MODEL.md, the default).
    Unilateral,
    /// The classic always-in-contact linear model: `R_Dj = Rbar_j`, the tyre may pull.
    /// `T_LC` still reports the time during which `Rbar_j < 0`.
    Always,
}

/// Solver settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// The integration method.
    pub method: Method,
    /// Contact model.
    pub contact: ContactModel,
    /// Minimum steps per shortest road wavelength (exponential method): the step is halved
    /// from `step_s` until `step <= λ_min / (V · points_per_wavelength)`.
    pub points_per_wavelength: f64,
    /// Upper limit on contact events in any window of `EVENT_WINDOW_S` (1 s) of simulated
    /// time (guards against chattering; a long run on a rough road switches often but at a
    /// bounded rate).
    pub max_events: usize,
    /// Compute the energy audit (slower; for checks).
    pub energy_audit: bool,
    /// Record a time series sampled at this step [s] (exponential method only).
    pub series_dt_s: Option<f64>,
    /// Compute the ride metrics (ISO 2631-1 `Wk`, VDV, crest factor, steady state) with these
    /// settings (exponential method only); `None` leaves them out.
    pub ride: Option<RideSettings>,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            method: Method::Exponential {
                step_s: DEFAULT_STEP_S,
                nodes: DEFAULT_NODES,
            },
            contact: ContactModel::Unilateral,
            points_per_wavelength: 16.0,
            max_events: 100_000,
            energy_audit: false,
            series_dt_s: None,
            ride: None,
        }
    }
}

impl Settings {
    /// Exponential integrator with step `step_s` and `nodes` interpolation nodes.
    pub fn exponential(step_s: f64, nodes: usize) -> Self {
        Self {
            method: Method::Exponential { step_s, nodes },
            ..Self::default()
        }
    }

    /// Fixed-step RK4 baseline.
    pub fn fixed_step(dt_s: f64) -> Self {
        Self {
            method: Method::FixedStepRk4 { dt_s },
            ..Self::default()
        }
    }

    pub(crate) fn validate(&self) -> Result<(), SolveError> {
        use crate::error::ParamError::Setting;
        match self.method {
            Method::Exponential { step_s, nodes } => {
                if !(MIN_STEP_S..=MAX_STEP_S).contains(&step_s) {
                    return Err(Setting {
                        name: "step_s",
                        value: step_s,
                        expected: "a step from 1e-6 to 0.01 s",
                    }
                    .into());
                }
                if !(2..=MAX_NODES).contains(&nodes) {
                    return Err(Setting {
                        name: "nodes",
                        value: nodes as f64,
                        expected: "2 to 8 interpolation nodes",
                    }
                    .into());
                }
            }
            Method::FixedStepRk4 { dt_s } => {
                if !(MIN_STEP_S..=MAX_STEP_S).contains(&dt_s) {
                    return Err(Setting {
                        name: "dt_s",
                        value: dt_s,
                        expected: "a step from 1e-6 to 0.01 s",
                    }
                    .into());
                }
            }
        }
        if let Some(dt) = self.series_dt_s
            && !(dt.is_finite() && dt > 0.0)
        {
            return Err(Setting {
                name: "sample_dt_s",
                value: dt,
                expected: "a positive sampling step in seconds",
            }
            .into());
        }
        Ok(())
    }
}

/// What to simulate: a road driven at constant speed for `t_max`.
#[derive(Debug, Clone, Copy)]
pub struct RunInput<'a> {
    /// The road, both tracks.
    pub road: &'a Road,
    /// Vehicle speed `V` [m/s], positive.
    pub speed_m_s: f64,
    /// End of the simulation `t_max` [s], positive.
    pub t_max_s: f64,
}

//! The solver of one run: [`Solver`] with its [`Settings`] and [`RunInput`].
//!
//! The files below follow one direction, from the methods down to what they share:
//! `exponential` (the run loop of the default method) and `baseline` (fixed-step RK4) use
//! `recorder` (the metrics of a run), `series` and `taylor` (dense output), `evaluate` (road
//! inputs), `propagator`, `stops`, `hermite`, `plant` (the vehicle's systems and the state at
//! a point) and `settings`; this file holds the public API and dispatches to the methods.

use std::sync::Arc;
use std::sync::atomic::AtomicUsize;

use faer::Mat;

use crate::error::SolveError;
use crate::linalg;
use crate::metrics::RunResult;
use crate::model::{ContactState, LinearSystem, NX};
use crate::ride::RideSettings;
use crate::vehicle::Vehicle;

mod baseline;
mod chatter;
mod evaluate;
mod exponential;
mod free;
mod hermite;
mod plant;
mod propagator;
mod recorder;
pub mod series;
mod settings;
mod stops;
mod taylor;

pub use chatter::EVENT_WINDOW_S;
pub use series::TimeSeries;
pub use settings::{
    ContactModel, DEFAULT_NODES, DEFAULT_STEP_S, MAX_STEP_S, MIN_STEP_S, Method, RunInput, Settings,
};

use exponential::Parts;
use free::FreeSlot;
use plant::Plant;
use propagator::{Propagators, lobatto_nodes};
use taylor::MAX_NODES;

/// The solver for one vehicle: holds the per-contact-state propagators. Create one per
/// thread and reuse it for many runs; results do not depend on what it computed before.
pub struct Solver {
    plant: Plant,
    settings: Settings,
    /// Propagators per step length and contact state, built on first use.
    props: Propagators,
    /// Whether the AVX2 build of the integrator may be used.
    allow_simd: bool,
    /// The modes of the free response, for jumps over level stretches.
    free: FreeSlot,
    /// Whether runs may jump over level stretches (`solver/free.rs`).
    allow_free: bool,
    /// Largest `|λ|` of the in-contact state matrix [1/s]; bounds the step of the Taylor
    /// dense output.
    spectral_radius_per_s: f64,
    /// The stop flag of [`Solver::set_stop`].
    stop: Option<Arc<AtomicUsize>>,
}

impl Solver {
    /// Prepares a solver for `vehicle` (validated) with `settings`.
    pub fn new(vehicle: &Vehicle, settings: Settings) -> Result<Self, SolveError> {
        vehicle.validate()?;
        settings.validate()?;
        let nodes = match settings.method {
            Method::Exponential { nodes, .. } => nodes,
            Method::FixedStepRk4 { .. } => 2,
        };
        let th = lobatto_nodes(nodes);
        let mut theta = [0.0; MAX_NODES];
        theta[..nodes].copy_from_slice(&th);
        let vand = Mat::from_fn(nodes, nodes, |i, k| th[i].powi(k as i32));
        let mut vinv = [[0.0; MAX_NODES]; MAX_NODES];
        for i in 0..nodes {
            let e: Vec<f64> = (0..nodes).map(|r| if r == i { 1.0 } else { 0.0 }).collect();
            let col = linalg::solve(&vand, &e);
            for k in 0..nodes {
                vinv[k][i] = col[k];
            }
        }
        let in_contact = LinearSystem::new(vehicle, ContactState::ALL);
        let a = Mat::from_fn(NX, NX, |i, j| in_contact.a[i][j]);
        let spectral_radius_per_s = a
            .eigenvalues()
            .map_err(|_| SolveError::Setup {
                state: ContactState::ALL.0,
                reason: "the eigenvalues of the state matrix did not converge",
            })?
            .iter()
            .map(|l| (l.re * l.re + l.im * l.im).sqrt())
            .fold(0.0, f64::max);
        Ok(Self {
            plant: Plant::new(vehicle),
            spectral_radius_per_s,
            settings,
            props: Propagators::new(theta, vinv),
            allow_simd: true,
            free: FreeSlot::default(),
            allow_free: true,
            stop: None,
        })
    }

    /// The vehicle this solver was prepared for.
    pub fn vehicle(&self) -> &Vehicle {
        &self.plant.vehicle
    }

    /// The settings in use.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// Changes the ride metrics of the following runs (they do not affect the propagators).
    pub fn set_ride(&mut self, ride: Option<RideSettings>) {
        self.settings.ride = ride;
    }

    /// Gives the following runs a stop flag: when it becomes nonzero, the run under way is
    /// abandoned between two steps with [`SolveError::Stopped`] (so that a sweep told to stop
    /// does not wait for its longest runs). The flag never changes a finished run's result.
    /// The fixed-step baseline does not read it.
    pub fn set_stop(&mut self, stop: Option<Arc<AtomicUsize>>) {
        self.stop = stop;
    }

    /// Static reactions `R_Dj,static` [N].
    pub fn static_wheel_loads_n(&self) -> [f64; 4] {
        self.plant.r_static
    }

    /// Simulates one run.
    pub fn simulate(&mut self, run: &RunInput<'_>) -> Result<RunResult, SolveError> {
        self.simulate_with_series(run).map(|(r, _)| r)
    }

    /// Simulates one run and returns its time series when `series_dt_s` is set.
    pub fn simulate_with_series(
        &mut self,
        run: &RunInput<'_>,
    ) -> Result<(RunResult, Option<TimeSeries>), SolveError> {
        use crate::error::ParamError::Setting;
        if !(run.speed_m_s.is_finite() && run.speed_m_s > 0.0) {
            return Err(Setting {
                name: "speed_m_s",
                value: run.speed_m_s,
                expected: "a finite speed greater than zero",
            }
            .into());
        }
        if !(run.t_max_s.is_finite() && run.t_max_s > 0.0) {
            return Err(Setting {
                name: "t_max_s",
                value: run.t_max_s,
                expected: "a finite duration greater than zero",
            }
            .into());
        }
        match self.settings.method {
            Method::Exponential { step_s, nodes } => {
                let parts = Parts {
                    plant: &self.plant,
                    settings: &self.settings,
                    props: &mut self.props,
                    spectral_radius_per_s: self.spectral_radius_per_s,
                    allow_simd: self.allow_simd,
                    free: self.allow_free.then_some(&mut self.free),
                    stop: self.stop.as_deref(),
                };
                exponential::run(parts, run, step_s, nodes)
            }
            Method::FixedStepRk4 { dt_s } => {
                baseline::run(&self.plant, self.settings.max_events, run, dt_s).map(|r| (r, None))
            }
        }
    }

    /// Uses only the portable (baseline SSE2) build of the integrator. For checking that the
    /// SIMD build gives the same bits.
    #[doc(hidden)]
    pub fn force_portable(&mut self) {
        self.allow_simd = false;
    }

    /// Steps through level stretches instead of jumping over them (`solver/free.rs`). For
    /// checking the jumps against stepping.
    #[doc(hidden)]
    pub fn force_stepping(&mut self) {
        self.allow_free = false;
    }
}

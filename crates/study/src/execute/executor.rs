//! Runs one [`RunSpec`] at a time: a per-thread cache of solvers by vehicle (bit for bit),
//! injected faults for the tests, and the failure isolation that turns a solver error, a
//! non-finite value or a panic into a failed row.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::AtomicUsize;
use std::sync::{Arc, Mutex};

use ridesweep_core::{RunInput, RunResult, Settings, SolveError, Solver, Value, Vehicle};

use crate::dataset::output::{Outcome, Row};
use crate::{RunSpec, Study};

use crate::execute::options::Faults;

/// Solvers of one worker thread, by vehicle; a handful, since most studies vary few vehicles.
#[derive(Default)]
struct SolverCache {
    solvers: Vec<(([u64; 19], Settings), Solver)>,
}

const SOLVER_CACHE_SIZE: usize = 8;

fn vehicle_key(v: &Vehicle) -> [u64; 19] {
    let mut key = [0u64; 19];
    for (slot, name) in key.iter_mut().zip(Vehicle::parameter_names()) {
        *slot = v.get(name).map_or(0, f64::to_bits);
    }
    key
}

impl SolverCache {
    fn get(
        &mut self,
        v: &Vehicle,
        settings: &Settings,
    ) -> Result<&mut Solver, ridesweep_core::SolveError> {
        let key = (vehicle_key(v), *settings);
        let at = match self.solvers.iter().position(|(k, _)| *k == key) {
            Some(i) => i,
            None => {
                if self.solvers.len() >= SOLVER_CACHE_SIZE {
                    self.solvers.remove(0);
                }
                self.solvers.push((key, Solver::new(v, *settings)?));
                self.solvers.len() - 1
            }
        };
        Ok(&mut self.solvers[at].1)
    }
}

/// Executes single runs of a study on the threads of a pool, one solver cache per thread.
pub struct Executor<'a> {
    study: &'a Study,
    slots: Vec<Mutex<SolverCache>>,
    faults: &'a Faults,
    /// The sweep's stop flag (the signal number, 0 while running), handed to the solvers.
    stop: Option<Arc<AtomicUsize>>,
}

/// A run abandoned unfinished because the stop flag was raised: it has no row.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stopped;

impl<'a> Executor<'a> {
    /// An executor for a pool of `threads` threads.
    pub fn new(study: &'a Study, threads: usize, faults: &'a Faults) -> Self {
        Self {
            study,
            slots: (0..threads).map(|_| Mutex::default()).collect(),
            faults,
            stop: None,
        }
    }

    /// The executor with a stop flag: once it is nonzero, the runs under way are abandoned
    /// between two solver steps ([`Executor::execute_keeping_spec`] gives `Err(Stopped)`).
    pub fn with_stop(mut self, stop: Option<Arc<AtomicUsize>>) -> Self {
        self.stop = stop;
        self
    }

    /// Runs `run_id` and returns its row; never panics because of the run.
    pub fn execute(&self, run_id: u64) -> Row {
        self.execute_keeping_spec(run_id)
            .unwrap_or_else(|Stopped| (stopped_row(self.study, run_id), None))
            .0
    }

    /// Runs `run_id` and returns its row and the spec it ran (`None` when the run could not be
    /// expanded), whose axis vectors have moved into the row (they are left empty); never
    /// panics because of the run. `Err(Stopped)` when the stop flag abandoned it.
    pub fn execute_keeping_spec(&self, run_id: u64) -> Result<(Row, Option<RunSpec>), Stopped> {
        match self.study.run(run_id) {
            Ok(mut spec) => {
                let outcome = self.outcome(&spec)?;
                let row = Row {
                    run_id,
                    axis_values: std::mem::take(&mut spec.axis_values),
                    axis_texts: std::mem::take(&mut spec.axis_texts),
                    outcome,
                };
                Ok((row, Some(spec)))
            }
            Err(e) => {
                let row = Row {
                    run_id,
                    axis_values: vec![None; self.study.axes().len()],
                    axis_texts: Vec::new(),
                    outcome: Outcome::Failed(format!("could not expand the run: {e}")),
                };
                Ok((row, None))
            }
        }
    }

    /// The outcome of `spec` (a stopped run counts as failed: only the sweep's executor has a
    /// stop flag, and it calls [`Executor::execute_keeping_spec`]).
    pub(crate) fn simulate(&self, spec: &RunSpec) -> Outcome {
        self.outcome(spec)
            .unwrap_or_else(|Stopped| stopped_outcome())
    }

    /// The outcome of `spec`, or `Err(Stopped)` when the stop flag abandoned it.
    pub(crate) fn outcome(&self, spec: &RunSpec) -> Result<Outcome, Stopped> {
        let slot = rayon::current_thread_index().and_then(|i| self.slots.get(i));
        let mut local = SolverCache::default();
        let mut guard = slot.map(|m| m.lock().unwrap_or_else(|e| e.into_inner()));
        let cache: &mut SolverCache = match guard.as_deref_mut() {
            Some(c) => c,
            None => &mut local,
        };
        let run_id = spec.run_id;
        let result = catch_unwind(AssertUnwindSafe(|| -> Result<RunResult, Option<String>> {
            // `Err(None)`: stopped by the flag; `Err(Some(why))`: failed.
            if self.faults.delay_ms > 0 {
                std::thread::sleep(std::time::Duration::from_millis(self.faults.delay_ms));
            }
            if self.faults.panic.contains(&run_id) {
                panic!("injected panic in run {run_id}");
            }
            if self.faults.fail.contains(&run_id) {
                return Err(Some(format!("injected failure in run {run_id}")));
            }
            // Propagators depend on the vehicle and the integration settings only; the ride
            // window changes from run to run and is set per run.
            let settings = spec.settings();
            let solver = cache
                .get(
                    &spec.vehicle,
                    &Settings {
                        ride: None,
                        ..settings
                    },
                )
                .map_err(|e| Some(e.to_string()))?;
            solver.set_ride(settings.ride);
            solver.set_stop(self.stop.clone());
            let road = spec.build_road();
            let input = RunInput {
                road: &road,
                speed_m_s: spec.speed_m_s,
                t_max_s: spec.t_max_s,
            };
            solver.simulate(&input).map_err(|e| match e {
                SolveError::Stopped { .. } => None,
                e => Some(e.to_string()),
            })
        }));
        Ok(match result {
            Ok(Ok(r)) if r.is_finite() => Outcome::Ok(r.values()),
            Ok(Ok(r)) => Outcome::Failed(non_finite_reason(&r)),
            Ok(Err(Some(why))) => Outcome::Failed(why),
            Ok(Err(None)) => return Err(Stopped),
            Err(payload) => {
                cache.solvers.clear(); // a solver that panicked may be inconsistent
                let msg = payload
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| payload.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "no message".to_owned());
                Outcome::Failed(format!("panicked: {msg}"))
            }
        })
    }
}

/// The outcome of a run that the stop flag abandoned, where a row is needed anyway (not reached:
/// only the sweep's executor has a stop flag, and it keeps no row of such a run).
fn stopped_outcome() -> Outcome {
    Outcome::Failed("stopped before it was finished".into())
}

/// The row of a run that [`Executor::execute`] was stopped in.
fn stopped_row(study: &Study, run_id: u64) -> Row {
    Row {
        run_id,
        axis_values: vec![None; study.axes().len()],
        axis_texts: Vec::new(),
        outcome: stopped_outcome(),
    }
}

fn non_finite_reason(r: &RunResult) -> String {
    let cols = RunResult::columns();
    let bad = cols.iter().zip(r.values()).find_map(|(c, v)| match v {
        Value::F64(Some(x)) if !x.is_finite() => Some(format!("{} = {x}", c.name)),
        _ => None,
    });
    format!("non-finite result ({})", bad.unwrap_or_default())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vehicle_keys_tell_vehicles_apart_by_bits() {
        let a = Vehicle::gaz66();
        let mut b = a;
        b.c_tf = 1_500.000_000_000_001;
        assert_eq!(vehicle_key(&a), vehicle_key(&Vehicle::gaz66()));
        assert_ne!(vehicle_key(&a), vehicle_key(&b));
    }
}

//! One resolved, validated run of a study ([`RunSpec`]): everything the solver needs.

use ridesweep_core::ride::RideSettings;
use ridesweep_core::solver::ContactModel;
use ridesweep_core::{Road, Settings, Tyre, Vehicle};

use crate::definition::spec::road::*;

/// One run of a study, resolved and validated: everything the solver needs.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// Index of the run in expansion order.
    pub run_id: u64,
    /// Value of every swept numeric axis, aligned with [`Study::axes`]; `None` where this
    /// run's block does not sweep the axis, and for text-valued axes.
    pub axis_values: Vec<Option<f64>>,
    /// Value of every swept text-valued axis (`road.class`, `contact`, ...), aligned with
    /// [`Study::axes`]; `None` where this run's block does not sweep the axis, and for numeric
    /// axes ([`Study::text_axes`] says which are which).
    pub axis_texts: Vec<Option<&'static str>>,
    /// The vehicle (validated).
    pub vehicle: Vehicle,
    /// The road, starts resolved to metres.
    pub road: RoadSpec,
    /// Vehicle speed `V` [m/s].
    pub speed_m_s: f64,
    /// Simulated duration [s].
    pub t_max_s: f64,
    /// How the tyres meet the road (the study's `contact`).
    pub contact: ContactModel,
    /// Ride metrics to compute (the study's `ride`), with this run's steady-state window.
    pub ride: Option<RideSettings>,
    /// How the wheels see the road (the study's `tyre`).
    pub tyre: Tyre,
    /// Step of the exponential integrator [s] (the study's `solver.step_s`, default 8 ms).
    pub step_s: f64,
    /// Road interpolation nodes per step (`solver.nodes`, default 5).
    pub nodes: usize,
    /// Least steps per shortest road wavelength (`solver.points_per_wavelength`, default 16).
    pub points_per_wavelength: f64,
    /// The speed in km/h when the study gave it so, to report it without rounding.
    pub(super) given_kmh: Option<f64>,
    /// The `ride.settle_s` of this run (a sweepable key), `None` without a `ride` block.
    pub(super) settle_s: Option<f64>,
}

impl RunSpec {
    /// The road of this run as its tyres see it, ready for [`ridesweep_core::RunInput`]. A
    /// random road is drawn and tabulated here (a few milliseconds).
    pub fn build_road(&self) -> Road {
        self.road.build_for(self.tyre)
    }

    /// Solver settings for this run: the defaults with this run's contact model, ride
    /// metrics and `solver` keys.
    pub fn settings(&self) -> Settings {
        Settings {
            contact: self.contact,
            ride: self.ride,
            points_per_wavelength: self.points_per_wavelength,
            ..Settings::exponential(self.step_s, self.nodes)
        }
    }

    /// How this run differs from a run of the published sine table (MODEL.md 9: the
    /// reference vehicle, point tyres, the tyre that pushes only, the sine road of 0.065 m
    /// and 7 m from 0.5 s on both tracks, 5 s), naming the first key that differs in a clause
    /// (``vehicle.c_tf` is 5000, the reference vehicle's is 1500 (preset gaz66)`); `None`
    /// when it is such a run, at any speed and solver setting.
    pub fn differs_from_published_sine(&self) -> Option<String> {
        let (q, l, t0, t_max) = ridesweep_core::published::SINE_ROAD;
        if self.t_max_s != t_max {
            return Some(format!(
                "`t_max_s` is {} s, the published runs last {t_max} s",
                self.t_max_s
            ));
        }
        let reference = Vehicle::gaz66();
        if let Some(name) =
            Vehicle::parameter_names().find(|n| self.vehicle.get(n) != reference.get(n))
        {
            let value = |v: &Vehicle| v.get(name).expect("a parameter name");
            return Some(format!(
                "`vehicle.{name}` is {}, the reference vehicle's is {} (preset gaz66)",
                value(&self.vehicle),
                value(&reference)
            ));
        }
        if self.vehicle != reference {
            return Some("`vehicle` is not the reference vehicle (preset gaz66)".into());
        }
        if self.contact != ContactModel::Unilateral {
            return Some("`contact` is the always-in-contact model, the published runs use the unilateral one".into());
        }
        if self.tyre != Tyre::Point {
            return Some("`tyre` is not the point contact of the published runs".into());
        }
        let published = |t: &TrackSpec| match t {
            TrackSpec::Sine(s) => {
                let start = t0 * self.speed_m_s;
                s.amplitude_m == q
                    && s.wavelength_m == l
                    && (s.start_m - start).abs() <= 1e-9 * start.abs().max(1.0)
            }
            _ => false,
        };
        match &self.road {
            RoadSpec::Tracks { left, right, .. } if published(left) && published(right) => None,
            _ => Some(format!(
                "`road` is not the published sine road (amplitude_m {q}, wavelength_m {l}, start_s {t0} on both tracks)"
            )),
        }
    }

    /// The integrator's step [s] for this run, about (for cost estimates).
    pub fn step_estimate_s(&self) -> f64 {
        super::warnings::step_estimate_s(self)
    }

    /// This run cut short at `t_max_s` [s] (no longer than its own): random roads tabulated
    /// only as far as the shorter run needs, a steady-state window that no longer fits
    /// dropped. `check` times such runs and scales them to the whole duration.
    pub fn truncated(&self, t_max_s: f64) -> RunSpec {
        fn shorten(road: &mut RoadSpec, speed_m_s: f64, t_max_s: f64) {
            match road {
                RoadSpec::Iso8608 { road, length_m, .. } => {
                    *length_m = (speed_m_s * t_max_s - road.start_m).max(0.0) + TABLE_MARGIN_M;
                }
                RoadSpec::Sum(parts) => {
                    for p in parts {
                        shorten(p, speed_m_s, t_max_s);
                    }
                }
                RoadSpec::Tracks { .. } | RoadSpec::Measured { .. } => {}
            }
        }
        let mut run = self.clone();
        if t_max_s >= self.t_max_s {
            return run;
        }
        run.t_max_s = t_max_s;
        shorten(&mut run.road, run.speed_m_s, t_max_s);
        if let Some(r) = run.ride.as_mut()
            && r.window.is_some_and(|(_, end, _)| end > t_max_s)
        {
            r.window = None;
        }
        run
    }

    /// The speed [km/h]: exactly the value of the study when it was given in km/h.
    pub fn speed_kmh(&self) -> f64 {
        match self.given_kmh {
            Some(kmh) if kmh / 3.6 == self.speed_m_s => kmh,
            _ => self.speed_m_s * 3.6,
        }
    }
}

//! The road of a resolved run: its tracks ([`TrackSpec`]) and road ([`RoadSpec`]), in metres, and
//! what a road needs to know of its run.

use std::sync::Arc;

use ridesweep_core::{
    Bump, Interpolation, Iso8608, Measured, ParabolicPulse, Pothole, Profile, Ramp, Road, Sine,
    Step, Sum, Tyre, Vehicle,
};

use crate::definition::file::RoadKind;
use crate::definition::spec::measured::MeasuredData;

/// Extra road [m] tabulated past the front axle's last position on a random road.
pub(super) const TABLE_MARGIN_M: f64 = 1.0;

/// What the road of a run needs to know of the run.
pub(super) struct RunContext<'a> {
    pub(super) speed_m_s: f64,
    pub(super) t_max_s: f64,
    pub(super) vehicle: &'a Vehicle,
    pub(super) data: &'a [Arc<MeasuredData>],
}

/// One track of a resolved obstacle or periodic road, in metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TrackSpec {
    /// A sine wave.
    Sine(Sine),
    /// A parabolic pulse.
    ParabolicPulse(ParabolicPulse),
    /// A half-sine bump.
    Bump(Bump),
    /// A step (kerb).
    Step(Step),
    /// A pothole.
    Pothole(Pothole),
    /// A ramp.
    Ramp(Ramp),
}

impl TrackSpec {
    /// Start distance `x0` [m]; a start given in seconds is multiplied by the run's speed.
    pub fn start_m(&self) -> f64 {
        match self {
            TrackSpec::Sine(p) => p.start_m,
            TrackSpec::ParabolicPulse(p) => p.start_m,
            TrackSpec::Bump(p) => p.start_m,
            TrackSpec::Step(p) => p.start_m,
            TrackSpec::Pothole(p) => p.start_m,
            TrackSpec::Ramp(p) => p.start_m,
        }
    }

    pub(super) fn profile(&self) -> Arc<dyn Profile> {
        match *self {
            TrackSpec::Sine(p) => Arc::new(p),
            TrackSpec::ParabolicPulse(p) => Arc::new(p),
            TrackSpec::Bump(p) => Arc::new(p),
            TrackSpec::Step(p) => Arc::new(p),
            TrackSpec::Pothole(p) => Arc::new(p),
            TrackSpec::Ramp(p) => Arc::new(p),
        }
    }
}

/// The road of a resolved run: every value checked, starts in metres, seeds derived.
#[derive(Debug, Clone, PartialEq)]
pub enum RoadSpec {
    /// A sine, parabolic pulse or single obstacle, with its settings per track.
    Tracks {
        /// Profile shape of both tracks.
        kind: RoadKind,
        /// Left track (wheels 1 and 3).
        left: TrackSpec,
        /// Right track (wheels 2 and 4).
        right: TrackSpec,
    },
    /// An ISO 8608 random road.
    Iso8608 {
        /// Its spectrum, harmonics, tracks and start.
        road: Iso8608,
        /// The run's seed, derived from the study seed (module documentation).
        seed: u64,
        /// Length of road tabulated from the start [m]: to the front axle's last position.
        length_m: f64,
    },
    /// A measured profile.
    Measured {
        /// The samples, shared by the study's runs.
        data: Arc<MeasuredData>,
        /// Road distance of the file's `x_m = 0` [m].
        start_m: f64,
        /// Between samples.
        interpolation: Interpolation,
    },
    /// The sum of road objects.
    Sum(Vec<RoadSpec>),
}

impl RoadSpec {
    /// The kind of road object this is.
    pub fn kind(&self) -> RoadKind {
        match self {
            RoadSpec::Tracks { kind, .. } => *kind,
            RoadSpec::Iso8608 { .. } => RoadKind::Iso8608,
            RoadSpec::Measured { .. } => RoadKind::Measured,
            RoadSpec::Sum(_) => RoadKind::Sum,
        }
    }

    /// The per-track settings of a sine, pulse or obstacle road.
    pub fn tracks(&self) -> Option<(&TrackSpec, &TrackSpec)> {
        match self {
            RoadSpec::Tracks { left, right, .. } => Some((left, right)),
            _ => None,
        }
    }

    /// The core road of this specification. Identical tracks share one profile, which the
    /// solver then evaluates once per instant (same results, half the road evaluations).
    pub fn build(&self) -> Road {
        self.build_for(Tyre::Point)
    }

    /// The core road of this specification as seen by `tyre` (the envelope is linear, so
    /// each part of a sum is enveloped on its own; a random track keeps its fast table).
    pub fn build_for(&self, tyre: Tyre) -> Road {
        match self.profiles(tyre) {
            (left, None) => Road::shared(left),
            (left, Some(right)) => Road::new(Box::new(left), Box::new(right)),
        }
    }

    /// The left profile and the right one as `tyre` sees them, `None` when it is the same.
    pub(super) fn profiles(&self, tyre: Tyre) -> (Arc<dyn Profile>, Option<Arc<dyn Profile>>) {
        let seen = |p: Arc<dyn Profile>| {
            tyre.profile(p)
                .expect("the tyre was checked when the run was built")
        };
        match self {
            RoadSpec::Tracks { left, right, .. } => {
                let l = seen(left.profile());
                let r = (left != right).then(|| seen(right.profile()));
                (l, r)
            }
            RoadSpec::Iso8608 {
                road,
                seed,
                length_m,
            } => {
                let (l, r) = road
                    .tracks(*seed, *length_m)
                    .expect("the road was checked when the run was built");
                let seen = |p| {
                    tyre.harmonic(p)
                        .expect("the tyre was checked when the run was built")
                };
                (seen(l), r.map(seen))
            }
            RoadSpec::Measured {
                data,
                start_m,
                interpolation,
            } => {
                let x: Arc<[f64]> = if *start_m == 0.0 {
                    Arc::clone(&data.x_m)
                } else {
                    data.x_m.iter().map(|x| x + start_m).collect()
                };
                let (l, r) = Measured::pair(
                    x,
                    Arc::clone(&data.z_left_m),
                    Arc::clone(&data.z_right_m),
                    *interpolation,
                )
                .expect("the samples were checked when the study loaded");
                let l = seen(Arc::new(l));
                (l, (!data.tracks_identical()).then(|| seen(Arc::new(r))))
            }
            RoadSpec::Sum(parts) => {
                let profiles: Vec<_> = parts.iter().map(|p| p.profiles(tyre)).collect();
                let left = Sum(profiles
                    .iter()
                    .map(|(l, _)| Box::new(Arc::clone(l)) as Box<dyn Profile>)
                    .collect());
                if profiles.iter().all(|(_, r)| r.is_none()) {
                    return (Arc::new(left), None);
                }
                let right = Sum(profiles
                    .iter()
                    .map(|(l, r)| Box::new(Arc::clone(r.as_ref().unwrap_or(l))) as Box<dyn Profile>)
                    .collect());
                (Arc::new(left), Some(Arc::new(right)))
            }
        }
    }
}

//! A loaded, validated study and its runs, each built on demand from its run id.
//!
//! Loading parses the file twice from its text: once into a [`serde_json::Value`] (syntax
//! errors, with line and column; this is [`Study::document`]) and once into the typed
//! [`StudyFile`] through `serde_path_to_error` (shape errors, with the key path). The base run
//! becomes a small typed parameter set; an axis value is applied to a copy of it by a typed
//! setter, which is what the JSON document would say after setting the value at the axis path
//! (setting `speed_kmh` replaces a base `speed_m_s` and vice versa; setting `road.start_s`
//! replaces a `road.start_m` at the same level; setting `road.gd_n0_m3` replaces a
//! `road.class`). Every run is then resolved and checked before [`Study::load`] returns.
//!
//! # Roads
//!
//! The road is a tree of road objects (a `sum` holds `parts`), stored flat with the parts of
//! each sum side by side. Which keys each kind takes is [`RoadKind::keys`]; every number of
//! a road object is sweepable at its path (`road.height_m`, `road.left.start_s`,
//! `road.parts[1].seed`, `road.band_cycles_per_m[1]`, ...). The data of `measured` roads are
//! read when the study loads ([`MeasuredData`]) and shared by its runs.
//!
//! **Random-road seeds.** An `iso8608` road object has a study seed `seed` (default 0, an
//! integer from 0 to 2^53, sweepable). The core draws the road from the run's seed
//!
//! ```text
//! run_seed = SplitMix64(key(path) XOR seed).next_u64()
//! key(path) = first 8 bytes, little-endian, of SHA-256("ridesweep iso8608 road " + path)
//! ```
//!
//! with `path` the road object's key path (`road`, `road.parts[0]`, ...). So a run's road
//! depends on its seed and its place in the file only, never on the run id, thread or shard;
//! two random parts of one sum differ; and every speed, vehicle, contact model and amplitude
//! (`class`, `gd_n0_m3`) of a study meets the same realisation, which makes comparisons
//! across a sweep free of road-to-road scatter (common random numbers). Independent
//! realisations come from sweeping `road.seed`.

use std::fmt::Write as _;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use ridesweep_core::ride::RideSettings;
use ridesweep_core::road::SplitMix64;
use ridesweep_core::road::iso8608::{DEFAULT_BAND_CYCLES_PER_M, DEFAULT_HARMONICS, MAX_HARMONICS};
use ridesweep_core::solver::ContactModel;
use ridesweep_core::{
    Bump, Coherence, Interpolation, Iso8608, IsoClass, Measured, ParabolicPulse, ParamError,
    Pothole, PotholeShape, Profile, Ramp, Road, Settings, Sine, Step, Sum, TrackCorrelation, Tyre,
    Vehicle,
};
use serde_json::Value;
use sha2::{Digest, Sha256};

use crate::error::{Problem, StudyError};
use crate::expand::{
    Block, Columns, Field, Level, MAX_DEPTH, RoadAt, SolverKey, Target, road_path,
};
use crate::file::{
    CoherenceFile, ContactFile, InterpolationFile, IsoClassFile, PotholeShapeFile, RoadFile,
    RoadKind, StudyFile, TrackFile, TracksFile, TyreFile,
};

pub mod limits;
mod measured;
mod warnings;

pub use measured::MeasuredData;
pub use warnings::Warning;

/// Most runs a study may expand to.
pub const MAX_RUNS: u64 = 100_000_000;

/// Finest bracket of a critical-speed search [km/h].
pub const MIN_TOLERANCE_KMH: f64 = 1e-6;

/// Most scan points of a critical-speed search.
pub const MAX_SCAN_POINTS: usize = 10_000;

/// Largest integer a seed may be: every integer up to it is exact as a sweep value.
pub const MAX_SEED: f64 = 9_007_199_254_740_992.0;

/// Extra road [m] tabulated past the front axle's last position on a random road.
const TABLE_MARGIN_M: f64 = 1.0;

/// The numeric settings of one level of a road object, by [`Field`]; `None` where not given.
type Numbers = [Option<f64>; Field::COUNT];

/// One road object of the study, before validation of its numbers.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Node {
    kind: RoadKind,
    /// Indexed by [`Level`]: both tracks, left, right.
    levels: [Numbers; 3],
    /// `iso8608`: the class, until a sweep sets `gd_n0_m3`.
    class: Option<IsoClass>,
    tracks: TracksFile,
    coherence: CoherenceFile,
    shape: PotholeShape,
    interpolation: Interpolation,
    /// `measured`: index of its data in [`Study::data`].
    data: Option<usize>,
    /// `sum`: `(first, count)` of its parts in the node list.
    children: (usize, usize),
    /// `iso8608`: [`seed_key`] of its path.
    seed_key: u64,
}

impl Node {
    fn new(kind: RoadKind) -> Self {
        Self {
            kind,
            levels: [[None; Field::COUNT]; 3],
            class: None,
            tracks: TracksFile::Identical,
            coherence: CoherenceFile::Isotropic,
            shape: PotholeShape::Rectangular,
            interpolation: Interpolation::Cubic,
            data: None,
            children: (0, 0),
            seed_key: 0,
        }
    }

    fn get(&self, level: Level, field: Field) -> Option<f64> {
        self.levels[level as usize][field as usize]
    }

    /// A track setting: the track's own value, else the one for both tracks, with its level.
    fn pick(&self, level: Level, field: Field) -> Option<(f64, Level)> {
        self.get(level, field)
            .map(|v| (v, level))
            .or_else(|| self.get(Level::Both, field).map(|v| (v, Level::Both)))
    }
}

/// The key of a random road's path for its run seeds (module documentation).
fn seed_key(path: &str) -> u64 {
    let digest = Sha256::digest(format!("ridesweep iso8608 road {path}").as_bytes());
    let mut first = [0u8; 8];
    first.copy_from_slice(&digest[..8]);
    u64::from_le_bytes(first)
}

/// Speed as given.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Speed {
    Kmh(f64),
    MS(f64),
}

/// The numeric content of a study document, before validation: the base run, or the base
/// run with a sweep's values applied.
#[derive(Debug, Clone, PartialEq)]
struct Params {
    speed: Speed,
    t_max_s: f64,
    /// The road objects; the first is `road`, the parts of a sum lie side by side.
    road: Vec<Node>,
    vehicle: Vehicle,
    contact: ContactModel,
    ride: Option<crate::file::RideFile>,
    /// The contact length [m] of a `moving_average` tyre envelope; `None` for a point contact.
    tyre_length_m: Option<f64>,
    /// `solver`: step_s, nodes, points_per_wavelength, as given.
    solver: [Option<f64>; 3],
}

/// A value that fails validation: the key it sits at and the core's verdict.
type Rejection = (Target, ParamError);

/// `value` checked against the range of run setting `name` ([`limits`]).
fn in_range(target: Target, name: &'static str, value: f64) -> Result<f64, Rejection> {
    limits::check_setting(name, value).map_err(|e| (target, e))
}

/// `value` as a whole number in `lo ..= hi`.
fn whole(
    target: Target,
    name: &'static str,
    value: f64,
    lo: f64,
    hi: f64,
    expected: &'static str,
) -> Result<u64, Rejection> {
    if value.fract() == 0.0 && value >= lo && value <= hi {
        Ok(value as u64)
    } else {
        Err((
            target,
            ParamError::Setting {
                name,
                value,
                expected,
            },
        ))
    }
}

/// Index of the road object at `chain` (indices of `parts` from the top), if there is one.
fn node_at(road: &[Node], chain: &[u8]) -> Option<usize> {
    let mut i = 0;
    for &p in chain {
        let (first, count) = road[i].children;
        if road[i].kind != RoadKind::Sum || usize::from(p) >= count {
            return None;
        }
        i = first + usize::from(p);
    }
    Some(i)
}

/// Every axis path of a study whose road is `road` (and `tyre.length_m` when `tyre_envelope`).
fn valid_targets(road: &[Node], tyre_envelope: bool) -> Vec<Target> {
    let mut out = vec![Target::SpeedKmh, Target::SpeedMS, Target::TMax];
    let mut stack = vec![(0usize, RoadAt::top(Level::Both, Field::Amplitude))];
    let mut roads = Vec::new();
    while let Some((i, at)) = stack.pop() {
        roads.push((i, at));
        let (first, count) = road[i].children;
        for p in (0..count).rev() {
            let chain: Vec<usize> = at
                .chain()
                .iter()
                .map(|&c| usize::from(c))
                .chain([p])
                .collect();
            let child = RoadAt::at(&chain, Level::Both, Field::Amplitude)
                .expect("checked at load: sums are small enough");
            stack.push((first + p, child));
        }
    }
    for (i, at) in roads {
        let kind = road[i].kind;
        for level in [Level::Both, Level::Left, Level::Right] {
            let keys = if level == Level::Both {
                kind.keys()
            } else {
                kind.track_keys()
            };
            for f in Field::ALL {
                if keys.contains(&f.key()) && (level == Level::Both || f.per_track()) {
                    out.push(Target::Road(at.with(level, f)));
                }
            }
        }
    }
    out.extend(Vehicle::parameter_names().map(Target::Vehicle));
    if tyre_envelope {
        out.push(Target::TyreLength);
    }
    out.extend(SolverKey::ALL.map(Target::Solver));
    out
}

/// The solver settings of a run: the defaults with the study's `solver` keys, checked.
fn solver_settings(given: &[Option<f64>; 3]) -> Result<(f64, usize, f64), Rejection> {
    use ridesweep_core::solver::{DEFAULT_NODES, DEFAULT_STEP_S};
    let step_s = given[0].unwrap_or(DEFAULT_STEP_S);
    if !(step_s.is_finite() && step_s > 0.0 && step_s <= 0.01) {
        return Err((
            Target::Solver(SolverKey::StepS),
            ParamError::Setting {
                name: "step_s",
                value: step_s,
                expected: "a step in (0, 0.01] s",
            },
        ));
    }
    let nodes = match given[1] {
        None => DEFAULT_NODES,
        Some(n) => whole(
            Target::Solver(SolverKey::Nodes),
            "nodes",
            n,
            2.0,
            8.0,
            "a whole number of interpolation nodes from 2 to 8",
        )? as usize,
    };
    let ppw = given[2].unwrap_or(Settings::default().points_per_wavelength);
    if !(ppw.is_finite() && (1.0..=4096.0).contains(&ppw)) {
        return Err((
            Target::Solver(SolverKey::PointsPerWavelength),
            ParamError::Setting {
                name: "points_per_wavelength",
                value: ppw,
                expected: "a number of steps per wavelength from 1 to 4096",
            },
        ));
    }
    Ok((step_s, nodes, ppw))
}

impl Params {
    /// Sets the value at an axis path, as setting it into the JSON document would.
    fn apply(&mut self, target: Target, value: f64) {
        match target {
            Target::SpeedKmh => self.speed = Speed::Kmh(value),
            Target::SpeedMS => self.speed = Speed::MS(value),
            Target::TMax => self.t_max_s = value,
            Target::Road(at) => {
                let i = node_at(&self.road, at.chain()).expect("axis targets are checked at load");
                let node = &mut self.road[i];
                let level = &mut node.levels[at.level as usize];
                level[at.field as usize] = Some(value);
                match at.field {
                    Field::StartS => level[Field::StartM as usize] = None,
                    Field::StartM => level[Field::StartS as usize] = None,
                    Field::GdN0 => node.class = None,
                    _ => {}
                }
            }
            Target::Vehicle(name) => self
                .vehicle
                .set(name, value)
                .expect("axis targets are vehicle parameters"),
            Target::TyreLength => self.tyre_length_m = Some(value),
            Target::Solver(key) => {
                let i = SolverKey::ALL
                    .iter()
                    .position(|k| *k == key)
                    .expect("a solver key");
                self.solver[i] = Some(value);
            }
        }
    }

    /// Checks every value and resolves the run.
    fn resolve(
        &self,
        run_id: u64,
        axis_values: Vec<Option<f64>>,
        data: &[Arc<MeasuredData>],
    ) -> Result<RunSpec, Rejection> {
        let (speed_m_s, given_kmh) = match self.speed {
            Speed::Kmh(v) => (in_range(Target::SpeedKmh, "speed_kmh", v)? / 3.6, Some(v)),
            Speed::MS(v) => (in_range(Target::SpeedMS, "speed_m_s", v)?, None),
        };
        let t_max_s = in_range(Target::TMax, "t_max_s", self.t_max_s)?;
        self.vehicle.validate().map_err(|e| {
            let name = match &e {
                ParamError::OutOfRange { name, .. } => *name,
                // `validate` only reports out-of-range values; name the body mass otherwise.
                _ => "m_b",
            };
            (Target::Vehicle(name), e)
        })?;
        for name in Vehicle::parameter_names() {
            let value = self.vehicle.get(name).expect("a parameter name");
            limits::check_vehicle(name, value).map_err(|e| (Target::Vehicle(name), e))?;
        }
        let tyre = match self.tyre_length_m {
            None => Tyre::Point,
            Some(length_m) => Tyre::MovingAverage { length_m },
        };
        tyre.validate().map_err(|e| (Target::TyreLength, e))?;
        let run = RunContext {
            speed_m_s,
            t_max_s,
            vehicle: &self.vehicle,
            data,
        };
        let road = self.road_spec(0, RoadAt::top(Level::Both, Field::Amplitude), &run)?;
        let (step_s, nodes, points_per_wavelength) = solver_settings(&self.solver)?;
        let ride = self.ride.map(|r| RideSettings {
            seat_x_m: r.seat_x_m,
            seat_y_m: r.seat_y_m,
            window: steady_window(
                &road,
                speed_m_s,
                t_max_s,
                self.vehicle.wheelbase_m(),
                r.settle_s,
            ),
        });
        Ok(RunSpec {
            run_id,
            axis_values,
            vehicle: self.vehicle,
            road,
            speed_m_s,
            t_max_s,
            contact: self.contact,
            ride,
            tyre,
            step_s,
            nodes,
            points_per_wavelength,
            given_kmh,
        })
    }

    /// Start distance [m] of one level of road object `node` and the target it came from.
    fn start(
        &self,
        node: &Node,
        at: RoadAt,
        level: Level,
        speed_m_s: f64,
    ) -> Result<(f64, Target), Rejection> {
        let own = |l: Level| {
            node.get(l, Field::StartS)
                .map(|s| (s, l, true))
                .or_else(|| node.get(l, Field::StartM).map(|m| (m, l, false)))
        };
        let found = if level == Level::Both {
            own(Level::Both)
        } else {
            own(level).or_else(|| own(Level::Both))
        };
        match found {
            None => Ok((0.0, Target::Road(at.with(Level::Both, Field::StartM)))),
            Some((m, l, false)) => Ok((m, Target::Road(at.with(l, Field::StartM)))),
            Some((s, l, true)) => {
                let target = Target::Road(at.with(l, Field::StartS));
                if !s.is_finite() {
                    let expected = "a finite time in seconds";
                    return Err((
                        target,
                        ParamError::Setting {
                            name: "start_s",
                            value: s,
                            expected,
                        },
                    ));
                }
                Ok((s * speed_m_s, target))
            }
        }
    }

    /// Resolves road object `i` (at `at`) into metres and checks it with the core's
    /// constructors.
    fn road_spec(&self, i: usize, at: RoadAt, run: &RunContext<'_>) -> Result<RoadSpec, Rejection> {
        let node = &self.road[i];
        // Every number of the object in its range, at the level it is given.
        for level in [Level::Both, Level::Left, Level::Right] {
            for f in Field::ALL {
                if let Some(v) = node.get(level, f) {
                    limits::check_setting(f.name(), v)
                        .map_err(|e| (Target::Road(at.with(level, f)), e))?;
                }
            }
        }
        // The target of a core error: the field it names, at the level the value came from.
        let blame = |e: ParamError, level: Level, start: Target| -> Rejection {
            let target = match &e {
                ParamError::Setting { name, .. } => match Field::named(name) {
                    Some(Field::StartM) | None => start,
                    Some(f) => {
                        let from = node.pick(level, f).map_or(Level::Both, |(_, l)| l);
                        Target::Road(at.with(from, f))
                    }
                },
                _ => start,
            };
            (target, e)
        };
        match node.kind {
            RoadKind::Sum => {
                let (first, count) = node.children;
                let parts = (0..count)
                    .map(|p| {
                        let mut chain: Vec<usize> =
                            at.chain().iter().map(|&c| usize::from(c)).collect();
                        chain.push(p);
                        let child = RoadAt::at(&chain, Level::Both, Field::Amplitude)
                            .expect("checked at load: sums are small enough");
                        self.road_spec(first + p, child, run)
                    })
                    .collect::<Result<Vec<_>, _>>()?;
                Ok(RoadSpec::Sum(parts))
            }
            RoadKind::Measured => {
                let (start_m, start) = self.start(node, at, Level::Both, run.speed_m_s)?;
                let data = Arc::clone(&run.data[node.data.expect("read at load")]);
                if !data.can_shift_by(start_m) {
                    let e = ParamError::Setting {
                        name: "start_m",
                        value: start_m,
                        expected: "a start small enough that the shifted samples stay apart after rounding",
                    };
                    return Err((start, e));
                }
                Ok(RoadSpec::Measured {
                    data,
                    start_m,
                    interpolation: node.interpolation,
                })
            }
            RoadKind::Iso8608 => {
                let (start_m, start) = self.start(node, at, Level::Both, run.speed_m_s)?;
                let target = |f| Target::Road(at.with(Level::Both, f));
                let get = |f| node.get(Level::Both, f);
                let gd_n0_m3 = match node.class {
                    Some(c) => c.gd_n0_m3(),
                    None => get(Field::GdN0).expect("checked at load"),
                };
                let harmonics = whole(
                    target(Field::Harmonics),
                    "harmonics",
                    get(Field::Harmonics).unwrap_or(DEFAULT_HARMONICS as f64),
                    1.0,
                    MAX_HARMONICS as f64,
                    "a whole number of harmonics from 1 to 100000",
                )? as usize;
                let seed = whole(
                    target(Field::Seed),
                    "seed",
                    get(Field::Seed).unwrap_or(0.0),
                    0.0,
                    MAX_SEED,
                    "a whole number from 0 to 2^53",
                )?;
                let tracks = match node.tracks {
                    TracksFile::Identical => TrackCorrelation::Identical,
                    TracksFile::Independent => TrackCorrelation::Independent,
                    TracksFile::Correlated => {
                        let track_width_m = get(Field::TrackWidth).unwrap_or(2.0 * run.vehicle.b);
                        TrackCorrelation::Correlated(match node.coherence {
                            CoherenceFile::Isotropic => Coherence::Isotropic { track_width_m },
                        })
                    }
                };
                let road = Iso8608 {
                    gd_n0_m3,
                    exponent: get(Field::Exponent).unwrap_or(2.0),
                    band_cycles_per_m: [
                        get(Field::BandLo).unwrap_or(DEFAULT_BAND_CYCLES_PER_M[0]),
                        get(Field::BandHi).unwrap_or(DEFAULT_BAND_CYCLES_PER_M[1]),
                    ],
                    harmonics,
                    tracks,
                    start_m,
                };
                road.validate().map_err(|e| blame(e, Level::Both, start))?;
                let length_m = (run.speed_m_s * run.t_max_s - start_m).max(0.0) + TABLE_MARGIN_M;
                Ok(RoadSpec::Iso8608 {
                    road,
                    seed: SplitMix64::new(node.seed_key ^ seed).next_u64(),
                    length_m,
                })
            }
            kind => {
                let track = |level: Level| -> Result<TrackSpec, Rejection> {
                    let (start_m, start) = self.start(node, at, level, run.speed_m_s)?;
                    let need = |f| {
                        node.pick(level, f)
                            .map(|(v, _)| v)
                            .expect("checked at load")
                    };
                    let t = match kind {
                        RoadKind::Sine => {
                            Sine::new(need(Field::Amplitude), need(Field::Wavelength), start_m)
                                .map(TrackSpec::Sine)
                        }
                        RoadKind::ParabolicPulse => ParabolicPulse::new(
                            need(Field::Amplitude),
                            need(Field::Wavelength),
                            start_m,
                        )
                        .map(TrackSpec::ParabolicPulse),
                        RoadKind::Bump => {
                            Bump::new(need(Field::Height), need(Field::Length), start_m)
                                .map(TrackSpec::Bump)
                        }
                        RoadKind::Step => {
                            Step::new(need(Field::Height), start_m).map(TrackSpec::Step)
                        }
                        RoadKind::Pothole => Pothole::new(
                            need(Field::Depth),
                            need(Field::Length),
                            start_m,
                            node.shape,
                        )
                        .map(TrackSpec::Pothole),
                        RoadKind::Ramp => {
                            Ramp::new(need(Field::Height), need(Field::Length), start_m)
                                .map(TrackSpec::Ramp)
                        }
                        RoadKind::Sum | RoadKind::Measured | RoadKind::Iso8608 => {
                            unreachable!("matched above")
                        }
                    };
                    // The core names the height of a parabolic pulse `amplitude_m` and its
                    // length `wavelength_m`, as the study file does.
                    t.map_err(|e| blame(e, level, start))
                };
                Ok(RoadSpec::Tracks {
                    kind,
                    left: track(Level::Left)?,
                    right: track(Level::Right)?,
                })
            }
        }
    }
}

/// What the road of a run needs to know of the run.
struct RunContext<'a> {
    speed_m_s: f64,
    t_max_s: f64,
    vehicle: &'a Vehicle,
    data: &'a [Arc<MeasuredData>],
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

    fn profile(&self) -> Arc<dyn Profile> {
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
    fn profiles(&self, tyre: Tyre) -> (Arc<dyn Profile>, Option<Arc<dyn Profile>>) {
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

/// One run of a study, resolved and validated: everything the solver needs.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// Index of the run in expansion order.
    pub run_id: u64,
    /// Value of every swept axis, aligned with [`Study::axes`]; `None` where this run's block
    /// does not sweep the axis.
    pub axis_values: Vec<Option<f64>>,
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
    /// Least steps per shortest road wavelength (`solver.points_per_wavelength`, default 32).
    pub points_per_wavelength: f64,
    /// The speed in km/h when the study gave it so, to report it without rounding.
    given_kmh: Option<f64>,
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

/// A loaded study: the parsed document, its hash, and random access to its validated runs.
#[derive(Debug, Clone)]
pub struct Study {
    /// Path of the study file, as given (used in messages).
    pub path: PathBuf,
    /// Name of the study.
    pub name: String,
    /// Free-text description, if any.
    pub description: Option<String>,
    /// The study file as parsed JSON, with the keys of every object sorted.
    pub document: Value,
    /// Lower-case hex SHA-256 of `serde_json::to_string(&document)` without its `outputs`
    /// (which select extra outputs, not results), `description` and `$schema`, then, when
    /// [`Study::axis_order`] is not empty, a zero byte, `axis_order` and its JSON, then, for
    /// each data
    /// file of a measured road in document order, by a zero byte and the file's SHA-256: the
    /// same for two files that differ only in whitespace and key order, and different when a
    /// data file changes.
    pub hash: String,
    /// The file order of the axis maps with two or more axes (in the hash; see
    /// [`crate::order`]).
    pub axis_order: Vec<crate::order::SectionOrder>,
    text: String,
    base: Params,
    /// The samples of every measured road, by [`Node::data`].
    data: Vec<Arc<MeasuredData>>,
    blocks: Vec<Block>,
    /// First run id of each block.
    starts: Vec<u64>,
    run_count: u64,
    columns: Columns,
    critical: Vec<CriticalBlock>,
    warnings: Vec<Warning>,
    /// Longest `t_max_s` of any run [s].
    max_t_max_s: f64,
}

/// A `critical_speed` block: a search per combination of its other axes.
#[derive(Debug, Clone)]
pub struct CriticalBlock {
    /// Index of the block in `sweep`.
    pub block_index: usize,
    /// The search.
    pub search: crate::critical::CriticalSpeedSearch,
    /// The study document with `sweep` reduced to this block's axes.
    document: Value,
    /// The file order of the block's axis maps, as block 0 of `document`.
    order: Vec<crate::order::SectionOrder>,
    path: PathBuf,
    /// The combinations at the lower speed, for counts and axes.
    combos: Box<Study>,
}

impl CriticalBlock {
    fn new(
        index: usize,
        block: &crate::file::BlockFile,
        c: crate::file::CriticalSpeedFile,
        document: &Value,
        order: &[crate::order::SectionOrder],
        file: &Path,
    ) -> Result<Self, StudyError> {
        let key = format!("sweep[{index}].critical_speed");
        let [lo, hi] = c.speed_kmh;
        // A tolerance below the spacing of floating-point speeds would bisect for ever.
        if !(lo > 0.0
            && hi > lo
            && hi <= limits::MAX_SPEED_KMH
            && c.tolerance_kmh >= MIN_TOLERANCE_KMH
            && c.tolerance_kmh.is_finite()
            && (2..=MAX_SCAN_POINTS).contains(&c.scan_points))
        {
            return Err(StudyError::Invalid {
                file: file.to_owned(),
                key,
                problem: Problem::CriticalSpeedRange {
                    lo,
                    hi,
                    tolerance: c.tolerance_kmh,
                    scan: c.scan_points,
                },
            });
        }
        let mut reduced = document["sweep"][index].clone();
        if let Value::Object(m) = &mut reduced {
            m.remove("critical_speed");
        }
        for section in ["grid", "zip"] {
            if let Some(Value::Object(axes)) = reduced.get(section) {
                for axis in ["speed_kmh", "speed_m_s"] {
                    if axes.contains_key(axis) {
                        return Err(StudyError::Invalid {
                            file: file.to_owned(),
                            key: format!("sweep[{index}].{section}.{axis}"),
                            problem: Problem::CriticalSpeedSwept { axis: axis.into() },
                        });
                    }
                }
            }
        }
        if let Some(Value::Object(ranges)) = reduced.get("sample").and_then(|s| s.get("ranges")) {
            for axis in ["speed_kmh", "speed_m_s"] {
                if ranges.contains_key(axis) {
                    return Err(StudyError::Invalid {
                        file: file.to_owned(),
                        key: format!("sweep[{index}].sample.ranges.{axis}"),
                        problem: Problem::CriticalSpeedSwept { axis: axis.into() },
                    });
                }
            }
        }
        let mut doc = document.clone();
        let has_axes = block.grid.is_some() || block.zip.is_some() || block.sample.is_some();
        doc["sweep"] = if has_axes {
            Value::Array(vec![reduced])
        } else {
            Value::Array(vec![])
        };
        let order = crate::order::block_order(order, index, 0);
        // Every combination must be valid at both ends of the range.
        study_at_speed(&doc, &order, file, hi)?;
        let combos = Box::new(study_at_speed(&doc, &order, file, lo)?);
        Ok(Self {
            block_index: index,
            search: crate::critical::CriticalSpeedSearch {
                lo_kmh: lo,
                hi_kmh: hi,
                tolerance_kmh: c.tolerance_kmh,
                scan_points: c.scan_points,
            },
            document: doc,
            order,
            path: file.to_owned(),
            combos,
        })
    }

    /// Number of combinations searched.
    pub fn combination_count(&self) -> u64 {
        self.combos.run_count()
    }

    /// The axes of the combinations.
    pub fn axes(&self) -> &[String] {
        self.combos.axes()
    }

    /// Axis values of combination `i`.
    pub fn combination(&self, i: u64) -> Result<RunSpec, StudyError> {
        self.combos.run(i)
    }

    /// The combinations as a study at `speed_kmh`: `run(i)` is combination `i` at that speed.
    pub fn study_at(&self, speed_kmh: f64) -> Result<Study, StudyError> {
        study_at_speed(&self.document, &self.order, &self.path, speed_kmh)
    }

    /// Combination `i` alone at `speed_kmh`, as a one-run study (cheap to build).
    pub fn combination_at(&self, i: u64, speed_kmh: f64) -> Result<RunSpec, StudyError> {
        let spec = self.combos.run(i)?;
        let mut doc = self.document.clone();
        doc["sweep"] = Value::Array(vec![]);
        for (path, value) in self.combos.axes().iter().zip(&spec.axis_values) {
            if let Some(v) = value {
                set_path(&mut doc, path, *v);
            }
        }
        study_at_speed(&doc, &[], &self.path, speed_kmh)?.run(0)
    }
}

/// Sets `value` at a dotted axis path (`road.left.start_s`, `road.parts[1].height_m`) of a
/// study document, creating missing objects and replacing the alternative spelling of the
/// same quantity (`start_s`/`start_m`, `speed_kmh`/`speed_m_s`) at that level.
fn set_path(doc: &mut Value, path: &str, value: f64) {
    let mut node = doc;
    let parts: Vec<&str> = path.split('.').collect();
    for (k, part) in parts.iter().enumerate() {
        let (name, indices) = match part.find('[') {
            Some(at) => (&part[..at], &part[at..]),
            None => (*part, ""),
        };
        let last = k + 1 == parts.len() && indices.is_empty();
        if !node.is_object() {
            *node = Value::Object(Default::default());
        }
        let map = node.as_object_mut().expect("made an object");
        if last {
            for (a, b) in [("start_s", "start_m"), ("speed_kmh", "speed_m_s")] {
                if name == a {
                    map.remove(b);
                } else if name == b {
                    map.remove(a);
                }
            }
            map.insert(name.to_owned(), Value::from(value));
            return;
        }
        node = map.entry(name.to_owned()).or_insert(Value::Null);
        let mut rest = indices;
        while let Some(close) = rest.find(']') {
            let index: usize = rest[1..close].parse().unwrap_or(0);
            rest = &rest[close + 1..];
            let at_end = k + 1 == parts.len() && rest.is_empty();
            let Some(items) = node.as_array_mut() else {
                return;
            };
            let Some(slot) = items.get_mut(index) else {
                return;
            };
            if at_end {
                *slot = Value::from(value);
                return;
            }
            node = slot;
        }
    }
}

/// `document` (with its axis maps in `order`) with its base speed set to `speed_kmh`, loaded as
/// a study.
fn study_at_speed(
    document: &Value,
    order: &[crate::order::SectionOrder],
    path: &Path,
    speed_kmh: f64,
) -> Result<Study, StudyError> {
    let mut doc = document.clone();
    if let Value::Object(m) = &mut doc {
        m.remove("speed_m_s");
        m.insert("speed_kmh".into(), Value::from(speed_kmh));
    }
    let text = crate::order::ordered_json(&doc, order);
    Study::from_json_str(&text, path)
}

/// The document with the keys of every object in sorted order, whatever serde_json's map type.
fn canonical(value: Value) -> Value {
    match value {
        Value::Object(map) => {
            let mut entries: Vec<(String, Value)> = map.into_iter().collect();
            entries.sort_by(|a, b| a.0.cmp(&b.0));
            Value::Object(
                entries
                    .into_iter()
                    .map(|(k, v)| (k, canonical(v)))
                    .collect(),
            )
        }
        Value::Array(items) => Value::Array(items.into_iter().map(canonical).collect()),
        other => other,
    }
}

/// serde_json appends ` at line L column C`; the study error says it once, in its own words.
fn without_position(message: String, line: usize, column: usize) -> String {
    let suffix = format!(" at line {line} column {column}");
    match message.strip_suffix(&suffix) {
        Some(stripped) => stripped.to_owned(),
        None => message,
    }
}

impl Study {
    /// Reads, parses and validates a study file, including every one of its runs.
    pub fn load(path: &Path) -> Result<Study, StudyError> {
        let text = std::fs::read_to_string(path).map_err(|source| StudyError::Read {
            file: path.to_owned(),
            source,
        })?;
        Study::from_json_str(&text, path)
    }

    /// Parses and validates a study from its text; `path` is used in messages and to find the
    /// data files of measured roads (relative to its directory).
    pub fn from_json_str(text: &str, path: &Path) -> Result<Study, StudyError> {
        let file = path.to_owned();
        let document: Value = serde_json::from_str(text).map_err(|e| StudyError::Syntax {
            file: file.clone(),
            line: e.line(),
            column: e.column(),
            message: without_position(e.to_string(), e.line(), e.column()),
        })?;
        check_objects(&document, &file)?;
        let mut de = serde_json::Deserializer::from_str(text);
        let study: StudyFile = serde_path_to_error::deserialize(&mut de).map_err(|e| {
            let key = e.path().to_string();
            StudyError::Shape {
                file: file.clone(),
                key: if key == "." { String::new() } else { key },
                message: e.into_inner().to_string(),
            }
        })?;

        let (base, data) = base_params(&study, &file)?;
        let document = canonical(document);
        let axis_order = crate::order::axis_order(&study.sweep);
        let mut hasher = Sha256::new();
        let mut hashed = document.clone();
        if let Value::Object(m) = &mut hashed {
            // Neither selects nor changes results: editing them does not block `--resume`.
            for key in ["outputs", "description", "$schema"] {
                m.remove(key);
            }
        }
        hasher.update(serde_json::to_string(&hashed).expect("a JSON value serialises"));
        if !axis_order.is_empty() {
            hasher.update([0u8]);
            hasher.update("axis_order");
            hasher.update(serde_json::to_string(&axis_order).expect("plain data serialises"));
        }
        for d in &data {
            hasher.update([0u8]);
            hasher.update(d.digest);
        }
        let mut hash = String::with_capacity(64);
        for byte in hasher.finalize() {
            write!(hash, "{byte:02x}").expect("writing to a string");
        }

        let valid = valid_targets(&base.road, base.tyre_length_m.is_some());
        let mut columns = Columns::default();
        let mut blocks = Vec::with_capacity(study.sweep.len());
        let mut starts = Vec::with_capacity(study.sweep.len());
        let mut run_count: u64 = if study.sweep.is_empty() { 1 } else { 0 };
        let mut critical = Vec::new();
        for (index, block) in study.sweep.iter().enumerate() {
            if let Some(c) = block.critical_speed {
                critical.push(CriticalBlock::new(
                    index,
                    block,
                    c,
                    &document,
                    &axis_order,
                    &file,
                )?);
                continue;
            }
            let built = Block::build(index, block, &file, &mut columns, &valid)?;
            if let Some(sample) = &block.sample {
                check_sample_ranges(index, &sample.ranges.0, &file)?;
            }
            let block = built;
            starts.push(run_count);
            run_count = run_count
                .checked_add(block.count())
                .filter(|&n| n <= MAX_RUNS)
                .ok_or_else(|| StudyError::Invalid {
                    file: file.clone(),
                    key: "sweep".into(),
                    problem: Problem::TooManyRuns { max: MAX_RUNS },
                })?;
            blocks.push(block);
        }

        let mut study = Study {
            path: file,
            name: study.name,
            description: study.description,
            document,
            hash,
            axis_order,
            text: text.to_owned(),
            base,
            data,
            blocks,
            starts,
            run_count,
            columns,
            critical,
            warnings: Vec::new(),
            max_t_max_s: 0.0,
        };
        let costs = study.validate_runs()?;
        study.warnings = costs.warnings();
        study.max_t_max_s = costs.max_t_max_s;
        Ok(study)
    }

    /// Builds every run once, so that a study that loads has no invalid run, and estimates
    /// what the runs will cost.
    fn validate_runs(&self) -> Result<warnings::Costs, StudyError> {
        let mut costs = warnings::Costs::default();
        for run_id in 0..self.run_count {
            costs.add(&self.build(run_id, false)?);
        }
        Ok(costs)
    }

    /// Legal values that will cost much or do nothing (module `warnings`), found when the
    /// study loaded; `check` and `run` print them.
    pub fn warnings(&self) -> &[Warning] {
        &self.warnings
    }

    /// A warning when time series of `runs` runs sampled every `sample_dt_s` [s] may exceed
    /// [`warnings::LARGE_SERIES_BYTES`]: `runs (t_max / dt + 1)` samples of
    /// `bytes_per_sample` bytes, with the longest `t_max_s` of the study.
    pub fn time_series_warning(
        &self,
        runs: u64,
        sample_dt_s: f64,
        bytes_per_sample: usize,
    ) -> Option<Warning> {
        let samples = (self.max_t_max_s / sample_dt_s).floor() + 1.0;
        let bytes = runs as f64 * samples * bytes_per_sample as f64;
        (bytes > warnings::LARGE_SERIES_BYTES).then(|| Warning {
            key: "outputs.time_series".into(),
            message: format!(
                "{runs} time series of up to {samples:.0} samples each (t_max_s / sample_dt_s + 1) come to up to {:.1} GB: select fewer runs or give a larger sample_dt_s",
                bytes / 1e9
            ),
        })
    }

    /// The study document as JSON text with its axis maps in file order (what the outputs
    /// store; parsing it gives [`Study::document`] back).
    pub fn document_json(&self) -> String {
        crate::order::ordered_json(&self.document, &self.axis_order)
    }

    /// Number of runs.
    pub fn run_count(&self) -> u64 {
        self.run_count
    }

    /// The `critical_speed` blocks of the study, searched instead of run.
    pub fn critical_blocks(&self) -> &[CriticalBlock] {
        &self.critical
    }

    /// Paths of the swept axes in column order: the union over blocks, in first-appearance
    /// order (within a block: sample, zip, then grid axes, each in file order).
    pub fn axes(&self) -> &[String] {
        &self.columns.paths
    }

    /// SI unit of each swept axis, aligned with [`Study::axes`] (`km/h`, `m`, `N/m`, ...).
    pub fn axis_units(&self) -> Vec<&'static str> {
        self.columns.targets.iter().map(Target::unit).collect()
    }

    /// The study file's text as read.
    pub fn source_text(&self) -> &str {
        &self.text
    }

    /// The sampled blocks: first run id, the design and its axis paths, in block order.
    pub(crate) fn sample_blocks(
        &self,
    ) -> impl Iterator<Item = (u64, &crate::sample::Design, Vec<String>)> + '_ {
        self.blocks
            .iter()
            .zip(&self.starts)
            .filter_map(|(b, &start)| b.design().map(|(d, paths)| (start, d, paths)))
    }

    /// Run `run_id` (`< run_count`), built in constant time from its index.
    pub fn run(&self, run_id: u64) -> Result<RunSpec, StudyError> {
        self.build(run_id, true)
    }

    /// The runs with ids in `ids`, in order.
    pub fn runs(&self, ids: Range<u64>) -> impl Iterator<Item = Result<RunSpec, StudyError>> + '_ {
        ids.map(|id| self.run(id))
    }

    fn build(&self, run_id: u64, with_values: bool) -> Result<RunSpec, StudyError> {
        if run_id >= self.run_count {
            return Err(StudyError::NoSuchRun {
                file: self.path.clone(),
                run_id,
                run_count: self.run_count,
            });
        }
        let mut params = self.base.clone();
        let mut axis_values = if with_values {
            vec![None; self.columns.paths.len()]
        } else {
            Vec::new()
        };
        let block = if self.blocks.is_empty() {
            None
        } else {
            let b = self.starts.partition_point(|&s| s <= run_id) - 1;
            let block = &self.blocks[b];
            block.for_each_value(run_id - self.starts[b], |slot, value| {
                params.apply(slot.target, value);
                if with_values {
                    axis_values[slot.column] = Some(value);
                }
            });
            Some(block)
        };
        params
            .resolve(run_id, axis_values, &self.data)
            .map_err(|(target, source)| {
                let origin = match block.and_then(|b| b.section_of(target).map(|s| (b.index, s))) {
                    Some((index, section)) => format!("from sweep[{index}].{}", section.name()),
                    None => "from the base study".to_owned(),
                };
                StudyError::InvalidRun {
                    file: self.path.clone(),
                    run_id,
                    key: target.path(),
                    origin,
                    source: Box::new(source),
                }
            })
    }
}

/// Refuses a sample range with an end outside the range of its axis ([`limits`]): the points
/// between the ends are then all in range (the limits are intervals).
fn check_sample_ranges(
    index: usize,
    ranges: &[(String, [f64; 2])],
    file: &Path,
) -> Result<(), StudyError> {
    for (path, [lo, hi]) in ranges {
        let (name, range) = match Target::parse(path) {
            Some(Target::SpeedKmh) => ("speed_kmh", limits::run_setting("speed_kmh")),
            Some(Target::SpeedMS) => ("speed_m_s", limits::run_setting("speed_m_s")),
            Some(Target::TMax) => ("t_max_s", limits::run_setting("t_max_s")),
            Some(Target::Road(at)) => (at.field.name(), limits::road_setting(at.field.name())),
            Some(Target::Vehicle(name)) => (name, limits::vehicle_parameter(name).map(|(r, _)| r)),
            // The contact length's range (0, 1] m and the solver settings' ranges are checked
            // in every run (`Tyre::validate`, the solver keys' checks).
            Some(Target::TyreLength | Target::Solver(_)) | None => continue,
        };
        let Some(range) = range else { continue };
        if let Some(&value) = [lo, hi].into_iter().find(|v| !range.contains(**v)) {
            return Err(StudyError::Invalid {
                file: file.to_owned(),
                key: format!("sweep[{index}].sample.ranges.{path}"),
                problem: Problem::SampleRangeOutside {
                    lo: *lo,
                    hi: *hi,
                    name,
                    value,
                    expected: range.expected,
                },
            });
        }
    }
    Ok(())
}

/// Refuses an array where the file has an object: serde would read it as the fields in order.
fn check_objects(document: &Value, file: &Path) -> Result<(), StudyError> {
    let refuse = |key: String, found: &Value| StudyError::Shape {
        file: file.to_owned(),
        key,
        message: format!("invalid type: {}, expected an object", kind_of(found)),
    };
    let object = |key: &str, v: &Value| match v {
        Value::Array(_) => Err(refuse(key.to_owned(), v)),
        _ => Ok(()),
    };
    if !document.is_object() {
        let message = format!(
            "invalid type: {}, expected a study: a JSON object with name, vehicle, road, speed_kmh or speed_m_s, t_max_s and optionally contact and sweep",
            kind_of(document)
        );
        return Err(StudyError::Shape {
            file: file.to_owned(),
            key: String::new(),
            message,
        });
    }
    object("vehicle", &document["vehicle"])?;
    // Road objects, with their tracks and parts, all the way down.
    let mut roads = vec![("road".to_owned(), &document["road"])];
    while let Some((key, road)) = roads.pop() {
        object(&key, road)?;
        for track in ["left", "right"] {
            object(&format!("{key}.{track}"), &road[track])?;
        }
        if let Some(parts) = road["parts"].as_array() {
            for (i, part) in parts.iter().enumerate() {
                roads.push((format!("{key}.parts[{i}]"), part));
            }
        }
    }
    if let Some(blocks) = document["sweep"].as_array() {
        for (i, block) in blocks.iter().enumerate() {
            object(&format!("sweep[{i}]"), block)?;
            object(&format!("sweep[{i}].sample"), &block["sample"])?;
        }
    }
    Ok(())
}

fn kind_of(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "boolean",
        Value::Number(_) => "number",
        Value::String(_) => "string",
        Value::Array(_) => "sequence",
        Value::Object(_) => "map",
    }
}

/// The base run of a study file: vehicle preset with overrides, road objects, speed,
/// duration, contact model; and the samples of its measured roads.
fn base_params(
    study: &StudyFile,
    file: &Path,
) -> Result<(Params, Vec<Arc<MeasuredData>>), StudyError> {
    let invalid = |key: &str, problem: Problem| StudyError::Invalid {
        file: file.to_owned(),
        key: key.to_owned(),
        problem,
    };

    let mut vehicle =
        Vehicle::preset(&study.vehicle.preset).ok_or_else(|| StudyError::UnknownPreset {
            file: file.to_owned(),
            preset: study.vehicle.preset.clone(),
            valid: Vehicle::PRESETS.join(", "),
        })?;
    for (name, value) in study.vehicle.overrides() {
        vehicle
            .set(name, value)
            .expect("the file type lists the core's parameters");
    }

    let speed = match (study.speed_kmh, study.speed_m_s) {
        (Some(v), None) => Speed::Kmh(v),
        (None, Some(v)) => Speed::MS(v),
        (Some(_), Some(_)) => {
            return Err(invalid(
                "speed_m_s",
                Problem::BothGiven {
                    first: "speed_kmh",
                    second: "speed_m_s",
                },
            ));
        }
        (None, None) => {
            return Err(invalid(
                "",
                Problem::NeitherGiven {
                    first: "speed_kmh",
                    second: "speed_m_s",
                },
            ));
        }
    };

    let mut loader = RoadLoader {
        file,
        dir: file.parent().unwrap_or(Path::new("")),
        nodes: vec![Node::new(study.road.kind)],
        data: Vec::new(),
    };
    loader.fill(0, &study.road, &mut Vec::new())?;
    let contact = match study.contact.unwrap_or_default() {
        ContactFile::Unilateral => ContactModel::Unilateral,
        ContactFile::Always => ContactModel::Always,
    };
    if let Some(r) = &study.ride {
        let seat = "a finite distance from -50 to 50 m";
        for (key, value, ok, expected) in [
            ("ride.seat_x_m", r.seat_x_m, r.seat_x_m.abs() <= 50.0, seat),
            ("ride.seat_y_m", r.seat_y_m, r.seat_y_m.abs() <= 50.0, seat),
            (
                "ride.settle_s",
                r.settle_s,
                (0.0..=limits::MAX_T_MAX_S).contains(&r.settle_s),
                "a finite time from 0 to 86400 s",
            ),
        ] {
            if !ok {
                return Err(invalid(key, Problem::OutOfRange { value, expected }));
            }
        }
    }
    let params = Params {
        speed,
        t_max_s: study.t_max_s,
        road: loader.nodes,
        vehicle,
        contact,
        ride: study.ride,
        tyre_length_m: match study.tyre.unwrap_or_default() {
            TyreFile::Point {} => None,
            TyreFile::MovingAverage { length_m } => Some(length_m),
        },
        solver: study
            .solver
            .map(|s| [s.step_s, s.nodes, s.points_per_wavelength])
            .unwrap_or_default(),
    };
    Ok((params, loader.data))
}

/// The steady-state window of a periodic road: whole cycles from `settle_s` after the last
/// wheel meets a sine road (both tracks the same wavelength) up to `t_max_s`; `None` for other
/// roads or when not one cycle fits.
fn steady_window(
    road: &RoadSpec,
    speed_m_s: f64,
    t_max_s: f64,
    wheelbase_m: f64,
    settle_s: f64,
) -> Option<(f64, f64, u32)> {
    let RoadSpec::Tracks {
        left: TrackSpec::Sine(l),
        right: TrackSpec::Sine(r),
        ..
    } = road
    else {
        return None;
    };
    if l.wavelength_m != r.wavelength_m {
        return None;
    }
    let period = l.wavelength_m / speed_m_s;
    let t0 = (l.start_m.max(r.start_m) + wheelbase_m) / speed_m_s + settle_s;
    let cycles = ((t_max_s - t0) / period).floor();
    (cycles >= 1.0).then_some((t0, t0 + cycles * period, cycles as u32))
}

/// Turns the road objects of a study file into [`Node`]s, checking their keys and reading
/// their data files.
struct RoadLoader<'a> {
    file: &'a Path,
    /// Directory against which data files are resolved.
    dir: &'a Path,
    nodes: Vec<Node>,
    data: Vec<Arc<MeasuredData>>,
}

impl RoadLoader<'_> {
    fn invalid(&self, key: String, problem: Problem) -> StudyError {
        StudyError::Invalid {
            file: self.file.to_owned(),
            key,
            problem,
        }
    }

    /// Fills node `i` from `road`, at the `parts` indices `chain`.
    fn fill(
        &mut self,
        i: usize,
        road: &RoadFile,
        chain: &mut Vec<usize>,
    ) -> Result<(), StudyError> {
        let at: Vec<u8> = chain.iter().map(|&c| c as u8).collect();
        let key = road_path(&at);
        let kind = road.kind;
        let allowed = |keys: &[&str]| keys.join(", ");
        for k in road.given_keys() {
            if !kind.keys().contains(&k) {
                let problem = Problem::NotForKind {
                    key: k,
                    kind: kind.as_str(),
                    allowed: allowed(kind.keys()),
                };
                return Err(self.invalid(format!("{key}.{k}"), problem));
            }
        }
        let mut node = Node::new(kind);
        let empty = TrackFile::default();
        for (level, track) in [
            (Level::Both, None),
            (
                Level::Left,
                Some(("left", road.left.as_ref().unwrap_or(&empty))),
            ),
            (
                Level::Right,
                Some(("right", road.right.as_ref().unwrap_or(&empty))),
            ),
        ] {
            let (prefix, numbers) = match track {
                None => (key.clone(), numbers_of_road(road)),
                Some((name, t)) => {
                    let prefix = format!("{key}.{name}");
                    for k in t.given_keys() {
                        if !kind.track_keys().contains(&k) {
                            let problem = Problem::NotForKind {
                                key: k,
                                kind: kind.as_str(),
                                allowed: allowed(kind.track_keys()),
                            };
                            return Err(self.invalid(format!("{prefix}.{k}"), problem));
                        }
                    }
                    (prefix, numbers_of_track(t))
                }
            };
            if numbers[Field::StartS as usize].is_some()
                && numbers[Field::StartM as usize].is_some()
            {
                let problem = Problem::BothGiven {
                    first: "start_s",
                    second: "start_m",
                };
                return Err(self.invalid(format!("{prefix}.start_m"), problem));
            }
            node.levels[level as usize] = numbers;
        }
        // Settings needed for both tracks, at the top or per track.
        let needed: &[Field] = match kind {
            RoadKind::Sine | RoadKind::ParabolicPulse => &[Field::Amplitude, Field::Wavelength],
            RoadKind::Bump | RoadKind::Ramp => &[Field::Height, Field::Length],
            RoadKind::Step => &[Field::Height],
            RoadKind::Pothole => &[Field::Depth, Field::Length],
            RoadKind::Iso8608 | RoadKind::Measured | RoadKind::Sum => &[],
        };
        for &f in needed {
            let given = |l: Level| node.get(l, f).is_some();
            if !(given(Level::Both) || (given(Level::Left) && given(Level::Right))) {
                let problem = Problem::MissingTrackField {
                    road: key.clone(),
                    field: f.name(),
                };
                return Err(self.invalid(format!("{key}.{}", f.name()), problem));
            }
        }
        match kind {
            RoadKind::Iso8608 => {
                node.class = road.class.map(iso_class);
                match (road.class.is_some(), road.gd_n0_m3.is_some()) {
                    (true, true) => {
                        let problem = Problem::BothGiven {
                            first: "class",
                            second: "gd_n0_m3",
                        };
                        return Err(self.invalid(format!("{key}.gd_n0_m3"), problem));
                    }
                    (false, false) => {
                        let problem = Problem::NeitherGiven {
                            first: "class",
                            second: "gd_n0_m3",
                        };
                        return Err(self.invalid(key.clone(), problem));
                    }
                    _ => {}
                }
                node.tracks = road.tracks.unwrap_or_default();
                node.coherence = road.coherence.unwrap_or_default();
                if node.tracks != TracksFile::Correlated {
                    for (k, given) in [
                        ("coherence", road.coherence.is_some()),
                        ("track_width_m", road.track_width_m.is_some()),
                    ] {
                        if given {
                            return Err(self.invalid(
                                format!("{key}.{k}"),
                                Problem::OnlyCorrelated { key: k },
                            ));
                        }
                    }
                }
                node.seed_key = seed_key(&key);
            }
            RoadKind::Pothole => {
                node.shape = match road.shape.unwrap_or_default() {
                    PotholeShapeFile::Rectangular => PotholeShape::Rectangular,
                    PotholeShapeFile::Cosine => PotholeShape::Cosine,
                };
            }
            RoadKind::Measured => {
                let Some(name) = &road.file else {
                    let problem = Problem::MissingRoadKey {
                        kind: kind.as_str(),
                        key: "file",
                    };
                    return Err(self.invalid(format!("{key}.file"), problem));
                };
                node.interpolation = match road.interpolation.unwrap_or_default() {
                    InterpolationFile::Cubic => Interpolation::Cubic,
                    InterpolationFile::Linear => Interpolation::Linear,
                };
                let path = self.dir.join(name);
                let data = MeasuredData::read(&path).map_err(|problem| StudyError::Data {
                    file: self.file.to_owned(),
                    key: format!("{key}.file"),
                    data_file: path.clone(),
                    problem: Box::new(problem),
                })?;
                node.data = Some(self.data.len());
                self.data.push(Arc::new(data));
            }
            RoadKind::Sum => {
                let parts = road.parts.as_deref().unwrap_or_default();
                if parts.is_empty() {
                    return Err(self.invalid(format!("{key}.parts"), Problem::NoParts));
                }
                if chain.len() >= MAX_DEPTH || parts.len() > 256 {
                    let problem = Problem::SumTooLarge {
                        max_depth: MAX_DEPTH,
                    };
                    return Err(self.invalid(format!("{key}.parts"), problem));
                }
                let first = self.nodes.len();
                node.children = (first, parts.len());
                self.nodes.extend(parts.iter().map(|p| Node::new(p.kind)));
                self.nodes[i] = node;
                for (p, part) in parts.iter().enumerate() {
                    chain.push(p);
                    self.fill(first + p, part, chain)?;
                    chain.pop();
                }
                return Ok(());
            }
            _ => {}
        }
        self.nodes[i] = node;
        Ok(())
    }
}

fn iso_class(c: IsoClassFile) -> IsoClass {
    match c {
        IsoClassFile::A => IsoClass::A,
        IsoClassFile::B => IsoClass::B,
        IsoClassFile::C => IsoClass::C,
        IsoClassFile::D => IsoClass::D,
        IsoClassFile::E => IsoClass::E,
        IsoClassFile::F => IsoClass::F,
        IsoClassFile::G => IsoClass::G,
        IsoClassFile::H => IsoClass::H,
    }
}

/// The numbers at the top of a road object, by [`Field`].
fn numbers_of_road(r: &RoadFile) -> Numbers {
    let mut n = [None; Field::COUNT];
    let band = r.band_cycles_per_m;
    for f in Field::ALL {
        n[f as usize] = match f {
            Field::Amplitude => r.amplitude_m,
            Field::Wavelength => r.wavelength_m,
            Field::Height => r.height_m,
            Field::Length => r.length_m,
            Field::Depth => r.depth_m,
            Field::StartS => r.start_s,
            Field::StartM => r.start_m,
            Field::GdN0 => r.gd_n0_m3,
            Field::Exponent => r.exponent,
            Field::BandLo => band.map(|b| b[0]),
            Field::BandHi => band.map(|b| b[1]),
            Field::Harmonics => r.harmonics.map(|h| h as f64),
            Field::Seed => r.seed.map(|s| s as f64),
            Field::TrackWidth => r.track_width_m,
        };
    }
    n
}

/// The numbers of `left` or `right`, by [`Field`].
fn numbers_of_track(t: &TrackFile) -> Numbers {
    let mut n = [None; Field::COUNT];
    n[Field::Amplitude as usize] = t.amplitude_m;
    n[Field::Wavelength as usize] = t.wavelength_m;
    n[Field::Height as usize] = t.height_m;
    n[Field::Length as usize] = t.length_m;
    n[Field::Depth as usize] = t.depth_m;
    n[Field::StartS as usize] = t.start_s;
    n[Field::StartM as usize] = t.start_m;
    n
}

#[cfg(test)]
mod tests {
    use super::*;

    const BASE: &str = r#""name": "t", "vehicle": {"preset": "gaz66"},
        "road": {"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.5},
        "speed_kmh": 60, "t_max_s": 5.0"#;

    fn study(extra: &str) -> Result<Study, StudyError> {
        let sep = if extra.is_empty() { "" } else { ", " };
        Study::from_json_str(
            &format!("{{{BASE}{sep}{extra}}}"),
            Path::new("studies/t.json"),
        )
    }

    fn err(text: &str) -> String {
        Study::from_json_str(text, Path::new("studies/x.json"))
            .unwrap_err()
            .to_string()
    }

    fn left(r: &RunSpec) -> TrackSpec {
        *r.road.tracks().expect("a road with tracks").0
    }

    fn right(r: &RunSpec) -> TrackSpec {
        *r.road.tracks().expect("a road with tracks").1
    }

    fn amplitude(t: TrackSpec) -> f64 {
        match t {
            TrackSpec::Sine(s) => s.amplitude_m,
            TrackSpec::ParabolicPulse(p) => p.height_m,
            other => panic!("{other:?}"),
        }
    }

    fn wavelength(t: TrackSpec) -> f64 {
        match t {
            TrackSpec::Sine(s) => s.wavelength_m,
            TrackSpec::ParabolicPulse(p) => p.length_m,
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_study_can_be_shared_between_threads() {
        fn shareable<T: Send + Sync>() {}
        shareable::<Study>();
        shareable::<RunSpec>();
        shareable::<StudyError>();
    }

    #[test]
    fn every_number_is_checked_against_its_range_in_every_run() {
        // A sweep value past a limit names the run, the key and the range.
        let e = study(r#""sweep": [{"grid": {"vehicle.k_tf": [2e5, 5e9]}}]"#)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("run 1: vehicle.k_tf (from sweep[0].grid)") && e.contains("at most 1e9 N/m"),
            "{e}"
        );
        let e = study(r#""sweep": [{"zip": {"road.left.start_s": [0.5, 1e5]}}]"#)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("run 1: road.left.start_s") && e.contains("-86400 to 86400 s"),
            "{e}"
        );
        let e = study(r#""sweep": [{"grid": {"speed_m_s": {"linspace": [10, 140, 2]}}}]"#)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("run 1: speed_m_s") && e.contains("at most 138.9 m/s"),
            "{e}"
        );
        // The ends are legal.
        let s = study(r#""sweep": [{"grid": {"speed_kmh": [500], "t_max_s": [86400], "road.amplitude_m": [-1, 1]}}]"#)
            .unwrap();
        assert_eq!(s.run_count(), 2);
        let e = study(r#""ride": {"settle_s": -1}"#)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("ride.settle_s: = -1: expected a finite time from 0 to 86400 s"),
            "{e}"
        );
        // Random roads: the band and the spectral density have upper ends too.
        let iso = |extra: &str| {
            Study::from_json_str(
                &format!(
                    r#"{{"name": "i", "vehicle": {{"preset": "gaz66"}}, "speed_kmh": 60, "t_max_s": 1,
                    "road": {{"kind": "iso8608", {extra}}}}}"#
                ),
                Path::new("i.json"),
            )
        };
        let e = iso(r#""gd_n0_m3": 2"#).unwrap_err().to_string();
        assert!(
            e.contains("road.gd_n0_m3") && e.contains("at most 1 m^3"),
            "{e}"
        );
        let e = iso(r#""class": "C", "band_cycles_per_m": [0.01, 1e4]"#)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("road.band_cycles_per_m[1]") && e.contains("1000 cycles/m"),
            "{e}"
        );
    }

    #[test]
    fn costly_or_pointless_values_warn_with_their_estimate() {
        assert!(study("").unwrap().warnings().is_empty());
        // 60 km/h for 5 s reaches 83.3 m: an obstacle at 100 m is never met.
        let s = Study::from_json_str(
            r#"{"name": "b", "vehicle": {"preset": "gaz66"}, "speed_kmh": 60, "t_max_s": 5,
               "road": {"kind": "bump", "height_m": 0.1, "length_m": 0.5, "start_m": 100},
               "sweep": [{"grid": {"t_max_s": [5, 5.5, 7]}}]}"#,
            Path::new("b.json"),
        )
        .unwrap();
        let w: Vec<String> = s.warnings().iter().map(|w| w.to_string()).collect();
        assert_eq!(w.len(), 1, "{w:?}");
        // 7 s reaches 116.7 m: runs 0 and 1 only.
        assert!(w[0].starts_with("road: 2 runs (worst: run 0)"), "{}", w[0]);
        // 5 s on a 7 m sine at 60 km/h: 8 * 83.3 / 7 = 95 events at most, no warning; a day:
        // 86400 s / 8 ms = 1.08e7 steps and 8 * (1.44e6 - 8.3) / 7 = 1.65e6 events.
        let s = study(r#""sweep": [{"grid": {"t_max_s": [86400]}}]"#).unwrap();
        let w: Vec<String> = s.warnings().iter().map(|w| w.to_string()).collect();
        assert_eq!(w.len(), 2, "{w:?}");
        assert!(w[0].contains("up to 1.1e7 integration steps"), "{}", w[0]);
        assert!(w[1].contains("up to 1.6e6 contact events"), "{}", w[1]);
        // Time series: 10 runs of 86400 / 0.5 + 1 samples of 1000 bytes are 1.73 GB.
        let ts = s.time_series_warning(10, 0.5, 1000).unwrap().to_string();
        assert!(
            ts.contains("up to 172801 samples") && ts.contains("1.7 GB"),
            "{ts}"
        );
        assert!(
            study("")
                .unwrap()
                .time_series_warning(10, 0.001, 100)
                .is_none()
        );
    }

    #[test]
    fn a_truncated_run_tabulates_only_the_road_it_meets() {
        let s = Study::from_json_str(
            r#"{"name": "i", "vehicle": {"preset": "gaz66"}, "speed_m_s": 20, "t_max_s": 100,
               "road": {"kind": "sum", "parts": [{"kind": "iso8608", "class": "C", "start_m": 5},
                                                  {"kind": "bump", "height_m": 0.1, "length_m": 1}]}}"#,
            Path::new("i.json"),
        )
        .unwrap();
        let run = s.run(0).unwrap();
        let short = run.truncated(2.0);
        let length = |r: &RunSpec| match &r.road {
            RoadSpec::Sum(p) => match &p[0] {
                RoadSpec::Iso8608 { length_m, .. } => *length_m,
                other => panic!("{other:?}"),
            },
            other => panic!("{other:?}"),
        };
        // (V t - x0) + 1 m of margin.
        assert_eq!(length(&run), 20.0 * 100.0 - 5.0 + 1.0);
        assert_eq!(
            (short.t_max_s, length(&short)),
            (2.0, 20.0 * 2.0 - 5.0 + 1.0)
        );
        assert_eq!(run.truncated(500.0), run);
    }

    #[test]
    fn no_sweep_is_one_base_run() {
        let s = study("").unwrap();
        assert_eq!(s.run_count(), 1);
        assert!(s.axes().is_empty());
        let r = s.run(0).unwrap();
        assert_eq!(r.speed_kmh(), 60.0);
        assert_eq!(r.speed_m_s, 60.0 / 3.6);
        assert_eq!(r.vehicle, Vehicle::gaz66());
        assert_eq!(left(&r), right(&r));
        assert_eq!(left(&r).start_m(), 0.5 * 60.0 / 3.6);
        assert!(r.axis_values.is_empty());
        let m = s.run(1).unwrap_err().to_string();
        assert!(
            m.contains("run 1 does not exist: the study has 1 runs"),
            "{m}"
        );
    }

    #[test]
    fn axis_values_land_in_the_run() {
        let s = study(r#""sweep": [{"grid": {"vehicle.k_tf": [100000, 200000], "road.right.amplitude_m": [0.01], "t_max_s": [2]}}]"#).unwrap();
        assert_eq!(
            s.axes(),
            ["vehicle.k_tf", "road.right.amplitude_m", "t_max_s"]
        );
        assert_eq!(s.axis_units(), ["N/m", "m", "s"]);
        let r = s.run(1).unwrap();
        assert_eq!(r.vehicle.k_tf, 200000.0);
        assert_eq!(r.vehicle.k_tr, Vehicle::gaz66().k_tr);
        assert_eq!(amplitude(right(&r)), 0.01);
        assert_eq!(amplitude(left(&r)), 0.065);
        assert_eq!(r.t_max_s, 2.0);
        assert_eq!(r.axis_values, [Some(200000.0), Some(0.01), Some(2.0)]);
    }

    #[test]
    fn start_in_seconds_uses_the_run_speed() {
        let s = study(r#""sweep": [{"grid": {"speed_kmh": [36, 72]}}, {"grid": {"speed_m_s": [5]}}, {"grid": {"road.left.start_m": [3]}}]"#).unwrap();
        assert_eq!(s.run_count(), 4);
        assert_eq!(s.axes(), ["speed_kmh", "speed_m_s", "road.left.start_m"]);
        let starts: Vec<f64> = (0..4).map(|i| left(&s.run(i).unwrap()).start_m()).collect();
        assert!(
            (starts[0] - 5.0).abs() < 1e-12 && (starts[1] - 10.0).abs() < 1e-12,
            "{starts:?}"
        );
        assert_eq!(starts[2], 2.5);
        assert_eq!(starts[3], 3.0);
        let r = s.run(2).unwrap();
        assert_eq!(r.speed_m_s, 5.0);
        assert_eq!(r.axis_values, [None, Some(5.0), None]);
        assert_eq!(right(&s.run(3).unwrap()).start_m(), 0.5 * 60.0 / 3.6);
        let r = s.run(1).unwrap();
        assert_eq!(r.speed_kmh(), 72.0);
    }

    #[test]
    fn setting_start_s_replaces_a_base_start_m() {
        let text = r#"{"name": "t", "vehicle": {"preset": "gaz66"}, "speed_m_s": 10, "t_max_s": 1,
            "road": {"kind": "parabolic_pulse", "amplitude_m": 0.05, "wavelength_m": 0.6, "start_m": 4,
                     "right": {"start_s": 1}},
            "sweep": [{"grid": {"road.start_s": [2]}}, {"grid": {"speed_kmh": [36]}}]}"#;
        let s = Study::from_json_str(text, Path::new("t.json")).unwrap();
        let r = s.run(0).unwrap();
        assert_eq!((left(&r).start_m(), right(&r).start_m()), (20.0, 10.0));
        assert_eq!(r.road.kind(), RoadKind::ParabolicPulse);
        let r = s.run(1).unwrap();
        assert_eq!(r.speed_kmh(), 36.0);
        assert!((r.speed_m_s - 10.0).abs() < 1e-12);
        assert_eq!(left(&r).start_m(), 4.0);
        let road = r.build_road();
        let (z, _) = road
            .right
            .eval(right(&r).start_m() + 0.3, ridesweep_core::Side::After);
        assert!((z - 0.05).abs() < 1e-12);
    }

    #[test]
    fn every_run_is_validated_before_the_study_loads() {
        let m = study(r#""sweep": [{"grid": {"speed_kmh": [40, 50]}}, {"grid": {"speed_kmh": {"linspace": [-10, 50, 7]}}}]"#).unwrap_err().to_string();
        assert!(m.contains("studies/t.json: run 2: speed_kmh (from sweep[1].grid): `speed_kmh` = -10: expected a finite speed greater than zero"), "{m}");
        let m = study(
            r#""sweep": [{"zip": {"vehicle.c_tf": [10, 0, -1], "vehicle.k_tf": [1, 2, 3]}}]"#,
        )
        .unwrap_err()
        .to_string();
        assert!(m.contains("run 2: vehicle.c_tf (from sweep[0].zip): vehicle parameter `c_tf` = -1 N s/m: expected a finite value of zero or more"), "{m}");
        let m = study(r#""sweep": [{"grid": {"road.right.wavelength_m": [1, 0]}}]"#)
            .unwrap_err()
            .to_string();
        assert!(
            m.contains("run 1: road.right.wavelength_m (from sweep[0].grid): `wavelength_m` = 0"),
            "{m}"
        );
        let m = study(r#""sweep": [{"sample": {"n": 10, "method": "uniform", "seed": 3, "ranges": {"t_max_s": [-1, 0]}}}]"#).unwrap_err().to_string();
        // The ends of a sample range are checked before any point is drawn.
        assert!(
            m.contains("sweep[0].sample.ranges.t_max_s: sample range [-1, 0]: `t_max_s` = -1"),
            "{m}"
        );
        let text = BASE.replace("\"speed_kmh\": 60", "\"speed_kmh\": -60");
        let m = err(&format!("{{{text}}}"));
        assert!(
            m.contains("run 0: speed_kmh (from the base study): `speed_kmh` = -60"),
            "{m}"
        );
        // An invalid base value that every run replaces is never used.
        let s = Study::from_json_str(
            &format!("{{{text}, \"sweep\": [{{\"grid\": {{\"speed_m_s\": [3]}}}}]}}"),
            Path::new("t.json"),
        );
        assert_eq!(s.unwrap().run(0).unwrap().speed_m_s, 3.0);
    }

    #[test]
    fn shape_errors_name_the_key_path() {
        let m = err(&format!("{{{}}}", BASE.replace("0.065", "\"a\"")));
        assert!(
            m.starts_with(
                "studies/x.json: road.amplitude_m: invalid type: string \"a\", expected f64"
            ),
            "{m}"
        );
        let m = err(&format!("{{{}, \"colour\": 1}}", BASE));
        assert!(
            m.contains("studies/x.json: colour: unknown field `colour`, expected one of `name`"),
            "{m}"
        );
        let m = err(&format!(
            "{{{}}}",
            BASE.replace(
                "\"preset\": \"gaz66\"",
                "\"preset\": \"gaz66\", \"k_tx\": 1"
            )
        ));
        assert!(
            m.contains("vehicle.k_tx: unknown field `k_tx`, expected one of `preset`, `m_b`"),
            "{m}"
        );
        let m = err(&format!("{{{}}}", BASE.replace("sine", "square")));
        assert!(
            m.contains("road.kind: unknown variant `square`, expected one of `sine`, `parabolic_pulse`, `iso8608`, `measured`, `bump`, `step`, `pothole`, `ramp`, `sum`"),
            "{m}"
        );
        let m = err(&format!(
            "{{{}, \"sweep\": [{{\"grid\": {{\"speed_kmh\": [1, \"x\"]}}}}]}}",
            BASE
        ));
        assert!(
            m.contains("sweep[0].grid.speed_kmh[1]: invalid type: string \"x\", expected f64"),
            "{m}"
        );
        let m = err(&format!("{{{}}}", BASE.replace(", \"t_max_s\": 5.0", "")));
        assert!(
            m.starts_with("studies/x.json: missing field `t_max_s`"),
            "{m}"
        );
        let m = err("[1, 2]");
        assert!(
            m.starts_with(
                "studies/x.json: invalid type: sequence, expected a study: a JSON object"
            ),
            "{m}"
        );
        let m = err(&format!(
            "{{{}}}",
            BASE.replace("{\"preset\": \"gaz66\"}", "[\"gaz66\"]")
        ));
        assert_eq!(
            m,
            "studies/x.json: vehicle: invalid type: sequence, expected an object"
        );
    }

    #[test]
    fn semantic_errors_say_what_to_do() {
        let m = err("{\n  \"name\": \"x\"\n  \"t_max_s\": 1\n}");
        assert_eq!(
            m,
            "studies/x.json: invalid JSON at line 3 column 3: expected `,` or `}`; fix the JSON syntax"
        );
        let m = err(&format!("{{{}, \"speed_m_s\": 3}}", BASE));
        assert!(
            m.contains(
                "speed_m_s: both `speed_kmh` and `speed_m_s` are given: keep only one of them"
            ),
            "{m}"
        );
        let m = err(&format!("{{{}}}", BASE.replace("\"speed_kmh\": 60,", "")));
        assert_eq!(
            m,
            "studies/x.json: missing: give `speed_kmh` or `speed_m_s`"
        );
        let m = err(&format!(
            "{{{}}}",
            BASE.replace("\"preset\": \"gaz66\"", "\"preset\": \"gaz67\"")
        ));
        assert_eq!(
            m,
            "studies/x.json: vehicle.preset: unknown vehicle preset `gaz67`: use one of gaz66"
        );
        let m = err(&format!(
            "{{{}}}",
            BASE.replace(
                "\"amplitude_m\": 0.065,",
                "\"left\": {\"amplitude_m\": 0.1},"
            )
        ));
        assert!(m.contains("road.amplitude_m: missing: give `road.amplitude_m` for both tracks, or `road.left.amplitude_m` and `road.right.amplitude_m`"), "{m}");
        let m = err(&format!(
            "{{{}}}",
            BASE.replace("\"start_s\": 0.5", "\"start_s\": 0.5, \"start_m\": 1")
        ));
        assert!(
            m.contains("road.start_m: both `start_s` and `start_m` are given"),
            "{m}"
        );
        let m = err(&format!(
            "{{{}, \"sweep\": [{{\"grid\": {{\"vehicle.k_tx\": [1]}}}}]}}",
            BASE
        ));
        assert!(m.contains("studies/x.json: sweep[0].grid.vehicle.k_tx: `vehicle.k_tx` is not a parameter that can be swept: use one of vehicle.m_b"), "{m}");
    }

    #[test]
    fn the_hash_ignores_layout_and_key_order() {
        let a = study("").unwrap();
        let reordered = r#"{"t_max_s": 5.0, "speed_kmh": 60, "name": "t",
            "road": {"start_s": 0.5, "wavelength_m": 7.0, "amplitude_m": 0.065, "kind": "sine"},
            "vehicle": {"preset": "gaz66"}}"#;
        let b = Study::from_json_str(reordered, Path::new("other.json")).unwrap();
        assert_eq!(a.hash, b.hash);
        assert_eq!(a.hash.len(), 64);
        assert_eq!(a.document, b.document);
        // The description neither selects nor changes results: not hashed.
        let c = study(r#""description": "changed""#).unwrap();
        assert_eq!(a.hash, c.hash);
        assert_eq!(c.description.as_deref(), Some("changed"));
        assert_eq!(a.source_text(), format!("{{{BASE}}}"));
    }

    #[test]
    fn the_hash_and_the_runs_follow_the_grid_axis_order() {
        let grid = |g: &str| study(&format!(r#""sweep": [{{"grid": {{{g}}}}}]"#)).unwrap();
        let a = grid(r#""speed_kmh": [40, 50], "road.amplitude_m": [0.03, 0.05, 0.08]"#);
        let b = grid(r#""road.amplitude_m": [0.03, 0.05, 0.08], "speed_kmh": [40, 50]"#);
        // The sorted documents are equal; the order is what tells them apart.
        assert_eq!(a.document, b.document);
        assert_ne!(a.hash, b.hash);
        assert_eq!(a.axis_order[0].axes, ["speed_kmh", "road.amplitude_m"]);
        // Run 1: speed fixed (outer), amplitude the second value; in b the other way round.
        assert_eq!(a.run(1).unwrap().axis_values, [Some(40.0), Some(0.05)]);
        assert_eq!(b.run(1).unwrap().axis_values, [Some(0.03), Some(50.0)]);
        // A single-axis grid records no order: its hash is that of the document alone.
        assert!(grid(r#""speed_kmh": [40, 50]"#).axis_order.is_empty());
    }

    #[test]
    fn critical_speed_blocks_keep_the_file_axis_order() {
        let s = study(
            r#""sweep": [{"grid": {"road.wavelength_m": [6, 8], "road.amplitude_m": [0.03, 0.05]},
                "critical_speed": {"speed_kmh": [20, 80]}}]"#,
        )
        .unwrap();
        let c = &s.critical_blocks()[0];
        assert_eq!(c.axes(), ["road.wavelength_m", "road.amplitude_m"]);
        // Wavelength is the outer loop: combination 1 keeps the first wavelength.
        assert_eq!(
            c.combination(1).unwrap().axis_values,
            [Some(6.0), Some(0.05)]
        );
        let at = c.study_at(30.0).unwrap();
        assert_eq!(at.axes(), ["road.wavelength_m", "road.amplitude_m"]);
        assert_eq!(at.run(1).unwrap().axis_values, [Some(6.0), Some(0.05)]);
    }

    #[test]
    fn speed_in_kmh_is_reported_exactly() {
        let s = study(r#""sweep": [{"grid": {"speed_kmh": {"range": [1, 200, 1]}}}]"#).unwrap();
        for r in s.runs(0..s.run_count()) {
            let r = r.unwrap();
            assert_eq!(r.speed_kmh(), r.axis_values[0].unwrap());
        }
    }

    fn repo(dir: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../..")
            .join(dir)
    }

    #[test]
    fn every_bad_study_is_refused_with_its_message() {
        let dir = repo("tests/bad_studies");
        let expected: serde_json::Map<String, Value> =
            serde_json::from_str(&std::fs::read_to_string(dir.join("expected.json")).unwrap())
                .unwrap();
        let mut files: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .filter(|n| n.ends_with(".json") && n != "expected.json")
            .collect();
        files.sort();
        let listed: Vec<&String> = expected.keys().collect();
        assert_eq!(
            files.iter().collect::<Vec<_>>(),
            listed,
            "every bad study needs an entry in expected.json"
        );
        for (name, wanted) in &expected {
            // The study's own path (data files are found beside it), shown as given.
            let path = dir.join(name);
            let text = std::fs::read_to_string(&path).unwrap();
            let message = match Study::from_json_str(&text, &path) {
                Ok(s) => panic!("{name} loaded with {} runs", s.run_count()),
                Err(e) => e.to_string(),
            };
            if std::env::var_os("RIDESWEEP_PRINT_BAD").is_some() {
                println!("{name}: {message}");
            }
            for w in wanted.as_array().unwrap() {
                let w = w.as_str().unwrap();
                assert!(message.contains(w), "{name}: `{w}` is not in: {message}");
            }
            assert!(!message.ends_with('.'), "{message}");
            let prefix = format!("{}: ", path.display());
            assert!(message.starts_with(&prefix), "{message}");
        }
        let m = Study::load(&dir.join("no_such_file.json"))
            .unwrap_err()
            .to_string();
        assert!(
            m.contains("no_such_file.json: cannot read the study file"),
            "{m}"
        );
    }

    #[test]
    fn every_example_study_loads_and_expands() {
        let dir = repo("studies");
        let counts = [
            ("always-contact.json", 6),
            ("asymmetric.json", 18),
            ("bump-on-iso.json", 9),
            ("centered.json", 1 + 2 * 3 * 4),
            ("critical-speed.json", 0),
            ("iso-class-c.json", 5),
            ("kerb.json", 9),
            ("lhs.json", 1000),
            ("measured.json", 3),
            ("morris.json", 40 * 9),
            ("overnight.json", 1_000_000),
            ("paper-pulse.json", 10),
            ("paper-sine.json", 6),
            ("pothole.json", 9),
            ("ride-comfort.json", 7),
            ("sobol.json", 256 * 10),
            ("tyre-envelope.json", 81),
            ("vehicle-sweep.json", 24),
        ];
        let mut files: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .filter(|n| n.ends_with(".json"))
            .collect();
        files.sort();
        assert_eq!(
            files,
            counts.map(|(n, _)| n),
            "every example needs a run count here"
        );
        for (name, count) in counts {
            let s = Study::load(&dir.join(name)).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(s.run_count(), count, "{name}");
            assert_eq!(s.name, name.trim_end_matches(".json"));
            if count == 0 {
                // Searches only: nine combinations of amplitude and wavelength.
                assert_eq!(s.critical_blocks()[0].combination_count(), 9, "{name}");
                continue;
            }
            let last = s.run(count - 1).unwrap();
            assert_eq!(last.run_id, count - 1);
            assert_eq!(last.axis_values.len(), s.axes().len());
            assert!(last.axis_values.iter().all(Option::is_some), "{name}");
        }

        let sine = Study::load(&dir.join("paper-sine.json")).unwrap();
        assert_eq!(sine.axes(), ["speed_kmh"]);
        let speeds: Vec<f64> = sine.runs(0..6).map(|r| r.unwrap().speed_kmh()).collect();
        assert_eq!(speeds, [40.0, 50.0, 60.0, 70.0, 80.0, 90.0]);
        let r = sine.run(0).unwrap();
        assert_eq!(
            (
                r.road.kind(),
                amplitude(left(&r)),
                wavelength(left(&r)),
                r.t_max_s
            ),
            (RoadKind::Sine, 0.065, 7.0, 5.0)
        );
        assert!((left(&r).start_m() - 0.5 * 40.0 / 3.6).abs() < 1e-12);

        let pulse = Study::load(&dir.join("paper-pulse.json")).unwrap();
        let speeds: Vec<f64> = pulse.runs(0..10).map(|r| r.unwrap().speed_kmh()).collect();
        assert_eq!(
            speeds,
            [5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0, 45.0, 50.0]
        );
        assert_eq!(pulse.run(0).unwrap().road.kind(), RoadKind::ParabolicPulse);

        let asym = Study::load(&dir.join("asymmetric.json")).unwrap();
        let r = asym.run(1).unwrap();
        assert_eq!((amplitude(left(&r)), amplitude(right(&r))), (0.065, 0.03));
        assert!((right(&r).start_m() - 0.6 * 40.0 / 3.6).abs() < 1e-12);

        let vs = Study::load(&dir.join("vehicle-sweep.json")).unwrap();
        assert_eq!(vs.axes(), ["vehicle.k_tf", "vehicle.c_tf", "speed_kmh"]);
        let r = vs.run(7).unwrap();
        assert_eq!(
            (r.vehicle.k_tf, r.vehicle.c_tf, r.speed_kmh()),
            (200000.0, 1250.0, 50.0)
        );

        let always = Study::load(&dir.join("always-contact.json")).unwrap();
        let r = always.run(2).unwrap();
        assert_eq!(r.contact, ContactModel::Always);
        assert_eq!(r.settings().contact, ContactModel::Always);
        assert_eq!(sine.run(2).unwrap().settings(), Settings::default());

        let iso = Study::load(&dir.join("iso-class-c.json")).unwrap();
        assert_eq!(iso.axes(), ["road.seed"]);
        assert_eq!(iso.axis_units(), ["1"]);
        let seeds: Vec<u64> = iso
            .runs(0..5)
            .map(|r| match r.unwrap().road {
                RoadSpec::Iso8608 {
                    road,
                    seed,
                    length_m,
                } => {
                    assert_eq!(road.gd_n0_m3, 256e-6);
                    assert_eq!(
                        road.tracks,
                        TrackCorrelation::Correlated(Coherence::Isotropic { track_width_m: 1.8 })
                    );
                    assert!((road.start_m - 0.2 * 60.0 / 3.6).abs() < 1e-12);
                    assert!((length_m - (5.0 * 60.0 / 3.6 - road.start_m + 1.0)).abs() < 1e-9);
                    seed
                }
                other => panic!("{other:?}"),
            })
            .collect();
        let mut distinct = seeds.clone();
        distinct.dedup();
        assert_eq!(distinct.len(), 5, "{seeds:?}");

        let measured = Study::load(&dir.join("measured.json")).unwrap();
        let r = measured.run(0).unwrap();
        let RoadSpec::Measured {
            data,
            start_m,
            interpolation,
        } = &r.road
        else {
            panic!("{:?}", r.road)
        };
        assert_eq!(
            (data.x_m.len(), *start_m, *interpolation),
            (801, 0.0, Interpolation::Linear)
        );
        assert!(!data.tracks_identical());
        let road = r.build_road();
        assert!(!road.tracks_identical());
        // Level lead-in (the spline's ringing from the rough part dies out within metres).
        let (z, dz) = road.left.eval(2.0, ridesweep_core::Side::After);
        assert!(z.abs() < 1e-15 && dz.abs() < 1e-15, "{z} {dz}");

        let sum = Study::load(&dir.join("bump-on-iso.json")).unwrap();
        assert_eq!(sum.axes(), ["road.parts[1].height_m", "speed_kmh"]);
        let r = sum.run(4).unwrap();
        let RoadSpec::Sum(parts) = &r.road else {
            panic!()
        };
        assert_eq!(parts[0].kind(), RoadKind::Iso8608);
        let (TrackSpec::Bump(b), _) = parts[1].tracks().unwrap() else {
            panic!()
        };
        assert_eq!(b.height_m, 0.05);
        assert!((b.start_m - 40.0 / 3.6).abs() < 1e-12);
        // Every speed meets the same random road.
        let seed_of = |r: &RunSpec| match &r.road {
            RoadSpec::Sum(p) => match p[0] {
                RoadSpec::Iso8608 { seed, .. } => seed,
                _ => panic!(),
            },
            _ => panic!(),
        };
        assert_eq!(seed_of(&sum.run(0).unwrap()), seed_of(&sum.run(8).unwrap()));

        let kerb = Study::load(&dir.join("kerb.json")).unwrap();
        let r = kerb.run(3).unwrap();
        assert_eq!(
            r.road.tracks().unwrap(),
            (
                &TrackSpec::Step(Step::new(0.1, 2.0).unwrap()),
                &TrackSpec::Step(Step::new(0.0, 2.0).unwrap())
            )
        );
        let pothole = Study::load(&dir.join("pothole.json")).unwrap();
        let r = pothole.run(8).unwrap();
        let (TrackSpec::Pothole(l), TrackSpec::Pothole(p)) = r.road.tracks().unwrap() else {
            panic!()
        };
        assert_eq!(
            (l.depth_m, p.depth_m, p.shape),
            (0.0, 0.09, PotholeShape::Rectangular)
        );

        let lhs = Study::load(&dir.join("lhs.json")).unwrap();
        let again = Study::load(&dir.join("lhs.json")).unwrap();
        assert_eq!(lhs.run(123).unwrap(), again.run(123).unwrap());
        let r = lhs.run(123).unwrap();
        assert!(
            (20.0..100.0).contains(&r.speed_kmh())
                && (150000.0..350000.0).contains(&r.vehicle.k_tf)
        );
    }

    fn iso(r: &RunSpec) -> (Iso8608, u64, f64) {
        match &r.road {
            RoadSpec::Iso8608 {
                road,
                seed,
                length_m,
            } => (*road, *seed, *length_m),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn random_road_settings_sweep_by_path() {
        let text = r#"{"name": "t", "vehicle": {"preset": "gaz66", "b": 0.8}, "speed_kmh": 36, "t_max_s": 2,
            "road": {"kind": "iso8608", "class": "C", "seed": 4, "tracks": "correlated", "start_m": 3, "harmonics": 200},
            "sweep": [{"grid": {"road.gd_n0_m3": [1e-4], "road.band_cycles_per_m[1]": [3], "road.harmonics": [100], "road.exponent": [2.5]}},
                      {"grid": {"road.seed": [4, 5], "speed_kmh": [18, 36]}},
                      {"grid": {"road.track_width_m": [1.5], "road.start_s": [0.5]}}]}"#;
        let s = Study::from_json_str(text, Path::new("t.json")).unwrap();
        assert_eq!(s.run_count(), 6);
        assert_eq!(
            s.axis_units(),
            ["m^3", "cycles/m", "1", "1", "1", "km/h", "m", "s"]
        );
        let (road, seed, length) = iso(&s.run(0).unwrap());
        assert_eq!(road.gd_n0_m3, 1e-4, "setting gd_n0_m3 replaces the class");
        assert_eq!(road.band_cycles_per_m, [0.01, 3.0]);
        assert_eq!((road.harmonics, road.exponent), (100, 2.5));
        assert_eq!(
            road.tracks,
            TrackCorrelation::Correlated(Coherence::Isotropic { track_width_m: 1.6 })
        );
        assert_eq!((road.start_m, length), (3.0, 10.0 * 2.0 - 3.0 + 1.0));
        // The run seed depends on the study seed and the road's place only.
        let seeds: Vec<u64> = (1..5).map(|i| iso(&s.run(i).unwrap()).1).collect();
        assert_eq!(seeds[0], seed);
        assert_eq!(seeds[0], seeds[1]);
        assert_eq!(seeds[2], seeds[3]);
        assert_ne!(seeds[0], seeds[2]);
        // Pinned: the derivation of the module documentation.
        assert_eq!(seed, SplitMix64::new(seed_key("road") ^ 4).next_u64());
        assert_eq!(
            seed_key("road"),
            0xf262_d708_7033_563b,
            "{:#x}",
            seed_key("road")
        );
        let (road, _, _) = iso(&s.run(5).unwrap());
        assert_eq!(road.harmonics, 200);
        assert_eq!(road.start_m, 5.0);
        assert_eq!(
            road.tracks,
            TrackCorrelation::Correlated(Coherence::Isotropic { track_width_m: 1.5 })
        );
        let built = s.run(5).unwrap().build_road();
        assert!(!built.tracks_identical());
        assert_eq!(built.left.zero_before_m(), 5.0);
    }

    #[test]
    fn sums_take_settings_by_part_and_seeds_by_place() {
        let text = r#"{"name": "t", "vehicle": {"preset": "gaz66"}, "speed_m_s": 10, "t_max_s": 2,
            "road": {"kind": "sum", "parts": [
                {"kind": "bump", "height_m": 0.05, "length_m": 0.5, "start_m": 4, "left": {"height_m": 0.07}},
                {"kind": "iso8608", "class": "B", "seed": 1},
                {"kind": "sum", "parts": [{"kind": "iso8608", "class": "B", "seed": 1}, {"kind": "ramp", "height_m": 0.1, "length_m": 2}]}
            ]},
            "sweep": [{"grid": {"road.parts[0].left.height_m": [0.08], "road.parts[2].parts[1].height_m": [0.2]}},
                      {"grid": {"road.parts[1].seed": [2]}}]}"#;
        let s = Study::from_json_str(text, Path::new("t.json")).unwrap();
        assert_eq!(
            s.axes(),
            [
                "road.parts[0].left.height_m",
                "road.parts[2].parts[1].height_m",
                "road.parts[1].seed"
            ]
        );
        let parts = |r: &RunSpec| match &r.road {
            RoadSpec::Sum(p) => p.clone(),
            other => panic!("{other:?}"),
        };
        let r = s.run(0).unwrap();
        let p = parts(&r);
        let (TrackSpec::Bump(l), TrackSpec::Bump(rt)) = p[0].tracks().unwrap() else {
            panic!()
        };
        assert_eq!((l.height_m, rt.height_m), (0.08, 0.05));
        let RoadSpec::Sum(inner) = &p[2] else {
            panic!()
        };
        let (TrackSpec::Ramp(ramp), _) = inner[1].tracks().unwrap() else {
            panic!()
        };
        assert_eq!(ramp.height_m, 0.2);
        // Two random roads with one study seed at two places are two roads.
        let (_, a, _) = match &p[1] {
            RoadSpec::Iso8608 {
                road,
                seed,
                length_m,
            } => (road, *seed, length_m),
            _ => panic!(),
        };
        let b = match &inner[0] {
            RoadSpec::Iso8608 { seed, .. } => *seed,
            _ => panic!(),
        };
        assert_ne!(a, b);
        let c = match &parts(&s.run(1).unwrap())[1] {
            RoadSpec::Iso8608 { seed, .. } => *seed,
            _ => panic!(),
        };
        assert_ne!(a, c);
        let road = r.build_road();
        assert!(!road.tracks_identical(), "the bump differs per track");
        let (z, _) = road.left.eval(4.25, ridesweep_core::Side::After);
        let (zr, _) = road.right.eval(4.25, ridesweep_core::Side::After);
        assert!((z - zr - 0.03).abs() < 1e-12, "{z} {zr}");
        let mut kinks = vec![];
        road.left.kinks(f64::NEG_INFINITY, 100.0, &mut kinks);
        assert!(kinks.contains(&4.0) && kinks.contains(&4.5) && kinks.contains(&2.0));

        // Paths that this road does not have.
        for (axis, hint) in [
            ("road.parts[5].height_m", "road.parts[0].height_m"),
            ("road.parts[1].height_m", "road.parts[1].seed"),
            (
                "road.parts[1].left.start_s",
                "road.parts[2].parts[1].left.height_m",
            ),
            ("road.height_m", "road.parts[0].length_m"),
        ] {
            let bad = text.replace("road.parts[1].seed", axis);
            let m = Study::from_json_str(&bad, Path::new("t.json"))
                .unwrap_err()
                .to_string();
            assert!(
                m.contains(&format!("`{axis}` is not a parameter that can be swept"))
                    && m.contains(hint),
                "{m}"
            );
        }
        // A sum of parts that are the same on both tracks is one shared profile.
        let same = r#"{"name": "t", "vehicle": {"preset": "gaz66"}, "speed_m_s": 10, "t_max_s": 2,
            "road": {"kind": "sum", "parts": [{"kind": "iso8608", "class": "A"}, {"kind": "step", "height_m": 0.02, "start_m": 1}]}}"#;
        let s = Study::from_json_str(same, Path::new("t.json")).unwrap();
        assert!(s.run(0).unwrap().build_road().tracks_identical());
    }

    #[test]
    fn road_objects_refuse_keys_of_other_kinds() {
        let m = |road: &str| {
            let text = format!(
                r#"{{"name": "t", "vehicle": {{"preset": "gaz66"}}, "speed_m_s": 10, "t_max_s": 2, "road": {road}}}"#
            );
            Study::from_json_str(&text, Path::new("t.json"))
                .map(|_| String::new())
                .unwrap_or_else(|e| e.to_string())
        };
        let e = m(r#"{"kind": "iso8608", "class": "A", "left": {"start_m": 1}}"#);
        assert!(
            e.contains("road.left: `left` is not a setting of a `iso8608` road"),
            "{e}"
        );
        let e = m(r#"{"kind": "step", "height_m": 0.1, "left": {"length_m": 1}}"#);
        assert!(
            e.contains("road.left.length_m: `length_m` is not a setting of a `step` road: use height_m, start_s, start_m"),
            "{e}"
        );
        let e = m(r#"{"kind": "sum", "parts": [{"kind": "bump", "height_m": 0.1}]}"#);
        assert!(
            e.contains(
                "road.parts[0].length_m: missing: give `road.parts[0].length_m` for both tracks"
            ),
            "{e}"
        );
        let e = m(r#"{"kind": "sum", "parts": [[1, 2]]}"#);
        assert!(
            e.contains("road.parts[0]: invalid type: sequence, expected an object"),
            "{e}"
        );
        let e = m(r#"{"kind": "iso8608"}"#);
        assert!(
            e.contains("road: missing: give `class` or `gd_n0_m3`"),
            "{e}"
        );
        let e = m(r#"{"kind": "measured"}"#);
        assert!(
            e.contains("road.file: missing: a `measured` road needs `file`"),
            "{e}"
        );
        let e = m(r#"{"kind": "iso8608", "class": "A", "coherence": "isotropic"}"#);
        assert!(
            e.contains("road.coherence: `coherence` applies to correlated tracks only"),
            "{e}"
        );
        let e = m(r#"{"kind": "iso8608", "class": "A", "harmonics": 0}"#);
        assert!(
            e.contains("road.harmonics (from the base study): `harmonics` = 0"),
            "{e}"
        );
        let e = m(r#"{"kind": "iso8608", "class": "A", "seed": 18446744073709551615}"#);
        assert!(e.contains("road.seed (from the base study)"), "{e}");
        let e = m(r#"{"kind": "iso8608", "gd_n0_m3": -1}"#);
        assert!(
            e.contains("road.gd_n0_m3 (from the base study): `gd_n0_m3` = -1"),
            "{e}"
        );
        let e = m(
            r#"{"kind": "iso8608", "gd_n0_m3": 1e-4, "tracks": "correlated", "track_width_m": 0}"#,
        );
        assert!(
            e.contains("road.track_width_m (from the base study): `track_width_m` = 0"),
            "{e}"
        );
        let deep = r#"{"kind": "sum", "parts": [{"kind": "sum", "parts": [{"kind": "sum", "parts": [{"kind": "sum", "parts": [{"kind": "sum", "parts": [{"kind": "step", "height_m": 0.1}]}]}]}]}]}"#;
        let e = m(deep);
        assert!(e.contains("sums nest at most 4 deep"), "{e}");
        assert_eq!(
            m(r#"{"kind": "ramp", "height_m": 0.1, "length_m": 2, "right": {"height_m": -0.1}}"#),
            ""
        );
    }

    #[test]
    fn ride_block_sets_seat_and_a_window_of_whole_sine_cycles() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../studies");
        let s = Study::load(&dir.join("ride-comfort.json")).unwrap();
        let r = s.run(2).unwrap(); // 40 km/h
        let ride = r.settings().ride.unwrap();
        assert_eq!((ride.seat_x_m, ride.seat_y_m), (1.1, 0.45));
        let (t0, t1, cycles) = ride.window.unwrap();
        let v = 40.0 / 3.6;
        let period = 4.0 / v;
        // The rear axle meets the road at 0.5 s + wheelbase / V; then 2 s of settling.
        assert!((t0 - (0.5 + 3.3 / v + 2.0)).abs() < 1e-12, "{t0}");
        assert!(t1 <= 8.0 && 8.0 - t1 < period);
        assert!(((t1 - t0) / period - f64::from(cycles)).abs() < 1e-9);
        // No ride block: no ride metrics.
        let plain = Study::load(&dir.join("paper-sine.json")).unwrap();
        assert_eq!(plain.run(0).unwrap().settings().ride, None);
    }

    #[test]
    fn the_tyre_envelope_is_read_checked_hashed_and_sweepable() {
        let point = study("").unwrap();
        assert_eq!(point.run(0).unwrap().tyre, Tyre::Point);
        let named = study(r#""tyre": {"envelope": "point"}"#).unwrap();
        assert_eq!(named.run(0).unwrap().tyre, Tyre::Point);
        let s = study(r#""tyre": {"envelope": "moving_average", "length_m": 0.3}"#).unwrap();
        let r = s.run(0).unwrap();
        assert_eq!(r.tyre, Tyre::MovingAverage { length_m: 0.3 });
        assert_ne!(s.hash, point.hash);
        // The run's road is the envelope: a sine of 7 m seen over 0.3 m is scaled by its sinc.
        let road = r.build_road();
        let x = r.speed_m_s * 0.5 + 7.0 / 4.0;
        let e = (std::f64::consts::PI * 0.3 / 7.0).sin() / (std::f64::consts::PI * 0.3 / 7.0);
        assert!((road.left.eval(x, ridesweep_core::Side::After).0 - 0.065 * e).abs() < 1e-15);
        assert_eq!(
            point
                .run(0)
                .unwrap()
                .build_road()
                .left
                .eval(x, ridesweep_core::Side::After)
                .0,
            0.065
        );
        let swept = study(
            r#""tyre": {"envelope": "moving_average", "length_m": 0.3},
               "sweep": [{"grid": {"tyre.length_m": [0.1, 0.25]}}]"#,
        )
        .unwrap();
        assert_eq!(
            swept.run(1).unwrap().tyre,
            Tyre::MovingAverage { length_m: 0.25 }
        );
        let m = study(
            r#""tyre": {"envelope": "moving_average", "length_m": 0.3},
               "sweep": [{"grid": {"tyre.length_m": [0.1, 1.5]}}]"#,
        )
        .unwrap_err()
        .to_string();
        assert!(
            m.contains("tyre.length_m") && m.contains("at most 1 m"),
            "{m}"
        );
        for bad in [
            r#""tyre": {"envelope": "moving_average", "length_m": 0}"#,
            r#""tyre": {"envelope": "moving_average", "length_m": -0.2}"#,
        ] {
            let m = study(bad).unwrap_err().to_string();
            assert!(
                m.contains("tyre.length_m") && m.contains("greater than 0"),
                "{m}"
            );
        }
        let m = study(r#""tyre": {"envelope": "moving_average"}"#)
            .unwrap_err()
            .to_string();
        assert!(m.contains("length_m"), "{m}");
        let m = study(r#""tyre": {"envelope": "point", "length_m": 0.3}"#)
            .unwrap_err()
            .to_string();
        assert!(m.contains("length_m"), "{m}");
        // A point contact has no contact length to sweep.
        let m = study(r#""sweep": [{"grid": {"tyre.length_m": [0.2]}}]"#)
            .unwrap_err()
            .to_string();
        assert!(m.contains("tyre.length_m"), "{m}");
    }

    #[test]
    fn contact_is_unilateral_unless_the_study_says_always() {
        let s = study("").unwrap();
        let r = s.run(0).unwrap();
        assert_eq!(r.contact, ContactModel::Unilateral);
        assert_eq!(r.settings(), Settings::default());
        let s = study(r#""contact": "always""#).unwrap();
        let r = s.run(0).unwrap();
        assert_eq!(r.settings().contact, ContactModel::Always);
        assert_eq!(
            Settings {
                contact: ContactModel::Unilateral,
                ..r.settings()
            },
            Settings::default()
        );
    }

    #[test]
    fn solver_keys_set_the_settings_are_hashed_swept_and_checked() {
        let base = study("").unwrap();
        let s = study(r#""solver": {"step_s": 0.004, "nodes": 6}"#).unwrap();
        assert_eq!(
            s.run(0).unwrap().settings(),
            Settings {
                points_per_wavelength: 32.0,
                ..Settings::exponential(0.004, 6)
            }
        );
        assert_ne!(s.hash, base.hash, "solver settings are part of the hash");
        assert_eq!(
            study(r#""solver": {}"#).unwrap().run(0).unwrap().settings(),
            Settings::default()
        );
        let s = study(
            r#""solver": {"points_per_wavelength": 64}, "sweep": [{"grid": {"solver.step_s": [0.008, 0.0005], "solver.nodes": [5, 8]}}]"#,
        )
        .unwrap();
        let r = s.run(3).unwrap().settings();
        assert_eq!(
            r.method,
            ridesweep_core::Method::Exponential {
                step_s: 0.0005,
                nodes: 8
            }
        );
        assert_eq!(r.points_per_wavelength, 64.0);
        for (extra, want) in [
            (
                r#""solver": {"step_s": 0.02}"#,
                "run 0: solver.step_s (from the base study): `step_s` = 0.02: expected a step in (0, 0.01] s",
            ),
            (
                r#""sweep": [{"grid": {"solver.nodes": [5, 9]}}]"#,
                "run 1: solver.nodes (from sweep[0].grid): `nodes` = 9: expected a whole number of interpolation nodes from 2 to 8",
            ),
            (
                r#""solver": {"nodes": 4.5}"#,
                "solver.nodes (from the base study)",
            ),
            (
                r#""solver": {"points_per_wavelength": 0}"#,
                "solver.points_per_wavelength (from the base study): `points_per_wavelength` = 0",
            ),
            (r#""solver": {"step": 0.001}"#, "step"),
        ] {
            let m = study(extra).unwrap_err().to_string();
            assert!(m.contains(want), "{extra}: {m}");
        }
    }

    fn write_parquet(path: &Path, x: Vec<f64>, zl: Vec<Option<f32>>, zr: Vec<f64>) {
        use arrow_array::{ArrayRef, Float32Array, Float64Array, RecordBatch};
        let batch = RecordBatch::try_from_iter([
            ("x_m", Arc::new(Float64Array::from(x)) as ArrayRef),
            ("z_left_m", Arc::new(Float32Array::from(zl)) as ArrayRef),
            ("z_right_m", Arc::new(Float64Array::from(zr)) as ArrayRef),
            (
                "note",
                Arc::new(Float64Array::from(vec![0.0; 3])) as ArrayRef,
            ),
        ])
        .unwrap();
        let file = std::fs::File::create(path).unwrap();
        let mut w = parquet::arrow::ArrowWriter::try_new(file, batch.schema(), None).unwrap();
        w.write(&batch).unwrap();
        w.close().unwrap();
    }

    #[test]
    fn measured_roads_read_csv_and_parquet_beside_the_study() {
        let dir = tempfile::tempdir().unwrap();
        let study_path = dir.path().join("s.json");
        let load = |file: &str, extra: &str| {
            let text = format!(
                r#"{{"name": "t", "vehicle": {{"preset": "gaz66"}}, "speed_m_s": 10, "t_max_s": 1,
                    "road": {{"kind": "measured", "file": "{file}"{extra}}}}}"#
            );
            Study::from_json_str(&text, &study_path)
        };
        let measured = |s: &Study| match s.run(0).unwrap().road {
            RoadSpec::Measured {
                data,
                start_m,
                interpolation,
            } => (data, start_m, interpolation),
            other => panic!("{other:?}"),
        };
        std::fs::create_dir(dir.path().join("d")).unwrap();
        std::fs::write(
            dir.path().join("d/p.csv"),
            "# a comment\n\n z_right_m , x_m,z_left_m\n0.0, 0, 0\n0.01,1.0,0.02\n# another\n0,2,0.0\n",
        )
        .unwrap();
        let s = load("d/p.csv", r#", "start_s": 0.5, "interpolation": "linear""#).unwrap();
        let (data, start, interpolation) = measured(&s);
        assert_eq!(&*data.x_m, &[0.0, 1.0, 2.0]);
        assert_eq!(&*data.z_left_m, &[0.0, 0.02, 0.0]);
        assert_eq!(&*data.z_right_m, &[0.0, 0.01, 0.0]);
        assert_eq!((start, interpolation), (5.0, Interpolation::Linear));
        let road = s.run(0).unwrap().build_road();
        assert_eq!(
            road.left.eval(5.5, ridesweep_core::Side::After),
            (0.01, 0.02)
        );
        assert_eq!(
            road.right.eval(8.0, ridesweep_core::Side::After),
            (0.0, 0.0)
        );
        // The hash covers the data.
        let before = s.hash.clone();
        std::fs::write(
            dir.path().join("d/p.csv"),
            "x_m,z_left_m,z_right_m\n0,0,0\n1,0.03,0.01\n2,0,0\n",
        )
        .unwrap();
        let again = load("d/p.csv", r#", "start_s": 0.5, "interpolation": "linear""#).unwrap();
        assert_ne!(again.hash, before);

        write_parquet(
            &dir.path().join("p.parquet"),
            vec![0.0, 0.5, 1.5],
            vec![Some(0.0), Some(0.25), Some(0.0)],
            vec![0.0, 0.5, 0.0],
        );
        let s = load("p.parquet", "").unwrap();
        let (data, start, interpolation) = measured(&s);
        assert_eq!(&*data.z_left_m, &[0.0, 0.25, 0.0]);
        assert_eq!(&*data.z_right_m, &[0.0, 0.5, 0.0]);
        assert_eq!((start, interpolation), (0.0, Interpolation::Linear));

        let err = |file: &str| load(file, "").unwrap_err().to_string();
        write_parquet(
            &dir.path().join("null.pq"),
            vec![0.0, 0.5, 1.5],
            vec![Some(0.0), None, Some(0.0)],
            vec![0.0, 0.5, 0.0],
        );
        let e = err("null.pq");
        assert!(
            e.contains("road.file: ") && e.contains("null.pq: row 2: `z_left_m` is null"),
            "{e}"
        );
        write_parquet(
            &dir.path().join("unsorted.parquet"),
            vec![0.0, 1.5, 0.5],
            vec![Some(0.0); 3],
            vec![0.0; 3],
        );
        let e = err("unsorted.parquet");
        assert!(
            e.contains("row 3: x_m = 0.5 is not greater than x_m = 1.5 on the row before"),
            "{e}"
        );
        std::fs::write(dir.path().join("junk.parquet"), "not parquet").unwrap();
        assert!(err("junk.parquet").contains("cannot read it as Parquet"));
        std::fs::write(dir.path().join("p.txt"), "x_m,z_left_m,z_right_m\n").unwrap();
        assert!(err("p.txt").contains("cannot tell the format from the extension `txt`"));
        for (body, want) in [
            (
                "x_m,z_left_m,z_right_m\n0,0,0\n",
                "1 samples: give at least two",
            ),
            (
                "x_m,z_left_m,z_right_m\n0,0,0\n1,0\n",
                "line 3: 2 fields: expected 3",
            ),
            (
                "x_m,z_left_m,z_right_m\n0,0,0\n1,0,zero\n",
                "line 3: `z_right_m` = `zero` is not a number",
            ),
            ("# only a comment\n", "no header line"),
            (
                "x_m,z_left_m,z_right_m,extra\n",
                "line 1: header `x_m,z_left_m,z_right_m,extra`",
            ),
            (
                "x_m,z_left_m,z_right_m\n0,0,0\n-1,0,inf\n",
                "line 3: `z_right_m` = inf is not a finite number",
            ),
        ] {
            std::fs::write(dir.path().join("bad.csv"), body).unwrap();
            let e = err("bad.csv");
            assert!(e.contains(want), "{body:?}: {e}");
        }
        // A start that would merge samples after rounding.
        std::fs::write(
            dir.path().join("fine.csv"),
            "x_m,z_left_m,z_right_m\n0,0,0\n1e-9,0,0\n",
        )
        .unwrap();
        let e = load("fine.csv", r#", "start_m": 1e9"#)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("run 0: road.start_m (from the base study): `start_m` = 1000000000"),
            "{e}"
        );
    }

    #[test]
    #[ignore = "timing, run with --ignored --nocapture"]
    fn time_per_run() {
        let s = study(r#""sweep": [{"grid": {"speed_kmh": {"linspace": [20, 100, 100]}, "road.amplitude_m": {"linspace": [0.01, 0.1, 100]}, "road.wavelength_m": {"linspace": [1, 10, 100]}}}, {"sample": {"n": 100000, "method": "lhs", "seed": 1, "ranges": {"speed_kmh": [20, 100], "vehicle.k_tf": [1e5, 3e5], "road.left.start_s": [0, 1]}}}]"#).unwrap();
        let t = std::time::Instant::now();
        let mut acc = 0.0;
        for id in 0..1_000_000 {
            acc += s.run(id).unwrap().speed_m_s;
        }
        let grid = t.elapsed().as_secs_f64();
        let t = std::time::Instant::now();
        for id in 1_000_000..1_100_000 {
            acc += s.run(id).unwrap().speed_m_s;
        }
        let lhs = t.elapsed().as_secs_f64() * 10.0;
        let t = std::time::Instant::now();
        let again = Study::from_json_str(s.source_text(), Path::new("t.json")).unwrap();
        println!(
            "grid {:.3} us/run, lhs {:.3} us/run, load {:.3} s for {} runs ({acc})",
            grid,
            lhs,
            t.elapsed().as_secs_f64(),
            again.run_count()
        );
    }

    #[test]
    fn a_million_runs_expand_in_microseconds_each() {
        let s = study(r#""sweep": [{"grid": {"speed_kmh": {"linspace": [20, 100, 100]}, "road.amplitude_m": {"linspace": [0.01, 0.1, 100]}, "road.wavelength_m": {"linspace": [1, 10, 100]}}}]"#).unwrap();
        assert_eq!(s.run_count(), 1_000_000);
        let r = s.run(999_999).unwrap();
        assert_eq!(r.axis_values, [Some(100.0), Some(0.1), Some(10.0)]);
        let r = s.run(10_101).unwrap();
        assert_eq!(
            (amplitude(left(&r)), wavelength(right(&r))),
            (0.01 + 0.09 / 99.0, 1.0 + 9.0 / 99.0)
        );
    }
}

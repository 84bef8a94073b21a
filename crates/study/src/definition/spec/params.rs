//! The numeric content of a study before validation ([`Params`]: the base run, or the base run
//! with a sweep's values applied by typed setters) and its resolution into a [`RunSpec`].

use std::sync::Arc;

use ridesweep_core::ride::RideSettings;
use ridesweep_core::road::SplitMix64;
use ridesweep_core::road::iso8608::{DEFAULT_BAND_CYCLES_PER_M, DEFAULT_HARMONICS, MAX_HARMONICS};
use ridesweep_core::solver::ContactModel;
use ridesweep_core::{
    Bump, Coherence, Interpolation, Iso8608, IsoClass, ParabolicPulse, ParamError, Pothole,
    PotholeShape, Ramp, Settings, Sine, Step, TrackCorrelation, Tyre, Vehicle,
};
use sha2::{Digest, Sha256};

use crate::definition::file::{CoherenceFile, RoadKind, TracksFile};
use crate::definition::path::{
    Field, Level, RideKey, RoadAt, SolverKey, Target, TextField, TextTarget,
};
use crate::definition::spec::limits;
use crate::definition::spec::limits::MAX_SEED;
use crate::definition::spec::measured::MeasuredData;
use crate::definition::spec::road::*;
use crate::definition::spec::run::*;

/// The numeric settings of one level of a road object, by [`Field`]; `None` where not given.
pub(super) type Numbers = [Option<f64>; Field::COUNT];

/// One road object of the study, before validation of its numbers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Node {
    pub(super) kind: RoadKind,
    /// Indexed by [`Level`]: both tracks, left, right.
    pub(super) levels: [Numbers; 3],
    /// `iso8608`: the class, until a sweep sets `gd_n0_m3`.
    pub(super) class: Option<IsoClass>,
    pub(super) tracks: TracksFile,
    pub(super) coherence: CoherenceFile,
    pub(super) shape: PotholeShape,
    pub(super) interpolation: Interpolation,
    /// `measured`: index of its data in [`Study::data`].
    pub(super) data: Option<usize>,
    /// `sum`: `(first, count)` of its parts in the node list.
    pub(super) children: (usize, usize),
    /// `iso8608`: [`seed_key`] of its path.
    pub(super) seed_key: u64,
}

impl Node {
    pub(super) fn new(kind: RoadKind) -> Self {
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

    pub(super) fn get(&self, level: Level, field: Field) -> Option<f64> {
        self.levels[level as usize][field as usize]
    }

    /// A track setting: the track's own value, else the one for both tracks, with its level.
    pub(super) fn pick(&self, level: Level, field: Field) -> Option<(f64, Level)> {
        self.get(level, field)
            .map(|v| (v, level))
            .or_else(|| self.get(Level::Both, field).map(|v| (v, Level::Both)))
    }
}

/// The key of a random road's path for its run seeds (module documentation).
pub(super) fn seed_key(path: &str) -> u64 {
    let digest = Sha256::digest(format!("ridesweep iso8608 road {path}").as_bytes());
    let mut first = [0u8; 8];
    first.copy_from_slice(&digest[..8]);
    u64::from_le_bytes(first)
}

/// Speed as given.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Speed {
    Kmh(f64),
    MS(f64),
}

/// The numeric content of a study document, before validation: the base run, or the base
/// run with a sweep's values applied.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Params {
    pub(super) speed: Speed,
    pub(super) t_max_s: f64,
    /// The road objects; the first is `road`, the parts of a sum lie side by side.
    pub(super) road: Vec<Node>,
    pub(super) vehicle: Vehicle,
    pub(super) contact: ContactModel,
    pub(super) ride: Option<crate::definition::file::RideFile>,
    /// The contact length [m] of a `moving_average` tyre envelope; `None` for a point contact.
    pub(super) tyre_length_m: Option<f64>,
    /// A `tyre.envelope` axis set `point`: the run has a point contact whatever the length.
    pub(super) point_contact: bool,
    /// The parameters the study's `vehicle` object gives (a vehicle file's included), applied
    /// again over the preset a `vehicle.preset` axis sets.
    pub(super) vehicle_overrides: Arc<[(&'static str, f64)]>,
    /// `solver`: step_s, nodes, points_per_wavelength, as given.
    pub(super) solver: [Option<f64>; 3],
}

/// A value that fails validation: the key it sits at and the core's verdict.
pub(super) type Rejection = (Target, ParamError);

/// `value` checked against the range of run setting `name` ([`limits`]).
pub(super) fn in_range(target: Target, name: &'static str, value: f64) -> Result<f64, Rejection> {
    limits::check_setting(name, value).map_err(|e| (target, e))
}

/// `value` as a whole number in `lo ..= hi`.
pub(super) fn whole(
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
pub(super) fn node_at(road: &[Node], chain: &[u8]) -> Option<usize> {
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

/// Every axis path of a study whose road is `road` (and `tyre.length_m` when `tyre_envelope`,
/// the keys of `ride` when `ride`).
pub(super) fn valid_targets(road: &[Node], tyre_envelope: bool, ride: bool) -> Vec<Target> {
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
        for f in TextField::ALL {
            if kind.keys().contains(&f.key()) {
                out.push(Target::Text(TextTarget::Road(at, f)));
            }
        }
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
    out.push(Target::Text(TextTarget::VehiclePreset));
    if tyre_envelope {
        // The moving-average runs of an envelope axis take the study's contact length.
        out.push(Target::TyreLength);
        out.push(Target::Text(TextTarget::TyreEnvelope));
    }
    out.push(Target::Text(TextTarget::Contact));
    out.extend(SolverKey::ALL.map(Target::Solver));
    if ride {
        out.extend(RideKey::ALL.map(Target::Ride));
    }
    out
}

/// The solver settings of a run: the defaults with the study's `solver` keys, checked.
pub(super) fn solver_settings(given: &[Option<f64>; 3]) -> Result<(f64, usize, f64), Rejection> {
    use ridesweep_core::solver::{DEFAULT_NODES, DEFAULT_STEP_S, MAX_STEP_S, MIN_STEP_S};
    let step_s = given[0].unwrap_or(DEFAULT_STEP_S);
    if !(MIN_STEP_S..=MAX_STEP_S).contains(&step_s) {
        return Err((
            Target::Solver(SolverKey::StepS),
            ParamError::Setting {
                name: "step_s",
                value: step_s,
                expected: "a step from 1e-6 to 0.01 s",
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
    pub(super) fn apply(&mut self, target: Target, value: f64) {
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
            Target::Ride(key) => {
                let ride = self
                    .ride
                    .as_mut()
                    .expect("ride axes are valid with a ride block only");
                match key {
                    RideKey::SeatX => ride.seat_x_m = value,
                    RideKey::SeatY => ride.seat_y_m = value,
                    RideKey::Settle => ride.settle_s = value,
                }
            }
            Target::Text(_) => unreachable!("text-valued axes are set by apply_text"),
        }
    }

    /// Sets the text `value` (one of `target`'s choices, checked at load) at a text-valued
    /// axis path, as setting it into the JSON document would: `road.class` replaces a
    /// `gd_n0_m3`; `vehicle.preset` takes the preset with the study's vehicle parameters on
    /// top (so apply it before numeric vehicle axes); settings meant for other values (a
    /// `track_width_m` for correlated tracks, the length of a moving-average envelope) are
    /// kept but unused by a run whose value does not need them.
    pub(super) fn apply_text(&mut self, target: TextTarget, value: &'static str) {
        let bad = || -> ! { unreachable!("`{value}` is checked at load against the choices") };
        match target {
            TextTarget::Contact => {
                self.contact = match value {
                    "unilateral" => ContactModel::Unilateral,
                    "always" => ContactModel::Always,
                    _ => bad(),
                }
            }
            TextTarget::TyreEnvelope => {
                self.point_contact = match value {
                    "point" => true,
                    "moving_average" => false,
                    _ => bad(),
                }
            }
            TextTarget::VehiclePreset => {
                let mut vehicle = Vehicle::preset(value).unwrap_or_else(|| bad());
                for (name, v) in self.vehicle_overrides.iter() {
                    vehicle.set(name, *v).expect("a parameter of the file type");
                }
                self.vehicle = vehicle;
            }
            TextTarget::Road(at, field) => {
                let i = node_at(&self.road, at.chain()).expect("axis targets are checked at load");
                let node = &mut self.road[i];
                match field {
                    TextField::Class => {
                        let class = match value {
                            "A" => IsoClass::A,
                            "B" => IsoClass::B,
                            "C" => IsoClass::C,
                            "D" => IsoClass::D,
                            "E" => IsoClass::E,
                            "F" => IsoClass::F,
                            "G" => IsoClass::G,
                            "H" => IsoClass::H,
                            _ => bad(),
                        };
                        node.class = Some(class);
                        node.levels[Level::Both as usize][Field::GdN0 as usize] = None;
                    }
                    TextField::Tracks => {
                        node.tracks = match value {
                            "identical" => TracksFile::Identical,
                            "independent" => TracksFile::Independent,
                            "correlated" => TracksFile::Correlated,
                            _ => bad(),
                        }
                    }
                    TextField::Coherence => {
                        node.coherence = match value {
                            "isotropic" => CoherenceFile::Isotropic,
                            _ => bad(),
                        }
                    }
                    TextField::Shape => {
                        node.shape = match value {
                            "rectangular" => PotholeShape::Rectangular,
                            "cosine" => PotholeShape::Cosine,
                            _ => bad(),
                        }
                    }
                    TextField::Interpolation => {
                        node.interpolation = match value {
                            "linear" => Interpolation::Linear,
                            "cubic" => Interpolation::Cubic,
                            _ => bad(),
                        }
                    }
                }
            }
        }
    }

    /// Checks every value and resolves the run.
    pub(super) fn resolve(
        &self,
        run_id: u64,
        (axis_values, axis_texts): (Vec<Option<f64>>, Vec<Option<&'static str>>),
        data: &[Arc<MeasuredData>],
    ) -> Result<RunSpec, Rejection> {
        let (speed_m_s, given_kmh) = match self.speed {
            Speed::Kmh(v) => (in_range(Target::SpeedKmh, "speed_kmh", v)? / 3.6, Some(v)),
            Speed::MS(v) => (in_range(Target::SpeedMS, "speed_m_s", v)?, None),
        };
        let t_max_s = in_range(Target::TMax, "t_max_s", self.t_max_s)?;
        // Both report an out-of-range parameter by its name (else the body mass is named).
        let on_vehicle = |e: ParamError| match e {
            ParamError::OutOfRange { name, .. } => (Target::Vehicle(name), e),
            _ => (Target::Vehicle("m_b"), e),
        };
        self.vehicle.validate().map_err(on_vehicle)?;
        limits::check_vehicle_all(&self.vehicle).map_err(|(name, e)| (Target::Vehicle(name), e))?;
        limits::check_static_deflections(&self.vehicle).map_err(on_vehicle)?;
        let tyre = match self.tyre_length_m {
            Some(length_m) if !self.point_contact => Tyre::MovingAverage { length_m },
            _ => Tyre::Point,
        };
        if let Tyre::MovingAverage { length_m } = tyre {
            // At least 1 mm (README, "Limits"); the core checks the rest.
            limits::check_tyre_length(length_m).map_err(|e| (Target::TyreLength, e))?;
        }
        tyre.validate().map_err(|e| (Target::TyreLength, e))?;
        let run = RunContext {
            speed_m_s,
            t_max_s,
            vehicle: &self.vehicle,
            data,
        };
        let road = self.road_spec(0, RoadAt::top(Level::Both, Field::Amplitude), &run)?;
        let (step_s, nodes, points_per_wavelength) = solver_settings(&self.solver)?;
        if let Some(r) = &self.ride {
            for (key, value) in RideKey::ALL
                .into_iter()
                .zip([r.seat_x_m, r.seat_y_m, r.settle_s])
            {
                let range = limits::ride_setting(key.key()).expect("a ride key");
                if !range.contains(value) {
                    let e = ParamError::Setting {
                        name: key.key(),
                        value,
                        expected: range.expected,
                    };
                    return Err((Target::Ride(key), e));
                }
            }
        }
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
            axis_texts,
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
            settle_s: self.ride.map(|r| r.settle_s),
        })
    }

    /// Start distance [m] of one level of road object `node` and the target it came from.
    pub(super) fn start(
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
    pub(super) fn road_spec(
        &self,
        i: usize,
        at: RoadAt,
        run: &RunContext<'_>,
    ) -> Result<RoadSpec, Rejection> {
        let node = &self.road[i];
        // Every number of the object in its range, at the level it is given.
        for level in [Level::Both, Level::Left, Level::Right] {
            for f in Field::ALL {
                if let Some(v) = node.get(level, f) {
                    limits::check_road_setting(node.kind, f.name(), v)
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

/// The steady-state window of a periodic road: whole cycles from `settle_s` after the last
/// wheel meets a sine road (both tracks the same wavelength; at `t = 0` when the road begins
/// before the run) up to `t_max_s`; `None` for other roads or when not one cycle fits.
pub(super) fn steady_window(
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
    // A road that begins before the run (a negative start) is under the wheels at `t = 0`,
    // the vehicle at rest in equilibrium on it, not in the steady state of the road: the
    // settling time counts from then, and the window never reaches back before the run.
    let meets_s = ((l.start_m.max(r.start_m) + wheelbase_m) / speed_m_s).max(0.0);
    let t0 = meets_s + settle_s;
    let cycles = ((t_max_s - t0) / period).floor();
    (cycles >= 1.0).then_some((t0, t0 + cycles * period, cycles as u32))
}

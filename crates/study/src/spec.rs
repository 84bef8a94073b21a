//! A loaded, validated study and its runs, each built on demand from its run id.
//!
//! Loading parses the file twice from its text: once into a [`serde_json::Value`] (syntax
//! errors, with line and column; this is [`Study::document`]) and once into the typed
//! [`StudyFile`] through `serde_path_to_error` (shape errors, with the key path). The base run
//! becomes a small typed parameter set; an axis value is applied to a copy of it by a typed
//! setter, which is what the JSON document would say after setting the value at the axis path
//! (setting `speed_kmh` replaces a base `speed_m_s` and vice versa; setting `road.start_s`
//! replaces a `road.start_m` at the same level). Every run is then resolved and checked
//! before [`Study::load`] returns.

use std::fmt::Write as _;
use std::ops::Range;
use std::path::{Path, PathBuf};

use ridesweep_core::{ParabolicPulse, ParamError, Profile, Road, Sine, Vehicle};
use serde_json::Value;
use sha2::{Digest, Sha256};

use crate::error::{Problem, StudyError};
use crate::expand::{Block, Columns, Field, Level, Target};
use crate::file::{RoadKind, StudyFile, TrackFile};

/// Most runs a study may expand to.
pub const MAX_RUNS: u64 = 100_000_000;

/// Start of a track's profile as given: a time or a distance.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Start {
    /// `start_s` [s]: the distance is `start_s * speed_m_s` (MODEL.md section 7).
    Seconds(f64),
    /// `start_m` [m].
    Metres(f64),
}

/// The settings of one level of `road` (top, left or right); `None` where not given.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct TrackLevel {
    amplitude_m: Option<f64>,
    wavelength_m: Option<f64>,
    start: Option<Start>,
}

/// Speed as given.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Speed {
    Kmh(f64),
    MS(f64),
}

/// The numeric content of a study document, before validation: the base run, or the base
/// run with a sweep's values applied.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Params {
    speed: Speed,
    t_max_s: f64,
    kind: RoadKind,
    /// Indexed by [`Level`]: both tracks, left, right.
    levels: [TrackLevel; 3],
    vehicle: Vehicle,
}

/// A value that fails validation: the key it sits at and the core's verdict.
type Rejection = (Target, ParamError);

fn positive(
    target: Target,
    name: &'static str,
    value: f64,
    expected: &'static str,
) -> Result<f64, Rejection> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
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

impl Params {
    /// Sets the value at an axis path, as setting it into the JSON document would.
    fn apply(&mut self, target: Target, value: f64) {
        match target {
            Target::SpeedKmh => self.speed = Speed::Kmh(value),
            Target::SpeedMS => self.speed = Speed::MS(value),
            Target::TMax => self.t_max_s = value,
            Target::Road(level, field) => {
                let l = &mut self.levels[level as usize];
                match field {
                    Field::Amplitude => l.amplitude_m = Some(value),
                    Field::Wavelength => l.wavelength_m = Some(value),
                    Field::StartS => l.start = Some(Start::Seconds(value)),
                    Field::StartM => l.start = Some(Start::Metres(value)),
                }
            }
            Target::Vehicle(name) => self
                .vehicle
                .set(name, value)
                .expect("axis targets are vehicle parameters"),
        }
    }

    /// A track setting: the track's own value, else the one for both tracks, with its level.
    fn pick<T: Copy>(
        &self,
        track: Level,
        get: impl Fn(&TrackLevel) -> Option<T>,
    ) -> Option<(T, Level)> {
        get(&self.levels[track as usize])
            .map(|v| (v, track))
            .or_else(|| get(&self.levels[Level::Both as usize]).map(|v| (v, Level::Both)))
    }

    /// Resolves one track into metres and checks it with the core's profile constructors.
    fn track(&self, track: Level, speed_m_s: f64) -> Result<TrackSpec, Rejection> {
        let (amplitude_m, amplitude_level) = self
            .pick(track, |l| l.amplitude_m)
            .expect("checked at load");
        let (wavelength_m, wavelength_level) = self
            .pick(track, |l| l.wavelength_m)
            .expect("checked at load");
        let (start, start_level) = self
            .pick(track, |l| l.start)
            .unwrap_or((Start::Metres(0.0), Level::Both));
        let (start_m, start_target) = match start {
            Start::Metres(m) => (m, Target::Road(start_level, Field::StartM)),
            Start::Seconds(s) => {
                let target = Target::Road(start_level, Field::StartS);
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
                (s * speed_m_s, target)
            }
        };
        let checked = match self.kind {
            RoadKind::Sine => Sine::new(amplitude_m, wavelength_m, start_m).map(|_| ()),
            RoadKind::ParabolicPulse => {
                ParabolicPulse::new(amplitude_m, wavelength_m, start_m).map(|_| ())
            }
        };
        checked.map_err(|e| {
            let target = match &e {
                ParamError::Setting {
                    name: "amplitude_m",
                    ..
                } => Target::Road(amplitude_level, Field::Amplitude),
                ParamError::Setting {
                    name: "wavelength_m",
                    ..
                } => Target::Road(wavelength_level, Field::Wavelength),
                _ => start_target,
            };
            (target, e)
        })?;
        Ok(TrackSpec {
            amplitude_m,
            wavelength_m,
            start_m,
        })
    }

    /// Checks every value and resolves the run.
    fn resolve(&self, run_id: u64, axis_values: Vec<Option<f64>>) -> Result<RunSpec, Rejection> {
        let expected = "a finite speed greater than zero";
        let (speed_m_s, given_kmh) = match self.speed {
            Speed::Kmh(v) => (
                positive(Target::SpeedKmh, "speed_kmh", v, expected)? / 3.6,
                Some(v),
            ),
            Speed::MS(v) => (positive(Target::SpeedMS, "speed_m_s", v, expected)?, None),
        };
        let t_max_s = positive(
            Target::TMax,
            "t_max_s",
            self.t_max_s,
            "a finite duration greater than zero",
        )?;
        self.vehicle.validate().map_err(|e| {
            let name = match &e {
                ParamError::OutOfRange { name, .. } => *name,
                // `validate` only reports out-of-range values; name the body mass otherwise.
                _ => "m_b",
            };
            (Target::Vehicle(name), e)
        })?;
        let left = self.track(Level::Left, speed_m_s)?;
        let right = self.track(Level::Right, speed_m_s)?;
        Ok(RunSpec {
            run_id,
            axis_values,
            vehicle: self.vehicle,
            road: RoadSpec {
                kind: self.kind,
                left,
                right,
            },
            speed_m_s,
            t_max_s,
            given_kmh,
        })
    }
}

/// One track of a resolved run, in metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackSpec {
    /// Amplitude (sine) or height (pulse) `q` [m].
    pub amplitude_m: f64,
    /// Wavelength (sine) or length (pulse) `L` [m].
    pub wavelength_m: f64,
    /// Start distance `x0` [m]; a start given in seconds is multiplied by the run's speed.
    pub start_m: f64,
}

impl TrackSpec {
    fn profile(&self, kind: RoadKind) -> Box<dyn Profile> {
        // The values were checked when the run was built; construct directly so that this
        // cannot fail.
        match kind {
            RoadKind::Sine => Box::new(Sine {
                amplitude_m: self.amplitude_m,
                wavelength_m: self.wavelength_m,
                start_m: self.start_m,
            }),
            RoadKind::ParabolicPulse => Box::new(ParabolicPulse {
                height_m: self.amplitude_m,
                length_m: self.wavelength_m,
                start_m: self.start_m,
            }),
        }
    }
}

/// The road of a resolved run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoadSpec {
    /// Profile shape of both tracks.
    pub kind: RoadKind,
    /// Left track (wheels 1 and 3).
    pub left: TrackSpec,
    /// Right track (wheels 2 and 4).
    pub right: TrackSpec,
}

impl RoadSpec {
    /// The core road of this specification.
    pub fn build(&self) -> Road {
        Road::new(self.left.profile(self.kind), self.right.profile(self.kind))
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
    /// The speed in km/h when the study gave it so, to report it without rounding.
    given_kmh: Option<f64>,
}

impl RunSpec {
    /// The road of this run, ready for [`ridesweep_core::RunInput`].
    pub fn build_road(&self) -> Road {
        self.road.build()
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
    /// Lower-case hex SHA-256 of `serde_json::to_string(&document)`: the same for two files
    /// that differ only in whitespace and key order.
    pub hash: String,
    text: String,
    base: Params,
    blocks: Vec<Block>,
    /// First run id of each block.
    starts: Vec<u64>,
    run_count: u64,
    columns: Columns,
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

    /// Parses and validates a study from its text; `path` is used in messages only.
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

        let document = canonical(document);
        let canonical_text = serde_json::to_string(&document).expect("a JSON value serialises");
        let mut hash = String::with_capacity(64);
        for byte in Sha256::digest(canonical_text.as_bytes()) {
            write!(hash, "{byte:02x}").expect("writing to a string");
        }

        let base = base_params(&study, &file)?;
        let mut columns = Columns::default();
        let mut blocks = Vec::with_capacity(study.sweep.len());
        let mut starts = Vec::with_capacity(study.sweep.len());
        let mut run_count: u64 = if study.sweep.is_empty() { 1 } else { 0 };
        for (index, block) in study.sweep.iter().enumerate() {
            let block = Block::build(index, block, &file, &mut columns)?;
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

        let study = Study {
            path: file,
            name: study.name,
            description: study.description,
            document,
            hash,
            text: text.to_owned(),
            base,
            blocks,
            starts,
            run_count,
            columns,
        };
        study.validate_runs()?;
        Ok(study)
    }

    /// Builds every run once, so that a study that loads has no invalid run.
    fn validate_runs(&self) -> Result<(), StudyError> {
        for run_id in 0..self.run_count {
            self.build(run_id, false)?;
        }
        Ok(())
    }

    /// Number of runs.
    pub fn run_count(&self) -> u64 {
        self.run_count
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
        let mut params = self.base;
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
            .resolve(run_id, axis_values)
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
            "invalid type: {}, expected a study: a JSON object with name, vehicle, road, speed_kmh or speed_m_s, t_max_s and optionally sweep",
            kind_of(document)
        );
        return Err(StudyError::Shape {
            file: file.to_owned(),
            key: String::new(),
            message,
        });
    }
    for key in ["vehicle", "road"] {
        object(key, &document[key])?;
    }
    for key in ["left", "right"] {
        object(&format!("road.{key}"), &document["road"][key])?;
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

/// The base run of a study file: vehicle preset with overrides, road levels, speed, duration.
fn base_params(study: &StudyFile, file: &Path) -> Result<Params, StudyError> {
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

    let road = &study.road;
    let level = |prefix: &str,
                 amplitude_m,
                 wavelength_m,
                 start_s,
                 start_m|
     -> Result<TrackLevel, StudyError> {
        let start = match (start_s, start_m) {
            (Some(s), None) => Some(Start::Seconds(s)),
            (None, Some(m)) => Some(Start::Metres(m)),
            (None, None) => None,
            (Some(_), Some(_)) => {
                return Err(invalid(
                    &format!("{prefix}start_m"),
                    Problem::BothGiven {
                        first: "start_s",
                        second: "start_m",
                    },
                ));
            }
        };
        Ok(TrackLevel {
            amplitude_m,
            wavelength_m,
            start,
        })
    };
    let track = |prefix: &str, t: &Option<TrackFile>| {
        let t = t.clone().unwrap_or_default();
        level(prefix, t.amplitude_m, t.wavelength_m, t.start_s, t.start_m)
    };
    let levels = [
        level(
            "road.",
            road.amplitude_m,
            road.wavelength_m,
            road.start_s,
            road.start_m,
        )?,
        track("road.left.", &road.left)?,
        track("road.right.", &road.right)?,
    ];
    // Amplitude and wavelength must be given for each track, at the top or per track.
    let given = |field: Field, l: &TrackLevel| match field {
        Field::Amplitude => l.amplitude_m.is_some(),
        _ => l.wavelength_m.is_some(),
    };
    for (field, name) in [
        (Field::Amplitude, "amplitude_m"),
        (Field::Wavelength, "wavelength_m"),
    ] {
        let [both, left, right] = &levels;
        if !(given(field, both) || (given(field, left) && given(field, right))) {
            let problem = Problem::MissingTrackField { field: name };
            return Err(invalid(&format!("road.{name}"), problem));
        }
    }

    Ok(Params {
        speed,
        t_max_s: study.t_max_s,
        kind: road.kind,
        levels,
        vehicle,
    })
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

    #[test]
    fn a_study_can_be_shared_between_threads() {
        fn shareable<T: Send + Sync>() {}
        shareable::<Study>();
        shareable::<RunSpec>();
        shareable::<StudyError>();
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
        assert_eq!(r.road.left, r.road.right);
        assert_eq!(r.road.left.start_m, 0.5 * 60.0 / 3.6);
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
        assert_eq!(r.road.right.amplitude_m, 0.01);
        assert_eq!(r.road.left.amplitude_m, 0.065);
        assert_eq!(r.t_max_s, 2.0);
        assert_eq!(r.axis_values, [Some(200000.0), Some(0.01), Some(2.0)]);
    }

    #[test]
    fn start_in_seconds_uses_the_run_speed() {
        let s = study(r#""sweep": [{"grid": {"speed_kmh": [36, 72]}}, {"grid": {"speed_m_s": [5]}}, {"grid": {"road.left.start_m": [3]}}]"#).unwrap();
        assert_eq!(s.run_count(), 4);
        assert_eq!(s.axes(), ["speed_kmh", "speed_m_s", "road.left.start_m"]);
        let starts: Vec<f64> = (0..4)
            .map(|i| s.run(i).unwrap().road.left.start_m)
            .collect();
        assert!(
            (starts[0] - 5.0).abs() < 1e-12 && (starts[1] - 10.0).abs() < 1e-12,
            "{starts:?}"
        );
        assert_eq!(starts[2], 2.5);
        assert_eq!(starts[3], 3.0);
        let r = s.run(2).unwrap();
        assert_eq!(r.speed_m_s, 5.0);
        assert_eq!(r.axis_values, [None, Some(5.0), None]);
        assert_eq!(s.run(3).unwrap().road.right.start_m, 0.5 * 60.0 / 3.6);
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
        assert_eq!((r.road.left.start_m, r.road.right.start_m), (20.0, 10.0));
        assert_eq!(r.road.kind, RoadKind::ParabolicPulse);
        let r = s.run(1).unwrap();
        assert_eq!(r.speed_kmh(), 36.0);
        assert!((r.speed_m_s - 10.0).abs() < 1e-12);
        assert_eq!(r.road.left.start_m, 4.0);
        let road = r.build_road();
        let (z, _) = road
            .right
            .eval(r.road.right.start_m + 0.3, ridesweep_core::Side::After);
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
        assert!(m.contains("run 0: t_max_s (from sweep[0].sample)"), "{m}");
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
            m.contains("road.kind: unknown variant `square`, expected `sine` or `parabolic_pulse`"),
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
        let c = study(r#""description": "changed""#).unwrap();
        assert_ne!(a.hash, c.hash);
        assert_eq!(c.description.as_deref(), Some("changed"));
        assert_eq!(a.source_text(), format!("{{{BASE}}}"));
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
            let path = Path::new("tests/bad_studies").join(name);
            let text = std::fs::read_to_string(dir.join(name)).unwrap();
            let message = match Study::from_json_str(&text, &path) {
                Ok(s) => panic!("{name} loaded with {} runs", s.run_count()),
                Err(e) => e.to_string(),
            };
            for w in wanted.as_array().unwrap() {
                let w = w.as_str().unwrap();
                assert!(message.contains(w), "{name}: `{w}` is not in: {message}");
            }
            assert!(!message.ends_with('.'), "{message}");
            assert!(message.starts_with("tests/bad_studies/"), "{message}");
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
            ("asymmetric.json", 18),
            ("lhs.json", 1000),
            ("overnight.json", 1_000_000),
            ("paper-pulse.json", 10),
            ("paper-sine.json", 6),
            ("vehicle-sweep.json", 24),
        ];
        let mut files: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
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
                r.road.kind,
                r.road.left.amplitude_m,
                r.road.left.wavelength_m,
                r.t_max_s
            ),
            (RoadKind::Sine, 0.065, 7.0, 5.0)
        );
        assert!((r.road.left.start_m - 0.5 * 40.0 / 3.6).abs() < 1e-12);

        let pulse = Study::load(&dir.join("paper-pulse.json")).unwrap();
        let speeds: Vec<f64> = pulse.runs(0..10).map(|r| r.unwrap().speed_kmh()).collect();
        assert_eq!(
            speeds,
            [5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0, 45.0, 50.0]
        );
        assert_eq!(pulse.run(0).unwrap().road.kind, RoadKind::ParabolicPulse);

        let asym = Study::load(&dir.join("asymmetric.json")).unwrap();
        let r = asym.run(1).unwrap();
        assert_eq!(
            (r.road.left.amplitude_m, r.road.right.amplitude_m),
            (0.065, 0.03)
        );
        assert!((r.road.right.start_m - 0.6 * 40.0 / 3.6).abs() < 1e-12);

        let vs = Study::load(&dir.join("vehicle-sweep.json")).unwrap();
        assert_eq!(vs.axes(), ["vehicle.k_tf", "vehicle.c_tf", "speed_kmh"]);
        let r = vs.run(7).unwrap();
        assert_eq!(
            (r.vehicle.k_tf, r.vehicle.c_tf, r.speed_kmh()),
            (200000.0, 1250.0, 50.0)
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
            (r.road.left.amplitude_m, r.road.right.wavelength_m),
            (0.01 + 0.09 / 99.0, 1.0 + 9.0 / 99.0)
        );
    }
}

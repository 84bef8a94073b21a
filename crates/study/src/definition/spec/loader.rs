//! The base run of a study file: the typed file turned into [`Params`], road objects checked
//! and their data files read ([`RoadLoader`]).

use std::path::Path;
use std::sync::Arc;

use ridesweep_core::solver::ContactModel;
use ridesweep_core::{Interpolation, IsoClass, PotholeShape};

use crate::definition::error::{Problem, StudyError};
use crate::definition::file::{
    ContactFile, InterpolationFile, IsoClassFile, PotholeShapeFile, RoadFile, RoadKind, StudyFile,
    TrackFile, TracksFile, TyreFile,
};
use crate::definition::path::{Field, Level, MAX_DEPTH, road_path};
use crate::definition::spec::limits;
use crate::definition::spec::measured::MeasuredData;
use crate::definition::spec::params::*;

/// The base run of a study file: vehicle preset with overrides, road objects, speed,
/// duration, contact model; and the samples of its measured roads.
pub(super) fn base_params(
    study: &StudyFile,
    file: &Path,
) -> Result<(Params, Vec<Arc<MeasuredData>>), StudyError> {
    let invalid = |key: &str, problem: Problem| StudyError::Invalid {
        file: file.to_owned(),
        key: key.to_owned(),
        problem,
    };

    let vehicle = crate::definition::vehicle::build(&study.vehicle, file, "vehicle")?;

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
        for (key, value) in [
            ("seat_x_m", r.seat_x_m),
            ("seat_y_m", r.seat_y_m),
            ("settle_s", r.settle_s),
        ] {
            let range = limits::ride_setting(key).expect("a ride key");
            if !range.contains(value) {
                let problem = Problem::OutOfRange {
                    value,
                    expected: range.expected,
                };
                return Err(invalid(&format!("ride.{key}"), problem));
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
        point_contact: false,
        vehicle_overrides: study.vehicle.overrides().collect(),
        solver: study
            .solver
            .map(|s| [s.step_s, s.nodes, s.points_per_wavelength])
            .unwrap_or_default(),
    };
    Ok((params, loader.data))
}

/// Turns the road objects of a study file into [`Node`]s, checking their keys and reading
/// their data files.
pub(super) struct RoadLoader<'a> {
    pub(super) file: &'a Path,
    /// Directory against which data files are resolved.
    pub(super) dir: &'a Path,
    pub(super) nodes: Vec<Node>,
    pub(super) data: Vec<Arc<MeasuredData>>,
}

impl RoadLoader<'_> {
    pub(super) fn invalid(&self, key: String, problem: Problem) -> StudyError {
        StudyError::Invalid {
            file: self.file.to_owned(),
            key,
            problem,
        }
    }

    /// Fills node `i` from `road`, at the `parts` indices `chain`.
    pub(super) fn fill(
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
        // Whole numbers as written: past 2^53 they would round to other integers as numbers
        // (a seed past it would run another road; a harmonics count would be misquoted).
        for (name, value, expected) in [
            (
                "seed",
                road.seed,
                "a whole number from 0 to 2^53 (9007199254740992)",
            ),
            (
                "harmonics",
                road.harmonics,
                "a whole number of harmonics from 1 to 100000",
            ),
        ] {
            if let Some(value) = value
                && value > limits::MAX_SEED as u64
            {
                let problem = Problem::WholeOutOfRange { value, expected };
                return Err(self.invalid(format!("{key}.{name}"), problem));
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

pub(super) fn iso_class(c: IsoClassFile) -> IsoClass {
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
pub(super) fn numbers_of_road(r: &RoadFile) -> Numbers {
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
pub(super) fn numbers_of_track(t: &TrackFile) -> Numbers {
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

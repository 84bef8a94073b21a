//! The study file as written: serde and JSON Schema types, one per JSON object.
//!
//! Every struct denies unknown fields, so a misspelt key is an error and never a silent
//! default. These types only describe the shape of the file; [`crate::Study`] turns them into
//! validated runs.

use std::borrow::Cow;
use std::fmt;
use std::marker::PhantomData;

use schemars::{JsonSchema, Schema, SchemaGenerator};
use serde::Deserialize;
use serde::de::{self, Deserializer, MapAccess, Visitor};

use crate::definition::path::Target;
use crate::definition::values::AxisValues;

/// A study file (STUDY.md): the base run and what to vary.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(
    deny_unknown_fields,
    expecting = "a study: a JSON object with name, vehicle, road, speed_kmh or speed_m_s, t_max_s and optionally contact and sweep"
)]
#[schemars(title = "ridesweep study")]
pub struct StudyFile {
    /// Name of the study; the default output directory is `results/<name>/`.
    pub name: String,
    /// What the study is about, free text.
    #[serde(default)]
    pub description: Option<String>,
    /// The vehicle: a preset plus parameter overrides.
    pub vehicle: VehicleFile,
    /// The road under both tracks, with optional per-track overrides.
    pub road: RoadFile,
    /// Speed of the base run [km/h]; give this or `speed_m_s`.
    #[serde(default)]
    pub speed_kmh: Option<f64>,
    /// Speed of the base run [m/s]; give this or `speed_kmh`.
    #[serde(default)]
    pub speed_m_s: Option<f64>,
    /// Simulated duration of every run [s], greater than zero.
    pub t_max_s: f64,
    /// How the tyres meet the road: `unilateral` (the default, MODEL.md) or `always` (the
    /// classic always-in-contact linear model).
    #[serde(default)]
    pub contact: Option<ContactFile>,
    /// Ride metrics (ISO 2631-1 `Wk`-weighted RMS, VDV, crest factor at the centre of mass and
    /// a seat point; steady-state metrics over whole cycles of periodic roads). Absent: those
    /// columns are null.
    #[serde(default)]
    pub ride: Option<RideFile>,
    /// How a wheel sees the road under it: `{"envelope": "point"}` (the default, MODEL.md) or
    /// `{"envelope": "moving_average", "length_m": 0.3}`, the mean of the track over the
    /// contact length centred under the wheel (`tyre.length_m` is sweepable).
    #[serde(default)]
    pub tyre: Option<TyreFile>,
    /// Solver settings (every key optional; absent keys keep the defaults). Part of the study
    /// hash like the physics: they change the results, if only within their accuracy.
    #[serde(default)]
    pub solver: Option<SolverFile>,
    /// Extra outputs: `{"time_series": {"runs": [..] | {"every": k}, "sample_dt_s": ..}}`,
    /// typed and validated by `crate::definition::series_selection`. Not part of the study hash:
    /// asking for other time series does not change the results.
    #[serde(default)]
    #[schemars(with = "Option<serde_json::Map<String, serde_json::Value>>")]
    pub outputs: Option<serde_json::Value>,
    /// Blocks of runs, expanded in order. No sweep (or an empty list) means one run: the base.
    #[serde(default)]
    pub sweep: Vec<BlockFile>,
    /// The JSON Schema of the file, for editors (`ridesweep schema` writes it); ignored, and
    /// not part of the study hash.
    #[serde(rename = "$schema", default)]
    pub schema: Option<String>,
}

macro_rules! vehicle_file {
    ($($name:ident: $doc:literal,)*) => {
        /// `vehicle`: a preset or a vehicle file, plus overrides of any parameter by its
        /// MODEL.md symbol, SI units. Without a preset, every parameter must be given.
        #[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
        #[serde(deny_unknown_fields)]
        pub struct VehicleFile {
            /// Name of the preset the overrides apply to (`gaz66`).
            #[serde(default)]
            pub preset: Option<String>,
            /// A vehicle file (JSON or TOML, by extension) holding this object's keys, path
            /// relative to the study file; the keys given here apply on top of it. Its content
            /// replaces this key's place in the stored study document (and so its hash).
            #[serde(default)]
            pub file: Option<String>,
            $(
                #[doc = $doc]
                #[serde(default)]
                pub $name: Option<f64>,
            )*
        }

        impl VehicleFile {
            /// Symbols of all parameters that can be overridden, in MODEL.md order.
            pub const PARAMETERS: &'static [&'static str] = &[$(stringify!($name)),*];

            /// What each parameter is, with its unit, aligned with [`Self::PARAMETERS`].
            pub const DESCRIPTIONS: &'static [&'static str] = &[$($doc),*];

            /// The overrides that are given, as `(symbol, value)` in MODEL.md order.
            pub fn overrides(&self) -> impl Iterator<Item = (&'static str, f64)> + '_ {
                [$((stringify!($name), self.$name)),*]
                    .into_iter()
                    .filter_map(|(name, value)| value.map(|v| (name, v)))
            }
        }
    };
}

vehicle_file! {
    m_b: "Body (sprung) mass [kg].",
    m_c1: "Front axle mass [kg].",
    m_c2: "Rear axle mass [kg].",
    j_bx: "Body roll moment of inertia [kg m^2].",
    j_by: "Body pitch moment of inertia [kg m^2].",
    j_c1: "Front axle roll moment of inertia [kg m^2].",
    j_c2: "Rear axle roll moment of inertia [kg m^2].",
    k_tf: "Front suspension stiffness per wheel [N/m].",
    k_tr: "Rear suspension stiffness per wheel [N/m].",
    c_tf: "Front suspension damping per wheel [N s/m].",
    c_tr: "Rear suspension damping per wheel [N s/m].",
    k_lf: "Front tyre radial stiffness [N/m].",
    k_lr: "Rear tyre radial stiffness [N/m].",
    c_lf: "Front tyre radial damping [N s/m].",
    c_lr: "Rear tyre radial damping [N s/m].",
    a1: "Body centre of mass to front axle [m].",
    a2: "Body centre of mass to rear axle [m].",
    b: "Half track: axle centre to tyre contact point [m].",
    c: "Half distance between the left and right suspension attachments [m].",
}

/// Shape of the road profile (MODEL.md section 7 and the profiles of `ridesweep_core::road`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum RoadKind {
    /// `z = q sin(2 pi (x - x0) / L)` from the start on.
    Sine,
    /// A single parabolic bump of height `q` and length `L` from the start on.
    ParabolicPulse,
    /// ISO 8608 random road of a class (or `Gd(n0)` and exponent) by harmonic superposition.
    Iso8608,
    /// A measured profile read from a CSV or Parquet file (`x_m`, `z_left_m`, `z_right_m`).
    Measured,
    /// Half-sine (cosine) bump `h/2 (1 - cos(2 pi u / L))` of height `h` and length `L`.
    Bump,
    /// Step (kerb) of height `h`: up for `h > 0`, down for `h < 0`.
    Step,
    /// Pothole of depth `d` and length `L`, rectangular or cosine.
    Pothole,
    /// Linear rise of `h` over the length `L`, level after it.
    Ramp,
    /// The sum of the road objects in `parts` (a bump on a random road).
    Sum,
}

impl RoadKind {
    /// Every kind, in documentation order.
    pub const ALL: [RoadKind; 9] = [
        RoadKind::Sine,
        RoadKind::ParabolicPulse,
        RoadKind::Iso8608,
        RoadKind::Measured,
        RoadKind::Bump,
        RoadKind::Step,
        RoadKind::Pothole,
        RoadKind::Ramp,
        RoadKind::Sum,
    ];

    /// The name used in study files: `sine`, `parabolic_pulse`, `iso8608`, ...
    pub fn as_str(self) -> &'static str {
        match self {
            RoadKind::Sine => "sine",
            RoadKind::ParabolicPulse => "parabolic_pulse",
            RoadKind::Iso8608 => "iso8608",
            RoadKind::Measured => "measured",
            RoadKind::Bump => "bump",
            RoadKind::Step => "step",
            RoadKind::Pothole => "pothole",
            RoadKind::Ramp => "ramp",
            RoadKind::Sum => "sum",
        }
    }

    /// The keys a road object of this kind may hold besides `kind`, in documentation order.
    pub fn keys(self) -> &'static [&'static str] {
        const START: [&str; 2] = ["start_s", "start_m"];
        match self {
            RoadKind::Sine | RoadKind::ParabolicPulse => &[
                "amplitude_m",
                "wavelength_m",
                START[0],
                START[1],
                "left",
                "right",
            ],
            RoadKind::Iso8608 => &[
                "class",
                "gd_n0_m3",
                "exponent",
                "band_cycles_per_m",
                "harmonics",
                "seed",
                "tracks",
                "coherence",
                "track_width_m",
                START[0],
                START[1],
            ],
            RoadKind::Measured => &["file", "interpolation", START[0], START[1]],
            RoadKind::Bump | RoadKind::Ramp => {
                &["height_m", "length_m", START[0], START[1], "left", "right"]
            }
            RoadKind::Step => &["height_m", START[0], START[1], "left", "right"],
            RoadKind::Pothole => &[
                "depth_m", "length_m", "shape", START[0], START[1], "left", "right",
            ],
            RoadKind::Sum => &["parts"],
        }
    }

    /// The keys `road.left` / `road.right` of this kind may hold (empty: no per-track
    /// settings).
    pub fn track_keys(self) -> &'static [&'static str] {
        match self {
            RoadKind::Sine | RoadKind::ParabolicPulse => {
                &["amplitude_m", "wavelength_m", "start_s", "start_m"]
            }
            RoadKind::Bump | RoadKind::Ramp => &["height_m", "length_m", "start_s", "start_m"],
            RoadKind::Step => &["height_m", "start_s", "start_m"],
            RoadKind::Pothole => &["depth_m", "length_m", "start_s", "start_m"],
            RoadKind::Iso8608 | RoadKind::Measured | RoadKind::Sum => &[],
        }
    }
}

impl fmt::Display for RoadKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Road class of ISO 8608.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Deserialize, JsonSchema)]
pub enum IsoClassFile {
    /// `Gd(n0) = 16e-6 m^3`.
    A,
    /// `Gd(n0) = 64e-6 m^3`.
    B,
    /// `Gd(n0) = 256e-6 m^3`.
    C,
    /// `Gd(n0) = 1024e-6 m^3`.
    D,
    /// `Gd(n0) = 4096e-6 m^3`.
    E,
    /// `Gd(n0) = 16384e-6 m^3`.
    F,
    /// `Gd(n0) = 65536e-6 m^3`.
    G,
    /// `Gd(n0) = 262144e-6 m^3`.
    H,
}

/// How the right track of a random road relates to the left one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum TracksFile {
    /// The same profile under both tracks (the default).
    #[default]
    Identical,
    /// Independent profiles of the same spectrum.
    Independent,
    /// Profiles whose coherence follows `coherence`.
    Correlated,
}

/// Coherence model of correlated tracks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum CoherenceFile {
    /// Homogeneous isotropic road surface (Dodds and Robson 1973, Kamash and Robson 1978):
    /// `γ(n) = 2^(1-ν)/Γ(ν) ξ^ν K_ν(ξ)`, `ν = w/2`, `ξ = 2π n B` (the default).
    #[default]
    Isotropic,
}

/// Cross-section of a pothole.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum PotholeShapeFile {
    /// Vertical edges and a flat bottom at `-d` (the default).
    #[default]
    Rectangular,
    /// A smooth dip `-d/2 (1 - cos(2 pi u / L))`.
    Cosine,
}

/// Solver settings of a study, each sweepable at `solver.<key>`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SolverFile {
    /// Step `h` of the exponential integrator [s], from 1e-6 to 0.01 (default 0.008).
    #[serde(default)]
    pub step_s: Option<f64>,
    /// Road interpolation nodes per step, a whole number from 2 to 8 (default 5; error
    /// `O(h^nodes)`).
    #[serde(default)]
    pub nodes: Option<f64>,
    /// Least steps per shortest road wavelength, from 1 to 4096 (default 16): the step is
    /// halved until it holds.
    #[serde(default)]
    pub points_per_wavelength: Option<f64>,
}

/// Ride metrics of a study.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RideFile {
    /// Seat point ahead of the body centre of mass [m] (default 0).
    #[serde(default)]
    pub seat_x_m: f64,
    /// Seat point to the left of the body centre of mass [m] (default 0).
    #[serde(default)]
    pub seat_y_m: f64,
    /// Periodic (sine) roads: steady-state metrics start this long after the last wheel
    /// meets the road [s] (default 2) and cover whole road cycles up to `t_max_s`.
    #[serde(default = "default_settle_s")]
    pub settle_s: f64,
}

fn default_settle_s() -> f64 {
    2.0
}

/// How a measured profile runs between its samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum InterpolationFile {
    /// Natural cubic spline: continuous slope and curvature (with the tyre's damper a linear
    /// profile saw-tooths the tyre force at every sample; the spline does not).
    Cubic,
    /// Straight lines between samples, every sample a kink (the default, as measured).
    #[default]
    Linear,
}

/// How a wheel sees the road under it (the tyre envelope).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, JsonSchema)]
#[serde(tag = "envelope", rename_all = "snake_case", deny_unknown_fields)]
pub enum TyreFile {
    /// A point contact: the published model (the default). (A struct variant, so that a
    /// `length_m` given with it is refused.)
    Point {},
    /// The mean of the track over the contact length centred under the wheel: each harmonic
    /// of a random road is scaled by `sin(π n L) / (π n L)`, a step becomes a ramp over `L`.
    MovingAverage {
        /// Contact length `L` [m], 0.001 (1 mm) to 1 (truck tyres: 0.2 to 0.35); shorter is
        /// a point contact.
        length_m: f64,
    },
}

impl Default for TyreFile {
    fn default() -> Self {
        TyreFile::Point {}
    }
}

/// How the tyre meets the road.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ContactFile {
    /// The tyre can push but not pull (MODEL.md; the default).
    #[default]
    Unilateral,
    /// The classic always-in-contact linear model: the tyre may pull. `T_LC` still reports
    /// the time the tyre force would be negative.
    Always,
}

/// A road object: the profile kind and its settings, with per-track overrides where the kind
/// has them. Which keys a kind takes is [`RoadKind::keys`]; any other key is refused.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(transform = kind_rules)]
pub struct RoadFile {
    /// Profile shape.
    pub kind: RoadKind,
    /// `sine`: amplitude; `parabolic_pulse`: height `q` [m]. Zero is flat, negative a dip.
    #[serde(default)]
    pub amplitude_m: Option<f64>,
    /// `sine`: wavelength; `parabolic_pulse`: length `L` [m], 0.001 (1 mm) to 10000.
    #[serde(default)]
    pub wavelength_m: Option<f64>,
    /// `bump`, `step`, `ramp`: height `h` [m]; negative goes down.
    #[serde(default)]
    pub height_m: Option<f64>,
    /// `bump`, `pothole`, `ramp`: length `L` [m] along the road, 0.001 (1 mm) to 10000 (a
    /// shorter ramp is a `step`).
    #[serde(default)]
    pub length_m: Option<f64>,
    /// `pothole`: depth `d` [m], zero or more.
    #[serde(default)]
    pub depth_m: Option<f64>,
    /// `pothole`: `rectangular` (the default) or `cosine`.
    #[serde(default)]
    pub shape: Option<PotholeShapeFile>,
    /// Time [s] at which the front axle reaches the start of the profile (`x0 = V t0`); for
    /// `measured`, the time at which it reaches the file's `x_m = 0`.
    #[serde(default)]
    pub start_s: Option<f64>,
    /// Distance [m] from the front axle at `t = 0` to the start of the profile (`measured`:
    /// to the file's `x_m = 0`). Give this or `start_s`; neither means 0.
    #[serde(default)]
    pub start_m: Option<f64>,
    /// `iso8608`: road class `A` to `H`; give this or `gd_n0_m3`.
    #[serde(default)]
    pub class: Option<IsoClassFile>,
    /// `iso8608`: `Gd(n0)` [m^3] at `n0 = 0.1` cycles/m; give this or `class`.
    #[serde(default)]
    pub gd_n0_m3: Option<f64>,
    /// `iso8608`: waviness `w` of `Gd(n) = Gd(n0) (n/n0)^-w`; default 2 (ISO 8608).
    #[serde(default)]
    pub exponent: Option<f64>,
    /// `iso8608`: band `[lo, hi]` of the harmonics [cycles/m]; default `[0.01, 10]`. With
    /// the point-contact tyre the upper end governs lift-off (waves shorter than the tyre's
    /// contact patch, some 0.25 m, are enveloped by a real tyre): sweep
    /// `road.band_cycles_per_m[1]` to see how much.
    #[serde(default)]
    pub band_cycles_per_m: Option<[f64; 2]>,
    /// `iso8608`: number of harmonics, log-spaced over the band; default 1000.
    #[serde(default)]
    pub harmonics: Option<u64>,
    /// `iso8608`: study seed of the road, 0 to 2^53; default 0. A run's road depends on it
    /// and on the road's place in the file only, so every speed, vehicle and contact model of
    /// a study meets the same road; sweep `road.seed` for other realisations.
    #[serde(default)]
    pub seed: Option<u64>,
    /// `iso8608`: `identical` (the default), `independent` or `correlated` tracks.
    #[serde(default)]
    pub tracks: Option<TracksFile>,
    /// `iso8608` with correlated tracks: the coherence model, `isotropic` (the default).
    #[serde(default)]
    pub coherence: Option<CoherenceFile>,
    /// `iso8608` with correlated tracks: distance `B` [m] between the wheel tracks; default
    /// `2 b` of the run's vehicle.
    #[serde(default)]
    pub track_width_m: Option<f64>,
    /// `measured`: CSV (`.csv`) or Parquet (`.parquet`, `.pq`) file with columns `x_m`,
    /// `z_left_m`, `z_right_m`, relative to the study file's directory.
    #[serde(default)]
    pub file: Option<String>,
    /// `measured`: `linear` (the default) or `cubic` between samples.
    #[serde(default)]
    pub interpolation: Option<InterpolationFile>,
    /// `sum`: the road objects to add, at least one.
    #[serde(default)]
    #[schemars(length(min = 1))]
    pub parts: Option<Vec<RoadFile>>,
    /// Overrides for the left track (wheels 1 and 3).
    #[serde(default)]
    pub left: Option<TrackFile>,
    /// Overrides for the right track (wheels 2 and 4).
    #[serde(default)]
    pub right: Option<TrackFile>,
}

impl RoadFile {
    /// The keys given besides `kind`, in declaration order.
    pub fn given_keys(&self) -> Vec<&'static str> {
        let given = [
            ("amplitude_m", self.amplitude_m.is_some()),
            ("wavelength_m", self.wavelength_m.is_some()),
            ("height_m", self.height_m.is_some()),
            ("length_m", self.length_m.is_some()),
            ("depth_m", self.depth_m.is_some()),
            ("shape", self.shape.is_some()),
            ("start_s", self.start_s.is_some()),
            ("start_m", self.start_m.is_some()),
            ("class", self.class.is_some()),
            ("gd_n0_m3", self.gd_n0_m3.is_some()),
            ("exponent", self.exponent.is_some()),
            ("band_cycles_per_m", self.band_cycles_per_m.is_some()),
            ("harmonics", self.harmonics.is_some()),
            ("seed", self.seed.is_some()),
            ("tracks", self.tracks.is_some()),
            ("coherence", self.coherence.is_some()),
            ("track_width_m", self.track_width_m.is_some()),
            ("file", self.file.is_some()),
            ("interpolation", self.interpolation.is_some()),
            ("parts", self.parts.is_some()),
            ("left", self.left.is_some()),
            ("right", self.right.is_some()),
        ];
        given
            .into_iter()
            .filter_map(|(k, g)| g.then_some(k))
            .collect()
    }
}

/// `road.left` / `road.right`: per-track overrides of the settings at the top of the road
/// object. Which keys a kind takes is [`RoadKind::track_keys`].
#[derive(Debug, Clone, PartialEq, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TrackFile {
    /// Amplitude or height `q` [m] of this track (`sine`, `parabolic_pulse`).
    #[serde(default)]
    pub amplitude_m: Option<f64>,
    /// Wavelength or length `L` [m] of this track, 0.001 (1 mm) to 10000 (`sine`,
    /// `parabolic_pulse`).
    #[serde(default)]
    pub wavelength_m: Option<f64>,
    /// Height `h` [m] of this track's obstacle (`bump`, `step`, `ramp`).
    #[serde(default)]
    pub height_m: Option<f64>,
    /// Length `L` [m] of this track's obstacle (`bump`, `pothole`, `ramp`), 0.001 (1 mm)
    /// to 10000.
    #[serde(default)]
    pub length_m: Option<f64>,
    /// Depth `d` [m] of this track's pothole.
    #[serde(default)]
    pub depth_m: Option<f64>,
    /// Start time [s] of this track's profile; replaces the start given at the top of `road`.
    #[serde(default)]
    pub start_s: Option<f64>,
    /// Start distance [m] of this track's profile; replaces the start given at the top of `road`.
    #[serde(default)]
    pub start_m: Option<f64>,
}

impl TrackFile {
    /// The keys given, in declaration order.
    pub fn given_keys(&self) -> Vec<&'static str> {
        let given = [
            ("amplitude_m", self.amplitude_m.is_some()),
            ("wavelength_m", self.wavelength_m.is_some()),
            ("height_m", self.height_m.is_some()),
            ("length_m", self.length_m.is_some()),
            ("depth_m", self.depth_m.is_some()),
            ("start_s", self.start_s.is_some()),
            ("start_m", self.start_m.is_some()),
        ];
        given
            .into_iter()
            .filter_map(|(k, g)| g.then_some(k))
            .collect()
    }
}

/// `if kind = K then only K's keys` for every kind: the table ([`RoadKind::keys`],
/// [`RoadKind::track_keys`]) that loading enforces, in the schema of [`RoadFile`].
fn kind_rules(schema: &mut Schema) {
    let rules: Vec<serde_json::Value> = RoadKind::ALL
        .iter()
        .map(|k| {
            let mut keys = vec!["kind"];
            keys.extend_from_slice(k.keys());
            let mut then = serde_json::json!({ "propertyNames": { "enum": keys } });
            let track: &[&str] = k.track_keys();
            if !track.is_empty() {
                let per_track = serde_json::json!({ "propertyNames": { "enum": track } });
                then["properties"] = serde_json::json!({ "left": per_track, "right": per_track });
            }
            serde_json::json!({
                "if": { "properties": { "kind": { "const": k.as_str() } } },
                "then": then,
            })
        })
        .collect();
    schema.insert("allOf".into(), rules.into());
}

/// One block of `sweep`: a grid, a zip, a sample, or any combination of them.
///
/// The runs of a block nest as sample (outermost), zip, grid (innermost, last axis fastest).
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BlockFile {
    /// Axes crossed as a Cartesian product, the last axis varying fastest.
    #[serde(default)]
    pub grid: Option<AxisMap<AxisValues>>,
    /// Axes of equal length taken element by element; each row is crossed with the grid.
    #[serde(default)]
    pub zip: Option<AxisMap<AxisValues>>,
    /// Random points in a box; each point is crossed with the zip and the grid.
    #[serde(default)]
    pub sample: Option<SampleFile>,
    /// One parameter at a time around a centre (module `centered`); the whole block.
    #[serde(default)]
    pub centered: Option<crate::centered::CenteredFile>,
    /// Instead of runs: for every combination of this block's other axes, find the lowest
    /// speed at which each wheel first loses contact (written to `critical/`).
    #[serde(default)]
    pub critical_speed: Option<CriticalSpeedFile>,
}

/// `critical_speed`: the speed range to search, the final bracket width and the scan.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CriticalSpeedFile {
    /// `[lo, hi]` [km/h], `0 < lo < hi`.
    pub speed_kmh: [f64; 2],
    /// Width of the final bracket [km/h] (default 0.01).
    #[serde(default = "default_tolerance_kmh")]
    pub tolerance_kmh: f64,
    /// Speeds of the initial scan, ends included (default 21, at least 2).
    #[serde(default = "default_scan_points")]
    pub scan_points: usize,
}

fn default_tolerance_kmh() -> f64 {
    0.01
}

fn default_scan_points() -> usize {
    21
}

/// Sampling design of a `sample` block.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum SampleMethod {
    /// Latin hypercube: each of the `n` equal strata of every range holds exactly one point.
    Lhs,
    /// Independent uniform points.
    Uniform,
    /// Saltelli's design on a scrambled Sobol' sequence for variance-based sensitivity
    /// (`n (D + 2)` runs, `n (2D + 2)` with `second_order`); `ridesweep analyze` reads it.
    Sobol,
    /// Morris's one-at-a-time trajectories for screening (`trajectories (D + 1)` runs).
    Morris,
}

impl SampleMethod {
    /// The name used in study files.
    pub fn as_str(self) -> &'static str {
        match self {
            SampleMethod::Lhs => "lhs",
            SampleMethod::Uniform => "uniform",
            SampleMethod::Sobol => "sobol",
            SampleMethod::Morris => "morris",
        }
    }
}

/// `sample`: `n` seeded random points in the box given by `ranges`, or a sensitivity design.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SampleFile {
    /// Number of points, at least 1 (`lhs`, `uniform`); base rows of a `sobol` design (a power
    /// of two is best).
    #[serde(default)]
    pub n: Option<u64>,
    /// `lhs`, `uniform`, `sobol` or `morris`.
    pub method: SampleMethod,
    /// `sobol`: also the rows for second-order indices (default false).
    #[serde(default)]
    pub second_order: Option<bool>,
    /// `morris`: number of trajectories `r`, at least 1.
    #[serde(default)]
    pub trajectories: Option<u64>,
    /// `morris`: number of grid levels `p`, even and at least 2 (4 is usual).
    #[serde(default)]
    pub levels: Option<u64>,
    /// Seed of the random generator: the same seed gives the same points.
    pub seed: u64,
    /// Axis path mapped to its `[lo, hi]` interval.
    pub ranges: AxisMap<[f64; 2]>,
}

/// A JSON object from axis paths to `V`, in the order of the file.
///
/// The order matters (the last grid axis varies fastest), so this is a list of pairs rather
/// than a map; a repeated key is an error.
#[derive(Debug, Clone, PartialEq)]
pub struct AxisMap<V>(pub Vec<(String, V)>);

impl<'de, V: Deserialize<'de>> Deserialize<'de> for AxisMap<V> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_map(AxisMapVisitor(PhantomData))
    }
}

struct AxisMapVisitor<V>(PhantomData<V>);

impl<'de, V: Deserialize<'de>> Visitor<'de> for AxisMapVisitor<V> {
    type Value = AxisMap<V>;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("an object mapping axis paths (such as \"speed_kmh\" or \"vehicle.k_tf\") to their values")
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<AxisMap<V>, A::Error> {
        let mut entries: Vec<(String, V)> = Vec::new();
        while let Some(key) = map.next_key::<String>()? {
            if entries.iter().any(|(k, _)| *k == key) {
                return Err(de::Error::custom(format_args!(
                    "axis `{key}` is given twice: give it once"
                )));
            }
            let value = map.next_value::<V>()?;
            entries.push((key, value));
        }
        Ok(AxisMap(entries))
    }
}

impl<V: JsonSchema> JsonSchema for AxisMap<V> {
    fn schema_name() -> Cow<'static, str> {
        format!("AxisMap_of_{}", V::schema_name()).into()
    }

    fn json_schema(generator: &mut SchemaGenerator) -> Schema {
        let values = generator.subschema_for::<V>();
        let paths: Vec<String> = Target::all().iter().map(Target::path).collect();
        // Settings of the parts of a sum: road.parts[i](.parts[j]...)[.left|.right].<field>.
        let fields: Vec<&str> = crate::definition::path::Field::ALL
            .iter()
            .map(|f| f.name())
            .collect();
        let texts: Vec<&str> = crate::definition::path::TextField::ALL
            .iter()
            .map(|f| f.key())
            .collect();
        let pattern = format!(
            "^road(\\.parts\\[[0-9]+\\])+\\.(((left|right)\\.)?({})|{})$",
            fields
                .iter()
                .map(|f| f.replace('[', "\\[").replace(']', "\\]"))
                .collect::<Vec<_>>()
                .join("|"),
            texts.join("|")
        );
        schemars::json_schema!({
            "type": "object",
            "description": "Axis path (speed_kmh, speed_m_s, t_max_s, road.amplitude_m, road.left.start_s, road.parts[1].height_m, vehicle.k_tf, and the text-valued road.class, road.tracks, contact, tyre.envelope, vehicle.preset, ...) mapped to its values, in order. A road path must name a setting that the study's road has.",
            "propertyNames": { "anyOf": [{ "enum": paths }, { "pattern": pattern }] },
            "additionalProperties": values,
        })
    }
}

/// The JSON Schema (2020-12) of a study file, generated from the Rust types.
pub fn json_schema() -> serde_json::Value {
    schemars::schema_for!(StudyFile).to_value()
}

#[cfg(test)]
mod tests {
    use super::*;
    use ridesweep_core::Vehicle;

    #[test]
    fn every_vehicle_parameter_can_be_overridden() {
        let core: Vec<&str> = Vehicle::parameter_names().collect();
        assert_eq!(VehicleFile::PARAMETERS, core.as_slice());
    }

    #[test]
    fn schema_describes_the_file() {
        let schema = json_schema();
        let props = &schema["properties"];
        for key in [
            "name",
            "vehicle",
            "road",
            "speed_kmh",
            "speed_m_s",
            "t_max_s",
            "sweep",
        ] {
            assert!(props.get(key).is_some(), "{key} missing from {schema:#}");
        }
        assert_eq!(
            schema["additionalProperties"],
            serde_json::Value::Bool(false)
        );
        let text = schema.to_string();
        for word in [
            "parabolic_pulse",
            "linspace",
            "logspace",
            "lhs",
            "k_tf",
            "start_s",
            "vehicle.c_lr",
            "road.right.start_m",
            "iso8608",
            "gd_n0_m3",
            "band_cycles_per_m",
            "correlated",
            "isotropic",
            "pothole",
            "rectangular",
            "interpolation",
            "unilateral",
            "always",
            "road.band_cycles_per_m[1]",
        ] {
            assert!(text.contains(word), "{word} missing from the schema");
        }
        assert!(props.get("contact").is_some());
        // The road: every key of every kind is a property, one rule per kind lists its keys,
        // and parts are road objects.
        let road = &schema["$defs"]["RoadFile"];
        assert_eq!(road["additionalProperties"], serde_json::Value::Bool(false));
        let road_props = road["properties"].as_object().unwrap();
        for kind in RoadKind::ALL {
            for key in kind.keys().iter().chain(kind.track_keys()) {
                assert!(road_props.contains_key(*key), "{key} of {kind}");
            }
        }
        let rules = road["allOf"].as_array().unwrap();
        assert_eq!(rules.len(), RoadKind::ALL.len());
        assert_eq!(rules[2]["if"]["properties"]["kind"]["const"], "iso8608");
        let iso_keys = rules[2]["then"]["propertyNames"]["enum"]
            .as_array()
            .unwrap();
        assert!(iso_keys.iter().any(|k| k == "seed") && !iso_keys.iter().any(|k| k == "left"));
        assert!(road_props["parts"].to_string().contains("RoadFile"));
        let pattern =
            schema["$defs"]["AxisMap_of_AxisValues"]["propertyNames"]["anyOf"][1]["pattern"]
                .as_str()
                .unwrap()
                .to_owned();
        assert!(
            pattern.contains("parts") && pattern.contains("band_cycles_per_m\\[0\\]"),
            "{pattern}"
        );
    }

    #[test]
    fn road_objects_list_the_keys_they_take() {
        // Every key a kind takes is a field of the file type, and the other way round.
        let all: std::collections::BTreeSet<&str> = RoadKind::ALL
            .iter()
            .flat_map(|k| k.keys().iter().copied())
            .collect();
        let every = RoadFile {
            kind: RoadKind::Sine,
            amplitude_m: Some(0.0),
            wavelength_m: Some(0.0),
            height_m: Some(0.0),
            length_m: Some(0.0),
            depth_m: Some(0.0),
            shape: Some(PotholeShapeFile::Cosine),
            start_s: Some(0.0),
            start_m: Some(0.0),
            class: Some(IsoClassFile::C),
            gd_n0_m3: Some(0.0),
            exponent: Some(0.0),
            band_cycles_per_m: Some([0.0, 0.0]),
            harmonics: Some(1),
            seed: Some(1),
            tracks: Some(TracksFile::Correlated),
            coherence: Some(CoherenceFile::Isotropic),
            track_width_m: Some(0.0),
            file: Some(String::new()),
            interpolation: Some(InterpolationFile::Linear),
            parts: Some(vec![]),
            left: Some(TrackFile::default()),
            right: Some(TrackFile::default()),
        };
        let given: std::collections::BTreeSet<&str> = every.given_keys().into_iter().collect();
        assert_eq!(given, all);
        let json = r#"{"kind": "bump", "height_m": 0.1, "length_m": 0.5, "left": {"height_m": 0}}"#;
        let bump: RoadFile = serde_json::from_str(json).unwrap();
        assert_eq!(bump.given_keys(), ["height_m", "length_m", "left"]);
        assert_eq!(bump.left.unwrap().given_keys(), ["height_m"]);
        for kind in RoadKind::ALL {
            for k in kind.track_keys() {
                assert!(kind.keys().contains(k), "{kind}: {k}");
            }
            let parsed: RoadKind = serde_json::from_value(kind.as_str().into()).unwrap();
            assert_eq!(parsed, kind);
        }
    }

    #[test]
    fn axis_maps_keep_file_order_and_refuse_repeats() {
        let m: AxisMap<AxisValues> =
            serde_json::from_str(r#"{"b": [1], "a": [2], "c": [3]}"#).unwrap();
        let keys: Vec<&str> = m.0.iter().map(|(k, _)| k.as_str()).collect();
        assert_eq!(keys, ["b", "a", "c"]);
        let err =
            serde_json::from_str::<AxisMap<AxisValues>>(r#"{"a": [1], "a": [2]}"#).unwrap_err();
        assert!(err.to_string().contains("axis `a` is given twice"), "{err}");
    }
}

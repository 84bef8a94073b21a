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

use crate::expand::Target;
use crate::values::Values;

/// A study file (STUDY.md): the base run and what to vary.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(
    deny_unknown_fields,
    expecting = "a study: a JSON object with name, vehicle, road, speed_kmh or speed_m_s, t_max_s and optionally sweep"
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
    /// Blocks of runs, expanded in order. No sweep (or an empty list) means one run: the base.
    #[serde(default)]
    pub sweep: Vec<BlockFile>,
}

macro_rules! vehicle_file {
    ($($name:ident: $doc:literal,)*) => {
        /// `vehicle`: a preset plus overrides of any parameter by its MODEL.md symbol, SI units.
        #[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
        #[serde(deny_unknown_fields)]
        pub struct VehicleFile {
            /// Name of the preset the overrides apply to (`gaz66`).
            pub preset: String,
            $(
                #[doc = $doc]
                #[serde(default)]
                pub $name: Option<f64>,
            )*
        }

        impl VehicleFile {
            /// Symbols of all parameters that can be overridden, in MODEL.md order.
            pub const PARAMETERS: &'static [&'static str] = &[$(stringify!($name)),*];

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

/// Shape of the road profile (MODEL.md section 7).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum RoadKind {
    /// `z = q sin(2 pi (x - x0) / L)` from the start on.
    Sine,
    /// A single parabolic bump of height `q` and length `L` from the start on.
    ParabolicPulse,
}

impl RoadKind {
    /// The name used in study files: `sine` or `parabolic_pulse`.
    pub fn as_str(self) -> &'static str {
        match self {
            RoadKind::Sine => "sine",
            RoadKind::ParabolicPulse => "parabolic_pulse",
        }
    }
}

impl fmt::Display for RoadKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// `road`: the profile kind, settings for both tracks and per-track overrides.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RoadFile {
    /// Profile shape of both tracks.
    pub kind: RoadKind,
    /// Amplitude (sine) or height (pulse) `q` [m] of both tracks; zero is flat, negative a dip.
    #[serde(default)]
    pub amplitude_m: Option<f64>,
    /// Wavelength (sine) or length (pulse) `L` [m] of both tracks, greater than zero.
    #[serde(default)]
    pub wavelength_m: Option<f64>,
    /// Time [s] at which the front axle reaches the start of the profile (`x0 = V t0`).
    #[serde(default)]
    pub start_s: Option<f64>,
    /// Distance [m] from the front axle at `t = 0` to the start of the profile. Give this or
    /// `start_s`; neither means 0.
    #[serde(default)]
    pub start_m: Option<f64>,
    /// Overrides for the left track (wheels 1 and 3).
    #[serde(default)]
    pub left: Option<TrackFile>,
    /// Overrides for the right track (wheels 2 and 4).
    #[serde(default)]
    pub right: Option<TrackFile>,
}

/// `road.left` / `road.right`: per-track overrides of the settings at the top of `road`.
#[derive(Debug, Clone, PartialEq, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TrackFile {
    /// Amplitude or height `q` [m] of this track.
    #[serde(default)]
    pub amplitude_m: Option<f64>,
    /// Wavelength or length `L` [m] of this track, greater than zero.
    #[serde(default)]
    pub wavelength_m: Option<f64>,
    /// Start time [s] of this track's profile; replaces the start given at the top of `road`.
    #[serde(default)]
    pub start_s: Option<f64>,
    /// Start distance [m] of this track's profile; replaces the start given at the top of `road`.
    #[serde(default)]
    pub start_m: Option<f64>,
}

/// One block of `sweep`: a grid, a zip, a sample, or any combination of them.
///
/// The runs of a block nest as sample (outermost), zip, grid (innermost, last axis fastest).
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BlockFile {
    /// Axes crossed as a Cartesian product, the last axis varying fastest.
    #[serde(default)]
    pub grid: Option<AxisMap<Values>>,
    /// Axes of equal length taken element by element; each row is crossed with the grid.
    #[serde(default)]
    pub zip: Option<AxisMap<Values>>,
    /// Random points in a box; each point is crossed with the zip and the grid.
    #[serde(default)]
    pub sample: Option<SampleFile>,
}

/// Sampling design of a `sample` block.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum SampleMethod {
    /// Latin hypercube: each of the `n` equal strata of every range holds exactly one point.
    Lhs,
    /// Independent uniform points.
    Uniform,
}

/// `sample`: `n` seeded random points in the box given by `ranges`.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SampleFile {
    /// Number of points, at least 1.
    pub n: u64,
    /// `lhs` or `uniform`.
    pub method: SampleMethod,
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
        schemars::json_schema!({
            "type": "object",
            "description": "Axis path (speed_kmh, speed_m_s, t_max_s, road.amplitude_m, road.left.start_s, vehicle.k_tf, ...) mapped to its values, in order.",
            "propertyNames": { "enum": paths },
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
        ] {
            assert!(text.contains(word), "{word} missing from the schema");
        }
    }

    #[test]
    fn axis_maps_keep_file_order_and_refuse_repeats() {
        let m: AxisMap<Values> = serde_json::from_str(r#"{"b": [1], "a": [2], "c": [3]}"#).unwrap();
        let keys: Vec<&str> = m.0.iter().map(|(k, _)| k.as_str()).collect();
        assert_eq!(keys, ["b", "a", "c"]);
        let err = serde_json::from_str::<AxisMap<Values>>(r#"{"a": [1], "a": [2]}"#).unwrap_err();
        assert!(err.to_string().contains("axis `a` is given twice"), "{err}");
    }
}

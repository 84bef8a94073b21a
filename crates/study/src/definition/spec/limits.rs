//! The physical range of every number of a study file, checked for every run before anything
//! runs (README, "Limits").
//!
//! The core checks what its models need (a positive mass, a finite start, `lo < hi` for a
//! band); these ranges add the upper bounds a real truck on a real road stays within, so that a
//! typo such as `"t_max_s": 1e20` or `"speed_kmh": 1e20` is refused with the key and the range
//! instead of running for ever or tabulating more road than memory holds. The lower bound of
//! each range is the core's, in the core's words, so a non-physical value reads as before.

use std::sync::OnceLock;

use ridesweep_core::{ParamError, Vehicle};

use crate::definition::file::RoadKind;

/// Most runs a study may expand to.
pub const MAX_RUNS: u64 = 100_000_000;

/// Finest bracket of a critical-speed search [km/h].
pub const MIN_TOLERANCE_KMH: f64 = 1e-6;

/// Most scan points of a critical-speed search.
pub const MAX_SCAN_POINTS: usize = 10_000;

/// Largest integer a seed may be: every integer up to it is exact as a sweep value.
pub const MAX_SEED: f64 = 9_007_199_254_740_992.0;

/// Highest speed [km/h].
pub const MAX_SPEED_KMH: f64 = 500.0;

/// Lowest speed [km/h]: a metre an hour. Below it nothing moves within a day's run, and a speed
/// such as 5e-324 km/h, greater than zero, became 0 m/s in the core and failed every run.
pub const MIN_SPEED_KMH: f64 = 1e-3;

/// Longest simulated duration of one run [s]: a day.
pub const MAX_T_MAX_S: f64 = 86_400.0;

/// Largest height, amplitude or depth of a road object [m].
pub const MAX_HEIGHT_M: f64 = 1.0;

/// Longest wavelength or obstacle length [m].
pub const MAX_LENGTH_M: f64 = 10_000.0;

/// Shortest wavelength or obstacle length [m], and shortest contact length of a tyre
/// envelope: 1 mm, the shortest wave of a random road's band (1000 cycles/m). Below it the
/// core's arithmetic degenerates (a 1e-12 m ramp rounds away, T_LC = 0) long before a
/// physical meaning is lost: a shorter ramp is a step, a shorter contact patch a point.
pub const MIN_LENGTH_M: f64 = 1e-3;

/// Steepest segment of a measured profile [m/m] (the core's cap); an analytic road steeper
/// than it gives a warning (module `warnings`).
pub const MAX_SLOPE: f64 = ridesweep_core::road::measured::MAX_SLOPE;

/// Longest contact length of a moving-average tyre envelope [m] (the core's bound).
pub const MAX_TYRE_LENGTH_M: f64 = ridesweep_core::road::MAX_ENVELOPE_M;

/// Largest start distance, either way [m]: beyond a day at the highest speed (12 000 km).
pub const MAX_START_M: f64 = 2e7;

/// Largest start time, either way [s].
pub const MAX_START_S: f64 = MAX_T_MAX_S;

/// Largest `Gd(n0)` of a random road [m^3]: four times class H.
pub const MAX_GD_N0_M3: f64 = 1.0;

/// Highest spatial frequency of a random road's band [cycles/m]: 1 mm waves.
pub const MAX_BAND_CYCLES_PER_M: f64 = 1000.0;

/// Widest distance between correlated random tracks [m].
pub const MAX_TRACK_WIDTH_M: f64 = 100.0;

/// A closed or half-open interval with the words that say it.
#[derive(Debug, Clone, Copy)]
pub struct Range {
    /// Lowest value.
    pub lo: f64,
    /// Whether `lo` itself is excluded.
    pub lo_open: bool,
    /// Highest value (included).
    pub hi: f64,
    /// What a value must be, as the error message says it.
    pub expected: &'static str,
}

impl Range {
    const fn new(lo: f64, lo_open: bool, hi: f64, expected: &'static str) -> Self {
        Self {
            lo,
            lo_open,
            hi,
            expected,
        }
    }

    /// Whether `value` lies in the range (a NaN never does).
    pub fn contains(&self, value: f64) -> bool {
        let above = if self.lo_open {
            value > self.lo
        } else {
            value >= self.lo
        };
        above && value <= self.hi
    }
}

/// The range of a run setting: `speed_kmh`, `speed_m_s` or `t_max_s`.
pub fn run_setting(name: &str) -> Option<Range> {
    Some(match name {
        "speed_kmh" => Range::new(
            MIN_SPEED_KMH,
            false,
            MAX_SPEED_KMH,
            "a finite speed from 0.001 km/h (a metre an hour) to 500 km/h",
        ),
        "speed_m_s" => Range::new(
            MIN_SPEED_KMH / 3.6,
            false,
            MAX_SPEED_KMH / 3.6,
            "a finite speed from 2.7778e-4 m/s (0.001 km/h, 0.001 / 3.6) to 138.88888 m/s (500 km/h, 500 / 3.6)",
        ),
        "t_max_s" => Range::new(
            0.0,
            true,
            MAX_T_MAX_S,
            "a finite duration greater than zero and at most 86400 s (one day)",
        ),
        _ => return None,
    })
}

/// The range of a road setting by its field name (`amplitude_m`, `band_cycles_per_m[1]`, ...);
/// `None` for the whole numbers (`harmonics`, `seed`), which are checked where they are read.
pub fn road_setting(name: &str) -> Option<Range> {
    Some(match name {
        "amplitude_m" | "height_m" => Range::new(
            -MAX_HEIGHT_M,
            false,
            MAX_HEIGHT_M,
            "a finite height from -1 to 1 m",
        ),
        "depth_m" => Range::new(
            0.0,
            false,
            MAX_HEIGHT_M,
            "a finite depth of zero or more and at most 1 m (a raised obstacle is a bump or a step)",
        ),
        "wavelength_m" | "length_m" => Range::new(
            MIN_LENGTH_M,
            false,
            MAX_LENGTH_M,
            "a finite length greater than zero: from 0.001 m (1 mm) to 10000 m",
        ),
        "start_s" => Range::new(
            -MAX_START_S,
            false,
            MAX_START_S,
            "a finite time from -86400 to 86400 s",
        ),
        "start_m" => Range::new(
            -MAX_START_M,
            false,
            MAX_START_M,
            "a finite distance from -2e7 to 2e7 m (20000 km)",
        ),
        "gd_n0_m3" => Range::new(
            0.0,
            true,
            MAX_GD_N0_M3,
            "a finite spectral density greater than zero and at most 1 m^3 (class H is 0.26 m^3)",
        ),
        "exponent" => Range::new(
            0.0,
            true,
            10.0,
            "a waviness greater than 0 and at most 10 (ISO 8608 uses 2)",
        ),
        "band_cycles_per_m[0]" | "band_cycles_per_m[1]" => Range::new(
            0.0,
            true,
            MAX_BAND_CYCLES_PER_M,
            "a finite spatial frequency greater than zero and at most 1000 cycles/m",
        ),
        "track_width_m" => Range::new(
            0.0,
            true,
            MAX_TRACK_WIDTH_M,
            "a finite distance between the tracks greater than zero and at most 100 m",
        ),
        _ => return None,
    })
}

/// The range of road setting `name` of a road object of kind `kind`: that of
/// [`road_setting`], with what to use instead of a length below 1 mm in the words of the kind.
pub fn road_setting_of(kind: RoadKind, name: &str) -> Option<Range> {
    let range = road_setting(name)?;
    let expected = match (kind, name) {
        (RoadKind::Ramp, "length_m") => {
            "a finite length greater than zero: from 0.001 m (1 mm) to 10000 m; a ramp shorter than 1 mm is a step: use the `step` kind"
        }
        (RoadKind::Bump, "length_m") => {
            "a finite length greater than zero: from 0.001 m (1 mm) to 10000 m; a bump shorter than 1 mm is narrower than any tyre feels"
        }
        (RoadKind::Pothole, "length_m") => {
            "a finite length greater than zero: from 0.001 m (1 mm) to 10000 m; a pothole shorter than 1 mm is narrower than any tyre feels"
        }
        (RoadKind::ParabolicPulse, "wavelength_m") => {
            "a finite pulse length greater than zero: from 0.001 m (1 mm) to 10000 m"
        }
        (RoadKind::Sine, "wavelength_m") => {
            "a finite wavelength greater than zero: from 0.001 m (1 mm, as the shortest wave of a random road) to 10000 m"
        }
        _ => return Some(range),
    };
    Some(Range { expected, ..range })
}

/// The range of `tyre.length_m`, the contact length of a moving-average envelope.
pub fn tyre_length() -> Range {
    Range::new(
        MIN_LENGTH_M,
        false,
        MAX_TYRE_LENGTH_M,
        "a finite contact length greater than 0 and at most 1 m, of at least 0.001 m (1 mm): a contact patch shorter than 1 mm is a point, use \"envelope\": \"point\"",
    )
}

/// The range of a key of the `ride` block (`seat_x_m`, `seat_y_m`, `settle_s`).
pub fn ride_setting(key: &str) -> Option<Range> {
    const SEAT: &str = "a finite distance from -50 to 50 m";
    Some(match key {
        "seat_x_m" | "seat_y_m" => Range::new(-50.0, false, 50.0, SEAT),
        "settle_s" => Range::new(0.0, false, MAX_T_MAX_S, "a finite time from 0 to 86400 s"),
        _ => return None,
    })
}

/// `length_m` of a moving-average tyre checked against [`tyre_length`].
pub(crate) fn check_tyre_length(length_m: f64) -> Result<f64, ParamError> {
    let r = tyre_length();
    if r.contains(length_m) {
        Ok(length_m)
    } else {
        Err(ParamError::Setting {
            name: "length_m",
            value: length_m,
            expected: r.expected,
        })
    }
}

/// The range of a vehicle parameter by its MODEL.md symbol, with its unit.
pub fn vehicle_parameter(name: &str) -> Option<(Range, &'static str)> {
    let positive = |hi, expected| Range::new(0.0, true, hi, expected);
    let non_negative = |hi, expected| Range::new(0.0, false, hi, expected);
    Some(match name {
        "m_b" | "m_c1" | "m_c2" => (
            positive(
                1e5,
                "a finite value greater than zero and at most 100000 kg",
            ),
            "kg",
        ),
        "j_bx" | "j_by" | "j_c1" | "j_c2" => (
            positive(
                1e6,
                "a finite value greater than zero and at most 1e6 kg m^2",
            ),
            "kg m^2",
        ),
        "k_tf" | "k_tr" | "k_lf" | "k_lr" => (
            positive(1e9, "a finite value greater than zero and at most 1e9 N/m"),
            "N/m",
        ),
        "c_tf" | "c_tr" | "c_lf" | "c_lr" => (
            non_negative(1e7, "a finite value of zero or more and at most 1e7 N s/m"),
            "N s/m",
        ),
        "a1" | "a2" => (
            positive(20.0, "a finite value greater than zero and at most 20 m"),
            "m",
        ),
        "b" | "c" => (
            positive(5.0, "a finite value greater than zero and at most 5 m"),
            "m",
        ),
        _ => return None,
    })
}

/// `value` checked against the range of run or road setting `name`.
pub(crate) fn check_setting(name: &'static str, value: f64) -> Result<f64, ParamError> {
    match run_setting(name).or_else(|| road_setting(name)) {
        Some(r) if !r.contains(value) => Err(ParamError::Setting {
            name,
            value,
            expected: r.expected,
        }),
        _ => Ok(value),
    }
}

/// `value` checked against the range of road setting `name` of a `kind` road object
/// ([`road_setting_of`]).
pub(crate) fn check_road_setting(
    kind: RoadKind,
    name: &'static str,
    value: f64,
) -> Result<f64, ParamError> {
    match road_setting_of(kind, name) {
        Some(r) if !r.contains(value) => Err(ParamError::Setting {
            name,
            value,
            expected: r.expected,
        }),
        _ => Ok(value),
    }
}

/// Largest static deflection of a tyre under its share of the truck's weight [m]: a truck's
/// tyre deflects a few centimetres; half a metre is no longer a tyre.
pub const MAX_TYRE_DEFLECTION_M: f64 = 0.5;

/// Largest static deflection of a suspension spring under the body's weight [m].
pub const MAX_SUSPENSION_DEFLECTION_M: f64 = 1.0;

/// The vehicle's stiffnesses checked against its weight: each holds its static load within
/// [`MAX_TYRE_DEFLECTION_M`] or [`MAX_SUSPENSION_DEFLECTION_M`]. Each parameter alone may lie in
/// its range and the truck still be none: `k_tf = 1` N/m gave 5680 m strokes, and
/// `k_lf = 1e-300` a static load of 6.6e-286 N, all with status `ok`. The loads are the
/// statically determinate split of the weight by the axle distances (the model is symmetric
/// left to right), so the check needs no solve.
pub(crate) fn check_static_deflections(v: &ridesweep_core::Vehicle) -> Result<(), ParamError> {
    let g = ridesweep_core::model::G_M_PER_S2;
    let body_front = v.m_b * g * v.a2 / (v.a1 + v.a2) / 2.0;
    let body_rear = v.m_b * g * v.a1 / (v.a1 + v.a2) / 2.0;
    const TYRE: &str = "a stiffness under which the static wheel load deflects the tyre by at most 0.5 m (raise it, or lower the masses)";
    const SPRING: &str = "a stiffness under which the body's static load deflects the suspension by at most 1 m (raise it, or lower the body mass)";
    let checks = [
        (
            "k_tf",
            v.k_tf,
            body_front,
            MAX_SUSPENSION_DEFLECTION_M,
            SPRING,
        ),
        (
            "k_tr",
            v.k_tr,
            body_rear,
            MAX_SUSPENSION_DEFLECTION_M,
            SPRING,
        ),
        (
            "k_lf",
            v.k_lf,
            body_front + v.m_c1 * g / 2.0,
            MAX_TYRE_DEFLECTION_M,
            TYRE,
        ),
        (
            "k_lr",
            v.k_lr,
            body_rear + v.m_c2 * g / 2.0,
            MAX_TYRE_DEFLECTION_M,
            TYRE,
        ),
    ];
    for (name, k, load_n, max_m, expected) in checks {
        // Written so that a NaN deflection (never from validated values) is refused too.
        let within = (load_n / k).partial_cmp(&max_m).is_some_and(|o| o.is_le());
        if !within {
            return Err(ParamError::OutOfRange {
                name,
                value: k,
                unit: "N/m",
                expected,
            });
        }
    }
    Ok(())
}

/// Every parameter of `vehicle` checked against its range, in the order of
/// [`Vehicle::parameter_names`]: the first one out of range, with its name. Looks the ranges
/// up once per process (a study checks it for every one of up to [`MAX_RUNS`] runs).
pub(crate) fn check_vehicle_all(vehicle: &Vehicle) -> Result<(), (&'static str, ParamError)> {
    static RANGES: OnceLock<Vec<(&'static str, Range, &'static str)>> = OnceLock::new();
    let ranges = RANGES.get_or_init(|| {
        Vehicle::parameter_names()
            .map(|name| {
                let (range, unit) = vehicle_parameter(name).expect("every parameter has a range");
                (name, range, unit)
            })
            .collect()
    });
    for (&(name, range, unit), value) in ranges.iter().zip(vehicle.values()) {
        check_vehicle_in(name, value, range, unit).map_err(|e| (name, e))?;
    }
    Ok(())
}

fn check_vehicle_in(
    name: &'static str,
    value: f64,
    range: Range,
    unit: &'static str,
) -> Result<f64, ParamError> {
    if range.contains(value) {
        Ok(value)
    } else {
        Err(ParamError::OutOfRange {
            name,
            value,
            unit,
            expected: range.expected,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_number_of_a_study_has_a_range() {
        for name in ridesweep_core::Vehicle::parameter_names() {
            assert!(vehicle_parameter(name).is_some(), "{name}");
        }
        for f in crate::definition::path::Field::ALL {
            let whole = matches!(f.name(), "harmonics" | "seed");
            assert_eq!(road_setting(f.name()).is_none(), whole, "{}", f.name());
        }
        for name in ["speed_kmh", "speed_m_s", "t_max_s"] {
            assert!(run_setting(name).is_some(), "{name}");
        }
    }

    #[test]
    fn the_ends_are_where_the_documentation_says() {
        let t = run_setting("t_max_s").unwrap();
        assert!(t.contains(86_400.0) && !t.contains(86_400.000_001) && !t.contains(0.0));
        assert!(!t.contains(f64::NAN) && !t.contains(f64::INFINITY));
        let v = run_setting("speed_m_s").unwrap();
        assert!(v.contains(500.0 / 3.6) && !v.contains(139.0));
        let d = road_setting("depth_m").unwrap();
        assert!(d.contains(0.0) && d.contains(1.0) && !d.contains(-1e-9));
        let h = road_setting("height_m").unwrap();
        assert!(h.contains(-1.0) && !h.contains(-1.000_001));
        // Every preset parameter lies inside its range.
        let g = ridesweep_core::Vehicle::gaz66();
        for name in ridesweep_core::Vehicle::parameter_names() {
            let (r, _) = vehicle_parameter(name).unwrap();
            assert!(r.contains(g.get(name).unwrap()), "{name}");
        }
        let msg = check_setting("t_max_s", 1e20).unwrap_err().to_string();
        assert_eq!(
            msg,
            "`t_max_s` = 1e20: expected a finite duration greater than zero and at most 86400 s (one day)"
        );
    }
}

//! Numbers and words on a figure: short numbers, axis labels with units, the road described
//! from the study document, and the value ranges of axes.

use std::collections::BTreeMap;

use serde_json::Value;

pub(crate) use super::words::{shown_unit, split_unit};

/// A number for a label: rounded to 6 decimals, shortest form (`0.065`, `7`, `60`).
pub fn short(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    let r = (x * 1e6).round() / 1e6;
    if r == 0.0 && x != 0.0 {
        return format!("{x:.3e}");
    }
    format!("{r}")
}

/// `speed [km/h]`, `road.amplitude_m [m]`: an axis path with its unit.
pub fn axis_label(path: &str, unit: &str) -> String {
    let unit = shown_unit(unit);
    let name = if path == "speed_kmh" || path == "speed_m_s" {
        "speed"
    } else {
        path
    };
    if unit.is_empty() {
        name.to_owned()
    } else {
        format!("{name} [{unit}]")
    }
}

fn describe_fields(
    obj: &serde_json::Map<String, Value>,
    values: &BTreeMap<String, String>,
    prefix: &str,
) -> Vec<String> {
    let mut parts = Vec::new();
    for (k, v) in obj {
        if k == "kind" || v.is_object() {
            continue;
        }
        let path = format!("{prefix}{k}");
        let (name, unit) = split_unit(k);
        let text = match values.get(&path) {
            Some(s) => s.clone(),
            None => match v {
                Value::Number(n) => n.as_f64().map_or_else(|| n.to_string(), short),
                Value::String(s) => s.clone(),
                other => other.to_string(),
            },
        };
        let unit = if unit.is_empty() || text == "swept" {
            String::new()
        } else {
            format!(" {unit}")
        };
        parts.push(format!("{name} {text}{unit}"));
    }
    parts
}

/// The road of a study document, e.g. `sine road: amplitude 0.065 m, wavelength 7 m, start
/// 0.5 s`, with the values in `values` (by axis path, `road.amplitude_m`) put in place of the
/// document's. Works from the document only, so that it describes any road kind.
pub fn road_description(document: &Value, values: &BTreeMap<String, String>) -> String {
    let Some(road) = document.get("road").and_then(Value::as_object) else {
        return "road".to_owned();
    };
    let kind = road.get("kind").and_then(Value::as_str).map_or_else(
        || "road".to_owned(),
        |k| format!("{} road", k.replace('_', " ")),
    );
    let mut parts = describe_fields(road, values, "road.");
    for side in ["left", "right"] {
        if let Some(track) = road.get(side).and_then(Value::as_object) {
            let fields = describe_fields(track, values, &format!("road.{side}."));
            if !fields.is_empty() {
                parts.push(format!("{side} track: {}", fields.join(", ")));
            }
        }
    }
    // Swept road values that the document does not spell out (e.g. a per-track override).
    for (path, text) in values {
        if let Some(rest) = path.strip_prefix("road.") {
            let (side, key) = match rest.split_once('.') {
                Some((s, k)) => (Some(s), k),
                None => (None, rest),
            };
            let present = match side {
                None => road.contains_key(key),
                Some(s) => road
                    .get(s)
                    .and_then(Value::as_object)
                    .is_some_and(|t| t.contains_key(key)),
            };
            if !present {
                let (name, unit) = split_unit(key);
                // An element of a list (`band_cycles_per_m[1]`) in words, not as its key.
                let name = if key.contains('[') {
                    let words = super::words::axis_words(path);
                    words.strip_prefix("road ").unwrap_or(&words).to_owned()
                } else {
                    name.to_owned()
                };
                let unit = if text == "swept" || unit.is_empty() {
                    String::new()
                } else {
                    format!(" {unit}")
                };
                let side = side.map_or_else(String::new, |s| format!("{s} "));
                parts.push(format!("{side}{name} {text}{unit}"));
            }
        }
    }
    if parts.is_empty() {
        kind
    } else {
        format!("{kind}: {}", parts.join(", "))
    }
}

/// `(lo, hi)` of the values with a margin of 5 % (and a unit span when they are all equal).
pub(crate) fn padded_range(values: impl Iterator<Item = f64>, include_zero: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if include_zero {
        lo = lo.min(0.0);
        hi = hi.max(0.0);
    }
    if !lo.is_finite() || !hi.is_finite() {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    if span <= f64::EPSILON * hi.abs().max(1.0) {
        let d = if hi == 0.0 { 1.0 } else { 0.1 * hi.abs() };
        return (lo - d, hi + d);
    }
    (lo - 0.05 * span, hi + 0.05 * span)
}

/// `(lo, hi)` with a fifth of the span added on top, where the legend goes.
pub(crate) fn with_headroom((lo, hi): (f64, f64)) -> (f64, f64) {
    (lo, hi + 0.2 * (hi - lo))
}

pub(crate) fn with_unit(v: f64, unit: &str) -> String {
    let unit = shown_unit(unit);
    if unit.is_empty() {
        short(v)
    } else {
        format!("{} {unit}", short(v))
    }
}

/// Distinct finite values, ascending.
pub(crate) fn distinct(values: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = values.filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn numbers_and_labels_read_well() {
        assert_eq!(short(0.065), "0.065");
        assert_eq!(short(7.0), "7");
        assert_eq!(short(60.000000001), "60");
        assert_eq!(axis_label("speed_kmh", "km/h"), "speed [km/h]");
        assert_eq!(axis_label("road.amplitude_m", "m"), "road.amplitude_m [m]");
    }

    #[test]
    fn road_description_uses_run_values_and_any_kind() {
        let doc = json!({"road": {"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0,
                                  "start_s": 0.5, "right": {"amplitude_m": 0.03}}});
        let mut values = BTreeMap::new();
        values.insert("road.amplitude_m".to_owned(), "0.05".to_owned());
        assert_eq!(
            road_description(&doc, &values),
            "sine road: amplitude 0.05 m, start 0.5 s, wavelength 7 m, right track: amplitude 0.03 m"
        );
        let doc = json!({"road": {"kind": "random_iso", "class": "C"}});
        assert_eq!(
            road_description(&doc, &BTreeMap::new()),
            "random iso road: class C"
        );
    }
}

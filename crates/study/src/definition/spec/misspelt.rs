//! "Did you mean" for a misspelt key of a study file: serde's `unknown field` message gains the
//! nearest known key (edit distance, [`crate::definition::path::did_you_mean`]); for a road
//! object, the keys of its kind replace serde's list of every road key.

use serde_json::Value;

use crate::definition::file::RoadKind;
use crate::definition::path::did_you_mean;

/// `message`, serde's error at key path `key` of `document`, with a suggestion when it is an
/// `unknown field` error; any other message unchanged.
pub(crate) fn with_suggestion(document: &Value, key: &str, message: &str) -> String {
    let message = &in_words(document, key, message);
    let Some(rest) = message.strip_prefix("unknown field `") else {
        return message.to_owned();
    };
    let Some((field, tail)) = rest.split_once('`') else {
        return message.to_owned();
    };
    // serde_json ends its messages with the position; keep it last.
    let (tail, position) = match tail.rfind(" at line ") {
        Some(at) => tail.split_at(at),
        None => (tail, ""),
    };
    // The object holding the field (serde's key path may or may not end with the field).
    let holder = key
        .strip_suffix(field)
        .map(|p| p.strip_suffix('.').unwrap_or(p));
    let parent = holder.unwrap_or("");
    if let Some((kind, keys)) = road_keys(document, parent) {
        // The tracks of a random, measured or summed road have no keys of their own (serde
        // refuses the unknown key before the road's check says so): "takes " and nothing.
        if keys.is_empty()
            && let Some((_, side)) = parent.rsplit_once('.')
        {
            return format!(
                "a `{kind}` road has no per-track settings: `{side}` is not a setting of a \
                 `{kind}` road; remove it{position}"
            );
        }
        let near = did_you_mean(field, keys.iter().copied())
            .map(|k| format!(" (did you mean `{k}`?)"))
            .unwrap_or_default();
        let whose = if parent.ends_with(".left") || parent.ends_with(".right") {
            format!("the track of a `{kind}` road")
        } else {
            format!("a `{kind}` road")
        };
        return format!(
            "unknown field `{field}` of {whose}{near}: {whose} takes {}{position}",
            keys.join(", ")
        );
    }
    // An axis given as a nested table: in TOML, an unquoted key with dots
    // (`road.amplitude_m = [..]` under `[sweep.grid]`) is a table, not an axis path.
    let at = holder.unwrap_or(key);
    if let Some((block, axis)) = at.rsplit_once('.')
        && (block.ends_with(".grid") || block.ends_with(".zip"))
        && !super::super::values::FORMS.contains(&field)
    {
        return format!(
            "unknown field `{field}`: an axis is a list of values or one of `linspace`, `range`, `logspace`; for the axis `{axis}.{field}` write its path as one quoted key (TOML: `\"{axis}.{field}\" = [...]`){position}"
        );
    }
    let known = backticked(tail);
    match did_you_mean(field, known.iter().copied()) {
        Some(k) => format!("unknown field `{field}` (did you mean `{k}`?){tail}{position}"),
        None => message.to_owned(),
    }
}

/// serde's terse messages in the study file's words: the file types' Rust names (`struct
/// TrackFile`) become the objects they are, a number where a name belongs says so, and a form
/// with too many numbers says how many it takes.
fn in_words(document: &Value, key: &str, message: &str) -> String {
    const OBJECTS: [(&str, &str); 9] = [
        ("struct StudyFile", "a study object"),
        (
            "struct VehicleFile",
            "a vehicle object (`preset`, `file` or parameters)",
        ),
        (
            "struct SolverFile",
            "a solver object (`step_s`, `nodes`, `points_per_wavelength`)",
        ),
        (
            "struct RideFile",
            "a ride object (`seat_x_m`, `seat_y_m`, ...)",
        ),
        ("struct RoadFile", "a road object (`kind` and its keys)"),
        (
            "struct TrackFile",
            "a track object (the keys of the road's kind)",
        ),
        (
            "struct BlockFile",
            "a sweep block (`grid`, `zip`, `sample`, ...)",
        ),
        ("struct CriticalSpeedFile", "a critical-speed object"),
        (
            "struct SampleFile",
            "a sample object (`n`, `method`, `ranges`, ...)",
        ),
    ];
    let mut out = message.to_owned();
    for (rust, words) in OBJECTS {
        out = out.replace(rust, words);
    }
    let (head, position) = match out.rfind(" at line ") {
        Some(at) => out.split_at(at),
        None => (out.as_str(), ""),
    };
    let last = key.rsplit('.').next().unwrap_or(key);
    if head == "expected value" && value_at(document, key).is_some_and(|v| !v.is_string()) {
        return format!("expected a name in quotes (text), e.g. \"...\"{position}");
    }
    // The pairs `[lo, hi]` (a band, a speed range, a sample range) are `[f64; 2]`: too many
    // numbers are serde_json's "trailing characters", too few serde's "invalid length".
    let pair = head == "trailing characters"
        || (head.starts_with("invalid length ") && head.ends_with("expected an array of length 2"));
    let pair_key = last == "band_cycles_per_m"
        || key.contains(".sample.ranges.")
        || key.ends_with(".critical_speed.speed_kmh");
    if pair
        && pair_key
        && let Some(Value::Array(items)) = value_at(document, key)
        && items.len() != 2
        && items.iter().all(Value::is_number)
    {
        return format!("expected 2 values [lo, hi], got {}{position}", items.len());
    }
    if head == "trailing characters" {
        let form = match last {
            "linspace" => Some("[start, stop, number of values]"),
            "logspace" => Some("[start, stop, number of values]"),
            "range" => Some("[start, stop, step]"),
            _ => None,
        };
        if let Some(form) = form {
            return format!("expected three numbers, {form}{position}");
        }
    }
    out
}

/// The value at dotted key path `key` (`road.parts[1].kind`) of `document`.
fn value_at<'a>(document: &'a Value, key: &str) -> Option<&'a Value> {
    let mut node = document;
    let mut rest = key;
    while !rest.is_empty() {
        // An axis path with dots (`ranges.vehicle.k_tf`) is one key of its map.
        if let Some(v) = node.as_object().and_then(|m| m.get(rest)) {
            return Some(v);
        }
        let (part, tail) = rest.split_once('.').unwrap_or((rest, ""));
        let (name, indices) = part.split_once('[').unwrap_or((part, ""));
        node = node.get(name)?;
        for index in indices.split('[').filter(|i| !i.is_empty()) {
            node = node.get(index.trim_end_matches(']').parse::<usize>().ok()?)?;
        }
        rest = tail;
    }
    Some(node)
}

/// The names in backticks in `text` (serde's `expected one of `a`, `b``).
fn backticked(text: &str) -> Vec<&str> {
    text.split('`').skip(1).step_by(2).collect()
}

/// The kind of the road object at key path `parent` (`road`, `road.parts[1]`, `road.left`)
/// and the keys it takes (`kind` first; a track's keys for `left` and `right`).
fn road_keys(document: &Value, parent: &str) -> Option<(RoadKind, Vec<&'static str>)> {
    let (object, track) = match parent.rsplit_once('.') {
        Some((object, "left" | "right")) => (object, true),
        _ => (parent, false),
    };
    if object != "road" && !object.starts_with("road.parts[") {
        return None;
    }
    let node = value_at(document, object)?;
    let kind: RoadKind = serde_json::from_value(node.get("kind")?.clone()).ok()?;
    Some(if track {
        (kind, kind.track_keys().to_vec())
    } else {
        let mut keys = vec!["kind"];
        keys.extend_from_slice(kind.keys());
        (kind, keys)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pair_with_another_number_of_values_says_it_takes_two() {
        let doc: Value = serde_json::from_str(
            r#"{"road": {"band_cycles_per_m": [1, 2, 3]}, "sweep": [{"sample": {"ranges": {"vehicle.k_tf": [20]}}}]}"#,
        )
        .unwrap();
        assert_eq!(
            in_words(
                &doc,
                "road.band_cycles_per_m",
                "trailing characters at line 1 column 104"
            ),
            "expected 2 values [lo, hi], got 3 at line 1 column 104"
        );
        assert_eq!(
            in_words(
                &doc,
                "sweep[0].sample.ranges.vehicle.k_tf",
                "invalid length 1, expected an array of length 2"
            ),
            "expected 2 values [lo, hi], got 1"
        );
        // A form of three numbers keeps its own words.
        let doc: Value = serde_json::from_str(r#"{"linspace": [40, 60, 3, 4]}"#).unwrap();
        assert_eq!(
            in_words(&doc, "linspace", "trailing characters"),
            "expected three numbers, [start, stop, number of values]"
        );
    }
}

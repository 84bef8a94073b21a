//! The values of one sweep axis: a list or a `linspace`, `range` or `logspace` form.
//!
//! | form | values |
//! |---|---|
//! | `[v0, v1, ...]` | the list, in order |
//! | `{"linspace": [a, b, n]}` | `a + (b - a) i / (n - 1)` for `i = 0 .. n`; exactly `a` and `b` at the ends |
//! | `{"range": [a, b, s]}` | `a + i s` for `i = 0, 1, ...` while it does not pass `b` by more than `1e-9 |s|`; a last value within that tolerance of `b` is `b` exactly |
//! | `{"logspace": [a, b, n]}` | `exp(ln a + (ln b - ln a) i / (n - 1))`, `a, b > 0` (values, not exponents); exactly `a` and `b` at the ends |
//!
//! `n = 1` gives `[a]` for `linspace` and `logspace`.
//!
//! A text-valued axis (`road.class`, `contact`, ...) takes a list of texts, `["C", "D"]`.
//! An axis of a grid or zip may also set several paths to the same values, `{"values": V,
//! "link": ["vehicle.k_lr"]}` ([`AxisValues`]).

use std::borrow::Cow;
use std::fmt;

use schemars::{JsonSchema, Schema, SchemaGenerator};
use serde::de::{self, Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};

use crate::definition::error::Problem;

/// Most values one axis may expand to.
pub const MAX_AXIS_VALUES: u64 = 10_000_000;

/// Relative tolerance, in steps, with which a `range` includes its stop.
pub const RANGE_TOLERANCE: f64 = 1e-9;

/// The values of one sweep axis as written in the study file.
#[derive(Debug, Clone, PartialEq)]
pub enum Values {
    /// An explicit list.
    List(Vec<f64>),
    /// An explicit list of texts, for a text-valued axis (`road.class`, `contact`, ...).
    Text(Vec<String>),
    /// `{"linspace": [start, stop, n]}`: `n` evenly spaced values, both ends included.
    Linspace(f64, f64, u64),
    /// `{"range": [start, stop, step]}`: `start, start + step, ...`, and `stop` when it falls on
    /// the grid.
    Range(f64, f64, f64),
    /// `{"logspace": [start, stop, n]}`: `n` geometrically spaced values, both ends included.
    Logspace(f64, f64, u64),
}

impl Values {
    /// Number of values, without expanding them.
    pub fn len(&self) -> Result<u64, Problem> {
        let n = match *self {
            Values::List(ref v) => v.len() as u64,
            Values::Text(ref v) => v.len() as u64,
            Values::Linspace(_, _, n) | Values::Logspace(_, _, n) => n,
            Values::Range(start, stop, step) => range_count(start, stop, step)?,
        };
        if n == 0 {
            return Err(match *self {
                Values::Linspace(_, _, n) => Problem::ZeroCount {
                    form: "linspace",
                    n,
                },
                Values::Logspace(_, _, n) => Problem::ZeroCount {
                    form: "logspace",
                    n,
                },
                _ => Problem::NoValues,
            });
        }
        if n > MAX_AXIS_VALUES {
            return Err(Problem::TooManyValues {
                count: n,
                max: MAX_AXIS_VALUES,
            });
        }
        Ok(n)
    }

    /// Whether the form has no values (an empty list or `n = 0`).
    pub fn is_empty(&self) -> bool {
        matches!(
            self.len(),
            Err(Problem::NoValues | Problem::ZeroCount { .. })
        )
    }

    /// The values, in order (numbers: a list of texts is refused, naming its first text).
    pub fn expand(&self) -> Result<Vec<f64>, Problem> {
        let n = self.len()?;
        Ok(match *self {
            Values::List(ref v) => v.clone(),
            Values::Text(ref v) => {
                return Err(Problem::TextForNumber {
                    text: v.first().cloned().unwrap_or_default(),
                });
            }
            Values::Linspace(a, b, _) => spaced(n, |t| a + (b - a) * t, a, b),
            Values::Logspace(a, b, _) => {
                if !(a > 0.0 && b > 0.0) {
                    return Err(Problem::BadLogspace {
                        start: a,
                        stop: b,
                        count: n,
                    });
                }
                let (la, lb) = (a.ln(), b.ln());
                spaced(n, |t| (la + (lb - la) * t).exp(), a, b)
            }
            Values::Range(a, b, s) => {
                let mut v: Vec<f64> = (0..n).map(|i| a + i as f64 * s).collect();
                // The count took a last value within the tolerance of `b`: it is `b`, never a
                // value past it (0.9999999999 with a step of 0.1 once ended at 1.0).
                let last = v.last_mut().expect("n >= 1");
                if (*last - b).abs() <= RANGE_TOLERANCE * s.abs() || (*last - b) * s.signum() > 0.0
                {
                    *last = b;
                }
                v
            }
        })
    }
}

/// `n` values `f(i / (n - 1))` with the ends pinned to `a` and `b`.
fn spaced(n: u64, f: impl Fn(f64) -> f64, a: f64, b: f64) -> Vec<f64> {
    if n == 1 {
        return vec![a];
    }
    // Equal ends give equal values, not values that differ by round-off in `f`.
    if a.to_bits() == b.to_bits() {
        return vec![a; n as usize];
    }
    let last = (n - 1) as f64;
    let mut v: Vec<f64> = (0..n).map(|i| f(i as f64 / last)).collect();
    v[0] = a;
    v[n as usize - 1] = b;
    v
}

/// Number of values of `range [start, stop, step]`.
fn range_count(start: f64, stop: f64, step: f64) -> Result<u64, Problem> {
    let bad = Problem::BadRange { start, stop, step };
    if !(step.is_finite() && step != 0.0) {
        return Err(bad);
    }
    let q = (stop - start) / step;
    if q.is_nan() || q < -RANGE_TOLERANCE {
        return Err(bad);
    }
    // A finite step too small for the span (`[0, 1e300, 1e-300]`) is too many values, not an
    // endless range; counts past u64 show as such.
    let n = (q + RANGE_TOLERANCE).floor() + 1.0;
    if n > MAX_AXIS_VALUES as f64 {
        return Err(Problem::TooManyValues {
            count: if n < u64::MAX as f64 {
                n as u64
            } else {
                u64::MAX
            },
            max: MAX_AXIS_VALUES,
        });
    }
    Ok(n as u64)
}

pub(crate) const FORMS: &[&str] = &["linspace", "range", "logspace"];

impl<'de> Deserialize<'de> for Values {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_any(ValuesVisitor)
    }
}

struct ValuesVisitor;

impl<'de> Visitor<'de> for ValuesVisitor {
    type Value = Values;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str(
            "a list of numbers, {\"linspace\": [start, stop, n]}, {\"range\": [start, stop, step]} \
             or {\"logspace\": [start, stop, n]}",
        )
    }

    /// A list of numbers, or of texts when its first element is a text: the type of the
    /// first element is expected of every other (and an error names the element).
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Values, A::Error> {
        match seq.next_element::<Item>()? {
            None => Ok(Values::List(Vec::new())),
            Some(Item::Number(x)) => {
                let mut v = Vec::with_capacity(seq.size_hint().unwrap_or(0) + 1);
                v.push(x);
                while let Some(Number(x)) = seq.next_element::<Number>()? {
                    v.push(x);
                }
                Ok(Values::List(v))
            }
            Some(Item::Text(t)) => {
                let mut v = vec![t];
                while let Some(t) = seq.next_element::<String>()? {
                    v.push(t);
                }
                Ok(Values::Text(v))
            }
        }
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Values, A::Error> {
        let Some(key) = map.next_key::<String>()? else {
            return Err(de::Error::custom(
                "empty object: give one of linspace, range or logspace",
            ));
        };
        form(key, map)
    }
}

/// One element of a list of values: a number or a text.
enum Item {
    Number(f64),
    Text(String),
}

impl<'de> Deserialize<'de> for Item {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct ItemVisitor;
        impl Visitor<'_> for ItemVisitor {
            type Value = Item;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a number or a text")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Item, E> {
                Ok(Item::Number(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Item, E> {
                exact_i64(v).map(Item::Number)
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Item, E> {
                exact_u64(v).map(Item::Number)
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Item, E> {
                Ok(Item::Text(v.to_owned()))
            }
        }
        deserializer.deserialize_any(ItemVisitor)
    }
}

/// Largest integer whose neighbours are all exact as `f64`: 2^53.
const EXACT_INTEGERS: u64 = 1 << 53;

/// An integer as written in the file, refused when `f64` cannot hold it exactly (past 2^53,
/// `9007199254740993` would become another number, e.g. another seed).
fn exact_u64<E: de::Error>(v: u64) -> Result<f64, E> {
    let x = v as f64;
    if v <= EXACT_INTEGERS || x as u128 == u128::from(v) {
        Ok(x)
    } else {
        Err(inexact(v.to_string()))
    }
}

/// [`exact_u64`] for a negative integer.
fn exact_i64<E: de::Error>(v: i64) -> Result<f64, E> {
    let x = v as f64;
    if v.unsigned_abs() <= EXACT_INTEGERS || x as i128 == i128::from(v) {
        Ok(x)
    } else {
        Err(inexact(v.to_string()))
    }
}

fn inexact<E: de::Error>(v: String) -> E {
    E::custom(format_args!(
        "the integer {v} is past 2^53 (9007199254740992), where numbers are not exact: it would be read as another number; give an integer of at most 2^53 in size"
    ))
}

/// A number of a list or form, its integers checked by [`exact_u64`] (as `f64` otherwise).
struct Number(f64);

impl<'de> Deserialize<'de> for Number {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct NumberVisitor;
        impl Visitor<'_> for NumberVisitor {
            type Value = f64;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("f64")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<f64, E> {
                Ok(v)
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<f64, E> {
                exact_i64(v)
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<f64, E> {
                exact_u64(v)
            }
        }
        deserializer.deserialize_f64(NumberVisitor).map(Number)
    }
}

/// The `linspace`, `range` or `logspace` form whose key `key` was just read from `map`.
fn form<'de, A: MapAccess<'de>>(key: String, mut map: A) -> Result<Values, A::Error> {
    let values = match key.as_str() {
        "linspace" => {
            let (Number(a), Number(b), n) = map.next_value::<(Number, Number, u64)>()?;
            Values::Linspace(a, b, n)
        }
        "logspace" => {
            let (Number(a), Number(b), n) = map.next_value::<(Number, Number, u64)>()?;
            Values::Logspace(a, b, n)
        }
        "range" => {
            let (Number(a), Number(b), Number(s)) = map.next_value::<(Number, Number, Number)>()?;
            Values::Range(a, b, s)
        }
        other => return Err(de::Error::unknown_field(other, FORMS)),
    };
    if let Some(extra) = map.next_key::<String>()? {
        return Err(de::Error::custom(format_args!(
            "`{extra}` next to `{key}`: give exactly one of linspace, range or logspace"
        )));
    }
    Ok(values)
}

/// An axis of a grid or zip as written: its values, and the other paths set to the same
/// values (`{"values": V, "link": ["vehicle.k_lr"]}`; empty for a plain list or form).
///
/// A linked axis is one factor of a grid (one row of a zip per value) that sets every one of
/// its paths; each path keeps its own column in the tables, all holding the same values.
#[derive(Debug, Clone, PartialEq)]
pub struct AxisValues {
    /// The values.
    pub values: Values,
    /// The other axis paths set to the same values, in order.
    pub link: Vec<String>,
}

impl<'de> Deserialize<'de> for AxisValues {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_any(AxisValuesVisitor)
    }
}

struct AxisValuesVisitor;

impl<'de> Visitor<'de> for AxisValuesVisitor {
    type Value = AxisValues;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str(
            "a list of numbers or texts, {\"linspace\": [start, stop, n]}, {\"range\": [start, stop, step]}, \
             {\"logspace\": [start, stop, n]} or {\"values\": ..., \"link\": [paths]}",
        )
    }

    fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<AxisValues, A::Error> {
        Ok(AxisValues {
            values: ValuesVisitor.visit_seq(seq)?,
            link: Vec::new(),
        })
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<AxisValues, A::Error> {
        let Some(key) = map.next_key::<String>()? else {
            return Err(de::Error::custom(
                "empty object: give one of linspace, range or logspace, or values and link",
            ));
        };
        if key != "values" && key != "link" {
            return Ok(AxisValues {
                values: form(key, map)?,
                link: Vec::new(),
            });
        }
        let (mut values, mut link) = (None, None);
        let mut next = Some(key);
        while let Some(key) = next {
            match key.as_str() {
                "values" if values.is_none() => values = Some(map.next_value::<Values>()?),
                "link" if link.is_none() => link = Some(map.next_value::<Vec<String>>()?),
                "values" | "link" => {
                    return Err(de::Error::custom(format_args!(
                        "`{key}` is given twice: give it once"
                    )));
                }
                other => return Err(de::Error::unknown_field(other, &["values", "link"])),
            }
            next = map.next_key::<String>()?;
        }
        let Some(values) = values else {
            return Err(de::Error::missing_field("values"));
        };
        let link = link.unwrap_or_default();
        if link.is_empty() {
            return Err(de::Error::custom(
                "`link` is empty: name the other paths that take these values, e.g. \"link\": [\"vehicle.k_lr\"]",
            ));
        }
        Ok(AxisValues { values, link })
    }
}

/// Values of a sweep axis: a list, or one of the linspace, range and logspace forms.
// Schema-only mirror of `Values`, whose `Deserialize` is written by hand for clearer messages.
#[allow(dead_code)]
#[derive(JsonSchema)]
#[serde(untagged)]
enum ValuesShape {
    /// An explicit list of values.
    List(Vec<f64>),
    /// An explicit list of texts, for a text-valued axis (`road.class`, `contact`, ...).
    Text(Vec<String>),
    /// `n` evenly spaced values from start to stop, both included.
    Linspace {
        /// `[start, stop, n]`.
        linspace: (f64, f64, u64),
    },
    /// `start, start + step, ...`, and `stop` itself when it falls on the grid (tolerance
    /// `1e-9 * step`).
    Range {
        /// `[start, stop, step]`.
        range: (f64, f64, f64),
    },
    /// `n` geometrically spaced values from start to stop (values, not exponents; both > 0).
    Logspace {
        /// `[start, stop, n]`.
        logspace: (f64, f64, u64),
    },
}

impl JsonSchema for Values {
    fn schema_name() -> Cow<'static, str> {
        "Values".into()
    }

    fn json_schema(generator: &mut SchemaGenerator) -> Schema {
        let mut schema = ValuesShape::json_schema(generator);
        // Each object form has exactly its one key.
        if let Some(any_of) = schema.get_mut("anyOf").and_then(|v| v.as_array_mut()) {
            for alt in any_of {
                if alt.get("type").and_then(|t| t.as_str()) == Some("object") {
                    alt["additionalProperties"] = serde_json::Value::Bool(false);
                }
            }
        }
        schema
    }
}

/// Values of one axis, or `{"values": ..., "link": [paths]}` to set several paths to them.
// Schema-only mirror of `AxisValues`.
#[allow(dead_code)]
#[derive(JsonSchema)]
#[serde(untagged)]
enum AxisValuesShape {
    /// The values of this path.
    Values(Values),
    /// These values set this path and every path in `link` (one column each, equal values).
    Linked {
        /// The values.
        values: Values,
        /// The other axis paths set to the same values, at least one.
        #[schemars(length(min = 1))]
        link: Vec<String>,
    },
}

impl JsonSchema for AxisValues {
    fn schema_name() -> Cow<'static, str> {
        "AxisValues".into()
    }

    fn json_schema(generator: &mut SchemaGenerator) -> Schema {
        let mut schema = AxisValuesShape::json_schema(generator);
        if let Some(any_of) = schema.get_mut("anyOf").and_then(|v| v.as_array_mut()) {
            for alt in any_of {
                if alt.get("type").and_then(|t| t.as_str()) == Some("object") {
                    alt["additionalProperties"] = serde_json::Value::Bool(false);
                }
            }
        }
        schema
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Values {
        serde_json::from_str(s).unwrap()
    }

    #[test]
    fn range_includes_its_stop_exactly() {
        let v = parse(r#"{"range": [40, 90, 10]}"#).expand().unwrap();
        assert_eq!(v, vec![40.0, 50.0, 60.0, 70.0, 80.0, 90.0]);
        let v = parse(r#"{"range": [0, 0.3, 0.1]}"#).expand().unwrap();
        assert_eq!(v.len(), 4);
        assert_eq!(v[3], 0.3);
        let v = parse(r#"{"range": [5, 50, 5]}"#).expand().unwrap();
        assert_eq!(v.len(), 10);
        assert_eq!((v[0], v[9]), (5.0, 50.0));
        // Off the grid: stop is not included.
        let v = parse(r#"{"range": [0, 1, 0.3]}"#).expand().unwrap();
        assert_eq!(v.len(), 4);
        assert!((v[3] - 0.9).abs() < 1e-15);
        // Descending.
        let v = parse(r#"{"range": [3, 1, -1]}"#).expand().unwrap();
        assert_eq!(v, vec![3.0, 2.0, 1.0]);
        // A single value.
        assert_eq!(
            parse(r#"{"range": [7, 7, 1]}"#).expand().unwrap(),
            vec![7.0]
        );
    }

    #[test]
    fn bad_ranges_are_refused() {
        for s in [
            r#"{"range": [0, 1, 0]}"#,
            r#"{"range": [0, 1, -0.5]}"#,
            r#"{"range": [1, 0, 0.5]}"#,
        ] {
            let err = parse(s).expand().unwrap_err();
            assert!(matches!(err, Problem::BadRange { .. }), "{s}: {err}");
        }
        let err = parse(r#"{"range": [0, 1, 1e-12]}"#).expand().unwrap_err();
        assert!(matches!(err, Problem::TooManyValues { .. }), "{err}");
        // Reported: a valid step too small for the span was called endless, in a message of
        // 744 characters of decimals; a count past u64 read 18446744073709551615.
        let err = parse(r#"{"range": [0, 1e300, 1e-300]}"#)
            .expand()
            .unwrap_err();
        assert_eq!(
            err.to_string(),
            "2^64 or more values is more than the limit of 10000000: use a coarser step or split the study"
        );
        let err = parse(r#"{"range": [0, 1e20, 1]}"#).expand().unwrap_err();
        assert!(err.to_string().starts_with("2^64 or more values"), "{err}");
        let err = parse(r#"{"range": [1e300, 0, 1e-300]}"#)
            .expand()
            .unwrap_err();
        assert_eq!(
            err.to_string(),
            "range [1e300, 0, 1e-300] is empty or endless: give a non-zero step that goes from start towards stop"
        );
    }

    /// Reported defect: `[0, 0.9999999999, 0.1]` counted a last value within the tolerance of
    /// its stop but left it at 1.0, past the stop.
    #[test]
    fn no_range_value_passes_its_stop() {
        for (a, b, s) in [
            (0.0, 0.9999999999, 0.1),
            (0.0, 1.0 - 5e-11, 0.1),
            (1.0, 0.0000000001, -0.1),
            (-0.3, 0.3, 0.1),
            (0.0, 0.7, 0.1),
        ] {
            let v = Values::Range(a, b, s).expand().unwrap();
            let last = *v.last().unwrap();
            assert!(
                (last - b) * s.signum() <= 0.0,
                "[{a}, {b}, {s}]: last {last}"
            );
            assert!(
                v.iter().all(|x| (x - b) * s.signum() <= 0.0),
                "[{a}, {b}, {s}]: {v:?}"
            );
        }
        assert_eq!(
            Values::Range(0.0, 0.9999999999, 0.1).expand().unwrap()[10],
            0.9999999999
        );
    }

    #[test]
    fn linspace_has_exact_ends_and_even_spacing() {
        let v = parse(r#"{"linspace": [0.01, 0.1, 10]}"#).expand().unwrap();
        assert_eq!(v.len(), 10);
        assert_eq!((v[0], v[9]), (0.01, 0.1));
        for w in v.windows(2) {
            assert!((w[1] - w[0] - 0.01).abs() < 1e-15);
        }
        assert_eq!(
            parse(r#"{"linspace": [3, 9, 1]}"#).expand().unwrap(),
            vec![3.0]
        );
        assert_eq!(
            parse(r#"{"linspace": [3, 9, 0]}"#).expand().unwrap_err(),
            Problem::ZeroCount {
                form: "linspace",
                n: 0
            }
        );
    }

    #[test]
    fn logspace_takes_values_not_exponents() {
        let v = parse(r#"{"logspace": [1, 1000, 4]}"#).expand().unwrap();
        assert_eq!((v[0], v[3]), (1.0, 1000.0));
        assert!(
            (v[1] - 10.0).abs() < 1e-12 && (v[2] - 100.0).abs() < 1e-12,
            "{v:?}"
        );
        let v = parse(r#"{"logspace": [0.3, 7.7, 9]}"#).expand().unwrap();
        assert_eq!((v[0], v[8]), (0.3, 7.7));
        for w in v.windows(3) {
            assert!((w[1] / w[0] - w[2] / w[1]).abs() < 1e-12);
        }
        // Equal ends: exactly that value n times (exp(ln 10) is 10.000000000000002).
        for form in ["logspace", "linspace"] {
            let v = parse(&format!(r#"{{"{form}": [10, 10, 3]}}"#))
                .expand()
                .unwrap();
            assert_eq!(v, vec![10.0; 3], "{form}");
        }
        let err = parse(r#"{"logspace": [0, 10, 3]}"#).expand().unwrap_err();
        assert!(matches!(err, Problem::BadLogspace { .. }));
        // It printed a literal `n` for the count.
        assert!(
            err.to_string().starts_with("logspace [0, 10, 3] needs"),
            "{err}"
        );
    }

    #[test]
    fn lists_keep_their_order_and_must_not_be_empty() {
        assert_eq!(parse("[3, 1, 2]").expand().unwrap(), vec![3.0, 1.0, 2.0]);
        assert_eq!(parse("[]").expand().unwrap_err(), Problem::NoValues);
        assert!(parse("[]").is_empty());
    }

    #[test]
    fn malformed_forms_say_what_is_expected() {
        let err = serde_json::from_str::<Values>(r#"{"linspace": [1, 2]}"#)
            .unwrap_err()
            .to_string();
        assert!(err.contains("invalid length 2"), "{err}");
        let err = serde_json::from_str::<Values>(r#"{"linspace": [1, 2, 2.5]}"#)
            .unwrap_err()
            .to_string();
        assert!(err.contains("expected u64"), "{err}");
        let err = serde_json::from_str::<Values>(r#"{"geomspace": [1, 2, 3]}"#)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("unknown field `geomspace`") && err.contains("logspace"),
            "{err}"
        );
        let err = serde_json::from_str::<Values>(r#"{"range": [1, 2, 1], "linspace": [1, 2, 3]}"#)
            .unwrap_err()
            .to_string();
        assert!(err.contains("exactly one"), "{err}");
        let err = serde_json::from_str::<Values>("60")
            .unwrap_err()
            .to_string();
        assert!(err.contains("a list of numbers"), "{err}");
    }
}

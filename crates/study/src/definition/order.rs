//! The file order of a study's axis maps, which serde_json's sorted maps lose.
//!
//! Which run gets which `run_id` depends on the order of the axes in `grid` (the last varies
//! fastest), and the columns and the sampling dimensions on the order in `zip` and
//! `sample.ranges`. [`Study::document`](crate::Study::document) has its keys sorted, so this
//! order is recorded beside it: it is part of the study hash, stored in the manifest and the
//! Parquet metadata, and the stored document text is written with these maps in file order
//! ([`ordered_json`]).

use serde::ser::{SerializeMap, SerializeSeq};
use serde::{Deserialize, Serialize, Serializer};
use serde_json::Value;

use crate::definition::file::BlockFile;

/// The order of the axes of one axis map of one sweep block, as written in the file.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SectionOrder {
    /// Index of the block in `sweep`.
    pub block: usize,
    /// `grid`, `zip` or `sample.ranges`.
    pub section: String,
    /// The axis paths in file order.
    pub axes: Vec<String>,
}

/// The order of every axis map with at least two axes (a single axis has no order), by block
/// and section. Studies whose maps have one axis each record nothing, so their hash is that of
/// the sorted document alone.
pub fn axis_order(sweep: &[BlockFile]) -> Vec<SectionOrder> {
    let mut out = Vec::new();
    for (block, b) in sweep.iter().enumerate() {
        let sections = [
            ("grid", b.grid.as_ref().map(|m| &m.0)),
            ("zip", b.zip.as_ref().map(|m| &m.0)),
        ];
        let mut push = |section: &str, axes: Vec<String>| {
            if axes.len() >= 2 {
                out.push(SectionOrder {
                    block,
                    section: section.to_owned(),
                    axes,
                });
            }
        };
        for (section, map) in sections {
            if let Some(m) = map {
                push(section, m.iter().map(|(k, _)| k.clone()).collect());
            }
        }
        if let Some(s) = &b.sample {
            push(
                "sample.ranges",
                s.ranges.0.iter().map(|(k, _)| k.clone()).collect(),
            );
        }
        if let Some(c) = &b.centered {
            push(
                "centered.center",
                c.center.0.iter().map(|(k, _)| k.clone()).collect(),
            );
        }
    }
    out
}

/// The order of `block`'s maps renumbered as block `to` (for a study reduced to one block).
pub fn block_order(order: &[SectionOrder], block: usize, to: usize) -> Vec<SectionOrder> {
    order
        .iter()
        .filter(|o| o.block == block)
        .map(|o| SectionOrder {
            block: to,
            ..o.clone()
        })
        .collect()
}

/// `doc` as compact JSON text with the axis maps in file order (everything else sorted).
pub fn ordered_json(doc: &Value, order: &[SectionOrder]) -> String {
    serde_json::to_string(&Ordered::top(doc, order)).expect("a JSON value serialises")
}

/// `doc` as indented JSON text with the axis maps in file order.
pub fn ordered_json_pretty(doc: &Value, order: &[SectionOrder]) -> String {
    serde_json::to_string_pretty(&Ordered::top(doc, order)).expect("a JSON value serialises")
}

/// A document that serialises with its axis maps in file order (for a field of a struct).
#[derive(Debug, Clone, Copy)]
pub struct OrderedDocument<'a> {
    /// The document (keys sorted).
    pub value: &'a Value,
    /// The file order of its axis maps.
    pub order: &'a [SectionOrder],
}

impl Serialize for OrderedDocument<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        Ordered::top(self.value, self.order).serialize(s)
    }
}

/// What differs in the axis order between two studies, e.g. `grid axis order changed in
/// sweep[0]: was [a, b], now [b, a]`. Only maps recorded in both are compared (a map whose
/// axes differ is reported by the document comparison).
pub fn order_changes(old: &[SectionOrder], new: &[SectionOrder]) -> Vec<String> {
    let mut out = Vec::new();
    for o in old {
        let Some(n) = new
            .iter()
            .find(|n| n.block == o.block && n.section == o.section)
        else {
            continue;
        };
        let mut a = o.axes.clone();
        let mut b = n.axes.clone();
        a.sort();
        b.sort();
        if a == b && o.axes != n.axes {
            out.push(format!(
                "{} axis order changed in sweep[{}]: was [{}], now [{}]",
                o.section,
                o.block,
                o.axes.join(", "),
                n.axes.join(", ")
            ));
        }
    }
    out
}

/// Where in the document a value is.
#[derive(Clone, Copy)]
enum At<'a> {
    Top,
    Sweep,
    Block(usize),
    Sample(usize),
    Centered(usize),
    Section(&'a [String]),
    Other,
}

/// A serialiser of a document that writes the recorded axis maps in file order.
struct Ordered<'a> {
    value: &'a Value,
    order: &'a [SectionOrder],
    at: At<'a>,
}

impl<'a> Ordered<'a> {
    fn top(value: &'a Value, order: &'a [SectionOrder]) -> Self {
        Self {
            value,
            order,
            at: At::Top,
        }
    }

    fn section(&self, block: usize, name: &str) -> At<'a> {
        self.order
            .iter()
            .find(|o| o.block == block && o.section == name)
            .map_or(At::Other, |o| At::Section(&o.axes))
    }

    fn child_key(&self, key: &str) -> At<'a> {
        match (self.at, key) {
            (At::Top, "sweep") => At::Sweep,
            (At::Block(i), "grid" | "zip") => self.section(i, key),
            (At::Block(i), "sample") => At::Sample(i),
            (At::Sample(i), "ranges") => self.section(i, "sample.ranges"),
            (At::Block(i), "centered") => At::Centered(i),
            (At::Centered(i), "center") => self.section(i, "centered.center"),
            _ => At::Other,
        }
    }

    fn child(&self, value: &'a Value, at: At<'a>) -> Self {
        Self {
            value,
            order: self.order,
            at,
        }
    }
}

impl Serialize for Ordered<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self.value {
            Value::Object(m) => {
                let first: &[String] = match self.at {
                    At::Section(axes) => axes,
                    _ => &[],
                };
                let mut map = s.serialize_map(Some(m.len()))?;
                for k in first {
                    if let Some(v) = m.get(k) {
                        map.serialize_entry(k, &self.child(v, At::Other))?;
                    }
                }
                for (k, v) in m.iter().filter(|(k, _)| !first.contains(k)) {
                    map.serialize_entry(k, &self.child(v, self.child_key(k)))?;
                }
                map.end()
            }
            Value::Array(items) => {
                let mut seq = s.serialize_seq(Some(items.len()))?;
                for (i, v) in items.iter().enumerate() {
                    let at = match self.at {
                        At::Sweep => At::Block(i),
                        _ => At::Other,
                    };
                    seq.serialize_element(&self.child(v, at))?;
                }
                seq.end()
            }
            other => other.serialize(s),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn order(block: usize, section: &str, axes: &[&str]) -> SectionOrder {
        SectionOrder {
            block,
            section: section.into(),
            axes: axes.iter().map(|a| a.to_string()).collect(),
        }
    }

    #[test]
    fn ordered_json_writes_the_recorded_maps_in_file_order_and_the_rest_sorted() {
        let doc: Value = serde_json::from_str(
            r#"{"z": 1, "a": {"y": 1, "b": 2}, "sweep": [{"grid": {"b": [1], "a": [2]}},
                {"grid": {"q": [1], "p": [2]}, "sample": {"ranges": {"y": [0, 1], "x": [0, 1]}}}]}"#,
        )
        .unwrap();
        let o = vec![
            order(1, "grid", &["q", "p"]),
            order(1, "sample.ranges", &["y", "x"]),
        ];
        assert_eq!(
            ordered_json(&doc, &o),
            r#"{"a":{"b":2,"y":1},"sweep":[{"grid":{"a":[2],"b":[1]}},{"grid":{"q":[1],"p":[2]},"sample":{"ranges":{"y":[0,1],"x":[0,1]}}}],"z":1}"#
        );
        // The text parses back to the same document.
        let back: Value = serde_json::from_str(&ordered_json_pretty(&doc, &o)).unwrap();
        assert_eq!(back, doc);
    }

    #[test]
    fn order_changes_name_the_block_and_both_orders() {
        let a = vec![order(0, "grid", &["speed_kmh", "road.amplitude_m"])];
        let b = vec![order(0, "grid", &["road.amplitude_m", "speed_kmh"])];
        assert_eq!(
            order_changes(&a, &b),
            vec![
                "grid axis order changed in sweep[0]: was [speed_kmh, road.amplitude_m], now [road.amplitude_m, speed_kmh]"
            ]
        );
        assert!(order_changes(&a, &a).is_empty());
    }
}

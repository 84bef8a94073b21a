//! How the swept axes of a summary were made, read from the study document stored with it:
//! a `grid` axis is its own dimension, the axes of one `zip` move together (one dimension,
//! drawn against its first axis, never as a grid), `sample` axes (LHS, uniform, Sobol',
//! Morris) are scattered points.

use serde_json::Value;

use super::SummaryAxis;

/// How one dimension of the design was made.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// A grid axis: every value with every value of the other grid axes.
    Grid,
    /// The axes of one `zip` section, which take their values together.
    Zip,
    /// Sampled axes: scattered points, no two runs share a value.
    Sample,
}

/// One dimension of the design: one axis, or the axes of a zip.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Dimension {
    /// Indices into the summary's axes; the first names the dimension.
    pub axes: Vec<usize>,
    /// How it was made.
    pub role: Role,
}

/// The dimensions of a summary's axes, in axis order. Axes the document does not mention (or
/// a summary without document) count as grid axes.
pub fn dimensions(document: Option<&Value>, axes: &[SummaryAxis]) -> Vec<Dimension> {
    // (axis path, role, group) from the sweep blocks, first mention wins. Axes of one group
    // are one dimension: the axes of a zip, and a grid or zip axis with the paths it links
    // (`{"values": [...], "link": ["vehicle.k_lr"]}`), which take its values.
    let mut known: Vec<(String, Role, String)> = Vec::new();
    let blocks = document
        .and_then(|d| d.get("sweep"))
        .and_then(Value::as_array)
        .cloned()
        .unwrap_or_default();
    for (b, block) in blocks.iter().enumerate() {
        let entries = |section: &str| -> Vec<(String, Value)> {
            let obj = match section {
                "sample" => block.get("sample").and_then(|s| s.get("ranges")),
                s => block.get(s),
            };
            obj.and_then(Value::as_object)
                .map(|o| o.iter().map(|(k, v)| (k.clone(), v.clone())).collect())
                .unwrap_or_default()
        };
        for (section, role) in [
            ("grid", Role::Grid),
            ("zip", Role::Zip),
            ("sample", Role::Sample),
        ] {
            for (k, v) in entries(section) {
                let group = match role {
                    Role::Zip => format!("zip {b}"),
                    _ => format!("{section} {b} {k}"),
                };
                let linked: Vec<String> = v
                    .get("link")
                    .and_then(Value::as_array)
                    .map(|a| {
                        a.iter()
                            .filter_map(|p| p.as_str().map(str::to_owned))
                            .collect()
                    })
                    .unwrap_or_default();
                for p in std::iter::once(k).chain(linked) {
                    if !known.iter().any(|(q, _, _)| *q == p) {
                        known.push((p, role, group.clone()));
                    }
                }
            }
        }
    }
    let mut dims: Vec<Dimension> = Vec::new();
    let mut group_of: Vec<(String, usize)> = Vec::new(); // (group, dim index)
    for (i, a) in axes.iter().enumerate() {
        match known.iter().find(|(p, _, _)| *p == a.path) {
            Some((_, role, g)) => match group_of.iter().find(|(h, _)| h == g) {
                Some(&(_, d)) => dims[d].axes.push(i),
                None => {
                    group_of.push((g.clone(), dims.len()));
                    dims.push(Dimension {
                        axes: vec![i],
                        role: *role,
                    });
                }
            },
            None => dims.push(Dimension {
                axes: vec![i],
                role: Role::Grid,
            }),
        }
    }
    dims
}

/// Every path the document's sweep blocks vary: the keys of `grid`, `zip`, `sample.ranges` and
/// `centered.center`, and the paths they link. A table that is not keyed by the runs' axes (the
/// sensitivity tables) still comes from runs in which these took many values.
pub fn swept_paths(document: Option<&Value>) -> Vec<String> {
    let blocks = document
        .and_then(|d| d.get("sweep"))
        .and_then(Value::as_array)
        .map_or(&[][..], Vec::as_slice);
    let mut out: Vec<String> = Vec::new();
    for block in blocks {
        let sections = [
            block.get("grid"),
            block.get("zip"),
            block.get("sample").and_then(|s| s.get("ranges")),
            block.get("centered").and_then(|c| c.get("center")),
        ];
        for (k, v) in sections
            .into_iter()
            .flatten()
            .filter_map(Value::as_object)
            .flatten()
        {
            let linked = v.get("link").and_then(Value::as_array);
            let linked = linked.into_iter().flatten().filter_map(Value::as_str);
            for p in std::iter::once(k.as_str()).chain(linked) {
                if !out.iter().any(|q| q == p) {
                    out.push(p.to_owned());
                }
            }
        }
    }
    out
}

/// Whether the document's sweep has a `critical_speed` block.
pub fn has_critical_search(document: Option<&Value>) -> bool {
    document
        .and_then(|d| d.get("sweep"))
        .and_then(Value::as_array)
        .is_some_and(|b| b.iter().any(|b| b.get("critical_speed").is_some()))
}

/// The speed range `[lo, hi]` [km/h] the document's critical-speed searches cover (the union
/// over its blocks), when it has any.
pub fn critical_speed_range(document: Option<&Value>) -> Option<(f64, f64)> {
    let blocks = document
        .and_then(|d| d.get("sweep"))
        .and_then(Value::as_array)?;
    let mut out: Option<(f64, f64)> = None;
    for b in blocks {
        let Some(r) = b
            .get("critical_speed")
            .and_then(|c| c.get("speed_kmh"))
            .and_then(Value::as_array)
        else {
            continue;
        };
        if let [Some(lo), Some(hi)] = [r.first(), r.get(1)].map(|v| v.and_then(Value::as_f64)) {
            out = Some(out.map_or((lo, hi), |(a, b)| (a.min(lo), b.max(hi))));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn axes(paths: &[&str]) -> Vec<SummaryAxis> {
        paths.iter().map(|p| SummaryAxis::numeric(p, "")).collect()
    }

    #[test]
    fn zip_axes_are_one_dimension_and_samples_are_marked() {
        let doc = json!({"sweep": [{"zip": {"vehicle.k_tf": [1, 2], "vehicle.c_tf": [3, 4]},
                                    "grid": {"speed_kmh": [40, 50]}}]});
        let d = dimensions(
            Some(&doc),
            &axes(&["vehicle.k_tf", "vehicle.c_tf", "speed_kmh"]),
        );
        assert_eq!(
            d,
            vec![
                Dimension {
                    axes: vec![0, 1],
                    role: Role::Zip
                },
                Dimension {
                    axes: vec![2],
                    role: Role::Grid
                },
            ]
        );
        let doc = json!({"sweep": [{"sample": {"method": "lhs", "n": 5,
                          "ranges": {"speed_kmh": [20, 100], "road.amplitude_m": [0.02, 0.1]}}}]});
        let d = dimensions(Some(&doc), &axes(&["speed_kmh", "road.amplitude_m"]));
        assert!(d.iter().all(|d| d.role == Role::Sample) && d.len() == 2);
        assert_eq!(dimensions(None, &axes(&["x"]))[0].role, Role::Grid);
        let mut paths = swept_paths(Some(&doc));
        paths.sort();
        assert_eq!(paths, ["road.amplitude_m", "speed_kmh"]);
        let doc = json!({"sweep": [{"centered": {"center": {"speed_kmh": 50}, "steps": 2}}]});
        assert_eq!(swept_paths(Some(&doc)), ["speed_kmh"]);
        // A linked path moves with its axis: one dimension, never a fake grid.
        let doc = json!({"sweep": [{"grid": {"road.class": ["C", "D"],
            "vehicle.k_lf": {"values": [6e5, 8e5], "link": ["vehicle.k_lr"]}}}]});
        let d = dimensions(
            Some(&doc),
            &axes(&["road.class", "vehicle.k_lf", "vehicle.k_lr"]),
        );
        assert_eq!(
            d,
            vec![
                Dimension {
                    axes: vec![0],
                    role: Role::Grid
                },
                Dimension {
                    axes: vec![1, 2],
                    role: Role::Grid
                },
            ]
        );
    }
}

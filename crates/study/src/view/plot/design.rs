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
    // (axis path, role, zip id) from the sweep blocks, first mention wins.
    let mut known: Vec<(String, Role, usize)> = Vec::new();
    let blocks = document
        .and_then(|d| d.get("sweep"))
        .and_then(Value::as_array)
        .cloned()
        .unwrap_or_default();
    for (b, block) in blocks.iter().enumerate() {
        let keys = |section: &str| -> Vec<String> {
            let obj = match section {
                "sample" => block.get("sample").and_then(|s| s.get("ranges")),
                s => block.get(s),
            };
            obj.and_then(Value::as_object)
                .map(|o| o.keys().cloned().collect())
                .unwrap_or_default()
        };
        for (section, role) in [
            ("grid", Role::Grid),
            ("zip", Role::Zip),
            ("sample", Role::Sample),
        ] {
            for k in keys(section) {
                if !known.iter().any(|(p, _, _)| *p == k) {
                    known.push((k, role, b));
                }
            }
        }
    }
    let mut dims: Vec<Dimension> = Vec::new();
    let mut zip_of: Vec<(usize, usize)> = Vec::new(); // (block, dim index)
    for (i, a) in axes.iter().enumerate() {
        match known.iter().find(|(p, _, _)| *p == a.path) {
            Some((_, Role::Zip, b)) => match zip_of.iter().find(|(zb, _)| zb == b) {
                Some(&(_, d)) => dims[d].axes.push(i),
                None => {
                    zip_of.push((*b, dims.len()));
                    dims.push(Dimension {
                        axes: vec![i],
                        role: Role::Zip,
                    });
                }
            },
            Some((_, role, _)) => dims.push(Dimension {
                axes: vec![i],
                role: *role,
            }),
            None => dims.push(Dimension {
                axes: vec![i],
                role: Role::Grid,
            }),
        }
    }
    dims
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
    }
}

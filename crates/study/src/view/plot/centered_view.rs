//! A centered design (`centered.center`: one parameter at a time varied around a centre) drawn
//! as a vehicle engineer reads it: every varied parameter its own curve through the centre run,
//! against the change from its centre value in per cent (a "spider" plot), instead of a fake
//! grid in which all but the centre's curve are single points.

use serde_json::Value;

use super::*;

/// Path of the x axis of the centered view: the change of a parameter from its centre value.
pub const CHANGE_AXIS: &str = "change from the centre value";
/// Path of the text axis of the centered view: which parameter is varied.
pub const PARAMETER_AXIS: &str = "varied parameter";

/// The centre of the document's (first) centered block: axis path and centre value.
pub fn centre_of(document: Option<&Value>) -> Option<Vec<(String, f64)>> {
    let blocks = document?.get("sweep")?.as_array()?;
    let centre = blocks
        .iter()
        .find_map(|b| b.get("centered")?.get("center")?.as_object())?;
    Some(
        centre
            .iter()
            .filter_map(|(k, v)| Some((k.clone(), v.as_f64()?)))
            .collect(),
    )
}

/// The change of `v` from `c` [%], to 1e-9 %: the steps `c (1 + k f)` of the design come back
/// as one value per step for every parameter (`0.055` from `0.05` gave 10.000000000000009 %
/// where other parameters gave 10 %, and the heat map two columns).
fn percent_change(v: f64, c: f64) -> f64 {
    (100.0 * (v - c) / c * 1e9).round() / 1e9
}

/// The rows of a centered `summary` over [`CHANGE_AXIS`] [%] and [`PARAMETER_AXIS`]: each run
/// that moves one parameter away from the centre at its change, the centre run (every parameter
/// at its centre) once per parameter at 0 %. `None` when the design is not centered, or its
/// axes are not the centre's.
pub fn centered_view(summary: &Summary) -> Option<Summary> {
    let centre = centre_of(summary.document.as_ref())?;
    let at: Vec<(usize, f64)> = centre
        .iter()
        .map(|(p, c)| Some((summary.axes.iter().position(|a| a.path == *p)?, *c)))
        .collect::<Option<_>>()?;
    if at.len() < 2 || at.iter().any(|(_, c)| *c == 0.0) {
        return None;
    }
    let words: Vec<String> = at
        .iter()
        .map(|&(k, c)| {
            let a = &summary.axes[k];
            format!("{} (centre {})", axis_words(&a.path), a.text_with_unit(c))
        })
        .collect();
    let moved = |r: &SummaryRow, k: usize, c: f64| {
        r.axes[k].is_some_and(|v| (v - c).abs() > 1e-9 * c.abs().max(1.0))
    };
    let mut rows = Vec::new();
    for r in &summary.rows {
        let off: Vec<usize> = (0..at.len())
            .filter(|&i| moved(r, at[i].0, at[i].1))
            .collect();
        let mut push = |i: usize| {
            let (k, c) = at[i];
            let change = r.axes[k].map(|v| percent_change(v, c));
            rows.push(SummaryRow {
                axes: vec![change, Some(i as f64)],
                ..r.clone()
            });
        };
        match off.as_slice() {
            [] => (0..at.len()).for_each(&mut push),
            [i] => push(*i),
            _ => {}
        }
    }
    Some(Summary {
        dir: summary.dir.clone(),
        axes: vec![
            SummaryAxis::numeric(CHANGE_AXIS, "%"),
            SummaryAxis {
                path: PARAMETER_AXIS.to_owned(),
                unit: String::new(),
                categories: words,
            },
        ],
        rows,
        document: summary.document.clone(),
        critical: summary.critical.clone(),
        columns: summary.columns.clone(),
        source: summary.source.clone(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_step_is_one_change_for_every_parameter() {
        let c = 0.05_f64;
        let steps = [
            c * (1.0 - 0.2),
            c * (1.0 - 0.1),
            c * (1.0 + 0.1),
            c * (1.0 + 0.2),
        ];
        assert_ne!(
            100.0 * (steps[2] - c) / c,
            10.0,
            "the raw change is not 10 %"
        );
        let changes: Vec<f64> = steps.iter().map(|&v| percent_change(v, c)).collect();
        assert_eq!(changes, [-20.0, -10.0, 10.0, 20.0]);
        assert_eq!(percent_change(246000.0 * 1.05, 246000.0), 5.0);
    }
}

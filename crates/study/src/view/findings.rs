//! What a sweep found, in sentences written from its data, for the top of the report: the
//! run counts and failures, where each wheel first leaves the road (along the speed, or the
//! first swept axis), the largest total and the longest single loss of contact and where, and
//! the lowest critical speed of each wheel.

use std::collections::BTreeMap;

use ridesweep_core::model::WHEEL_NAMES;

use crate::view::plot::{Summary, SummaryRow, axis_words, short};

/// `at 40.6 km/h, front suspension stiffness = 150000 N/m`: the swept values of a row.
fn where_(summary: &Summary, row: &SummaryRow) -> String {
    let parts: Vec<String> = summary
        .axes
        .iter()
        .zip(&row.axes)
        .filter_map(|(a, v)| {
            let v = (*v)?;
            Some(if a.path == "speed_kmh" || a.path == "speed_m_s" {
                format!("at {}", a.text_with_unit(v))
            } else {
                format!("{} = {}", axis_words(&a.path), a.text_with_unit(v))
            })
        })
        .collect();
    if parts.is_empty() {
        format!("in run {}", row.run_id)
    } else {
        format!("in run {} ({})", row.run_id, parts.join(", "))
    }
}

/// The findings of `summary`, one sentence each.
pub fn findings(summary: &Summary) -> Vec<String> {
    let mut out = Vec::new();
    let rows = &summary.rows;
    let ok: Vec<&SummaryRow> = rows.iter().filter(|r| r.status == "ok").collect();
    if !rows.is_empty() {
        let failed: Vec<&SummaryRow> = rows.iter().filter(|r| r.status != "ok").collect();
        if failed.is_empty() {
            out.push(format!("All {} runs finished.", rows.len()));
        } else {
            let mut by_reason: BTreeMap<&str, Vec<u64>> = BTreeMap::new();
            for r in &failed {
                let reason = r.status.strip_prefix("failed: ").unwrap_or(&r.status);
                by_reason.entry(reason).or_default().push(r.run_id);
            }
            let reasons: Vec<String> = by_reason
                .iter()
                .map(|(reason, ids)| {
                    let shown: Vec<String> = ids.iter().take(5).map(u64::to_string).collect();
                    let more = if ids.len() > 5 { ", ..." } else { "" };
                    format!(
                        "{reason} (run{} {}{more})",
                        if ids.len() == 1 { "" } else { "s" },
                        shown.join(", ")
                    )
                })
                .collect();
            out.push(format!(
                "{} of {} runs failed: {}.",
                failed.len(),
                rows.len(),
                reasons.join("; ")
            ));
        }
    }
    if !ok.is_empty() {
        // Along the speed when it is swept, else the first axis.
        let k = summary
            .axes
            .iter()
            .position(|a| a.path == "speed_kmh" || a.path == "speed_m_s")
            .or(if summary.axes.is_empty() {
                None
            } else {
                Some(0)
            });
        for (j, wheel_name) in WHEEL_NAMES.iter().enumerate() {
            let lifted: Vec<&&SummaryRow> = ok
                .iter()
                .filter(|r| r.t_lc_s[j].is_some_and(|t| t > 0.0))
                .collect();
            let name = format!("Wheel {} ({})", j + 1, wheel_name);
            if lifted.is_empty() {
                out.push(format!("{name} never leaves the road."));
                continue;
            }
            match k {
                Some(k) => {
                    let a = &summary.axes[k];
                    let first = lifted
                        .iter()
                        .filter_map(|r| r.axes[k])
                        .fold(f64::INFINITY, f64::min);
                    let what = if a.path.starts_with("speed") {
                        format!("at {}", a.text_with_unit(first))
                    } else {
                        format!("at {} = {}", axis_words(&a.path), a.text_with_unit(first))
                    };
                    out.push(format!(
                        "{name} first leaves the road {what} (in {} of {} runs).",
                        lifted.len(),
                        ok.len()
                    ));
                }
                None => out.push(format!("{name} leaves the road.")),
            }
        }
        // The largest value over runs and wheels, the first in run order on a tie.
        let best = |f: &dyn Fn(&SummaryRow, usize) -> Option<f64>| {
            let mut top: Option<(f64, usize, &SummaryRow)> = None;
            for r in &ok {
                for j in 0..4 {
                    if let Some(v) = f(r, j).filter(|v| v.is_finite())
                        && top.is_none_or(|t| v > t.0)
                    {
                        top = Some((v, j, *r));
                    }
                }
            }
            top
        };
        if let Some((t, j, r)) = best(&|r, j| r.t_lc_s[j]).filter(|b| b.0 > 0.0) {
            out.push(format!(
                "The largest total loss of contact is T_LC = {} s, wheel {} ({}), {}.",
                short(t),
                j + 1,
                WHEEL_NAMES[j],
                where_(summary, r)
            ));
        }
        if let Some((t, j, r)) = best(&|r, j| r.longest_flight_s[j]).filter(|b| b.0 > 0.0) {
            out.push(format!(
                "The longest single loss of contact is {} s, wheel {} ({}), {}.",
                short(t),
                j + 1,
                WHEEL_NAMES[j],
                where_(summary, r)
            ));
        }
        if let Some((v, j, r)) = best(&|r, j| r.r_max_n[j]) {
            out.push(format!(
                "The highest road reaction is {} kN, wheel {} ({}), {}.",
                short((v / 10.0).round() / 100.0),
                j + 1,
                WHEEL_NAMES[j],
                where_(summary, r)
            ));
        }
    }
    if let Some(c) = &summary.critical {
        for (j, wheel_name) in WHEEL_NAMES.iter().enumerate() {
            let speeds: Vec<f64> = c
                .rows
                .iter()
                .filter(|r| r.wheel == j && r.status == "ok")
                .filter_map(|r| r.speed_kmh)
                .collect();
            let n = c.rows.iter().filter(|r| r.wheel == j).count();
            if speeds.is_empty() {
                out.push(format!(
                    "Wheel {} ({}) keeps contact over the searched speeds in all {n} combinations.",
                    j + 1,
                    wheel_name
                ));
            } else {
                let lo = speeds.iter().copied().fold(f64::INFINITY, f64::min);
                let hi = speeds.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                out.push(format!(
                    "Critical speed of wheel {} ({}): {} to {} km/h over {} of {n} combinations.",
                    j + 1,
                    wheel_name,
                    short((lo * 10.0).round() / 10.0),
                    short((hi * 10.0).round() / 10.0),
                    speeds.len()
                ));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::view::plot::SummaryAxis;
    use std::path::PathBuf;

    fn row(id: u64, speed: f64, t_lc: [f64; 4], status: &str) -> SummaryRow {
        SummaryRow {
            run_id: id,
            axes: vec![Some(speed)],
            status: status.to_owned(),
            t_lc_s: t_lc.map(Some),
            lift_offs: [Some(1); 4],
            longest_flight_s: t_lc.map(|t| Some(t / 2.0)),
            r_max_n: [Some(50_000.0), Some(61_234.0), Some(1.0), Some(2.0)],
            values: Vec::new(),
        }
    }

    #[test]
    fn findings_say_where_each_wheel_first_lifts_and_what_failed() {
        let summary = Summary {
            dir: PathBuf::from("x"),
            axes: vec![SummaryAxis::numeric("speed_kmh", "km/h")],
            rows: vec![
                row(0, 30.0, [0.0; 4], "ok"),
                row(1, 40.6, [0.1, 0.0, 0.0, 0.0], "ok"),
                row(
                    2,
                    50.0,
                    [0.3, 0.2, 0.0, 0.0],
                    "failed: injected failure in run 2",
                ),
                row(3, 80.0, [2.05, 0.4, 0.0, 0.0], "ok"),
            ],
            document: None,
            critical: None,
            columns: Vec::new(),
            source: crate::view::plot::Source::Summary,
        };
        let f = findings(&summary);
        assert_eq!(
            f[0],
            "1 of 4 runs failed: injected failure in run 2 (run 2)."
        );
        assert_eq!(
            f[1],
            "Wheel 1 (front-left) first leaves the road at 40.6 km/h (in 2 of 3 runs)."
        );
        assert_eq!(
            f[2],
            "Wheel 2 (front-right) first leaves the road at 80 km/h (in 1 of 3 runs)."
        );
        assert_eq!(f[3], "Wheel 3 (rear-left) never leaves the road.");
        assert!(f.contains(&"The largest total loss of contact is T_LC = 2.05 s, wheel 1 (front-left), in run 3 (at 80 km/h).".to_owned()), "{f:?}");
        assert!(f.contains(&"The longest single loss of contact is 1.025 s, wheel 1 (front-left), in run 3 (at 80 km/h).".to_owned()), "{f:?}");
        assert!(f.contains(&"The highest road reaction is 61.23 kN, wheel 2 (front-right), in run 0 (at 30 km/h).".to_owned()), "{f:?}");
    }
}

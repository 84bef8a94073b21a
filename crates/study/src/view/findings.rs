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

/// `1 run`, `2 runs`.
fn runs(n: usize) -> String {
    format!("{n} run{}", if n == 1 { "" } else { "s" })
}

/// The findings of `summary`, one sentence each. `study_runs` is the number of runs of the
/// whole study (from the manifests), when known: with fewer rows, the findings say that they
/// cover the finished runs only.
pub fn findings(summary: &Summary, study_runs: Option<u64>) -> Vec<String> {
    let mut out = Vec::new();
    let rows = &summary.rows;
    let ok: Vec<&SummaryRow> = rows.iter().filter(|r| r.status == "ok").collect();
    let total = study_runs.map_or(rows.len(), |n| (n as usize).max(rows.len()));
    let partial = total > rows.len();
    if rows.is_empty() && summary.critical.is_some() {
        out.push(
            "The study has no sweep runs, only critical-speed searches: the findings are their critical speeds."
                .to_owned(),
        );
    } else if partial {
        out.push(format!(
            "{} of {total} runs finished ({} not yet computed); the findings below cover the finished runs only.",
            rows.len(),
            total - rows.len()
        ));
    }
    if !rows.is_empty() {
        let failed: Vec<&SummaryRow> = rows.iter().filter(|r| r.status != "ok").collect();
        if failed.is_empty() {
            if !partial {
                out.push(match rows.len() {
                    1 => "The study's 1 run finished.".to_owned(),
                    n => format!("All {n} runs finished."),
                });
            }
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
            let of = if partial {
                format!("{} finished runs", rows.len())
            } else {
                runs(rows.len())
            };
            out.push(format!(
                "{} of {of} failed: {}.",
                failed.len(),
                reasons.join("; ")
            ));
        }
    }
    if !ok.is_empty() {
        let scattered = scattered_design(summary.document.as_ref());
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
                // Of the finished runs only: a failed run says nothing of its wheels (a run
                // stopped for contact chattering left the road thousands of times).
                out.push(if ok.len() == rows.len() {
                    format!("{name} never leaves the road.")
                } else {
                    format!(
                        "{name} never leaves the road in the {} that finished without failing.",
                        runs(ok.len())
                    )
                });
                continue;
            }
            let first = k.filter(|_| !scattered).and_then(|k| {
                let a = &summary.axes[k];
                let first = lifted
                    .iter()
                    .filter_map(|r| r.axes[k])
                    .fold(f64::INFINITY, f64::min);
                first.is_finite().then_some((a, first))
            });
            let share = format!("{} of {}", lifted.len(), runs(ok.len()));
            match first {
                // One axis: the value where the wheel first lifts along it.
                Some((a, first)) if summary.axes.len() == 1 => {
                    let what = if a.path.starts_with("speed") {
                        format!("at {}", a.text_with_unit(first))
                    } else {
                        format!("at {} = {}", axis_words(&a.path), a.text_with_unit(first))
                    };
                    out.push(format!("{name} first leaves the road {what} (in {share})."));
                }
                // More axes: the lowest value over all of them, said as such (the onset at
                // each value of the others is the critical-speed search's).
                Some((a, first)) => out.push(format!(
                    "{name} leaves the road in {share}; the lowest {} at which it does, at any value of the other axes, is {}.",
                    axis_words(&a.path),
                    a.text_with_unit(first)
                )),
                // A sampled or centred design has no onset along an axis: its smallest value
                // among the runs that lifted is only the smallest value sampled.
                None => out.push(format!("{name} leaves the road in {share}.")),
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
        // Over a partial dataset the extremes are those of the finished runs.
        let among = if partial { " of the finished runs" } else { "" };
        if let Some((t, j, r)) = best(&|r, j| r.t_lc_s[j]).filter(|b| b.0 > 0.0) {
            out.push(format!(
                "The largest total loss of contact{among} is T_LC = {} s, wheel {} ({}), {}.",
                short(t),
                j + 1,
                WHEEL_NAMES[j],
                where_(summary, r)
            ));
        }
        if let Some((t, j, r)) = best(&|r, j| r.longest_flight_s[j]).filter(|b| b.0 > 0.0) {
            out.push(format!(
                "The longest single loss of contact{among} is {} s, wheel {} ({}), {}.",
                short(t),
                j + 1,
                WHEEL_NAMES[j],
                where_(summary, r)
            ));
        }
        if let Some((v, j, r)) = best(&|r, j| r.r_max_n[j]) {
            out.push(format!(
                "The highest road reaction{among} is {} kN, wheel {} ({}), {}.",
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

/// Whether the study document has a `sample` or `centered` block: its runs are points, not
/// a grid, so no axis has an onset to report.
fn scattered_design(document: Option<&serde_json::Value>) -> bool {
    document
        .and_then(|d| d.get("sweep"))
        .and_then(serde_json::Value::as_array)
        .is_some_and(|blocks| {
            blocks
                .iter()
                .any(|b| b.get("sample").is_some() || b.get("centered").is_some())
        })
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
        let f = findings(&summary, Some(4));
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
        // Of the 3 runs that finished: the failed one says nothing of its wheels (the report
        // said "never leaves the road" of wheels whose runs failed for contact chattering).
        assert_eq!(
            f[3],
            "Wheel 3 (rear-left) never leaves the road in the 3 runs that finished without failing."
        );
        assert!(f.contains(&"The largest total loss of contact is T_LC = 2.05 s, wheel 1 (front-left), in run 3 (at 80 km/h).".to_owned()), "{f:?}");
        assert!(f.contains(&"The longest single loss of contact is 1.025 s, wheel 1 (front-left), in run 3 (at 80 km/h).".to_owned()), "{f:?}");
        assert!(f.contains(&"The highest road reaction is 61.23 kN, wheel 2 (front-right), in run 0 (at 30 km/h).".to_owned()), "{f:?}");
    }

    fn summary_of(rows: Vec<SummaryRow>) -> Summary {
        Summary {
            dir: PathBuf::from("x"),
            axes: vec![SummaryAxis::numeric("speed_kmh", "km/h")],
            rows,
            document: None,
            critical: None,
            columns: Vec::new(),
            source: crate::view::plot::Source::Summary,
        }
    }

    /// The report said "first leaves the road at body mass = 1801 kg" for a Sobol' design (the
    /// smallest mass sampled) and "at 40 km/h" on a grid where that held at one amplitude only.
    #[test]
    fn no_onset_is_claimed_for_a_sampled_design_or_over_other_axes() {
        let rows = vec![
            row(0, 30.0, [0.2, 0.0, 0.0, 0.0], "ok"),
            row(1, 40.0, [0.1, 0.0, 0.0, 0.0], "ok"),
        ];
        let mut sampled = summary_of(rows.clone());
        sampled.document = Some(serde_json::json!({"sweep": [{"sample": {"n": 2}}]}));
        let f = findings(&sampled, Some(2));
        assert!(
            f.contains(&"Wheel 1 (front-left) leaves the road in 2 of 2 runs.".to_owned()),
            "{f:?}"
        );
        let mut centred = summary_of(rows.clone());
        centred.document = Some(serde_json::json!({"sweep": [{"centered": {}}]}));
        assert!(
            !findings(&centred, Some(2))
                .iter()
                .any(|l| l.contains("first"))
        );

        let mut two = summary_of(
            rows.into_iter()
                .map(|mut r| {
                    r.axes.push(Some(0.05));
                    r
                })
                .collect(),
        );
        two.axes.push(SummaryAxis::numeric("road.amplitude_m", "m"));
        let f = findings(&two, Some(2));
        assert!(
            f.contains(&"Wheel 1 (front-left) leaves the road in 2 of 2 runs; the lowest speed at which it does, at any value of the other axes, is 30 km/h.".to_owned()),
            "{f:?}"
        );
    }

    #[test]
    fn a_partial_dataset_is_called_partial() {
        let summary = summary_of(vec![
            row(0, 30.0, [0.0; 4], "ok"),
            row(1, 40.0, [0.1, 0.0, 0.0, 0.0], "ok"),
            row(2, 50.0, [0.3; 4], "failed: injected failure in run 2"),
        ]);
        let f = findings(&summary, Some(1_000_000));
        assert_eq!(
            f[0],
            "3 of 1000000 runs finished (999997 not yet computed); the findings below cover the finished runs only."
        );
        assert_eq!(
            f[1],
            "1 of 3 finished runs failed: injected failure in run 2 (run 2)."
        );
        assert!(!f.iter().any(|l| l.starts_with("All ")), "{f:?}");
        assert!(
            f.contains(&"The largest total loss of contact of the finished runs is T_LC = 0.1 s, wheel 1 (front-left), in run 1 (at 40 km/h).".to_owned()),
            "{f:?}"
        );
        let whole = findings(&summary_of(vec![row(0, 30.0, [0.2; 4], "ok")]), Some(1));
        assert_eq!(whole[0], "The study's 1 run finished.");
        assert_eq!(
            whole[1],
            "Wheel 1 (front-left) first leaves the road at 30 km/h (in 1 of 1 run)."
        );
    }

    #[test]
    fn a_study_without_sweep_runs_says_so() {
        let mut summary = summary_of(Vec::new());
        summary.critical = Some(crate::view::plot::Critical::default());
        let f = findings(&summary, Some(0));
        assert_eq!(
            f[0],
            "The study has no sweep runs, only critical-speed searches: the findings are their critical speeds."
        );
        assert!(!f.iter().any(|l| l.contains("never leaves")), "{f:?}");
    }
}

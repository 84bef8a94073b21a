//! The sweep figures of an output directory, chosen from what its datasets hold.

use std::path::PathBuf;

use super::*;

/// What [`sweep_plots`] wrote and what it skipped.
#[derive(Debug, Clone, Default)]
pub struct SweepPlots {
    /// Files written (SVG and PNG of each plot).
    pub files: Vec<PathBuf>,
    /// Plots not drawn, and why.
    pub skipped: Vec<String>,
}

/// Writes the sweep plots of `summary` into `summary.dir/plots/`: `t_lc_curves` (needs one
/// axis) and `t_lc_heatmap` (needs two), each as `.svg` and `.png`.
pub fn sweep_plots(summary: &Summary) -> Result<SweepPlots, PlotError> {
    let dir = summary.dir.join(PLOTS_DIR);
    let mut out = SweepPlots::default();
    let name = summary.study_name();
    let road = summary.road_and_speed();
    if summary.rows.is_empty() && summary.critical.is_some() {
        out.skipped.push(
            "T_LC curves and heat map: the study has no runs, only critical-speed searches".into(),
        );
    } else if summary.axes.is_empty() {
        out.skipped.push(
            "T_LC curves and heat map: the study sweeps no axis; `ridesweep simulate` plots its run"
                .into(),
        );
    } else {
        let (rows, held) = summary.plotted_rows();
        if rows.is_empty() {
            out.skipped
                .push("T_LC curves and heat map: no run finished with status ok".into());
        } else {
            let ax0 = &summary.axes[0];
            let mut t1 = format!(
                "{name}: total time of loss of contact T_LC per wheel vs {}",
                axis_label(&ax0.path, &ax0.unit)
            );
            if !held.is_empty() {
                t1.push_str(&format!(" ({held})"));
            }
            let title = vec![t1, road.clone()];
            out.files.extend(save(
                &CurvesView {
                    title,
                    summary,
                    rows: rows.clone(),
                },
                &dir,
                "t_lc_curves",
            )?);
            if summary.axes.len() >= 2 {
                let ax1 = &summary.axes[1];
                let mut t1 = format!(
                    "{name}: T_LC per wheel over {} and {}",
                    axis_label(&ax0.path, &ax0.unit),
                    axis_label(&ax1.path, &ax1.unit)
                );
                if !held.is_empty() {
                    t1.push_str(&format!(" ({held})"));
                }
                let rows: Vec<&SummaryRow> =
                    rows.into_iter().filter(|r| r.axes[1].is_some()).collect();
                if rows.is_empty() {
                    out.skipped
                        .push("T_LC heat map: no run sets both of the first two axes".into());
                } else {
                    out.files.extend(save(
                        &HeatView {
                            title: vec![t1, road],
                            summary,
                            rows,
                        },
                        &dir,
                        "t_lc_heatmap",
                    )?);
                }
            } else {
                out.skipped
                    .push("T_LC heat map: needs two swept axes, the study sweeps one".into());
            }
        }
    }
    match &summary.critical {
        Some(c) => {
            let mut blocks: Vec<u32> = c.rows.iter().map(|r| r.block).collect();
            blocks.sort_unstable();
            blocks.dedup();
            for b in blocks {
                let stem = if b == blocks_first(c) {
                    "critical_speed".to_owned()
                } else {
                    format!("critical_speed_block_{b}")
                };
                let view = CriticalView::new(summary, c, b);
                out.files.extend(save(&view, &dir, &stem)?);
            }
        }
        None => out
            .skipped
            .push("critical-speed curves: no `critical/` dataset in this directory".into()),
    }
    Ok(out)
}

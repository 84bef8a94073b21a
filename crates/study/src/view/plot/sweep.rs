//! The sweep figures of an output directory, chosen from what its datasets hold.

use std::path::{Path, PathBuf};

use super::*;

/// What [`sweep_plots`] wrote and what it skipped.
#[derive(Debug, Clone, Default)]
pub struct SweepPlots {
    /// Files written (SVG and PNG of each plot).
    pub files: Vec<PathBuf>,
    /// Plots not drawn, and why.
    pub skipped: Vec<String>,
}

/// The file stem of a figure: `t_lc_curves`, `r_max_heatmap_wheel1_vs_speed_kmh`.
fn stem(metric: &str, kind: Kind, request: &PlotRequest) -> String {
    let kind = match kind {
        Kind::Curves => "curves",
        Kind::Heat => "heatmap",
        Kind::Scatter => "scatter",
    };
    let clean = |s: &str| -> String {
        s.chars()
            .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
            .collect()
    };
    let mut s = format!("{}_{kind}", clean(metric));
    if let Some(w) = request.wheel {
        s.push_str(&format!("_wheel{w}"));
    }
    if let Some(x) = &request.x {
        s.push_str(&format!("_vs_{}", clean(x)));
    }
    if let Some(b) = &request.by {
        s.push_str(&format!("_by_{}", clean(b)));
    }
    s
}

/// Writes the figure of `sel` as `dir/stem.{svg,png}`.
fn save_selection(sel: &Selection, dir: &Path, stem: &str) -> Result<Vec<PathBuf>, PlotError> {
    match sel.kind {
        Kind::Curves => save(&CurvesFigure { sel }, dir, stem),
        Kind::Heat => save(&HeatFigure { sel }, dir, stem),
        Kind::Scatter => save(&ScatterFigure { sel }, dir, stem),
    }
}

/// Writes the figures `request` asks for into `summary.dir/plots/`: per metric (default
/// `t_lc`) its curves, heat map or scatter plot, chosen from the design unless `request` says;
/// with no choice of axes, a heat map as well when there is a second grid dimension. The metric
/// `critical_speed` draws the critical-speed table. Unknown names are errors that list what
/// exists.
pub fn metric_plots(summary: &Summary, request: &PlotRequest) -> Result<SweepPlots, PlotError> {
    let dir = summary.dir.join(PLOTS_DIR);
    let mut out = SweepPlots::default();
    let defaults = vec!["t_lc".to_owned()];
    let metrics = if request.metrics.is_empty() {
        &defaults
    } else {
        &request.metrics
    };
    for name in metrics {
        if name.starts_with("critical_speed") {
            critical_plots(summary, &dir, &mut out)?;
            continue;
        }
        if summary.rows.is_empty() && summary.critical.is_some() {
            out.skipped.push(format!(
                "{name}: the study has no runs, only critical-speed searches (try --metric critical_speed)"
            ));
            continue;
        }
        if summary.axes.is_empty() && request.x.is_none() {
            out.skipped.push(format!(
                "{name}: the study sweeps no axis; `ridesweep simulate` plots its run"
            ));
            continue;
        }
        let metric = resolve_metric(summary, name, request.wheel)?;
        let sel = Selection::new(summary, request, metric.clone())?;
        if sel.rows.is_empty() {
            out.skipped
                .push(format!("{name}: no run finished with status ok"));
            continue;
        }
        out.files
            .extend(save_selection(&sel, &dir, &stem(name, sel.kind, request))?);
        let chosen = request.x.is_some() || request.by.is_some() || request.heatmap;
        if !chosen && sel.kind == Kind::Curves {
            if sel.by.is_some() {
                let heat = PlotRequest {
                    heatmap: true,
                    ..request.clone()
                };
                let sel = Selection::new(summary, &heat, metric)?;
                out.files
                    .extend(save_selection(&sel, &dir, &stem(name, sel.kind, request))?);
            } else {
                out.skipped.push(format!(
                    "{name} heat map: needs two swept dimensions, the study sweeps one"
                ));
            }
        }
    }
    Ok(out)
}

/// Writes the default sweep plots of `summary` into `summary.dir/plots/`: `t_lc_curves` (or
/// `t_lc_scatter` for a sampled design) and `t_lc_heatmap` (with two grid dimensions), and the
/// critical-speed curves, each as `.svg` and `.png`.
pub fn sweep_plots(summary: &Summary) -> Result<SweepPlots, PlotError> {
    let dir = summary.dir.join(PLOTS_DIR);
    let mut out = metric_plots(summary, &PlotRequest::default())?;
    critical_plots(summary, &dir, &mut out)?;
    Ok(out)
}

/// Draws the critical-speed figures of `summary` (one per block) into `dir`.
fn critical_plots(summary: &Summary, dir: &Path, out: &mut SweepPlots) -> Result<(), PlotError> {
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
                out.files.extend(save(&view, dir, &stem)?);
            }
        }
        None => out
            .skipped
            .push("critical-speed curves: no `critical/` dataset in this directory".into()),
    }
    Ok(())
}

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
    let clean = file_word;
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

/// `s` for a file name: every character but ASCII letters and digits as `_`.
fn file_word(s: &str) -> String {
    s.chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect()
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
/// with no choice of axes, a heat map as well when there is a second grid dimension. A metric
/// `TABLE.COLUMN` (or `request.table`) draws from another table ([`Table`]: `critical`,
/// `audit`, `sensitivity`); `critical_speed` names the critical table. Unknown names are
/// errors that list what exists.
pub fn metric_plots(summary: &Summary, request: &PlotRequest) -> Result<SweepPlots, PlotError> {
    let dir = summary.dir.join(PLOTS_DIR);
    let mut out = SweepPlots::default();
    let table = request.table.unwrap_or(Table::Summary);
    let defaults = vec![table.default_metric().to_owned()];
    let metrics = if request.metrics.is_empty() {
        &defaults
    } else {
        &request.metrics
    };
    for full in metrics {
        let (table, name) = split_table(full, table);
        if table == Table::Summary {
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
        }
        let mut sources = table_summaries(summary, table)?;
        // A centered design with no choice of axes: each parameter a curve through the centre.
        let chosen = request.x.is_some() || request.by.is_some() || !request.filters.is_empty();
        if table == Table::Summary
            && !chosen
            && let Some(view) = centered_view(summary)
        {
            sources = vec![std::borrow::Cow::Owned(view)];
        }
        // Blocks that set different axes (one sweeps speed, another a stiffness, or speed and
        // a stiffness): a figure per set of axes, since a row leaves the axes its block does not
        // set null, and one figure of both would drop one block's runs or all of them.
        let mut suffixes = vec![String::new(); sources.len()];
        if table == Table::Summary
            && sources.len() == 1
            && let Some(groups) = by_axis_set(&sources[0])
        {
            // An axis the request names must be one of the study's (the error lists them all).
            for a in request.x.iter().chain(&request.by) {
                axis_index(summary, a)?;
            }
            suffixes = groups.iter().map(|(_, s)| s.clone()).collect();
            sources = groups
                .into_iter()
                .map(|(g, _)| std::borrow::Cow::Owned(g))
                .collect();
        }
        let first_block = sources.first().map(|s| block_of(s));
        let mut filter_miss: Option<PlotError> = None;
        let mut drawn = false;
        for (source, suffix) in sources.iter().zip(&suffixes) {
            let name = if name.is_empty() {
                // The sensitivity tables: the first of ST, mu*, elasticity there is.
                ["st", "mu_star", "elasticity"]
                    .into_iter()
                    .find(|m| source.columns.iter().any(|c| c.name == *m))
                    .or(source.columns.first().map(|c| c.name.as_str()))
                    .unwrap_or("st")
            } else {
                name
            };
            let prefix = match table {
                Table::Summary | Table::Critical => String::new(),
                t => format!("{}_", t.name()),
            };
            let stem_of = |kind: Kind, request: &PlotRequest| {
                let mut s = format!("{prefix}{}", stem(name, kind, request));
                if let Some(b) = block_of(source).filter(|b| Some(Some(*b)) != first_block) {
                    s.push_str(&format!("_block_{b}"));
                }
                s.push_str(suffix);
                s
            };
            // A set of blocks without an axis the request names (one the study sweeps
            // elsewhere): its runs cannot be drawn so.
            let named = request
                .x
                .iter()
                .chain(&request.by)
                .map(String::as_str)
                .chain(
                    request
                        .filters
                        .iter()
                        .filter_map(|f| Some(f.split_once('=')?.0.trim())),
                );
            let lacking: Vec<&str> = named
                .filter(|a| {
                    summary.axes.iter().any(|x| x.path == *a)
                        && !source.axes.iter().any(|x| x.path == *a)
                })
                .collect();
            let split = suffixes.len() > 1;
            let set_words = if split {
                let set: Vec<&str> = source.axes.iter().map(|x| x.path.as_str()).collect();
                format!(
                    " of the runs of the sweep blocks that set {}",
                    set.join(", ")
                )
            } else {
                String::new()
            };
            if let Some(a) = lacking.first() {
                out.skipped
                    .push(format!("{name}{set_words}: they do not set `{a}`"));
                continue;
            }
            let metric = resolve_metric(source, name, request.wheel)?;
            if source.axes.is_empty() {
                out.skipped.push(format!(
                    "{name} of the {} table: no axis to draw it against",
                    table.name()
                ));
                continue;
            }
            if matches!(source.source, Source::Summary | Source::Audit) {
                refuse_all_null(source, &metric)?;
            }
            let sel = match Selection::new(source, request, metric.clone()) {
                // A filter value the runs of other blocks have: these are skipped, and the
                // error stands only when no set has it.
                Err(e @ PlotError::Unknown { what, .. })
                    if split && what == "value of the filter" =>
                {
                    out.skipped.push(format!("{name}{set_words}: {e}"));
                    filter_miss.get_or_insert(e);
                    continue;
                }
                sel => sel?,
            };
            if sel.rows.is_empty() {
                out.skipped.push(format!(
                    "{name}: no row of the {} table with status ok",
                    table.name()
                ));
                continue;
            }
            out.files
                .extend(save_selection(&sel, &dir, &stem_of(sel.kind, request))?);
            let chosen = request.x.is_some() || request.by.is_some() || request.heatmap;
            if !chosen && sel.kind == Kind::Curves {
                // A heat map of x and the next dimension, also when that has too many values
                // for one curve each (e.g. the 13 outputs of a sensitivity table).
                let heat = PlotRequest {
                    heatmap: true,
                    ..request.clone()
                };
                match Selection::new(source, &heat, metric) {
                    Ok(sel) if sel.kind == Kind::Heat => {
                        out.files
                            .extend(save_selection(&sel, &dir, &stem_of(sel.kind, request))?)
                    }
                    _ => out.skipped.push(format!(
                        "{name} heat map{set_words}: needs two swept dimensions, the table has one"
                    )),
                }
            }
            drawn = true;
        }
        if !drawn && let Some(e) = filter_miss {
            return Err(e);
        }
    }
    Ok(out)
}

/// The rows of `summary` split by the set of axes they set (a row's null axes are those its
/// sweep block does not set), in order of each set's first run, each with only its axes, and
/// the suffix of its figures' names: none for the first set, `_with_AXIS_AXIS..` for the
/// others. `None` when every row sets the same axes (the figure of the whole summary).
fn by_axis_set(summary: &Summary) -> Option<Vec<(Summary, String)>> {
    let mask = |r: &SummaryRow| -> Vec<bool> { r.axes.iter().map(Option::is_some).collect() };
    let mut sets: Vec<Vec<bool>> = Vec::new();
    for r in &summary.rows {
        let m = mask(r);
        if !sets.contains(&m) {
            sets.push(m);
        }
    }
    // A set of no axis (a block of one run at the base values) has nothing to be drawn
    // against: it is left to the others.
    sets.retain(|m| m.iter().any(|&b| b));
    if sets.len() < 2 {
        return None;
    }
    Some(
        sets.iter()
            .enumerate()
            .map(|(i, m)| {
                let keep: Vec<usize> = (0..m.len()).filter(|&k| m[k]).collect();
                let rows = summary
                    .rows
                    .iter()
                    .filter(|r| mask(r) == *m)
                    .map(|r| SummaryRow {
                        axes: keep.iter().map(|&k| r.axes[k]).collect(),
                        ..r.clone()
                    })
                    .collect();
                let paths: Vec<&str> = keep
                    .iter()
                    .map(|&k| summary.axes[k].path.as_str())
                    .collect();
                let group = Summary {
                    dir: summary.dir.clone(),
                    axes: keep.iter().map(|&k| summary.axes[k].clone()).collect(),
                    rows,
                    document: summary.document.as_ref().map(|d| blocks_setting(d, &paths)),
                    critical: summary.critical.clone(),
                    columns: summary.columns.clone(),
                    source: summary.source.clone(),
                };
                let suffix = if i == 0 {
                    String::new()
                } else {
                    let names: Vec<String> = keep
                        .iter()
                        .map(|&k| file_word(&summary.axes[k].path))
                        .collect();
                    format!("_with_{}", names.join("_"))
                };
                (group, suffix)
            })
            .collect(),
    )
}

/// `document` with only the sweep blocks that set exactly the axes `paths` (and the
/// critical-speed blocks, whose table is apart), so that a figure of those blocks' runs
/// describes their road and speed (at the base speed when they do not sweep it, not "speed
/// varies over the design"); the whole document when no block sets exactly those axes.
fn blocks_setting(document: &serde_json::Value, paths: &[&str]) -> serde_json::Value {
    use serde_json::Value;
    let Some(blocks) = document.get("sweep").and_then(Value::as_array) else {
        return document.clone();
    };
    let mut want: Vec<&str> = paths.to_vec();
    want.sort_unstable();
    let sets = |b: &Value| {
        let one = serde_json::json!({ "sweep": [b] });
        let mut swept = swept_paths(Some(&one));
        swept.sort_unstable();
        swept.iter().map(String::as_str).eq(want.iter().copied())
    };
    let critical = |b: &Value| b.get("critical_speed").is_some();
    if !blocks.iter().any(|b| !critical(b) && sets(b)) {
        return document.clone();
    }
    let mine: Vec<Value> = blocks
        .iter()
        .filter(|b| critical(b) || sets(b))
        .cloned()
        .collect();
    let mut d = document.clone();
    d["sweep"] = Value::Array(mine);
    d
}

/// The block of a critical-speed summary.
fn block_of(s: &Summary) -> Option<u32> {
    match s.source {
        Source::Critical { block, .. } => Some(block),
        _ => None,
    }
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

/// Draws the default critical-speed figures of `summary` into `dir`: per block the critical
/// speed of each wheel against the block's first axis, one curve per value of its second
/// (`critical_speed`, `critical_speed_block_N`).
fn critical_plots(summary: &Summary, dir: &Path, out: &mut SweepPlots) -> Result<(), PlotError> {
    let sources = critical_summaries(summary);
    // Only a study with critical-speed searches misses their dataset; without any, there is
    // nothing to say.
    if sources.is_empty() && has_critical_search(summary.document.as_ref()) {
        out.skipped
            .push("critical-speed curves: no `critical/` dataset in this directory".into());
    }
    let first = sources.first().and_then(block_of);
    for source in &sources {
        let stem = match block_of(source) {
            Some(b) if Some(b) != first => format!("critical_speed_block_{b}"),
            _ => "critical_speed".to_owned(),
        };
        if source.axes.is_empty() {
            out.skipped.push(format!(
                "{stem}: the block sets no axis, its speeds are in critical/"
            ));
            continue;
        }
        let metric = resolve_metric(source, "critical_speed", None)?;
        let sel = Selection::new(source, &PlotRequest::default(), metric)?;
        if sel.rows.is_empty() {
            out.skipped
                .push(format!("{stem}: no search finished with status ok"));
            continue;
        }
        out.files.extend(save_selection(&sel, dir, &stem)?);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn summary(document: serde_json::Value) -> Summary {
        Summary {
            dir: PathBuf::from("sweep-test"),
            axes: Vec::new(),
            rows: Vec::new(),
            document: Some(document),
            critical: None,
            columns: Vec::new(),
            source: Source::Summary,
        }
    }

    #[test]
    fn missing_critical_speeds_are_named_only_when_the_study_searches_them() {
        let dir = Path::new("sweep-test/plots");
        let mut out = SweepPlots::default();
        let plain = summary(json!({"sweep": [{"grid": {"speed_kmh": [40, 60]}}]}));
        critical_plots(&plain, dir, &mut out).unwrap();
        assert!(out.skipped.is_empty(), "{:?}", out.skipped);
        let searched = summary(json!({"sweep": [{"critical_speed": {"speed_kmh": [20, 100]}}]}));
        critical_plots(&searched, dir, &mut out).unwrap();
        assert_eq!(
            out.skipped,
            ["critical-speed curves: no `critical/` dataset in this directory"]
        );
    }
}

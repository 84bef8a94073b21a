//! What a sweep figure shows: a metric (one summary column, or one column per wheel), an x
//! axis, an optional second dimension (one curve per value, or the y axis of a heat map or a
//! scatter plot), the rows after `--filter` and after holding the other dimensions, and the
//! words for the title. Defaults come from the design (see [`super::design`]).

use super::*;

/// What the user asked `ridesweep plot` for; `None` and empty mean "from the design".
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlotRequest {
    /// Metrics: a column (`t_lc_1_s`) or a per-wheel stem (`t_lc`, `r_max`, `dlc`).
    pub metrics: Vec<String>,
    /// The x axis path.
    pub x: Option<String>,
    /// The axis whose values give one curve each (or the y axis of a heat map).
    pub by: Option<String>,
    /// Only this wheel, 1-based.
    pub wheel: Option<usize>,
    /// `AXIS=VALUE` restrictions.
    pub filters: Vec<String>,
    /// A heat map of `x` and `by` instead of curves.
    pub heatmap: bool,
    /// The table the metrics without a `TABLE.` prefix come from (default: the summary).
    pub table: Option<Table>,
}

/// One panel of a metric: one column of the summary.
#[derive(Debug, Clone, PartialEq)]
pub struct MetricPanel {
    /// Index into [`Summary::columns`].
    pub column: usize,
    /// Caption, e.g. `wheel 1 (front-left)`, or the column name.
    pub caption: String,
}

/// A metric resolved against the summary's columns.
#[derive(Debug, Clone, PartialEq)]
pub struct Metric {
    /// As the user wrote it, e.g. `t_lc`.
    pub name: String,
    /// In words, from the column description, e.g. `total time of loss of contact`.
    pub words: String,
    /// Unit from the column metadata.
    pub unit: String,
    /// The columns drawn, one panel each.
    pub panels: Vec<MetricPanel>,
}

/// `t_lc_1_s` -> (`t_lc`, `_s`, 1): the column of a per-wheel metric split at its wheel
/// (`None` for a column without a wheel).
pub fn wheel_split(name: &str) -> Option<(&str, &str, usize)> {
    for j in 1..=4 {
        let tag = format!("_{j}");
        let mut from = 0;
        while let Some(i) = name[from..].find(&tag).map(|i| i + from) {
            let rest = &name[i + tag.len()..];
            if rest.is_empty() || rest.starts_with('_') {
                return Some((&name[..i], rest, j));
            }
            from = i + 1;
        }
    }
    None
}

/// Resolves `name` (a column or a per-wheel stem with or without its unit suffix) to panels;
/// `wheel` (1-based) keeps one. Errors list the metrics there are.
pub fn resolve_metric(
    summary: &Summary,
    name: &str,
    wheel: Option<usize>,
) -> Result<Metric, PlotError> {
    let cols = &summary.columns;
    let mut panels: Vec<(usize, Option<usize>)> = Vec::new();
    if let Some(i) = cols.iter().position(|c| c.name == name) {
        panels.push((i, wheel_split(name).map(|(_, _, j)| j)));
    } else {
        for (i, c) in cols.iter().enumerate() {
            if let Some((stem, rest, j)) = wheel_split(&c.name)
                && (stem == name || format!("{stem}{rest}") == name)
            {
                panels.push((i, Some(j)));
            }
        }
    }
    if panels.is_empty() {
        let empty = null_metrics(summary);
        let (usable, null): (Vec<String>, Vec<String>) = metric_names(summary)
            .into_iter()
            .partition(|m| !empty.contains(m));
        let null = if null.is_empty() {
            String::new()
        } else {
            format!("; null in every run here: {}", null.join(", "))
        };
        return Err(PlotError::Unknown {
            dir: summary.dir.clone(),
            what: "metric",
            name: name.to_owned(),
            known: format!("there are: {}{null}", usable.join(", ")),
        });
    }
    if let Some(w) = wheel {
        panels.retain(|(_, j)| j.is_none_or(|j| j == w));
        if panels.is_empty() {
            return Err(PlotError::Unknown {
                dir: summary.dir.clone(),
                what: "wheel of the metric",
                name: format!("{name} --wheel {w}"),
                known: "there are: 1 front-left, 2 front-right, 3 rear-left, 4 rear-right"
                    .to_owned(),
            });
        }
    }
    let first = &cols[panels[0].0];
    Ok(Metric {
        name: name.to_owned(),
        words: metric_words(&first.description, name),
        unit: first.unit.clone(),
        panels: panels
            .iter()
            .map(|&(i, j)| MetricPanel {
                column: i,
                caption: match j {
                    Some(j) => format!("wheel {j} ({})", ridesweep_core::model::WHEEL_NAMES[j - 1]),
                    None => cols[i].name.clone(),
                },
            })
            .collect(),
    })
}

/// The metric names a user may give: per-wheel stems once, other columns by name.
pub fn metric_names(summary: &Summary) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for c in &summary.columns {
        let n = match wheel_split(&c.name) {
            Some((stem, _, _)) => stem.to_owned(),
            None => c.name.clone(),
        };
        if !out.contains(&n) {
            out.push(n);
        }
    }
    out
}

/// Whether column `c` has no finite value in any row of `summary`.
fn column_is_null(summary: &Summary, c: usize) -> bool {
    !summary.rows.iter().any(|r| {
        r.values
            .get(c)
            .copied()
            .flatten()
            .is_some_and(f64::is_finite)
    })
}

/// The metric names (as [`metric_names`] gives them) whose every column is null (or not
/// finite) in every row; none for a summary without rows.
pub fn null_metrics(summary: &Summary) -> Vec<String> {
    if summary.rows.is_empty() {
        return Vec::new();
    }
    metric_names(summary)
        .into_iter()
        .filter(|m| {
            summary
                .columns
                .iter()
                .enumerate()
                .filter(|(_, c)| {
                    c.name == *m || wheel_split(&c.name).is_some_and(|(stem, _, _)| stem == m)
                })
                .all(|(i, _)| column_is_null(summary, i))
        })
        .collect()
}

/// Why the summary column `column` is null in every run, as far as the study says.
pub fn null_reason(summary: &Summary, column: &str) -> String {
    let doc = summary.document.as_ref();
    let ride = doc.is_some_and(|d| d.get("ride").is_some());
    let sine = doc
        .and_then(|d| d.get("road"))
        .and_then(|r| r.get("kind"))
        .and_then(serde_json::Value::as_str)
        .is_some_and(|k| k == "sine");
    let ok = summary.rows.iter().any(|r| r.status == "ok");
    let ride_metric = ["wk_rms_", "vdv_", "crest_factor_"]
        .iter()
        .any(|p| column.starts_with(p));
    if !ok {
        "no run of this directory finished with status ok".to_owned()
    } else if column.starts_with("ss_") && !ride {
        "the steady-state columns are computed only with a `ride` block in the study (and on a sine road), and this study has none".to_owned()
    } else if column.starts_with("ss_") && !sine {
        "the steady-state columns are computed only on sine roads (whole road cycles)".to_owned()
    } else if column.starts_with("ss_") {
        "no run had whole road cycles between `ride.settle_s` after the last wheel meets the road and `t_max_s`".to_owned()
    } else if ride_metric && !ride {
        "the ride-comfort columns are computed only with a `ride` block in the study, and this study has none".to_owned()
    } else if column.starts_with("first_lift_off") {
        "no wheel of any run left the road".to_owned()
    } else {
        let description = summary
            .columns
            .iter()
            .find(|c| c.name == column)
            .map_or("", |c| c.description.as_str());
        match description.find("(null ") {
            Some(i) => description[i + 1..].trim_end_matches(')').to_owned(),
            None => "no run recorded a value".to_owned(),
        }
    }
}

/// Refuses `metric` when every column it draws is null (or not finite) in every row: its
/// figure would be empty axes. The message names the metric and why it is null.
pub fn refuse_all_null(summary: &Summary, metric: &Metric) -> Result<(), PlotError> {
    if summary.rows.is_empty()
        || !metric
            .panels
            .iter()
            .all(|p| column_is_null(summary, p.column))
    {
        return Ok(());
    }
    let column = &summary.columns[metric.panels[0].column].name;
    let empty = null_metrics(summary);
    let usable: Vec<String> = metric_names(summary)
        .into_iter()
        .filter(|m| !empty.contains(m))
        .collect();
    Err(PlotError::Unknown {
        dir: summary.dir.clone(),
        what: "value of the metric",
        name: metric.name.clone(),
        known: format!(
            "it is null in every run: {}; metrics with values here: {}",
            null_reason(summary, column),
            usable.join(", ")
        ),
    })
}

/// How the rows are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// The metric against x, one curve per value of `by`.
    Curves,
    /// The metric as colour over x and `by`, one cell per combination.
    Heat,
    /// Sampled runs as points: over x and `by` coloured by the metric, or the metric against x.
    Scatter,
}

/// A resolved figure: what is drawn from which rows.
#[derive(Debug, Clone)]
pub struct Selection<'a> {
    /// The summary.
    pub summary: &'a Summary,
    /// The metric.
    pub metric: Metric,
    /// How.
    pub kind: Kind,
    /// The x axis (index into the summary's axes).
    pub x: usize,
    /// The x axis and the axes that move with it (a zip or linked axes), `x` first.
    pub x_axes: Vec<usize>,
    /// The second dimension (curves per value, or the y axis): its axes, the first names it.
    pub by: Option<Dimension>,
    /// The rows drawn: status `ok`, filtered and held.
    pub rows: Vec<&'a SummaryRow>,
    /// Title: the first line, then the subtitle lines (road and speed, held values).
    pub title: Vec<String>,
}

pub(crate) fn axis_index(summary: &Summary, path: &str) -> Result<usize, PlotError> {
    summary
        .axes
        .iter()
        .position(|a| a.path == path)
        .ok_or_else(|| PlotError::Unknown {
            dir: summary.dir.clone(),
            what: "axis",
            name: path.to_owned(),
            known: if summary.axes.is_empty() {
                "there are none: the study sweeps no axis".to_owned()
            } else {
                let paths: Vec<&str> = summary.axes.iter().map(|a| a.path.as_str()).collect();
                format!("there are: {}", paths.join(", "))
            },
        })
}

/// `front suspension stiffness = 150k N/m`: a value of an axis in words.
pub fn axis_value_words(axis: &SummaryAxis, v: f64) -> String {
    format!("{} = {}", axis_words(&axis.path), axis.text_with_unit(v))
}

/// `vehicle.k_tf=150000` (or `road.class=C` on a text axis) -> the axis index and the value.
fn parse_filter(summary: &Summary, f: &str) -> Result<(usize, f64), PlotError> {
    let (a, v) = f.split_once('=').ok_or_else(|| PlotError::Unknown {
        dir: summary.dir.clone(),
        what: "filter",
        name: f.to_owned(),
        known: "give AXIS=VALUE with a swept axis and one of its values, e.g. speed_kmh=60"
            .to_owned(),
    })?;
    let k = axis_index(summary, a.trim())?;
    let axis = &summary.axes[k];
    let v = axis.parse(v.trim()).ok_or_else(|| PlotError::Unknown {
        dir: summary.dir.clone(),
        what: "value of the filter",
        name: f.to_owned(),
        known: if axis.is_text() {
            format!("there are: {}", axis.categories.join(", "))
        } else {
            format!(
                "`{0}` takes numbers: give one of its values as a number, --filter {0}=VALUE",
                axis.path
            )
        },
    })?;
    Ok((k, v))
}

/// `a`, `a and b`, `a, b and c`.
pub(crate) fn and_list(items: &[String]) -> String {
    match items {
        [] => String::new(),
        [a] => a.clone(),
        [rest @ .., last] => format!("{} and {last}", rest.join(", ")),
    }
}

/// The axes `axes` in words, the first naming the dimension: "front suspension stiffness
/// with front suspension damping" for a zip, where every axis changes from row to row.
pub fn axes_words(summary: &Summary, axes: &[usize]) -> String {
    axes.iter()
        .map(|&a| axis_words(&summary.axes[a].path))
        .collect::<Vec<_>>()
        .join(" with ")
}

/// The axis label of `axes` moving together, each with its unit:
/// "front suspension stiffness [N/m] / front suspension damping [N s/m]".
pub(crate) fn axes_label(summary: &Summary, axes: &[usize]) -> String {
    axes.iter()
        .map(|&a| {
            let a = &summary.axes[a];
            axis_words_unit(&a.path, &a.unit)
        })
        .collect::<Vec<_>>()
        .join(" / ")
}

/// Runs of `rows` that share their position `(x, y)` in the plotted plane with another run,
/// and how many positions they occupy.
pub(crate) fn shared_positions(rows: &[&SummaryRow], x: usize, y: usize) -> (usize, usize) {
    let mut at: Vec<(f64, f64)> = rows
        .iter()
        .filter_map(|r| Some((r.axes[x]?, r.axes[y]?)))
        .collect();
    at.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let (mut runs, mut positions) = (0, 0);
    for group in at.chunk_by(|a, b| same(a.0, b.0) && same(a.1, b.1)) {
        if group.len() > 1 {
            runs += group.len();
            positions += 1;
        }
    }
    (runs, positions)
}

fn same(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
}

impl<'a> Selection<'a> {
    /// Resolves `request` for `metric` against `summary`.
    pub fn new(
        summary: &'a Summary,
        request: &PlotRequest,
        metric: Metric,
    ) -> Result<Selection<'a>, PlotError> {
        if summary.axes.is_empty() {
            return Err(PlotError::Unknown {
                dir: summary.dir.clone(),
                what: "axis",
                name: request.x.clone().unwrap_or_else(|| "(default)".to_owned()),
                known:
                    "there are none: the study sweeps no axis; `ridesweep simulate` plots its run"
                        .to_owned(),
            });
        }
        let mut dims = dimensions(summary.document.as_ref(), &summary.axes);
        if summary.source == Source::Audit {
            // The audited runs are a scattered choice of the runs: points, never curves.
            for d in &mut dims {
                d.role = Role::Sample;
            }
        }
        let dim_of = |k: usize| {
            dims.iter()
                .position(|d| d.axes.contains(&k))
                .expect("every axis is in a dimension")
        };
        let mut rows: Vec<&SummaryRow> = summary.rows.iter().filter(|r| r.status == "ok").collect();
        let mut notes: Vec<String> = Vec::new();
        // Sampled dimensions that are neither drawn nor held: they vary across the points.
        let mut varying: Vec<String> = Vec::new();
        let mut fixed: Vec<usize> = Vec::new();
        for f in &request.filters {
            let (k, v) = parse_filter(summary, f)?;
            let before: Vec<f64> = distinct(rows.iter().filter_map(|r| r.axes[k]));
            rows.retain(|r| r.axes[k].is_some_and(|x| same(x, v)));
            if rows.is_empty() {
                return Err(PlotError::Unknown {
                    dir: summary.dir.clone(),
                    what: "value of the filter",
                    name: f.clone(),
                    known: format!(
                        "there are: {}",
                        before
                            .iter()
                            .map(|v| summary.axes[k].text(*v))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                });
            }
            notes.push(axis_value_words(&summary.axes[k], v));
            fixed.push(dim_of(k));
        }
        let varies = |rows: &[&SummaryRow], k: usize| {
            distinct(rows.iter().filter_map(|r| r.axes[k])).len() > 1
        };
        let x = match &request.x {
            Some(p) => axis_index(summary, p)?,
            None => dims
                .iter()
                .filter(|d| !fixed.contains(&dims.iter().position(|e| e == *d).unwrap_or(0)))
                .find(|d| d.role == Role::Grid && varies(&rows, d.axes[0]))
                .or_else(|| dims.iter().find(|d| varies(&rows, d.axes[0])))
                .map_or(0, |d| d.axes[0]),
        };
        let xd = dim_of(x);
        let sampled = dims[xd].role == Role::Sample;
        let by_dim = match &request.by {
            Some(p) => {
                let k = axis_index(summary, p)?;
                if dim_of(k) == xd && k != x {
                    return Err(PlotError::Unknown {
                        dir: summary.dir.clone(),
                        what: "--by axis (it moves together with the x axis, in one zip or linked to it)",
                        name: p.clone(),
                        known: format!(
                            "there are: {}",
                            dims.iter()
                                .enumerate()
                                .filter(|(i, _)| *i != xd)
                                .map(|(_, d)| summary.axes[d.axes[0]].path.clone())
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    });
                }
                let d = &dims[dim_of(k)];
                let mut axes = vec![k];
                axes.extend(d.axes.iter().copied().filter(|&a| a != k));
                Some((dim_of(k), Dimension { axes, role: d.role }))
            }
            None => dims
                .iter()
                .enumerate()
                .filter(|(i, _)| *i != xd && !fixed.contains(i))
                .find(|(_, d)| {
                    let n = distinct(rows.iter().filter_map(|r| r.axes[d.axes[0]])).len();
                    if sampled {
                        d.role == Role::Sample && n > 1
                    } else {
                        // A sensitivity table draws every output (README: one curve of
                        // points per output), however many.
                        let many_ok = request.heatmap || summary.source == Source::Sensitivity;
                        d.role != Role::Sample && n > 1 && (many_ok || n <= MAX_CURVES)
                    }
                })
                .map(|(i, d)| (i, d.clone())),
        };
        let kind = if sampled || by_dim.as_ref().is_some_and(|(_, d)| d.role == Role::Sample) {
            Kind::Scatter
        } else if request.heatmap {
            if by_dim.is_none() {
                return Err(PlotError::Unknown {
                    dir: summary.dir.clone(),
                    what: "second axis for a heat map over",
                    name: summary.axes[x].path.clone(),
                    known: {
                        let x = &summary.axes[x].path;
                        let others: Vec<&str> = summary
                            .axes
                            .iter()
                            .map(|a| a.path.as_str())
                            .filter(|p| p != x)
                            .collect();
                        if others.is_empty() {
                            format!(
                                "the study sweeps only `{x}`: plot curves without --heatmap, or sweep a second axis"
                            )
                        } else {
                            format!(
                                "name one that varies in the plotted rows with --by AXIS ({})",
                                others.join(", ")
                            )
                        }
                    },
                });
            }
            Kind::Heat
        } else {
            Kind::Curves
        };
        // Hold every other dimension that still varies at its first value, unless sampled.
        for (i, d) in dims.iter().enumerate() {
            if i == xd || by_dim.as_ref().is_some_and(|(b, _)| *b == i) || fixed.contains(&i) {
                continue;
            }
            let k = d.axes[0];
            if !varies(&rows, k) {
                continue;
            }
            if d.role == Role::Sample {
                varying.push(axis_words(&summary.axes[k].path));
                continue;
            }
            if let Some(first) = rows.iter().find_map(|r| r.axes[k].map(|v| (v, *r))) {
                let (v, row) = first;
                rows.retain(|r| r.axes[k].is_some_and(|x| same(x, v)));
                let words: Vec<String> = d
                    .axes
                    .iter()
                    .filter_map(|&a| Some(axis_value_words(&summary.axes[a], row.axes[a]?)))
                    .collect();
                notes.push(words.join(", "));
            }
        }
        rows.retain(|r| r.axes[x].is_some());
        if let Some((_, d)) = &by_dim {
            rows.retain(|r| r.axes[d.axes[0]].is_some());
        }
        let ax = &summary.axes[x];
        let name = summary.study_name();
        let per = if metric.panels.len() > 1 {
            " per wheel"
        } else {
            ""
        };
        // The x axis and the axes that move with it (a zip, linked axes), x first.
        let mut x_axes = vec![x];
        x_axes.extend(dims[xd].axes.iter().copied().filter(|&a| a != x));
        let x_words = axes_words(summary, &x_axes);
        let over = match (&kind, &by_dim) {
            (Kind::Curves, Some((_, d))) => format!(
                " vs {x_words}, one curve per {}",
                axes_words(summary, &d.axes)
            ),
            (Kind::Curves, None) => format!(" vs {x_words}"),
            (_, Some((_, d))) => format!(" over {x_words} and {}", axes_words(summary, &d.axes)),
            (_, None) => format!(" vs {x_words}"),
        };
        let mut title = vec![format!("{name}: {}{per}{over}", metric.words)];
        let road = summary.road_and_speed();
        if !road.is_empty() {
            title.push(road);
        }
        let mut held = Vec::new();
        if !notes.is_empty() {
            held.push(format!("runs with {}", notes.join("; ")));
        }
        if !varying.is_empty() {
            let verb = if varying.len() == 1 { "varies" } else { "vary" };
            held.push(format!(
                "{} also {verb} across the runs",
                and_list(&varying)
            ));
        }
        if !held.is_empty() {
            title.push(held.join("; "));
        }
        if centre_of(summary.document.as_ref()).is_some() {
            title.push(if ax.path == CHANGE_AXIS {
                "centered design: one parameter at a time varied around the centre run; every curve passes through it at 0 %".to_owned()
            } else {
                "centered design: one parameter at a time varied around the centre run, so the others are held at their centre values".to_owned()
            });
        }
        if kind == Kind::Scatter
            && let Some((_, d)) = &by_dim
        {
            let (runs, positions) = shared_positions(&rows, x, d.axes[0]);
            if runs > 0 {
                title.push(format!(
                    "{runs} runs share {positions} position{} in this plane; the largest value at each is drawn on top",
                    if positions == 1 { "" } else { "s" }
                ));
            }
        }
        Ok(Selection {
            summary,
            metric,
            kind,
            x,
            x_axes,
            by: by_dim.map(|(_, d)| d),
            rows,
            title,
        })
    }

    /// The value of panel `p` in `row`.
    pub fn value(&self, p: usize, row: &SummaryRow) -> Option<f64> {
        row.values
            .get(self.metric.panels[p].column)
            .copied()
            .flatten()
            .filter(|v| v.is_finite())
    }

    /// The label of the metric's axis or colour bar: words and unit.
    pub fn metric_label(&self) -> String {
        match shown_unit(&self.metric.unit) {
            "" => self.metric.words.clone(),
            u => format!("{} [{u}]", self.metric.words),
        }
    }

    /// The metric's words up to the first comma or colon, with the unit: "dynamic load
    /// coefficient" for "dynamic load coefficient, RMS dynamic tyre load over static load",
    /// for panels too short for the whole description.
    pub fn metric_short_label(&self) -> String {
        let words = &self.metric.words;
        let short = words
            .find([',', ':'])
            .map_or(words.as_str(), |i| &words[..i])
            .trim();
        match shown_unit(&self.metric.unit) {
            "" => short.to_owned(),
            u => format!("{short} [{u}]"),
        }
    }

    /// The short label of the metric: the column name (or stem) and unit.
    pub fn metric_symbol(&self, p: usize) -> String {
        let c = &self.summary.columns[self.metric.panels[p].column];
        match shown_unit(&c.unit) {
            "" => c.name.clone(),
            u => format!("{} [{u}]", c.name),
        }
    }

    /// A value of the second dimension in words, all of its axes (a zip names each).
    pub fn group_label(&self, v: f64) -> String {
        let Some(d) = &self.by else {
            return String::new();
        };
        let row = self
            .rows
            .iter()
            .find(|r| r.axes[d.axes[0]].is_some_and(|x| same(x, v)));
        d.axes
            .iter()
            .filter_map(|&a| {
                let val = if a == d.axes[0] {
                    Some(v)
                } else {
                    row?.axes[a]
                };
                Some(axis_value_words(&self.summary.axes[a], val?))
            })
            .collect::<Vec<_>>()
            .join(", ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wheel_columns_split_at_their_wheel() {
        assert_eq!(wheel_split("t_lc_1_s"), Some(("t_lc", "_s", 1)));
        assert_eq!(wheel_split("lift_offs_4"), Some(("lift_offs", "", 4)));
        assert_eq!(
            wheel_split("ss_t_lc_per_cycle_2_s"),
            Some(("ss_t_lc_per_cycle", "_s", 2))
        );
        assert_eq!(wheel_split("vdv_seat_m_per_s1_75"), None);
        assert_eq!(wheel_split("solver_steps"), None);
    }
}

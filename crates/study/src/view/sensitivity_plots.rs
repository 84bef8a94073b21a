//! Figures of the sensitivity tables that `ridesweep analyze` wrote into `DIR/sensitivity/`,
//! drawn into `DIR/plots/` (SVG and PNG, with the fonts and helpers of [`crate::plot`]).
//!
//! - `sobol_indices`: per output (the first [`MAX_PANELS`] in table order), bars of `S1` and
//!   `ST` per parameter with their confidence half-widths as error bars;
//! - `sobol_convergence`: per output, `S1` (solid) and `ST` (dashed) of each parameter at
//!   `n/4`, `n/2` and `n` base rows;
//! - `morris`: per output, `sigma` against `mu*` with a label at every parameter and the
//!   `mu*` half-width as a horizontal bar;
//! - `centered`: per output, the elasticity `slope · center / y(center)` of each parameter.

use std::path::{Path, PathBuf};

use arrow_array::cast::AsArray;
use arrow_array::types::{Float64Type, UInt64Type};
use arrow_array::{Array, RecordBatch};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::dataset::SENSITIVITY_DIR;
use crate::output::OutputError;
use plotters::coord::types::RangedCoordf64;

use crate::plot::{
    DrawResult, Figure, LegendEntry, PLOTS_DIR, PanelAxes, PlotError, Shape, SweepPlots, colour,
    legend_width, panel_chart, panel_size, save, short, side_legend, text_font, text_size,
    with_title, wrap,
};

/// Most outputs drawn in one figure (one panel each); the others are named as skipped.
pub const MAX_PANELS: usize = 8;

/// A table read whole (the sensitivity tables are small: outputs x parameters rows).
struct Table {
    batches: Vec<RecordBatch>,
    /// The confidence level of the half-widths (schema metadata `ridesweep.confidence`), when
    /// recorded.
    confidence: Option<f64>,
}

impl Table {
    fn read(path: &Path) -> Result<Self, PlotError> {
        let file = crate::dataset::output::open_regular(path).map_err(OutputError::io(path))?;
        let bad = |e: &dyn std::fmt::Display| PlotError::Draw {
            path: path.to_owned(),
            message: format!("cannot read the table: {e}"),
        };
        let builder = ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| bad(&e))?;
        let confidence = builder
            .schema()
            .metadata()
            .get("ridesweep.confidence")
            .and_then(|c| c.parse::<f64>().ok());
        let reader = builder.build().map_err(|e| bad(&e))?;
        let batches = reader.collect::<Result<Vec<_>, _>>().map_err(|e| bad(&e))?;
        Ok(Self {
            batches,
            confidence,
        })
    }

    fn strings(&self, name: &str) -> Vec<String> {
        self.batches
            .iter()
            .filter_map(|b| b.column_by_name(name))
            .flat_map(|c| {
                let c = c.as_string::<i32>();
                (0..c.len())
                    .map(|i| c.value(i).to_owned())
                    .collect::<Vec<_>>()
            })
            .collect()
    }

    fn numbers(&self, name: &str) -> Vec<f64> {
        self.batches
            .iter()
            .filter_map(|b| b.column_by_name(name))
            .flat_map(|c| {
                if let Some(u) = c.as_primitive_opt::<UInt64Type>() {
                    return (0..u.len()).map(|i| u.value(i) as f64).collect::<Vec<_>>();
                }
                let f = c.as_primitive::<Float64Type>();
                (0..f.len())
                    .map(|i| if f.is_null(i) { f64::NAN } else { f.value(i) })
                    .collect()
            })
            .collect()
    }
}

/// The distinct values of `v` in first-appearance order.
fn distinct(v: &[String]) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for s in v {
        if !out.contains(s) {
            out.push(s.clone());
        }
    }
    out
}

/// A parameter's label: the axis path without `vehicle.`.
fn label(parameter: &str) -> &str {
    parameter.strip_prefix("vehicle.").unwrap_or(parameter)
}

/// One panel's data: an output and, per parameter, some numbers.
struct Panel {
    output: String,
    /// Per parameter: the numbers of the figure.
    values: Vec<Vec<f64>>,
}

/// Panels of `table` grouped by output (first [`MAX_PANELS`]), each parameter's `columns`;
/// also the parameters and the outputs left out.
fn panels_of(table: &Table, columns: &[&str]) -> (Vec<Panel>, Vec<String>, Vec<String>) {
    let outputs = table.strings("output");
    let parameters = table.strings("parameter");
    let cols: Vec<Vec<f64>> = columns.iter().map(|c| table.numbers(c)).collect();
    let names = distinct(&parameters);
    let all = distinct(&outputs);
    let mut out = Vec::new();
    for o in all.iter().take(MAX_PANELS) {
        let mut values = vec![vec![f64::NAN; columns.len()]; names.len()];
        for (r, (ro, rp)) in outputs.iter().zip(&parameters).enumerate() {
            if ro == o {
                let j = names.iter().position(|n| n == rp).expect("distinct");
                values[j] = cols.iter().map(|c| c[r]).collect();
            }
        }
        out.push(Panel {
            output: o.clone(),
            values,
        });
    }
    let rest = all.iter().skip(MAX_PANELS).cloned().collect();
    (out, names, rest)
}

/// Splits `area` into `n` panels on two columns (one when `n == 1`).
fn grid<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    n: usize,
) -> Vec<DrawingArea<DB, Shift>> {
    let cols = if n == 1 { 1 } else { 2 };
    let rows = n.div_ceil(cols);
    area.split_evenly((rows, cols))
}

fn figure_size(n: usize) -> (u32, u32) {
    let rows = n.div_ceil(if n == 1 { 1 } else { 2 }) as u32;
    (if n == 1 { 800 } else { 1400 }, 90 + 330 * rows)
}

/// Bars per parameter: `S1` and `ST` (Sobol') or the elasticity (centered).
struct BarsView {
    title: Vec<String>,
    panels: Vec<Panel>,
    parameters: Vec<String>,
    /// Series names; each value vector holds `(value, half-width)` pairs in this order.
    series: Vec<&'static str>,
    y_desc: &'static str,
    /// Why a value is missing (NaN: null in the table), written where it would be drawn.
    undefined: &'static str,
}

/// The y range of bars `values` (pairs `(value, half-width)` for `k` series from index 0),
/// from 0 and up to 1 for indices (`k == 2`); `None` when no value is defined.
fn bars_range(values: &[Vec<f64>], k: usize) -> Option<(f64, f64)> {
    let (mut lo, mut hi, mut any) = (0.0f64, 0.0f64, false);
    for v in values {
        for s in 0..k {
            let (x, e) = (v[2 * s], v[2 * s + 1]);
            let e = if e.is_finite() { e } else { 0.0 };
            if x.is_finite() {
                any = true;
                lo = lo.min(x - e);
                hi = hi.max(x + e);
            }
        }
    }
    if k == 2 {
        hi = hi.max(1.0);
    }
    let pad = 0.06 * (hi - lo).max(1e-12);
    any.then_some((if lo < 0.0 { lo - pad } else { 0.0 }, hi + pad))
}

impl BarsView {
    /// One panel: the bars, their half-widths and, for a missing value, the note why.
    fn draw_panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        panel: &Panel,
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let (d, k) = (self.parameters.len(), self.series.len());
        let range = bars_range(&panel.values, k);
        let names: Vec<String> = self
            .parameters
            .iter()
            .map(|p| label(p).to_owned())
            .collect();
        let missing: Vec<&str> = panel
            .values
            .iter()
            .zip(&names)
            .filter(|(v, _)| !v[0].is_finite())
            .map(|(_, n)| n.as_str())
            .collect();
        let caption = match (range, missing.is_empty()) {
            (Some(_), false) => format!("{} ({} undefined)", panel.output, missing.join(", ")),
            _ => panel.output.clone(),
        };
        let axes = PanelAxes {
            x: (-0.5, d as f64 - 0.5),
            y: range.unwrap_or((-1.0, 1.0)),
            x_desc: vec!["parameter".into()],
            y_desc: vec![self.y_desc.into()],
            x_cats: Some(&names),
            // No values: no numbers on the y axis either (empty categories label nothing).
            y_cats: range.is_none().then_some(&[][..]),
        };
        let mut chart = panel_chart(area, &caption, &axes)?;
        let Some(_) = range else {
            // Nothing to draw: say why instead of an empty frame with meaningless ticks.
            return undefined_note(&chart, &format!("{}: {}", self.y_desc, self.undefined));
        };
        let width = 0.8 / k as f64;
        for s in 0..k {
            let c = colour(s);
            let x0 = |j: usize| j as f64 - 0.4 + width * s as f64 + 0.05 * width;
            let bars = panel.values.iter().enumerate().filter_map(|(j, v)| {
                let y = v[2 * s];
                y.is_finite()
                    .then(|| Rectangle::new([(x0(j), 0.0), (x0(j) + 0.9 * width, y)], c.filled()))
            });
            chart.draw_series(bars)?;
            for (j, v) in panel.values.iter().enumerate() {
                let (y, e) = (v[2 * s], v[2 * s + 1]);
                if !(y.is_finite() && e.is_finite() && e > 0.0) {
                    continue;
                }
                let xm = x0(j) + 0.45 * width;
                let cap = 0.2 * width;
                let style = BLACK.stroke_width(1);
                chart.draw_series([
                    PathElement::new(vec![(xm, y - e), (xm, y + e)], style),
                    PathElement::new(vec![(xm - cap, y - e), (xm + cap, y - e)], style),
                    PathElement::new(vec![(xm - cap, y + e), (xm + cap, y + e)], style),
                ])?;
            }
        }
        chart.draw_series([PathElement::new(
            vec![(-0.5, 0.0), (d as f64 - 0.5, 0.0)],
            BLACK.stroke_width(1),
        )])?;
        Ok(())
    }
}

/// Writes `note` (wrapped) in the middle of the plotting area of `chart`: a panel whose values
/// are all undefined says so and why.
fn undefined_note<DB: DrawingBackend>(
    chart: &ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    note: &str,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let area = chart.plotting_area().strip_coord_spec();
    let (w, h) = area.dim_in_pixel();
    let lines = wrap(note, &text_font(15), w.saturating_sub(40));
    let top = h as i32 / 2 - 11 * lines.len() as i32;
    for (i, line) in lines.into_iter().enumerate() {
        let x = (w as i32 - text_size(&line, 15).0 as i32) / 2;
        area.draw(&Text::new(
            line,
            (x.max(4), top + 22 * i as i32),
            text_font(15),
        ))?;
    }
    Ok(())
}

impl BarsView {
    /// The series as legend entries; none for a single series (the y axis names it).
    fn entries(&self) -> Vec<LegendEntry> {
        if self.series.len() < 2 {
            return Vec::new();
        }
        (self.series.iter().enumerate())
            .map(|(s, name)| LegendEntry {
                colour: colour(s),
                shape: Shape::Square,
                text: (*name).to_owned(),
            })
            .collect()
    }

    /// Width of the legend band [px] (0 without a legend).
    fn legend_w(&self) -> u32 {
        let entries = self.entries();
        if entries.is_empty() {
            0
        } else {
            legend_width(&entries)
        }
    }
}

impl Figure for BarsView {
    /// [`figure_size`], wide enough to name every parameter under its bars, and the legend.
    fn size(&self) -> (u32, u32) {
        let n = self.panels.len();
        let (w, h) = figure_size(n);
        let cols = if n == 1 { 1 } else { 2 };
        let names: Vec<String> = self
            .parameters
            .iter()
            .map(|p| label(p).to_owned())
            .collect();
        let (pw, _) = panel_size(Some(&names), None);
        (w.max(cols * pw) + self.legend_w(), h)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let rest = with_title(root, &self.title)?;
        let (w, _) = rest.dim_in_pixel();
        let (plots, band) = rest.split_horizontally(w - self.legend_w());
        for (area, panel) in grid(&plots, self.panels.len()).iter().zip(&self.panels) {
            self.draw_panel(area, panel)?;
        }
        let entries = self.entries();
        if !entries.is_empty() {
            side_legend(&band, "bars; whiskers: confidence half-widths", &entries)?;
        }
        Ok(())
    }
}

/// One parameter's indices at increasing base rows: `(base rows, s1, st)`; an undefined index
/// (null in the table) is NaN.
type ConvergenceCurve = Vec<(f64, f64, f64)>;

/// The stretches of `pts` between undefined (NaN) values, each with at least one point: a
/// convergence curve skips an undefined index instead of drawing it as 0.
fn defined_runs(pts: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    pts.split(|p| !p.1.is_finite())
        .filter(|r| !r.is_empty())
        .map(<[_]>::to_vec)
        .collect()
}

/// `S1` (solid) and `ST` (dashed) against base rows, one colour per parameter; the legend in
/// a band beside the panels.
struct ConvergenceView {
    title: Vec<String>,
    /// Per output: its name and one curve per parameter.
    panels: Vec<(String, Vec<ConvergenceCurve>)>,
    parameters: Vec<String>,
}

impl ConvergenceView {
    fn entries(&self) -> Vec<LegendEntry> {
        self.parameters
            .iter()
            .enumerate()
            .map(|(j, p)| LegendEntry {
                colour: colour(j),
                shape: Shape::Circle,
                text: label(p).to_owned(),
            })
            .collect()
    }

    /// The base-row counts of every panel, ascending: the x categories (n/4, n/2, n at equal
    /// steps, since each doubles the last).
    fn base_rows(&self) -> Vec<f64> {
        let mut n: Vec<f64> = (self.panels.iter())
            .flat_map(|(_, per)| per.iter().flatten().map(|p| p.0))
            .filter(|n| n.is_finite())
            .collect();
        n.sort_by(f64::total_cmp);
        n.dedup();
        n
    }

    fn draw_panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        output: &str,
        per: &[ConvergenceCurve],
        rows: &[f64],
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let values = per.iter().flatten().flat_map(|p| [p.1, p.2]);
        let finite: Vec<f64> = values.filter(|v| v.is_finite()).collect();
        let lo = finite.iter().copied().fold(0.0, f64::min);
        let hi = finite.iter().copied().fold(1.0, f64::max);
        // Whole counts, as many as there are (64, 128, 256), never `64.0`.
        let labels: Vec<String> = rows
            .iter()
            .map(|n| format!("{}", n.round() as u64))
            .collect();
        let axes = PanelAxes {
            x: (-0.5, rows.len() as f64 - 0.5),
            y: (lo - 0.03, hi + 0.03),
            x_desc: vec!["base rows n".into()],
            y_desc: vec!["index".into()],
            x_cats: Some(&labels),
            y_cats: None,
        };
        let mut chart = panel_chart(area, output, &axes)?;
        let at = |n: f64| rows.iter().position(|r| *r == n).unwrap_or(0) as f64;
        for (j, pts) in per.iter().enumerate() {
            let c = colour(j);
            let s1: Vec<(f64, f64)> = pts.iter().map(|p| (at(p.0), p.1)).collect();
            let st: Vec<(f64, f64)> = pts.iter().map(|p| (at(p.0), p.2)).collect();
            for run in defined_runs(&s1) {
                chart.draw_series(LineSeries::new(run.clone(), c.stroke_width(2)))?;
                chart.draw_series(run.iter().map(|&p| Circle::new(p, 3, c.filled())))?;
            }
            for run in defined_runs(&st) {
                chart.draw_series(DashedLineSeries::new(run.clone(), 6, 4, c.stroke_width(2)))?;
                chart.draw_series(run.iter().map(|&p| Circle::new(p, 3, c.stroke_width(1))))?;
            }
        }
        Ok(())
    }
}

impl Figure for ConvergenceView {
    fn size(&self) -> (u32, u32) {
        let (w, h) = figure_size(self.panels.len());
        (w + legend_width(&self.entries()), h)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let rest = with_title(root, &self.title)?;
        let entries = self.entries();
        let (w, _) = rest.dim_in_pixel();
        let (plots, band) = rest.split_horizontally(w - legend_width(&entries));
        let rows = self.base_rows();
        for (area, (output, per)) in grid(&plots, self.panels.len()).iter().zip(&self.panels) {
            self.draw_panel(area, output, per, &rows)?;
        }
        side_legend(
            &band,
            "one colour per parameter (S1 solid, ST dashed)",
            &entries,
        )
    }
}

/// A pixel rectangle: `x0 <= x < x1`, `y0 <= y < y1`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Rect {
    x0: i32,
    y0: i32,
    x1: i32,
    y1: i32,
}

impl Rect {
    /// The rectangle of size `(w, h)` with top-left corner `(x, y)`.
    fn at((x, y): (i32, i32), (w, h): (u32, u32)) -> Self {
        Self {
            x0: x,
            y0: y,
            x1: x + w as i32,
            y1: y + h as i32,
        }
    }

    fn hits(&self, o: &Rect) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }

    fn inside(&self, o: &Rect) -> bool {
        self.x0 >= o.x0 && self.y0 >= o.y0 && self.x1 <= o.x1 && self.y1 <= o.y1
    }
}

/// Radius of a Morris point [px].
const POINT_R: i32 = 4;
/// Space kept around a label [px].
const LABEL_PAD: i32 = 2;

/// The places tried for a label of size `(w, h)` beside the point `(x, y)` [px], nearest
/// first: right above, right below, left above, left below, then the same one label height
/// farther up or down at each ring.
fn label_candidates((x, y): (i32, i32), (w, h): (u32, u32)) -> Vec<((i32, i32), usize)> {
    let (w, h) = (w as i32, h as i32);
    let near = POINT_R + 3;
    (0..16usize)
        .flat_map(|k| {
            let dy = k as i32 * (h + 2 * LABEL_PAD);
            [
                (x + near, y - h - near / 2 - dy),
                (x + near, y + near / 2 + dy),
                (x - near - w, y - h - near / 2 - dy),
                (x - near - w, y + near / 2 + dy),
            ]
            .map(|p| (p, k))
        })
        .collect()
}

/// Top-left corners [px] for labels of `sizes` beside `points`, inside `bounds`: for each in
/// turn the first candidate place ([`label_candidates`]) that overlaps no label placed before
/// and no point, with the ring it came from (0: next to its point; more: farther, drawn with
/// a leader line). When none is free, the nearest place inside the bounds.
fn place_labels(
    points: &[(i32, i32)],
    sizes: &[(u32, u32)],
    bounds: Rect,
) -> Vec<((i32, i32), usize)> {
    let dots: Vec<Rect> = points
        .iter()
        .map(|&(x, y)| {
            Rect::at(
                (x - POINT_R, y - POINT_R),
                (2 * POINT_R as u32, 2 * POINT_R as u32),
            )
        })
        .collect();
    let mut placed: Vec<Rect> = Vec::new();
    let mut out = Vec::new();
    for (&p, &size) in points.iter().zip(sizes) {
        let padded = |c: (i32, i32)| {
            let r = Rect::at(c, size);
            Rect {
                x0: r.x0 - LABEL_PAD,
                y0: r.y0 - LABEL_PAD,
                x1: r.x1 + LABEL_PAD,
                y1: r.y1 + LABEL_PAD,
            }
        };
        let candidates = label_candidates(p, size);
        let inside = |c: &((i32, i32), usize)| padded(c.0).inside(&bounds);
        let free = |c: &&((i32, i32), usize)| {
            let r = padded(c.0);
            inside(c) && !placed.iter().chain(&dots).any(|o| o.hits(&r))
        };
        let choice = candidates
            .iter()
            .find(free)
            .or_else(|| candidates.iter().find(|c| inside(c)))
            .unwrap_or(&candidates[0]);
        placed.push(padded(choice.0));
        out.push(*choice);
    }
    out
}

/// Morris `sigma` against `mu*` with a label at every point, placed apart; where sigma is
/// undefined (one trajectory: null in the table) `mu*` alone per parameter, never sigma 0.
struct MorrisView {
    title: Vec<String>,
    panels: Vec<Panel>,
    parameters: Vec<String>,
}

/// Whether a panel's values (`[mu_star, mu_star_conf, sigma]` per parameter) hold no sigma.
fn sigma_undefined(panel: &Panel) -> bool {
    !panel
        .values
        .iter()
        .any(|v| v[0].is_finite() && v[2].is_finite())
}

/// The largest `mu* + half-width` of the parameters `shown` [output units], at least 1e-12.
fn mu_star_max(panel: &Panel, shown: &[usize]) -> f64 {
    let conf = |e: f64| if e.is_finite() { e } else { 0.0 };
    shown
        .iter()
        .map(|&j| panel.values[j][0] + conf(panel.values[j][1]))
        .fold(0.0, f64::max)
        .max(1e-12)
}

impl MorrisView {
    /// The title lines: sigma against mu*, or mu* alone when no panel has a sigma.
    fn title_of(name: &str, panels: &[Panel]) -> Vec<String> {
        if panels.iter().all(sigma_undefined) {
            vec![
                format!("{name}: Morris screening, mu* per parameter"),
                "sigma and the half-widths of mu* are undefined with one trajectory (one elementary effect per parameter): mu* only; far right: influential".into(),
            ]
        } else {
            vec![
                format!("{name}: Morris screening, sigma against mu*"),
                "far right: influential; above the dashed line sigma = mu*: non-linear or interacting; bars: mu* half-widths".into(),
            ]
        }
    }

    /// `mu*` of every parameter as a point on its own row, with its half-width.
    fn draw_mu_star_only<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        panel: &Panel,
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let names: Vec<String> = self
            .parameters
            .iter()
            .map(|p| label(p).to_owned())
            .collect();
        let shown: Vec<usize> = (0..names.len())
            .filter(|&j| panel.values[j][0].is_finite())
            .collect();
        let axes = PanelAxes {
            x: (0.0, mu_star_max(panel, &shown) * 1.1),
            y: (-0.5, names.len() as f64 - 0.5),
            x_desc: vec!["mu* (mean |elementary effect|)".into()],
            y_desc: vec!["parameter".into()],
            x_cats: None,
            y_cats: Some(&names),
        };
        let caption = format!(
            "{}: mu* only, sigma undefined (one trajectory)",
            panel.output
        );
        let mut chart = panel_chart(area, &caption, &axes)?;
        for &j in &shown {
            let (x, e, y, c) = (panel.values[j][0], panel.values[j][1], j as f64, colour(j));
            if e.is_finite() && e > 0.0 {
                chart.draw_series([PathElement::new(
                    vec![(x - e, y), (x + e, y)],
                    c.stroke_width(1),
                )])?;
            }
            chart.draw_series([Circle::new((x, y), POINT_R, c.filled())])?;
        }
        Ok(())
    }

    /// `sigma` against `mu*` of the parameters that have both, labels placed apart; the
    /// others named in the caption.
    fn draw_sigma_mu<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        panel: &Panel,
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let names: Vec<&str> = self.parameters.iter().map(|p| label(p)).collect();
        let has = |j: usize, k: usize| panel.values[j][k].is_finite();
        let shown: Vec<usize> = (0..names.len())
            .filter(|&j| has(j, 0) && has(j, 2))
            .collect();
        let no_sigma: Vec<&str> = (0..names.len())
            .filter(|&j| has(j, 0) && !has(j, 2))
            .map(|j| names[j])
            .collect();
        let caption = if no_sigma.is_empty() {
            panel.output.clone()
        } else {
            format!(
                "{} (sigma undefined: {})",
                panel.output,
                no_sigma.join(", ")
            )
        };
        let xmax = mu_star_max(panel, &shown) * 1.15;
        let ymax = shown
            .iter()
            .map(|&j| panel.values[j][2])
            .fold(0.0, f64::max)
            .max(1e-12)
            * 1.15;
        let axes = PanelAxes {
            x: (0.0, xmax),
            y: (0.0, ymax),
            x_desc: vec!["mu* (mean |elementary effect|)".into()],
            y_desc: vec!["sigma".into()],
            x_cats: None,
            y_cats: None,
        };
        let mut chart = panel_chart(area, &caption, &axes)?;
        let m = xmax.min(ymax);
        chart.draw_series(DashedLineSeries::new(
            vec![(0.0, 0.0), (m, m)],
            5,
            4,
            RGBColor(170, 170, 170).stroke_width(1),
        ))?;
        for &j in &shown {
            let (x, e, y, c) = (
                panel.values[j][0],
                panel.values[j][1],
                panel.values[j][2],
                colour(j),
            );
            if e.is_finite() && e > 0.0 {
                chart.draw_series([PathElement::new(
                    vec![(x - e, y), (x + e, y)],
                    c.stroke_width(1),
                )])?;
            }
            chart.draw_series([Circle::new((x, y), POINT_R, c.filled())])?;
        }
        let points: Vec<(i32, i32)> = shown
            .iter()
            .map(|&j| chart.backend_coord(&(panel.values[j][0], panel.values[j][2])))
            .collect();
        let labels: Vec<&str> = shown.iter().map(|&j| names[j]).collect();
        draw_point_labels(area, &chart, &points, &labels)
    }
}

/// Draws `labels` beside `points` (backend pixels) on `area`, apart from each other and from
/// the points, inside the plotting area of `chart`; a label moved away from its point gets a
/// thin leader line.
fn draw_point_labels<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    chart: &ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    points: &[(i32, i32)],
    labels: &[&str],
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    const FONT: u32 = 13;
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    let bounds = Rect {
        x0: xr.start,
        y0: yr.start,
        x1: xr.end,
        y1: yr.end,
    };
    let sizes: Vec<(u32, u32)> = labels.iter().map(|l| text_size(l, FONT)).collect();
    let (bx, by) = area.get_base_pixel();
    let places = place_labels(points, &sizes, bounds);
    for (((&(px, py), &(x, y)), ring), (label, size)) in points
        .iter()
        .zip(places.iter().map(|p| &p.0))
        .zip(places.iter().map(|p| p.1))
        .zip(labels.iter().zip(&sizes))
    {
        if ring > 0 {
            // To the nearest point of the label's box.
            let anchor = (
                px.clamp(x, x + size.0 as i32),
                py.clamp(y, y + size.1 as i32),
            );
            area.draw(&PathElement::new(
                vec![(px - bx, py - by), (anchor.0 - bx, anchor.1 - by)],
                RGBColor(150, 150, 150).stroke_width(1),
            ))?;
        }
        area.draw(&Text::new(
            label.to_string(),
            (x - bx, y - by),
            text_font(FONT),
        ))?;
    }
    Ok(())
}

impl Figure for MorrisView {
    fn size(&self) -> (u32, u32) {
        figure_size(self.panels.len())
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let rest = with_title(root, &self.title)?;
        for (area, panel) in grid(&rest, self.panels.len()).iter().zip(&self.panels) {
            if sigma_undefined(panel) {
                self.draw_mu_star_only(area, panel)?;
            } else {
                self.draw_sigma_mu(area, panel)?;
            }
        }
        Ok(())
    }
}

/// Why a centered elasticity is null: `analyze` leaves it out when the output is 0 at the
/// centre.
const CENTERED_UNDEFINED: &str = "undefined, because the output is 0 at the centre: slope * center / y(center) would divide by y(center) = 0";

/// Draws the figures of `dir/sensitivity/` into `dir/plots/`; nothing when the folder is
/// missing. `name` is the study's name for the titles.
pub fn sensitivity_plots(dir: &Path, name: &str) -> Result<SweepPlots, PlotError> {
    let sens = dir.join(SENSITIVITY_DIR);
    let plots = dir.join(PLOTS_DIR);
    let mut out = SweepPlots::default();
    if !sens.is_dir() {
        return Ok(out);
    }
    let mut note_rest = |what: &str, rest: &[String]| {
        if !rest.is_empty() {
            out.skipped.push(format!(
                "{what}: the figure draws the first {MAX_PANELS} outputs; the {} more ({}) are in the tables of {SENSITIVITY_DIR}/ (`ridesweep analyze DIR --outputs COL,...` chooses the outputs analysed and drawn)",
                rest.len(),
                rest.join(", ")
            ));
        }
    };
    let mut files = Vec::new();
    let path = sens.join("sobol.parquet");
    if path.is_file() {
        let t = Table::read(&path)?;
        let (panels, parameters, rest) = panels_of(&t, &["s1", "s1_conf", "st", "st_conf"]);
        note_rest("Sobol' indices", &rest);
        if !panels.is_empty() {
            let view = BarsView {
                title: vec![
                    format!("{name}: Sobol' indices per output"),
                    match t.confidence {
                        Some(c) => format!(
                            "first order S1 and total order ST, bars: {} % confidence half-widths (bootstrap)",
                            short(100.0 * c)
                        ),
                        None => "first order S1 and total order ST, bars: confidence half-widths (bootstrap)".into(),
                    },
                ],
                panels,
                parameters,
                series: vec!["S1 (first order)", "ST (total order)"],
                y_desc: "index",
                undefined: "undefined (null in the table)",
            };
            files.extend(save(&view, &plots, "sobol_indices")?);
        }
        let path = sens.join("sobol_convergence.parquet");
        if path.is_file() {
            let t = Table::read(&path)?;
            let (panels, parameters, _) = panels_of(&t, &["base_rows", "s1", "st"]);
            let outputs = t.strings("output");
            let params = t.strings("parameter");
            let (n, s1, st) = (t.numbers("base_rows"), t.numbers("s1"), t.numbers("st"));
            let panels = panels
                .into_iter()
                .map(|p| {
                    let per = parameters
                        .iter()
                        .map(|q| {
                            let mut pts: Vec<(f64, f64, f64)> = (0..outputs.len())
                                .filter(|&r| outputs[r] == p.output && &params[r] == q)
                                .map(|r| (n[r], s1[r], st[r]))
                                .collect();
                            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                            pts
                        })
                        .collect();
                    (p.output, per)
                })
                .collect();
            let view = ConvergenceView {
                title: vec![
                    format!("{name}: convergence of the Sobol' indices"),
                    "S1 solid, ST dashed, at n/4, n/2 and n base rows".into(),
                ],
                panels,
                parameters,
            };
            files.extend(save(&view, &plots, "sobol_convergence")?);
        }
    }
    let path = sens.join("morris.parquet");
    if path.is_file() {
        let t = Table::read(&path)?;
        let (panels, parameters, rest) = panels_of(&t, &["mu_star", "mu_star_conf", "sigma"]);
        note_rest("Morris statistics", &rest);
        if !panels.is_empty() {
            let view = MorrisView {
                title: MorrisView::title_of(name, &panels),
                panels,
                parameters,
            };
            files.extend(save(&view, &plots, "morris")?);
        }
    }
    let path = sens.join("centered.parquet");
    if path.is_file() {
        let t = Table::read(&path)?;
        let (mut panels, parameters, rest) = panels_of(&t, &["elasticity", "elasticity"]);
        note_rest("Centered slopes", &rest);
        for p in &mut panels {
            for v in &mut p.values {
                v[1] = 0.0;
            }
        }
        if !panels.is_empty() {
            let view = BarsView {
                title: vec![
                    format!("{name}: local elasticities around the centre"),
                    "slope * center / y(center): percent change of the output per percent of the parameter".into(),
                ],
                panels,
                parameters,
                series: vec!["elasticity"],
                y_desc: "elasticity",
                undefined: CENTERED_UNDEFINED,
            };
            files.extend(save(&view, &plots, "centered")?);
        }
    }
    out.files = files;
    Ok(out)
}

/// The PNGs among `files` with the report's alt text and caption of each.
pub fn captions(files: &[PathBuf]) -> Vec<(PathBuf, &'static str, &'static str)> {
    files
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e == "png"))
        .map(|p| {
            let stem = p.file_stem().and_then(|s| s.to_str()).unwrap_or_default();
            let (alt, caption) = match stem {
                "sobol_indices" => (
                    "Sobol' S1 and ST per parameter and output",
                    "Sobol' first-order (S1) and total-order (ST) indices per parameter, with their confidence half-widths. ST - S1 is the share of the variance due to interactions.",
                ),
                "sobol_convergence" => (
                    "Sobol' indices at n/4, n/2 and n base rows",
                    "Convergence: the indices on the first n/4, n/2 and all n base rows. Curves that still move at n call for a larger n.",
                ),
                "morris" => (
                    "Morris sigma against mu* per output",
                    "Morris screening: mean absolute elementary effect mu* against their spread sigma, in unit-cube steps.",
                ),
                "centered" => (
                    "local elasticities of each output",
                    "Centered parameter study: local elasticity slope * center / y(center) of each output with respect to each parameter.",
                ),
                _ => ("sensitivity plot", ""),
            };
            (p.clone(), alt, caption)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::view::plot::figure_test::check_figure;

    const PARAMETERS: [&str; 4] = [
        "vehicle.k_tf",
        "vehicle.c_tf",
        "vehicle.k_lf",
        "road.amplitude_m",
    ];

    fn panels(f: impl Fn(usize, usize) -> Vec<f64>) -> Vec<Panel> {
        ["t_lc_1_s", "t_lc_3_s", "r_max_1_n"]
            .iter()
            .enumerate()
            .map(|(o, name)| Panel {
                output: (*name).to_owned(),
                values: (0..PARAMETERS.len()).map(|j| f(o, j)).collect(),
            })
            .collect()
    }

    fn parameters() -> Vec<String> {
        PARAMETERS.iter().map(|p| (*p).to_owned()).collect()
    }

    #[test]
    fn sensitivity_figures_have_no_overlapping_text() {
        let sobol = BarsView {
            title: vec![
                "sobol: Sobol' indices per output".into(),
                "first order S1 and total order ST, bars: confidence half-widths (bootstrap)"
                    .into(),
            ],
            panels: panels(|o, j| {
                let s1 = 0.1 + 0.15 * ((o + 2 * j) % 5) as f64;
                vec![s1, 0.04, s1 + 0.08, 0.05]
            }),
            parameters: parameters(),
            series: vec!["S1 (first order)", "ST (total order)"],
            y_desc: "index",
            undefined: "undefined (null in the table)",
        };
        check_figure("sobol indices", &sobol);
        let convergence = ConvergenceView {
            title: vec![
                "sobol: convergence of the Sobol' indices".into(),
                "S1 solid, ST dashed, at n/4, n/2 and n base rows".into(),
            ],
            panels: ["t_lc_1_s", "t_lc_3_s"]
                .iter()
                .map(|o| {
                    let per = (0..PARAMETERS.len())
                        .map(|j| {
                            [64.0, 128.0, 256.0]
                                .iter()
                                .map(|n| {
                                    let s1 = 0.1 * j as f64 + 2.0 / n;
                                    (*n, s1, s1 + 0.1)
                                })
                                .collect()
                        })
                        .collect();
                    ((*o).to_owned(), per)
                })
                .collect(),
            parameters: parameters(),
        };
        check_figure("sobol convergence", &convergence);
        let morris = MorrisView {
            title: vec![
                "morris: Morris screening, sigma against mu*".into(),
                "far right: influential; above the dashed line sigma = mu*: non-linear or interacting; bars: mu* half-widths".into(),
            ],
            panels: panels(|o, j| {
                let mu = 0.05 + 0.3 * j as f64 + 0.02 * o as f64;
                vec![mu, 0.03, 0.6 * mu + 0.1 * ((j + o) % 2) as f64]
            }),
            parameters: parameters(),
        };
        check_figure("morris", &morris);
        let centered = BarsView {
            title: vec![
                "centered: local elasticities around the centre".into(),
                "slope * center / y(center): percent change of the output per percent of the parameter".into(),
            ],
            panels: panels(|o, j| vec![0.8 - 0.5 * j as f64 + 0.1 * o as f64, 0.0]),
            parameters: parameters(),
            series: vec!["elasticity"],
            y_desc: "elasticity",
            undefined: CENTERED_UNDEFINED,
        };
        check_figure("centered", &centered);
    }

    use crate::view::plot::render_rgb;

    /// The texts `fig` draws.
    fn texts(fig: &impl Figure) -> Vec<crate::plot::text_boxes::TextBox> {
        render_rgb(fig).expect("drawn").1
    }

    fn convergence(s1: impl Fn(usize, f64) -> f64) -> ConvergenceView {
        ConvergenceView {
            title: vec!["sobol: convergence".into(), "S1 solid, ST dashed".into()],
            panels: ["t_lc_1_s", "t_lc_3_s"]
                .iter()
                .map(|o| {
                    let per = (0..PARAMETERS.len())
                        .map(|j| {
                            [16.0, 32.0, 64.0]
                                .iter()
                                .map(|&n| (n, s1(j, n), s1(j, n) + 0.1))
                                .collect()
                        })
                        .collect();
                    ((*o).to_owned(), per)
                })
                .collect(),
            parameters: parameters(),
        }
    }

    #[test]
    fn convergence_legend_is_beside_the_panels_and_base_rows_are_whole() {
        let v = convergence(|j, n| 0.1 * j as f64 + 2.0 / n);
        check_figure("sobol convergence", &v);
        let boxes = texts(&v);
        let (w, _) = v.size();
        let band = w - legend_width(&v.entries());
        for p in PARAMETERS {
            let b = boxes
                .iter()
                .find(|b| b.text == label(p))
                .expect("in the legend");
            assert!(
                b.x0 >= band as i32,
                "legend entry {b:?} inside the plots (< {band})"
            );
        }
        let ticks: Vec<&str> = boxes.iter().map(|b| b.text.as_str()).collect();
        for n in ["16", "32", "64"] {
            assert!(ticks.contains(&n), "{n} missing: {ticks:?}");
        }
        assert!(!ticks.iter().any(|t| t.ends_with(".0")), "{ticks:?}");
    }

    #[test]
    fn undefined_convergence_points_are_skipped_not_zero() {
        let pts = [(0.0, f64::NAN), (1.0, 0.4), (2.0, 0.5)];
        assert_eq!(defined_runs(&pts), vec![vec![(1.0, 0.4), (2.0, 0.5)]]);
        assert_eq!(
            defined_runs(&[(0.0, 0.1), (1.0, f64::NAN), (2.0, 0.3)]),
            vec![vec![(0.0, 0.1)], vec![(2.0, 0.3)]]
        );
        // Null at n/4 (constant output over the first rows): still drawn and readable.
        let v = convergence(|j, n| if n < 20.0 { f64::NAN } else { 0.1 * j as f64 });
        check_figure("sobol convergence with nulls", &v);
    }

    /// A Morris figure of one trajectory: sigma null (NaN) everywhere, mu* of about 1e4.
    fn one_trajectory() -> MorrisView {
        let panels =
            panels(|o, j| vec![10_000.0 * (1.0 + j as f64 + o as f64), f64::NAN, f64::NAN]);
        MorrisView {
            title: MorrisView::title_of("morris", &panels),
            panels,
            parameters: parameters(),
        }
    }

    #[test]
    fn morris_with_one_trajectory_draws_mu_star_only_in_engineering_ticks() {
        let v = one_trajectory();
        check_figure("morris, one trajectory", &v);
        let boxes = texts(&v);
        let ticks: Vec<&str> = boxes.iter().map(|b| b.text.as_str()).collect();
        assert!(
            ticks.iter().any(|t| t.contains("sigma undefined")),
            "no note: {ticks:?}"
        );
        assert!(!v.title[0].contains("sigma against"), "{:?}", v.title);
        assert!(!ticks.iter().any(|t| t.starts_with("0.000")), "{ticks:?}");
        assert!(ticks.iter().any(|t| t.ends_with('k')), "{ticks:?}");
        // Every parameter named once per panel, on its own row.
        for p in PARAMETERS {
            let n = ticks.iter().filter(|t| **t == label(p)).count();
            assert_eq!(n, 3, "{p}: {ticks:?}");
        }
    }

    #[test]
    fn morris_point_labels_never_overlap() {
        // Three parameters at nearly the same (mu*, sigma), as j_bx, c_tf and k_tf were.
        let panels = panels(|o, j| {
            let mu = if j < 3 {
                200.0 + j as f64
            } else {
                60_000.0 + o as f64
            };
            vec![mu, 0.0, 0.5 * mu]
        });
        let v = MorrisView {
            title: MorrisView::title_of("morris", &panels),
            panels,
            parameters: parameters(),
        };
        check_figure("morris, crowded points", &v);
        let ticks: Vec<String> = texts(&v).into_iter().map(|b| b.text).collect();
        assert!(ticks.iter().any(|t| t.ends_with('k')), "{ticks:?}");
        assert!(!ticks.iter().any(|t| t.contains(".000")), "{ticks:?}");
    }

    #[test]
    fn sobol_bars_name_every_parameter_with_the_legend_beside() {
        let seven: Vec<String> = ["speed_kmh", "vehicle.m_b", "vehicle.k_tf", "vehicle.c_tf"]
            .iter()
            .chain(&["vehicle.k_lf", "road.amplitude_m", "vehicle.c_lf"])
            .map(|p| (*p).to_owned())
            .collect();
        let panels = (0..8)
            .map(|o| Panel {
                output: format!("t_lc_{o}_s"),
                values: (0..7)
                    .map(|j| vec![0.1 * j as f64, 0.05, 0.12 * j as f64, 0.05])
                    .collect(),
            })
            .collect();
        let v = BarsView {
            title: vec![
                "sobol: Sobol' indices per output".into(),
                "S1 and ST".into(),
            ],
            panels,
            parameters: seven.clone(),
            series: vec!["S1 (first order)", "ST (total order)"],
            y_desc: "index",
            undefined: "undefined (null in the table)",
        };
        check_figure("sobol indices, 7 parameters", &v);
        let boxes = texts(&v);
        for p in &seven {
            let n = boxes.iter().filter(|b| b.text == label(p)).count();
            assert_eq!(n, 8, "{p} not under every panel");
        }
        let band = (v.size().0 - v.legend_w()) as i32;
        let s1 = boxes
            .iter()
            .find(|b| b.text.starts_with("S1 ("))
            .expect("legend");
        assert!(s1.x0 >= band, "{s1:?} inside the plots");
    }

    #[test]
    fn label_places_avoid_each_other() {
        let bounds = Rect {
            x0: 0,
            y0: 0,
            x1: 400,
            y1: 300,
        };
        let points = [(200, 150); 5];
        let places = place_labels(&points, &[(40, 14); 5], bounds);
        let rects: Vec<Rect> = places.iter().map(|p| Rect::at(p.0, (40, 14))).collect();
        for (i, a) in rects.iter().enumerate() {
            assert!(a.inside(&bounds));
            assert!(rects[i + 1..].iter().all(|b| !a.hits(b)), "{rects:?}");
        }
    }

    #[test]
    fn an_undefined_elasticity_is_said_to_be_undefined() {
        let v = BarsView {
            title: vec![
                "centered: local elasticities".into(),
                "slope * center / y(center)".into(),
            ],
            panels: panels(|o, j| {
                let e = if o == 0 {
                    f64::NAN
                } else {
                    0.5 - 0.2 * j as f64
                };
                vec![e, 0.0]
            }),
            parameters: parameters(),
            series: vec!["elasticity"],
            y_desc: "elasticity",
            undefined: CENTERED_UNDEFINED,
        };
        check_figure("centered, undefined", &v);
        let ticks: Vec<String> = texts(&v).into_iter().map(|b| b.text).collect();
        assert!(
            ticks.iter().any(|t| t.contains("undefined")),
            "no note: {ticks:?}"
        );
        // The empty panel has no y ticks at all; the others are in the usual notation.
        assert!(!ticks.iter().any(|t| t == "0.0"), "{ticks:?}");
        assert!(
            !ticks.iter().any(|t| t == "-1"),
            "ticks of an empty panel: {ticks:?}"
        );
    }
}

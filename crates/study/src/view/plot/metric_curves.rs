//! The pieces every sweep figure of a metric shares (panels laid out in a grid, a band on the
//! right for the legend or the colour bar, charts whose tick labels fit) and the curves figure:
//! the metric against x, one curve per value of the second dimension, the legend outside the
//! plots.

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::DrawResult;
use super::*;

/// Error type of drawing helpers.
pub(crate) type DrawError = Box<dyn std::error::Error + Send + Sync>;

/// Width of a panel [px] and its height.
pub(crate) const PANEL_W: u32 = 560;
/// Height of a panel [px].
pub(crate) const PANEL_H: u32 = 380;
/// Font size of legend entries [px].
const LEGEND_FONT: u32 = 14;
/// Widest legend band [px]; longer entries are wrapped.
const LEGEND_MAX_W: u32 = 380;

/// Columns and rows of the grid of `n` panels.
pub(crate) fn grid_of(n: usize) -> (usize, usize) {
    match n {
        0 | 1 => (1, 1),
        2 => (2, 1),
        n => (2, n.div_ceil(2)),
    }
}

/// The axes of one panel.
pub(crate) struct PanelAxes<'s> {
    /// x range.
    pub x: (f64, f64),
    /// y range.
    pub y: (f64, f64),
    /// x label candidates, preferred first; the first that fits is drawn.
    pub x_desc: Vec<String>,
    /// y label candidates, preferred first.
    pub y_desc: Vec<String>,
    /// Labels of x categories drawn at 0, 1, ... (heat maps, text axes).
    pub x_cats: Option<&'s [String]>,
    /// Labels of y categories.
    pub y_cats: Option<&'s [String]>,
}

/// The tick labels of the categories `values` of `axis` drawn at 0, 1, ...: the text of a
/// text axis, else each number exactly in one engineering format (`150k`, `0.065`, `47.5`).
pub(crate) fn category_labels(values: &[f64], axis: &SummaryAxis) -> Vec<String> {
    if axis.is_text() {
        return values.iter().map(|v| axis.text(*v)).collect();
    }
    exact_labels(values)
}

/// The positions of the values of a text axis: every category at its index, the range
/// `(-0.5, n - 0.5)`; `None` for a numeric axis.
pub(crate) fn text_positions(axis: &SummaryAxis) -> Option<((f64, f64), Vec<String>)> {
    axis.is_text().then(|| {
        (
            (-0.5, axis.categories.len() as f64 - 0.5),
            axis.categories.clone(),
        )
    })
}

fn first_fitting(candidates: &[String], size: u32, px: u32) -> String {
    candidates
        .iter()
        .find(|c| text_size(c, size).0 + 10 <= px)
        .or(candidates.last())
        .cloned()
        .unwrap_or_default()
}

/// Outer margin of a panel [px].
const MARGIN: u32 = 10;
/// Height of the x label area below a plot [px].
const X_AREA: u32 = 46;
/// Font size of a panel caption [px].
const CAPTION: u32 = 17;
/// What a panel spends outside its plot besides the y label area: margins, the right
/// margin's extra, and (vertically) the x label area and the caption [px].
const FRAME_W: u32 = 2 * MARGIN + 14;
const FRAME_H: u32 = 2 * MARGIN + X_AREA + CAPTION + 14;

/// The panel height [px] at which the y label `label` fits beside the plot (its preferred
/// wording, not the column name), at least `h` and at most twice [`PANEL_H`].
pub(crate) fn height_for_y_label(label: &str, h: u32) -> u32 {
    let need = text_size(label, 15).0 + 10 + FRAME_H;
    h.max(need.min(2 * PANEL_H))
}

/// The panel width [px] at which the x label `label` fits below the plot, at least `w` and
/// at most twice [`PANEL_W`].
pub(crate) fn width_for_x_label(label: &str, w: u32, y_cats: Option<&[String]>) -> u32 {
    let need = text_size(label, 15).0 + 10 + FRAME_W + y_area(y_cats);
    w.max(need.min(2 * PANEL_W))
}

/// The widest of `cats` in the tick font, along x (`horizontal`) or its height along y [px].
fn widest_category(cats: &[String], horizontal: bool) -> u32 {
    cats.iter()
        .map(|c| {
            let (w, h) = text_size(c, TICK_FONT);
            if horizontal { w } else { h }
        })
        .max()
        .unwrap_or(0)
}

/// Width of the y label area: room for the widest y category label (e.g. an output's name)
/// beside the axis label [px].
fn y_area(y_cats: Option<&[String]>) -> u32 {
    74u32.max(y_cats.map_or(0, |c| widest_category(c, true)) + 40)
}

/// Largest panel [px] that category labels may ask for; past it they are thinned (a heat map
/// of 1000 x 1000 cells asked for a figure of 31 GB).
pub(crate) const MAX_PANEL_W: u32 = 4 * PANEL_W;
/// Largest panel height [px] that category labels may ask for.
pub(crate) const MAX_PANEL_H: u32 = 4 * PANEL_H;

/// The least panel size [px] at which every category label of `x_cats` and `y_cats` is drawn
/// (no thinning), never less than [`PANEL_W`] x [`PANEL_H`] and never more than
/// [`MAX_PANEL_W`] x [`MAX_PANEL_H`] (labels are thinned past that).
pub(crate) fn panel_size(x_cats: Option<&[String]>, y_cats: Option<&[String]>) -> (u32, u32) {
    // One slot per category: the widest label and the gap that category_stride asks for.
    let need = |cats: Option<&[String]>, horizontal: bool| {
        cats.map_or(0, |c| {
            c.len() as u32 * (widest_category(c, horizontal) + TICK_GAP_PX) + 8
        })
    };
    let w = need(x_cats, true) + FRAME_W + y_area(y_cats);
    let h = need(y_cats, false) + FRAME_H;
    (w.clamp(PANEL_W, MAX_PANEL_W), h.clamp(PANEL_H, MAX_PANEL_H))
}

/// A chart on `area` with a caption, tick labels thinned to fit (categories are thinned only
/// when the panel is smaller than [`panel_size`]), and axis labels that fit.
pub(crate) fn panel_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    caption: &str,
    axes: &PanelAxes,
) -> Result<ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>, DrawError>
where
    DB::ErrorType: 'static,
{
    let (w, h) = area.dim_in_pixel();
    let (margin, x_area, y_area, cap) = (MARGIN, X_AREA, y_area(axes.y_cats), CAPTION);
    let plot_w = w.saturating_sub(FRAME_W + y_area);
    let plot_h = h.saturating_sub(FRAME_H);
    let caption = first_fitting(&[caption.to_owned()], cap, w);
    let mut chart = ChartBuilder::on(area)
        .caption(caption, text_font(cap))
        .margin(margin)
        .margin_right(margin + 14)
        .x_label_area_size(x_area)
        .y_label_area_size(y_area)
        .build_cartesian_2d(axes.x.0..axes.x.1, axes.y.0..axes.y.1)?;
    let x_desc = first_fitting(&axes.x_desc, 15, plot_w);
    let y_desc = first_fitting(&axes.y_desc, 15, plot_h);
    let (nx, fx) = fit_ticks(axes.x.0, axes.x.1, plot_w, true);
    let (ny, fy) = fit_ticks(axes.y.0, axes.y.1, plot_h, false);
    let cat_label = |cats: &[String], v: f64, stride: usize| -> String {
        let i = v.round();
        if (v - i).abs() > 1e-6
            || i < 0.0
            || i as usize >= cats.len()
            || !(i as usize).is_multiple_of(stride)
        {
            return String::new();
        }
        cats[i as usize].clone()
    };
    let stride_of = |cats: &[String], px: u32, horizontal: bool| {
        category_stride(cats.len(), widest_category(cats, horizontal), px)
    };
    let sx = axes.x_cats.map_or(1, |c| stride_of(c, plot_w, true));
    let sy = axes.y_cats.map_or(1, |c| stride_of(c, plot_h, false));
    let x_fmt = |v: &f64| match axes.x_cats {
        Some(c) => cat_label(c, *v, sx),
        None => fx.label(*v),
    };
    let y_fmt = |v: &f64| match axes.y_cats {
        Some(c) => cat_label(c, *v, sy),
        None => fy.label(*v),
    };
    chart
        .configure_mesh()
        .x_labels(axes.x_cats.map_or(nx, |c| c.len().max(2)))
        .y_labels(axes.y_cats.map_or(ny, |c| c.len().max(2)))
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style(text_font(TICK_FONT))
        .axis_desc_style(text_font(15))
        .light_line_style(RGBColor(238, 238, 238))
        .draw()?;
    Ok(chart)
}

/// One legend entry: a swatch and its text.
pub(crate) struct LegendEntry {
    /// The swatch colour.
    pub colour: RGBColor,
    /// The marker on the swatch.
    pub shape: Shape,
    /// The text.
    pub text: String,
}

/// The point marker of a curve. Curve `g` has colour `g mod 10` and shape `g / 10 mod 3`, so
/// that up to 30 curves differ in colour or shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Shape {
    /// A filled disc.
    Circle,
    /// A filled triangle, point up.
    Triangle,
    /// A filled square.
    Square,
}

impl Shape {
    /// The shape of curve `g`.
    pub(crate) fn of(g: usize) -> Self {
        match (g / COLOURS) % 3 {
            0 => Shape::Circle,
            1 => Shape::Triangle,
            _ => Shape::Square,
        }
    }
}

/// Draws a marker of `shape` and `radius` [px] at each of `pts` on `chart`.
pub(crate) fn draw_markers<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    pts: &[(f64, f64)],
    shape: Shape,
    radius: i32,
    c: RGBColor,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let pts = pts.iter().copied();
    match shape {
        Shape::Circle => {
            chart.draw_series(pts.map(|q| Circle::new(q, radius, c.filled())))?;
        }
        Shape::Triangle => {
            chart.draw_series(pts.map(|q| TriangleMarker::new(q, radius + 1, c.filled())))?;
        }
        Shape::Square => {
            chart.draw_series(pts.map(|q| {
                EmptyElement::at(q)
                    + Rectangle::new([(-radius, -radius), (radius, radius)], c.filled())
            }))?;
        }
    }
    Ok(())
}

/// Draws a legend marker of `shape` centred at `at` (pixels of `band`).
fn legend_marker<DB: DrawingBackend>(
    band: &DrawingArea<DB, Shift>,
    at: (i32, i32),
    shape: Shape,
    c: RGBColor,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    match shape {
        Shape::Circle => band.draw(&Circle::new(at, 4, c.filled()))?,
        Shape::Triangle => band.draw(&TriangleMarker::new(at, 6, c.filled()))?,
        Shape::Square => band.draw(&Rectangle::new(
            [(at.0 - 4, at.1 - 4), (at.0 + 4, at.1 + 4)],
            c.filled(),
        ))?,
    }
    Ok(())
}

/// Width a legend of `entries` needs [px], at most [`LEGEND_MAX_W`].
pub(crate) fn legend_width(entries: &[LegendEntry]) -> u32 {
    let widest = entries
        .iter()
        .map(|e| text_size(&e.text, LEGEND_FONT).0)
        .max()
        .unwrap_or(0);
    (widest + 50).min(LEGEND_MAX_W)
}

/// Draws `entries` top-down in `band` (outside every plot): a line swatch and the text,
/// wrapped to the band's width.
pub(crate) fn side_legend<DB: DrawingBackend>(
    band: &DrawingArea<DB, Shift>,
    heading: &str,
    entries: &[LegendEntry],
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let (w, _) = band.dim_in_pixel();
    let mut y = 40;
    for line in wrap(heading, &title_font(LEGEND_FONT), w.saturating_sub(12)) {
        band.draw(&Text::new(line, (6, y), title_font(LEGEND_FONT)))?;
        y += 20;
    }
    y += 6;
    for e in entries {
        band.draw(&PathElement::new(
            vec![(6, y + 8), (28, y + 8)],
            e.colour.stroke_width(3),
        ))?;
        legend_marker(band, (17, y + 8), e.shape, e.colour)?;
        for line in wrap(&e.text, &text_font(LEGEND_FONT), w.saturating_sub(44)) {
            band.draw(&Text::new(line, (36, y), text_font(LEGEND_FONT)))?;
            y += 19;
        }
        y += 6;
    }
    Ok(())
}

/// The metric of a selection against x, one curve per value of its second dimension.
pub(crate) struct CurvesFigure<'a> {
    /// What to draw.
    pub sel: &'a Selection<'a>,
}

impl CurvesFigure<'_> {
    fn groups(&self) -> Vec<Option<f64>> {
        match &self.sel.by {
            Some(d) => distinct(self.sel.rows.iter().filter_map(|r| r.axes[d.axes[0]]))
                .into_iter()
                .map(Some)
                .collect(),
            None => vec![None],
        }
    }

    fn entries(&self) -> Vec<LegendEntry> {
        if self.sel.by.is_none() {
            return Vec::new();
        }
        self.groups()
            .iter()
            .enumerate()
            .map(|(g, v)| LegendEntry {
                colour: colour(g),
                shape: Shape::of(g),
                text: v.map_or_else(String::new, |v| self.sel.group_label(v)),
            })
            .collect()
    }
}

impl Figure for CurvesFigure<'_> {
    /// Panels large enough to label every category of a text x axis ([`panel_size`]).
    fn size(&self) -> (u32, u32) {
        let (c, r) = grid_of(self.sel.metric.panels.len());
        let cats = text_positions(&self.sel.summary.axes[self.sel.x]).map(|(_, l)| l);
        let (pw, ph) = panel_size(cats.as_deref(), None);
        let ph = height_for_y_label(&self.sel.metric_short_label(), ph);
        let pw = width_for_x_label(&axes_label(self.sel.summary, &self.sel.x_axes), pw, None);
        let w = c as u32 * pw + legend_width(&self.entries());
        (w, title_height(&self.sel.title, w) + r as u32 * ph)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let sel = self.sel;
        let body = with_title(root, &sel.title)?;
        let entries = self.entries();
        let (w, _) = body.dim_in_pixel();
        let (plots, band) = body.split_horizontally(w - legend_width(&entries));
        let (c, r) = grid_of(sel.metric.panels.len());
        let panels = plots.split_evenly((r, c));
        let ax = &sel.summary.axes[sel.x];
        let x_of = |r: &SummaryRow| r.axes[sel.x];
        // A text axis: its categories at 0, 1, ..., points without joining lines.
        let text_x = text_positions(ax);
        let x = match &text_x {
            Some((range, _)) => *range,
            None => padded_range(sel.rows.iter().filter_map(|r| x_of(r)), false),
        };
        let all = (0..sel.metric.panels.len())
            .flat_map(|p| sel.rows.iter().filter_map(move |r| sel.value(p, r)));
        let y = padded_range(all, true);
        let groups = self.groups();
        for (p, panel) in panels.iter().enumerate().take(sel.metric.panels.len()) {
            let axes = PanelAxes {
                x,
                y,
                x_desc: vec![
                    axes_label(sel.summary, &sel.x_axes),
                    axis_words_unit(&ax.path, &ax.unit),
                    axis_label(&ax.path, &ax.unit),
                ],
                y_desc: vec![
                    format!(
                        "{} {}",
                        sel.metric_label(),
                        short_symbol(&sel.metric_symbol(p))
                    ),
                    sel.metric_label(),
                    format!(
                        "{} {}",
                        sel.metric_short_label(),
                        short_symbol(&sel.metric_symbol(p))
                    ),
                    sel.metric_short_label(),
                    sel.metric_symbol(p),
                ],
                x_cats: text_x.as_ref().map(|(_, l)| l.as_slice()),
                y_cats: None,
            };
            let mut chart = panel_chart(panel, &sel.metric.panels[p].caption, &axes)?;
            for (g, v) in groups.iter().enumerate() {
                let mut pts: Vec<(f64, f64)> = sel
                    .rows
                    .iter()
                    .filter(|r| match (&sel.by, v) {
                        (Some(d), Some(v)) => r.axes[d.axes[0]] == Some(*v),
                        _ => true,
                    })
                    .filter_map(|r| Some((x_of(r)?, sel.value(p, r).unwrap_or(f64::NAN))))
                    .collect();
                pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                let (c, shape) = if sel.by.is_some() {
                    (colour(g), Shape::of(g))
                } else {
                    (colour(p), Shape::Circle)
                };
                // Categories: the curves side by side within each category, so that equal
                // values of two curves do not hide one another.
                if text_x.is_some() {
                    let dx = dodge(g, groups.len());
                    pts.iter_mut().for_each(|q| q.0 += dx);
                }
                // Lines join neighbouring points where both have a value (a row without one,
                // e.g. no critical speed in the range, leaves a gap); never across categories.
                // A long curve is drawn from the minimum and maximum of each of some
                // thousands of buckets: the same picture at a bounded size (a curve of a
                // million speeds drew a million markers, 400 MB of SVG per figure).
                if text_x.is_none() {
                    for run in pts.split(|q| q.1.is_nan()).filter(|r| r.len() > 1) {
                        chart.draw_series(LineSeries::new(
                            decimate_points(run, MAX_LINE_POINTS),
                            c.stroke_width(2),
                        ))?;
                    }
                }
                let radius = if text_x.is_some() { 5 } else { 3 };
                let drawn: Vec<(f64, f64)> = pts.into_iter().filter(|q| !q.1.is_nan()).collect();
                let drawn = decimate_points(&drawn, MAX_LINE_POINTS);
                draw_markers(&mut chart, &drawn, shape, radius, c)?;
            }
        }
        if !entries.is_empty() {
            let heading = sel
                .by
                .as_ref()
                .map(|d| format!("one curve per {}", axes_words(sel.summary, &d.axes)))
                .unwrap_or_default();
            side_legend(&band, &heading, &entries)?;
        }
        Ok(())
    }
}

/// The offset of curve `g` of `n` within a category (width 1) [category units]: the curves
/// spread evenly over at most 0.6 of the category, centred on it.
fn dodge(g: usize, n: usize) -> f64 {
    if n < 2 {
        return 0.0;
    }
    let step = (0.6 / (n - 1) as f64).min(0.12);
    (g as f64 - 0.5 * (n - 1) as f64) * step
}

/// `(t_lc_1_s [s])` -> `(t_lc_1)`: the column name as a symbol after the words.
fn short_symbol(symbol: &str) -> String {
    let name = symbol.split(' ').next().unwrap_or(symbol);
    format!("({name})")
}

//! Heat maps of a metric over two grid dimensions (one equal cell per combination of values,
//! ticks thinned to fit) and the colour bar they share with the scatter plots.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::DrawResult;
use super::*;

/// Width of the colour-bar band [px].
pub(crate) const BAR_W: u32 = 150;

/// The colour of `v` on `[lo, hi]`; exact zeros grey when `zero_grey` (no loss of contact).
pub(crate) fn value_colour(v: f64, (lo, hi): (f64, f64), zero_grey: bool) -> RGBColor {
    if zero_grey && v == 0.0 {
        NO_FLIGHT
    } else {
        ViridisRGB::get_color_normalized(v, lo, hi)
    }
}

/// The colour bar of `range` in `band`, labelled `label` (wrapped above it).
pub(crate) fn colour_bar<DB: DrawingBackend>(
    band: &DrawingArea<DB, Shift>,
    label: &str,
    range: (f64, f64),
    zero_grey: bool,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let (w, h) = band.dim_in_pixel();
    let lines = wrap(label, &text_font(14), w.saturating_sub(12));
    for (i, l) in lines.iter().enumerate() {
        band.draw(&Text::new(
            l.clone(),
            (6, 30 + 19 * i as i32),
            text_font(14),
        ))?;
    }
    let top = 30 + 19 * lines.len() as u32 + 8;
    let bar = band.margin(top, 50, 6, 6);
    let (_, bh) = bar.dim_in_pixel();
    let (n, f) = fit_ticks(range.0, range.1, bh.saturating_sub(20), false);
    let y_fmt = |v: &f64| f.label(*v);
    let mut chart = ChartBuilder::on(&bar)
        .y_label_area_size(64)
        .x_label_area_size(4)
        .build_cartesian_2d(0.0..1.0, range.0..range.1)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(n)
        .y_label_formatter(&y_fmt)
        .label_style(text_font(TICK_FONT))
        .draw()?;
    let steps = 100;
    chart.draw_series((0..steps).map(|i| {
        let a = range.0 + (range.1 - range.0) * i as f64 / steps as f64;
        let b = range.0 + (range.1 - range.0) * (i + 1) as f64 / steps as f64;
        Rectangle::new(
            [(0.0, a), (1.0, b)],
            ViridisRGB::get_color_normalized(0.5 * (a + b), range.0, range.1).filled(),
        )
    }))?;
    if zero_grey {
        let y = h as i32 - 34;
        band.draw(&Rectangle::new([(6, y), (24, y + 16)], NO_FLIGHT.filled()))?;
        band.draw(&Text::new("0: none", (30, y), text_font(13)))?;
    }
    Ok(())
}

/// The range of the metric over every panel, for one colour scale.
pub(crate) fn metric_range(sel: &Selection) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in 0..sel.metric.panels.len() {
        for r in &sel.rows {
            if let Some(v) = sel.value(p, r) {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo <= f64::EPSILON * hi.abs().max(1.0) {
        return (lo - 0.5 * lo.abs().max(1e-3), hi + 0.5 * hi.abs().max(1e-3));
    }
    (lo.min(0.0).max(if lo >= 0.0 { 0.0 } else { lo }), hi)
}

/// The metric of a selection as colour over x and its second dimension.
pub(crate) struct HeatFigure<'a> {
    /// What to draw.
    pub sel: &'a Selection<'a>,
}

/// The cells of one axis of a heat map: the distinct values (ascending) and their labels.
struct Cells {
    values: Vec<f64>,
    labels: Vec<String>,
}

impl HeatFigure<'_> {
    /// The cells along x and along the second dimension's first axis.
    fn cells(&self) -> (Cells, Cells) {
        let sel = self.sel;
        let by = sel.by.as_ref().expect("a heat map has a second dimension");
        // One cell per value of the first axis; the axes that move with it (a zip) are
        // labelled beside it, `150k / 1000`.
        let of = |axes: &[usize]| {
            let k = axes[0];
            let values = distinct(sel.rows.iter().filter_map(|r| r.axes[k]));
            let mut labels = category_labels(&values, &sel.summary.axes[k]);
            for &a in &axes[1..] {
                let theirs: Vec<f64> = values
                    .iter()
                    .map(|v| {
                        sel.rows
                            .iter()
                            .find(|r| r.axes[k] == Some(*v))
                            .and_then(|r| r.axes[a])
                            .unwrap_or(f64::NAN)
                    })
                    .collect();
                let more = category_labels(&theirs, &sel.summary.axes[a]);
                for (l, m) in labels.iter_mut().zip(more) {
                    *l = format!("{l} / {m}");
                }
            }
            Cells { values, labels }
        };
        (of(&sel.x_axes), of(&by.axes))
    }
}

impl Figure for HeatFigure<'_> {
    /// Panels large enough to label every cell ([`panel_size`]).
    fn size(&self) -> (u32, u32) {
        let (c, r) = grid_of(self.sel.metric.panels.len());
        let (x, y) = self.cells();
        let (pw, ph) = panel_size(Some(&x.labels), Some(&y.labels));
        let by = self
            .sel
            .by
            .as_ref()
            .expect("a heat map has a second dimension");
        let ph = height_for_y_label(&axes_label(self.sel.summary, &by.axes), ph);
        let pw = width_for_x_label(
            &axes_label(self.sel.summary, &self.sel.x_axes),
            pw,
            Some(&y.labels),
        );
        let w = c as u32 * pw + BAR_W;
        (w, title_height(&self.sel.title, w) + r as u32 * ph)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let sel = self.sel;
        let by = sel.by.as_ref().expect("a heat map has a second dimension");
        let body = with_title(root, &sel.title)?;
        let (w, _) = body.dim_in_pixel();
        let (plots, band) = body.split_horizontally(w - BAR_W);
        let (c, r) = grid_of(sel.metric.panels.len());
        let panels = plots.split_evenly((r, c));
        let (ax, ay) = (&sel.summary.axes[sel.x], &sel.summary.axes[by.axes[0]]);
        let (cx, cy) = self.cells();
        let (xs, ys) = (&cx.values, &cy.values);
        let (x_labels, y_labels) = (cx.labels, cy.labels);
        let range = metric_range(sel);
        let (blocks_x, blocks_y) = (Blocks::of(xs.len()), Blocks::of(ys.len()));
        let zero_grey = (sel.metric.name.starts_with("t_lc")
            || sel.metric.name.starts_with("longest"))
            && sel.summary.source != Source::Audit;
        for (p, panel) in panels.iter().enumerate().take(sel.metric.panels.len()) {
            let axes = PanelAxes {
                x: (-0.5, xs.len() as f64 - 0.5),
                y: (-0.5, ys.len() as f64 - 0.5),
                x_desc: vec![
                    axes_label(sel.summary, &sel.x_axes),
                    axis_words_unit(&ax.path, &ax.unit),
                    axis_label(&ax.path, &ax.unit),
                ],
                y_desc: vec![
                    axes_label(sel.summary, &by.axes),
                    axis_words_unit(&ay.path, &ay.unit),
                    axis_label(&ay.path, &ay.unit),
                ],
                x_cats: Some(&x_labels),
                y_cats: Some(&y_labels),
            };
            let mut chart = panel_chart(panel, &sel.metric.panels[p].caption, &axes)?;
            let mut blocks = vec![None::<f64>; blocks_x.count * blocks_y.count];
            let cells = sel.rows.iter().filter_map(|r| {
                let (x, y, v) = (r.axes[sel.x]?, r.axes[by.axes[0]]?, sel.value(p, r)?);
                let i = xs.binary_search_by(|q| q.total_cmp(&x)).ok()?;
                let k = ys.binary_search_by(|q| q.total_cmp(&y)).ok()?;
                Some((i, k, v))
            });
            for (i, k, v) in cells {
                let b = &mut blocks[k / blocks_y.size * blocks_x.count + i / blocks_x.size];
                *b = Some(b.map_or(v, |w| w.max(v)));
            }
            chart.draw_series(blocks.iter().enumerate().filter_map(|(b, v)| {
                let (bi, bk) = (b % blocks_x.count, b / blocks_x.count);
                let (x0, x1) = blocks_x.span(bi);
                let (y0, y1) = blocks_y.span(bk);
                Some(Rectangle::new(
                    [(x0, y0), (x1, y1)],
                    value_colour((*v)?, range, zero_grey).filled(),
                ))
            }))?;
        }
        let mut label = sel.metric_label();
        if blocks_x.size * blocks_y.size > 1 {
            label = format!(
                "{label} (each cell the largest of {} x {} runs)",
                blocks_x.size, blocks_y.size
            );
        }
        colour_bar(&band, &label, range, zero_grey)?;
        Ok(())
    }
}

/// Most cells drawn along an axis of a heat map; past it, neighbouring cells are drawn as
/// one block of their largest value (a lift-off anywhere in a block still shows), which
/// keeps the figure small (a grid of 1000 x 1000 runs drew 375 MB of SVG).
pub(crate) const MAX_HEAT_CELLS: usize = 200;

/// How the `n` cells along one axis of a heat map are grouped into blocks of `size`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Blocks {
    /// Cells per block (the last may hold fewer).
    size: usize,
    /// Number of blocks.
    count: usize,
    /// Number of cells.
    n: usize,
}

impl Blocks {
    /// At most [`MAX_HEAT_CELLS`] blocks of equal size over `n` cells.
    fn of(n: usize) -> Self {
        let size = n.div_ceil(MAX_HEAT_CELLS).max(1);
        Self {
            size,
            count: n.div_ceil(size),
            n,
        }
    }

    /// The extent of block `b` in cell coordinates (cell `i` spans `i ± 0.5`).
    fn span(&self, b: usize) -> (f64, f64) {
        let first = b * self.size;
        let last = (first + self.size).min(self.n) - 1;
        (first as f64 - 0.5, last as f64 + 0.5)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heat_map_blocks_cover_every_cell_once() {
        assert_eq!(
            Blocks::of(7),
            Blocks {
                size: 1,
                count: 7,
                n: 7
            }
        );
        assert_eq!(Blocks::of(200).size, 1);
        let b = Blocks::of(1000);
        assert_eq!((b.size, b.count), (5, 200));
        let b = Blocks::of(1001);
        assert_eq!((b.size, b.count), (6, 167));
        assert_eq!(b.span(0), (-0.5, 5.5));
        // The last block ends at the last cell.
        assert_eq!(b.span(166), (995.5, 1000.5));
        let covered: f64 = (0..b.count).map(|k| b.span(k).1 - b.span(k).0).sum();
        assert_eq!(covered, 1001.0);
    }
}

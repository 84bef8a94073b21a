//! Scatter plots of sampled designs (LHS, uniform, Sobol', Morris): each run a point over two
//! sampled axes coloured by the metric, or the metric against one axis.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::DrawResult;
use super::*;

/// The runs of a selection as points.
pub(crate) struct ScatterFigure<'a> {
    /// What to draw.
    pub sel: &'a Selection<'a>,
}

impl ScatterFigure<'_> {
    /// The points of panel `p` as `(x, y, value)` in drawing order: by increasing value, so
    /// that of runs at one position (a Morris grid, a design coarser than its runs) the
    /// largest is drawn last, on top; equal values in run order.
    pub(crate) fn points(&self, p: usize) -> Vec<(f64, f64, f64)> {
        let sel = self.sel;
        let yk = sel.by.as_ref().map(|d| d.axes[0]);
        let mut pts: Vec<(f64, f64, f64)> = sel
            .rows
            .iter()
            .filter_map(|r| {
                let v = sel.value(p, r)?;
                let y = match yk {
                    Some(k) => r.axes[k]?,
                    None => v,
                };
                Some((r.axes[sel.x]?, y, v))
            })
            .collect();
        pts.sort_by(|a, b| a.2.total_cmp(&b.2));
        pts
    }
}

impl Figure for ScatterFigure<'_> {
    /// Panels large enough to label every category of a text axis ([`panel_size`]).
    fn size(&self) -> (u32, u32) {
        let sel = self.sel;
        let (c, r) = grid_of(sel.metric.panels.len());
        let cats = |k: usize| text_positions(&sel.summary.axes[k]).map(|(_, l)| l);
        let y_cats = sel.by.as_ref().and_then(|d| cats(d.axes[0]));
        let (pw, ph) = panel_size(cats(sel.x).as_deref(), y_cats.as_deref());
        let ph = match &sel.by {
            Some(d) => height_for_y_label(&axes_label(sel.summary, &d.axes), ph),
            None => height_for_y_label(&sel.metric_short_label(), ph),
        };
        let w = c as u32 * pw + BAR_W;
        (w, title_height(&sel.title, w) + r as u32 * ph)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let sel = self.sel;
        let body = with_title(root, &sel.title)?;
        let (w, _) = body.dim_in_pixel();
        let (plots, band) = body.split_horizontally(w - BAR_W);
        let (c, r) = grid_of(sel.metric.panels.len());
        let panels = plots.split_evenly((r, c));
        let ax = &sel.summary.axes[sel.x];
        let text_x = text_positions(ax);
        let x = match &text_x {
            Some((range, _)) => *range,
            None => padded_range(sel.rows.iter().filter_map(|r| r.axes[sel.x]), false),
        };
        let text_y = sel
            .by
            .as_ref()
            .and_then(|d| text_positions(&sel.summary.axes[d.axes[0]]));
        let range = metric_range(sel);
        // Grey zeros mean "never left the road"; an audit's zero is no error, coloured.
        let zero_grey = sel.metric.name.starts_with("t_lc") && sel.summary.source != Source::Audit;
        let mut coarsest = 1;
        for (p, panel) in panels.iter().enumerate().take(sel.metric.panels.len()) {
            let (y, y_desc) = match &sel.by {
                Some(d) => {
                    let a = &sel.summary.axes[d.axes[0]];
                    (
                        match &text_y {
                            Some((range, _)) => *range,
                            None => padded_range(
                                sel.rows.iter().filter_map(|r| r.axes[d.axes[0]]),
                                false,
                            ),
                        },
                        vec![
                            axis_words_unit(&a.path, &a.unit),
                            axis_label(&a.path, &a.unit),
                        ],
                    )
                }
                None => (
                    padded_range(sel.rows.iter().filter_map(|r| sel.value(p, r)), true),
                    vec![
                        sel.metric_label(),
                        sel.metric_short_label(),
                        sel.metric_symbol(p),
                    ],
                ),
            };
            let axes = PanelAxes {
                x,
                y,
                x_desc: vec![
                    axis_words_unit(&ax.path, &ax.unit),
                    axis_label(&ax.path, &ax.unit),
                ],
                y_desc,
                x_cats: text_x.as_ref().map(|(_, l)| l.as_slice()),
                y_cats: text_y.as_ref().map(|(_, l)| l.as_slice()),
            };
            let mut chart = panel_chart(panel, &sel.metric.panels[p].caption, &axes)?;
            let pts = self.points(p);
            let pixels: Vec<(i32, i32)> = pts
                .iter()
                .map(|q| chart.backend_coord(&(q.0, q.1)))
                .collect();
            let (kept, bin) = visible(&pixels);
            coarsest = coarsest.max(bin);
            chart.draw_series(kept.into_iter().map(|i| {
                let (x, y, v) = pts[i];
                Circle::new((x, y), 3, value_colour(v, range, zero_grey).filled())
            }))?;
        }
        let mut label = sel.metric_label();
        if coarsest > 1 {
            label = format!("{label} (where runs fall within {coarsest} px, the largest)");
        }
        colour_bar(&band, &label, range, zero_grey)?;
        Ok(())
    }
}

/// Most markers drawn per panel; past it, markers closer than a few pixels are drawn once.
pub(crate) const MAX_SCATTER_POINTS: usize = 20_000;

/// The points to draw of markers at `pixels` (in drawing order) and the bin [px] that kept
/// them (0: all are drawn, at most [`MAX_SCATTER_POINTS`]). Past that, of the markers in one
/// square bin only the last (the largest value, drawn on top) is kept: bins of 1 px drop
/// only markers hidden under a later one at the same centre (the picture changes only in the
/// anti-aliased rims), and coarser bins of 2, 3, ... px are used until at most
/// [`MAX_SCATTER_POINTS`] remain (a Latin hypercube of 300,000 runs drew 110 MB of SVG).
fn visible(pixels: &[(i32, i32)]) -> (Vec<usize>, i32) {
    if pixels.len() <= MAX_SCATTER_POINTS {
        return ((0..pixels.len()).collect(), 0);
    }
    let mut bin = 1;
    loop {
        let mut last = std::collections::HashMap::with_capacity(pixels.len().min(1 << 20));
        for (i, &(x, y)) in pixels.iter().enumerate() {
            last.insert((x.div_euclid(bin), y.div_euclid(bin)), i);
        }
        if last.len() <= MAX_SCATTER_POINTS || bin >= 8 {
            let mut kept: Vec<usize> = last.into_values().collect();
            kept.sort_unstable();
            return (kept, bin);
        }
        bin += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hidden_markers_are_dropped_and_the_top_one_kept() {
        // Few markers: all drawn.
        let (kept, bin) = visible(&[(1, 1), (5, 5), (1, 1), (2, 1)]);
        assert_eq!((kept, bin), (vec![0, 1, 2, 3], 0));
        // Many on few pixels: only those under a later one at the same centre go.
        let pixels: Vec<(i32, i32)> = (0..30_000).map(|i| (i % 100, 7)).collect();
        let (kept, bin) = visible(&pixels);
        assert_eq!((kept.len(), bin), (100, 1));
        assert_eq!(kept[0], 29_900, "the last marker at each pixel");
        // Many markers on distinct pixels: binned until few enough, the last of each bin.
        let pixels: Vec<(i32, i32)> = (0..300)
            .flat_map(|x| (0..300).map(move |y| (x, y)))
            .collect();
        let (kept, bin) = visible(&pixels);
        assert_eq!(bin, 3, "90,000 pixels in bins of 3 px are 10,000 markers");
        assert_eq!(kept.len(), 10_000);
        assert!(kept.contains(&(pixels.len() - 1)));
        assert!(kept.windows(2).all(|w| w[0] < w[1]), "drawing order kept");
    }
}

//! Heat maps of a sweep: `T_LC` per wheel over two axes, as cells of a grid or as points.

use plotters::coord::Shift;
use plotters::prelude::*;
use ridesweep_core::model::WHEEL_NAMES;

use super::DrawResult;
use super::*;

/// `T_LC` of the four wheels over the first two axes, as coloured cells (grid) or points.
pub(crate) struct HeatView<'a> {
    pub(crate) title: Vec<String>,
    pub(crate) summary: &'a Summary,
    pub(crate) rows: Vec<&'a SummaryRow>,
}

impl Figure for HeatView<'_> {
    fn size(&self) -> (u32, u32) {
        (1250, 30 + 26 * self.title.len() as u32 + 2 * 400)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let body = with_title(root, &self.title)?;
        let (w, _) = body.dim_in_pixel();
        let (maps, bar) = body.split_horizontally(w.saturating_sub(130));
        let panels = maps.split_evenly((2, 2));
        let (ax0, ax1) = (&self.summary.axes[0], &self.summary.axes[1]);
        let xs = distinct(self.rows.iter().filter_map(|r| r.axes[0]));
        let ys = distinct(self.rows.iter().filter_map(|r| r.axes[1]));
        // A grid (every cell of distinct values filled or nearly) is drawn in index space,
        // one equal cell per value, ticks labelled with the values; anything else (sampled
        // designs) as points at their coordinates.
        let grid =
            xs.len() * ys.len() <= 2 * self.rows.len().max(1) && xs.len() <= 200 && ys.len() <= 200;
        let index_range = |n: usize| (-0.5, n as f64 - 0.5);
        let (x0, x1) = if grid {
            index_range(xs.len())
        } else {
            padded_range(xs.iter().copied(), false)
        };
        let (y0, y1) = if grid {
            index_range(ys.len())
        } else {
            padded_range(ys.iter().copied(), false)
        };
        let tick = |values: &[f64], v: f64| -> String {
            let i = v.round();
            if (v - i).abs() > 1e-6 || i < 0.0 || i as usize >= values.len() {
                String::new()
            } else {
                short(values[i as usize])
            }
        };
        let x_tick = |v: &f64| if grid { tick(&xs, *v) } else { short(*v) };
        let y_tick = |v: &f64| if grid { tick(&ys, *v) } else { short(*v) };
        let vmax = self
            .rows
            .iter()
            .flat_map(|r| r.t_lc_s.iter().flatten().copied())
            .fold(0.0f64, f64::max)
            .max(1e-3);
        let cell_colour = |v: f64| -> RGBColor {
            if v == 0.0 {
                NO_FLIGHT
            } else {
                ViridisRGB::get_color_normalized(v, 0.0, vmax)
            }
        };
        for (j, panel) in panels.iter().enumerate() {
            let mut chart = ChartBuilder::on(panel)
                .caption(
                    format!("T_LC{}, wheel {} ({})", j + 1, j + 1, WHEEL_NAMES[j]),
                    text_font(17),
                )
                .margin(8)
                .margin_right(16)
                .x_label_area_size(44)
                .y_label_area_size(76)
                .build_cartesian_2d(x0..x1, y0..y1)?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_labels(if grid { xs.len().clamp(2, 12) } else { 10 })
                .y_labels(if grid { ys.len().clamp(2, 12) } else { 10 })
                .x_label_formatter(&x_tick)
                .y_label_formatter(&y_tick)
                .x_desc(axis_label(&ax0.path, &ax0.unit))
                .y_desc(axis_label(&ax1.path, &ax1.unit))
                .label_style(text_font(14))
                .axis_desc_style(text_font(15))
                .draw()?;
            if grid {
                chart.draw_series(self.rows.iter().filter_map(|r| {
                    let (x, y, v) = (r.axes[0]?, r.axes[1]?, r.t_lc_s[j]?);
                    let i = xs.binary_search_by(|p| p.total_cmp(&x)).ok()? as f64;
                    let k = ys.binary_search_by(|p| p.total_cmp(&y)).ok()? as f64;
                    Some(Rectangle::new(
                        [(i - 0.5, k - 0.5), (i + 0.5, k + 0.5)],
                        cell_colour(v).filled(),
                    ))
                }))?;
            } else {
                chart.draw_series(self.rows.iter().filter_map(|r| {
                    let (x, y, v) = (r.axes[0]?, r.axes[1]?, r.t_lc_s[j]?);
                    Some(Circle::new((x, y), 4, cell_colour(v).filled()))
                }))?;
            }
        }
        // The colour bar.
        let bar = bar.margin(40, 10, 0, 10);
        let mut chart = ChartBuilder::on(&bar)
            .caption("T_LC [s]", text_font(15))
            .x_label_area_size(30)
            .y_label_area_size(56)
            .build_cartesian_2d(0.0..1.0, 0.0..vmax)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .label_style(text_font(13))
            .draw()?;
        let n = 100;
        chart.draw_series((0..n).map(|i| {
            let a = vmax * i as f64 / n as f64;
            let b = vmax * (i + 1) as f64 / n as f64;
            Rectangle::new(
                [(0.0, a), (1.0, b)],
                ViridisRGB::get_color_normalized(0.5 * (a + b), 0.0, vmax).filled(),
            )
        }))?;
        let (_, bar_h) = bar.dim_in_pixel();
        let y = bar_h as i32 - 24;
        bar.draw(&Rectangle::new([(4, y), (22, y + 16)], NO_FLIGHT.filled()))?;
        bar.draw(&Text::new("0: none", (28, y + 1), text_font(13)))?;
        Ok(())
    }
}

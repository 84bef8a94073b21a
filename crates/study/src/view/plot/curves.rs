//! Line plots of a sweep: `T_LC` per wheel against an axis, one curve per value of another.

use plotters::coord::Shift;
use plotters::prelude::*;
use ridesweep_core::model::WHEEL_NAMES;

use super::DrawResult;
use super::*;

/// `T_LC` of the four wheels against the first axis, one curve per value of the second.
pub(crate) struct CurvesView<'a> {
    pub(crate) title: Vec<String>,
    pub(crate) summary: &'a Summary,
    pub(crate) rows: Vec<&'a SummaryRow>,
}

impl Figure for CurvesView<'_> {
    fn size(&self) -> (u32, u32) {
        (1200, 30 + 26 * self.title.len() as u32 + 2 * 400)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let body = with_title(root, &self.title)?;
        let panels = body.split_evenly((2, 2));
        let ax0 = &self.summary.axes[0];
        let x_of = |r: &SummaryRow| r.axes[0].unwrap_or(f64::NAN);
        let (x0, x1) = padded_range(self.rows.iter().map(|r| x_of(r)), false);
        let t_max = self
            .rows
            .iter()
            .flat_map(|r| r.t_lc_s.iter().flatten().copied())
            .fold(0.0f64, f64::max);
        let y1 = if t_max > 0.0 { t_max * 1.12 } else { 0.01 };
        // Curves: by value of the second axis when it takes few values.
        let ax1 = self.summary.axes.get(1);
        let groups: Option<Vec<f64>> = ax1.and_then(|_| {
            let d = distinct(self.rows.iter().filter_map(|r| r.axes[1]));
            (d.len() <= MAX_CURVES).then_some(d)
        });
        for (j, panel) in panels.iter().enumerate() {
            let mut chart = ChartBuilder::on(panel)
                .caption(
                    format!("wheel {} ({})", j + 1, WHEEL_NAMES[j]),
                    text_font(17),
                )
                .margin(8)
                .margin_right(20)
                .x_label_area_size(44)
                .y_label_area_size(70)
                .build_cartesian_2d(x0..x1, 0.0..y1)?;
            chart
                .configure_mesh()
                .x_desc(axis_label(&ax0.path, &ax0.unit))
                .y_desc(format!("T_LC{} [s]", j + 1))
                .label_style(text_font(14))
                .axis_desc_style(text_font(15))
                .light_line_style(RGBColor(238, 238, 238))
                .draw()?;
            match (&groups, ax1) {
                (Some(values), Some(ax1)) => {
                    for (g, v) in values.iter().enumerate() {
                        let mut pts: Vec<(f64, f64)> = self
                            .rows
                            .iter()
                            .filter(|r| r.axes[1] == Some(*v))
                            .map(|r| (x_of(r), r.t_lc_s[j].unwrap_or(0.0)))
                            .collect();
                        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                        let c = colour(g);
                        thick_line!(chart, pts, c.stroke_width(2))
                            .label(format!("{} = {}", ax1.path, with_unit(*v, &ax1.unit)))
                            .legend(move |(x, y)| {
                                PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                            });
                        chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, c.filled())))?;
                    }
                }
                (None, Some(ax1)) => {
                    // A sampled second axis: points coloured by its value.
                    let d = distinct(self.rows.iter().filter_map(|r| r.axes[1]));
                    let (lo, hi) = (d[0], d[d.len() - 1]);
                    chart.draw_series(self.rows.iter().filter_map(|r| {
                        let v = r.axes[1]?;
                        let c = ViridisRGB::get_color_normalized(v, lo, hi);
                        Some(Circle::new((x_of(r), r.t_lc_s[j]?), 3, c.filled()))
                    }))?;
                    for (v, name) in [(lo, "lowest"), (hi, "highest")] {
                        let c = ViridisRGB::get_color_normalized(v, lo, hi);
                        chart
                            .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())?
                            .label(format!("{} {name}: {}", ax1.path, with_unit(v, &ax1.unit)))
                            .legend(move |(x, y)| Circle::new((x + 10, y), 4, c.filled()));
                    }
                }
                _ => {
                    let mut pts: Vec<(f64, f64)> = self
                        .rows
                        .iter()
                        .map(|r| (x_of(r), r.t_lc_s[j].unwrap_or(0.0)))
                        .collect();
                    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                    let c = colour(j);
                    thick_line!(chart, pts, c.stroke_width(2))
                        .label(format!("T_LC{} ({})", j + 1, WHEEL_NAMES[j]))
                        .legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                        });
                    chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, c.filled())))?;
                }
            }
            draw_legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
        }
        Ok(())
    }
}

//! The critical-speed figure: the lowest speed with a loss of contact per wheel.

use std::collections::BTreeMap;

use plotters::coord::Shift;
use plotters::prelude::*;
use ridesweep_core::model::WHEEL_NAMES;
use serde_json::Value;

use super::DrawResult;
use super::*;

pub(crate) fn blocks_first(c: &Critical) -> u32 {
    c.rows.iter().map(|r| r.block).min().unwrap_or(0)
}

/// Critical speed of each wheel against the first axis of a `critical_speed` block, one curve
/// per value of its second axis (further axes held at their first value).
pub(crate) struct CriticalView<'a> {
    title: Vec<String>,
    /// Axes the block sets (indices into `critical.axes`).
    axes: Vec<usize>,
    critical: &'a Critical,
    rows: Vec<&'a CriticalRow>,
    /// Search range [km/h].
    range: (f64, f64),
}

impl<'a> CriticalView<'a> {
    pub(crate) fn new(summary: &Summary, critical: &'a Critical, block: u32) -> Self {
        let mut rows: Vec<&CriticalRow> = critical
            .rows
            .iter()
            .filter(|r| r.block == block && r.status == "ok")
            .collect();
        let axes: Vec<usize> = (0..critical.axes.len())
            .filter(|&k| rows.iter().any(|r| r.axes[k].is_some()))
            .collect();
        let mut held = Vec::new();
        for &k in axes.iter().skip(2) {
            if let Some(v) = rows.iter().find_map(|r| r.axes[k]) {
                rows.retain(|r| r.axes[k] == Some(v));
                let a = &critical.axes[k];
                held.push(format!("{} = {}", a.path, with_unit(v, &a.unit)));
            }
        }
        let doc_range = summary
            .document
            .as_ref()
            .and_then(|d| d.get("sweep"))
            .and_then(|s| s.get(block as usize))
            .and_then(|b| b.get("critical_speed"))
            .and_then(|c| c.get("speed_kmh"))
            .and_then(Value::as_array)
            .and_then(|a| Some((a.first()?.as_f64()?, a.get(1)?.as_f64()?)));
        let found = rows.iter().filter_map(|r| r.speed_kmh);
        let range = doc_range.unwrap_or_else(|| padded_range(found, true));
        let name = summary.study_name();
        let road = summary.document.as_ref().map_or_else(String::new, |d| {
            let swept: BTreeMap<String, String> = axes
                .iter()
                .map(|&k| (critical.axes[k].path.clone(), "swept".to_owned()))
                .collect();
            road_description(d, &swept)
        });
        let mut t1 =
            format!("{name}: critical speed per wheel, the lowest speed with loss of contact");
        if !held.is_empty() {
            t1.push_str(&format!(" ({})", held.join(", ")));
        }
        let t2 = format!(
            "{road}; speed searched from {} to {} km/h; no point: no loss of contact in the range",
            short(range.0),
            short(range.1)
        );
        Self {
            title: vec![t1, t2],
            axes,
            critical,
            rows,
            range,
        }
    }
}

impl Figure for CriticalView<'_> {
    fn size(&self) -> (u32, u32) {
        (1200, 30 + 26 * self.title.len() as u32 + 2 * 400)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let body = with_title(root, &self.title)?;
        let panels = body.split_evenly((2, 2));
        // x: the first axis of the block, or nothing (one combination) drawn at 0.
        let ax0 = self.axes.first().map(|&k| (k, &self.critical.axes[k]));
        let ax1 = self.axes.get(1).map(|&k| (k, &self.critical.axes[k]));
        let x_of = |r: &CriticalRow| ax0.map_or(Some(0.0), |(k, _)| r.axes[k]);
        let (x0, x1) = match ax0 {
            Some(_) => padded_range(self.rows.iter().filter_map(|r| x_of(r)), false),
            None => (-1.0, 1.0),
        };
        let (y0, y1) = with_headroom(self.range);
        let groups: Vec<Option<f64>> = match ax1 {
            Some((k, _)) => distinct(self.rows.iter().filter_map(|r| r.axes[k]))
                .into_iter()
                .map(Some)
                .collect(),
            None => vec![None],
        };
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
                .build_cartesian_2d(x0..x1, y0..y1)?;
            let x_desc = ax0.map_or_else(
                || "(one combination)".to_owned(),
                |(_, a)| axis_label(&a.path, &a.unit),
            );
            chart
                .configure_mesh()
                .x_desc(x_desc)
                .y_desc(format!("critical speed, wheel {} [km/h]", j + 1))
                .label_style(text_font(14))
                .axis_desc_style(text_font(15))
                .light_line_style(RGBColor(238, 238, 238))
                .draw()?;
            for (g, value) in groups.iter().enumerate() {
                let mut pts: Vec<(f64, Option<f64>)> = self
                    .rows
                    .iter()
                    .filter(|r| r.wheel == j)
                    .filter(|r| match (ax1, value) {
                        (Some((k, _)), Some(v)) => r.axes[k] == Some(*v),
                        _ => true,
                    })
                    .filter_map(|r| Some((x_of(r)?, r.speed_kmh)))
                    .collect();
                pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                let c = colour(g);
                // Lines join neighbouring points only where both found a critical speed.
                let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
                for (x, y) in &pts {
                    match y {
                        Some(y) => runs.last_mut().expect("one run").push((*x, *y)),
                        None => runs.push(Vec::new()),
                    }
                }
                let found: Vec<(f64, f64)> = runs.iter().flatten().copied().collect();
                for run in runs.iter().filter(|r| r.len() > 1) {
                    chart.draw_series(LineSeries::new(run.clone(), c.stroke_width(2)))?;
                }
                let label = match (ax1, value) {
                    (Some((_, a)), Some(v)) => format!("{} = {}", a.path, with_unit(*v, &a.unit)),
                    _ => format!("wheel {} ({})", j + 1, WHEEL_NAMES[j]),
                };
                chart
                    .draw_series(found.iter().map(|&p| Circle::new(p, 4, c.filled())))?
                    .label(label)
                    .legend(move |(x, y)| {
                        EmptyElement::at((x, y))
                            + PathElement::new(vec![(0, 0), (20, 0)], c.stroke_width(2))
                            + Circle::new((10, 0), 4, c.filled())
                    });
            }
            draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        }
        Ok(())
    }
}

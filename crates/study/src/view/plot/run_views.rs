//! Figures of one run: the road reactions with the flights shaded, the body motion and the
//! suspension strokes.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;
use ridesweep_core::model::WHEEL_NAMES;

use super::DrawResult;
use super::*;
use crate::dataset::timeseries::{SeriesFile, SimulatedRun};

/// What the road-reaction plot needs of a run, from a simulation or from a file.
#[derive(Debug, Clone)]
pub struct ReactionView {
    /// Title lines.
    pub title: Vec<String>,
    /// Sample times [s].
    pub t_s: Vec<f64>,
    /// Road reaction per wheel [N].
    pub r_d_n: [Vec<f64>; 4],
    /// Flights per wheel (from the located events) [s].
    pub flights: [Vec<(f64, f64)>; 4],
    /// Static reaction per wheel [N].
    pub static_n: [f64; 4],
    /// `T_LC` per wheel [s].
    pub t_lc_s: [f64; 4],
    /// Simulated duration [s].
    pub t_max_s: f64,
    /// Wheels to draw, 0-based.
    pub wheels: Vec<usize>,
}

impl ReactionView {
    /// The view of a simulated run.
    pub fn of_run(run: &SimulatedRun, title: Vec<String>, wheels: &[usize]) -> Self {
        let ts = &run.series;
        Self {
            title,
            t_s: ts.t_s.clone(),
            r_d_n: std::array::from_fn(|j| ts.r_d_n.iter().map(|r| r[j]).collect()),
            flights: std::array::from_fn(|j| run.flights(j)),
            static_n: run.static_loads_n,
            t_lc_s: std::array::from_fn(|j| run.result.wheels[j].t_lc_s),
            t_max_s: run.spec.t_max_s,
            wheels: wheels.to_vec(),
        }
    }

    /// The view of a time-series file.
    pub fn of_file(file: &SeriesFile, title: Vec<String>, wheels: &[usize]) -> Self {
        Self {
            title,
            t_s: file.t_s.clone(),
            r_d_n: file.r_d_n.clone(),
            flights: std::array::from_fn(|j| file.flights(j)),
            static_n: file.run.static_loads_n,
            t_lc_s: file.run.t_lc_s,
            t_max_s: file.run.t_max_s,
            wheels: wheels.to_vec(),
        }
    }
}

impl Figure for ReactionView {
    fn size(&self) -> (u32, u32) {
        (
            1100,
            90 + 26 * self.title.len() as u32 + 250 * self.wheels.len().max(1) as u32,
        )
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let body = with_title(root, &self.title)?;
        let panels = body.split_evenly((self.wheels.len().max(1), 1));
        let kn = |v: f64| v / 1000.0;
        let (y0, y1) = with_headroom(padded_range(
            self.wheels
                .iter()
                .flat_map(|&j| self.r_d_n[j].iter().copied().map(kn))
                .chain(self.wheels.iter().map(|&j| kn(self.static_n[j]))),
            true,
        ));
        for (panel, &j) in panels.iter().zip(&self.wheels) {
            let flights = &self.flights[j];
            let caption = format!(
                "wheel {} ({}): T_LC = {} s in {} flight{}",
                j + 1,
                WHEEL_NAMES[j],
                short(self.t_lc_s[j]),
                flights.len(),
                if flights.len() == 1 { "" } else { "s" }
            );
            let mut chart = ChartBuilder::on(panel)
                .caption(caption, text_font(17))
                .margin(8)
                .margin_right(24)
                .x_label_area_size(42)
                .y_label_area_size(72)
                .build_cartesian_2d(0.0..self.t_max_s, y0..y1)?;
            chart
                .configure_mesh()
                .x_desc("time t [s]")
                .y_desc(format!("R_D{} [kN]", j + 1))
                .label_style(text_font(14))
                .axis_desc_style(text_font(15))
                .light_line_style(RGBColor(238, 238, 238))
                .draw()?;
            if !flights.is_empty() {
                chart
                    .draw_series(
                        flights
                            .iter()
                            .map(|&(a, b)| Rectangle::new([(a, y0), (b, y1)], FLIGHT.filled())),
                    )?
                    .label("flight: lift-off to touch-down (located events)")
                    .legend(|(x, y)| {
                        Rectangle::new([(x, y - 6), (x + 20, y + 6)], FLIGHT.filled())
                    });
            }
            let c = colour(j);
            let points: Vec<(f64, f64)> = decimate(&self.t_s, &self.r_d_n[j], MAX_LINE_POINTS)
                .into_iter()
                .map(|(t, r)| (t, kn(r)))
                .collect();
            thick_line!(chart, points, c.stroke_width(2))
                .label(format!("road reaction R_D{} ({})", j + 1, WHEEL_NAMES[j]))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                });
            let st = kn(self.static_n[j]);
            chart
                .draw_series(DashedLineSeries::new(
                    [(0.0, st), (self.t_max_s, st)],
                    8,
                    5,
                    BLACK.stroke_width(1),
                ))?
                .label(format!(
                    "static load {} kN",
                    short((st * 100.0).round() / 100.0)
                ))
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(1))
                });
            draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        }
        Ok(())
    }
}

/// Body bounce, pitch and roll of a run.
struct BodyView<'a> {
    title: Vec<String>,
    run: &'a SimulatedRun,
}

impl Figure for BodyView<'_> {
    fn size(&self) -> (u32, u32) {
        (1100, 60 + 26 * self.title.len() as u32 + 3 * 240)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let body = with_title(root, &self.title)?;
        let panels = body.split_evenly((3, 1));
        let ts = &self.run.series;
        let specs: [(usize, &str, &str, f64); 3] = [
            (0, "bounce z_B of the centre of mass", "z_B [mm]", 1000.0),
            (1, "pitch φ_B (front up positive)", "φ_B [mrad]", 1000.0),
            (2, "roll ψ_B (left up positive)", "ψ_B [mrad]", 1000.0),
        ];
        for (panel, (i, caption, y_desc, scale)) in panels.iter().zip(specs) {
            let y: Vec<f64> = ts.q.iter().map(|q| q[i] * scale).collect();
            let (y0, y1) = with_headroom(padded_range(y.iter().copied(), false));
            let mut chart = ChartBuilder::on(panel)
                .caption(caption, text_font(17))
                .margin(8)
                .margin_right(24)
                .x_label_area_size(42)
                .y_label_area_size(72)
                .build_cartesian_2d(0.0..self.run.spec.t_max_s, y0..y1)?;
            chart
                .configure_mesh()
                .x_desc("time t [s]")
                .y_desc(y_desc)
                .label_style(text_font(14))
                .axis_desc_style(text_font(15))
                .light_line_style(RGBColor(238, 238, 238))
                .draw()?;
            let c = colour(i + 4);
            let points = decimate(&ts.t_s, &y, MAX_LINE_POINTS);
            thick_line!(chart, points, c.stroke_width(2))
                .label(y_desc.split(' ').next().unwrap_or(y_desc).to_owned())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                });
            draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        }
        Ok(())
    }
}

/// Suspension strokes of the four wheels of a run.
struct StrokeView<'a> {
    title: Vec<String>,
    run: &'a SimulatedRun,
}

impl Figure for StrokeView<'_> {
    fn size(&self) -> (u32, u32) {
        (1100, 60 + 26 * self.title.len() as u32 + 420)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let body = with_title(root, &self.title)?;
        let ts = &self.run.series;
        let v = &self.run.spec.vehicle;
        let strokes: Vec<[f64; 4]> =
            ts.q.iter()
                .map(|q| ridesweep_core::model::strokes(v, q))
                .collect();
        let per_wheel: [Vec<f64>; 4] =
            std::array::from_fn(|j| strokes.iter().map(|s| s[j] * 1000.0).collect());
        let (y0, y1) = with_headroom(padded_range(per_wheel.iter().flatten().copied(), false));
        let mut chart = ChartBuilder::on(&body)
            .caption(
                "suspension strokes (axle relative to body, compression positive)",
                text_font(17),
            )
            .margin(8)
            .margin_right(24)
            .x_label_area_size(42)
            .y_label_area_size(72)
            .build_cartesian_2d(0.0..self.run.spec.t_max_s, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc("time t [s]")
            .y_desc("stroke [mm]")
            .label_style(text_font(14))
            .axis_desc_style(text_font(15))
            .light_line_style(RGBColor(238, 238, 238))
            .draw()?;
        // Right wheels dashed, so that both tracks show where a symmetric road makes them equal.
        for (j, y) in per_wheel.iter().enumerate() {
            let c = colour(j);
            let points = decimate(&ts.t_s, y, MAX_LINE_POINTS);
            let label = format!(
                "wheel {} ({}){}",
                j + 1,
                WHEEL_NAMES[j],
                if j % 2 == 1 { ", dashed" } else { "" }
            );
            if j % 2 == 0 {
                thick_line!(chart, points, c.stroke_width(2))
                    .label(label)
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                    });
            } else {
                thick_dashed_line!(chart, points, c.stroke_width(2))
                    .label(label)
                    .legend(move |(x, y)| {
                        EmptyElement::at((x, y))
                            + PathElement::new(vec![(0, 0), (8, 0)], c.stroke_width(2))
                            + PathElement::new(vec![(12, 0), (20, 0)], c.stroke_width(2))
                    });
            }
        }
        draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        Ok(())
    }
}

/// Writes the plots of one simulated run into `dir`: `reaction_forces`, `body` and `strokes`,
/// each as `.svg` and `.png`. `title` is the first title line (study and run), `road` the
/// second (road and speed); `wheels` are 0-based.
pub fn run_plots(
    dir: &Path,
    run: &SimulatedRun,
    title: &str,
    road: &str,
    wheels: &[usize],
) -> Result<Vec<PathBuf>, PlotError> {
    let lines = |what: &str| vec![format!("{title}: {what}"), road.to_owned()];
    let mut files = save(
        &ReactionView::of_run(run, lines("road reactions"), wheels),
        dir,
        "reaction_forces",
    )?;
    files.extend(save(
        &BodyView {
            title: lines("body motion"),
            run,
        },
        dir,
        "body",
    )?);
    files.extend(save(
        &StrokeView {
            title: lines("suspension strokes"),
            run,
        },
        dir,
        "strokes",
    )?);
    Ok(files)
}

/// Writes the road-reaction plot of a time-series file as `dir/stem.{svg,png}`.
pub fn reaction_plot(
    dir: &Path,
    stem: &str,
    view: &ReactionView,
) -> Result<Vec<PathBuf>, PlotError> {
    save(view, dir, stem)
}

//! Figures of one run: the road reactions with the flights shaded, the body motion and the
//! suspension strokes.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;
use ridesweep_core::model::WHEEL_NAMES;

use super::DrawResult;
use super::*;
use crate::dataset::timeseries::{SeriesFile, SimulatedRun};

/// Shortest excursion that sets the y-scales of the run figures by default [s]: a peak or dip
/// held for less time is a spike and is cut at the frame.
///
/// **Why:** where a road starts with a step in its slope (a sine from zero, a parabolic
/// pulse), the tyre damping turns the step into a road-reaction spike a few milliseconds wide
/// when each axle reaches the road start (59.5 kN for 5 ms at 0.5 s and 63.4 kN at 0.7 s on
/// paper-sine at 60 km/h, against 25.8 kN in the steady response). A rule of time ("from the
/// rear axle's road start plus a settling time") would also drop a single bump's whole
/// response; a rule of duration drops only the spikes, wherever they are.
pub const SPIKE_S: f64 = 0.01;

/// The stretch of a run its figures show.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunWindow {
    /// Time axis from `t0_s` to `t1_s` [s] (default: the whole run).
    pub t0_s: f64,
    /// End of the time axis [s].
    pub t1_s: f64,
    /// The y-scales are fitted to the samples at `t >= scale_from_s` [s] only, so that a start
    /// transient does not set them; what lies outside is cut at the frame.
    pub scale_from_s: f64,
    /// The y-scales are fitted to the levels held for at least `spike_s` [s] (the largest
    /// minimum and the smallest maximum over any stretch that long), so that spikes shorter
    /// than that do not set them; 0 fits them to every sample.
    pub spike_s: f64,
}

impl RunWindow {
    /// The whole run `[0, t_max]`, scaled from `scale_from_s`, every sample.
    pub fn whole(t_max_s: f64, scale_from_s: f64) -> Self {
        Self {
            t0_s: 0.0,
            t1_s: t_max_s,
            scale_from_s,
            spike_s: 0.0,
        }
    }

    /// Whether a sample at `t` sets the y-scale.
    fn scales(&self, t: f64) -> bool {
        t >= self.t0_s.max(self.scale_from_s) && t <= self.t1_s
    }

    /// The lowest and the highest value of `y` at the samples `t` that set the y-scale: over
    /// every sample, or (with `spike_s > 0`) the levels held for `spike_s` (see [`SPIKE_S`]).
    pub fn scaled(&self, t: &[f64], y: &[f64]) -> impl Iterator<Item = f64> + use<> {
        let (tt, yy): (Vec<f64>, Vec<f64>) = t
            .iter()
            .zip(y)
            .filter(|(t, y)| self.scales(**t) && y.is_finite())
            .map(|(t, y)| (*t, *y))
            .unzip();
        let held = |k: usize| -> Option<(f64, f64)> {
            // k + 1 samples span k sample steps; the largest minimum and the smallest maximum
            // over every stretch of k + 1 consecutive samples.
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for w in yy.windows(k + 1) {
                let (mn, mx) = w
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                        (a.min(*v), b.max(*v))
                    });
                hi = hi.max(mn);
                lo = lo.min(mx);
            }
            lo.is_finite().then_some((lo, hi))
        };
        let dt = match tt.as_slice() {
            [a, .., b] => (b - a) / (tt.len() - 1) as f64,
            _ => 0.0,
        };
        let k = if self.spike_s > 0.0 && dt > 0.0 {
            (self.spike_s / dt).round() as usize
        } else {
            0
        };
        let range = if k >= 1 && k < yy.len() {
            held(k)
        } else {
            held(0)
        };
        range.map(|(lo, hi)| [lo, hi]).into_iter().flatten()
    }
}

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
    /// Road height under each wheel at the sample times [m] (a simulated run only).
    pub road_m: Option<[Vec<f64>; 4]>,
    /// The stretch shown.
    pub window: RunWindow,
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
            road_m: Some(road_under_wheels(run)),
            window: RunWindow::whole(run.spec.t_max_s, 0.0),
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
            road_m: None,
            window: RunWindow::whole(file.run.t_max_s, 0.0),
        }
    }
}

impl ReactionView {
    /// The y range of the road-reaction panels [kN]: the scaled samples of the drawn wheels
    /// (see [`RunWindow::scaled`]) and their static loads, padded, with headroom.
    pub fn reaction_range_kn(&self) -> (f64, f64) {
        let kn = |v: f64| v / 1000.0;
        with_headroom(padded_range(
            self.wheels
                .iter()
                .flat_map(|&j| {
                    self.window
                        .scaled(&self.t_s, &self.r_d_n[j])
                        .map(kn)
                        .collect::<Vec<_>>()
                })
                .chain(self.wheels.iter().map(|&j| kn(self.static_n[j]))),
            true,
        ))
    }
}

/// The road height under each wheel of `run` at its sample times [m]: the track of the wheel
/// (left for 1 and 3) at `x = v t - d_j`, `d_j` the wheelbase for the rear wheels, as the
/// solver evaluates it (after the tyre envelope, when the study has one).
pub fn road_under_wheels(run: &SimulatedRun) -> [Vec<f64>; 4] {
    let road = run.spec.build_road();
    let v = run.spec.speed_kmh() / 3.6;
    let wheelbase = run.spec.vehicle.wheelbase_m();
    std::array::from_fn(|j| {
        let off = if j < 2 { 0.0 } else { wheelbase };
        run.series
            .t_s
            .iter()
            .map(|t| {
                road.track(j)
                    .eval(v * t - off, ridesweep_core::road::Side::After)
                    .0
            })
            .collect()
    })
}

/// Width of the legend band of the run figures [px].
const RUN_LEGEND_W: u32 = 250;
/// Height of the road panel [px].
const ROAD_PANEL_H: u32 = 210;

/// `(t, y)` of the samples inside the window, `y` cut to `[lo, hi]` (drawn at the frame).
fn windowed(t: &[f64], y: &[f64], w: &RunWindow, (lo, hi): (f64, f64)) -> Vec<(f64, f64)> {
    let (tt, yy): (Vec<f64>, Vec<f64>) = t
        .iter()
        .zip(y)
        .filter(|(t, _)| **t >= w.t0_s && **t <= w.t1_s)
        .map(|(t, y)| (*t, y.clamp(lo, hi)))
        .unzip();
    decimate(&tt, &yy, MAX_LINE_POINTS)
}

impl Figure for ReactionView {
    fn size(&self) -> (u32, u32) {
        let w = 1100 + RUN_LEGEND_W;
        let road = if self.road_m.is_some() {
            ROAD_PANEL_H
        } else {
            0
        };
        (
            w,
            title_height(&self.title, w) + road + 250 * self.wheels.len().max(1) as u32,
        )
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let body = with_title(root, &self.title)?;
        let (w, _) = body.dim_in_pixel();
        let (plots, band) = body.split_horizontally(w - RUN_LEGEND_W);
        let win = self.window;
        let plots = match &self.road_m {
            Some(road) => {
                let (top, rest) = plots.split_vertically(ROAD_PANEL_H);
                let mm: Vec<Vec<f64>> = road
                    .iter()
                    .map(|r| r.iter().map(|z| z * 1000.0).collect())
                    .collect();
                let y = padded_range(
                    self.wheels.iter().flat_map(|&j| {
                        // The road is the input, never a transient: every sample.
                        let all = RunWindow {
                            spike_s: 0.0,
                            ..win
                        };
                        all.scaled(&self.t_s, &mm[j]).collect::<Vec<_>>()
                    }),
                    true,
                );
                let axes = PanelAxes {
                    x: (win.t0_s, win.t1_s),
                    y,
                    x_desc: vec!["time t [s]".to_owned()],
                    y_desc: vec!["road height [mm]".to_owned(), "z_D [mm]".to_owned()],
                    x_cats: None,
                    y_cats: None,
                };
                let mut chart = panel_chart(&top, "road height under the wheels", &axes)?;
                for &j in &self.wheels {
                    let c = colour(j);
                    let pts = windowed(&self.t_s, &mm[j], &win, y);
                    if j % 2 == 0 {
                        thick_line!(chart, pts, c.stroke_width(2));
                    } else {
                        thick_dashed_line!(chart, pts, c.stroke_width(2));
                    }
                }
                rest
            }
            None => plots,
        };
        let panels = plots.split_evenly((self.wheels.len().max(1), 1));
        let kn = |v: f64| v / 1000.0;
        let y = self.reaction_range_kn();
        let (y0, y1) = y;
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
            let axes = PanelAxes {
                x: (win.t0_s, win.t1_s),
                y,
                x_desc: vec!["time t [s]".to_owned()],
                y_desc: vec![
                    format!("road reaction R_D{} [kN]", j + 1),
                    format!("R_D{} [kN]", j + 1),
                ],
                x_cats: None,
                y_cats: None,
            };
            let mut chart = panel_chart(panel, &caption, &axes)?;
            chart.draw_series(
                flights
                    .iter()
                    .filter(|(a, b)| *b >= win.t0_s && *a <= win.t1_s)
                    .map(|&(a, b)| {
                        Rectangle::new(
                            [(a.max(win.t0_s), y0), (b.min(win.t1_s), y1)],
                            FLIGHT.filled(),
                        )
                    }),
            )?;
            let c = colour(j);
            let r_kn: Vec<f64> = self.r_d_n[j].iter().map(|r| kn(*r)).collect();
            let points = windowed(&self.t_s, &r_kn, &win, y);
            thick_line!(chart, points, c.stroke_width(2));
            let st = kn(self.static_n[j]);
            chart.draw_series(DashedLineSeries::new(
                [(win.t0_s, st), (win.t1_s, st)],
                8,
                5,
                BLACK.stroke_width(1),
            ))?;
        }
        let mut entries: Vec<LegendEntry> = self
            .wheels
            .iter()
            .map(|&j| LegendEntry {
                colour: colour(j),
                shape: Shape::Circle,
                text: format!(
                    "wheel {} ({}): road reaction R_D{}, static load {} kN{}",
                    j + 1,
                    WHEEL_NAMES[j],
                    j + 1,
                    short((kn(self.static_n[j]) * 100.0).round() / 100.0),
                    if self.road_m.is_some() && j % 2 == 1 {
                        "; road dashed"
                    } else {
                        ""
                    }
                ),
            })
            .collect();
        entries.push(LegendEntry {
            colour: BLACK,
            shape: Shape::Circle,
            text: "static load (dashed)".to_owned(),
        });
        entries.push(LegendEntry {
            colour: FLIGHT,
            shape: Shape::Circle,
            text: "flight: lift-off to touch-down (located events), shaded".to_owned(),
        });
        let heading = match (win.scale_from_s > win.t0_s, win.spike_s > 0.0) {
            (true, _) => format!("y-scales from t = {} s", short(win.scale_from_s)),
            (false, true) => format!(
                "y-scales leave out spikes shorter than {} ms (cut at the frame)",
                short(win.spike_s * 1000.0)
            ),
            (false, false) => String::new(),
        };
        side_legend(&band, &heading, &entries)?;
        Ok(())
    }
}

/// Body bounce, pitch and roll of a run.
pub(crate) struct BodyView<'a> {
    pub(crate) title: Vec<String>,
    pub(crate) run: &'a SimulatedRun,
    pub(crate) window: RunWindow,
}

impl Figure for BodyView<'_> {
    fn size(&self) -> (u32, u32) {
        let w = 1100;
        (w, title_height(&self.title, w) + 3 * 250)
    }

    /// Three panels with the ticks and labels of the other figures (engineering notation,
    /// as many ticks as fit); each panel's caption and y label name its one curve, so it
    /// needs no legend.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let body = with_title(root, &self.title)?;
        let panels = body.split_evenly((3, 1));
        let ts = &self.run.series;
        let specs: [(usize, &str, [&str; 2], f64); 3] = [
            (
                0,
                "bounce z_B of the centre of mass",
                ["body bounce z_B [mm]", "z_B [mm]"],
                1000.0,
            ),
            (
                1,
                "pitch φ_B (front up positive)",
                ["body pitch φ_B [mrad]", "φ_B [mrad]"],
                1000.0,
            ),
            (
                2,
                "roll ψ_B (left up positive)",
                ["body roll ψ_B [mrad]", "ψ_B [mrad]"],
                1000.0,
            ),
        ];
        for (panel, (i, caption, y_desc, scale)) in panels.iter().zip(specs) {
            let y: Vec<f64> = ts.q.iter().map(|q| q[i] * scale).collect();
            let range = padded_range(
                self.window
                    .scaled(&ts.t_s, &y)
                    .collect::<Vec<_>>()
                    .into_iter(),
                false,
            );
            let axes = PanelAxes {
                x: (self.window.t0_s, self.window.t1_s),
                y: range,
                x_desc: vec!["time t [s]".to_owned()],
                y_desc: y_desc.iter().map(|d| (*d).to_owned()).collect(),
                x_cats: None,
                y_cats: None,
            };
            let mut chart = panel_chart(panel, caption, &axes)?;
            let c = colour(i + 4);
            let points = windowed(&ts.t_s, &y, &self.window, range);
            thick_line!(chart, points, c.stroke_width(2));
        }
        Ok(())
    }
}

/// Suspension strokes of the four wheels of a run.
pub(crate) struct StrokeView<'a> {
    pub(crate) title: Vec<String>,
    pub(crate) run: &'a SimulatedRun,
    pub(crate) window: RunWindow,
}

impl StrokeView<'_> {
    /// The legend: one entry per wheel, right wheels dashed.
    fn entries() -> Vec<LegendEntry> {
        (0..4)
            .map(|j| LegendEntry {
                colour: colour(j),
                shape: Shape::Circle,
                text: format!(
                    "wheel {} ({}){}",
                    j + 1,
                    WHEEL_NAMES[j],
                    if j % 2 == 1 { ", dashed" } else { "" }
                ),
            })
            .collect()
    }
}

impl Figure for StrokeView<'_> {
    fn size(&self) -> (u32, u32) {
        let w = 1100 + RUN_LEGEND_W;
        (w, title_height(&self.title, w) + 460)
    }

    /// One panel with the ticks of the other figures and the legend in a band beside it.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let body = with_title(root, &self.title)?;
        let (w, _) = body.dim_in_pixel();
        let (plot, band) = body.split_horizontally(w - RUN_LEGEND_W);
        let ts = &self.run.series;
        let v = &self.run.spec.vehicle;
        let strokes: Vec<[f64; 4]> =
            ts.q.iter()
                .map(|q| ridesweep_core::model::strokes(v, q))
                .collect();
        let per_wheel: [Vec<f64>; 4] =
            std::array::from_fn(|j| strokes.iter().map(|s| s[j] * 1000.0).collect());
        let range = padded_range(
            per_wheel
                .iter()
                .flat_map(|y| self.window.scaled(&ts.t_s, y).collect::<Vec<_>>()),
            false,
        );
        let axes = PanelAxes {
            x: (self.window.t0_s, self.window.t1_s),
            y: range,
            x_desc: vec!["time t [s]".to_owned()],
            y_desc: vec![
                "suspension stroke [mm]".to_owned(),
                "stroke [mm]".to_owned(),
            ],
            x_cats: None,
            y_cats: None,
        };
        let mut chart = panel_chart(
            &plot,
            "suspension strokes (axle relative to body, compression positive)",
            &axes,
        )?;
        // Right wheels dashed, so that both tracks show where a symmetric road makes them equal.
        for (j, y) in per_wheel.iter().enumerate() {
            let c = colour(j);
            let points = windowed(&ts.t_s, y, &self.window, range);
            if j % 2 == 0 {
                thick_line!(chart, points, c.stroke_width(2));
            } else {
                thick_dashed_line!(chart, points, c.stroke_width(2));
            }
        }
        side_legend(&band, "", &Self::entries())?;
        Ok(())
    }
}

/// Writes the plots of one simulated run into `dir`: `reaction_forces`, `body` and `strokes`,
/// each as `.svg` and `.png`. `title` is the first title line (study and run), `road` the
/// second (road and speed); `wheels` are 0-based; `window` the stretch shown and scaled.
pub fn run_plots(
    dir: &Path,
    run: &SimulatedRun,
    title: &str,
    road: &str,
    wheels: &[usize],
    window: RunWindow,
) -> Result<Vec<PathBuf>, PlotError> {
    let lines = |what: &str| vec![format!("{title}: {what}"), road.to_owned()];
    let mut reaction = ReactionView::of_run(run, lines("road height and road reactions"), wheels);
    reaction.window = window;
    let mut files = save(&reaction, dir, "reaction_forces")?;
    files.extend(save(
        &BodyView {
            title: lines("body motion"),
            run,
            window,
        },
        dir,
        "body",
    )?);
    files.extend(save(
        &StrokeView {
            title: lines("suspension strokes"),
            run,
            window,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Study;
    use crate::timeseries::{DEFAULT_SAMPLE_DT_S, simulate};

    /// paper-sine at 60 km/h: the road starts with a step in its slope at 0.5 s, which gives
    /// a road-reaction spike of about 60 kN a few milliseconds wide at each axle's road start.
    const SINE_60: &str = r#"{"name": "paper-sine", "vehicle": {"preset": "gaz66"},
      "road": {"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.5},
      "speed_kmh": 60, "t_max_s": 5.0}"#;

    #[test]
    fn the_default_scale_leaves_out_the_road_start_spike() {
        let study = Study::from_json_str(SINE_60, Path::new("sine.json")).expect("study");
        let run = simulate(&study.run(0).expect("run"), DEFAULT_SAMPLE_DT_S).expect("run");
        let mut view = ReactionView::of_run(&run, vec!["t".into()], &[0, 2]);
        // The spike and the steady response, computed here from the samples directly.
        let (t, r1) = (&view.t_s, &view.r_d_n[0]);
        let peak = |a: f64, b: f64, r: &[f64]| {
            t.iter()
                .zip(r)
                .filter(|(t, _)| **t >= a && **t < b)
                .map(|(_, r)| *r)
                .fold(f64::NEG_INFINITY, f64::max)
        };
        let spike = peak(0.45, 0.55, r1).max(peak(0.65, 0.75, &view.r_d_n[2]));
        let steady = peak(1.0, 5.0, r1).max(peak(1.0, 5.0, &view.r_d_n[2]));
        assert!(spike > 2.0 * steady, "spike {spike} N, steady {steady} N");
        // The old default (every sample from 0.05 s on) lets the spike set the scale.
        view.window = RunWindow::whole(5.0, 0.05);
        let old = view.reaction_range_kn().1;
        assert!(old > spike / 1000.0, "{old} kN");
        // The new default: the top of the frame is the steady peak plus padding and the
        // legend's headroom (1.05 * 1.2), well under the spike.
        view.window.scale_from_s = 0.0;
        view.window.spike_s = SPIKE_S;
        let (lo, hi) = view.reaction_range_kn();
        let want = steady / 1000.0 * (1.05 * 1.2 + 0.05 * 0.2);
        assert!(
            (hi - want).abs() < 0.03 * want,
            "top {hi} kN, steady peak {steady} N -> {want} kN"
        );
        assert!(lo <= 0.0, "flights reach zero: {lo}");
    }

    #[test]
    fn spikes_shorter_than_the_rule_do_not_set_the_scale() {
        let t: Vec<f64> = (0..=2000).map(|i| f64::from(i) * 0.001).collect();
        let mut y: Vec<f64> = t.iter().map(|t| (6.0 * t).sin()).collect();
        for v in &mut y[500..505] {
            *v = 10.0; // 5 ms spike
        }
        for v in &mut y[1500..1530] {
            *v = -3.0; // 30 ms dip: held, kept
        }
        let w = RunWindow {
            spike_s: SPIKE_S,
            ..RunWindow::whole(2.0, 0.0)
        };
        let r: Vec<f64> = w.scaled(&t, &y).collect();
        assert!((r[0] + 3.0).abs() < 1e-12, "{r:?}");
        assert!((r[1] - 1.0).abs() < 1e-3, "{r:?}");
        let all: Vec<f64> = RunWindow::whole(2.0, 0.0).scaled(&t, &y).collect();
        assert_eq!(all, vec![-3.0, 10.0]);
    }
}

//! Plots of one run and of a sweep, drawn with plotters and written as SVG and PNG.
//!
//! One run ([`run_plots`]): the road reactions `R_Dj(t)` of chosen wheels with every flight
//! (located lift-off to located touch-down) shaded, the body's bounce, pitch and roll, and the
//! suspension strokes. A sweep ([`sweep_plots`], from the summary dataset): `T_LC` per wheel
//! against the first swept axis with one curve per value of the second, and a heat map of
//! `T_LC` over the first two axes. Every axis is labelled with its unit, wheels are named
//! (front-left ...), and titles say the study, the road and the speed.
//!
//! Text is rendered with the DejaVu Sans font compiled into the program (the `dejavu` crate,
//! through plotters' `ab_glyph` feature), so PNGs look the same on a machine without fonts.
//! Every file is written under a temporary name and renamed.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Once;

use arrow_array::cast::AsArray;
use arrow_array::types::{Float64Type, UInt32Type, UInt64Type};
use arrow_array::{Array, RecordBatch};
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::FontStyle;
use ridesweep_core::model::WHEEL_NAMES;
use serde_json::Value;
use thiserror::Error;

use crate::dataset::output::{OutputError, list_summary, read_summary, write_atomic};
use crate::dataset::timeseries::{SeriesFile, SimulatedRun};

pub use crate::dataset::PLOTS_DIR;
/// Most points drawn per line; longer series are reduced to the minimum and maximum of each
/// of this many buckets, which keeps every peak.
const MAX_LINE_POINTS: usize = 4000;
/// Most distinct values of the second axis drawn as separate curves.
const MAX_CURVES: usize = 12;

/// Why a plot could not be drawn or written.
#[derive(Debug, Error)]
pub enum PlotError {
    /// plotters failed to draw.
    #[error("drawing {}: {message}", .path.display())]
    Draw {
        /// The plot file.
        path: PathBuf,
        /// What plotters said.
        message: String,
    },
    /// The PNG encoder failed.
    #[error("encoding {}: {message}", .path.display())]
    Png {
        /// The plot file.
        path: PathBuf,
        /// What the encoder said.
        message: String,
    },
    /// A directory without summary (or critical-speed) parts.
    #[error("{}: no summary parts; run `ridesweep run STUDY --out {}` first", .dir.display(), .dir.display())]
    NoSummary {
        /// The output directory.
        dir: PathBuf,
    },
    /// The summary lacks a column this needs.
    #[error("{}: the summary has no column `{column}`; is it a ridesweep result?", .dir.display())]
    MissingColumn {
        /// The output directory.
        dir: PathBuf,
        /// The column.
        column: String,
    },
    /// Reading or writing a file failed.
    #[error(transparent)]
    Output(#[from] OutputError),
}

pub(crate) type DrawResult = Result<(), Box<dyn std::error::Error + Send + Sync>>;

/// The legend of a panel: the series labels in a light box at `position`.
pub(crate) fn draw_legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(160, 160, 160))
        .label_font(text_font(13))
        .draw()?;
    Ok(())
}

/// A figure that can draw itself on any plotters backend.
pub(crate) trait Figure {
    /// Size in pixels.
    fn size(&self) -> (u32, u32);
    /// Draws on `root` (already filled white).
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static;
}

/// Registers the bundled font as plotters' `sans-serif`, once per process.
fn register_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // Both are valid TrueType files shipped by the dejavu crate.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
        let _ = plotters::style::register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold());
    });
}

/// Writes `fig` as `dir/stem.svg` and `dir/stem.png`; returns both paths.
pub(crate) fn save(fig: &impl Figure, dir: &Path, stem: &str) -> Result<Vec<PathBuf>, PlotError> {
    register_fonts();
    std::fs::create_dir_all(dir).map_err(OutputError::io(dir))?;
    let (w, h) = fig.size();
    let svg_path = dir.join(format!("{stem}.svg"));
    let png_path = dir.join(format!("{stem}.png"));
    let draw_err = |path: &Path| {
        let path = path.to_owned();
        move |e: Box<dyn std::error::Error + Send + Sync>| PlotError::Draw {
            path,
            message: e.to_string(),
        }
    };

    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        let r: DrawResult = (|| {
            root.fill(&WHITE)?;
            fig.draw(&root)?;
            root.present()?;
            Ok(())
        })();
        r.map_err(draw_err(&svg_path))?;
    }
    write_atomic(&svg_path, svg.as_bytes())?;

    let mut rgb = vec![255u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        let r: DrawResult = (|| {
            root.fill(&WHITE)?;
            fig.draw(&root)?;
            root.present()?;
            Ok(())
        })();
        r.map_err(draw_err(&png_path))?;
    }
    let png_err = |e: png::EncodingError| PlotError::Png {
        path: png_path.clone(),
        message: e.to_string(),
    };
    let mut bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut bytes, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::Best);
        let mut writer = enc.write_header().map_err(png_err)?;
        writer.write_image_data(&rgb).map_err(png_err)?;
        writer.finish().map_err(png_err)?;
    }
    write_atomic(&png_path, &bytes)?;
    Ok(vec![svg_path, png_path])
}

// ---------------------------------------------------------------------------------------------
// Colours, numbers and labels

/// Colours of the four wheels and of curves (Tableau 10).
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];
/// Fill of flight intervals.
const FLIGHT: RGBColor = RGBColor(255, 205, 150);
/// Colour of cells without loss of contact in heat maps.
const NO_FLIGHT: RGBColor = RGBColor(225, 225, 225);

pub(crate) fn colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// A number for a label: rounded to 6 decimals, shortest form (`0.065`, `7`, `60`).
pub fn short(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    let r = (x * 1e6).round() / 1e6;
    if r == 0.0 && x != 0.0 {
        return format!("{x:.3e}");
    }
    format!("{r}")
}

/// `speed [km/h]`, `road.amplitude_m [m]`: an axis path with its unit.
pub fn axis_label(path: &str, unit: &str) -> String {
    let name = if path == "speed_kmh" || path == "speed_m_s" {
        "speed"
    } else {
        path
    };
    if unit.is_empty() {
        name.to_owned()
    } else {
        format!("{name} [{unit}]")
    }
}

/// `amplitude_m` -> (`amplitude`, `m`): a study key split into name and unit.
fn split_unit(key: &str) -> (String, &'static str) {
    const UNITS: [(&str, &str); 6] = [
        ("_m_s", "m/s"),
        ("_kmh", "km/h"),
        ("_hz", "Hz"),
        ("_rad", "rad"),
        ("_m", "m"),
        ("_s", "s"),
    ];
    for (suffix, unit) in UNITS {
        if let Some(name) = key.strip_suffix(suffix) {
            return (name.replace('_', " "), unit);
        }
    }
    (key.replace('_', " "), "")
}

fn describe_fields(
    obj: &serde_json::Map<String, Value>,
    values: &BTreeMap<String, String>,
    prefix: &str,
) -> Vec<String> {
    let mut parts = Vec::new();
    for (k, v) in obj {
        if k == "kind" || v.is_object() {
            continue;
        }
        let path = format!("{prefix}{k}");
        let (name, unit) = split_unit(k);
        let text = match values.get(&path) {
            Some(s) => s.clone(),
            None => match v {
                Value::Number(n) => n.as_f64().map_or_else(|| n.to_string(), short),
                Value::String(s) => s.clone(),
                other => other.to_string(),
            },
        };
        let unit = if unit.is_empty() || text == "swept" {
            String::new()
        } else {
            format!(" {unit}")
        };
        parts.push(format!("{name} {text}{unit}"));
    }
    parts
}

/// The road of a study document, e.g. `sine road: amplitude 0.065 m, wavelength 7 m, start
/// 0.5 s`, with the values in `values` (by axis path, `road.amplitude_m`) put in place of the
/// document's. Works from the document only, so that it describes any road kind.
pub fn road_description(document: &Value, values: &BTreeMap<String, String>) -> String {
    let Some(road) = document.get("road").and_then(Value::as_object) else {
        return "road".to_owned();
    };
    let kind = road.get("kind").and_then(Value::as_str).map_or_else(
        || "road".to_owned(),
        |k| format!("{} road", k.replace('_', " ")),
    );
    let mut parts = describe_fields(road, values, "road.");
    for side in ["left", "right"] {
        if let Some(track) = road.get(side).and_then(Value::as_object) {
            let fields = describe_fields(track, values, &format!("road.{side}."));
            if !fields.is_empty() {
                parts.push(format!("{side} track: {}", fields.join(", ")));
            }
        }
    }
    // Swept road values that the document does not spell out (e.g. a per-track override).
    for (path, text) in values {
        if let Some(rest) = path.strip_prefix("road.") {
            let (side, key) = match rest.split_once('.') {
                Some((s, k)) => (Some(s), k),
                None => (None, rest),
            };
            let present = match side {
                None => road.contains_key(key),
                Some(s) => road
                    .get(s)
                    .and_then(Value::as_object)
                    .is_some_and(|t| t.contains_key(key)),
            };
            if !present {
                let (name, unit) = split_unit(key);
                let unit = if text == "swept" || unit.is_empty() {
                    String::new()
                } else {
                    format!(" {unit}")
                };
                let side = side.map_or_else(String::new, |s| format!("{s} "));
                parts.push(format!("{side}{name} {text}{unit}"));
            }
        }
    }
    if parts.is_empty() {
        kind
    } else {
        format!("{kind}: {}", parts.join(", "))
    }
}

/// Reduces `(x, y)` to at most about `max` points, keeping each bucket's minimum and maximum.
fn decimate(x: &[f64], y: &[f64], max: usize) -> Vec<(f64, f64)> {
    let n = x.len().min(y.len());
    if n <= max {
        return x.iter().copied().zip(y.iter().copied()).take(n).collect();
    }
    let buckets = (max / 2).max(1);
    let size = n.div_ceil(buckets);
    let mut out = Vec::with_capacity(2 * buckets + 1);
    for start in (0..n).step_by(size) {
        let end = (start + size).min(n);
        let (mut lo, mut hi) = (start, start);
        for k in start..end {
            if y[k] < y[lo] {
                lo = k;
            }
            if y[k] > y[hi] {
                hi = k;
            }
        }
        let (a, b) = if lo <= hi { (lo, hi) } else { (hi, lo) };
        out.push((x[a], y[a]));
        if b != a {
            out.push((x[b], y[b]));
        }
    }
    out
}

/// `(lo, hi)` of the values with a margin of 5 % (and a unit span when they are all equal).
fn padded_range(values: impl Iterator<Item = f64>, include_zero: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if include_zero {
        lo = lo.min(0.0);
        hi = hi.max(0.0);
    }
    if !lo.is_finite() || !hi.is_finite() {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    if span <= f64::EPSILON * hi.abs().max(1.0) {
        let d = if hi == 0.0 { 1.0 } else { 0.1 * hi.abs() };
        return (lo - d, hi + d);
    }
    (lo - 0.05 * span, hi + 0.05 * span)
}

/// `(lo, hi)` with a fifth of the span added on top, where the legend goes.
fn with_headroom((lo, hi): (f64, f64)) -> (f64, f64) {
    (lo, hi + 0.2 * (hi - lo))
}

/// Splits a polyline where it turns back sharply (in pixels), and drops points that fall on
/// the pixel of the point before. plotters draws a thick polyline as one polygon whose inner
/// corners run far out at acute turns (a spike of `R_D` would grow a needle across the
/// plot); pieces that meet at those turns keep the line exact.
fn line_pieces<DB: DrawingBackend>(
    chart: &ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    points: &[(f64, f64)],
) -> Vec<Vec<(f64, f64)>> {
    let mut pieces: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    let mut last_px: Option<(i32, i32)> = None;
    let mut last_dir: Option<(f64, f64)> = None;
    for p in points {
        let q = chart.backend_coord(p);
        if let Some(l) = last_px {
            if q == l {
                continue;
            }
            let (dx, dy) = (f64::from(q.0 - l.0), f64::from(q.1 - l.1));
            let n = dx.hypot(dy);
            let dir = (dx / n, dy / n);
            if let Some(d) = last_dir
                && d.0 * dir.0 + d.1 * dir.1 < -0.5
            {
                let corner = *pieces
                    .last()
                    .and_then(|piece| piece.last())
                    .expect("a turn follows a point");
                pieces.push(vec![corner]);
            }
            last_dir = Some(dir);
        }
        pieces.last_mut().expect("one piece at least").push(*p);
        last_px = Some(q);
    }
    pieces
}

/// Draws a thick line in pieces (see [`line_pieces`]); the last piece carries the label.
macro_rules! thick_line {
    ($chart:expr, $points:expr, $style:expr) => {{
        let mut pieces = line_pieces(&$chart, &$points);
        let last = pieces.pop().unwrap_or_default();
        for piece in pieces {
            $chart.draw_series(LineSeries::new(piece, $style))?;
        }
        $chart.draw_series(LineSeries::new(last, $style))?
    }};
}

/// Like [`thick_line!`], dashed.
macro_rules! thick_dashed_line {
    ($chart:expr, $points:expr, $style:expr) => {{
        let mut pieces = line_pieces(&$chart, &$points);
        let last = pieces.pop().unwrap_or_default();
        for piece in pieces {
            $chart.draw_series(DashedLineSeries::new(piece, 7, 5, $style))?;
        }
        $chart.draw_series(DashedLineSeries::new(last, 7, 5, $style))?
    }};
}

pub(crate) fn title_font(size: u32) -> TextStyle<'static> {
    TextStyle::from(FontDesc::new(
        FontFamily::SansSerif,
        f64::from(size),
        FontStyle::Bold,
    ))
}

pub(crate) fn text_font(size: u32) -> TextStyle<'static> {
    TextStyle::from(FontDesc::new(
        FontFamily::SansSerif,
        f64::from(size),
        FontStyle::Normal,
    ))
}

/// Splits `root` into a title band of `lines` lines and the rest; draws the lines.
pub(crate) fn with_title<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    lines: &[String],
) -> Result<DrawingArea<DB, Shift>, Box<dyn std::error::Error + Send + Sync>>
where
    DB::ErrorType: 'static,
{
    let band = 14 + 26 * lines.len() as u32;
    let (top, rest) = root.split_vertically(band);
    for (i, line) in lines.iter().enumerate() {
        let style = if i == 0 {
            title_font(21)
        } else {
            text_font(16)
        };
        top.draw(&Text::new(line.clone(), (14, 10 + 26 * i as i32), style))?;
    }
    Ok(rest)
}

// ---------------------------------------------------------------------------------------------
// One run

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

// ---------------------------------------------------------------------------------------------
// The summary of a sweep

/// One row of the summary, as the plots and the report need it.
#[derive(Debug, Clone, PartialEq)]
pub struct SummaryRow {
    /// Run id.
    pub run_id: u64,
    /// Axis values, aligned with [`Summary::axes`].
    pub axes: Vec<Option<f64>>,
    /// `ok` or `failed: ...`.
    pub status: String,
    /// `T_LC` per wheel [s] (null for failed runs).
    pub t_lc_s: [Option<f64>; 4],
    /// Lift-offs per wheel.
    pub lift_offs: [Option<u32>; 4],
    /// Longest flight per wheel [s].
    pub longest_flight_s: [Option<f64>; 4],
    /// Peak road reaction per wheel [N].
    pub r_max_n: [Option<f64>; 4],
}

impl SummaryRow {
    /// The largest `T_LC` over the wheels [s].
    pub fn t_lc_max_s(&self) -> Option<f64> {
        self.t_lc_s.iter().flatten().copied().reduce(f64::max)
    }
}

/// A swept axis of a summary.
#[derive(Debug, Clone, PartialEq)]
pub struct SummaryAxis {
    /// Path, e.g. `speed_kmh`.
    pub path: String,
    /// Unit, e.g. `km/h`.
    pub unit: String,
}

/// The summary dataset of an output directory, read from its parts.
#[derive(Debug, Clone)]
pub struct Summary {
    /// The output directory.
    pub dir: PathBuf,
    /// Swept axes in column order.
    pub axes: Vec<SummaryAxis>,
    /// Rows by run id.
    pub rows: Vec<SummaryRow>,
    /// The study document from the parts' metadata.
    pub document: Option<Value>,
    /// The critical-speed table (`critical/`), if the study has `critical_speed` blocks.
    pub critical: Option<Critical>,
}

/// One row of the critical-speed table: one wheel of one combination of a block's axes.
#[derive(Debug, Clone, PartialEq)]
pub struct CriticalRow {
    /// Index of the `critical_speed` block in `sweep`.
    pub block: u32,
    /// Axis values, aligned with [`Critical::axes`] (null where the block does not set one).
    pub axes: Vec<Option<f64>>,
    /// Wheel, 0-based.
    pub wheel: usize,
    /// Lowest speed with a loss of contact [km/h]; `None` when none in the range.
    pub speed_kmh: Option<f64>,
    /// `ok`, or why the search failed.
    pub status: String,
}

/// The critical-speed table of an output directory, read from `critical/part-*.parquet`.
#[derive(Debug, Clone, Default)]
pub struct Critical {
    /// Axes of the blocks, the union over the parts in first-appearance order.
    pub axes: Vec<SummaryAxis>,
    /// Rows.
    pub rows: Vec<CriticalRow>,
    /// The study document from the parts' metadata.
    pub document: Option<Value>,
}

impl Critical {
    /// Reads `dir/critical/`; `None` when it holds no parts.
    pub fn read(dir: &Path) -> Result<Option<Critical>, PlotError> {
        let cdir = dir.join("critical");
        let entries = match std::fs::read_dir(&cdir) {
            Ok(e) => e,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(source) => return Err(OutputError::Io { path: cdir, source }.into()),
        };
        let mut parts: Vec<(u64, PathBuf)> = Vec::new();
        for entry in entries {
            let entry = entry.map_err(OutputError::io(&cdir))?;
            let name = entry.file_name().to_string_lossy().into_owned();
            if let Some(i) = crate::dataset::output::parse_part_name(&name) {
                parts.push((i, entry.path()));
            }
        }
        parts.sort();
        if parts.is_empty() {
            return Ok(None);
        }
        let mut out = Critical::default();
        let missing = |column: &str| PlotError::MissingColumn {
            dir: cdir.clone(),
            column: column.to_owned(),
        };
        for (_, path) in &parts {
            let perr = |source| OutputError::Parquet {
                path: path.clone(),
                source,
            };
            let file = std::fs::File::open(path).map_err(OutputError::io(path))?;
            let builder =
                parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file)
                    .map_err(perr)?;
            if out.document.is_none() {
                out.document = builder
                    .metadata()
                    .file_metadata()
                    .key_value_metadata()
                    .and_then(|kv| {
                        kv.iter()
                            .find(|e| e.key == crate::dataset::output::KEY_STUDY)
                    })
                    .and_then(|e| e.value.as_deref())
                    .and_then(|v| serde_json::from_str(v).ok());
            }
            for batch in builder.build().map_err(perr)? {
                let b = batch.map_err(|source| OutputError::Arrow {
                    path: path.clone(),
                    source,
                })?;
                let schema = b.schema();
                let names: Vec<&str> = schema.fields().iter().map(|f| f.name().as_str()).collect();
                let (Some(first), Some(wheel_at)) = (
                    names.iter().position(|n| *n == "combination_id"),
                    names.iter().position(|n| *n == "wheel"),
                ) else {
                    return Err(missing("combination_id` or `wheel"));
                };
                let mut cols: Vec<(usize, Vec<Option<f64>>)> = Vec::new();
                for f in &schema.fields()[first + 1..wheel_at] {
                    let k = match out.axes.iter().position(|a| &a.path == f.name()) {
                        Some(k) => k,
                        None => {
                            // The unit from the metadata, else from the key's suffix.
                            let unit = f
                                .metadata()
                                .get("unit")
                                .filter(|u| !u.is_empty())
                                .cloned()
                                .unwrap_or_else(|| {
                                    let key = f.name().rsplit('.').next().unwrap_or(f.name());
                                    split_unit(key).1.to_owned()
                                });
                            out.axes.push(SummaryAxis {
                                path: f.name().clone(),
                                unit,
                            });
                            out.axes.len() - 1
                        }
                    };
                    let a = b
                        .column_by_name(f.name())
                        .and_then(|c| c.as_primitive_opt::<Float64Type>())
                        .ok_or_else(|| missing(f.name()))?;
                    cols.push((
                        k,
                        (0..a.len())
                            .map(|i| a.is_valid(i).then(|| a.value(i)))
                            .collect(),
                    ));
                }
                let u32_col = |name: &str| {
                    b.column_by_name(name)
                        .and_then(|c| c.as_primitive_opt::<UInt32Type>())
                        .ok_or_else(|| missing(name))
                };
                let block = u32_col("block")?;
                let wheel = u32_col("wheel")?;
                let speed = b
                    .column_by_name("critical_speed_kmh")
                    .and_then(|c| c.as_primitive_opt::<Float64Type>())
                    .ok_or_else(|| missing("critical_speed_kmh"))?;
                let status = b
                    .column_by_name("status")
                    .and_then(|c| c.as_string_opt::<i32>())
                    .ok_or_else(|| missing("status"))?;
                for i in 0..b.num_rows() {
                    let mut axes = vec![None; out.axes.len()];
                    for (k, v) in &cols {
                        axes[*k] = v[i];
                    }
                    out.rows.push(CriticalRow {
                        block: block.value(i),
                        axes,
                        wheel: (wheel.value(i) as usize).clamp(1, 4) - 1,
                        speed_kmh: speed.is_valid(i).then(|| speed.value(i)),
                        status: status.value(i).to_owned(),
                    });
                }
            }
        }
        let n = out.axes.len();
        for r in &mut out.rows {
            r.axes.resize(n, None);
        }
        Ok(Some(out))
    }
}

impl Summary {
    /// Reads every committed part of `dir/summary/`, and `dir/critical/` when there is one.
    /// A study of critical-speed searches only has no summary parts; its summary is empty.
    pub fn read(dir: &Path) -> Result<Summary, PlotError> {
        let listing = list_summary(dir)?;
        let critical = Critical::read(dir)?;
        let document = match (listing.parts.first(), &critical) {
            (Some((_, first)), _) => crate::dataset::output::read_part(first)
                .ok()
                .and_then(|p| p.study_document),
            (None, Some(c)) => c.document.clone(),
            (None, None) => {
                return Err(PlotError::NoSummary {
                    dir: dir.to_owned(),
                });
            }
        };
        let batches = read_summary(dir)?;
        let mut out = Summary {
            dir: dir.to_owned(),
            axes: Vec::new(),
            rows: Vec::new(),
            document,
            critical,
        };
        if let Some(b) = batches.first() {
            let schema = b.schema();
            let names: Vec<&str> = schema.fields().iter().map(|f| f.name().as_str()).collect();
            let status_at = names.iter().position(|n| *n == "status").ok_or_else(|| {
                PlotError::MissingColumn {
                    dir: dir.to_owned(),
                    column: "status".into(),
                }
            })?;
            out.axes = schema.fields()[1..status_at]
                .iter()
                .map(|f| SummaryAxis {
                    path: f.name().clone(),
                    unit: f.metadata().get("unit").cloned().unwrap_or_default(),
                })
                .collect();
        }
        for b in &batches {
            out.read_batch(b)?;
        }
        out.rows.sort_by_key(|r| r.run_id);
        Ok(out)
    }

    fn read_batch(&mut self, b: &RecordBatch) -> Result<(), PlotError> {
        let missing = |c: &str| PlotError::MissingColumn {
            dir: self.dir.clone(),
            column: c.to_owned(),
        };
        let col = |name: &str| b.column_by_name(name).ok_or_else(|| missing(name));
        let f64s = |name: &str| -> Result<Vec<Option<f64>>, PlotError> {
            let c = col(name)?;
            let a = c
                .as_primitive_opt::<Float64Type>()
                .ok_or_else(|| missing(name))?;
            Ok((0..a.len())
                .map(|i| a.is_valid(i).then(|| a.value(i)))
                .collect())
        };
        let u32s = |name: &str| -> Result<Vec<Option<u32>>, PlotError> {
            let c = col(name)?;
            let a = c
                .as_primitive_opt::<UInt32Type>()
                .ok_or_else(|| missing(name))?;
            Ok((0..a.len())
                .map(|i| a.is_valid(i).then(|| a.value(i)))
                .collect())
        };
        let ids = col("run_id")?;
        let ids = ids
            .as_primitive_opt::<UInt64Type>()
            .ok_or_else(|| missing("run_id"))?;
        let status = col("status")?;
        let status = status
            .as_string_opt::<i32>()
            .ok_or_else(|| missing("status"))?;
        let axes: Vec<Vec<Option<f64>>> = self
            .axes
            .iter()
            .map(|a| f64s(&a.path))
            .collect::<Result<_, _>>()?;
        let per_wheel_f = |pattern: &str| -> Result<[Vec<Option<f64>>; 4], PlotError> {
            let v: Vec<Vec<Option<f64>>> = (1..=4)
                .map(|j| f64s(&pattern.replace("{j}", &j.to_string())))
                .collect::<Result<_, _>>()?;
            Ok(v.try_into().expect("four wheels"))
        };
        let t_lc = per_wheel_f("t_lc_{j}_s")?;
        let longest = per_wheel_f("longest_flight_{j}_s")?;
        let r_max = per_wheel_f("r_max_{j}_n")?;
        let lifts: Vec<Vec<Option<u32>>> = (1..=4)
            .map(|j| u32s(&format!("lift_offs_{j}")))
            .collect::<Result<_, _>>()?;
        for i in 0..b.num_rows() {
            self.rows.push(SummaryRow {
                run_id: ids.value(i),
                axes: axes.iter().map(|a| a[i]).collect(),
                status: status.value(i).to_owned(),
                t_lc_s: std::array::from_fn(|j| t_lc[j][i]),
                lift_offs: std::array::from_fn(|j| lifts[j][i]),
                longest_flight_s: std::array::from_fn(|j| longest[j][i]),
                r_max_n: std::array::from_fn(|j| r_max[j][i]),
            });
        }
        Ok(())
    }

    /// Study name from the document.
    pub fn study_name(&self) -> String {
        self.document
            .as_ref()
            .and_then(|d| d.get("name"))
            .and_then(Value::as_str)
            .unwrap_or("study")
            .to_owned()
    }

    /// The second title line of sweep plots: the road and the speed, swept values marked.
    pub fn road_and_speed(&self) -> String {
        let Some(doc) = &self.document else {
            return String::new();
        };
        let swept: BTreeMap<String, String> = self
            .axes
            .iter()
            .map(|a| (a.path.clone(), "swept".to_owned()))
            .collect();
        let road = road_description(doc, &swept);
        let speed_swept = self
            .axes
            .iter()
            .any(|a| a.path == "speed_kmh" || a.path == "speed_m_s");
        let speed = if speed_swept {
            let (lo, hi) = self.axis_extent("speed_kmh", "speed_m_s");
            format!("speed swept {lo} to {hi}")
        } else if let Some(k) = doc.get("speed_kmh").and_then(Value::as_f64) {
            format!("at {} km/h", short(k))
        } else if let Some(v) = doc.get("speed_m_s").and_then(Value::as_f64) {
            format!("at {} m/s ({} km/h)", short(v), short(v * 3.6))
        } else {
            String::new()
        };
        format!("{road}; {speed}")
    }

    fn axis_extent(&self, kmh: &str, m_s: &str) -> (String, String) {
        for (path, unit) in [(kmh, "km/h"), (m_s, "m/s")] {
            if let Some(k) = self.axes.iter().position(|a| a.path == path) {
                let vals = self.rows.iter().filter_map(|r| r.axes[k]);
                let (lo, hi) = vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                    (a.min(v), b.max(v))
                });
                return (short(lo), format!("{} {unit}", short(hi)));
            }
        }
        (String::new(), String::new())
    }

    /// Rows with `ok` status and `T_LC` for every wheel, restricted as the sweep plots do:
    /// axes beyond the first two that take few values are held at the value of the first
    /// such row. Returns the rows and a note saying what was held.
    fn plotted_rows(&self) -> (Vec<&SummaryRow>, String) {
        let mut rows: Vec<&SummaryRow> = self
            .rows
            .iter()
            .filter(|r| r.status == "ok" && r.t_lc_s.iter().all(Option::is_some))
            .filter(|r| r.axes.first().is_some_and(Option::is_some))
            .collect();
        let mut held = Vec::new();
        for k in 2..self.axes.len() {
            let distinct = distinct(rows.iter().filter_map(|r| r.axes[k]));
            if distinct.len() > 1
                && distinct.len() <= MAX_CURVES
                && let Some(v) = rows.iter().find_map(|r| r.axes[k])
            {
                rows.retain(|r| r.axes[k] == Some(v));
                held.push(format!(
                    "{} = {}",
                    self.axes[k].path,
                    with_unit(v, &self.axes[k].unit)
                ));
            }
        }
        let note = if held.is_empty() {
            String::new()
        } else {
            format!("runs with {}", held.join(", "))
        };
        (rows, note)
    }
}

fn with_unit(v: f64, unit: &str) -> String {
    if unit.is_empty() {
        short(v)
    } else {
        format!("{} {unit}", short(v))
    }
}

/// Distinct finite values, ascending.
fn distinct(values: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = values.filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// `T_LC` of the four wheels against the first axis, one curve per value of the second.
struct CurvesView<'a> {
    title: Vec<String>,
    summary: &'a Summary,
    rows: Vec<&'a SummaryRow>,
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

/// `T_LC` of the four wheels over the first two axes, as coloured cells (grid) or points.
struct HeatView<'a> {
    title: Vec<String>,
    summary: &'a Summary,
    rows: Vec<&'a SummaryRow>,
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

fn blocks_first(c: &Critical) -> u32 {
    c.rows.iter().map(|r| r.block).min().unwrap_or(0)
}

/// Critical speed of each wheel against the first axis of a `critical_speed` block, one curve
/// per value of its second axis (further axes held at their first value).
struct CriticalView<'a> {
    title: Vec<String>,
    /// Axes the block sets (indices into `critical.axes`).
    axes: Vec<usize>,
    critical: &'a Critical,
    rows: Vec<&'a CriticalRow>,
    /// Search range [km/h].
    range: (f64, f64),
}

impl<'a> CriticalView<'a> {
    fn new(summary: &Summary, critical: &'a Critical, block: u32) -> Self {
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

/// What [`sweep_plots`] wrote and what it skipped.
#[derive(Debug, Clone, Default)]
pub struct SweepPlots {
    /// Files written (SVG and PNG of each plot).
    pub files: Vec<PathBuf>,
    /// Plots not drawn, and why.
    pub skipped: Vec<String>,
}

/// Writes the sweep plots of `summary` into `summary.dir/plots/`: `t_lc_curves` (needs one
/// axis) and `t_lc_heatmap` (needs two), each as `.svg` and `.png`.
pub fn sweep_plots(summary: &Summary) -> Result<SweepPlots, PlotError> {
    let dir = summary.dir.join(PLOTS_DIR);
    let mut out = SweepPlots::default();
    let name = summary.study_name();
    let road = summary.road_and_speed();
    if summary.rows.is_empty() && summary.critical.is_some() {
        out.skipped.push(
            "T_LC curves and heat map: the study has no runs, only critical-speed searches".into(),
        );
    } else if summary.axes.is_empty() {
        out.skipped.push(
            "T_LC curves and heat map: the study sweeps no axis; `ridesweep simulate` plots its run"
                .into(),
        );
    } else {
        let (rows, held) = summary.plotted_rows();
        if rows.is_empty() {
            out.skipped
                .push("T_LC curves and heat map: no run finished with status ok".into());
        } else {
            let ax0 = &summary.axes[0];
            let mut t1 = format!(
                "{name}: total time of loss of contact T_LC per wheel vs {}",
                axis_label(&ax0.path, &ax0.unit)
            );
            if !held.is_empty() {
                t1.push_str(&format!(" ({held})"));
            }
            let title = vec![t1, road.clone()];
            out.files.extend(save(
                &CurvesView {
                    title,
                    summary,
                    rows: rows.clone(),
                },
                &dir,
                "t_lc_curves",
            )?);
            if summary.axes.len() >= 2 {
                let ax1 = &summary.axes[1];
                let mut t1 = format!(
                    "{name}: T_LC per wheel over {} and {}",
                    axis_label(&ax0.path, &ax0.unit),
                    axis_label(&ax1.path, &ax1.unit)
                );
                if !held.is_empty() {
                    t1.push_str(&format!(" ({held})"));
                }
                let rows: Vec<&SummaryRow> =
                    rows.into_iter().filter(|r| r.axes[1].is_some()).collect();
                if rows.is_empty() {
                    out.skipped
                        .push("T_LC heat map: no run sets both of the first two axes".into());
                } else {
                    out.files.extend(save(
                        &HeatView {
                            title: vec![t1, road],
                            summary,
                            rows,
                        },
                        &dir,
                        "t_lc_heatmap",
                    )?);
                }
            } else {
                out.skipped
                    .push("T_LC heat map: needs two swept axes, the study sweeps one".into());
            }
        }
    }
    match &summary.critical {
        Some(c) => {
            let mut blocks: Vec<u32> = c.rows.iter().map(|r| r.block).collect();
            blocks.sort_unstable();
            blocks.dedup();
            for b in blocks {
                let stem = if b == blocks_first(c) {
                    "critical_speed".to_owned()
                } else {
                    format!("critical_speed_block_{b}")
                };
                let view = CriticalView::new(summary, c, b);
                out.files.extend(save(&view, &dir, &stem)?);
            }
        }
        None => out
            .skipped
            .push("critical-speed curves: no `critical/` dataset in this directory".into()),
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn numbers_and_labels_read_well() {
        assert_eq!(short(0.065), "0.065");
        assert_eq!(short(7.0), "7");
        assert_eq!(short(60.000000001), "60");
        assert_eq!(axis_label("speed_kmh", "km/h"), "speed [km/h]");
        assert_eq!(axis_label("road.amplitude_m", "m"), "road.amplitude_m [m]");
    }

    #[test]
    fn road_description_uses_run_values_and_any_kind() {
        let doc = json!({"road": {"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0,
                                  "start_s": 0.5, "right": {"amplitude_m": 0.03}}});
        let mut values = BTreeMap::new();
        values.insert("road.amplitude_m".to_owned(), "0.05".to_owned());
        assert_eq!(
            road_description(&doc, &values),
            "sine road: amplitude 0.05 m, start 0.5 s, wavelength 7 m, right track: amplitude 0.03 m"
        );
        let doc = json!({"road": {"kind": "random_iso", "class": "C"}});
        assert_eq!(
            road_description(&doc, &BTreeMap::new()),
            "random iso road: class C"
        );
    }

    #[test]
    fn decimation_keeps_peaks() {
        let x: Vec<f64> = (0..10_000).map(f64::from).collect();
        let mut y = vec![0.0; 10_000];
        y[4321] = 5.0;
        let d = decimate(&x, &y, 100);
        assert!(d.len() <= 102);
        assert!(d.contains(&(4321.0, 5.0)));
    }
}

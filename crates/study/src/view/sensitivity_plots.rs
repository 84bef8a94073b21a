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

use std::fs::File;
use std::path::{Path, PathBuf};

use arrow_array::cast::AsArray;
use arrow_array::types::{Float64Type, UInt64Type};
use arrow_array::{Array, RecordBatch};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::dataset::SENSITIVITY_DIR;
use crate::output::OutputError;
use crate::plot::{
    DrawResult, Figure, PLOTS_DIR, PlotError, SweepPlots, colour, save, text_font, with_title,
};

/// Most outputs drawn in one figure (one panel each); the others are named as skipped.
pub const MAX_PANELS: usize = 8;

/// A table read whole (the sensitivity tables are small: outputs x parameters rows).
struct Table {
    batches: Vec<RecordBatch>,
}

impl Table {
    fn read(path: &Path) -> Result<Self, PlotError> {
        let file = File::open(path).map_err(OutputError::io(path))?;
        let bad = |e: &dyn std::fmt::Display| PlotError::Draw {
            path: path.to_owned(),
            message: format!("cannot read the table: {e}"),
        };
        let reader = ParquetRecordBatchReaderBuilder::try_new(file)
            .and_then(|b| b.build())
            .map_err(|e| bad(&e))?;
        let batches = reader.collect::<Result<Vec<_>, _>>().map_err(|e| bad(&e))?;
        Ok(Self { batches })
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
}

impl Figure for BarsView {
    fn size(&self) -> (u32, u32) {
        figure_size(self.panels.len())
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let rest = with_title(root, &self.title)?;
        let d = self.parameters.len();
        let k = self.series.len();
        for (area, panel) in grid(&rest, self.panels.len()).iter().zip(&self.panels) {
            let mut lo: f64 = 0.0;
            let mut hi: f64 = 0.0;
            for v in &panel.values {
                for s in 0..k {
                    let (x, e) = (v[2 * s], v[2 * s + 1]);
                    let e = if e.is_finite() { e } else { 0.0 };
                    if x.is_finite() {
                        lo = lo.min(x - e);
                        hi = hi.max(x + e);
                    }
                }
            }
            if k == 2 {
                hi = hi.max(1.0);
            }
            let pad = 0.06 * (hi - lo).max(1e-12);
            let (lo, hi) = (if lo < 0.0 { lo - pad } else { 0.0 }, hi + pad);
            let mut chart = ChartBuilder::on(area)
                .caption(&panel.output, text_font(17))
                .margin(8)
                .margin_right(20)
                .x_label_area_size(40)
                .y_label_area_size(64)
                .build_cartesian_2d(-0.6..(d as f64 - 0.4), lo..hi)?;
            let names: Vec<&str> = self.parameters.iter().map(|p| label(p)).collect();
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(d + 1)
                .x_label_formatter(&|x| {
                    let i = x.round();
                    if (x - i).abs() < 1e-6 && i >= 0.0 {
                        names
                            .get(i as usize)
                            .map_or(String::new(), |s| s.to_string())
                    } else {
                        String::new()
                    }
                })
                .y_desc(self.y_desc)
                .label_style(text_font(13))
                .axis_desc_style(text_font(15))
                .light_line_style(RGBColor(238, 238, 238))
                .draw()?;
            let width = 0.8 / k as f64;
            for s in 0..k {
                let c = colour(s);
                let x0 = |j: usize| j as f64 - 0.4 + width * s as f64 + 0.05 * width;
                let bars = panel.values.iter().enumerate().filter_map(|(j, v)| {
                    let y = v[2 * s];
                    y.is_finite().then(|| {
                        Rectangle::new([(x0(j), 0.0), (x0(j) + 0.9 * width, y)], c.filled())
                    })
                });
                chart
                    .draw_series(bars)?
                    .label(self.series[s])
                    .legend(move |(x, y)| {
                        Rectangle::new([(x, y - 6), (x + 18, y + 6)], c.filled())
                    });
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
                vec![(-0.6, 0.0), (d as f64 - 0.4, 0.0)],
                BLACK.stroke_width(1),
            )])?;
            if k > 1 {
                crate::plot::draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
            }
        }
        Ok(())
    }
}

/// One parameter's indices at increasing base rows: `(base rows, s1, st)`.
type ConvergenceCurve = Vec<(f64, f64, f64)>;

/// `S1` (solid) and `ST` (dashed) against base rows.
struct ConvergenceView {
    title: Vec<String>,
    /// Per output: its name and one curve per parameter.
    panels: Vec<(String, Vec<ConvergenceCurve>)>,
    parameters: Vec<String>,
}

impl Figure for ConvergenceView {
    fn size(&self) -> (u32, u32) {
        figure_size(self.panels.len())
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let rest = with_title(root, &self.title)?;
        for (area, (output, per)) in grid(&rest, self.panels.len()).iter().zip(&self.panels) {
            let points = per.iter().flatten();
            let nmax = points.clone().map(|p| p.0).fold(1.0, f64::max);
            let lo = points.clone().map(|p| p.1.min(p.2)).fold(0.0, f64::min);
            let hi = points.map(|p| p.1.max(p.2)).fold(1.0, f64::max);
            let mut chart = ChartBuilder::on(area)
                .caption(output, text_font(17))
                .margin(8)
                .margin_right(20)
                .x_label_area_size(40)
                .y_label_area_size(64)
                .build_cartesian_2d(0.0..nmax * 1.05, (lo - 0.03)..(hi + 0.03))?;
            chart
                .configure_mesh()
                .x_desc("base rows n")
                .y_desc("index")
                .label_style(text_font(13))
                .axis_desc_style(text_font(15))
                .light_line_style(RGBColor(238, 238, 238))
                .draw()?;
            for (j, pts) in per.iter().enumerate() {
                let c = colour(j);
                let s1: Vec<(f64, f64)> = pts.iter().map(|p| (p.0, p.1)).collect();
                let st: Vec<(f64, f64)> = pts.iter().map(|p| (p.0, p.2)).collect();
                chart
                    .draw_series(LineSeries::new(s1.clone(), c.stroke_width(2)))?
                    .label(label(&self.parameters[j]).to_owned())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                    });
                chart.draw_series(s1.iter().map(|&p| Circle::new(p, 3, c.filled())))?;
                chart.draw_series(DashedLineSeries::new(st.clone(), 6, 4, c.stroke_width(2)))?;
                chart.draw_series(st.iter().map(|&p| Circle::new(p, 3, c.stroke_width(1))))?;
            }
            crate::plot::draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        }
        Ok(())
    }
}

/// Morris `sigma` against `mu*`, labelled.
struct MorrisView {
    title: Vec<String>,
    panels: Vec<Panel>,
    parameters: Vec<String>,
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
            // values: [mu_star, mu_star_conf, sigma]
            let finite = |x: f64| if x.is_finite() { x } else { 0.0 };
            let xmax = panel
                .values
                .iter()
                .map(|v| finite(v[0]) + finite(v[1]))
                .fold(0.0, f64::max);
            let ymax = panel
                .values
                .iter()
                .map(|v| finite(v[2]))
                .fold(0.0, f64::max);
            let (xmax, ymax) = (xmax.max(1e-12) * 1.15, ymax.max(1e-12) * 1.15);
            let mut chart = ChartBuilder::on(area)
                .caption(&panel.output, text_font(17))
                .margin(8)
                .margin_right(20)
                .x_label_area_size(40)
                .y_label_area_size(72)
                .build_cartesian_2d(0.0..xmax, 0.0..ymax)?;
            chart
                .configure_mesh()
                .x_desc("mu* (mean |elementary effect|)")
                .y_desc("sigma")
                .x_label_formatter(&|x| format!("{x:.3}"))
                .y_label_formatter(&|y| format!("{y:.3}"))
                .label_style(text_font(13))
                .axis_desc_style(text_font(15))
                .light_line_style(RGBColor(238, 238, 238))
                .draw()?;
            let m = xmax.min(ymax);
            chart.draw_series(DashedLineSeries::new(
                vec![(0.0, 0.0), (m, m)],
                5,
                4,
                RGBColor(170, 170, 170).stroke_width(1),
            ))?;
            for (j, v) in panel.values.iter().enumerate() {
                let (x, e, y) = (finite(v[0]), finite(v[1]), finite(v[2]));
                let c = colour(j);
                chart.draw_series([PathElement::new(
                    vec![(x - e, y), (x + e, y)],
                    c.stroke_width(1),
                )])?;
                chart.draw_series([Circle::new((x, y), 4, c.filled())])?;
                chart.draw_series([EmptyElement::at((x, y))
                    + Text::new(
                        label(&self.parameters[j]).to_owned(),
                        (6, -16),
                        text_font(13),
                    )])?;
            }
        }
        Ok(())
    }
}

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
                "{what} of {} more output(s) ({}): in {SENSITIVITY_DIR}/; analyze them with --outputs",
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
                    "first order S1 and total order ST, bars: confidence half-widths (bootstrap)"
                        .into(),
                ],
                panels,
                parameters,
                series: vec!["S1 (first order)", "ST (total order)"],
                y_desc: "index",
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
                title: vec![
                    format!("{name}: Morris screening, sigma against mu*"),
                    "far right: influential; above the dashed line sigma = mu*: non-linear or interacting; bars: mu* half-widths".into(),
                ],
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
        };
        check_figure("centered", &centered);
    }
}

//! The figure test: every kind of sweep figure (curves, heat map, scatter) for small sine,
//! pulse, zip, LHS and ISO 8608 studies, rendered to a bitmap while every text box is
//! recorded; no two boxes may overlap, every box lies inside the image, and the PNG has text
//! pixels inside every box. The metric values are a smooth function of the axes: the test is
//! about layout, the numbers only need realistic ranges.

use std::path::{Path, PathBuf};

use serde_json::Value;

use super::text_boxes::TextBox;
use super::*;
use crate::Study;

fn summary_of(text: &str) -> Summary {
    let study = Study::from_json_str(text, Path::new("figure-test.json")).expect("a valid study");
    let axes: Vec<SummaryAxis> = study
        .axes()
        .iter()
        .zip(study.axis_units())
        .map(|(p, u)| SummaryAxis::numeric(p, u))
        .collect();
    let document: Value = serde_json::from_str(&study.document_json()).expect("json");
    let mut columns = Vec::new();
    for (stem, unit, words) in [
        ("t_lc", "s", "total time of loss of contact"),
        ("r_max", "N", "peak road reaction force"),
    ] {
        for j in 1..=4 {
            let suffix = if unit == "s" { "_s" } else { "_n" };
            columns.push(Column {
                name: format!("{stem}_{j}{suffix}"),
                unit: unit.to_owned(),
                description: format!("{words}, wheel {j} (x)"),
            });
        }
    }
    let rows = (0..study.run_count())
        .map(|i| {
            let spec = study.run(i).expect("a run");
            let s: f64 = spec
                .axis_values
                .iter()
                .flatten()
                .map(|v| v.abs().ln_1p())
                .sum();
            let t_lc: [f64; 4] =
                std::array::from_fn(|j| (0.2 * s + 0.1 * j as f64).sin().abs() * 1.7);
            let mut values: Vec<Option<f64>> = t_lc.iter().map(|v| Some(*v)).collect();
            values.extend((0..4).map(|j| Some(60_000.0 + 9_000.0 * (s + j as f64).cos())));
            SummaryRow {
                run_id: i,
                axes: spec.axis_values.clone(),
                status: "ok".to_owned(),
                t_lc_s: t_lc.map(Some),
                lift_offs: [Some(1); 4],
                longest_flight_s: t_lc.map(Some),
                r_max_n: [Some(70_000.0); 4],
                values,
            }
        })
        .collect();
    Summary {
        dir: PathBuf::from("figure-test"),
        axes,
        rows,
        document: Some(document),
        critical: None,
        columns,
        source: Source::Summary,
    }
}

/// Checks the boxes of a rendered figure; returns what is wrong.
pub(crate) fn problems(rgb: &[u8], (w, h): (u32, u32), boxes: &[TextBox]) -> Vec<String> {
    let mut out = Vec::new();
    for (i, a) in boxes.iter().enumerate() {
        if a.x0 < 0 || a.y0 < 0 || a.x1 > w as i32 || a.y1 > h as i32 {
            out.push(format!("`{}` leaves the image: {a:?}", a.text));
        }
        for b in &boxes[i + 1..] {
            let (dx, dy) = a.overlap(b);
            if dx > 1 && dy > 1 {
                out.push(format!(
                    "`{}` overlaps `{}` ({dx} x {dy} px)",
                    a.text, b.text
                ));
            }
        }
        let mut dark = 0;
        for y in a.y0.max(0)..a.y1.min(h as i32) {
            for x in a.x0.max(0)..a.x1.min(w as i32) {
                let k = 3 * (y as usize * w as usize + x as usize);
                let luma = (u32::from(rgb[k]) + u32::from(rgb[k + 1]) + u32::from(rgb[k + 2])) / 3;
                if luma < 140 {
                    dark += 1;
                }
            }
        }
        if dark == 0 {
            out.push(format!("no text pixels in the box of `{}`", a.text));
        }
    }
    out
}

fn check(name: &str, summary: &Summary, request: &PlotRequest, want: Kind) -> usize {
    let metric = resolve_metric(
        summary,
        request.metrics.first().map_or("t_lc", |m| m),
        request.wheel,
    )
    .expect("metric");
    let sel = Selection::new(summary, request, metric).expect("selection");
    assert_eq!(sel.kind, want, "{name}");
    let rendered = match sel.kind {
        Kind::Curves => {
            let f = CurvesFigure { sel: &sel };
            (render_rgb(&f), f.size())
        }
        Kind::Heat => {
            let f = HeatFigure { sel: &sel };
            (render_rgb(&f), f.size())
        }
        Kind::Scatter => {
            let f = ScatterFigure { sel: &sel };
            (render_rgb(&f), f.size())
        }
    };
    let ((rgb, boxes), size) = (rendered.0.expect("drawn"), rendered.1);
    assert!(boxes.len() > 12, "{name}: only {} texts", boxes.len());
    let p = problems(&rgb, size, &boxes);
    assert!(p.is_empty(), "{name}:\n{}", p.join("\n"));
    boxes.len()
}

const SINE: &str = r#"{"name": "sine", "vehicle": {"preset": "gaz66"},
  "road": {"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.5},
  "speed_kmh": 60, "t_max_s": 5.0,
  "sweep": [{"grid": {"speed_kmh": {"range": [40, 90, 5]},
                      "road.amplitude_m": [0.02, 0.04, 0.065, 0.08]}}]}"#;
const PULSE: &str = r#"{"name": "paper-pulse", "vehicle": {"preset": "gaz66"},
  "road": {"kind": "parabolic_pulse", "amplitude_m": 0.05, "wavelength_m": 0.6, "start_s": 0.5},
  "speed_kmh": 30, "t_max_s": 3.0,
  "sweep": [{"grid": {"speed_kmh": {"range": [5, 50, 5]}}}]}"#;
const ZIP: &str = r#"{"name": "vehicle-sweep", "vehicle": {"preset": "gaz66"},
  "road": {"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.5},
  "speed_kmh": 60, "t_max_s": 5.0,
  "sweep": [{"zip": {"vehicle.k_tf": [150000, 200000, 246000, 300000, 350000, 400000, 450000, 500000, 550000, 600000, 650000, 700000],
                     "vehicle.c_tf": [1000, 1250, 1500, 2000, 2100, 2200, 2300, 2400, 2500, 2600, 2700, 2800]},
             "grid": {"speed_kmh": {"range": [40, 90, 10]}}}]}"#;
const LHS: &str = r#"{"name": "lhs", "vehicle": {"preset": "gaz66"},
  "road": {"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.5},
  "speed_kmh": 60, "t_max_s": 5.0,
  "sweep": [{"sample": {"n": 60, "method": "lhs", "seed": 7,
     "ranges": {"speed_kmh": [20, 100], "road.amplitude_m": [0.02, 0.1], "vehicle.k_tf": [150000, 350000]}}}]}"#;
const ISO: &str = r#"{"name": "iso-class-c", "vehicle": {"preset": "gaz66"},
  "road": {"kind": "iso8608", "class": "C", "tracks": "correlated", "start_s": 0.2},
  "speed_kmh": 60, "t_max_s": 5.0,
  "sweep": [{"grid": {"road.seed": [1, 2, 3, 4, 5], "speed_kmh": [40, 60, 80]}}]}"#;

fn req(x: Option<&str>, by: Option<&str>, heatmap: bool) -> PlotRequest {
    PlotRequest {
        x: x.map(str::to_owned),
        by: by.map(str::to_owned),
        heatmap,
        ..PlotRequest::default()
    }
}

#[test]
fn no_text_box_overlaps_another_in_any_kind_of_figure() {
    let sine = summary_of(SINE);
    check("sine curves", &sine, &req(None, None, false), Kind::Curves);
    check("sine heat map", &sine, &req(None, None, true), Kind::Heat);
    let one_wheel = PlotRequest {
        metrics: vec!["r_max".into()],
        wheel: Some(2),
        ..req(None, None, false)
    };
    check("sine r_max wheel 2", &sine, &one_wheel, Kind::Curves);
    let pulse = summary_of(PULSE);
    check(
        "pulse curves",
        &pulse,
        &req(None, None, false),
        Kind::Curves,
    );
    let zip = summary_of(ZIP);
    check("zip curves", &zip, &req(None, None, false), Kind::Curves);
    // The zip's stiffness as x: the tick labels 150000 ... 700000 must not run together.
    check(
        "zip vs stiffness",
        &zip,
        &req(Some("vehicle.k_tf"), Some("speed_kmh"), false),
        Kind::Curves,
    );
    check(
        "zip heat map",
        &zip,
        &req(Some("vehicle.k_tf"), Some("speed_kmh"), true),
        Kind::Heat,
    );
    let lhs = summary_of(LHS);
    check("lhs scatter", &lhs, &req(None, None, false), Kind::Scatter);
    check(
        "lhs stiffness scatter",
        &lhs,
        &PlotRequest {
            metrics: vec!["r_max".into()],
            ..req(Some("vehicle.k_tf"), Some("road.amplitude_m"), false)
        },
        Kind::Scatter,
    );
    let iso = summary_of(ISO);
    check("iso curves", &iso, &req(None, None, false), Kind::Curves);
    check("iso heat map", &iso, &req(None, None, true), Kind::Heat);
}

#[test]
fn zip_axes_default_to_curves_per_zip_entry_and_unknown_names_list_what_exists() {
    let zip = summary_of(ZIP);
    let m = resolve_metric(&zip, "t_lc", None).unwrap();
    let sel = Selection::new(&zip, &PlotRequest::default(), m.clone()).unwrap();
    assert_eq!(zip.axes[sel.x].path, "speed_kmh");
    assert_eq!(
        sel.by.as_ref().unwrap().axes,
        vec![0, 1],
        "the zip, both axes"
    );
    assert_eq!(
        sel.group_label(150000.0),
        "front suspension stiffness = 150000 N/m, front suspension damping = 1000 N s/m"
    );
    let e = resolve_metric(&zip, "tlc", None).unwrap_err().to_string();
    assert!(
        e.contains("no metric `tlc`") && e.contains("t_lc, r_max"),
        "{e}"
    );
    let bad = req(Some("speed"), None, false);
    let e = Selection::new(&zip, &bad, m.clone())
        .unwrap_err()
        .to_string();
    assert!(e.contains("vehicle.k_tf, vehicle.c_tf, speed_kmh"), "{e}");
    let bad = req(Some("vehicle.k_tf"), Some("vehicle.c_tf"), false);
    assert!(
        Selection::new(&zip, &bad, m.clone()).is_err(),
        "zip axes move together"
    );
    let f = PlotRequest {
        filters: vec!["speed_kmh=55".into()],
        ..PlotRequest::default()
    };
    let e = Selection::new(&zip, &f, m).unwrap_err().to_string();
    assert!(e.contains("40, 50, 60, 70, 80, 90"), "{e}");
}

#[test]
fn a_heat_map_without_a_second_axis_and_a_text_filter_say_what_to_do() {
    let pulse = summary_of(PULSE);
    let m = resolve_metric(&pulse, "t_lc", None).unwrap();
    let e = Selection::new(&pulse, &req(None, None, true), m.clone())
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "figure-test: no second axis for a heat map over `speed_kmh`; the study sweeps only `speed_kmh`: plot curves without --heatmap, or sweep a second axis"
    );
    let f = PlotRequest {
        filters: vec!["speed_kmh=abc".into()],
        ..PlotRequest::default()
    };
    let e = Selection::new(&pulse, &f, m).unwrap_err().to_string();
    assert!(
        e.ends_with("no value of the filter `speed_kmh=abc`; `speed_kmh` takes numbers: give one of its values as a number, --filter speed_kmh=VALUE"),
        "{e}"
    );
}

/// Renders `fig` and asserts that its text boxes are apart, inside and drawn.
pub(crate) fn check_figure(name: &str, fig: &impl Figure) -> usize {
    let (rgb, boxes) = render_rgb(fig).expect("drawn");
    assert!(boxes.len() > 10, "{name}: only {} texts", boxes.len());
    let p = problems(&rgb, fig.size(), &boxes);
    assert!(p.is_empty(), "{name}:\n{}", p.join("\n"));
    boxes.len()
}

/// The critical-speed study of `studies/critical-speed.json` with speeds that are a smooth
/// function of the axes, and no loss of contact in the range for the lowest amplitude of
/// the rear wheels.
fn critical_of() -> Summary {
    const CRIT: &str = r#"{"name": "critical-speed", "vehicle": {"preset": "gaz66"},
      "road": {"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.5},
      "speed_kmh": 60, "t_max_s": 5.0,
      "sweep": [{"critical_speed": {"speed_kmh": [20, 100], "tolerance_kmh": 0.01, "scan_points": 33},
                 "grid": {"road.amplitude_m": [0.05, 0.065, 0.08], "road.wavelength_m": [5.0, 7.0, 9.0]}}]}"#;
    let mut s = summary_of(CRIT);
    let mut rows = Vec::new();
    for a in [0.05, 0.065, 0.08] {
        for l in [5.0, 7.0, 9.0] {
            for wheel in 0..4 {
                let v = 40.0 + 300.0 * (0.08 - a) + 4.0 * l + 2.5 * wheel as f64;
                rows.push(CriticalRow {
                    block: 0,
                    axes: vec![Some(a), Some(l)],
                    wheel,
                    speed_kmh: (!(a == 0.05 && wheel >= 2)).then_some(v),
                    status: "ok".to_owned(),
                });
            }
        }
    }
    s.critical = Some(Critical {
        axes: vec![
            SummaryAxis::numeric("road.amplitude_m", "m"),
            SummaryAxis::numeric("road.wavelength_m", "m"),
        ],
        rows,
        document: s.document.clone(),
    });
    s.rows.clear();
    s
}

#[test]
fn critical_speed_figures_read_like_the_others() {
    let s = critical_of();
    let c = critical_summaries(&s);
    assert_eq!(c.len(), 1);
    let c = &c[0];
    assert_eq!(c.rows.len(), 9, "one row per combination");
    // The lowest amplitude's rear wheels found none in the range: null, drawn as a gap.
    let r = c.rows.iter().find(|r| r.axes[0] == Some(0.05)).unwrap();
    assert_eq!(r.values[2], None);
    assert!((r.values[0].unwrap() - (40.0 + 300.0 * 0.03 + 20.0)).abs() < 1e-9);
    let crit = |heatmap| PlotRequest {
        metrics: vec!["critical_speed".into()],
        ..req(None, None, heatmap)
    };
    let curves = check("critical curves", c, &crit(false), Kind::Curves);
    let heat = check("critical heat map", c, &crit(true), Kind::Heat);
    assert!(curves > 20 && heat > 20);
    let m = resolve_metric(c, "critical_speed", Some(3)).unwrap();
    let sel = Selection::new(c, &PlotRequest::default(), m).unwrap();
    assert_eq!(
        sel.title,
        vec![
            "critical-speed: critical speed vs road amplitude, one curve per road wavelength"
                .to_owned(),
            "sine road: amplitude swept, start 0.5 s, wavelength swept; critical speed: the lowest with a loss of contact, searched from 20 to 100 km/h; no point: none in the range".to_owned()
        ]
    );
}

/// A text axis (`road.class`, Arrow Utf8) as categories: `--x`, `--by`, `--filter`.
fn text_axis_summary() -> Summary {
    let mut s = summary_of(ISO);
    // road.seed x speed_kmh; add the class as a third, text axis: C for seeds 1..3, D else.
    s.axes.push(SummaryAxis {
        path: "road.class".to_owned(),
        unit: String::new(),
        categories: vec!["C".to_owned(), "D".to_owned()],
    });
    for r in &mut s.rows {
        let seed = r.axes[0].unwrap();
        r.axes.push(Some(if seed <= 3.0 { 0.0 } else { 1.0 }));
    }
    s
}

#[test]
fn a_text_axis_is_drawn_as_categories() {
    let s = text_axis_summary();
    let m = resolve_metric(&s, "t_lc", Some(1)).unwrap();
    let by = req(Some("speed_kmh"), Some("road.class"), false);
    let sel = Selection::new(&s, &by, m.clone()).unwrap();
    assert_eq!(sel.group_label(1.0), "road class = D");
    check("iso by class", &s, &by, Kind::Curves);
    check(
        "iso vs class",
        &s,
        &req(Some("road.class"), Some("speed_kmh"), false),
        Kind::Curves,
    );
    check(
        "iso class heat map",
        &s,
        &req(Some("road.class"), Some("speed_kmh"), true),
        Kind::Heat,
    );
    let f = PlotRequest {
        filters: vec!["road.class=D".into()],
        ..req(Some("speed_kmh"), Some("road.seed"), false)
    };
    let sel = Selection::new(&s, &f, m.clone()).unwrap();
    let seeds = distinct(sel.rows.iter().filter_map(|r| r.axes[0]));
    assert_eq!(seeds, vec![4.0, 5.0], "class D: seeds 4 and 5");
    assert!(
        sel.title.iter().any(|t| t.contains("road class = D")),
        "{:?}",
        sel.title
    );
    let bad = PlotRequest {
        filters: vec!["road.class=E".into()],
        ..PlotRequest::default()
    };
    let e = Selection::new(&s, &bad, m).unwrap_err().to_string();
    assert!(e.contains("road.class=E") && e.contains("C, D"), "{e}");
}

/// Run 0 of the published sine road at 60 km/h for 2 s, sampled every millisecond.
fn sine_run_of_2_s() -> crate::timeseries::SimulatedRun {
    let study = Study::from_json_str(
        r#"{"name": "paper-sine", "vehicle": {"preset": "gaz66"},
            "road": {"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.5},
            "speed_kmh": 60, "t_max_s": 2.0}"#,
        Path::new("sine.json"),
    )
    .expect("study");
    crate::timeseries::simulate(&study.run(0).expect("run"), 0.001).expect("simulated")
}

#[test]
fn run_figures_have_no_overlapping_text() {
    let run = sine_run_of_2_s();
    let title = vec![
        "paper-sine, run 0: road height and road reactions".to_owned(),
        "sine road, amplitude 0.065 m, wavelength 7 m, start 0.5 s; at 60 km/h".to_owned(),
    ];
    let window = RunWindow {
        spike_s: SPIKE_S,
        ..RunWindow::whole(2.0, 0.0)
    };
    for wheels in [vec![0, 1, 2, 3], vec![0, 3]] {
        let mut v = ReactionView::of_run(&run, title.clone(), &wheels);
        v.window = window;
        check_figure("reaction forces", &v);
    }
    check_figure(
        "body",
        &BodyView {
            title: title.clone(),
            run: &run,
            window,
        },
    );
    check_figure(
        "strokes",
        &StrokeView {
            title,
            run: &run,
            window,
        },
    );
}

/// A sensitivity table as `--table sensitivity` reads it: text axes `parameter`, `output`.
fn sensitivity_of() -> Summary {
    let mut s = summary_of(SINE);
    let parameters = [
        "vehicle.k_tf",
        "vehicle.c_tf",
        "speed_kmh",
        "road.amplitude_m",
    ];
    let outputs = [
        "t_lc_1_s",
        "t_lc_3_s",
        "r_max_1_n",
        "dyn_load_rms_3_n",
        "body_accel_rms_m_per_s2",
    ];
    s.axes = vec![
        SummaryAxis {
            path: "parameter".into(),
            unit: String::new(),
            categories: parameters.iter().map(|p| (*p).to_owned()).collect(),
        },
        SummaryAxis {
            path: "output".into(),
            unit: String::new(),
            categories: outputs.iter().map(|p| (*p).to_owned()).collect(),
        },
    ];
    s.columns = vec![Column {
        name: "st".into(),
        unit: String::new(),
        description: "total-order Sobol' index ST".into(),
    }];
    s.rows = (0..20)
        .map(|i| SummaryRow {
            run_id: i as u64,
            axes: vec![Some((i % 4) as f64), Some((i / 4) as f64)],
            status: "ok".into(),
            t_lc_s: [None; 4],
            lift_offs: [None; 4],
            longest_flight_s: [None; 4],
            r_max_n: [None; 4],
            values: vec![Some(0.05 + 0.9 * ((i * 7 % 16) as f64 / 16.0))],
        })
        .collect();
    s.source = Source::Sensitivity;
    s
}

#[test]
fn sensitivity_tables_plot_over_parameter_and_output() {
    let s = sensitivity_of();
    let m = resolve_metric(&s, "st", None).unwrap();
    let sel = Selection::new(&s, &PlotRequest::default(), m).unwrap();
    assert_eq!(s.axes[sel.x].path, "parameter");
    assert_eq!(s.axes[sel.by.as_ref().unwrap().axes[0]].path, "output");
    let st = PlotRequest {
        metrics: vec!["st".into()],
        ..PlotRequest::default()
    };
    check("sensitivity curves", &s, &st, Kind::Curves);
    check(
        "sensitivity heat map",
        &s,
        &PlotRequest {
            heatmap: true,
            ..st.clone()
        },
        Kind::Heat,
    );
}

#[test]
fn audit_rows_are_points() {
    let mut s = summary_of(SINE);
    s.source = Source::Audit;
    s.rows.truncate(9);
    // Audit errors are a few 1e-7 s: the ticks must still differ.
    for (i, r) in s.rows.iter_mut().enumerate() {
        for v in &mut r.values {
            *v = Some((i as f64 - 4.0) * 1.3e-7);
        }
    }
    check("audit scatter", &s, &req(None, None, false), Kind::Scatter);
    let m = resolve_metric(&s, "t_lc", None).unwrap();
    let sel = Selection::new(&s, &req(None, None, false), m).unwrap();
    let (_, boxes) = render_rgb(&ScatterFigure { sel: &sel }).unwrap();
    let ticks: Vec<&str> = boxes.iter().map(|b| b.text.as_str()).collect();
    assert!(
        ticks.iter().any(|t| t.ends_with("e-7")) && ticks.iter().any(|t| t.starts_with('-')),
        "{ticks:?}"
    );
}

/// The texts of the figure of `request` on `summary`, checked for overlaps first.
fn texts_of(name: &str, summary: &Summary, request: &PlotRequest, want: Kind) -> Vec<String> {
    check(name, summary, request, want);
    let metric = resolve_metric(
        summary,
        request.metrics.first().map_or("t_lc", |m| m),
        request.wheel,
    )
    .expect("metric");
    let sel = Selection::new(summary, request, metric).expect("selection");
    let boxes = match sel.kind {
        Kind::Curves => render_rgb(&CurvesFigure { sel: &sel }),
        Kind::Heat => render_rgb(&HeatFigure { sel: &sel }),
        Kind::Scatter => render_rgb(&ScatterFigure { sel: &sel }),
    };
    boxes
        .expect("drawn")
        .1
        .into_iter()
        .map(|b| b.text)
        .collect()
}

#[test]
fn heat_map_cells_are_labelled_with_their_exact_values() {
    const GRID: &str = r#"{"name": "grid1", "vehicle": {"preset": "gaz66"},
      "road": {"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.5},
      "speed_kmh": 60, "t_max_s": 3.0,
      "sweep": [{"grid": {"road.amplitude_m": [0.04, 0.065], "speed_kmh": [45, 47.5, 50, 52.5, 55]}}]}"#;
    let s = summary_of(GRID);
    let t = texts_of("grid heat map", &s, &req(None, None, true), Kind::Heat);
    for want in ["0.04", "0.065", "45", "47.5", "50", "52.5", "55"] {
        assert!(t.iter().any(|x| x == want), "no label `{want}`: {t:?}");
    }
    for wrong in ["0.07", "48", "53"] {
        assert!(!t.iter().any(|x| x == wrong), "label `{wrong}`: {t:?}");
    }
}

/// [`sensitivity_of`] with `outputs` outputs and 7 parameters, every pair a row.
fn sensitivity_wide(outputs: usize) -> Summary {
    let mut s = sensitivity_of();
    s.axes[0].categories = [
        "speed_kmh",
        "m_b",
        "k_tf",
        "c_tf",
        "k_lf",
        "road.amplitude_m",
        "j_bx",
    ]
    .iter()
    .map(|p| (*p).to_owned())
    .collect();
    s.axes[1].categories = (0..outputs)
        .map(|o| match o % 3 {
            0 => format!("t_lc_{}_s", o / 3 + 1),
            1 => format!("r_max_{}_n", o / 3 + 1),
            _ => format!("dyn_load_rms_{}_n", o / 3 + 1),
        })
        .collect();
    let n = s.axes[0].categories.len();
    s.rows = (0..n * outputs)
        .map(|i| SummaryRow {
            run_id: i as u64,
            axes: vec![Some((i % n) as f64), Some((i / n) as f64)],
            status: "ok".into(),
            t_lc_s: [None; 4],
            lift_offs: [None; 4],
            longest_flight_s: [None; 4],
            r_max_n: [None; 4],
            values: vec![Some(0.05 + 0.9 * ((i * 7 % 16) as f64 / 16.0))],
        })
        .collect();
    s
}

#[test]
fn sensitivity_figures_label_every_category_and_draw_every_output() {
    let s = sensitivity_wide(13);
    let st = PlotRequest {
        metrics: vec!["st".into()],
        ..PlotRequest::default()
    };
    let heat = PlotRequest {
        heatmap: true,
        ..st.clone()
    };
    let t = texts_of("13 outputs heat map", &s, &heat, Kind::Heat);
    for c in s.axes.iter().flat_map(|a| &a.categories) {
        assert!(t.contains(c), "category `{c}` unlabelled: {t:?}");
    }
    let t = texts_of("13 outputs curves", &s, &st, Kind::Curves);
    for c in &s.axes[0].categories {
        assert!(t.contains(c), "parameter `{c}` unlabelled: {t:?}");
    }
    for c in &s.axes[1].categories {
        let entry = format!("output = {c}");
        assert!(t.contains(&entry), "no curve of `{c}`: {t:?}");
    }
    assert!(!t.iter().any(|x| x.contains("runs with output")), "{t:?}");
}

#[test]
fn a_sensitivity_subtitle_states_no_value_for_a_swept_axis() {
    // SINE sweeps speed and amplitude: no run of the analysis holds them at the base values.
    let s = sensitivity_of();
    let m = resolve_metric(&s, "st", None).unwrap();
    let sel = Selection::new(&s, &PlotRequest::default(), m).unwrap();
    let sub = sel.title[1..].join(" | ");
    assert!(!sub.contains("at 60 km/h"), "{sub}");
    assert!(!sub.contains("amplitude 0.065"), "{sub}");
    assert!(sub.contains("speed varies"), "{sub}");
}

/// [`summary_of`] `LHS` with every run moved to one of two positions of the plotted plane.
fn coincident_lhs() -> Summary {
    let mut s = summary_of(LHS);
    for (i, r) in s.rows.iter_mut().enumerate() {
        r.axes[0] = Some(if i % 2 == 0 { 50.0 } else { 70.0 });
        r.axes[1] = Some(if (i / 2) % 2 == 0 { 0.05 } else { 0.08 });
        // Wheel 1: the largest value at each position is its first run, so that drawing in
        // run order would cover it.
        r.values[0] = Some(if i < 4 { 2.0 } else { 0.0 });
    }
    s
}

#[test]
fn coincident_scatter_points_draw_the_largest_on_top_and_say_so() {
    let s = coincident_lhs();
    let m = resolve_metric(&s, "t_lc", None).unwrap();
    let sel = Selection::new(&s, &PlotRequest::default(), m).unwrap();
    assert_eq!(sel.kind, Kind::Scatter);
    assert!(
        sel.title.iter().any(|l| l
            == "60 runs share 4 positions in this plane; the largest value at each is drawn on top"),
        "{:?}",
        sel.title
    );
    let fig = ScatterFigure { sel: &sel };
    let pts = fig.points(0);
    for (x, y) in [(50.0, 0.05), (70.0, 0.05), (50.0, 0.08), (70.0, 0.08)] {
        let last = pts
            .iter()
            .rev()
            .find(|p| p.0 == x && p.1 == y)
            .expect("a point");
        assert_eq!(
            last.2, 2.0,
            "the run with T_LC > 0 is drawn last at {x}, {y}"
        );
    }
    check(
        "coincident scatter",
        &s,
        &PlotRequest::default(),
        Kind::Scatter,
    );
    // Apart, no note.
    let lhs = summary_of(LHS);
    let m = resolve_metric(&lhs, "t_lc", None).unwrap();
    let sel = Selection::new(&lhs, &PlotRequest::default(), m).unwrap();
    assert!(
        !sel.title.iter().any(|l| l.contains("share")),
        "{:?}",
        sel.title
    );
    assert!(
        sel.title
            .iter()
            .any(|l| l == "front suspension stiffness also varies across the runs"),
        "{:?}",
        sel.title
    );
}

#[test]
fn a_zip_axis_is_named_with_every_axis_in_titles_and_labels() {
    let mut zip = summary_of(ZIP);
    // Four entries, so that they are curves.
    zip.rows
        .retain(|r| r.axes[0].is_some_and(|k| k <= 300000.0));
    let m = resolve_metric(&zip, "t_lc", None).unwrap();
    let sel = Selection::new(&zip, &PlotRequest::default(), m.clone()).unwrap();
    assert_eq!(
        sel.title[0],
        "vehicle-sweep: total time of loss of contact per wheel vs speed, one curve per front suspension stiffness with front suspension damping"
    );
    let t = texts_of("zip curves", &zip, &PlotRequest::default(), Kind::Curves).join(" ");
    assert!(
        t.contains("one curve per front suspension stiffness with front suspension damping"),
        "{t}"
    );
    let heat = req(None, None, true);
    let sel = Selection::new(&zip, &heat, m).unwrap();
    assert!(
        sel.title[0]
            .ends_with("over speed and front suspension stiffness with front suspension damping"),
        "{:?}",
        sel.title
    );
    let t = texts_of("zip heat map", &zip, &heat, Kind::Heat);
    for want in [
        "front suspension stiffness [N/m] / front suspension damping [N s/m]",
        "150k / 1000",
        "300k / 2000",
    ] {
        assert!(t.iter().any(|x| x == want), "no `{want}`: {t:?}");
    }
}

#[test]
fn a_metric_null_in_every_run_is_refused_with_the_reason() {
    let mut s = summary_of(SINE);
    s.columns.push(Column {
        name: "wk_rms_seat_m_per_s2".into(),
        unit: "m/s^2".into(),
        description: "ISO 2631-1 Wk-weighted RMS vertical acceleration at the seat point".into(),
    });
    for r in &mut s.rows {
        r.values.push(None);
    }
    let request = PlotRequest {
        metrics: vec!["wk_rms_seat_m_per_s2".into()],
        ..PlotRequest::default()
    };
    let e = metric_plots(&s, &request).unwrap_err();
    assert!(matches!(e, PlotError::Unknown { .. }), "{e:?}");
    assert_eq!(
        e.to_string(),
        "figure-test: no value of the metric `wk_rms_seat_m_per_s2`; it is null in every run: the ride-comfort columns are computed only with a `ride` block in the study, and this study has none; metrics with values here: t_lc, r_max"
    );
    let e = resolve_metric(&s, "wk_rms", None).unwrap_err().to_string();
    assert!(
        e.ends_with("there are: t_lc, r_max; null in every run here: wk_rms_seat_m_per_s2"),
        "{e}"
    );
}

#[test]
fn a_study_of_critical_speed_searches_only_claims_no_fixed_speed() {
    let mut s = critical_of();
    s.source = Source::Summary;
    s.rows.clear();
    let road = s.road_and_speed();
    assert_eq!(
        road,
        "sine road: amplitude swept, start 0.5 s, wavelength swept; speed searched from 20 to 100 km/h (critical-speed searches only)"
    );
}

#[test]
fn a_centered_design_draws_each_parameter_through_the_centre() {
    const CENTERED: &str = r#"{"name": "centered", "vehicle": {"preset": "gaz66"},
      "road": {"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.5},
      "speed_kmh": 60, "t_max_s": 5.0,
      "sweep": [{"centered": {"center": {"speed_kmh": 60, "vehicle.k_tf": 246000,
                 "vehicle.c_tf": 1500, "vehicle.m_b": 2200}, "steps": 3, "step_fraction": 0.1}}]}"#;
    let s = summary_of(CENTERED);
    let view = centered_view(&s).expect("a centered design");
    let m = resolve_metric(&view, "t_lc", None).unwrap();
    let sel = Selection::new(&view, &PlotRequest::default(), m).unwrap();
    assert_eq!(sel.kind, Kind::Curves);
    assert_eq!(
        sel.title[0],
        "centered: total time of loss of contact per wheel vs change from the centre value, one curve per varied parameter"
    );
    assert!(
        sel.title
            .iter()
            .any(|l| l.starts_with("centered design: one parameter at a time")),
        "{:?}",
        sel.title
    );
    // Four parameters, each with 7 points, the centre (0 %) among them.
    for p in 0..4 {
        let xs: Vec<f64> = sel
            .rows
            .iter()
            .filter(|r| r.axes[1] == Some(p as f64))
            .filter_map(|r| r.axes[0])
            .collect();
        assert_eq!(xs.len(), 7, "parameter {p}: {xs:?}");
        assert!(xs.iter().any(|x| x.abs() < 1e-9), "{xs:?}");
    }
    let t = texts_of("centered", &view, &PlotRequest::default(), Kind::Curves).join(" ");
    assert!(
        t.contains("varied parameter = front suspension stiffness (centre 246000 N/m)"),
        "{t}"
    );
}

#[test]
fn run_figures_use_engineering_ticks_and_legends_outside_the_plots() {
    let run = sine_run_of_2_s();
    let window = RunWindow::whole(2.0, 0.0);
    let title = vec!["paper-sine, run 0".to_owned()];
    let body = BodyView {
        title: title.clone(),
        run: &run,
        window,
    };
    let strokes = StrokeView {
        title,
        run: &run,
        window,
    };
    let (_, b) = render_rgb(&body).expect("drawn");
    let (_, s) = render_rgb(&strokes).expect("drawn");
    for t in b.iter().chain(&s) {
        assert!(
            !(t.text.ends_with(".0") && t.text.parse::<f64>().is_ok()),
            "tick `{}` in the old format",
            t.text
        );
    }
    let plots_w = strokes.size().0 as i32 - 250;
    let entry = s
        .iter()
        .find(|t| t.text.starts_with("wheel 1 (front-left)"))
        .expect("a legend entry");
    assert!(entry.x0 >= plots_w, "legend inside the plot: {entry:?}");
    assert!(
        !b.iter().any(|t| t.text == "z_B"),
        "no legend inside the body panels"
    );
}

#[test]
fn dimensionless_units_and_list_axes_read_as_words() {
    assert_eq!(with_unit(1.0, "1"), "1");
    assert_eq!(
        axis_value_words(&SummaryAxis::numeric("road.seed", "1"), 1.0),
        "road seed = 1"
    );
    assert_eq!(
        axis_words_unit("road.band_cycles_per_m[1]", "cycles/m"),
        "highest road wavenumber [cycles/m]"
    );
    assert_eq!(
        axis_words_unit("tyre.length_m", "m"),
        "tyre envelope length [m]"
    );
}

/// The SVG and PNG sizes [bytes] of the figure `kind` of `summary`'s `t_lc`, and its pixels.
fn saved_sizes(summary: &Summary, request: &PlotRequest, want: Kind) -> (u64, u64, (u32, u32)) {
    let metric = resolve_metric(summary, "t_lc", None).expect("metric");
    let sel = Selection::new(summary, request, metric).expect("selection");
    assert_eq!(sel.kind, want);
    let dir = tempfile::tempdir().expect("temp dir");
    let (files, size) = match sel.kind {
        Kind::Curves => {
            let f = CurvesFigure { sel: &sel };
            (save(&f, dir.path(), "f"), f.size())
        }
        Kind::Heat => {
            let f = HeatFigure { sel: &sel };
            (save(&f, dir.path(), "f"), f.size())
        }
        Kind::Scatter => {
            let f = ScatterFigure { sel: &sel };
            (save(&f, dir.path(), "f"), f.size())
        }
    };
    let files = files.expect("saved");
    let len = |k: usize| std::fs::metadata(&files[k]).expect("written").len();
    (len(0), len(1), size)
}

#[test]
fn figures_of_a_few_hundred_thousand_runs_stay_small() {
    // One curve of 200,000 speeds drew 200,000 markers (400 MB of SVG at a million).
    let curve = summary_of(
        r#"{"name": "long-curve", "vehicle": {"preset": "gaz66"},
  "road": {"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.5},
  "speed_kmh": 60, "t_max_s": 5.0,
  "sweep": [{"grid": {"speed_kmh": {"linspace": [40, 90, 200000]}}}]}"#,
    );
    let (svg, _, _) = saved_sizes(&curve, &PlotRequest::default(), Kind::Curves);
    assert!(svg < 3_000_000, "curves: {svg} bytes of SVG");
    // A heat map of 450 x 450 cells asked for a panel to label every cell (20,000 px wide;
    // 31 GB of pixels at 1000 x 1000) and drew every cell.
    let heat = summary_of(
        r#"{"name": "wide-grid", "vehicle": {"preset": "gaz66"},
  "road": {"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.5},
  "speed_kmh": 60, "t_max_s": 5.0,
  "sweep": [{"grid": {"speed_kmh": {"linspace": [40, 90, 450]},
                      "road.amplitude_m": {"linspace": [0.01, 0.1, 450]}}}]}"#,
    );
    let (svg, _, (w, h)) = saved_sizes(&heat, &req(None, None, true), Kind::Heat);
    assert!(w <= 2 * MAX_PANEL_W + BAR_W, "{w} px wide");
    assert!(h <= 2 * MAX_PANEL_H + 200, "{h} px high");
    assert!(svg < 25_000_000, "heat map: {svg} bytes of SVG");
    // A Latin hypercube of 100,000 runs drew every marker.
    let scatter = summary_of(
        r#"{"name": "big-lhs", "vehicle": {"preset": "gaz66"},
  "road": {"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.5},
  "speed_kmh": 60, "t_max_s": 5.0,
  "sweep": [{"sample": {"n": 100000, "method": "lhs", "seed": 7,
     "ranges": {"speed_kmh": [20, 100], "road.amplitude_m": [0.02, 0.1]}}}]}"#,
    );
    let (svg, _, _) = saved_sizes(&scatter, &PlotRequest::default(), Kind::Scatter);
    assert!(svg < 12_000_000, "scatter: {svg} bytes of SVG");
}

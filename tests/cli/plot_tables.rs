//! `plot --table critical|audit|sensitivity` end to end, and a text (Utf8) axis such as
//! `road.class` in `plot`, `export --long` and `report`, on a summary rewritten here with the
//! amplitude axis replaced by a text column.

use std::fs;
use std::path::Path;
use std::sync::Arc;

use arrow_array::cast::AsArray;
use arrow_array::types::Float64Type;
use arrow_array::{ArrayRef, RecordBatch, StringArray};
use parquet::arrow::ArrowWriter;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;

use crate::common::*;

/// Rewrites every summary part of `out` with `road.amplitude_m` replaced by the text column
/// `road.class`: `C` below 0.05 m, `D` above; the key-value metadata (study, part footer) kept.
fn amplitude_to_class(out: &Path) {
    for part in parts(out) {
        let file = fs::File::open(&part).unwrap();
        let builder = ParquetRecordBatchReaderBuilder::try_new(file).unwrap();
        let kv: Vec<KeyValue> = builder
            .metadata()
            .file_metadata()
            .key_value_metadata()
            .cloned()
            .unwrap_or_default()
            .into_iter()
            .filter(|e| e.key != "ARROW:schema")
            .collect();
        let batches: Vec<RecordBatch> = builder.build().unwrap().map(|b| b.unwrap()).collect();
        let mut rewritten = Vec::new();
        for b in &batches {
            let schema = b.schema();
            let cols: Vec<(String, ArrayRef)> = schema
                .fields()
                .iter()
                .zip(b.columns())
                .map(|(f, c)| {
                    if f.name() == "road.amplitude_m" {
                        let a = c.as_primitive::<Float64Type>();
                        let text: StringArray = (0..a.len())
                            .map(|i| Some(if a.value(i) < 0.05 { "C" } else { "D" }))
                            .collect();
                        ("road.class".to_owned(), Arc::new(text) as ArrayRef)
                    } else {
                        (f.name().clone(), c.clone())
                    }
                })
                .collect();
            rewritten.push(RecordBatch::try_from_iter(cols).unwrap());
        }
        let props = WriterProperties::builder()
            .set_key_value_metadata(Some(kv))
            .build();
        let mut w = ArrowWriter::try_new(Vec::new(), rewritten[0].schema(), Some(props)).unwrap();
        for b in &rewritten {
            w.write(b).unwrap();
        }
        let bytes = w.into_inner().unwrap();
        fs::write(&part, bytes).unwrap();
    }
}

#[test]
fn a_text_axis_is_plotted_filtered_and_exported_as_text() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "classes", 3, 2, 0.6);
    let out = tmp.path().join("out");
    sweep_ok(&study, &out);
    amplitude_to_class(&out);
    let d = out.to_str().unwrap();
    let plots = out.join("plots");

    let o = run(&["plot", d, "--x", "speed_kmh", "--by", "road.class"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let svg = fs::read_to_string(plots.join("t_lc_curves_vs_speed_kmh_by_road_class.svg")).unwrap();
    for text in [
        "road class = C",
        "road class = D",
        "one curve per road class",
    ] {
        assert!(svg.contains(text), "lacks `{text}`");
    }
    // The class on x: its categories as the tick labels.
    let o = run(&["plot", d, "--x", "road.class", "--wheel", "1"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let svg = fs::read_to_string(plots.join("t_lc_curves_wheel1_vs_road_class.svg")).unwrap();
    assert!(
        svg.contains(">\nC\n</text>") && svg.contains(">\nD\n</text>"),
        "no category ticks"
    );
    let o = run(&["plot", d, "--metric", "r_max", "--filter", "road.class=D"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let svg = fs::read_to_string(plots.join("r_max_curves.svg")).unwrap();
    assert!(svg.contains("road class = D"), "the filter in the subtitle");
    let o = run(&["plot", d, "--filter", "road.class=E"]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    assert!(
        stderr(&o).contains("road.class=E") && stderr(&o).contains("C, D"),
        "{}",
        stderr(&o)
    );

    // export --long keeps the class as text, 3 speeds x 2 classes x 4 wheels per metric.
    let long = tmp.path().join("long.parquet");
    let o = run(&["export", d, "--long", "--out", long.to_str().unwrap()]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let mut classes = Vec::new();
    for b in read_batches(&long) {
        let c = b.column_by_name("road.class").expect("the text axis");
        let c = c.as_string::<i32>();
        let metric = b.column_by_name("metric").unwrap();
        let metric = metric.as_string::<i32>();
        for i in 0..b.num_rows() {
            if metric.value(i) == "t_lc_s" {
                classes.push(c.value(i).to_owned());
            }
        }
    }
    assert_eq!(classes.len(), 3 * 2 * 4);
    assert_eq!(classes.iter().filter(|c| *c == "C").count(), 12);

    let o = run(&["report", d]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let html = fs::read_to_string(out.join("report/index.html")).unwrap();
    assert!(
        html.contains("road.class"),
        "the axis in the report's tables"
    );
}

#[test]
fn plot_table_audit_draws_the_audited_runs_and_names_missing_tables() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "audited", 3, 2, 0.6);
    let out = tmp.path().join("out");
    let d = out.to_str().unwrap();
    let o = sweep(&study, &out, &["--audit", "4"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let o = run(&["plot", d, "--table", "audit"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let svg = fs::read_to_string(out.join("plots/audit_t_lc_scatter.svg")).unwrap();
    assert!(
        svg.contains("audit error of the total time of loss of contact"),
        "the metric in words"
    );
    let o = run(&["plot", d, "--metric", "audit.r_max", "--wheel", "2"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(out.join("plots/audit_r_max_scatter_wheel2.png").is_file());
    // No sensitivity tables, no critical speeds: the message says how to make them.
    let o = run(&["plot", d, "--table", "sensitivity"]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    assert!(stderr(&o).contains("ridesweep analyze"), "{}", stderr(&o));
    let o = run(&["plot", d, "--metric", "critical.critical_speed"]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    assert!(
        stderr(&o).contains("critical_speed block"),
        "{}",
        stderr(&o)
    );
    let o = run(&["plot", d, "--table", "runs"]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    assert!(stderr(&o).contains("summary, critical, audit or sensitivity"));
}

#[test]
fn plot_table_critical_draws_a_heat_map_of_two_block_axes() {
    let tmp = tempfile::tempdir().unwrap();
    let study = tmp.path().join("crit.json");
    fs::write(
        &study,
        r#"{ "name": "crit", "vehicle": { "preset": "gaz66" },
             "road": { "kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.2 },
             "speed_kmh": 60, "t_max_s": 1.5,
             "sweep": [ { "critical_speed": { "speed_kmh": [20, 90], "tolerance_kmh": 2, "scan_points": 5 },
                          "grid": { "road.amplitude_m": [0.05, 0.08], "road.wavelength_m": [5, 7] } } ] }"#,
    )
    .unwrap();
    let out = tmp.path().join("out");
    let d = out.to_str().unwrap();
    let o = run(&["run", study.to_str().unwrap(), "--out", d, "-q"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let o = run(&["plot", d, "--table", "critical"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let printed = stdout(&o);
    for f in ["critical_speed_curves.png", "critical_speed_heatmap.png"] {
        assert!(printed.contains(f), "{printed}");
    }
    let svg = fs::read_to_string(out.join("plots/critical_speed_curves.svg")).unwrap();
    for text in [
        "one curve per road wavelength",
        "road amplitude [m]",
        "searched from 20 to 90 km/h",
    ] {
        assert!(svg.contains(text), "lacks `{text}`");
    }
}

#[test]
fn the_text_and_linked_axes_of_tyre_and_class_are_categories_and_one_dimension() {
    let tmp = tempfile::tempdir().unwrap();
    let text = fs::read_to_string(repo().join("studies/tyre-and-class.toml"))
        .unwrap()
        .replace("t_max_s = 3.0", "t_max_s = 0.6");
    let study = tmp.path().join("tc.toml");
    fs::write(&study, text).unwrap();
    let out = tmp.path().join("out");
    sweep_ok(&study, &out);
    let d = out.to_str().unwrap();
    let o = run(&["plot", d]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let svg = fs::read_to_string(out.join("plots/t_lc_curves.svg")).unwrap();
    // x: the classes; one curve per linked pair (front and rear tyre stiffness together),
    // never a rear stiffness held at its first value.
    assert!(svg.contains(">\nC\n</text>") && svg.contains(">\nD\n</text>"));
    for k in ["600000", "800000", "1000000"] {
        // (the legend wraps the entry after the second axis' name)
        let entry = format!("front tyre stiffness = {k} N/m, rear tyre stiffness");
        assert!(svg.contains(&entry), "lacks `{entry}`");
    }
    assert!(
        !svg.contains("runs with rear tyre stiffness"),
        "a linked axis held"
    );
    let o = run(&["plot", d, "--filter", "road.class=D", "--x", "vehicle.k_lf"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let svg = fs::read_to_string(out.join("plots/t_lc_curves_vs_vehicle_k_lf.svg")).unwrap();
    assert!(svg.contains("road class = D"));
}

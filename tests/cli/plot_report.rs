//! `plot` and `report`: the figures and the HTML page of sweeps, critical speeds and
//! sensitivity designs.

use std::fs;

use crate::common::*;

#[test]
fn plot_and_report_draw_a_sweep_with_its_failures() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "rep", 3, 2, 1.0);
    let out = tmp.path().join("out");
    let d = out.to_str().unwrap();
    let o = sweep(
        &study,
        &out,
        &[
            "--inject-faults",
            "fail:1",
            "--time-series",
            r#"{"runs": [5]}"#,
        ],
    );
    assert_eq!(code(&o), 1, "{}", stderr(&o));
    let o = run(&["plot", d]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    for f in ["t_lc_curves", "t_lc_heatmap"] {
        assert!(is_png(&out.join(format!("plots/{f}.png"))), "{f}.png");
        assert!(stdout(&o).contains(&format!("{f}.svg")), "{}", stdout(&o));
    }
    let svg = fs::read_to_string(out.join("plots/t_lc_curves.svg")).unwrap();
    for text in [
        "wheel 3 (rear-left)",
        "speed [km/h]",
        "total time of loss of contact [s]",
        "road amplitude = 0.02 m",
        "sine road",
    ] {
        assert!(svg.contains(text), "t_lc_curves.svg lacks `{text}`");
    }
    let o = run(&["report", d]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let html = fs::read_to_string(out.join("report/index.html")).unwrap();
    for text in [
        "<h1>rep</h1>",
        "injected failure in run 1",
        "Modal frequencies",
        "frequency [Hz]",
        "data:image/png;base64,",
        "../plots/t_lc_heatmap.svg",
        "Road reactions R_Dj of run 5",
        "longest loss of contact",
        "&quot;preset&quot;: &quot;gaz66&quot;",
    ] {
        assert!(html.contains(text), "the report lacks `{text}`");
    }
    assert!(
        !html.contains("http://") && !html.contains("https://"),
        "nothing fetched"
    );
    assert_eq!(
        html.matches("<img ").count(),
        7,
        "curves and heat map of T_LC, r_max and dlc, and one run"
    );

    let empty = tmp.path().join("empty");
    fs::create_dir_all(&empty).unwrap();
    for cmd in ["plot", "report"] {
        let o = run(&[cmd, empty.to_str().unwrap()]);
        assert_eq!(code(&o), 2, "{cmd}: {}", stderr(&o));
        assert!(stderr(&o).contains("no summary parts"), "{}", stderr(&o));
    }
}

#[test]
fn plot_and_report_draw_critical_speed_curves_of_a_search_only_study() {
    let tmp = tempfile::tempdir().unwrap();
    let study = tmp.path().join("crit.json");
    fs::write(
        &study,
        r#"{ "name": "crit", "vehicle": { "preset": "gaz66" },
             "road": { "kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.2 },
             "speed_kmh": 60, "t_max_s": 1.5,
             "sweep": [ { "critical_speed": { "speed_kmh": [20, 90], "tolerance_kmh": 2, "scan_points": 5 },
                          "grid": { "road.amplitude_m": [0.05, 0.08] } } ] }"#,
    )
    .unwrap();
    let out = tmp.path().join("out");
    let d = out.to_str().unwrap();
    let o = run(&["run", study.to_str().unwrap(), "--out", d, "-q"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let o = run(&["plot", d]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(is_png(&out.join("plots/critical_speed.png")));
    let svg = fs::read_to_string(out.join("plots/critical_speed.svg")).unwrap();
    for text in [
        "critical speed [km/h]",
        "road amplitude [m]",
        "wheel 4 (rear-right)",
    ] {
        assert!(svg.contains(text), "critical_speed.svg lacks `{text}`");
    }
    let o = run(&["report", d]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let html = fs::read_to_string(out.join("report/index.html")).unwrap();
    assert!(
        html.contains("Critical-speed searches: 2 combinations"),
        "{html}"
    );
    assert!(html.contains("Vehicle of the first critical-speed search"));
}

#[test]
fn plot_draws_the_sobol_and_morris_figures_from_sensitivity() {
    let tmp = tempfile::tempdir().unwrap();
    let study = repo().join("studies/morris.json");
    let out = tmp.path().join("m");
    sweep_ok(&study, &out);
    let o = run(&["plot", out.to_str().unwrap()]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(
        !out.join("plots/morris.png").exists(),
        "no sensitivity/ yet"
    );
    let o = run(&["analyze", out.to_str().unwrap(), "--resamples", "50"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let o = run(&["plot", out.to_str().unwrap()]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(stdout(&o).contains("morris.png"), "{}", stdout(&o));
    for f in ["morris.png", "morris.svg"] {
        assert!(std::fs::metadata(out.join("plots").join(f)).unwrap().len() > 1000);
    }
    let svg = std::fs::read_to_string(out.join("plots/morris.svg")).unwrap();
    assert!(
        svg.contains("k_tf") && svg.contains("sigma"),
        "labels in the figure"
    );
}

/// The report's "Study file" is the document that ran: saved as a file it runs the same study
/// (same hash, same rows by run id). Before, its keys were sorted, which put `road.amplitude_m`
/// before `speed_kmh` in `grid` and gave another design (reported by a data-analyst review).
#[test]
fn the_reports_study_file_runs_the_same_study() {
    let tmp = tempfile::tempdir().unwrap();
    // `speed_kmh` before `road.amplitude_m`: not the sorted order.
    let study = grid_study(tmp.path(), "order", 3, 2, 0.5);
    let out = tmp.path().join("out");
    sweep_ok(&study, &out);
    let o = run(&["report", out.to_str().unwrap()]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let html = fs::read_to_string(out.join("report/index.html")).unwrap();
    let section = &html[html
        .find("<section id=\"study\">")
        .expect("a study section")..];
    let pre = &section[section.find("<pre>").unwrap() + 5..section.find("</pre>").unwrap()];
    let text = pre
        .replace("&quot;", "\"")
        .replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&#39;", "'")
        .replace("&amp;", "&");
    assert!(
        text.find("speed_kmh\": {").unwrap() < text.find("road.amplitude_m").unwrap(),
        "grid axes in file order:\n{text}"
    );
    let again = tmp.path().join("again.json");
    fs::write(&again, &text).unwrap();
    let out2 = tmp.path().join("out2");
    sweep_ok(&again, &out2);
    let hash = |dir: &std::path::Path| kv_metadata(&parts(dir)[0])["ridesweep.study_hash"].clone();
    assert_eq!(hash(&out), hash(&out2));
    assert_eq!(read_table(&out), read_table(&out2));
}

/// Sweep blocks that set different axes (speed in one, a tyre stiffness in another) drew no
/// figure, saying "no row of the summary table with status ok", and blocks that overlap (speed
/// alone, then speed with a stiffness) drew the second alone, dropping the first one's runs
/// without a word (found by a review). Each set of axes now gets its figures; an axis the
/// request names skips the sets without it; a plot of an unfinished sweep warns.
#[test]
fn blocks_that_set_different_axes_are_drawn_each_and_a_partial_plot_warns() {
    let tmp = tempfile::tempdir().unwrap();
    let study = |name: &str, sweep: &str| {
        let path = tmp.path().join(format!("{name}.json"));
        fs::write(
            &path,
            format!(
                r#"{{"name": "{name}", "vehicle": {{"preset": "gaz66"}},
                "road": {{"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.1}},
                "speed_kmh": 60, "t_max_s": 0.6, "sweep": {sweep}}}"#
            ),
        )
        .unwrap();
        path
    };
    let apart = study(
        "apart",
        r#"[{"grid": {"speed_kmh": [40, 60, 80]}}, {"grid": {"vehicle.k_tf": [200000, 250000]}}]"#,
    );
    let out = tmp.path().join("apart");
    let d = out.to_str().unwrap();
    sweep_ok(&apart, &out);
    let o = run(&["plot", d]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(!stdout(&o).contains("no row"), "{}", stdout(&o));
    for f in ["t_lc_curves", "t_lc_curves_with_vehicle_k_tf"] {
        assert!(
            is_png(&out.join(format!("plots/{f}.png"))),
            "{f}: {}",
            stdout(&o)
        );
    }
    let svg = fs::read_to_string(out.join("plots/t_lc_curves_with_vehicle_k_tf.svg")).unwrap();
    assert!(
        svg.contains("front suspension stiffness"),
        "the second figure is over k_tf"
    );
    // Its runs are at the base speed (it said "speed varies over the design").
    assert!(
        svg.contains("at 60 km/h") && !svg.contains("varies"),
        "the base speed"
    );
    let o = run(&["plot", d, "--x", "vehicle.k_tf"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(
        stdout(&o).contains("sweep blocks that set speed_kmh: they do not set `vehicle.k_tf`"),
        "{}",
        stdout(&o)
    );
    let o = run(&["plot", d, "--x", "vehicle.c_tf"]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    assert!(
        stderr(&o).contains("there are: speed_kmh, vehicle.k_tf"),
        "{}",
        stderr(&o)
    );

    let overlap = study(
        "overlap",
        r#"[{"grid": {"speed_kmh": [40, 50, 60, 70]}},
            {"grid": {"speed_kmh": [75, 85], "vehicle.k_tf": [200000, 250000]}}]"#,
    );
    let out = tmp.path().join("overlap");
    let d = out.to_str().unwrap();
    let o = sweep(&overlap, &out, &["--rows-per-part", "4", "--shard", "0/2"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let o = run(&["plot", d]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(
        stderr(&o).contains("4 of the study's 8 runs are not computed yet; the figures show the 4"),
        "{}",
        stderr(&o)
    );
    let o = sweep(&overlap, &out, &["--rows-per-part", "4", "--resume"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let o = run(&["plot", d]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(!stderr(&o).contains("warning"), "{}", stderr(&o));
    let first = fs::read_to_string(out.join("plots/t_lc_curves.svg")).unwrap();
    assert!(
        first.contains("40 to 70 km/h"),
        "the first block's runs are drawn"
    );
    let second =
        fs::read_to_string(out.join("plots/t_lc_curves_with_speed_kmh_vehicle_k_tf.svg")).unwrap();
    assert!(
        second.contains("75 to 85 km/h"),
        "the second block's runs are drawn"
    );
    // A filter value of one set's runs draws that set and names the other (it stopped the
    // whole plot with exit 2, after writing the first figure); a value of none is refused.
    let o = run(&["plot", d, "--filter", "speed_kmh=40", "--metric", "dlc"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(
        stdout(&o).contains("wrote") && stdout(&o).contains("dlc_curves"),
        "{}",
        stdout(&o)
    );
    assert!(
        stdout(&o).contains("sweep blocks that set speed_kmh, vehicle.k_tf:")
            && stdout(&o).contains("no value of the filter `speed_kmh=40`"),
        "{}",
        stdout(&o)
    );
    let o = run(&["plot", d, "--filter", "speed_kmh=45"]);
    assert_eq!(code(&o), 2, "{}", stdout(&o));

    // A sampled block after a grid block that sweeps one of its axes: its points are a
    // scatter, as when the sample comes first (it was drawn as joined curves).
    let sampled = study(
        "sampled",
        r#"[{"grid": {"speed_kmh": [40, 60, 80]}},
            {"sample": {"n": 6, "method": "lhs", "seed": 3,
                        "ranges": {"speed_kmh": [40, 90], "road.amplitude_m": [0.03, 0.09]}}}]"#,
    );
    let out = tmp.path().join("sampled");
    sweep_ok(&sampled, &out);
    let o = run(&["plot", out.to_str().unwrap()]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(
        is_png(&out.join("plots/t_lc_scatter_with_speed_kmh_road_amplitude_m.png")),
        "{}",
        stdout(&o)
    );
}

//! End-to-end tests of `ridesweep plot` with its choice of metric, axes, wheel and filter, on
//! a zip study: the files it names, the words in the SVG, and the errors for unknown names.

use std::fs;
use std::path::Path;
use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ridesweep"))
        .args(args)
        .output()
        .expect("ridesweep runs")
}

fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn zip_study(dir: &Path) -> String {
    let path = dir.join("zip.json");
    fs::write(
        &path,
        r#"{"name": "zip", "vehicle": {"preset": "gaz66"},
  "road": {"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.2},
  "speed_kmh": 60, "t_max_s": 1.5,
  "sweep": [{"zip": {"vehicle.k_tf": [150000, 300000, 600000], "vehicle.c_tf": [1000, 1500, 2000]},
             "grid": {"speed_kmh": [40, 60, 80]}}]}"#,
    )
    .unwrap();
    path.to_str().unwrap().to_owned()
}

#[test]
fn plot_draws_any_metric_against_any_axis_of_a_zip_study() {
    let tmp = tempfile::tempdir().unwrap();
    let study = zip_study(tmp.path());
    let out = tmp.path().join("out");
    let d = out.to_str().unwrap();
    let o = run(&["run", &study, "--out", d, "-q"]);
    assert_eq!(o.status.code(), Some(0), "{:?}", text(&o));

    // Default: T_LC against speed (the grid axis), one curve per zip entry naming both axes.
    let o = run(&["plot", d]);
    assert_eq!(o.status.code(), Some(0), "{:?}", text(&o));
    let svg = fs::read_to_string(out.join("plots/t_lc_curves.svg")).unwrap();
    for want in [
        // The legend entry names both axes of the zip (wrapped to the legend's width).
        "front suspension stiffness = 300000 N/m, front",
        "suspension damping = 1500 N s/m",
        "speed [km/h]",
        "total time of loss of contact [s]",
    ] {
        assert!(svg.contains(want), "t_lc_curves.svg lacks `{want}`");
    }

    // Two metrics, one wheel, the stiffness as x, a filter: the stiffness ticks in k.
    let o = run(&[
        "plot",
        d,
        "--metric",
        "r_max",
        "--metric",
        "dlc_2",
        "--x",
        "vehicle.k_tf",
        "--wheel",
        "2",
        "--filter",
        "speed_kmh=60",
    ]);
    let (so, se) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{so}{se}");
    for f in [
        "r_max_curves_wheel2_vs_vehicle_k_tf",
        "dlc_2_curves_wheel2_vs_vehicle_k_tf",
    ] {
        assert!(so.contains(&format!("{f}.png")), "{so}");
        assert!(out.join(format!("plots/{f}.png")).is_file(), "{f}");
    }
    let svg =
        fs::read_to_string(out.join("plots/r_max_curves_wheel2_vs_vehicle_k_tf.svg")).unwrap();
    for want in [
        "front suspension stiffness [N/m]",
        "peak road reaction force [N]",
        "wheel 2 (front-right)",
        "speed = 60 km/h",
    ] {
        assert!(svg.contains(want), "r_max figure lacks `{want}`");
    }
    assert!(
        svg.lines().any(|l| l.trim() == "600k"),
        "the stiffness ticks in k"
    );
    assert!(!svg.contains("wheel 1 (front-left)"), "one wheel only");
    assert!(!svg.contains("600000.0"), "engineering notation");

    // A heat map over speed and the zip's stiffness.
    let o = run(&[
        "plot",
        d,
        "--x",
        "speed_kmh",
        "--by",
        "vehicle.k_tf",
        "--heatmap",
    ]);
    assert_eq!(o.status.code(), Some(0), "{:?}", text(&o));
    assert!(
        out.join("plots/t_lc_heatmap_vs_speed_kmh_by_vehicle_k_tf.png")
            .is_file()
    );

    // Unknown names are refused with what exists.
    for (args, want) in [
        (
            vec!["--metric", "tlc"],
            "no metric `tlc`; there are: t_lc, lift_offs",
        ),
        (
            vec!["--x", "speed"],
            "no axis `speed`; there are: vehicle.k_tf, vehicle.c_tf, speed_kmh",
        ),
        (vec!["--filter", "speed_kmh=55"], "there are: 40, 60, 80"),
        (
            vec!["--x", "vehicle.k_tf", "--by", "vehicle.c_tf"],
            "moves together",
        ),
    ] {
        let mut all = vec!["plot", d];
        all.extend(args.iter().copied());
        let o = run(&all);
        let (_, se) = text(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {se}");
        assert!(se.contains(want), "{args:?}: {se}");
    }
}

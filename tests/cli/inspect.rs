//! `check`, `list`, `schema`, `modes` and `compare`: the tables they print.

use crate::common::*;

#[test]
fn check_list_schema_and_modes_print_their_tables() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "inspect", 4, 3, 0.5);
    let s = study.to_str().unwrap();
    let o = run(&["check", s, "--calibration-runs", "4"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.contains("runs: 12"), "{text}");
    assert!(
        text.contains("speed_kmh") && text.contains("4 values from 30 to 90"),
        "{text}"
    );
    assert!(text.contains("estimated wall time"), "{text}");
    let o = run(&["list", s, "--limit", "5"]);
    let text = stdout(&o);
    assert_eq!(text.lines().count(), 7, "{text}");
    assert!(
        text.lines().next().unwrap().contains("road.amplitude_m"),
        "{text}"
    );
    assert!(text.contains("7 more runs"), "{text}");
    let o = run(&["schema"]);
    let schema: serde_json::Value = serde_json::from_slice(&o.stdout).expect("the schema is JSON");
    assert!(schema.is_object());
    let o = run(&["modes"]);
    assert_eq!(code(&o), 0);
    assert!(
        stdout(&o).contains("undamped") && stdout(&o).contains("damping_ratio"),
        "{}",
        stdout(&o)
    );
    // Overdamped roots are shown as such, never as "0.0000 Hz, damping ratio 1.0000"; the
    // wheel-hop and axle-tramp modes are named.
    let text = stdout(&o);
    assert!(!text.contains("0.0000         1.0000"), "{text}");
    assert_eq!(text.matches("overdamped  ").count(), 8, "{text}");
    for name in ["front axle hop", "rear axle tramp", "body pitch"] {
        assert!(text.contains(name), "{text}");
    }
    let o = run(&["--help"]);
    assert!(stdout(&o).contains("Exit codes"), "{}", stdout(&o));
}

#[test]
fn compare_prints_the_published_table_beside_the_model() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("paper-sine");
    let study = repo().join("studies/paper-sine.json");
    sweep_ok(&study, &out);
    let o = run(&["compare", out.to_str().unwrap()]);
    let text = stdout(&o);
    assert_eq!(code(&o), 0, "{text}{}", stderr(&o));
    for published in [
        "0.1227", "1.8661", "1.9940", "2.0715", "2.0522", "1.6051", "2.0024", "2.1795", "2.1509",
    ] {
        assert!(text.contains(published), "{published} missing from\n{text}");
    }
    assert!(text.contains("within the tolerance"), "{text}");
}

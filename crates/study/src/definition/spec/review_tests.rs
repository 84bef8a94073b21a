//! Tests of the defects found by the black-box review: lengths below 1 mm, analytic slopes,
//! `centered` beside `critical_speed`, seeds past 2^53, centered steps below the rounding,
//! study files that are not UTF-8, time-series steps that do not fit the runs, and measured
//! samples that rounding would merge.

use super::*;

use super::tests::study;

/// The study with `road` as its road object (and `extra` keys after it).
fn with_road(road: &str, extra: &str) -> Result<Study, StudyError> {
    Study::from_json_str(
        &format!(
            r#"{{"name": "t", "vehicle": {{"preset": "gaz66"}}, "road": {road},
                 "speed_kmh": 60, "t_max_s": 5.0{extra}}}"#
        ),
        Path::new("studies/t.json"),
    )
}

fn message(r: Result<Study, StudyError>) -> String {
    r.map(|_| ()).unwrap_err().to_string()
}

const TYRE: &str = r#""tyre": {"envelope": "moving_average", "length_m": 0.3}"#;

#[test]
fn obstacle_lengths_below_a_millimetre_are_refused_everywhere() {
    // The base value, for every length key of every road kind.
    for (road, key) in [
        (
            r#"{"kind": "ramp", "height_m": 0.1, "length_m": 1e-12, "start_m": 5}"#,
            "road.length_m",
        ),
        (
            r#"{"kind": "bump", "height_m": 0.1, "length_m": 1e-9, "start_m": 5}"#,
            "road.length_m",
        ),
        (
            r#"{"kind": "pothole", "depth_m": 0.1, "length_m": 0.0009, "start_m": 5}"#,
            "road.length_m",
        ),
        (
            r#"{"kind": "sine", "amplitude_m": 0.01, "wavelength_m": 1e-12}"#,
            "road.wavelength_m",
        ),
        (
            r#"{"kind": "parabolic_pulse", "amplitude_m": 0.01, "wavelength_m": 0.5, "left": {"wavelength_m": 1e-6}}"#,
            "road.left.wavelength_m",
        ),
        (
            r#"{"kind": "sum", "parts": [{"kind": "ramp", "height_m": 0.1, "length_m": 1e-13}]}"#,
            "road.parts[0].length_m",
        ),
    ] {
        let m = message(with_road(road, ""));
        assert!(
            m.contains("studies/t.json") && m.contains(key) && m.contains("0.001 m"),
            "{road}: {m}"
        );
    }
    // A ramp that short is a step; the message says so.
    let m = message(with_road(
        r#"{"kind": "ramp", "height_m": 0.1, "length_m": 1e-12, "start_m": 5}"#,
        "",
    ));
    assert!(m.contains("`step`"), "{m}");
    // 1 mm itself is allowed.
    with_road(
        r#"{"kind": "bump", "height_m": 0.001, "length_m": 0.001, "start_m": 5}"#,
        "",
    )
    .unwrap();
    // A swept value, and both ends of a sample range.
    let m = message(study(
        r#""sweep": [{"grid": {"road.wavelength_m": [7, 1e-12]}}]"#,
    ));
    assert!(
        m.contains("run 1: road.wavelength_m (from sweep[0].grid)") && m.contains("0.001 m"),
        "{m}"
    );
    let m = message(study(
        r#""sweep": [{"sample": {"n": 4, "method": "lhs", "seed": 1, "ranges": {"road.wavelength_m": [1e-6, 7]}}}]"#,
    ));
    assert!(
        m.contains("sweep[0].sample.ranges.road.wavelength_m") && m.contains("0.001 m"),
        "{m}"
    );
    let m = message(with_road(
        r#"{"kind": "ramp", "height_m": 0.1, "length_m": 1, "start_m": 5}"#,
        r#", "sweep": [{"sample": {"n": 4, "method": "lhs", "seed": 1, "ranges": {"road.length_m": [1e-9, 1]}}}]"#,
    ));
    assert!(
        m.contains("sweep[0].sample.ranges.road.length_m") && m.contains("`step`"),
        "{m}"
    );
}

#[test]
fn a_tyre_contact_length_below_a_millimetre_is_refused_everywhere() {
    for length in ["1e-12", "1e-9", "0.0009"] {
        let m = message(study(&format!(
            r#""tyre": {{"envelope": "moving_average", "length_m": {length}}}"#
        )));
        assert!(
            m.contains("tyre.length_m") && m.contains("0.001 m") && m.contains("\"point\""),
            "{length}: {m}"
        );
    }
    study(r#""tyre": {"envelope": "moving_average", "length_m": 0.001}"#).unwrap();
    let m = message(study(&format!(
        r#"{TYRE}, "sweep": [{{"grid": {{"tyre.length_m": [0.3, 1e-12]}}}}]"#
    )));
    assert!(
        m.contains("run 1: tyre.length_m (from sweep[0].grid)") && m.contains("0.001 m"),
        "{m}"
    );
    // Both ends of a sample range, like every other sampled axis.
    for range in ["[1e-6, 0.3]", "[0.1, 1.5]"] {
        let m = message(study(&format!(
            r#"{TYRE}, "sweep": [{{"sample": {{"n": 4, "method": "lhs", "seed": 1, "ranges": {{"tyre.length_m": {range}}}}}}}]"#
        )));
        assert!(
            m.contains("sweep[0].sample.ranges.tyre.length_m") && m.contains("0.001 m"),
            "{range}: {m}"
        );
    }
}

#[test]
fn an_analytic_road_steeper_than_the_measured_cap_warns() {
    // 2 pi 1 / 0.01 = 628 m/m.
    let s = with_road(
        r#"{"kind": "sine", "amplitude_m": 1, "wavelength_m": 0.01}"#,
        "",
    )
    .unwrap();
    let w: Vec<String> = s.warnings().iter().map(|w| w.to_string()).collect();
    assert!(
        w.iter()
            .any(|w| w.starts_with("road: run 0: ") && w.contains("slope of 628.3 m/m")),
        "{w:?}"
    );
    // A ramp of 0.1 m over 5 mm: 20 m/m; in a sweep, the worst run is named.
    let s = with_road(
        r#"{"kind": "ramp", "height_m": 0.1, "length_m": 1, "start_m": 5}"#,
        r#", "sweep": [{"grid": {"road.length_m": [1, 0.005, 0.008]}}]"#,
    )
    .unwrap();
    let w: Vec<String> = s.warnings().iter().map(|w| w.to_string()).collect();
    assert!(
        w.iter()
            .any(|w| w.starts_with("road: 2 runs (worst: run 1)")
                && w.contains("slope of 20 m/m")
                && w.contains("10 m/m")),
        "{w:?}"
    );
    // A kerb under a short envelope is a ramp over the contact length (a 1 mm envelope on a
    // 0.1 m kerb: 100 m/m, `r_max` 1.7e7 N); it passed without a word, as the step's slope
    // was 0 whatever the tyre. The point contact's edge still does not warn.
    let kerb = r#"{"kind": "step", "height_m": 0.1, "start_m": 5}"#;
    let s = with_road(
        kerb,
        r#", "tyre": {"envelope": "moving_average", "length_m": 0.3}, "sweep": [{"grid": {"tyre.length_m": [0.3, 0.001, 0.02]}}]"#,
    )
    .unwrap();
    let w: Vec<String> = s.warnings().iter().map(|w| w.to_string()).collect();
    assert!(
        w.iter().any(|w| w.starts_with("road: run 1: ")
            && w.contains("slope of 100 m/m")
            && w.contains("contact length")),
        "{w:?}"
    );
    assert!(with_road(kerb, "").unwrap().warnings().is_empty());
    // The published roads are far below it.
    assert!(study("").unwrap().warnings().is_empty());
}

#[test]
fn centered_beside_critical_speed_is_refused() {
    let m = message(study(
        r#""sweep": [{"critical_speed": {"speed_kmh": [20, 100]}, "centered": {"center": {"road.amplitude_m": 0.05}, "steps": 1, "step_fraction": 0.1}}]"#,
    ));
    assert!(
        m.contains("sweep[0].centered")
            && m.contains("whole block")
            && m.contains("critical_speed"),
        "{m}"
    );
}

#[test]
fn a_seed_past_2_to_the_53_is_refused_before_rounding() {
    let iso = |seed: &str| {
        with_road(
            &format!(r#"{{"kind": "iso8608", "class": "C", "seed": {seed}}}"#),
            "",
        )
    };
    iso("9007199254740992").unwrap();
    let m = message(iso("9007199254740993"));
    assert!(
        m.contains("road.seed") && m.contains("9007199254740993") && m.contains("2^53"),
        "{m}"
    );
    let m = message(with_road(
        r#"{"kind": "iso8608", "class": "C", "harmonics": 9007199254740993}"#,
        "",
    ));
    assert!(
        m.contains("road.harmonics: 9007199254740993 is out of range"),
        "{m}"
    );
    // Swept, in a list and in a form: the integer as written is checked.
    for axis in [
        "[1, 9007199254740993]",
        r#"{"linspace": [9007199254740993, 9007199254740993, 1]}"#,
    ] {
        let m = message(with_road(
            r#"{"kind": "iso8608", "class": "C"}"#,
            &format!(r#", "sweep": [{{"grid": {{"road.seed": {axis}}}}}]"#),
        ));
        assert!(
            m.contains("sweep[0].grid.road.seed") && m.contains("9007199254740993"),
            "{axis}: {m}"
        );
    }
}

#[test]
fn a_centered_step_below_the_rounding_of_its_centre_is_refused() {
    for fraction in ["1e-320", "1e-17"] {
        let m = message(study(&format!(
            r#""sweep": [{{"centered": {{"center": {{"road.amplitude_m": 0.05}}, "steps": 1, "step_fraction": {fraction}}}}}]"#
        )));
        assert!(
            m.contains("sweep[0].centered.step_fraction") && m.contains("road.amplitude_m"),
            "{fraction}: {m}"
        );
    }
    study(
        r#""sweep": [{"centered": {"center": {"road.amplitude_m": 0.05}, "steps": 3, "step_fraction": 1e-9}}]"#,
    )
    .unwrap();
}

#[test]
fn a_study_file_that_is_not_utf8_is_a_study_error_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["s.json", "s.toml"] {
        let path = dir.path().join(name);
        std::fs::write(&path, b"{\"name\": \"t\xff\xfe\"}").unwrap();
        let e = Study::load(&path).unwrap_err();
        assert!(!matches!(e, StudyError::Read { .. }), "{e:?}");
        let m = e.to_string();
        assert!(
            m.contains(&path.display().to_string()) && m.contains("UTF-8") && m.contains("save"),
            "{m}"
        );
    }
}

#[test]
fn a_time_series_step_that_does_not_fit_the_runs_is_refused_when_loaded() {
    use crate::definition::series_selection::study_outputs;
    for (dt, want) in [("1e-9", "5000000001 samples"), ("10", "longer than")] {
        let s = study(&format!(
            r#""outputs": {{"time_series": {{"runs": [0], "sample_dt_s": {dt}}}}}"#
        ))
        .unwrap();
        let m = study_outputs(&s).unwrap_err().to_string();
        assert!(
            m.starts_with("studies/t.json: outputs.time_series.sample_dt_s: ") && m.contains(want),
            "{dt}: {m}"
        );
    }
    let s = study(r#""outputs": {"time_series": {"runs": [0], "sample_dt_s": 0.01}}"#).unwrap();
    assert!(study_outputs(&s).unwrap().is_some());
}

#[test]
fn measured_samples_that_rounding_would_merge_name_the_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let study_path = dir.path().join("s.json");
    for (csv, line) in [
        (
            "x_m,z_left_m,z_right_m\n0,0,0\n1e-300,0,0\n2,0,0\n",
            "line 3",
        ),
        (
            "x_m,z_left_m,z_right_m\n0,0,0\n1,0.01,0.01\n1e300,0,0\n",
            "line 4",
        ),
    ] {
        std::fs::write(dir.path().join("p.csv"), csv).unwrap();
        let text = r#"{"name": "t", "vehicle": {"preset": "gaz66"}, "speed_m_s": 10, "t_max_s": 1,
                       "road": {"kind": "measured", "file": "p.csv"}}"#;
        let m = message(Study::from_json_str(text, &study_path));
        assert!(
            m.contains("road.file") && m.contains("p.csv") && m.contains(line),
            "{csv}: {m}"
        );
        assert!(!m.contains("road.start_m"), "{csv}: {m}");
    }
}

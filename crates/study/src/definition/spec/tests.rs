//! Tests of the loaded study: loading, validation, expansion and runs.

use super::*;
use crate::definition::file::RoadKind;
use ridesweep_core::road::SplitMix64;
use ridesweep_core::solver::ContactModel;
use ridesweep_core::{
    Coherence, Interpolation, Iso8608, PotholeShape, Settings, Step, TrackCorrelation, Tyre,
    Vehicle,
};

pub(super) const BASE: &str = r#""name": "t", "vehicle": {"preset": "gaz66"},
        "road": {"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.5},
        "speed_kmh": 60, "t_max_s": 5.0"#;

/// The base study (a published sine run) with `extra` keys after its own.
pub(super) fn study(extra: &str) -> Result<Study, StudyError> {
    let sep = if extra.is_empty() { "" } else { ", " };
    Study::from_json_str(
        &format!("{{{BASE}{sep}{extra}}}"),
        Path::new("studies/t.json"),
    )
}

fn err(text: &str) -> String {
    Study::from_json_str(text, Path::new("studies/x.json"))
        .unwrap_err()
        .to_string()
}

fn left(r: &RunSpec) -> TrackSpec {
    *r.road.tracks().expect("a road with tracks").0
}

fn right(r: &RunSpec) -> TrackSpec {
    *r.road.tracks().expect("a road with tracks").1
}

fn amplitude(t: TrackSpec) -> f64 {
    match t {
        TrackSpec::Sine(s) => s.amplitude_m,
        TrackSpec::ParabolicPulse(p) => p.height_m,
        other => panic!("{other:?}"),
    }
}

fn wavelength(t: TrackSpec) -> f64 {
    match t {
        TrackSpec::Sine(s) => s.wavelength_m,
        TrackSpec::ParabolicPulse(p) => p.length_m,
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_study_can_be_shared_between_threads() {
    fn shareable<T: Send + Sync>() {}
    shareable::<Study>();
    shareable::<RunSpec>();
    shareable::<StudyError>();
}

#[test]
fn every_number_is_checked_against_its_range_in_every_run() {
    // A sweep value past a limit names the run, the key and the range.
    let e = study(r#""sweep": [{"grid": {"vehicle.k_tf": [2e5, 5e9]}}]"#)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("run 1: vehicle.k_tf (from sweep[0].grid)") && e.contains("at most 1e9 N/m"),
        "{e}"
    );
    let e = study(r#""sweep": [{"zip": {"road.left.start_s": [0.5, 1e5]}}]"#)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("run 1: road.left.start_s") && e.contains("-86400 to 86400 s"),
        "{e}"
    );
    let e = study(r#""sweep": [{"grid": {"speed_m_s": {"linspace": [10, 140, 2]}}}]"#)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("run 1: speed_m_s") && e.contains("to 138.88888 m/s"),
        "{e}"
    );
    // The ends are legal.
    let s = study(r#""sweep": [{"grid": {"speed_kmh": [500], "t_max_s": [86400], "road.amplitude_m": [-1, 1]}}]"#)
            .unwrap();
    assert_eq!(s.run_count(), 2);
    let e = study(r#""ride": {"settle_s": -1}"#)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("ride.settle_s: -1 is out of range: expected a finite time from 0 to 86400 s"),
        "{e}"
    );
    // Random roads: the band and the spectral density have upper ends too.
    let iso = |extra: &str| {
        Study::from_json_str(
            &format!(
                r#"{{"name": "i", "vehicle": {{"preset": "gaz66"}}, "speed_kmh": 60, "t_max_s": 1,
                    "road": {{"kind": "iso8608", {extra}}}}}"#
            ),
            Path::new("i.json"),
        )
    };
    let e = iso(r#""gd_n0_m3": 2"#).unwrap_err().to_string();
    assert!(
        e.contains("road.gd_n0_m3") && e.contains("at most 1 m^3"),
        "{e}"
    );
    let e = iso(r#""class": "C", "band_cycles_per_m": [0.01, 1e4]"#)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("road.band_cycles_per_m[1]") && e.contains("1000 cycles/m"),
        "{e}"
    );
}

#[test]
fn costly_or_pointless_values_warn_with_their_estimate() {
    assert!(study("").unwrap().warnings().is_empty());
    // 60 km/h for 5 s reaches 83.3 m: an obstacle at 100 m is never met.
    let s = Study::from_json_str(
        r#"{"name": "b", "vehicle": {"preset": "gaz66"}, "speed_kmh": 60, "t_max_s": 5,
               "road": {"kind": "bump", "height_m": 0.1, "length_m": 0.5, "start_m": 100},
               "sweep": [{"grid": {"t_max_s": [5, 5.5, 7]}}]}"#,
        Path::new("b.json"),
    )
    .unwrap();
    let w: Vec<String> = s.warnings().iter().map(|w| w.to_string()).collect();
    assert_eq!(w.len(), 1, "{w:?}");
    // 7 s reaches 116.7 m: runs 0 and 1 only.
    assert!(w[0].starts_with("road: 2 runs (worst: run 0)"), "{}", w[0]);
    // 5 s on a 7 m sine at 60 km/h: 8 * 83.3 / 7 = 95 events at most, no warning; a day:
    // 86400 s / 8 ms = 1.08e7 steps, but still 8 * 16.7 / 7 = 19 events per second of
    // simulated time (the chatter guard's window), no event warning.
    let s = study(r#""sweep": [{"grid": {"t_max_s": [86400]}}]"#).unwrap();
    let w: Vec<String> = s.warnings().iter().map(|w| w.to_string()).collect();
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(w[0].contains("up to 1.1e7 integration steps"), "{}", w[0]);
    // A 1 mm sine at 60 km/h: 8 * 16.67 / 0.001 = 1.3e5 events per second.
    let short = study(r#""sweep": [{"grid": {"road.wavelength_m": [0.001]}}]"#).unwrap();
    let w: Vec<String> = short.warnings().iter().map(|w| w.to_string()).collect();
    assert!(
        w.iter()
            .any(|w| w.contains("up to 1.3e5 contact events per 1 s of simulated time")),
        "{w:?}"
    );
    // Time series: 10 runs of 86400 / 0.5 + 1 samples of 1000 bytes are 1.73 GB.
    let ts = s.time_series_warning(10, 0.5, 1000).unwrap().to_string();
    assert!(
        ts.contains("up to 172801 samples") && ts.contains("1.7 GB"),
        "{ts}"
    );
    assert!(
        study("")
            .unwrap()
            .time_series_warning(10, 0.001, 100)
            .is_none()
    );
}

#[test]
fn a_settle_time_past_a_run_warns_that_the_steady_state_is_nan() {
    // Runs of 1 and 6 s: the 1 s run has no steady-state window after 5 s.
    let s = study(r#""ride": {"settle_s": 5}, "sweep": [{"grid": {"t_max_s": [6, 1]}}]"#).unwrap();
    let w: Vec<String> = s.warnings().iter().map(|w| w.to_string()).collect();
    assert_eq!(
        w,
        [
            "ride.settle_s: 5 s is not below t_max_s, 1 s (run 1, the run with the least time after settle_s): the steady-state ride metrics (ss_wk_*) of such runs will be NaN; give a smaller settle_s or a longer t_max_s"
        ]
    );
    // Settling shorter than every run, or no ride metrics: no warning.
    assert!(
        study(r#""ride": {"settle_s": 0.5}"#)
            .unwrap()
            .warnings()
            .is_empty()
    );
    assert!(
        study(r#""sweep": [{"grid": {"t_max_s": [1]}}]"#)
            .unwrap()
            .warnings()
            .is_empty()
    );
}

#[test]
fn a_value_repeated_in_an_axis_warns_that_its_runs_repeat() {
    let s = study(r#""sweep": [{"grid": {"speed_kmh": [40, 40]}}, {"grid": {"t_max_s": {"logspace": [2, 2, 3]}}}]"#)
        .unwrap();
    let w: Vec<String> = s.warnings().iter().map(|w| w.to_string()).collect();
    assert_eq!(
        w,
        [
            "sweep[0].grid.speed_kmh: 40 is given 2 times, so its runs are repeated with identical results: remove the repeated values",
            "sweep[1].grid.t_max_s: 2 is given 3 times, so its runs are repeated with identical results: remove the repeated values",
        ]
    );
    assert!(
        study(r#""sweep": [{"grid": {"speed_kmh": [40, 50]}}]"#)
            .unwrap()
            .warnings()
            .is_empty()
    );
}

#[test]
fn a_bad_value_from_a_vehicle_file_names_the_vehicle_file() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("neg.toml"),
        "preset = \"gaz66\"\nm_b = -5\n",
    )
    .unwrap();
    let path = dir.path().join("s.json");
    let text = format!(
        "{{{}}}",
        BASE.replace(r#"{"preset": "gaz66"}"#, r#"{"file": "neg.toml"}"#)
    );
    let e = Study::from_text(&text, &path, &[]).unwrap_err().to_string();
    let origin = format!(
        "run 0: vehicle.m_b (from the vehicle file {}):",
        dir.path().join("neg.toml").display()
    );
    assert!(e.contains(&origin), "{e}");
    // A value the study sets on top of the file is the study's.
    let text = text.replace(r#""file": "neg.toml""#, r#""file": "neg.toml", "m_b": -6"#);
    let e = Study::from_text(&text, &path, &[]).unwrap_err().to_string();
    assert!(
        e.contains("run 0: vehicle.m_b (from the base study):"),
        "{e}"
    );
}

#[test]
fn a_run_off_the_published_sine_study_names_the_key_in_a_clause() {
    let base = r#"{"name": "p", "vehicle": {"preset": "gaz66"},
        "road": {"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.5},
        "speed_kmh": 60, "t_max_s": 5}"#;
    let why = |text: &str| {
        Study::from_json_str(text, Path::new("p.json"))
            .unwrap()
            .run(0)
            .unwrap()
            .differs_from_published_sine()
    };
    assert_eq!(why(base), None);
    assert_eq!(
        why(&base.replace(r#""preset": "gaz66""#, r#""preset": "gaz66", "c_tf": 5000"#)).unwrap(),
        "`vehicle.c_tf` is 5000, the reference vehicle's is 1500 (preset gaz66)"
    );
    assert_eq!(
        why(&base.replace(r#""t_max_s": 5"#, r#""t_max_s": 1"#)).unwrap(),
        "`t_max_s` is 1 s, the published runs last 5 s"
    );
}

#[test]
fn a_truncated_run_tabulates_only_the_road_it_meets() {
    let s = Study::from_json_str(
            r#"{"name": "i", "vehicle": {"preset": "gaz66"}, "speed_m_s": 20, "t_max_s": 100,
               "road": {"kind": "sum", "parts": [{"kind": "iso8608", "class": "C", "start_m": 5},
                                                  {"kind": "bump", "height_m": 0.1, "length_m": 1}]}}"#,
            Path::new("i.json"),
        )
        .unwrap();
    let run = s.run(0).unwrap();
    let short = run.truncated(2.0);
    let length = |r: &RunSpec| match &r.road {
        RoadSpec::Sum(p) => match &p[0] {
            RoadSpec::Iso8608 { length_m, .. } => *length_m,
            other => panic!("{other:?}"),
        },
        other => panic!("{other:?}"),
    };
    // (V t - x0) + 1 m of margin.
    assert_eq!(length(&run), 20.0 * 100.0 - 5.0 + 1.0);
    assert_eq!(
        (short.t_max_s, length(&short)),
        (2.0, 20.0 * 2.0 - 5.0 + 1.0)
    );
    assert_eq!(run.truncated(500.0), run);
}

#[test]
fn no_sweep_is_one_base_run() {
    let s = study("").unwrap();
    assert_eq!(s.run_count(), 1);
    assert!(s.axes().is_empty());
    let r = s.run(0).unwrap();
    assert_eq!(r.speed_kmh(), 60.0);
    assert_eq!(r.speed_m_s, 60.0 / 3.6);
    assert_eq!(r.vehicle, Vehicle::gaz66());
    assert_eq!(left(&r), right(&r));
    assert_eq!(left(&r).start_m(), 0.5 * 60.0 / 3.6);
    assert!(r.axis_values.is_empty());
    let m = s.run(1).unwrap_err().to_string();
    assert!(
        m.contains("run 1 does not exist: the study has 1 runs"),
        "{m}"
    );
}

#[test]
fn axis_values_land_in_the_run() {
    let s = study(r#""sweep": [{"grid": {"vehicle.k_tf": [100000, 200000], "road.right.amplitude_m": [0.01], "t_max_s": [2]}}]"#).unwrap();
    assert_eq!(
        s.axes(),
        ["vehicle.k_tf", "road.right.amplitude_m", "t_max_s"]
    );
    assert_eq!(s.axis_units(), ["N/m", "m", "s"]);
    let r = s.run(1).unwrap();
    assert_eq!(r.vehicle.k_tf, 200000.0);
    assert_eq!(r.vehicle.k_tr, Vehicle::gaz66().k_tr);
    assert_eq!(amplitude(right(&r)), 0.01);
    assert_eq!(amplitude(left(&r)), 0.065);
    assert_eq!(r.t_max_s, 2.0);
    assert_eq!(r.axis_values, [Some(200000.0), Some(0.01), Some(2.0)]);
}

#[test]
fn start_in_seconds_uses_the_run_speed() {
    let s = study(r#""sweep": [{"grid": {"speed_kmh": [36, 72]}}, {"grid": {"speed_m_s": [5]}}, {"grid": {"road.left.start_m": [3]}}]"#).unwrap();
    assert_eq!(s.run_count(), 4);
    assert_eq!(s.axes(), ["speed_kmh", "speed_m_s", "road.left.start_m"]);
    let starts: Vec<f64> = (0..4).map(|i| left(&s.run(i).unwrap()).start_m()).collect();
    assert!(
        (starts[0] - 5.0).abs() < 1e-12 && (starts[1] - 10.0).abs() < 1e-12,
        "{starts:?}"
    );
    assert_eq!(starts[2], 2.5);
    assert_eq!(starts[3], 3.0);
    let r = s.run(2).unwrap();
    assert_eq!(r.speed_m_s, 5.0);
    assert_eq!(r.axis_values, [None, Some(5.0), None]);
    assert_eq!(right(&s.run(3).unwrap()).start_m(), 0.5 * 60.0 / 3.6);
    let r = s.run(1).unwrap();
    assert_eq!(r.speed_kmh(), 72.0);
}

#[test]
fn setting_start_s_replaces_a_base_start_m() {
    let text = r#"{"name": "t", "vehicle": {"preset": "gaz66"}, "speed_m_s": 10, "t_max_s": 1,
            "road": {"kind": "parabolic_pulse", "amplitude_m": 0.05, "wavelength_m": 0.6, "start_m": 4,
                     "right": {"start_s": 1}},
            "sweep": [{"grid": {"road.start_s": [2]}}, {"grid": {"speed_kmh": [36]}}]}"#;
    let s = Study::from_json_str(text, Path::new("t.json")).unwrap();
    let r = s.run(0).unwrap();
    assert_eq!((left(&r).start_m(), right(&r).start_m()), (20.0, 10.0));
    assert_eq!(r.road.kind(), RoadKind::ParabolicPulse);
    let r = s.run(1).unwrap();
    assert_eq!(r.speed_kmh(), 36.0);
    assert!((r.speed_m_s - 10.0).abs() < 1e-12);
    assert_eq!(left(&r).start_m(), 4.0);
    let road = r.build_road();
    let (z, _) = road
        .right
        .eval(right(&r).start_m() + 0.3, ridesweep_core::Side::After);
    assert!((z - 0.05).abs() < 1e-12);
}

/// Stiffnesses each in range but that cannot carry the truck: `k_tf = 1` N/m ran with 5680 m
/// strokes and `k_lf = 1e-300` gave a static load of 6.6e-286 N, both `ok`. The static
/// deflection is checked against the weight; the preset's 2.3 cm and 1.1 cm pass.
#[test]
fn stiffnesses_that_cannot_carry_the_weight_are_refused() {
    let m = study(r#""sweep": [{"grid": {"vehicle.k_tf": [1]}}]"#)
        .unwrap_err()
        .to_string();
    assert!(
        m.contains("vehicle.k_tf") && m.contains("deflects the suspension by at most 1 m"),
        "{m}"
    );
    let m = study(r#""sweep": [{"grid": {"vehicle.k_lf": [8e5, 1e-300]}}]"#)
        .unwrap_err()
        .to_string();
    assert!(
        m.contains("run 1: vehicle.k_lf") && m.contains("deflects the tyre by at most 0.5 m"),
        "{m}"
    );
    // The front body share over two springs, 5680 N: 5681 N/m holds it within 1 m, 5679 not.
    let g = ridesweep_core::model::G_M_PER_S2;
    let v = Vehicle::gaz66();
    let share = v.m_b * g * v.a2 / (v.a1 + v.a2) / 2.0;
    assert!((share - 5680.0).abs() < 1.0, "{share}");
    // A speed greater than zero that the core sees as 0 m/s failed every run at run time.
    let m = study(r#""sweep": [{"grid": {"speed_kmh": [5e-324]}}]"#)
        .unwrap_err()
        .to_string();
    assert!(m.contains("expected a finite speed from 0.001 km/h"), "{m}");
    let k = |k: f64| format!(r#""sweep": [{{"grid": {{"vehicle.k_tf": [{k}]}}}}]"#);
    assert!(study(&k(share * 1.001)).is_ok());
    assert!(study(&k(share * 0.999)).is_err());
}

#[test]
fn every_run_is_validated_before_the_study_loads() {
    let m = study(r#""sweep": [{"grid": {"speed_kmh": [40, 50]}}, {"grid": {"speed_kmh": {"linspace": [-10, 50, 7]}}}]"#).unwrap_err().to_string();
    assert!(m.contains("studies/t.json: run 2: speed_kmh (from sweep[1].grid): `speed_kmh` = -10: expected a finite speed from 0.001 km/h (a metre an hour) to 500 km/h"), "{m}");
    let m = study(
        r#""sweep": [{"zip": {"vehicle.c_tf": [10, 0, -1], "vehicle.k_tf": [1e5, 2e5, 3e5]}}]"#,
    )
    .unwrap_err()
    .to_string();
    assert!(m.contains("run 2: vehicle.c_tf (from sweep[0].zip): vehicle parameter `c_tf` = -1 N s/m: expected a finite value of zero or more"), "{m}");
    let m = study(r#""sweep": [{"grid": {"road.right.wavelength_m": [1, 0]}}]"#)
        .unwrap_err()
        .to_string();
    assert!(
        m.contains("run 1: road.right.wavelength_m (from sweep[0].grid): `wavelength_m` = 0"),
        "{m}"
    );
    let m = study(r#""sweep": [{"sample": {"n": 10, "method": "uniform", "seed": 3, "ranges": {"t_max_s": [-1, 0]}}}]"#).unwrap_err().to_string();
    // The ends of a sample range are checked before any point is drawn.
    assert!(
        m.contains("sweep[0].sample.ranges.t_max_s: sample range [-1, 0]: `t_max_s` = -1"),
        "{m}"
    );
    let text = BASE.replace("\"speed_kmh\": 60", "\"speed_kmh\": -60");
    let m = err(&format!("{{{text}}}"));
    assert!(
        m.contains("run 0: speed_kmh (from the base study): `speed_kmh` = -60"),
        "{m}"
    );
    // An invalid base value that every run replaces is never used.
    let s = Study::from_json_str(
        &format!("{{{text}, \"sweep\": [{{\"grid\": {{\"speed_m_s\": [3]}}}}]}}"),
        Path::new("t.json"),
    );
    assert_eq!(s.unwrap().run(0).unwrap().speed_m_s, 3.0);
}

/// Reported: serde's words leaked Rust's types ("expected f64", "expected u64", "expected
/// internally tagged enum TyreFile"), and a point tyre's extra key was named as `tyre`.
#[test]
fn shape_errors_say_what_the_file_should_hold_in_its_own_words() {
    let m = err(&format!("{{{}, \"tyre\": \"point\"}}", BASE));
    assert!(
        m.starts_with(r#"studies/x.json: tyre: invalid type: string "point", expected a tyre: {"envelope": "point"} or {"envelope": "moving_average", "length_m": 0.3}"#),
        "{m}"
    );
    let m = err(&format!(
        "{{{}, \"tyre\": {{\"envelope\": \"point\", \"length_m\": 0.3}}}}",
        BASE
    ));
    assert!(
        m.starts_with("studies/x.json: tyre.length_m: unknown field `length_m`"),
        "{m}"
    );
    let m = err(&format!(
        "{{{}, \"sweep\": [{{\"grid\": {{\"speed_kmh\": {{\"linspace\": [40, 50, 1.5]}}}}}}]}}",
        BASE
    ));
    assert!(
        m.contains("sweep[0].grid.speed_kmh.linspace[2]: invalid type: floating point `1.5`, expected a whole number (0, 1, 2, ...) written without a decimal point"),
        "{m}"
    );
    let m = err(&format!("{{{}}}", BASE.replace("5.0", "\"5\"")));
    assert!(
        m.contains("t_max_s: invalid type: string \"5\", expected a number"),
        "{m}"
    );
    assert!(!m.contains("f64"), "{m}");
}

#[test]
fn shape_errors_name_the_key_path() {
    let m = err(&format!("{{{}}}", BASE.replace("0.065", "\"a\"")));
    assert!(
        m.starts_with(
            "studies/x.json: road.amplitude_m: invalid type: string \"a\", expected a number"
        ),
        "{m}"
    );
    let m = err(&format!("{{{}, \"colour\": 1}}", BASE));
    assert!(
        m.contains("studies/x.json: colour: unknown field `colour`, expected one of `name`"),
        "{m}"
    );
    let m = err(&format!(
        "{{{}}}",
        BASE.replace(
            "\"preset\": \"gaz66\"",
            "\"preset\": \"gaz66\", \"k_tx\": 1"
        )
    ));
    assert!(
        m.contains("vehicle.k_tx: unknown field `k_tx` (did you mean `k_tf`?), expected one of `preset`, `file`, `m_b`"),
        "{m}"
    );
    let m = err(&format!("{{{}}}", BASE.replace("sine", "square")));
    assert!(
            m.contains("road.kind: unknown variant `square`, expected one of `sine`, `parabolic_pulse`, `iso8608`, `measured`, `bump`, `step`, `pothole`, `ramp`, `sum`"),
            "{m}"
        );
    let m = err(&format!(
        "{{{}, \"sweep\": [{{\"grid\": {{\"speed_kmh\": [1, \"x\"]}}}}]}}",
        BASE
    ));
    assert!(
        m.contains("sweep[0].grid.speed_kmh[1]: invalid type: string \"x\", expected a number"),
        "{m}"
    );
    let m = err(&format!("{{{}}}", BASE.replace(", \"t_max_s\": 5.0", "")));
    assert!(
        m.starts_with("studies/x.json: missing field `t_max_s`"),
        "{m}"
    );
    let m = err("[1, 2]");
    assert!(
        m.starts_with("studies/x.json: invalid type: sequence, expected a study: a JSON object"),
        "{m}"
    );
    let m = err(&format!(
        "{{{}}}",
        BASE.replace("{\"preset\": \"gaz66\"}", "[\"gaz66\"]")
    ));
    assert_eq!(
        m,
        "studies/x.json: vehicle: invalid type: sequence, expected an object"
    );
}

#[test]
fn semantic_errors_say_what_to_do() {
    let m = err("{\n  \"name\": \"x\"\n  \"t_max_s\": 1\n}");
    assert_eq!(
        m,
        "studies/x.json: invalid JSON at line 3 column 3: expected `,` or `}`; fix the JSON syntax"
    );
    let m = err(&format!("{{{}, \"speed_m_s\": 3}}", BASE));
    assert!(
        m.contains("speed_m_s: both `speed_kmh` and `speed_m_s` are given: keep only one of them"),
        "{m}"
    );
    let m = err(&format!("{{{}}}", BASE.replace("\"speed_kmh\": 60,", "")));
    assert_eq!(
        m,
        "studies/x.json: missing: give `speed_kmh` or `speed_m_s`"
    );
    let m = err(&format!(
        "{{{}}}",
        BASE.replace("\"preset\": \"gaz66\"", "\"preset\": \"gaz67\"")
    ));
    assert_eq!(
        m,
        "studies/x.json: vehicle.preset: unknown vehicle preset `gaz67`: use one of gaz66"
    );
    let m = err(&format!(
        "{{{}}}",
        BASE.replace(
            "\"amplitude_m\": 0.065,",
            "\"left\": {\"amplitude_m\": 0.1},"
        )
    ));
    assert!(m.contains("road.amplitude_m: missing: give `road.amplitude_m` for both tracks, or `road.left.amplitude_m` and `road.right.amplitude_m`"), "{m}");
    let m = err(&format!(
        "{{{}}}",
        BASE.replace("\"start_s\": 0.5", "\"start_s\": 0.5, \"start_m\": 1")
    ));
    assert!(
        m.contains("road.start_m: both `start_s` and `start_m` are given"),
        "{m}"
    );
    let m = err(&format!(
        "{{{}, \"sweep\": [{{\"grid\": {{\"vehicle.k_tx\": [1]}}}}]}}",
        BASE
    ));
    assert_eq!(
        m,
        "studies/x.json: sweep[0].grid.vehicle.k_tx: `vehicle.k_tx` is not a parameter that can be swept: did you mean `vehicle.k_tf`? Otherwise use one of vehicle.m_b, vehicle.m_c1, vehicle.m_c2, vehicle.j_bx, vehicle.j_by, vehicle.j_c1, vehicle.j_c2, vehicle.k_tf, vehicle.k_tr, vehicle.c_tf, vehicle.c_tr, vehicle.k_lf, vehicle.k_lr, vehicle.c_lf, vehicle.c_lr, vehicle.a1, vehicle.a2, vehicle.b, vehicle.c, vehicle.preset"
    );
    // Road paths: those of the road in use (a sine road here), not of every kind.
    let m = err(&format!(
        "{{{}, \"sweep\": [{{\"grid\": {{\"road.amplitud_m\": [1]}}}}]}}",
        BASE
    ));
    assert_eq!(
        m,
        "studies/x.json: sweep[0].grid.road.amplitud_m: `road.amplitud_m` is not a parameter that can be swept: did you mean `road.amplitude_m`? Otherwise use one of road.amplitude_m, road.wavelength_m, road.start_s, road.start_m, road.left.amplitude_m, road.left.wavelength_m, road.left.start_s, road.left.start_m, road.right.amplitude_m, road.right.wavelength_m, road.right.start_s, road.right.start_m"
    );
    // Nothing near: the list alone.
    let m = err(&format!(
        "{{{}, \"sweep\": [{{\"grid\": {{\"road.height_m\": [1]}}}}]}}",
        BASE
    ));
    assert!(
        m.ends_with("`road.height_m` is not a parameter that can be swept: use one of road.amplitude_m, road.wavelength_m, road.start_s, road.start_m, road.left.amplitude_m, road.left.wavelength_m, road.left.start_s, road.left.start_m, road.right.amplitude_m, road.right.wavelength_m, road.right.start_s, road.right.start_m"),
        "{m}"
    );
    // A misspelt key of a road object: the keys of its kind.
    let m = err(&format!(
        "{{{}}}",
        BASE.replace("amplitude_m", "amplitud_m")
    ));
    assert_eq!(
        m.split(" at line ").next().unwrap(),
        "studies/x.json: road.amplitud_m: unknown field `amplitud_m` of a `sine` road (did you mean `amplitude_m`?): a `sine` road takes kind, amplitude_m, wavelength_m, start_s, start_m, left, right"
    );
    assert!(m.contains(" at line 2 column "), "{m}");
    // Of a part of a sum, and of a track.
    let sum = BASE.replace(
        r#"{"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.5}"#,
        r#"{"kind": "sum", "parts": [{"kind": "bump", "height_m": 0.1, "length_m": 0.5, "left": {"hieght_m": 0.2}}]}"#,
    );
    let m = err(&format!("{{{sum}}}"));
    assert_eq!(
        m.split(" at line ").next().unwrap(),
        "studies/x.json: road.parts[0].left.hieght_m: unknown field `hieght_m` of the track of a `bump` road (did you mean `height_m`?): the track of a `bump` road takes height_m, length_m, start_s, start_m"
    );
    let m = err(&format!(
        "{{{}}}",
        BASE.replace("\"t_max_s\"", "\"t_maxs\"")
    ));
    assert!(
        m.starts_with("studies/x.json: t_maxs: unknown field `t_maxs` (did you mean `t_max_s`?), expected one of `name`, "),
        "{m}"
    );
    let m = err(&format!(
        "{{{}}}",
        BASE.replace("\"preset\"", "\"preset_name\"")
    ));
    assert!(
        m.starts_with(
            "studies/x.json: vehicle.preset_name: unknown field `preset_name`, expected one of"
        ),
        "nothing near: {m}"
    );
}

#[test]
fn the_hash_ignores_layout_and_key_order() {
    let a = study("").unwrap();
    let reordered = r#"{"t_max_s": 5.0, "speed_kmh": 60, "name": "t",
            "road": {"start_s": 0.5, "wavelength_m": 7.0, "amplitude_m": 0.065, "kind": "sine"},
            "vehicle": {"preset": "gaz66"}}"#;
    let b = Study::from_json_str(reordered, Path::new("other.json")).unwrap();
    assert_eq!(a.hash, b.hash);
    assert_eq!(a.hash.len(), 64);
    assert_eq!(a.document, b.document);
    // The description neither selects nor changes results: not hashed.
    let c = study(r#""description": "changed""#).unwrap();
    assert_eq!(a.hash, c.hash);
    assert_eq!(c.description.as_deref(), Some("changed"));
    assert_eq!(a.source_text(), format!("{{{BASE}}}"));
}

#[test]
fn the_hash_and_the_runs_follow_the_grid_axis_order() {
    let grid = |g: &str| study(&format!(r#""sweep": [{{"grid": {{{g}}}}}]"#)).unwrap();
    let a = grid(r#""speed_kmh": [40, 50], "road.amplitude_m": [0.03, 0.05, 0.08]"#);
    let b = grid(r#""road.amplitude_m": [0.03, 0.05, 0.08], "speed_kmh": [40, 50]"#);
    // The sorted documents are equal; the order is what tells them apart.
    assert_eq!(a.document, b.document);
    assert_ne!(a.hash, b.hash);
    assert_eq!(a.axis_order[0].axes, ["speed_kmh", "road.amplitude_m"]);
    // Run 1: speed fixed (outer), amplitude the second value; in b the other way round.
    assert_eq!(a.run(1).unwrap().axis_values, [Some(40.0), Some(0.05)]);
    assert_eq!(b.run(1).unwrap().axis_values, [Some(0.03), Some(50.0)]);
    // A single-axis grid records no order: its hash is that of the document alone.
    assert!(grid(r#""speed_kmh": [40, 50]"#).axis_order.is_empty());
}

#[test]
fn critical_speed_blocks_keep_the_file_axis_order() {
    let s = study(
        r#""sweep": [{"grid": {"road.wavelength_m": [6, 8], "road.amplitude_m": [0.03, 0.05]},
                "critical_speed": {"speed_kmh": [20, 80]}}]"#,
    )
    .unwrap();
    let c = &s.critical_blocks()[0];
    assert_eq!(c.axes(), ["road.wavelength_m", "road.amplitude_m"]);
    // Wavelength is the outer loop: combination 1 keeps the first wavelength.
    assert_eq!(
        c.combination(1).unwrap().axis_values,
        [Some(6.0), Some(0.05)]
    );
    let at = c.study_at(30.0).unwrap();
    assert_eq!(at.axes(), ["road.wavelength_m", "road.amplitude_m"]);
    assert_eq!(at.run(1).unwrap().axis_values, [Some(6.0), Some(0.05)]);
}

#[test]
fn a_critical_speed_tolerance_must_be_below_the_search_interval() {
    // A tolerance at least hi - lo never bisects: a scanned speed would be reported.
    let e = study(
        r#""sweep": [{"critical_speed": {"speed_kmh": [20, 100], "tolerance_kmh": 1000, "scan_points": 3}}]"#,
    )
    .unwrap_err()
    .to_string();
    assert_eq!(
        e,
        "studies/t.json: sweep[0].critical_speed.tolerance_kmh: tolerance_kmh 1000 is not below the search interval speed_kmh[1] - speed_kmh[0] = 80 km/h: give a tolerance below 80 km/h or widen speed_kmh"
    );
    let e =
        study(r#""sweep": [{"critical_speed": {"speed_kmh": [20, 100], "tolerance_kmh": 80}}]"#)
            .unwrap_err()
            .to_string();
    assert!(
        e.contains("critical_speed.tolerance_kmh: tolerance_kmh 80 is not below"),
        "{e}"
    );
    assert!(
        study(r#""sweep": [{"critical_speed": {"speed_kmh": [20, 100], "tolerance_kmh": 79}}]"#)
            .is_ok()
    );
}

#[test]
fn speed_in_kmh_is_reported_exactly() {
    let s = study(r#""sweep": [{"grid": {"speed_kmh": {"range": [1, 200, 1]}}}]"#).unwrap();
    for r in s.runs(0..s.run_count()) {
        let r = r.unwrap();
        assert_eq!(r.speed_kmh(), r.axis_values[0].unwrap());
    }
}

fn repo(dir: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(dir)
}

#[test]
fn every_bad_study_is_refused_with_its_message() {
    let dir = repo("tests/bad_studies");
    let expected: serde_json::Map<String, Value> =
        serde_json::from_str(&std::fs::read_to_string(dir.join("expected.json")).unwrap()).unwrap();
    let mut files: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.ends_with(".json") && n != "expected.json")
        .collect();
    files.sort();
    let listed: Vec<&String> = expected.keys().collect();
    assert_eq!(
        files.iter().collect::<Vec<_>>(),
        listed,
        "every bad study needs an entry in expected.json"
    );
    for (name, wanted) in &expected {
        // The study's own path (data files are found beside it), shown as given.
        let path = dir.join(name);
        let text = std::fs::read_to_string(&path).unwrap();
        let message = match Study::from_json_str(&text, &path) {
            Ok(s) => panic!("{name} loaded with {} runs", s.run_count()),
            Err(e) => e.to_string(),
        };
        if std::env::var_os("RIDESWEEP_PRINT_BAD").is_some() {
            println!("{name}: {message}");
        }
        for w in wanted.as_array().unwrap() {
            let w = w.as_str().unwrap();
            assert!(message.contains(w), "{name}: `{w}` is not in: {message}");
        }
        assert!(!message.ends_with('.'), "{message}");
        let prefix = format!("{}: ", path.display());
        assert!(message.starts_with(&prefix), "{message}");
    }
    let m = Study::load(&dir.join("no_such_file.json"))
        .unwrap_err()
        .to_string();
    assert!(
        m.contains("no_such_file.json: cannot read the study file"),
        "{m}"
    );
}

/// A study or vehicle file that is a device or a FIFO was read forever (`/dev/zero` filled the
/// memory at 350 MB/s, a FIFO blocked): only regular files are read.
#[test]
fn a_device_or_fifo_is_not_read_as_a_study_or_vehicle_file() {
    let m = Study::load(Path::new("/dev/zero")).unwrap_err().to_string();
    assert_eq!(
        m,
        "/dev/zero: cannot read the study file: not a regular file (a directory, FIFO or device)"
    );
    let tmp = tempfile::tempdir().unwrap();
    let fifo = tmp.path().join("fifo.json");
    let made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap();
    assert!(made.success());
    let m = Study::load(&fifo).unwrap_err().to_string();
    assert!(
        m.ends_with("not a regular file (a directory, FIFO or device)"),
        "{m}"
    );
    let study = tmp.path().join("s.json");
    std::fs::write(
        &study,
        r#"{"name": "s", "vehicle": {"file": "/dev/zero"},
            "road": {"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.2},
            "speed_kmh": 60, "t_max_s": 1}"#,
    )
    .unwrap();
    let m = Study::load(&study).unwrap_err().to_string();
    assert!(
        m.contains("cannot read the vehicle file /dev/zero: not a regular file"),
        "{m}"
    );
}

#[test]
fn every_example_study_loads_and_expands() {
    let dir = repo("studies");
    let counts = [
        ("always-contact.json", 6),
        ("asymmetric.json", 18),
        ("bump-on-iso.toml", 9),
        ("centered.json", 1 + 2 * 3 * 4),
        ("critical-speed.json", 0),
        ("iso-class-c.json", 5),
        ("kerb.toml", 9),
        ("lhs.json", 1000),
        ("measured.json", 3),
        ("morris.json", 40 * 9),
        ("overnight.json", 1_000_000),
        ("paper-pulse.json", 10),
        ("paper-sine.json", 6),
        ("pothole.toml", 9),
        ("ride-comfort.json", 7),
        ("sobol.json", 256 * 10),
        ("tyre-and-class.toml", 2 * 3),
        ("tyre-envelope.json", 81),
        ("vehicle-sweep.toml", 24),
    ];
    let mut files: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.ends_with(".json") || n.ends_with(".toml"))
        .collect();
    files.sort();
    let mut listed = counts.map(|(n, _)| n);
    listed.sort();
    assert_eq!(files, listed, "every example needs a run count here");
    for (name, count) in counts {
        let s = Study::load(&dir.join(name)).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(s.run_count(), count, "{name}");
        assert_eq!(s.name, name.rsplit_once('.').unwrap().0);
        if count == 0 {
            // Searches only: nine combinations of amplitude and wavelength.
            assert_eq!(s.critical_blocks()[0].combination_count(), 9, "{name}");
            continue;
        }
        let last = s.run(count - 1).unwrap();
        assert_eq!(last.run_id, count - 1);
        assert_eq!(last.axis_values.len(), s.axes().len());
        assert_eq!(last.axis_texts.len(), s.axes().len());
        assert!(
            (0..s.axes().len())
                .all(|k| last.axis_values[k].is_some() != last.axis_texts[k].is_some()),
            "{name}"
        );
    }

    let sine = Study::load(&dir.join("paper-sine.json")).unwrap();
    assert_eq!(sine.axes(), ["speed_kmh"]);
    let speeds: Vec<f64> = sine.runs(0..6).map(|r| r.unwrap().speed_kmh()).collect();
    assert_eq!(speeds, [40.0, 50.0, 60.0, 70.0, 80.0, 90.0]);
    let r = sine.run(0).unwrap();
    assert_eq!(
        (
            r.road.kind(),
            amplitude(left(&r)),
            wavelength(left(&r)),
            r.t_max_s
        ),
        (RoadKind::Sine, 0.065, 7.0, 5.0)
    );
    assert!((left(&r).start_m() - 0.5 * 40.0 / 3.6).abs() < 1e-12);

    let pulse = Study::load(&dir.join("paper-pulse.json")).unwrap();
    let speeds: Vec<f64> = pulse.runs(0..10).map(|r| r.unwrap().speed_kmh()).collect();
    assert_eq!(
        speeds,
        [5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0, 45.0, 50.0]
    );
    assert_eq!(pulse.run(0).unwrap().road.kind(), RoadKind::ParabolicPulse);

    let asym = Study::load(&dir.join("asymmetric.json")).unwrap();
    let r = asym.run(1).unwrap();
    assert_eq!((amplitude(left(&r)), amplitude(right(&r))), (0.065, 0.03));
    assert!((right(&r).start_m() - 0.6 * 40.0 / 3.6).abs() < 1e-12);

    let vs = Study::load(&dir.join("vehicle-sweep.toml")).unwrap();
    assert_eq!(vs.axes(), ["vehicle.k_tf", "vehicle.c_tf", "speed_kmh"]);
    let r = vs.run(7).unwrap();
    assert_eq!(
        (r.vehicle.k_tf, r.vehicle.c_tf, r.speed_kmh()),
        (200000.0, 1250.0, 50.0)
    );

    let always = Study::load(&dir.join("always-contact.json")).unwrap();
    let r = always.run(2).unwrap();
    assert_eq!(r.contact, ContactModel::Always);
    assert_eq!(r.settings().contact, ContactModel::Always);
    assert_eq!(sine.run(2).unwrap().settings(), Settings::default());

    let iso = Study::load(&dir.join("iso-class-c.json")).unwrap();
    assert_eq!(iso.axes(), ["road.seed"]);
    assert_eq!(iso.axis_units(), ["1"]);
    let seeds: Vec<u64> = iso
        .runs(0..5)
        .map(|r| match r.unwrap().road {
            RoadSpec::Iso8608 {
                road,
                seed,
                length_m,
            } => {
                assert_eq!(road.gd_n0_m3, 256e-6);
                assert_eq!(
                    road.tracks,
                    TrackCorrelation::Correlated(Coherence::Isotropic { track_width_m: 1.8 })
                );
                assert!((road.start_m - 0.2 * 60.0 / 3.6).abs() < 1e-12);
                assert!((length_m - (5.0 * 60.0 / 3.6 - road.start_m + 1.0)).abs() < 1e-9);
                seed
            }
            other => panic!("{other:?}"),
        })
        .collect();
    let mut distinct = seeds.clone();
    distinct.dedup();
    assert_eq!(distinct.len(), 5, "{seeds:?}");

    let measured = Study::load(&dir.join("measured.json")).unwrap();
    let r = measured.run(0).unwrap();
    let RoadSpec::Measured {
        data,
        start_m,
        interpolation,
    } = &r.road
    else {
        panic!("{:?}", r.road)
    };
    assert_eq!(
        (data.x_m.len(), *start_m, *interpolation),
        (801, 0.0, Interpolation::Linear)
    );
    assert!(!data.tracks_identical());
    let road = r.build_road();
    assert!(!road.tracks_identical());
    // Level lead-in (the spline's ringing from the rough part dies out within metres).
    let (z, dz) = road.left.eval(2.0, ridesweep_core::Side::After);
    assert!(z.abs() < 1e-15 && dz.abs() < 1e-15, "{z} {dz}");

    let sum = Study::load(&dir.join("bump-on-iso.toml")).unwrap();
    assert_eq!(sum.axes(), ["road.parts[1].height_m", "speed_kmh"]);
    let r = sum.run(4).unwrap();
    let RoadSpec::Sum(parts) = &r.road else {
        panic!()
    };
    assert_eq!(parts[0].kind(), RoadKind::Iso8608);
    let (TrackSpec::Bump(b), _) = parts[1].tracks().unwrap() else {
        panic!()
    };
    assert_eq!(b.height_m, 0.05);
    assert!((b.start_m - 40.0 / 3.6).abs() < 1e-12);
    // Every speed meets the same random road.
    let seed_of = |r: &RunSpec| match &r.road {
        RoadSpec::Sum(p) => match p[0] {
            RoadSpec::Iso8608 { seed, .. } => seed,
            _ => panic!(),
        },
        _ => panic!(),
    };
    assert_eq!(seed_of(&sum.run(0).unwrap()), seed_of(&sum.run(8).unwrap()));

    let kerb = Study::load(&dir.join("kerb.toml")).unwrap();
    let r = kerb.run(3).unwrap();
    assert_eq!(
        r.road.tracks().unwrap(),
        (
            &TrackSpec::Step(Step::new(0.1, 2.0).unwrap()),
            &TrackSpec::Step(Step::new(0.0, 2.0).unwrap())
        )
    );
    let pothole = Study::load(&dir.join("pothole.toml")).unwrap();
    let r = pothole.run(8).unwrap();
    let (TrackSpec::Pothole(l), TrackSpec::Pothole(p)) = r.road.tracks().unwrap() else {
        panic!()
    };
    assert_eq!(
        (l.depth_m, p.depth_m, p.shape),
        (0.0, 0.09, PotholeShape::Rectangular)
    );

    let lhs = Study::load(&dir.join("lhs.json")).unwrap();
    let again = Study::load(&dir.join("lhs.json")).unwrap();
    assert_eq!(lhs.run(123).unwrap(), again.run(123).unwrap());
    let r = lhs.run(123).unwrap();
    assert!(
        (20.0..100.0).contains(&r.speed_kmh()) && (150000.0..350000.0).contains(&r.vehicle.k_tf)
    );
}

fn iso(r: &RunSpec) -> (Iso8608, u64, f64) {
    match &r.road {
        RoadSpec::Iso8608 {
            road,
            seed,
            length_m,
        } => (*road, *seed, *length_m),
        other => panic!("{other:?}"),
    }
}

#[test]
fn random_road_settings_sweep_by_path() {
    let text = r#"{"name": "t", "vehicle": {"preset": "gaz66", "b": 0.8}, "speed_kmh": 36, "t_max_s": 2,
            "road": {"kind": "iso8608", "class": "C", "seed": 4, "tracks": "correlated", "start_m": 3, "harmonics": 200},
            "sweep": [{"grid": {"road.gd_n0_m3": [1e-4], "road.band_cycles_per_m[1]": [3], "road.harmonics": [100], "road.exponent": [2.5]}},
                      {"grid": {"road.seed": [4, 5], "speed_kmh": [18, 36]}},
                      {"grid": {"road.track_width_m": [1.5], "road.start_s": [0.5]}}]}"#;
    let s = Study::from_json_str(text, Path::new("t.json")).unwrap();
    assert_eq!(s.run_count(), 6);
    assert_eq!(
        s.axis_units(),
        ["m^3", "cycles/m", "1", "1", "1", "km/h", "m", "s"]
    );
    let (road, seed, length) = iso(&s.run(0).unwrap());
    assert_eq!(road.gd_n0_m3, 1e-4, "setting gd_n0_m3 replaces the class");
    assert_eq!(road.band_cycles_per_m, [0.01, 3.0]);
    assert_eq!((road.harmonics, road.exponent), (100, 2.5));
    assert_eq!(
        road.tracks,
        TrackCorrelation::Correlated(Coherence::Isotropic { track_width_m: 1.6 })
    );
    assert_eq!((road.start_m, length), (3.0, 10.0 * 2.0 - 3.0 + 1.0));
    // The run seed depends on the study seed and the road's place only.
    let seeds: Vec<u64> = (1..5).map(|i| iso(&s.run(i).unwrap()).1).collect();
    assert_eq!(seeds[0], seed);
    assert_eq!(seeds[0], seeds[1]);
    assert_eq!(seeds[2], seeds[3]);
    assert_ne!(seeds[0], seeds[2]);
    // Pinned: the derivation of the module documentation.
    assert_eq!(seed, SplitMix64::new(seed_key("road") ^ 4).next_u64());
    assert_eq!(
        seed_key("road"),
        0xf262_d708_7033_563b,
        "{:#x}",
        seed_key("road")
    );
    let (road, _, _) = iso(&s.run(5).unwrap());
    assert_eq!(road.harmonics, 200);
    assert_eq!(road.start_m, 5.0);
    assert_eq!(
        road.tracks,
        TrackCorrelation::Correlated(Coherence::Isotropic { track_width_m: 1.5 })
    );
    let built = s.run(5).unwrap().build_road();
    assert!(!built.tracks_identical());
    assert_eq!(built.left.zero_before_m(), 5.0);
}

#[test]
fn sums_take_settings_by_part_and_seeds_by_place() {
    let text = r#"{"name": "t", "vehicle": {"preset": "gaz66"}, "speed_m_s": 10, "t_max_s": 2,
            "road": {"kind": "sum", "parts": [
                {"kind": "bump", "height_m": 0.05, "length_m": 0.5, "start_m": 4, "left": {"height_m": 0.07}},
                {"kind": "iso8608", "class": "B", "seed": 1},
                {"kind": "sum", "parts": [{"kind": "iso8608", "class": "B", "seed": 1}, {"kind": "ramp", "height_m": 0.1, "length_m": 2}]}
            ]},
            "sweep": [{"grid": {"road.parts[0].left.height_m": [0.08], "road.parts[2].parts[1].height_m": [0.2]}},
                      {"grid": {"road.parts[1].seed": [2]}}]}"#;
    let s = Study::from_json_str(text, Path::new("t.json")).unwrap();
    assert_eq!(
        s.axes(),
        [
            "road.parts[0].left.height_m",
            "road.parts[2].parts[1].height_m",
            "road.parts[1].seed"
        ]
    );
    let parts = |r: &RunSpec| match &r.road {
        RoadSpec::Sum(p) => p.clone(),
        other => panic!("{other:?}"),
    };
    let r = s.run(0).unwrap();
    let p = parts(&r);
    let (TrackSpec::Bump(l), TrackSpec::Bump(rt)) = p[0].tracks().unwrap() else {
        panic!()
    };
    assert_eq!((l.height_m, rt.height_m), (0.08, 0.05));
    let RoadSpec::Sum(inner) = &p[2] else {
        panic!()
    };
    let (TrackSpec::Ramp(ramp), _) = inner[1].tracks().unwrap() else {
        panic!()
    };
    assert_eq!(ramp.height_m, 0.2);
    // Two random roads with one study seed at two places are two roads.
    let (_, a, _) = match &p[1] {
        RoadSpec::Iso8608 {
            road,
            seed,
            length_m,
        } => (road, *seed, length_m),
        _ => panic!(),
    };
    let b = match &inner[0] {
        RoadSpec::Iso8608 { seed, .. } => *seed,
        _ => panic!(),
    };
    assert_ne!(a, b);
    let c = match &parts(&s.run(1).unwrap())[1] {
        RoadSpec::Iso8608 { seed, .. } => *seed,
        _ => panic!(),
    };
    assert_ne!(a, c);
    let road = r.build_road();
    assert!(!road.tracks_identical(), "the bump differs per track");
    let (z, _) = road.left.eval(4.25, ridesweep_core::Side::After);
    let (zr, _) = road.right.eval(4.25, ridesweep_core::Side::After);
    assert!((z - zr - 0.03).abs() < 1e-12, "{z} {zr}");
    let mut kinks = vec![];
    road.left.kinks(f64::NEG_INFINITY, 100.0, &mut kinks);
    assert!(kinks.contains(&4.0) && kinks.contains(&4.5) && kinks.contains(&2.0));

    // Paths that this road does not have.
    for (axis, hint) in [
        ("road.parts[5].height_m", "road.parts[0].height_m"),
        ("road.parts[1].height_m", "road.parts[1].seed"),
        (
            "road.parts[1].left.start_s",
            "road.parts[2].parts[1].left.height_m",
        ),
        ("road.height_m", "road.parts[0].length_m"),
    ] {
        let bad = text.replace("road.parts[1].seed", axis);
        let m = Study::from_json_str(&bad, Path::new("t.json"))
            .unwrap_err()
            .to_string();
        assert!(
            m.contains(&format!("`{axis}` is not a parameter that can be swept"))
                && m.contains(hint),
            "{m}"
        );
    }
    // A sum of parts that are the same on both tracks is one shared profile.
    let same = r#"{"name": "t", "vehicle": {"preset": "gaz66"}, "speed_m_s": 10, "t_max_s": 2,
            "road": {"kind": "sum", "parts": [{"kind": "iso8608", "class": "A"}, {"kind": "step", "height_m": 0.02, "start_m": 1}]}}"#;
    let s = Study::from_json_str(same, Path::new("t.json")).unwrap();
    assert!(s.run(0).unwrap().build_road().tracks_identical());
}

#[test]
fn road_objects_refuse_keys_of_other_kinds() {
    let m = |road: &str| {
        let text = format!(
            r#"{{"name": "t", "vehicle": {{"preset": "gaz66"}}, "speed_m_s": 10, "t_max_s": 2, "road": {road}}}"#
        );
        Study::from_json_str(&text, Path::new("t.json"))
            .map(|_| String::new())
            .unwrap_or_else(|e| e.to_string())
    };
    let e = m(r#"{"kind": "iso8608", "class": "A", "left": {"start_m": 1}}"#);
    assert!(
        e.contains("road.left: `left` is not a setting of a `iso8608` road"),
        "{e}"
    );
    // A key the track cannot hold at all named no key: "the track of a `measured` road
    // takes  at line 1 column 108".
    for road in [
        r#"{"kind": "measured", "file": "p.csv", "left": {"interpolation": "cubic"}}"#,
        r#"{"kind": "iso8608", "class": "A", "right": {"seed": 3}}"#,
    ] {
        let e = m(road);
        assert!(
            e.contains("road has no per-track settings: `")
                && e.contains("` is not a setting of a `")
                && !e.contains("takes  "),
            "{e}"
        );
    }
    let e = m(r#"{"kind": "step", "height_m": 0.1, "left": {"length_m": 1}}"#);
    assert!(
            e.contains("road.left.length_m: `length_m` is not a setting of a `step` road: use height_m, start_s, start_m"),
            "{e}"
        );
    let e = m(r#"{"kind": "sum", "parts": [{"kind": "bump", "height_m": 0.1}]}"#);
    assert!(
        e.contains(
            "road.parts[0].length_m: missing: give `road.parts[0].length_m` for both tracks"
        ),
        "{e}"
    );
    let e = m(r#"{"kind": "sum", "parts": [[1, 2]]}"#);
    assert!(
        e.contains("road.parts[0]: invalid type: sequence, expected an object"),
        "{e}"
    );
    let e = m(r#"{"kind": "iso8608"}"#);
    assert!(
        e.contains("road: missing: give `class` or `gd_n0_m3`"),
        "{e}"
    );
    let e = m(r#"{"kind": "measured"}"#);
    assert!(
        e.contains("road.file: missing: a `measured` road needs `file`"),
        "{e}"
    );
    let e = m(r#"{"kind": "iso8608", "class": "A", "coherence": "isotropic"}"#);
    assert!(
        e.contains("road.coherence: `coherence` applies to correlated tracks only"),
        "{e}"
    );
    let e = m(r#"{"kind": "iso8608", "class": "A", "harmonics": 0}"#);
    assert!(
        e.contains("road.harmonics (from the base study): `harmonics` = 0"),
        "{e}"
    );
    // Refused as written, before it would round to another integer as a number.
    let e = m(r#"{"kind": "iso8608", "class": "A", "seed": 18446744073709551615}"#);
    assert!(
        e.contains("road.seed: 18446744073709551615 is out of range: expected a whole number from 0 to 2^53"),
        "{e}"
    );
    let e = m(r#"{"kind": "iso8608", "gd_n0_m3": -1}"#);
    assert!(
        e.contains("road.gd_n0_m3 (from the base study): `gd_n0_m3` = -1"),
        "{e}"
    );
    let e =
        m(r#"{"kind": "iso8608", "gd_n0_m3": 1e-4, "tracks": "correlated", "track_width_m": 0}"#);
    assert!(
        e.contains("road.track_width_m (from the base study): `track_width_m` = 0"),
        "{e}"
    );
    let deep = r#"{"kind": "sum", "parts": [{"kind": "sum", "parts": [{"kind": "sum", "parts": [{"kind": "sum", "parts": [{"kind": "sum", "parts": [{"kind": "step", "height_m": 0.1}]}]}]}]}]}"#;
    let e = m(deep);
    assert!(e.contains("sums nest at most 4 deep"), "{e}");
    assert_eq!(
        m(r#"{"kind": "ramp", "height_m": 0.1, "length_m": 2, "right": {"height_m": -0.1}}"#),
        ""
    );
}

#[test]
fn ride_block_sets_seat_and_a_window_of_whole_sine_cycles() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../studies");
    let s = Study::load(&dir.join("ride-comfort.json")).unwrap();
    let r = s.run(2).unwrap(); // 40 km/h
    let ride = r.settings().ride.unwrap();
    assert_eq!((ride.seat_x_m, ride.seat_y_m), (1.1, 0.45));
    let (t0, t1, cycles) = ride.window.unwrap();
    let v = 40.0 / 3.6;
    let period = 4.0 / v;
    // The rear axle meets the road at 0.5 s + wheelbase / V; then 2 s of settling.
    assert!((t0 - (0.5 + 3.3 / v + 2.0)).abs() < 1e-12, "{t0}");
    assert!(t1 <= 8.0 && 8.0 - t1 < period);
    assert!(((t1 - t0) / period - f64::from(cycles)).abs() < 1e-9);
    // No ride block: no ride metrics.
    let plain = Study::load(&dir.join("paper-sine.json")).unwrap();
    assert_eq!(plain.run(0).unwrap().settings().ride, None);
}

/// Reported by two reviews: the keys of `ride` are numeric fields, which the README calls
/// sweepable, but an axis over one was refused as "not a parameter that can be swept".
#[test]
fn the_ride_keys_are_sweepable_and_checked_per_run() {
    let s = study(
        r#""ride": {"seat_x_m": 1.1}, "sweep": [{"grid": {"ride.seat_x_m": [0, 2.5], "ride.settle_s": [1, 6]}}]"#,
    )
    .unwrap();
    assert_eq!(s.run_count(), 4);
    let v: f64 = 60.0 / 3.6;
    let rides: Vec<_> = (0..4)
        .map(|i| s.run(i).unwrap().settings().ride.unwrap())
        .collect();
    assert_eq!(
        rides.iter().map(|r| r.seat_x_m).collect::<Vec<_>>(),
        [0.0, 0.0, 2.5, 2.5]
    );
    assert!(rides.iter().all(|r| r.seat_y_m == 0.0));
    // settle_s 1: the window starts 1 s after the rear axle meets the road; 6 s leaves none.
    let (t0, _, _) = rides[0].window.unwrap();
    assert!((t0 - (0.5 + 3.3 / v + 1.0)).abs() < 1e-12, "{t0}");
    assert_eq!(rides[1].window, None);
    // The warning names the run that settles past its end (it read the study's settle_s).
    let w: Vec<String> = s.warnings.iter().map(|w| w.to_string()).collect();
    assert!(
        w.iter()
            .any(|w| w.starts_with("ride.settle_s: 6 s is not below t_max_s, 5 s (run 1")),
        "{w:?}"
    );
    // A swept value out of range is refused naming the axis.
    let e = study(r#""ride": {}, "sweep": [{"grid": {"ride.seat_y_m": [0, 60]}}]"#)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("run 1: ride.seat_y_m (from sweep[0].grid)") && e.contains("from -50 to 50 m"),
        "{e}"
    );
    // Without a ride block there is nothing to sweep.
    let e = study(r#""sweep": [{"grid": {"ride.settle_s": [1, 2]}}]"#)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`ride.settle_s` is not a parameter that can be swept")
            && e.contains("this study has none: give it `\"ride\": {"),
        "{e}"
    );
}

/// Reported defect: with a road begun before the run (`start_s` -3), the window began at
/// -0.802 s, so the ride metrics counted unsimulated time as zero (7.6 % low) and the jolt at
/// `t = 0` (the truck set down mid-sine) fell inside it; at -1 it had 1.2 s to settle, not 2.
#[test]
fn a_road_begun_before_the_run_settles_from_the_start_of_the_run() {
    let v: f64 = 60.0 / 3.6;
    let period = 7.0 / v;
    for (start, t0_expected) in [(-3.0, 2.0), (-1.0, 2.0), (-0.1, (-0.1 * v + 3.3) / v + 2.0)] {
        let s = study(&format!(
            r#""ride": {{"settle_s": 2}}, "sweep": [{{"grid": {{"road.start_s": [{start}]}}}}]"#
        ))
        .unwrap();
        let (t0, t1, cycles) = s.run(0).unwrap().settings().ride.unwrap().window.unwrap();
        assert!(
            (t0 - t0_expected).abs() < 1e-12,
            "start {start}: window from {t0}"
        );
        assert!(t1 <= 5.0 && 5.0 - t1 < period, "start {start}: to {t1}");
        assert!(((t1 - t0) / period - f64::from(cycles)).abs() < 1e-9);
    }
}

#[test]
fn the_tyre_envelope_is_read_checked_hashed_and_sweepable() {
    let point = study("").unwrap();
    assert_eq!(point.run(0).unwrap().tyre, Tyre::Point);
    let named = study(r#""tyre": {"envelope": "point"}"#).unwrap();
    assert_eq!(named.run(0).unwrap().tyre, Tyre::Point);
    let s = study(r#""tyre": {"envelope": "moving_average", "length_m": 0.3}"#).unwrap();
    let r = s.run(0).unwrap();
    assert_eq!(r.tyre, Tyre::MovingAverage { length_m: 0.3 });
    assert_ne!(s.hash, point.hash);
    // The run's road is the envelope: a sine of 7 m seen over 0.3 m is scaled by its sinc.
    let road = r.build_road();
    let x = r.speed_m_s * 0.5 + 7.0 / 4.0;
    let e = (std::f64::consts::PI * 0.3 / 7.0).sin() / (std::f64::consts::PI * 0.3 / 7.0);
    assert!((road.left.eval(x, ridesweep_core::Side::After).0 - 0.065 * e).abs() < 1e-15);
    assert_eq!(
        point
            .run(0)
            .unwrap()
            .build_road()
            .left
            .eval(x, ridesweep_core::Side::After)
            .0,
        0.065
    );
    let swept = study(
        r#""tyre": {"envelope": "moving_average", "length_m": 0.3},
               "sweep": [{"grid": {"tyre.length_m": [0.1, 0.25]}}]"#,
    )
    .unwrap();
    assert_eq!(
        swept.run(1).unwrap().tyre,
        Tyre::MovingAverage { length_m: 0.25 }
    );
    let m = study(
        r#""tyre": {"envelope": "moving_average", "length_m": 0.3},
               "sweep": [{"grid": {"tyre.length_m": [0.1, 1.5]}}]"#,
    )
    .unwrap_err()
    .to_string();
    assert!(
        m.contains("tyre.length_m") && m.contains("at most 1 m"),
        "{m}"
    );
    for bad in [
        r#""tyre": {"envelope": "moving_average", "length_m": 0}"#,
        r#""tyre": {"envelope": "moving_average", "length_m": -0.2}"#,
    ] {
        let m = study(bad).unwrap_err().to_string();
        assert!(
            m.contains("tyre.length_m") && m.contains("greater than 0"),
            "{m}"
        );
    }
    let m = study(r#""tyre": {"envelope": "moving_average"}"#)
        .unwrap_err()
        .to_string();
    assert!(m.contains("length_m"), "{m}");
    let m = study(r#""tyre": {"envelope": "point", "length_m": 0.3}"#)
        .unwrap_err()
        .to_string();
    assert!(m.contains("length_m"), "{m}");
    // A point contact has no contact length to sweep.
    let m = study(r#""sweep": [{"grid": {"tyre.length_m": [0.2]}}]"#)
        .unwrap_err()
        .to_string();
    assert!(m.contains("tyre.length_m"), "{m}");
}

#[test]
fn contact_is_unilateral_unless_the_study_says_always() {
    let s = study("").unwrap();
    let r = s.run(0).unwrap();
    assert_eq!(r.contact, ContactModel::Unilateral);
    assert_eq!(r.settings(), Settings::default());
    let s = study(r#""contact": "always""#).unwrap();
    let r = s.run(0).unwrap();
    assert_eq!(r.settings().contact, ContactModel::Always);
    assert_eq!(
        Settings {
            contact: ContactModel::Unilateral,
            ..r.settings()
        },
        Settings::default()
    );
}

#[test]
fn solver_keys_set_the_settings_are_hashed_swept_and_checked() {
    let base = study("").unwrap();
    let s = study(r#""solver": {"step_s": 0.004, "nodes": 6}"#).unwrap();
    assert_eq!(
        s.run(0).unwrap().settings(),
        Settings {
            points_per_wavelength: 16.0,
            ..Settings::exponential(0.004, 6)
        }
    );
    assert_ne!(s.hash, base.hash, "solver settings are part of the hash");
    assert_eq!(
        study(r#""solver": {}"#).unwrap().run(0).unwrap().settings(),
        Settings::default()
    );
    let s = study(
            r#""solver": {"points_per_wavelength": 64}, "sweep": [{"grid": {"solver.step_s": [0.008, 0.0005], "solver.nodes": [5, 8]}}]"#,
        )
        .unwrap();
    let r = s.run(3).unwrap().settings();
    assert_eq!(
        r.method,
        ridesweep_core::Method::Exponential {
            step_s: 0.0005,
            nodes: 8
        }
    );
    assert_eq!(r.points_per_wavelength, 64.0);
    for (extra, want) in [
        (
            r#""solver": {"step_s": 0.02}"#,
            "run 0: solver.step_s (from the base study): `step_s` = 0.02: expected a step from 1e-6 to 0.01 s",
        ),
        (
            r#""sweep": [{"grid": {"solver.nodes": [5, 9]}}]"#,
            "run 1: solver.nodes (from sweep[0].grid): `nodes` = 9: expected a whole number of interpolation nodes from 2 to 8",
        ),
        (
            r#""solver": {"nodes": 4.5}"#,
            "solver.nodes (from the base study)",
        ),
        (
            r#""solver": {"points_per_wavelength": 0}"#,
            "solver.points_per_wavelength (from the base study): `points_per_wavelength` = 0",
        ),
        (r#""solver": {"step": 0.001}"#, "step"),
    ] {
        let m = study(extra).unwrap_err().to_string();
        assert!(m.contains(want), "{extra}: {m}");
    }
}

fn write_parquet(path: &Path, x: Vec<f64>, zl: Vec<Option<f32>>, zr: Vec<f64>) {
    use arrow_array::{ArrayRef, Float32Array, Float64Array, RecordBatch};
    let batch = RecordBatch::try_from_iter([
        ("x_m", Arc::new(Float64Array::from(x)) as ArrayRef),
        ("z_left_m", Arc::new(Float32Array::from(zl)) as ArrayRef),
        ("z_right_m", Arc::new(Float64Array::from(zr)) as ArrayRef),
        (
            "note",
            Arc::new(Float64Array::from(vec![0.0; 3])) as ArrayRef,
        ),
    ])
    .unwrap();
    let file = std::fs::File::create(path).unwrap();
    let mut w = parquet::arrow::ArrowWriter::try_new(file, batch.schema(), None).unwrap();
    w.write(&batch).unwrap();
    w.close().unwrap();
}

#[test]
fn measured_roads_read_csv_and_parquet_beside_the_study() {
    let dir = tempfile::tempdir().unwrap();
    let study_path = dir.path().join("s.json");
    let load = |file: &str, extra: &str| {
        let text = format!(
            r#"{{"name": "t", "vehicle": {{"preset": "gaz66"}}, "speed_m_s": 10, "t_max_s": 1,
                    "road": {{"kind": "measured", "file": "{file}"{extra}}}}}"#
        );
        Study::from_json_str(&text, &study_path)
    };
    let measured = |s: &Study| match s.run(0).unwrap().road {
        RoadSpec::Measured {
            data,
            start_m,
            interpolation,
        } => (data, start_m, interpolation),
        other => panic!("{other:?}"),
    };
    std::fs::create_dir(dir.path().join("d")).unwrap();
    std::fs::write(
        dir.path().join("d/p.csv"),
        "# a comment\n\n z_right_m , x_m,z_left_m\n0.0, 0, 0\n0.01,1.0,0.02\n# another\n0,2,0.0\n",
    )
    .unwrap();
    let s = load("d/p.csv", r#", "start_s": 0.5, "interpolation": "linear""#).unwrap();
    let (data, start, interpolation) = measured(&s);
    assert_eq!(&*data.x_m, &[0.0, 1.0, 2.0]);
    assert_eq!(&*data.z_left_m, &[0.0, 0.02, 0.0]);
    assert_eq!(&*data.z_right_m, &[0.0, 0.01, 0.0]);
    assert_eq!((start, interpolation), (5.0, Interpolation::Linear));
    let road = s.run(0).unwrap().build_road();
    assert_eq!(
        road.left.eval(5.5, ridesweep_core::Side::After),
        (0.01, 0.02)
    );
    assert_eq!(
        road.right.eval(8.0, ridesweep_core::Side::After),
        (0.0, 0.0)
    );
    // The hash covers the data.
    let before = s.hash.clone();
    std::fs::write(
        dir.path().join("d/p.csv"),
        "x_m,z_left_m,z_right_m\n0,0,0\n1,0.03,0.01\n2,0,0\n",
    )
    .unwrap();
    let again = load("d/p.csv", r#", "start_s": 0.5, "interpolation": "linear""#).unwrap();
    assert_ne!(again.hash, before);

    write_parquet(
        &dir.path().join("p.parquet"),
        vec![0.0, 0.5, 1.5],
        vec![Some(0.0), Some(0.25), Some(0.0)],
        vec![0.0, 0.5, 0.0],
    );
    let s = load("p.parquet", "").unwrap();
    let (data, start, interpolation) = measured(&s);
    assert_eq!(&*data.z_left_m, &[0.0, 0.25, 0.0]);
    assert_eq!(&*data.z_right_m, &[0.0, 0.5, 0.0]);
    assert_eq!((start, interpolation), (0.0, Interpolation::Linear));

    let err = |file: &str| load(file, "").unwrap_err().to_string();
    write_parquet(
        &dir.path().join("null.pq"),
        vec![0.0, 0.5, 1.5],
        vec![Some(0.0), None, Some(0.0)],
        vec![0.0, 0.5, 0.0],
    );
    let e = err("null.pq");
    assert!(
        e.contains("road.file: ") && e.contains("null.pq: row 2: `z_left_m` is null"),
        "{e}"
    );
    write_parquet(
        &dir.path().join("unsorted.parquet"),
        vec![0.0, 1.5, 0.5],
        vec![Some(0.0); 3],
        vec![0.0; 3],
    );
    let e = err("unsorted.parquet");
    assert!(
        e.contains("row 3: x_m = 0.5 is not greater than x_m = 1.5 on the row before"),
        "{e}"
    );
    std::fs::write(dir.path().join("junk.parquet"), "not parquet").unwrap();
    assert!(err("junk.parquet").contains("cannot read it as Parquet"));
    std::fs::write(dir.path().join("p.txt"), "x_m,z_left_m,z_right_m\n").unwrap();
    assert!(err("p.txt").contains("cannot tell the format from the extension `txt`"));
    for (body, want) in [
        (
            "x_m,z_left_m,z_right_m\n0,0,0\n",
            "1 sample: give at least two",
        ),
        (
            "x_m,z_left_m,z_right_m\n0,0,0\n1,0\n",
            "line 3: 2 fields: expected 3",
        ),
        (
            "x_m,z_left_m,z_right_m\n0,0,0\n1,0,zero\n",
            "line 3: `z_right_m` = `zero` is not a number",
        ),
        ("# only a comment\n", "no header line"),
        (
            "x_m,z_left_m,z_right_m,extra\n",
            "line 1: header `x_m,z_left_m,z_right_m,extra`",
        ),
        (
            "x_m,z_left_m,z_right_m\n0,0,0\n-1,0,inf\n",
            "line 3: `z_right_m` = inf is not a finite number",
        ),
    ] {
        std::fs::write(dir.path().join("bad.csv"), body).unwrap();
        let e = err("bad.csv");
        assert!(e.contains(want), "{body:?}: {e}");
    }
    // A start that would merge samples after rounding.
    std::fs::write(
        dir.path().join("fine.csv"),
        "x_m,z_left_m,z_right_m\n0,0,0\n1e-9,0,0\n",
    )
    .unwrap();
    let e = load("fine.csv", r#", "start_m": 1e9"#)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("run 0: road.start_m (from the base study): `start_m` = 1e9"),
        "{e}"
    );
}

#[test]
#[ignore = "timing, run with --ignored --nocapture"]
fn time_per_run() {
    let s = study(r#""sweep": [{"grid": {"speed_kmh": {"linspace": [20, 100, 100]}, "road.amplitude_m": {"linspace": [0.01, 0.1, 100]}, "road.wavelength_m": {"linspace": [1, 10, 100]}}}, {"sample": {"n": 100000, "method": "lhs", "seed": 1, "ranges": {"speed_kmh": [20, 100], "vehicle.k_tf": [1e5, 3e5], "road.left.start_s": [0, 1]}}}]"#).unwrap();
    let t = std::time::Instant::now();
    let mut acc = 0.0;
    for id in 0..1_000_000 {
        acc += s.run(id).unwrap().speed_m_s;
    }
    let grid = t.elapsed().as_secs_f64();
    let t = std::time::Instant::now();
    for id in 1_000_000..1_100_000 {
        acc += s.run(id).unwrap().speed_m_s;
    }
    let lhs = t.elapsed().as_secs_f64() * 10.0;
    let t = std::time::Instant::now();
    let again = Study::from_json_str(s.source_text(), Path::new("t.json")).unwrap();
    println!(
        "grid {:.3} us/run, lhs {:.3} us/run, load {:.3} s for {} runs ({acc})",
        grid,
        lhs,
        t.elapsed().as_secs_f64(),
        again.run_count()
    );
}

#[test]
fn a_million_runs_expand_in_microseconds_each() {
    let s = study(r#""sweep": [{"grid": {"speed_kmh": {"linspace": [20, 100, 100]}, "road.amplitude_m": {"linspace": [0.01, 0.1, 100]}, "road.wavelength_m": {"linspace": [1, 10, 100]}}}]"#).unwrap();
    assert_eq!(s.run_count(), 1_000_000);
    let r = s.run(999_999).unwrap();
    assert_eq!(r.axis_values, [Some(100.0), Some(0.1), Some(10.0)]);
    let r = s.run(10_101).unwrap();
    assert_eq!(
        (amplitude(left(&r)), wavelength(right(&r))),
        (0.01 + 0.09 / 99.0, 1.0 + 9.0 / 99.0)
    );
}

#[test]
fn a_schema_key_and_a_byte_order_mark_are_accepted_and_change_nothing() {
    let plain = study("").unwrap();
    let text =
        format!("\u{feff}{{\"$schema\": \"https://example.org/ridesweep.schema.json\", {BASE}}}");
    let marked = Study::from_json_str(&text, Path::new("studies/t.json")).unwrap();
    assert_eq!(marked.hash, plain.hash);
    assert_eq!(marked.run(0).unwrap(), plain.run(0).unwrap());
    let toml = "\u{feff}\"$schema\" = \"x\"\nname = \"t\"\nspeed_kmh = 60\nt_max_s = 5.0\n\
                [vehicle]\npreset = \"gaz66\"\n\
                [road]\nkind = \"sine\"\namplitude_m = 0.065\nwavelength_m = 7.0\nstart_s = 0.5\n";
    let t = Study::from_text(toml, Path::new("studies/t.toml"), &[]).unwrap();
    assert_eq!(t.hash, plain.hash);
    assert_eq!(t.source_text(), &toml['\u{feff}'.len_utf8()..]);
}

/// A grid whose axes are not in sorted order, so that the axis order is in the hash.
const TWIN_JSON: &str = r#"{"name": "twin", "vehicle": {"preset": "gaz66", "c_tf": 2000},
    "road": {"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.5},
    "speed_kmh": 60, "t_max_s": 2.0,
    "sweep": [{"grid": {"vehicle.k_tf": [300000, 400000], "speed_kmh": {"linspace": [40, 80, 3]}}},
              {"zip": {"speed_kmh": [50, 70], "road.amplitude_m": [0.05, 0.06]}}]}"#;

const TWIN_TOML: &str = r#"# The same study as TWIN_JSON, with comments.
name = "twin"
speed_kmh = 60
t_max_s = 2.0

[vehicle]
preset = "gaz66"
c_tf = 2000 # N s/m

[road]
kind = "sine"
amplitude_m = 0.065
wavelength_m = 7.0
start_s = 0.5

[[sweep]]
grid."vehicle.k_tf" = [300000, 400000]
grid.speed_kmh = { linspace = [40, 80, 3] }

[[sweep]]
[sweep.zip]
speed_kmh = [50, 70]
"road.amplitude_m" = [0.05, 0.06]
"#;

#[test]
fn a_toml_study_equals_its_json_twin_in_hash_and_runs() {
    let json = Study::from_json_str(TWIN_JSON, Path::new("studies/twin.json")).unwrap();
    let toml = Study::from_text(TWIN_TOML, Path::new("studies/twin.toml"), &[]).unwrap();
    assert!(!json.axis_order.is_empty());
    assert_eq!(toml.hash, json.hash);
    assert_eq!(toml.axis_order, json.axis_order);
    assert_eq!(toml.document, json.document);
    assert_eq!(
        toml.axes(),
        ["vehicle.k_tf", "speed_kmh", "road.amplitude_m"]
    );
    assert_eq!(toml.run_count(), 8);
    for id in 0..json.run_count() {
        assert_eq!(toml.run(id).unwrap(), json.run(id).unwrap());
    }
    // The grid's last axis varies fastest, as written.
    assert_eq!(
        toml.run(1).unwrap().axis_values[..2],
        [Some(300000.0), Some(60.0)]
    );
    // Another axis order is another study.
    let swapped = TWIN_TOML.replace(
        "grid.\"vehicle.k_tf\" = [300000, 400000]\ngrid.speed_kmh = { linspace = [40, 80, 3] }",
        "grid.speed_kmh = { linspace = [40, 80, 3] }\ngrid.\"vehicle.k_tf\" = [300000, 400000]",
    );
    let swapped = Study::from_text(&swapped, Path::new("studies/twin.toml"), &[]).unwrap();
    assert_ne!(swapped.hash, json.hash);
}

#[test]
fn toml_errors_name_the_line_column_and_key_path() {
    let m = Study::from_text("name = \"t\"\nt_max_s = [1,\n", Path::new("s.toml"), &[])
        .unwrap_err()
        .to_string();
    assert!(
        m.starts_with("s.toml: invalid TOML at line 2 column"),
        "{m}"
    );
    let bad = TWIN_TOML.replace("c_tf = 2000", "c_tf = \"soft\"");
    let m = Study::from_text(&bad, Path::new("s.toml"), &[])
        .unwrap_err()
        .to_string();
    assert!(
        m.starts_with("s.toml: vehicle.c_tf: invalid type: string \"soft\", expected a number"),
        "{m}"
    );
    let bad = TWIN_TOML.replace("amplitude_m = 0.065", "amplitude_m = 5.0");
    let m = Study::from_text(&bad, Path::new("s.toml"), &[])
        .unwrap_err()
        .to_string();
    assert!(m.contains("road.amplitude_m"), "{m}");
}

#[test]
fn a_bad_swept_value_blames_the_option_that_set_the_sweep() {
    let text = format!(r#"{{{BASE}, "sweep": [{{"grid": {{"speed_kmh": [40]}}}}]}}"#);
    let set = |given: &[&str]| {
        let o: Vec<Override> = given.iter().map(|g| Override::parse(g).unwrap()).collect();
        Study::from_text(&text, Path::new("studies/t.json"), &o)
            .unwrap_err()
            .to_string()
    };
    let tyre = r#"tyre={"envelope":"moving_average","length_m":0.3}"#;
    let grid = r#"sweep[0].grid={"tyre.length_m":[0.3,0.0]}"#;
    let m = set(&[tyre, grid]);
    assert!(
        m.contains("run 1: tyre.length_m (from sweep[0].grid)")
            && m.ends_with(&format!("(the value comes from the option --set {grid})")),
        "{m}"
    );
    // A bad base value still blames the option that set it.
    let m = set(&[r#"tyre={"envelope":"moving_average","length_m":0.0}"#]);
    assert!(m.ends_with(r#"(the value comes from the option --set tyre={"envelope":"moving_average","length_m":0.0})"#), "{m}");
    // Back to a point tyre over a study with a contact length: the error is at `tyre`, the
    // option set `tyre.envelope`; it said "unknown field `length_m`, there are no fields".
    // A contact length alone, in a study with no tyre block, names what the block needs.
    let m = set(&["tyre.length_m=0.3"]);
    assert!(
        m.contains("tyre: missing field `envelope`: a tyre block names its envelope")
            && m.ends_with("(the value comes from the option --set tyre.length_m=0.3)"),
        "{m}"
    );
    let m = set(&[tyre, "tyre.envelope=point"]);
    assert!(
        m.contains("a point tyre (\"envelope\": \"point\") takes no other key")
            && m.ends_with("(the value comes from the option --set tyre.envelope=point)")
            && !m.contains(" at line "),
        "{m}"
    );
}

#[test]
fn a_document_nested_too_deep_names_the_option_or_the_key_that_made_it() {
    // A `--set` key path of 131 keys made a document that the JSON reader refused as
    // "invalid JSON at line 1 column 821: recursion limit exceeded" of the study file, which
    // is fine: the option is at fault.
    let path = Path::new("studies/twin.json");
    let deep = format!("road.{}a=1", "a.".repeat(129));
    let o = [Override::parse(&deep).unwrap()];
    let m = Study::from_text(TWIN_JSON, path, &o)
        .unwrap_err()
        .to_string();
    assert!(
        m.starts_with(&format!(
            "studies/twin.json: --set {deep}: its key path nests"
        )) && m.contains("more than 120 levels deep")
            && !m.contains("JSON"),
        "{m}"
    );
    // A path just within the limit reaches the usual unknown-key message.
    let shallow = format!("road.{}a=1", "a.".repeat(110));
    let o = [Override::parse(&shallow).unwrap()];
    let m = Study::from_text(TWIN_JSON, path, &o)
        .unwrap_err()
        .to_string();
    assert!(!m.contains("levels deep") && m.contains("road"), "{m}");
    // A file nested as deep, read with an option, names the key, not a position in the
    // JSON made from the file and the options.
    let nested = format!(
        "{{\"extra\": {}1{}, {}",
        "{\"a\": ".repeat(125),
        "}".repeat(125),
        &TWIN_JSON.trim_start()[1..]
    );
    let o = [Override::parse("vehicle.c_tf=2000").unwrap()];
    let m = Study::from_text(&nested, path, &o).unwrap_err().to_string();
    assert!(
        m.starts_with("studies/twin.json: extra.a.a.") && m.contains("more than 120 levels deep"),
        "{m}"
    );
}

#[test]
fn overrides_are_typed_checked_and_hashed_like_the_file() {
    let path = Path::new("studies/twin.json");
    let plain = Study::from_text(TWIN_JSON, path, &[]).unwrap();
    let set = |given: &[&str]| {
        let o: Vec<Override> = given.iter().map(|g| Override::parse(g).unwrap()).collect();
        Study::from_text(TWIN_JSON, path, &o)
    };
    let same = set(&["vehicle.c_tf=2000"]).unwrap();
    assert_eq!(same.hash, plain.hash);
    let softer = set(&["vehicle.c_tf=1500", "t_max_s=3"]).unwrap();
    assert_ne!(softer.hash, plain.hash);
    assert_eq!(softer.document["vehicle"]["c_tf"], 1500);
    let run = softer.run(0).unwrap();
    assert_eq!(run.vehicle.c_tf, 1500.0);
    assert_eq!(run.t_max_s, 3.0);
    assert!(softer.document_json().contains("\"c_tf\":1500"));
    // A sweep can be replaced too.
    let fewer = set(&["sweep[0].grid.speed_kmh=[45]"]).unwrap();
    assert_eq!(fewer.run_count(), 4);
    let m = set(&["vehicle.c_tf=soft"]).unwrap_err().to_string();
    assert_eq!(
        m,
        "studies/twin.json: vehicle.c_tf: invalid type: string \"soft\", expected a number (the value comes from the option --set vehicle.c_tf=soft)"
    );
    let m = set(&["vehicle.c_tf=-1"]).unwrap_err().to_string();
    assert!(m.contains("--set vehicle.c_tf=-1"), "{m}");
    let m = set(&["sweep[5].grid.speed_kmh=[45]"])
        .unwrap_err()
        .to_string();
    assert!(
        m.starts_with(
            "studies/twin.json: --set sweep[5].grid.speed_kmh=[45]: `sweep` has 2 entries"
        ),
        "{m}"
    );
}

#[test]
fn text_axes_set_what_the_document_would_say() {
    let study = |sweep: &str| {
        let road = r#""road": {"kind": "iso8608", "gd_n0_m3": 1e-4, "tracks": "identical"}"#;
        let text = format!(
            r#"{{"name": "t", "vehicle": {{"preset": "gaz66", "k_tf": 250000}}, {road}, "speed_kmh": 60, "t_max_s": 2,
               "tyre": {{"envelope": "moving_average", "length_m": 0.3}}, "sweep": [{sweep}]}}"#
        );
        Study::from_json_str(&text, Path::new("studies/t.json")).unwrap_or_else(|e| panic!("{e}"))
    };
    let s = study(
        r#"{"grid": {"road.class": ["C", "D"], "road.tracks": ["independent"], "contact": ["always"], "tyre.envelope": ["point", "moving_average"], "vehicle.preset": ["gaz66"]}}"#,
    );
    assert_eq!(
        s.axes(),
        [
            "road.class",
            "road.tracks",
            "contact",
            "tyre.envelope",
            "vehicle.preset"
        ]
    );
    assert_eq!(s.text_axes(), [true; 5]);
    assert_eq!(s.run_count(), 4);
    let r = s.run(3).unwrap();
    assert_eq!(
        r.axis_texts,
        [
            Some("D"),
            Some("independent"),
            Some("always"),
            Some("moving_average"),
            Some("gaz66")
        ]
    );
    assert_eq!(r.axis_values, [None; 5]);
    let RoadSpec::Iso8608 { road, .. } = &r.road else {
        panic!("{:?}", r.road)
    };
    // Class D replaces the base gd_n0_m3.
    assert_eq!(road.gd_n0_m3, 1024e-6);
    assert_eq!(road.tracks, ridesweep_core::TrackCorrelation::Independent);
    assert_eq!(r.contact, ridesweep_core::solver::ContactModel::Always);
    assert_eq!(
        r.tyre,
        ridesweep_core::Tyre::MovingAverage { length_m: 0.3 }
    );
    assert_eq!(s.run(2).unwrap().tyre, ridesweep_core::Tyre::Point);
    // The preset keeps the study's overrides on top.
    assert_eq!(r.vehicle.k_tf, 250000.0);
    // The values are part of the hash.
    let other = study(
        r#"{"grid": {"road.class": ["C", "E"], "road.tracks": ["independent"], "contact": ["always"], "tyre.envelope": ["point", "moving_average"], "vehicle.preset": ["gaz66"]}}"#,
    );
    assert_ne!(s.hash, other.hash);
    // A numeric vehicle axis is applied over the preset.
    let s = study(r#"{"grid": {"vehicle.k_tf": [111111], "vehicle.preset": ["gaz66"]}}"#);
    assert_eq!(s.run(0).unwrap().vehicle.k_tf, 111111.0);
}

/// Two messages a review found wanting: sweeping `tyre.envelope` without a tyre block got the
/// list of sweepable paths (which has no `tyre.*`), and an empty `centered.center` was told to
/// leave the key out, which is refused as a missing field.
#[test]
fn an_envelope_axis_without_a_length_and_an_empty_centre_say_what_to_give() {
    let m = err(&format!(
        "{{{}, \"sweep\": [{{\"zip\": {{\"speed_kmh\": [40, 50], \"tyre.envelope\": [\"point\", \"moving_average\"]}}}}]}}",
        BASE
    ));
    assert!(
        m.contains("sweep[0].zip.tyre.envelope:")
            && m.contains("its moving-average runs take the study's contact length")
            && m.contains(r#""length_m": 0.3"#),
        "{m}"
    );
    let m = err(&format!(
        "{{{}, \"sweep\": [{{\"centered\": {{\"center\": {{}}, \"steps\": 1, \"step_fraction\": 0.1}}}}]}}",
        BASE
    ));
    assert!(
        m.contains("sweep[0].centered.center: no parameters: give at least one parameter")
            && !m.contains("leave"),
        "{m}"
    );
}

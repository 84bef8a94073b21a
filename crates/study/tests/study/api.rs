//! The public API end to end, as a program embedding the crate would use it: load a study from
//! text, expand it into runs, run it on two threads into a temporary directory, read the
//! summary back, and check each row against the run simulated on its own.

use std::collections::BTreeSet;
use std::path::Path;

use arrow_array::cast::AsArray;
use arrow_array::types::{Float64Type, UInt64Type};
use ridesweep_study::runner::{RunOptions, run_study};
use ridesweep_study::{ExitClass, Study, output, timeseries};

const STUDY: &str = r#"{"name": "api", "vehicle": {"preset": "gaz66"},
    "road": {"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.2},
    "speed_kmh": 60, "t_max_s": 1.0,
    "sweep": [{"grid": {"speed_kmh": [40, 80], "road.amplitude_m": [0.05, 0.065, 0.08]}}]}"#;

fn options(out: &Path) -> RunOptions {
    RunOptions {
        threads: Some(2),
        rows_per_part: Some(4),
        ..RunOptions::new(out.to_path_buf())
    }
}

#[test]
fn a_study_loads_expands_runs_and_reads_back() {
    let study = Study::from_json_str(STUDY, Path::new("api.json")).unwrap();
    assert_eq!(study.run_count(), 6);
    assert_eq!(study.axes(), ["speed_kmh", "road.amplitude_m"]);
    // The grid is the full product of its axes, each pair once.
    let pairs: BTreeSet<(u64, u64)> = (0..6)
        .map(|id| {
            let spec = study.run(id).unwrap();
            assert_eq!(spec.run_id, id);
            let [s, a] = [0, 1].map(|k| spec.axis_values[k].unwrap());
            ((s * 1e3).round() as u64, (a * 1e6).round() as u64)
        })
        .collect();
    let want: BTreeSet<(u64, u64)> = [40_000, 80_000]
        .into_iter()
        .flat_map(|s| [50_000, 65_000, 80_000].map(|a| (s, a)))
        .collect();
    assert_eq!(pairs, want);
    assert!(study.run(6).is_err(), "run 6 of 6 does not exist");

    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let report = run_study(&study, &options(&out)).unwrap();
    assert_eq!((report.share_runs, report.ok, report.failed), (6, 6, 0));
    assert_eq!(report.parts_written, 2, "6 runs at 4 rows per part");

    let batches = output::read_summary(&out).unwrap();
    let mut seen = Vec::new();
    for b in &batches {
        let ids = b
            .column_by_name("run_id")
            .unwrap()
            .as_primitive::<UInt64Type>();
        let t_lc = b
            .column_by_name("t_lc_1_s")
            .unwrap()
            .as_primitive::<Float64Type>();
        let status = b.column_by_name("status").unwrap().as_string::<i32>();
        for row in 0..b.num_rows() {
            let id = ids.value(row);
            assert_eq!(status.value(row), "ok");
            // The same run simulated on its own (with sampling on) gives the same T_LC, to the
            // rounding of the flat lead-in that a sweep skips.
            let alone = timeseries::simulate(&study.run(id).unwrap(), 0.01).unwrap();
            let want = alone.result.wheels[0].t_lc_s;
            assert!(
                (t_lc.value(row) - want).abs() <= 1e-9,
                "run {id}: T_LC {} in the summary, {want} alone",
                t_lc.value(row)
            );
            seen.push(id);
        }
    }
    assert_eq!(
        seen,
        (0..6).collect::<Vec<_>>(),
        "rows in run_id order, each once"
    );

    // A second run into the same directory is refused as a conflict (exit class 3).
    let again = run_study(&study, &options(&out)).unwrap_err();
    assert_eq!(
        ridesweep_study::Error::from(again).exit_class(),
        ExitClass::Conflict
    );
}

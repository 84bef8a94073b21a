//! Data that explains itself: the `runs/` table of every run's resolved parameters, and the
//! road height and seat acceleration in the time series.

use std::fs;
use std::path::Path;

use arrow_array::cast::AsArray;
use arrow_array::types::{Float64Type, UInt64Type};
use arrow_array::{Array, RecordBatch};
use ridesweep_core::Vehicle;

use crate::common::*;

/// A 3 x 2 grid over speed and front suspension stiffness.
fn vehicle_grid(dir: &Path, k_tf: &str) -> std::path::PathBuf {
    let path = dir.join("vg.json");
    let text = format!(
        r#"{{ "name": "vg", "vehicle": {{ "preset": "gaz66" }},
  "road": {{ "kind": "sine", "amplitude_m": 0.05, "wavelength_m": 7.0, "start_s": 0.2 }},
  "speed_kmh": 60, "t_max_s": 0.6,
  "sweep": [ {{ "grid": {{ "speed_kmh": [40, 50, 60], "vehicle.k_tf": {k_tf} }} }} ] }}"#
    );
    fs::write(&path, text).unwrap();
    path
}

/// The runs parts of `out`, in order.
fn runs_parts(out: &Path) -> Vec<std::path::PathBuf> {
    let mut p: Vec<_> = fs::read_dir(out.join("runs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    p.sort();
    p
}

fn f64s(b: &RecordBatch, name: &str) -> Vec<f64> {
    b.column_by_name(name)
        .unwrap_or_else(|| panic!("no column {name}"))
        .as_primitive::<Float64Type>()
        .values()
        .to_vec()
}

fn sweep(study: &Path, out: &Path, extra: &[&str]) {
    let mut args = vec![
        "run",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--rows-per-part",
        "4",
        "-q",
    ];
    args.extend(extra);
    let o = run(&args);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
}

#[test]
fn the_runs_table_holds_every_runs_resolved_parameters_in_the_summarys_blocks() {
    let tmp = tempfile::tempdir().unwrap();
    let study = vehicle_grid(tmp.path(), "[200000, 300000]");
    let out = tmp.path().join("out");
    sweep(&study, &out, &[]);
    let parts = runs_parts(&out);
    let names: Vec<String> = parts
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["part-00000.parquet", "part-00001.parquet"]);

    let batches: Vec<RecordBatch> = parts.iter().flat_map(|p| read_batches(p)).collect();
    let summary = read_table(&out);
    let gaz66 = Vehicle::gaz66();
    let mut seen = Vec::new();
    for b in &batches {
        let schema = b.schema();
        assert_eq!(
            schema
                .field_with_name("run_id")
                .unwrap()
                .data_type()
                .to_string(),
            "UInt64",
            "run_id is uint64 as in summary/"
        );
        let unit = |n: &str| schema.field_with_name(n).unwrap().metadata()["unit"].clone();
        assert_eq!(
            (unit("vehicle.k_tf"), unit("vehicle.m_b"), unit("speed_kmh")),
            ("N/m".into(), "kg".into(), "km/h".into())
        );
        let ids = b
            .column_by_name("run_id")
            .unwrap()
            .as_primitive::<UInt64Type>();
        let (kmh, ms) = (f64s(b, "speed_kmh"), f64s(b, "speed_m_s"));
        let (k_tf, m_b, a1) = (
            f64s(b, "vehicle.k_tf"),
            f64s(b, "vehicle.m_b"),
            f64s(b, "vehicle.a1"),
        );
        for i in 0..b.num_rows() {
            let id = ids.value(i);
            seen.push(id);
            // The swept values, as the summary's axis columns hold them.
            let axis = |name: &str| match column(&summary, name).nth(id as usize).unwrap() {
                Cell::F64(bits) => f64::from_bits(*bits),
                other => panic!("{name}: {other:?}"),
            };
            assert_eq!(kmh[i].to_bits(), axis("speed_kmh").to_bits(), "run {id}");
            assert_eq!(
                k_tf[i].to_bits(),
                axis("vehicle.k_tf").to_bits(),
                "run {id}"
            );
            // Grid order: speed outer, stiffness inner.
            assert_eq!(kmh[i], [40.0, 50.0, 60.0][id as usize / 2]);
            assert_eq!(k_tf[i], [200000.0, 300000.0][id as usize % 2]);
            assert_eq!(ms[i], kmh[i] / 3.6);
            // Not swept: the preset's values.
            assert_eq!((m_b[i], a1[i]), (gaz66.m_b, gaz66.a1));
        }
        let contact = b.column_by_name("contact").unwrap().as_string::<i32>();
        assert!((0..b.num_rows()).all(|i| contact.value(i) == "unilateral"));
        let road = b.column_by_name("road").unwrap().as_string::<i32>();
        assert!(road.value(0).contains("Sine"), "{}", road.value(0));
        assert!(b.column_by_name("ride.seat_x_m").unwrap().is_null(0));
        assert_eq!(kv_metadata(&parts[0])["ridesweep.study_hash"].len(), 64);
    }
    assert_eq!(seen, (0..6).collect::<Vec<u64>>());

    // Resume keeps the parts; shards write their own blocks, equal to the unsharded ones.
    let before = fs::metadata(&parts[0]).unwrap().modified().unwrap();
    sweep(&study, &out, &["--resume"]);
    assert_eq!(fs::metadata(&parts[0]).unwrap().modified().unwrap(), before);
    // A finished sweep without its runs table (written before the table existed) gets it on
    // resume, the same bits.
    let kept: Vec<Vec<RecordBatch>> = parts.iter().map(|p| read_batches(p)).collect();
    fs::remove_dir_all(out.join("runs")).unwrap();
    sweep(&study, &out, &["--resume"]);
    let again: Vec<Vec<RecordBatch>> = runs_parts(&out).iter().map(|p| read_batches(p)).collect();
    assert_eq!(again, kept);
    let sharded = tmp.path().join("sharded");
    sweep(&study, &sharded, &["--shard", "1/2"]);
    assert_eq!(
        runs_parts(&sharded)
            .iter()
            .map(|p| p.file_name().unwrap().to_owned())
            .collect::<Vec<_>>(),
        ["part-00001.parquet"],
        "shard 1/2 owns block 1 only"
    );
    sweep(&study, &sharded, &["--shard", "0/2"]);
    for (a, b) in runs_parts(&out).iter().zip(runs_parts(&sharded)) {
        assert_eq!(read_batches(a), read_batches(&b), "{}", a.display());
    }

    // --force with a changed study rewrites the table for the new values.
    let study = vehicle_grid(tmp.path(), "[250000, 350000]");
    sweep(&study, &out, &["--force"]);
    let b = read_batches(&runs_parts(&out)[0]);
    assert_eq!(f64s(&b[0], "vehicle.k_tf")[..2], [250000.0, 350000.0]);
}

#[test]
fn time_series_carry_the_road_under_each_wheel_and_the_seat_acceleration() {
    let tmp = tempfile::tempdir().unwrap();
    let (q, l, t0) = (0.05, 7.0, 0.2);
    for (ride, seat) in [
        ("", None),
        (
            r#", "ride": {"seat_x_m": 1.1, "seat_y_m": 0.45}"#,
            Some((1.1, 0.45)),
        ),
    ] {
        let study = tmp.path().join("s.json");
        fs::write(
            &study,
            format!(
                r#"{{ "name": "s", "vehicle": {{ "preset": "gaz66" }},
  "road": {{ "kind": "sine", "amplitude_m": {q}, "wavelength_m": {l}, "start_s": {t0},
             "right": {{ "amplitude_m": 0.02 }} }},
  "speed_kmh": 54, "t_max_s": 1.5 {ride} }}"#
            ),
        )
        .unwrap();
        let out = tmp.path().join("sim");
        let o = run(&[
            "simulate",
            study.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--sample-dt",
            "0.005",
        ]);
        assert_eq!(code(&o), 0, "{}", stderr(&o));
        let path = out.join("timeseries.parquet");
        let b = &read_batches(&path)[0];
        let schema = b.schema();
        for (name, unit) in [
            ("z_d_1_m", "m"),
            ("z_d_4_m", "m"),
            ("a_seat_m_per_s2", "m/s^2"),
        ] {
            assert_eq!(
                schema.field_with_name(name).unwrap().metadata()["unit"],
                unit,
                "{name}"
            );
        }
        let gaz66 = Vehicle::gaz66();
        let v = 54.0 / 3.6;
        let x0 = v * t0;
        // MODEL.md 7: z_D(x) = q sin(2 pi (x - x0) / L) from x0, the rear wheels d_a behind.
        let sine = |amp: f64, x: f64| {
            if x < x0 {
                0.0
            } else {
                amp * (2.0 * std::f64::consts::PI * (x - x0) / l).sin()
            }
        };
        let t = f64s(b, "t_s");
        for (j, amp, behind) in [
            (1, q, 0.0),
            (2, 0.02, 0.0),
            (3, q, gaz66.a1 + gaz66.a2),
            (4, 0.02, gaz66.a1 + gaz66.a2),
        ] {
            let z = f64s(b, &format!("z_d_{j}_m"));
            for (k, (t, z)) in t.iter().zip(&z).enumerate() {
                let want = sine(amp, v * t - behind);
                assert!(
                    (z - want).abs() <= 1e-12,
                    "wheel {j} sample {k}: {z} vs {want}"
                );
            }
            assert!(z.iter().any(|z| *z > 0.9 * amp), "wheel {j} meets the road");
        }
        // The seat point: the ride block's, else above the front axle at the driver's side.
        let (x, y) = seat.unwrap_or((gaz66.a1, gaz66.c));
        let (zb, phi, psi) = (
            f64s(b, "z_b_m_per_s2"),
            f64s(b, "phi_b_rad_per_s2"),
            f64s(b, "psi_b_rad_per_s2"),
        );
        let seat_a = f64s(b, "a_seat_m_per_s2");
        for k in 0..t.len() {
            let want = zb[k] + x * phi[k] + y * psi[k];
            assert!(
                (seat_a[k] - want).abs() <= 1e-9 * want.abs().max(1.0),
                "sample {k}"
            );
        }
        assert!(seat_a.iter().any(|a| a.abs() > 0.1), "the seat moves");
        let stamp: serde_json::Value =
            serde_json::from_str(&kv_metadata(&path)["ridesweep.run"]).unwrap();
        assert_eq!(stamp["seat_m"], serde_json::json!([x, y]));
    }
}

/// The runs table's `road` text held the measured file's path as reached from the working
/// directory (`m/data/two-track.csv` or `st/data/...`), so one study resumed through another
/// path gave rows that differ from an uninterrupted run's (a reported defect): it holds the
/// file's name and contents' hash instead.
#[test]
fn the_runs_table_does_not_depend_on_the_path_the_study_was_run_by() {
    let tmp = tempfile::tempdir().unwrap();
    let mut tables = Vec::new();
    for copy in ["a", "b/c"] {
        let d = tmp.path().join(copy);
        fs::create_dir_all(d.join("data")).unwrap();
        fs::copy(
            repo().join("studies/measured.json"),
            d.join("measured.json"),
        )
        .unwrap();
        fs::copy(
            repo().join("studies/data/two-track.csv"),
            d.join("data/two-track.csv"),
        )
        .unwrap();
        let out = tmp.path().join(format!("out-{}", copy.replace('/', "-")));
        sweep_ok(&d.join("measured.json"), &out);
        tables.push(read_runs_table(&out));
    }
    assert_eq!(tables[0], tables[1]);
    let road = column(&tables[0], "road").next().unwrap().clone();
    match road {
        Cell::Str(s) => assert!(
            s.contains("file: \"two-track.csv\"") && s.contains("sha256: ") && !s.contains('/'),
            "{s}"
        ),
        other => panic!("{other:?}"),
    }
}

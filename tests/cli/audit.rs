//! The solver audit: `run --audit N` and `check --audit N`.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

use arrow_array::cast::AsArray;
use arrow_array::types::{Float64Type, UInt64Type};

use crate::common::*;

/// `(run_id, [t_lc_1_s .. t_lc_4_s], solver_events)` of every row of the part files of `dir`.
fn audit_columns(dir: &Path) -> BTreeMap<u64, ([f64; 4], u64)> {
    let mut out = BTreeMap::new();
    let mut files: Vec<PathBuf> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "parquet"))
        .collect();
    files.sort();
    for f in files {
        for b in read_batches(&f) {
            let ids = b
                .column_by_name("run_id")
                .unwrap()
                .as_primitive::<UInt64Type>();
            let ev = b
                .column_by_name("solver_events")
                .unwrap()
                .as_primitive::<UInt64Type>();
            let t: Vec<_> = (1..=4)
                .map(|j| {
                    b.column_by_name(&format!("t_lc_{j}_s"))
                        .unwrap()
                        .as_primitive::<Float64Type>()
                        .clone()
                })
                .collect();
            for i in 0..b.num_rows() {
                let tl = [t[0].value(i), t[1].value(i), t[2].value(i), t[3].value(i)];
                out.insert(ids.value(i), (tl, ev.value(i)));
            }
        }
    }
    out
}

#[test]
fn run_audit_reruns_chosen_runs_tightly_and_records_the_worst_error() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "audit", 3, 3, 0.6);
    let out = tmp.path().join("out");
    let (s, o) = (study.to_str().unwrap(), out.to_str().unwrap());
    let args = [
        "run",
        s,
        "--out",
        o,
        "--rows-per-part",
        "4",
        "--threads",
        "2",
    ];
    let r = run(&[&args[..], &["--audit", "5"][..]].concat());
    assert_eq!(code(&r), 0, "{}", stderr(&r));
    let summary = audit_columns(&out.join("summary"));
    let audit = audit_columns(&out.join("audit"));
    assert_eq!((summary.len(), audit.len()), (9, 5));
    // The run with the most contact events is audited.
    let most = summary
        .iter()
        .max_by_key(|(id, v)| (v.1, std::cmp::Reverse(**id)))
        .unwrap();
    assert!(audit.contains_key(most.0), "{:?}", audit.keys());
    // The manifest's figure is the worst wheel difference between the two tables.
    let (mut worst, mut worst_id) = (-1.0f64, 0);
    for (id, (t, _)) in &audit {
        let e = t
            .iter()
            .zip(&summary[id].0)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        if e > worst {
            (worst, worst_id) = (e, *id);
        }
    }
    let manifest = || -> serde_json::Value {
        serde_json::from_str(&fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap()
    };
    let m = manifest();
    assert_eq!(m["audit"]["runs"], 5);
    assert_eq!(m["audit"]["worst_t_lc_error_s"].as_f64(), Some(worst));
    assert_eq!(m["audit"]["worst_run_id"].as_u64(), Some(worst_id));
    assert!(worst < 1e-6, "worst {worst}");
    assert!(
        stderr(&r).contains("audit: 5 runs in ") && stderr(&r).contains(", worst T_LC error"),
        "{}",
        stderr(&r)
    );
    // The same schema as the summary.
    let schema = |p: &Path| read_batches(p)[0].schema();
    let first_audit = fs::read_dir(out.join("audit"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|e| e == "parquet"))
        .unwrap();
    assert_eq!(schema(&first_audit), schema(&parts(&out)[0]));
    // A resume keeps the audit, with or without --audit.
    let before: Vec<(PathBuf, Vec<u8>)> = fs::read_dir(out.join("audit"))
        .unwrap()
        .map(|e| {
            let p = e.unwrap().path();
            let b = fs::read(&p).unwrap();
            (p, b)
        })
        .collect();
    for extra in [&["--resume", "--audit", "5"][..], &["--resume"][..]] {
        let r = run(&[&args[..], extra].concat());
        assert_eq!(code(&r), 0, "{}", stderr(&r));
        for (p, b) in &before {
            assert_eq!(&fs::read(p).unwrap(), b, "{} kept", p.display());
        }
        assert_eq!(manifest()["audit"], m["audit"]);
    }
    // An emptied audit part: `status` said complete (exit 0) while a glob reader of audit/
    // failed on it; it now names it, and `--resume --audit 5` writes it again as it was.
    let (damaged, bytes) = &before[0];
    fs::write(damaged, b"").unwrap();
    let d = out.to_str().unwrap();
    let st = run(&["status", d]);
    assert_eq!(code(&st), 1, "{}", stdout(&st));
    assert!(
        stdout(&st).contains("an audit part that cannot be decoded; `ridesweep run STUDY --out"),
        "{}",
        stdout(&st)
    );
    let r = run(&[&args[..], &["--resume", "--audit", "5"][..]].concat());
    assert_eq!(code(&r), 0, "{}", stderr(&r));
    assert_eq!(&fs::read(damaged).unwrap(), bytes);
    assert_eq!(code(&run(&["status", d])), 0);
}

#[test]
fn check_audit_prints_the_worst_error_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let study = grid_study(tmp.path(), "check-audit", 3, 3, 0.6);
    let r = ridesweep()
        .current_dir(tmp.path())
        .args(["check", study.to_str().unwrap(), "--audit", "3"])
        .output()
        .unwrap();
    assert_eq!(code(&r), 0, "{}", stderr(&r));
    let text = stdout(&r);
    let line = text
        .lines()
        .find(|l| l.starts_with("audit: 3 runs at a tight setting: worst T_LC error "))
        .unwrap_or_else(|| panic!("{text}"));
    let e: f64 = line
        .split("error ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(e < 1e-6, "{line}");
    assert_eq!(
        fs::read_dir(tmp.path()).unwrap().count(),
        1,
        "only the study file"
    );
}

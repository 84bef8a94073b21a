//! `ridesweep export DIR --long`, read back with the README's DuckDB and Polars snippets run
//! by the project's Python (`.venv/bin/python`), and compared with the summary.

use std::fs;
use std::path::Path;
use std::process::Command;

fn run(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ridesweep"))
        .args(args)
        .output()
        .expect("ridesweep runs")
}

/// The Python block of the README between `<!-- long-view -->` and the end of its fence.
fn readme_snippet() -> String {
    let readme =
        fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    let start = readme
        .find("<!-- long-view -->")
        .expect("the README marks the long-view snippet");
    let rest = &readme[start..];
    let open = rest.find("```python\n").expect("a python block") + "```python\n".len();
    let close = rest[open..].find("```").expect("the block ends");
    rest[open..open + close].to_owned()
}

#[test]
fn the_long_table_reads_back_in_duckdb_and_polars_as_the_readme_says() {
    let tmp = tempfile::tempdir().unwrap();
    let study = tmp.path().join("s.json");
    fs::write(
        &study,
        r#"{"name": "long", "vehicle": {"preset": "gaz66"},
  "road": {"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.2},
  "speed_kmh": 60, "t_max_s": 1.5,
  "sweep": [{"grid": {"speed_kmh": [40, 60, 80], "road.amplitude_m": [0.03, 0.065]}}]}"#,
    )
    .unwrap();
    let out = tmp.path().join("out");
    let d = out.to_str().unwrap();
    let o = run(&["run", study.to_str().unwrap(), "--out", d, "-q"]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let o = run(&["export", d]);
    assert_eq!(o.status.code(), Some(2), "--long is required");
    assert!(String::from_utf8_lossy(&o.stderr).contains("pass --long"));
    let o = run(&["export", d, "--long"]);
    let so = String::from_utf8_lossy(&o.stdout).into_owned();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{so}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(so.contains("summary_long.parquet"), "{so}");

    let python = Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python");
    if !python.exists() {
        eprintln!("skipped the Python part: no .venv (make venv)");
        return;
    }
    // The README's snippet, then checks against the summary read by pyarrow.
    let script = format!(
        "DIR = {d:?}\n{}\n{}",
        readme_snippet(),
        r#"
import pyarrow.dataset as ds
s = ds.dataset(DIR + "/summary", format="parquet").to_table().to_pandas()
# DuckDB: T_LC of wheel 1 per run equals the summary's t_lc_1_s.
assert len(t_lc_1) == len(s), (len(t_lc_1), len(s))
for run_id, value in t_lc_1:
    want = s.loc[s.run_id == run_id, "t_lc_1_s"].iloc[0]
    assert value == want, (run_id, value, want)
# Polars: the largest T_LC per wheel over the runs equals the summary's column maxima.
for j in range(1, 5):
    got = worst.filter(pl.col("wheel") == j)["value"][0]
    assert got == s[f"t_lc_{j}_s"].max(), (j, got)
print("ok", len(long))
"#
    );
    let o = Command::new(&python)
        .arg("-c")
        .arg(&script)
        .output()
        .unwrap();
    assert!(
        o.status.success() && String::from_utf8_lossy(&o.stdout).contains("ok "),
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

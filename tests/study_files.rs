//! End-to-end tests of study files as people write them: TOML with comments beside its JSON
//! twin, `$schema` and a byte-order mark, `--set` overrides.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use arrow_array::Array;
use arrow_array::cast::AsArray;
use arrow_array::types::{Float64Type, UInt32Type, UInt64Type};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

fn ridesweep(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ridesweep"))
        .args(args)
        .output()
        .expect("ridesweep starts")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// Every cell of the summary (floats as bits) by run id, and the study hash of the parts.
fn summary(out: &Path) -> (BTreeMap<u64, Vec<String>>, String) {
    let mut rows = BTreeMap::new();
    let mut hash = String::new();
    let mut parts: Vec<PathBuf> = fs::read_dir(out.join("summary"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "parquet"))
        .collect();
    parts.sort();
    assert!(!parts.is_empty(), "no parts in {}", out.display());
    for part in parts {
        let builder =
            ParquetRecordBatchReaderBuilder::try_new(fs::File::open(&part).unwrap()).unwrap();
        let kv = builder
            .metadata()
            .file_metadata()
            .key_value_metadata()
            .unwrap();
        hash = kv
            .iter()
            .find(|k| k.key == "ridesweep.study_hash")
            .and_then(|k| k.value.clone())
            .unwrap();
        for b in builder.build().unwrap() {
            let b = b.unwrap();
            let ids = b
                .column_by_name("run_id")
                .unwrap()
                .as_primitive::<UInt64Type>()
                .clone();
            for i in 0..b.num_rows() {
                let cells = b
                    .schema()
                    .fields()
                    .iter()
                    .zip(b.columns())
                    .map(|(f, c)| {
                        let v = if c.is_null(i) {
                            "null".to_owned()
                        } else if let Some(a) = c.as_primitive_opt::<Float64Type>() {
                            format!("{:x}", a.value(i).to_bits())
                        } else if let Some(a) = c.as_primitive_opt::<UInt32Type>() {
                            a.value(i).to_string()
                        } else if let Some(a) = c.as_primitive_opt::<UInt64Type>() {
                            a.value(i).to_string()
                        } else {
                            c.as_string::<i32>().value(i).to_owned()
                        };
                        format!("{}={v}", f.name())
                    })
                    .collect();
                rows.insert(ids.value(i), cells);
            }
        }
    }
    (rows, hash)
}

fn run_into(study: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "run",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--threads",
        "1",
        "--quiet",
    ];
    args.extend_from_slice(extra);
    ridesweep(&args)
}

const JSON_TWIN: &str = r#"{
  "name": "twin",
  "vehicle": { "preset": "gaz66", "c_tf": 2000 },
  "road": { "kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.2 },
  "speed_kmh": 60,
  "t_max_s": 1.0,
  "sweep": [
    { "grid": { "road.amplitude_m": [0.05, 0.08], "speed_kmh": { "linspace": [40, 80, 3] } } }
  ]
}"#;

const TOML_TWIN: &str = r#"# The JSON twin, with comments: what TOML is for.
name = "twin"
speed_kmh = 60   # km/h
t_max_s = 1.0    # s

[vehicle]
preset = "gaz66"
c_tf = 2000      # front damping [N s/m]

[road]
kind = "sine"
amplitude_m = 0.065
wavelength_m = 7.0
start_s = 0.2

# Axis paths hold dots, so they are quoted keys; the last axis varies fastest.
[[sweep]]
[sweep.grid]
"road.amplitude_m" = [0.05, 0.08]
speed_kmh = { linspace = [40, 80, 3] }
"#;

#[test]
fn a_toml_study_gives_the_rows_and_hash_of_its_json_twin() {
    let tmp = tempfile::tempdir().unwrap();
    let json = tmp.path().join("twin.json");
    let toml = tmp.path().join("twin.toml");
    fs::write(&json, JSON_TWIN).unwrap();
    fs::write(&toml, TOML_TWIN).unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    for (study, out) in [(&json, &a), (&toml, &b)] {
        let o = run_into(study, out, &[]);
        assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    }
    let (rows_a, hash_a) = summary(&a);
    let (rows_b, hash_b) = summary(&b);
    assert_eq!(rows_a.len(), 6);
    assert_eq!(rows_a, rows_b);
    assert_eq!(hash_a, hash_b);
    // The grid's last axis (speed) varies fastest, as written in both.
    assert!(rows_b[&1].contains(&format!("speed_kmh={:x}", 60f64.to_bits())));
    assert!(rows_b[&1].contains(&format!("road.amplitude_m={:x}", 0.05f64.to_bits())));
    // The results of one resume the other: it is the same study.
    let o = run_into(&toml, &a, &["--resume"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
}

#[test]
fn bad_toml_is_refused_naming_line_and_column() {
    let tmp = tempfile::tempdir().unwrap();
    let bad = tmp.path().join("bad.toml");
    fs::write(&bad, TOML_TWIN.replace("c_tf = 2000", "c_tf = 2000 2")).unwrap();
    let o = ridesweep(&["check", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    let e = text(&o.stderr);
    assert!(
        e.contains("bad.toml: invalid TOML at line 8 column 8"),
        "{e}"
    );
    fs::write(&bad, TOML_TWIN.replace("c_tf = 2000", "c_tx = 2000")).unwrap();
    let e = text(&ridesweep(&["list", bad.to_str().unwrap()]).stderr);
    assert!(
        e.contains("bad.toml: vehicle.c_tx: unknown field `c_tx`"),
        "{e}"
    );
}

#[test]
fn set_changes_the_hash_and_the_rows_and_names_itself_in_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let json = tmp.path().join("twin.json");
    fs::write(&json, JSON_TWIN).unwrap();
    let (a, b, c) = (
        tmp.path().join("a"),
        tmp.path().join("b"),
        tmp.path().join("c"),
    );
    assert_eq!(run_into(&json, &a, &[]).status.code(), Some(0));
    let o = run_into(
        &json,
        &b,
        &["--set", "vehicle.c_tf=1200", "--set", "t_max_s=1.5"],
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    // The value the file has already: the same study.
    let o = run_into(&json, &c, &["--set", "vehicle.c_tf=2000"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let (rows_a, hash_a) = summary(&a);
    let (rows_b, hash_b) = summary(&b);
    let (rows_c, hash_c) = summary(&c);
    assert_ne!(hash_a, hash_b);
    assert_eq!((&rows_a, &hash_a), (&rows_c, &hash_c));
    assert_eq!(rows_b.len(), rows_a.len());
    assert!(rows_a.keys().all(|id| rows_a[id] != rows_b[id]));
    // The stored study says what was run.
    let manifest = fs::read_to_string(b.join("manifest.json")).unwrap();
    assert!(
        manifest.contains("1200") && manifest.contains(&hash_b),
        "{manifest}"
    );
    // Resuming without the option is another study, and refused.
    let o = run_into(&json, &b, &["--resume"]);
    assert_ne!(o.status.code(), Some(0));

    let o = ridesweep(&[
        "list",
        json.to_str().unwrap(),
        "--set",
        "sweep[0].grid.speed_kmh=[45]",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert_eq!(
        text(&o.stdout).lines().filter(|l| l.contains("45")).count(),
        2
    );
    let o = ridesweep(&[
        "check",
        json.to_str().unwrap(),
        "--set",
        "vehicle.c_tf=soft",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("vehicle.c_tf: invalid type: string \"soft\", expected a number (the value comes from the option --set vehicle.c_tf=soft)"),
        "{}",
        text(&o.stderr)
    );
    let o = ridesweep(&["simulate", json.to_str().unwrap(), "--set", "road"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("--set"), "{}", text(&o.stderr));
}

#[test]
fn a_schema_key_and_a_byte_order_mark_are_accepted() {
    let tmp = tempfile::tempdir().unwrap();
    let json = tmp.path().join("twin.json");
    let marked = JSON_TWIN.replacen('{', "\u{feff}{ \"$schema\": \"ridesweep.schema.json\",", 1);
    fs::write(&json, marked).unwrap();
    let o = ridesweep(&["list", json.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
}

#[test]
fn a_vehicle_file_round_trips_through_vehicle_show_and_runs_like_its_values() {
    let tmp = tempfile::tempdir().unwrap();
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    // The example lists the preset's values: showing both prints the same parameters.
    let shown = |what: &str| {
        let o = ridesweep(&["vehicle", "show", what]);
        assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
        text(&o.stdout)
    };
    let body = |t: &str| t.lines().skip(1).collect::<Vec<_>>().join("\n");
    let example = repo.join("studies/trucks/gaz66.toml");
    assert_eq!(
        body(&shown(example.to_str().unwrap())),
        body(&shown("gaz66"))
    );
    // A changed truck: written by `vehicle show`, read back, shown again identically.
    let truck = tmp.path().join("trucks");
    fs::create_dir(&truck).unwrap();
    let mine = truck.join("mine.toml");
    let edited = shown("gaz66").replace("c_tf = 1500.0", "c_tf = 1234.5");
    assert!(edited.contains("c_tf = 1234.5"));
    assert!(edited.contains("k_tf = 246000.0") && edited.contains("[N/m]"));
    fs::write(&mine, &edited).unwrap();
    assert_eq!(body(&shown(mine.to_str().unwrap())), body(&edited));
    // A study on the file runs as the same study with the values written out.
    let with_file = tmp.path().join("file.toml");
    fs::write(
        &with_file,
        TOML_TWIN.replace(
            "preset = \"gaz66\"\nc_tf = 2000      # front damping [N s/m]",
            "file = \"trucks/mine.toml\"\nk_lf = 850000.0",
        ),
    )
    .unwrap();
    let inline = tmp.path().join("inline.json");
    fs::write(
        &inline,
        JSON_TWIN.replace("\"c_tf\": 2000", "\"c_tf\": 1234.5, \"k_lf\": 850000.0"),
    )
    .unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    let o = run_into(&with_file, &a, &[]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert_eq!(run_into(&inline, &b, &[]).status.code(), Some(0));
    let (rows_a, _) = summary(&a);
    let (rows_b, _) = summary(&b);
    assert_eq!(rows_a, rows_b);
    // The stored study holds the file's values and names the file.
    let manifest = fs::read_to_string(a.join("manifest.json")).unwrap();
    assert!(
        manifest.contains("trucks/mine.toml") && manifest.contains("1234.5"),
        "{manifest}"
    );
    // Editing the file makes it another study.
    fs::write(&mine, edited.replace("c_tf = 1234.5", "c_tf = 1300.0")).unwrap();
    let o = run_into(&with_file, &a, &["--resume"]);
    assert_ne!(o.status.code(), Some(0));
    let o = ridesweep(&[
        "vehicle",
        "show",
        tmp.path().join("none.toml").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(4), "{}", text(&o.stderr));
}

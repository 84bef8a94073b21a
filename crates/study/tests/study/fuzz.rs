//! Study-file fuzzer: seeded mutations of every example in `studies/`, each put through the
//! loader and the steps of `ridesweep check` (axis statistics, time-series outputs, warnings,
//! calibration), with a time limit per case. Every outcome must be a valid study or a clean
//! study error (exit 2), never a panic, a hang or a stack overflow.
//!
//! Mutations, one to three per case, drawn with `arbitrary` from a seeded ChaCha stream: a
//! value replaced by an extreme number, a NaN-like or other string, a list, an object or a
//! null; a key dropped or misspelt; a value nested 50 to 400 levels deep; an array replaced
//! by up to 5 000 copies of a number; bytes of the text flipped. `RIDESWEEP_FUZZ_CASES`
//! and `RIDESWEEP_FUZZ_SEED` change the count (default 3000) and the seed (default 15).

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use arbitrary::Unstructured;
use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use ridesweep_study::runner::{axis_stats, calibrate_within, thread_pool};
use ridesweep_study::{Study, timeseries};
use serde_json::{Map, Value};

/// Longest a case may take before it counts as a hang.
const CASE_LIMIT: Duration = Duration::from_secs(20);

/// Wall-time budget of each case's calibration [s] (the command line's is 1 s).
const CALIBRATION_BUDGET_S: f64 = 0.01;

const EXTREMES: &[f64] = &[
    0.0,
    -0.0,
    -1.0,
    1.0,
    0.5,
    2.0,
    5e-324,
    1e-300,
    -1e-300,
    1e-9,
    1e308,
    -1e308,
    1.797_693_134_862_315_7e308,
    1e20,
    -1e20,
    86_400.0,
    86_400.5,
    500.0,
    500.5,
    1e5,
    100_001.0,
    9_007_199_254_740_992.0,
    18_446_744_073_709_551_615.0,
    1e6,
    3.5,
    0.001,
];

const STRINGS: &[&str] = &[
    "NaN",
    "nan",
    "inf",
    "-Infinity",
    "",
    "1e400",
    "0x10",
    "C",
    "sum",
    "gaz66",
    "\u{0}",
    "ü",
];

/// What one case gave.
#[derive(Debug)]
enum Outcome {
    /// Loaded and calibrated (`check` exits 0).
    Valid,
    /// Loaded, but a calibration run failed without panicking (`check` exits 1).
    CalibrationFailed,
    /// Refused with a study or time-series error (`check` exits 2).
    Rejected,
    /// A panic, in the loader or in a calibration run, with its message.
    Panic(String),
}

/// The steps of `ridesweep check` after reading the file, as the command line calls them.
fn check(text: &str, path: &Path, pool: &rayon::ThreadPool) -> Outcome {
    let study = match Study::from_json_str(text, path) {
        Ok(s) => s,
        Err(e) => {
            let msg = e.to_string();
            assert!(!msg.is_empty() && !msg.ends_with('.'), "{msg}");
            return Outcome::Rejected;
        }
    };
    if axis_stats(&study, pool, None).is_err() {
        return Outcome::Rejected;
    }
    let series = match timeseries::study_outputs(&study) {
        Ok(s) => s,
        Err(_) => return Outcome::Rejected,
    };
    if let Some(ts) = &series {
        let runs = ts.runs.ids(study.run_count()).len() as u64;
        let _ = study.time_series_warning(runs, ts.sample_dt_s, 8 * timeseries::columns().len());
    }
    let _ = study.warnings();
    if study.run_count() == 0 {
        return Outcome::Valid;
    }
    let cal = calibrate_within(&study, pool, 4, CALIBRATION_BUDGET_S);
    if let Some((id, why)) = cal.failures.iter().find(|(_, w)| w.starts_with("panicked")) {
        return Outcome::Panic(format!("calibration run {id}: {why}"));
    }
    assert!(cal.estimated_wall_s.is_finite() && cal.estimated_wall_s >= 0.0);
    if cal.failed > 0 {
        Outcome::CalibrationFailed
    } else {
        Outcome::Valid
    }
}

/// Paths to every node of `v`, as sequences of keys and indices.
fn nodes(v: &Value, at: &mut Vec<Step>, out: &mut Vec<Vec<Step>>) {
    out.push(at.clone());
    match v {
        Value::Object(m) => {
            for (k, c) in m {
                at.push(Step::Key(k.clone()));
                nodes(c, at, out);
                at.pop();
            }
        }
        Value::Array(a) => {
            // Long arrays (measured data do not appear here; value lists might): a few items.
            for (i, c) in a.iter().enumerate().take(4) {
                at.push(Step::Index(i));
                nodes(c, at, out);
                at.pop();
            }
        }
        _ => {}
    }
}

#[derive(Debug, Clone)]
enum Step {
    Key(String),
    Index(usize),
}

fn node_mut<'a>(v: &'a mut Value, path: &[Step]) -> &'a mut Value {
    path.iter().fold(v, |v, s| match s {
        Step::Key(k) => &mut v[k.as_str()],
        Step::Index(i) => &mut v[*i],
    })
}

fn pick<'a, T>(u: &mut Unstructured<'_>, items: &'a [T]) -> arbitrary::Result<&'a T> {
    u.choose(items)
}

/// A value of another kind, or an extreme number.
fn replacement(u: &mut Unstructured<'_>) -> arbitrary::Result<Value> {
    Ok(match u.int_in_range(0..=9)? {
        0..=4 => Value::from(*pick(u, EXTREMES)?),
        5 => Value::from(*pick(u, STRINGS)?),
        6 => Value::Null,
        7 => Value::from(u.arbitrary::<bool>()?),
        8 => Value::Array(vec![
            Value::from(*pick(u, EXTREMES)?);
            u.int_in_range(0..=3)?
        ]),
        _ => Value::Object(Map::new()),
    })
}

/// One mutation of the document, or of its text (byte flips).
fn mutate(
    doc: &mut Value,
    text: &mut Option<Vec<u8>>,
    u: &mut Unstructured<'_>,
) -> arbitrary::Result<()> {
    let mut all = Vec::new();
    nodes(doc, &mut Vec::new(), &mut all);
    let path = pick(u, &all)?.clone();
    match u.int_in_range(0..=9)? {
        0..=3 => *node_mut(doc, &path) = replacement(u)?,
        4 => {
            // Drop a key of the object holding this node.
            if let Some((Step::Key(k), parent)) = path.split_last()
                && let Value::Object(m) = node_mut(doc, parent)
            {
                m.remove(k);
            }
        }
        5 => {
            // Misspell a key: one character changed, dropped or doubled.
            if let Some((Step::Key(k), parent)) = path.split_last()
                && let Value::Object(m) = node_mut(doc, parent)
                && let Some(v) = m.remove(k)
            {
                let mut chars: Vec<char> = k.chars().collect();
                let i = u.choose_index(chars.len().max(1))?;
                match u.int_in_range(0..=2)? {
                    0 if !chars.is_empty() => chars[i] = *pick(u, &['_', 'x', '.', 'A', '['])?,
                    1 if !chars.is_empty() => {
                        chars.remove(i);
                    }
                    _ => chars.insert(i.min(chars.len()), 'e'),
                }
                m.insert(chars.into_iter().collect(), v);
            }
        }
        6 => {
            // Deep nesting, past serde_json's recursion limit of 128 or just below it.
            let depth = u.int_in_range(50..=400)?;
            let node = node_mut(doc, &path);
            let mut v = node.take();
            for d in 0..depth {
                v = if d % 2 == 0 {
                    Value::Array(vec![v])
                } else {
                    Value::Object(Map::from_iter([("parts".to_owned(), v)]))
                };
            }
            *node = v;
        }
        7 => {
            // A huge array where an array or a number was.
            let n = u.int_in_range(1_000..=5_000)?;
            let x = *pick(u, EXTREMES)?;
            *node_mut(doc, &path) = Value::Array(vec![Value::from(x); n]);
        }
        _ => {
            // Flip bytes of the text (after the structural mutations).
            let bytes = text.get_or_insert_with(Vec::new);
            bytes.push(u.arbitrary()?);
        }
    }
    Ok(())
}

/// The text of one case: the mutated document, with bytes flipped when asked.
fn case_text(source: &Value, u: &mut Unstructured<'_>) -> arbitrary::Result<Vec<u8>> {
    let mut doc = source.clone();
    let mut flips: Option<Vec<u8>> = None;
    for _ in 0..u.int_in_range(1..=3)? {
        mutate(&mut doc, &mut flips, u)?;
    }
    let mut text = serde_json::to_vec_pretty(&doc).expect("a value serialises");
    if let Some(flips) = flips {
        for f in flips {
            let i = u.choose_index(text.len())?;
            text[i] ^= f | 1;
        }
    }
    Ok(text)
}

#[test]
fn mutated_studies_are_valid_or_refused_never_a_panic_or_a_hang() {
    let cases: usize = std::env::var("RIDESWEEP_FUZZ_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(3000);
    let seed: u64 = std::env::var("RIDESWEEP_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(15);
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../studies");
    let mut sources: Vec<(PathBuf, Value)> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "json" || e == "toml"))
        .map(|p| {
            let text = std::fs::read_to_string(&p).unwrap();
            // A TOML example is mutated as the JSON document it stands for.
            let v = if p.extension().is_some_and(|e| e == "toml") {
                toml::from_str(&text).unwrap()
            } else {
                serde_json::from_str(&text).unwrap()
            };
            (p, v)
        })
        .collect();
    sources.sort_by(|a, b| a.0.cmp(&b.0));
    assert!(sources.len() >= 10, "{}", sources.len());

    // One worker on an 8 MiB stack (as the command line's main thread) runs the cases; this
    // thread is the watchdog.
    let (to_worker, cases_rx) = mpsc::channel::<(PathBuf, Vec<u8>)>();
    let (to_watchdog, outcomes) = mpsc::channel::<Outcome>();
    let worker = std::thread::Builder::new()
        .stack_size(8 << 20)
        .spawn(move || {
            let pool = thread_pool(Some(1)).unwrap();
            for (path, bytes) in cases_rx {
                let outcome = match std::str::from_utf8(&bytes) {
                    // `Study::load` reads text; a file that is not UTF-8 is refused there.
                    Err(_) => Outcome::Rejected,
                    Ok(text) => catch_unwind(AssertUnwindSafe(|| check(text, &path, &pool)))
                        .unwrap_or_else(|p| {
                            let msg = p
                                .downcast_ref::<&str>()
                                .map(|s| s.to_string())
                                .or_else(|| p.downcast_ref::<String>().cloned())
                                .unwrap_or_default();
                            Outcome::Panic(msg)
                        }),
                };
                if to_watchdog.send(outcome).is_err() {
                    break;
                }
            }
        })
        .unwrap();

    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut valid, mut cal_failed, mut rejected) = (0, 0, 0);
    let mut panics = Vec::new();
    let start = Instant::now();
    let mut entropy = vec![0u8; 4096];
    for i in 0..cases {
        let (path, source) = &sources[i % sources.len()];
        rng.fill_bytes(&mut entropy);
        let mut u = Unstructured::new(&entropy);
        let text = case_text(source, &mut u).expect("enough entropy for a case");
        to_worker.send((path.clone(), text.clone())).unwrap();
        match outcomes.recv_timeout(CASE_LIMIT) {
            Ok(Outcome::Valid) => valid += 1,
            Ok(Outcome::CalibrationFailed) => cal_failed += 1,
            Ok(Outcome::Rejected) => rejected += 1,
            Ok(Outcome::Panic(msg)) => panics.push(format!(
                "case {i} ({}): {msg}\n{}",
                path.display(),
                String::from_utf8_lossy(&text)
            )),
            Err(_) => panic!(
                "fuzz: case {i} ({}) took more than {CASE_LIMIT:?} (a hang):\n{}",
                path.display(),
                String::from_utf8_lossy(&text)
            ),
        }
    }
    drop(to_worker);
    worker.join().unwrap();
    println!(
        "fuzz: {cases} cases (seed {seed}, {} files): {rejected} rejected (exit 2), {valid} valid (exit 0), {cal_failed} valid with a failing calibration run (exit 1), {} panics, 0 hangs, in {:.1} s",
        sources.len(),
        panics.len(),
        start.elapsed().as_secs_f64()
    );
    assert!(
        panics.is_empty(),
        "{} panics:\n{}",
        panics.len(),
        panics.join("\n\n")
    );
    // The mutations reach past the parser: some cases load, some are refused by validation.
    assert!(
        valid > cases / 50 && rejected > cases / 4,
        "{valid} valid, {rejected} rejected"
    );
}

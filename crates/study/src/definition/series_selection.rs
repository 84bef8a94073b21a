//! `outputs.time_series` of a study (and `run --time-series`): which runs of a sweep get a
//! time series, at what sampling step. Typed with serde (`deny_unknown_fields`), read through
//! `serde_path_to_error` so that every error names the key path; the run ids are checked
//! against the study's run count after the shape.
//!
//! ```json
//! "outputs": { "time_series": { "runs": [0, 5] | {"every": 10}, "sample_dt_s": 0.001 } }
//! ```

use std::fmt;
use std::path::{Path, PathBuf};

use serde::Deserialize;
use serde::de::{self, Deserializer, MapAccess, SeqAccess, Visitor};
use serde_json::Value;
use thiserror::Error;

use crate::definition::spec::Study;
use ridesweep_core::error::Shown;

/// Sampling step when none is given [s].
pub const DEFAULT_SAMPLE_DT_S: f64 = 0.001;

/// Fewest samples a time series may have.
pub const MIN_SERIES_SAMPLES: f64 = 2.0;

/// Most samples a time series may have (about 0.5 GB of columns).
pub const MAX_SERIES_SAMPLES: f64 = 1e7;

/// Runs spread over a selection whose sampling step is checked when the study's outputs are
/// read (every selected run when there are no more).
const CHECKED_RUNS: u64 = 1000;

/// `outputs` of the study (or `--time-series`) is not a valid selection.
#[derive(Debug, Error)]
#[error("{}: {key}: {expected}", .file.display())]
pub struct SelectionError {
    /// The study file, or the option that gave the selection.
    pub file: PathBuf,
    /// Dotted key path, e.g. `outputs.time_series.runs[2]`.
    pub key: String,
    /// What is wrong and what was expected.
    pub expected: String,
}

/// Which runs of a sweep get a time series.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RunSelection {
    /// These run ids.
    List(Vec<u64>),
    /// Run ids `0, k, 2k, ...` (`k >= 1`).
    Every(u64),
}

impl RunSelection {
    /// The selected run ids below `run_count`, ascending and without repeats.
    pub fn ids(&self, run_count: u64) -> Vec<u64> {
        match self {
            RunSelection::List(ids) => {
                let mut v: Vec<u64> = ids.iter().copied().filter(|&i| i < run_count).collect();
                v.sort_unstable();
                v.dedup();
                v
            }
            RunSelection::Every(k) => (0..run_count).step_by((*k).max(1) as usize).collect(),
        }
    }
}

/// `outputs.time_series` of a study: which runs, at what sampling step.
#[derive(Debug, Clone, PartialEq)]
pub struct TimeSeriesOutputs {
    /// The selected runs.
    pub runs: RunSelection,
    /// Sampling step [s], finite and greater than zero.
    pub sample_dt_s: f64,
}

/// The `outputs` object of a study file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct OutputsFile {
    /// The time-series selection, if any.
    #[serde(default)]
    time_series: Option<TimeSeriesFile>,
}

/// A `time_series` object.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TimeSeriesFile {
    /// A list of run ids or `{"every": k}`.
    runs: RunsFile,
    /// Sampling step [s] (default [`DEFAULT_SAMPLE_DT_S`]).
    #[serde(default)]
    sample_dt_s: Option<SampleStep>,
}

/// `runs`: a list of run ids or `{"every": k}`.
#[derive(Debug)]
enum RunsFile {
    List(Vec<u64>),
    Every(u64),
}

/// `{"every": k}`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct EveryFile {
    every: Step,
}

/// A run id: an integer 0 or greater.
struct RunId(u64);

/// A step of at least 1.
#[derive(Debug)]
struct Step(u64);

/// A sampling step greater than zero [s].
#[derive(Debug)]
struct SampleStep(f64);

/// Accepts unsigned integers (and non-negative signed ones) through `check`.
struct Unsigned {
    expecting: &'static str,
    check: fn(u64) -> bool,
}

impl Visitor<'_> for Unsigned {
    type Value = u64;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str(self.expecting)
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<u64, E> {
        if (self.check)(v) {
            Ok(v)
        } else {
            Err(E::invalid_value(de::Unexpected::Unsigned(v), &self))
        }
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<u64, E> {
        match u64::try_from(v) {
            Ok(u) => self.visit_u64(u),
            Err(_) => Err(E::invalid_value(de::Unexpected::Signed(v), &self)),
        }
    }
}

impl<'de> Deserialize<'de> for RunId {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_u64(Unsigned {
            expecting: "a run id: an integer 0 or greater",
            check: |_| true,
        })
        .map(RunId)
    }
}

impl<'de> Deserialize<'de> for Step {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_u64(Unsigned {
            expecting: "a step of at least 1",
            check: |k| k >= 1,
        })
        .map(Step)
    }
}

impl<'de> Deserialize<'de> for SampleStep {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = f64;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a sampling step in seconds greater than zero, e.g. 0.001")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<f64, E> {
                if v.is_finite() && v > 0.0 {
                    Ok(v)
                } else {
                    Err(E::invalid_value(de::Unexpected::Float(v), &self))
                }
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<f64, E> {
                self.visit_f64(v as f64)
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<f64, E> {
                self.visit_f64(v as f64)
            }
        }
        d.deserialize_f64(V).map(SampleStep)
    }
}

impl<'de> Deserialize<'de> for RunsFile {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RunsFile;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a list of run ids, e.g. [0, 5], or {\"every\": 10}")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<RunsFile, A::Error> {
                let mut ids = Vec::with_capacity(seq.size_hint().unwrap_or(0));
                while let Some(RunId(id)) = seq.next_element()? {
                    ids.push(id);
                }
                Ok(RunsFile::List(ids))
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<RunsFile, A::Error> {
                let every = EveryFile::deserialize(de::value::MapAccessDeserializer::new(map))?;
                Ok(RunsFile::Every(every.every.0))
            }
        }
        d.deserialize_any(V)
    }
}

/// The `outputs.time_series` of a loaded study, if it asks for one.
///
/// Reads `study.document["outputs"]`; see [`parse_outputs`]. The sampling step is checked
/// against the selected runs ([`check_sample_step`]), so `check` refuses what `run` would.
pub fn study_outputs(study: &Study) -> Result<Option<TimeSeriesOutputs>, SelectionError> {
    let ts = match study.document.get("outputs") {
        None | Some(Value::Null) => None,
        Some(outputs) => parse_outputs(outputs, &study.path, "outputs", study.run_count())?,
    };
    if let Some(ts) = &ts {
        check_sample_step(study, ts, &study.path, "outputs.time_series.sample_dt_s")?;
    }
    Ok(ts)
}

/// Refuses a sampling step that gives fewer than [`MIN_SERIES_SAMPLES`] or more than
/// [`MAX_SERIES_SAMPLES`] samples (`t_max_s / sample_dt_s + 1`) in a selected run: every one,
/// or [`CHECKED_RUNS`] spread over the selection when it holds more. The error names `file`,
/// `key` and the first run that does not fit.
pub fn check_sample_step(
    study: &Study,
    ts: &TimeSeriesOutputs,
    file: &Path,
    key: &str,
) -> Result<(), SelectionError> {
    let n = study.run_count();
    let listed = match &ts.runs {
        RunSelection::List(_) => ts.runs.ids(n),
        RunSelection::Every(_) => Vec::new(),
    };
    let (count, every) = match &ts.runs {
        RunSelection::List(_) => (listed.len() as u64, None),
        RunSelection::Every(k) => {
            let k = (*k).max(1);
            (n.div_ceil(k), Some(k))
        }
    };
    let stride = count.div_ceil(CHECKED_RUNS).max(1);
    let dt = ts.sample_dt_s;
    for i in (0..count).step_by(stride as usize) {
        let id = every.map_or_else(|| listed[i as usize], |k| i * k);
        // Every run of a loaded study is valid; a run that is not has no series to check.
        let Ok(spec) = study.run(id) else { continue };
        let t_max = spec.t_max_s;
        let samples = t_max / dt + 1.0;
        let expected = if samples < MIN_SERIES_SAMPLES {
            format!(
                "sampling step {} s is longer than run {id} (t_max_s = {} s), which would have a single sample: give a step of at most {} s",
                Shown(dt),
                Shown(t_max),
                Shown(t_max)
            )
        } else if samples > MAX_SERIES_SAMPLES {
            format!(
                "sampling step {} s gives {samples:.0} samples over the {} s of run {id} (t_max_s / sample_dt_s + 1), more than {MAX_SERIES_SAMPLES:.0}: give a step of at least {:.2e} s",
                Shown(dt),
                Shown(t_max),
                round_up(t_max / (MAX_SERIES_SAMPLES - 1.0))
            )
        } else {
            continue;
        };
        return Err(SelectionError {
            file: file.to_owned(),
            key: key.to_owned(),
            expected,
        });
    }
    Ok(())
}

/// Validates an `outputs` object, `{"time_series": {"runs": [0, 5] | {"every": k},
/// "sample_dt_s": 0.001}}`, naming `file` and the key path (from `key`) in errors.
pub fn parse_outputs(
    outputs: &Value,
    file: &Path,
    key: &str,
    run_count: u64,
) -> Result<Option<TimeSeriesOutputs>, SelectionError> {
    require_object(outputs, file, key, "{\"time_series\": {...}}")?;
    if let Some(ts) = outputs.get("time_series").filter(|v| !v.is_null()) {
        require_object(
            ts,
            file,
            &format!("{key}.time_series"),
            "{\"runs\": [0, 5]} with optionally `sample_dt_s`",
        )?;
    }
    let typed: OutputsFile = read(outputs, file, key)?;
    typed
        .time_series
        .map(|ts| checked(ts, file, &format!("{key}.time_series"), run_count))
        .transpose()
}

/// Validates a `time_series` object: `runs` (a list of run ids or `{"every": k}`) and an
/// optional `sample_dt_s` (default [`DEFAULT_SAMPLE_DT_S`]).
pub fn parse_time_series(
    ts: &Value,
    file: &Path,
    key: &str,
    run_count: u64,
) -> Result<TimeSeriesOutputs, SelectionError> {
    require_object(
        ts,
        file,
        key,
        "{\"runs\": [0, 5]} with optionally `sample_dt_s`",
    )?;
    let typed: TimeSeriesFile = read(ts, file, key)?;
    checked(typed, file, key, run_count)
}

/// Refuses anything but an object (serde would read an array as the fields in order).
fn require_object(v: &Value, file: &Path, key: &str, like: &str) -> Result<(), SelectionError> {
    if v.is_object() {
        return Ok(());
    }
    Err(SelectionError {
        file: file.to_owned(),
        key: key.to_owned(),
        expected: format!("expected an object like {like}"),
    })
}

/// Deserialises `v` at `key`, turning serde's message into the key path and what to give.
fn read<'a, T: Deserialize<'a>>(v: &'a Value, file: &Path, key: &str) -> Result<T, SelectionError> {
    serde_path_to_error::deserialize(v).map_err(|e| {
        let path = e.path().to_string();
        let message = e.into_inner().to_string();
        let mut key = if path == "." {
            key.to_owned()
        } else {
            format!("{key}.{path}")
        };
        let expected = if let Some(rest) = message.strip_prefix("unknown field `") {
            let expected = rest.split_once(", expected ").map_or("", |(_, e)| e);
            format!("unknown key: expected {expected}")
        } else if let Some(rest) = message.strip_prefix("missing field `") {
            let field = rest.split('`').next().unwrap_or_default();
            key = format!("{key}.{field}");
            match field {
                "runs" => "missing: give a list of run ids, e.g. [0, 5], or {\"every\": 10}".into(),
                "every" => "missing: give a step of at least 1".into(),
                _ => "missing".into(),
            }
        } else {
            // "invalid type: integer `-1`, expected a run id: ..." -> "expected ..., not ..."
            match message.split_once(", expected ") {
                Some((found, expected)) => {
                    let found = found
                        .trim_start_matches("invalid type: ")
                        .trim_start_matches("invalid value: ");
                    format!("expected {expected}, not {found}")
                }
                None => message,
            }
        };
        SelectionError {
            file: file.to_owned(),
            key,
            expected,
        }
    })
}

/// `x > 0` rounded up to three significant digits (a step that is shown is one that fits).
fn round_up(x: f64) -> f64 {
    let unit = 10f64.powf(x.log10().floor() - 2.0);
    (x / unit).ceil() * unit
}

/// The typed selection with its run ids checked against the study.
fn checked(
    ts: TimeSeriesFile,
    file: &Path,
    key: &str,
    run_count: u64,
) -> Result<TimeSeriesOutputs, SelectionError> {
    let runs = match ts.runs {
        RunsFile::List(ids) => {
            if let Some((i, id)) = ids.iter().enumerate().find(|(_, id)| **id >= run_count) {
                return Err(SelectionError {
                    file: file.to_owned(),
                    key: format!("{key}.runs[{i}]"),
                    expected: format!(
                        "run {id} does not exist: the study has {run_count} runs (0 to {})",
                        run_count.saturating_sub(1)
                    ),
                });
            }
            RunSelection::List(ids)
        }
        RunsFile::Every(k) => RunSelection::Every(k),
    };
    Ok(TimeSeriesOutputs {
        runs,
        sample_dt_s: ts.sample_dt_s.map_or(DEFAULT_SAMPLE_DT_S, |s| s.0),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn parse(v: Value, runs: u64) -> Result<Option<TimeSeriesOutputs>, SelectionError> {
        parse_outputs(&v, Path::new("s.json"), "outputs", runs)
    }

    #[test]
    fn selections_parse_and_bad_ones_name_the_key() {
        let ok = parse(json!({"time_series": {"runs": [5, 0, 5]}}), 6)
            .unwrap()
            .unwrap();
        assert_eq!(ok.runs.ids(6), vec![0, 5]);
        assert_eq!(ok.sample_dt_s, DEFAULT_SAMPLE_DT_S);
        let every = parse(
            json!({"time_series": {"runs": {"every": 4}, "sample_dt_s": 0.002}}),
            10,
        )
        .unwrap()
        .unwrap();
        assert_eq!(every.runs.ids(10), vec![0, 4, 8]);
        assert_eq!(every.sample_dt_s, 0.002);
        let whole = parse(json!({"time_series": {"runs": [1], "sample_dt_s": 1}}), 3)
            .unwrap()
            .unwrap();
        assert_eq!(whole.sample_dt_s, 1.0);
        assert!(parse(json!({}), 3).unwrap().is_none());
        assert!(parse(json!({"time_series": null}), 3).unwrap().is_none());
        let cases = [
            (
                json!({"time_serie": {}}),
                "s.json: outputs.time_serie: unknown key: expected `time_series`",
            ),
            (
                json!({"time_series": {"runs": [0, 7]}}),
                "outputs.time_series.runs[1]: run 7 does not exist: the study has 3 runs (0 to 2)",
            ),
            (
                json!({"time_series": {"runs": [0, -1]}}),
                "outputs.time_series.runs[1]: expected a run id: an integer 0 or greater, not integer `-1`",
            ),
            (
                json!({"time_series": {"runs": [0.5]}}),
                "outputs.time_series.runs[0]: expected a run id",
            ),
            (
                json!({"time_series": {"runs": {"every": 0}}}),
                "outputs.time_series.runs.every: expected a step of at least 1",
            ),
            (
                json!({"time_series": {"runs": {}}}),
                "outputs.time_series.runs.every: missing: give a step",
            ),
            (
                json!({"time_series": {"runs": {"each": 2}}}),
                "outputs.time_series.runs.each: unknown key: expected `every`",
            ),
            (
                json!({"time_series": {"runs": "all"}}),
                "outputs.time_series.runs: expected a list of run ids, e.g. [0, 5], or {\"every\": 10}",
            ),
            (
                json!({"time_series": {}}),
                "outputs.time_series.runs: missing: give a list of run ids",
            ),
            (
                json!({"time_series": {"runs": [0], "sample_dt_s": 0}}),
                "outputs.time_series.sample_dt_s: expected a sampling step in seconds greater than zero",
            ),
            (
                json!({"time_series": {"runs": [0], "sample_dt_s": "1ms"}}),
                "outputs.time_series.sample_dt_s: expected a sampling step",
            ),
            (
                json!({"time_series": {"runs": [0], "dt": 1}}),
                "outputs.time_series.dt: unknown key: expected `runs` or `sample_dt_s`",
            ),
            (
                json!({"time_series": [[0]]}),
                "outputs.time_series: expected an object",
            ),
            (json!([1]), "outputs: expected an object"),
        ];
        for (v, want) in cases {
            let e = parse(v.clone(), 3).unwrap_err().to_string();
            assert!(e.contains(want), "{v}: got `{e}`, want `{want}`");
        }
    }
}

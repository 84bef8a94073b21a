//! `manifest.json` (or `manifest-shard-K-of-N.json`): what an output directory holds.
//!
//! The manifest describes exactly the committed parts of its share: it is rebuilt from the part
//! footers and rewritten atomically (temporary file, sync, rename, directory sync) after every
//! part. The part files are the truth; a manifest that lags behind them (a kill between a part's
//! rename and the manifest update) is simply rebuilt on `--resume` and by `ridesweep status`.

use std::collections::BTreeMap;
use std::fs;
use std::io;
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use serde::{Deserialize, Serialize};

use crate::dataset::output::{OutputError, PartFooter, SUMMARY_DIR, write_atomic};
use crate::definition::shard::Shard;

/// Format tag of the manifest.
pub const FORMAT: &str = "ridesweep-manifest/1";

/// The manifest of one share (the whole study, or one shard).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Always [`FORMAT`].
    pub format: String,
    /// The program that wrote it.
    pub program: Program,
    /// The study as expanded.
    pub study: StudyEntry,
    /// The shard, `None` for the whole study.
    pub shard: Option<ShardEntry>,
    /// Runs per part of this dataset; part `p` holds runs `p * rows_per_part ..`.
    pub rows_per_part: u64,
    /// Run counts of this share.
    pub runs: RunCounts,
    /// Committed parts of this share and pieces of parts, in run order.
    pub parts: Vec<PartEntry>,
    /// Timings over all sessions.
    pub timings: Timings,
    /// Whether every part of the share is committed.
    pub complete: bool,
    /// The share's solver audit (`run --audit N`), when one was made.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub audit: Option<AuditEntry>,
    /// The `N` of an audit (`run --audit N`) that began writing and has not ended (a signal
    /// stopped it): `status` reports it until a `--resume --audit N` ends it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub audit_begun: Option<u64>,
    /// The share's time-series pass, once it began (`outputs.time_series` or `--time-series`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_series: Option<SeriesEntry>,
}

/// What `manifest.json` says about the time series of its share.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SeriesEntry {
    /// Runs of the share whose time series are selected.
    pub runs: u64,
    /// Their sampling step [s].
    pub sample_dt_s: f64,
    /// Whether the pass ended (every selected run written, or its failure reported); false
    /// while it runs and after a kill or a signal, until `--resume` ends it.
    pub complete: bool,
}

/// Name and version of the writing program.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Program {
    /// `ridesweep`.
    pub name: String,
    /// Its version.
    pub version: String,
}

/// The study as the runner saw it.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyEntry {
    /// Study name.
    pub name: String,
    /// The study file as given on the command line.
    pub path: PathBuf,
    /// Its description.
    pub description: Option<String>,
    /// Hex SHA-256 of the study.
    pub hash: String,
    /// Swept axes, in column order.
    pub axes: Vec<String>,
    /// Runs in the whole study.
    pub runs: u64,
    /// The study document (written with its axis maps in file order).
    pub document: serde_json::Value,
    /// The file order of its axis maps with two or more axes.
    #[serde(default)]
    pub axis_order: Vec<crate::definition::order::SectionOrder>,
    /// The solver's results revision ([`ridesweep_core::RESULTS_REVISION`]) that computed the
    /// results (absent in manifests of ridesweep 0.1.0 before it was recorded).
    #[serde(default)]
    pub results_revision: Option<u32>,
    /// The measured-road files read, with the hex SHA-256 of their bytes.
    #[serde(default)]
    pub data_files: Vec<DataFile>,
    /// Part files of the critical-speed table (`critical/part-00000.parquet` ..) that the whole
    /// study writes (0 without `critical_speed` blocks, and in manifests written before it was
    /// recorded).
    #[serde(default)]
    pub critical_parts: u64,
    /// The cut of the critical-speed table into parts
    /// ([`crate::dataset::critical::CRITICAL_CUT`]; 0 without `critical_speed` blocks, and in
    /// manifests of the earlier cut).
    #[serde(default)]
    pub critical_cut: u32,
    /// The absolute directory of the study file when it was run, so that readers of the stored
    /// study (`analyze`) find its measured-road files from any working directory (absent in
    /// manifests written before it was recorded).
    #[serde(default)]
    pub study_dir: Option<PathBuf>,
}

/// `path` as text, U+FFFD where it is not UTF-8.
fn lossy_path<S: serde::Serializer>(path: &Path, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(&path.to_string_lossy())
}

/// A measured-road file of a study, as recorded.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DataFile {
    /// The file, as resolved against the study file's directory (stored as text, lossily
    /// when the name is not UTF-8).
    #[serde(serialize_with = "lossy_path")]
    pub path: PathBuf,
    /// Hex SHA-256 of its bytes.
    pub sha256: String,
}

impl StudyEntry {
    /// The study file as found from here: under [`StudyEntry::study_dir`] when that was
    /// recorded and the path given was relative, else the path given.
    pub fn study_file(&self) -> PathBuf {
        match (&self.study_dir, self.path.file_name()) {
            (Some(dir), Some(name)) if self.path.is_relative() => dir.join(name),
            _ => self.path.clone(),
        }
    }
}

impl Serialize for StudyEntry {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mut st = s.serialize_struct("StudyEntry", 13)?;
        st.serialize_field("name", &self.name)?;
        // Paths as text, a name that is not UTF-8 with U+FFFD in its place: serde refuses
        // such a path, and a study in such a folder is run all the same.
        st.serialize_field("path", &self.path.to_string_lossy())?;
        st.serialize_field("description", &self.description)?;
        st.serialize_field("hash", &self.hash)?;
        st.serialize_field("axes", &self.axes)?;
        st.serialize_field("runs", &self.runs)?;
        st.serialize_field(
            "document",
            &crate::definition::order::OrderedDocument {
                value: &self.document,
                order: &self.axis_order,
            },
        )?;
        st.serialize_field("axis_order", &self.axis_order)?;
        st.serialize_field("results_revision", &self.results_revision)?;
        st.serialize_field("data_files", &self.data_files)?;
        st.serialize_field("critical_parts", &self.critical_parts)?;
        st.serialize_field("critical_cut", &self.critical_cut)?;
        st.serialize_field(
            "study_dir",
            &self.study_dir.as_ref().map(|d| d.to_string_lossy()),
        )?;
        st.end()
    }
}

/// A shard, as recorded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShardEntry {
    /// This shard (0-based).
    pub index: u32,
    /// Number of shards.
    pub count: u32,
}

/// Run counts of a share.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunCounts {
    /// Runs assigned to this share (the whole study when unsharded).
    pub total: u64,
    /// Runs in committed parts.
    pub done: u64,
    /// Committed runs with status `ok`.
    pub ok: u64,
    /// Committed runs that failed.
    pub failed: u64,
    /// Runs still to compute.
    pub missing: u64,
}

/// One committed part.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PartEntry {
    /// Path relative to the output directory, e.g. `summary/part-00003.parquet`, or
    /// `summary/part-00003-r000000000030-n00000004.parquet` for a piece of a part.
    pub file: String,
    /// Global part index.
    pub index: u64,
    /// First run id.
    pub first_run_id: u64,
    /// Last run id (inclusive).
    pub last_run_id: u64,
    /// Rows in the part.
    pub rows: u64,
    /// Rows with status `ok`.
    pub ok: u64,
    /// Failed rows.
    pub failed: u64,
}

/// Wall-clock record over all sessions that worked on this share.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Timings {
    /// Start of the first session, UTC (RFC 3339).
    pub start_utc: String,
    /// Last update, UTC.
    pub updated_utc: String,
    /// When the share was completed, UTC; `None` while parts are missing.
    pub end_utc: Option<String>,
    /// Wall time summed over sessions [s].
    pub wall_s: f64,
    /// Number of sessions (1 + number of resumes).
    pub sessions: u32,
}

impl Timings {
    /// Timings of a first session starting now.
    pub fn starting_now() -> Self {
        let now = utc_now();
        Self {
            start_utc: now.clone(),
            updated_utc: now,
            end_utc: None,
            wall_s: 0.0,
            sessions: 1,
        }
    }
}

impl From<Shard> for Option<ShardEntry> {
    fn from(s: Shard) -> Self {
        (!s.is_all()).then_some(ShardEntry {
            index: s.index,
            count: s.count,
        })
    }
}

impl Manifest {
    /// The manifest of `shard`'s share given its committed parts and pieces (by first run id).
    pub fn build(
        study: StudyEntry,
        shard: Shard,
        rows_per_part: u64,
        parts: &BTreeMap<u64, PartFooter>,
        timings: Timings,
    ) -> Self {
        let total = share_runs(study.runs, rows_per_part, shard);
        let mut runs = RunCounts {
            total,
            ..RunCounts::default()
        };
        let parts: Vec<PartEntry> = parts
            .values()
            .map(|p| {
                runs.done += p.rows;
                runs.ok += p.ok;
                runs.failed += p.failed;
                PartEntry {
                    file: format!("{SUMMARY_DIR}/{}", p.file_name()),
                    index: p.index,
                    first_run_id: p.first_run_id,
                    last_run_id: (p.first_run_id + p.rows).saturating_sub(1),
                    rows: p.rows,
                    ok: p.ok,
                    failed: p.failed,
                }
            })
            .collect();
        runs.missing = total.saturating_sub(runs.done);
        let mut timings = timings;
        timings.updated_utc = utc_now();
        let complete = runs.missing == 0;
        if complete && timings.end_utc.is_none() {
            timings.end_utc = Some(timings.updated_utc.clone());
        }
        Manifest {
            format: FORMAT.to_owned(),
            program: Program {
                name: "ridesweep".to_owned(),
                version: env!("CARGO_PKG_VERSION").to_owned(),
            },
            study,
            shard: shard.into(),
            rows_per_part,
            runs,
            parts,
            timings,
            complete,
            audit: None,
            audit_begun: None,
            time_series: None,
        }
    }

    /// The shard this manifest describes.
    pub fn shard(&self) -> Shard {
        self.shard.map_or(Shard::ALL, |s| Shard {
            index: s.index,
            count: s.count,
        })
    }

    /// Reads a manifest.
    pub fn load(path: &Path) -> Result<Manifest, OutputError> {
        // A regular file of sensible size: a FIFO blocked every reader, and `/dev/zero` filled
        // the memory.
        let bytes = crate::definition::source::read_document(path)
            .map_err(OutputError::fs("read the manifest", path))?;
        let text = String::from_utf8(bytes).map_err(|e| OutputError::NotAManifest {
            path: path.to_owned(),
            reason: format!("not UTF-8 text: {e}"),
        })?;
        serde_json::from_str(&text).map_err(|e| OutputError::NotAManifest {
            path: path.to_owned(),
            reason: e.to_string(),
        })
    }

    /// Writes the manifest atomically into `out_dir` under its shard's name.
    pub fn store(&self, out_dir: &Path) -> Result<(), OutputError> {
        let mut text = serde_json::to_string_pretty(self).expect("a manifest serialises");
        text.push('\n');
        write_atomic(&out_dir.join(self.shard().manifest_name()), text.as_bytes())
    }
}

/// Number of parts of a study.
pub fn part_count(study_runs: u64, rows_per_part: u64) -> u64 {
    study_runs.div_ceil(rows_per_part)
}

/// Run ids `first..end` of part `index`.
pub fn part_range(index: u64, study_runs: u64, rows_per_part: u64) -> std::ops::Range<u64> {
    let first = index * rows_per_part;
    first.min(study_runs)..(first + rows_per_part).min(study_runs)
}

/// The runs of `block` not in any of the `covered` ranges (given in order, not overlapping).
pub fn missing_runs(
    block: std::ops::Range<u64>,
    covered: impl IntoIterator<Item = std::ops::Range<u64>>,
) -> Vec<std::ops::Range<u64>> {
    let mut missing = Vec::new();
    let mut at = block.start;
    for c in covered {
        if c.start > at {
            missing.push(at..c.start.min(block.end));
        }
        at = at.max(c.end);
    }
    if at < block.end {
        missing.push(at..block.end);
    }
    missing
}

/// Runs in `shard`'s share of a study.
pub fn share_runs(study_runs: u64, rows_per_part: u64, shard: Shard) -> u64 {
    (0..part_count(study_runs, rows_per_part))
        .filter(|&p| shard.owns(p))
        .map(|p| part_range(p, study_runs, rows_per_part).count() as u64)
        .sum()
}

/// Manifest files in `out_dir` (`manifest.json`, `manifest-shard-K-of-N.json`), sorted, and
/// temporary manifest files left by an interrupted writer.
pub fn list_manifests(out_dir: &Path) -> Result<(Vec<PathBuf>, Vec<PathBuf>), OutputError> {
    let (mut found, mut temps) = (Vec::new(), Vec::new());
    let entries = match fs::read_dir(out_dir) {
        Ok(e) => e,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok((found, temps)),
        Err(e) => {
            return Err(OutputError::fs("list the output directory", out_dir)(e));
        }
    };
    for entry in entries {
        let entry = entry.map_err(OutputError::fs("list the output directory", out_dir))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        if is_manifest_name(&name) {
            found.push(entry.path());
        } else if name
            .strip_prefix('.')
            .and_then(|n| n.strip_suffix(".tmp"))
            .is_some_and(is_manifest_name)
        {
            temps.push(entry.path());
        }
    }
    found.sort();
    temps.sort();
    Ok((found, temps))
}

/// Whether `name` is the file name of a manifest (`manifest.json`, `manifest-shard-K-of-N.json`).
pub(crate) fn is_manifest_name(name: &str) -> bool {
    name == "manifest.json"
        || name
            .strip_prefix("manifest-shard-")
            .and_then(|n| n.strip_suffix(".json"))
            .and_then(|n| n.split_once("-of-"))
            .is_some_and(|(k, n)| k.parse::<u32>().is_ok() && n.parse::<u32>().is_ok())
}

/// Now as an RFC 3339 UTC timestamp with second resolution.
pub fn utc_now() -> String {
    let secs = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    utc_string(secs)
}

/// Whether a time-series pass that did not end, of `(shard, sampling step, last update)`,
/// is superseded: every part of `shard` (of `runs` runs in parts of `rows_per_part`) belongs
/// to a share of this study whose pass ended (`ended`) at the same step, or ended later (in a
/// later second; passes of overlapping shares never run at once, so it rewrote every series
/// it selected after the unfinished pass stopped). A series is one function of the study, the
/// run and the step, written whole or not at all, so what the unfinished pass left at the
/// same step is the same. A sweep finished with another split (an array of 4 after a
/// cancelled array of 2, or one unsharded `--resume`) otherwise left `status` incomplete for
/// good (a Slurm review).
fn superseded(
    (shard, dt_s, updated): (Shard, f64, &str),
    ended: &[(Shard, f64, &str)],
    runs: u64,
    rows_per_part: u64,
) -> bool {
    (0..part_count(runs, rows_per_part))
        .filter(|&p| shard.owns(p))
        .all(|p| {
            ended
                .iter()
                .any(|(s, dt, at)| s.owns(p) && (dt.to_bits() == dt_s.to_bits() || *at > updated))
        })
}

/// Seconds since the Unix epoch as `YYYY-MM-DDThh:mm:ssZ` (proleptic Gregorian calendar).
pub fn utc_string(unix_s: u64) -> String {
    let days = (unix_s / 86_400) as i64;
    let rem = unix_s % 86_400;
    // Howard Hinnant's civil_from_days.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem / 60 % 60,
        rem % 60
    )
}

/// What an output directory holds, across all shards, trusting the part files.
#[derive(Debug, Clone, Default)]
pub struct DirStatus {
    /// Name of the study most of the results belong to.
    pub study_name: String,
    /// Its hash.
    pub study_hash: String,
    /// Runs in that study.
    pub study_runs: u64,
    /// Part size, when known.
    pub rows_per_part: Option<u64>,
    /// Committed whole parts of the study.
    pub parts: u64,
    /// Committed pieces of parts under way (commits by time or on a signal).
    pub pieces: u64,
    /// Runs in committed parts.
    pub done: u64,
    /// Of which `ok`.
    pub ok: u64,
    /// Of which failed.
    pub failed: u64,
    /// Runs not yet committed.
    pub missing: u64,
    /// The first few ranges of missing run ids.
    pub missing_ranges: Vec<std::ops::Range<u64>>,
    /// Per manifest found.
    pub shares: Vec<ShareStatus>,
    /// Files of other studies, and files in `summary/` that are not parts of this dataset.
    pub foreign: Vec<String>,
    /// Parts that cannot be decoded (their runs count as missing).
    pub damaged: Vec<String>,
    /// Parts of the runs table (`runs/`) missing or unreadable beside whole summary parts.
    pub runs_table: Vec<String>,
    /// Part files of the critical-speed table (`critical/`) that the study writes and that are
    /// not there (a sweep stopped during its critical-speed pass), by index.
    pub critical_missing: Vec<u64>,
    /// Whether a manifest of this study records the critical-speed table in the earlier cut
    /// into parts (1000 combinations to a part): `--resume` searches it again.
    pub critical_old_cut: bool,
    /// Searched combinations of the critical-speed table whose search failed (their rows'
    /// `status` says why).
    pub critical_failed: u64,
    /// Manifests of shares whose time-series pass began but did not end, with the runs it
    /// selected.
    pub series_incomplete: Vec<(String, u64)>,
    /// Manifests of shares whose audit began but did not end, with its `N`.
    pub audit_incomplete: Vec<(String, u64)>,
    /// Time-series files (`timeseries/run_id=N/part-00000.parquet`) that are not readable
    /// time series of this study (a truncated file passed for complete).
    pub series_unreadable: Vec<PathBuf>,
    /// Temporary files left by interrupted writers.
    pub temps: u64,
}

/// The state of one share (one manifest) according to the parts on disk.
#[derive(Debug, Clone)]
pub struct ShareStatus {
    /// Manifest file name.
    pub file: String,
    /// The share.
    pub shard: Shard,
    /// Counts rebuilt from the parts on disk.
    pub runs: RunCounts,
    /// Parts and pieces listed by the manifest itself (it may lag behind the files after a
    /// kill).
    pub listed_parts: u64,
    /// Parts and pieces of the share on disk.
    pub parts_on_disk: u64,
    /// Last update recorded in the manifest.
    pub updated_utc: String,
}

/// Reads all manifests and parts in `dir`. `None` when it holds no ridesweep results.
pub fn dir_status(dir: &Path) -> Result<Option<DirStatus>, OutputError> {
    dir_status_with(dir, true)
}

/// Every row of the dataset in `dir/summary/` ([`crate::dataset::output::read_summary`]),
/// after the checks of `ridesweep status`: a part of another study (by the manifests' hash), a
/// copy of a part, a misnamed or a damaged part is refused, never read into the rows.
pub fn read_dataset(dir: &Path) -> Result<Vec<arrow_array::RecordBatch>, OutputError> {
    check_dataset(dir)?;
    crate::dataset::output::read_summary(dir)
}

/// The checks of [`read_dataset`] alone, for readers that read the parts themselves.
pub fn check_dataset(dir: &Path) -> Result<(), OutputError> {
    checked_status(dir).map(|_| ())
}

/// [`check_dataset`], returning the status it read (from the footers), `None` for a directory
/// without results.
pub fn checked_status(dir: &Path) -> Result<Option<DirStatus>, OutputError> {
    let st = dir_status_with(dir, false)?;
    if let Some(st) = &st {
        let problems: Vec<&String> = st.foreign.iter().chain(&st.damaged).collect();
        if !problems.is_empty() {
            return Err(OutputError::NotOneDataset {
                dir: dir.to_owned(),
                problems: problems
                    .iter()
                    .map(|p| p.as_str())
                    .collect::<Vec<_>>()
                    .join("; "),
                foreign: !st.foreign.is_empty(),
            });
        }
    }
    Ok(st)
}

/// [`dir_status`], decoding every part's rows when `decode` (else from their footers alone: a
/// damaged page then goes unseen).
pub fn dir_status_with(dir: &Path, decode: bool) -> Result<Option<DirStatus>, OutputError> {
    use crate::dataset::output::{ListedPart, list_summary, read_listed_part};
    let (manifest_paths, manifest_temps) = list_manifests(dir)?;
    let listing = list_summary(dir)?;
    let mut st = DirStatus {
        temps: (manifest_temps.len() + listing.temps.len()) as u64,
        ..DirStatus::default()
    };
    let mut manifests = Vec::new();
    for path in manifest_paths {
        match Manifest::load(&path) {
            Ok(m) => manifests.push((path, m)),
            Err(e) if e.is_io() => return Err(e),
            Err(e) => st.foreign.push(e.to_string()),
        }
    }
    let mut parts = Vec::new();
    for (index, path) in listing.parts {
        match read_listed_part(index, &path, decode)? {
            None => {}
            Some(ListedPart::Part(p)) => parts.push(p),
            Some(ListedPart::Damaged(e)) => st.damaged.push(e.to_string()),
            Some(ListedPart::NotOurs(e)) => st.foreign.push(e.to_string()),
        }
    }
    for path in &listing.strays {
        let e = crate::dataset::output::SummaryListing::stray_error(path);
        st.foreign.push(e.to_string());
    }
    // The study: the hash most manifests carry, or without manifests most parts.
    let mut votes: BTreeMap<&str, usize> = BTreeMap::new();
    let hashes: Vec<&str> = if manifests.is_empty() {
        parts.iter().map(|p| p.study_hash.as_str()).collect()
    } else {
        manifests
            .iter()
            .map(|(_, m)| m.study.hash.as_str())
            .collect()
    };
    for h in hashes {
        *votes.entry(h).or_default() += 1;
    }
    let Some(hash) = votes
        .iter()
        .max_by_key(|(_, n)| **n)
        .map(|(h, _)| h.to_string())
    else {
        return Ok(
            (!st.foreign.is_empty() || !st.damaged.is_empty() || st.temps > 0).then_some(st),
        );
    };
    st.study_hash = hash.clone();
    let mut critical_parts = 0;
    for (path, m) in &manifests {
        if m.study.hash == hash {
            st.study_name = m.study.name.clone();
            st.study_runs = m.study.runs;
            st.rows_per_part = Some(m.rows_per_part);
            critical_parts = critical_parts.max(m.study.critical_parts);
            st.critical_old_cut |= m.study.critical_parts > 0
                && m.study.critical_cut != crate::dataset::critical::CRITICAL_CUT;
        } else {
            st.foreign.push(format!(
                "{}: results of another study, `{}`",
                path.display(),
                m.study.name
            ));
        }
    }
    for (_, path) in crate::dataset::timeseries::list_partitions(dir)? {
        if crate::dataset::timeseries::read_stamp(&path).is_none_or(|(h, _)| h != hash) {
            st.series_unreadable.push(path);
        }
    }
    let critical = dir.join(crate::dataset::critical::CRITICAL_DIR);
    st.critical_missing = (0..critical_parts)
        .filter(|&i| {
            !critical
                .join(crate::dataset::output::part_file_name(i))
                .is_file()
        })
        .collect();
    for i in 0..critical_parts {
        let path = critical.join(crate::dataset::output::part_file_name(i));
        if path.is_file() {
            // A damaged part is reported like a damaged summary part (it stopped `status`
            // with an I/O error, exit 4).
            match crate::dataset::critical::failed_searches(&path) {
                Ok(n) => st.critical_failed += n,
                Err(e @ OutputError::Damaged { .. }) => st.damaged.push(e.to_string()),
                Err(e) => return Err(e),
            }
        }
    }
    let mut on_disk: BTreeMap<u64, PartFooter> = BTreeMap::new();
    for p in parts {
        if p.study_hash != hash {
            st.foreign.push(format!(
                "{}: a part of another study; move it out of the way",
                p.path.display()
            ));
            continue;
        }
        if st.study_name.is_empty() {
            // Listed parts carry no document: read this one's.
            st.study_name = crate::dataset::output::read_part(&p.path)
                .ok()
                .and_then(|p| p.study_document)
                .as_ref()
                .and_then(|d| d.get("name"))
                .and_then(|n| n.as_str())
                .unwrap_or("")
                .to_owned();
        }
        // Runs that an earlier part already holds: a copy, not a part of this dataset.
        if let Some(q) = p.footer.overlapped_in(&on_disk).map(|q| q.file_name()) {
            st.foreign.push(format!(
                "{}: its runs {}..{} are also in {q}; move the copy out of the way",
                p.path.display(),
                p.footer.first_run_id,
                p.footer.first_run_id + p.footer.rows
            ));
            continue;
        }
        // A part of this study written at another part size (copied from another directory):
        // its index names other runs than its rows hold.
        if let Some(rpp) = st.rows_per_part
            && p.footer.rows_per_part != rpp
        {
            st.foreign.push(format!(
                "{}: written with {} runs per part, not this dataset's {rpp}; move it out of the way",
                p.path.display(),
                p.footer.rows_per_part
            ));
            continue;
        }
        st.study_runs = p.footer.study_runs;
        st.rows_per_part.get_or_insert(p.footer.rows_per_part);
        on_disk.insert(p.footer.first_run_id, p.footer);
    }
    st.parts = on_disk.values().filter(|p| p.is_whole()).count() as u64;
    // The runs table: a part per whole summary part, of this study and its row count.
    for p in on_disk.values().filter(|p| p.is_whole()) {
        let name = crate::dataset::output::part_file_name(p.index);
        let path = dir.join(crate::dataset::runs::RUNS_DIR).join(&name);
        let problem = match crate::dataset::runs::read_footer(&path) {
            _ if !path.exists() => Some("missing"),
            None => Some("unreadable"),
            Some((h, rows)) if h != hash || rows != p.rows => Some("not this part's runs"),
            Some(_) => None,
        };
        if let Some(problem) = problem {
            st.runs_table.push(format!(
                "{}: {problem}; `run --resume` writes it again from the study",
                path.display()
            ));
        }
    }
    st.pieces = on_disk.len() as u64 - st.parts;
    for p in on_disk.values() {
        st.done += p.rows;
        st.ok += p.ok;
        st.failed += p.failed;
    }
    st.missing = st.study_runs.saturating_sub(st.done);
    if let Some(rpp) = st.rows_per_part {
        'blocks: for index in 0..part_count(st.study_runs, rpp) {
            let block = part_range(index, st.study_runs, rpp);
            let covered = on_disk.range(block.clone()).map(|(_, p)| p.run_range());
            for r in missing_runs(block, covered) {
                let full = st.missing_ranges.len() >= 5;
                match st.missing_ranges.last_mut() {
                    Some(last) if last.end == r.start => last.end = r.end,
                    _ if full => break 'blocks,
                    _ => st.missing_ranges.push(r),
                }
            }
        }
        // The shares whose time-series pass ended, with its sampling step and the time.
        let ended: Vec<(Shard, f64, &str)> = manifests
            .iter()
            .filter(|(_, m)| m.study.hash == hash)
            .filter_map(|(_, m)| {
                let ts = m.time_series.as_ref().filter(|ts| ts.complete)?;
                Some((m.shard(), ts.sample_dt_s, m.timings.updated_utc.as_str()))
            })
            .collect();
        for (path, m) in manifests.iter().filter(|(_, m)| m.study.hash == hash) {
            let shard = m.shard();
            let mine: BTreeMap<u64, PartFooter> = on_disk
                .iter()
                .filter(|(_, p)| shard.owns(p.index))
                .map(|(i, p)| (*i, *p))
                .collect();
            let mut runs = RunCounts {
                total: share_runs(st.study_runs, rpp, shard),
                ..RunCounts::default()
            };
            for p in mine.values() {
                runs.done += p.rows;
                runs.ok += p.ok;
                runs.failed += p.failed;
            }
            runs.missing = runs.total.saturating_sub(runs.done);
            let file = path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            if let Some(ts) = m.time_series.filter(|ts| !ts.complete)
                && !superseded(
                    (shard, ts.sample_dt_s, &m.timings.updated_utc),
                    &ended,
                    st.study_runs,
                    rpp,
                )
            {
                st.series_incomplete.push((file.clone(), ts.runs));
            }
            if let Some(n) = m.audit_begun {
                st.audit_incomplete.push((file.clone(), n));
            }
            st.shares.push(ShareStatus {
                file,
                shard,
                runs,
                listed_parts: m.parts.len() as u64,
                parts_on_disk: mine.len() as u64,
                updated_utc: m.timings.updated_utc.clone(),
            });
        }
    }
    Ok(Some(st))
}

/// What differs between two study documents, as key paths with the values:
/// ``changed `road.amplitude_m` from 0.065 to 0.07``, ``added `speed_kmh` ``,
/// ``removed `sweep[0].grid.road.seed` ``. Objects are compared key by key and lists of the
/// same length item by item (`sweep[0]`); the keys the study hash leaves out
/// (`description`, `outputs`, `$schema`) are not compared.
pub fn document_changes(old: &serde_json::Value, new: &serde_json::Value) -> Vec<String> {
    /// A value in a message: compact JSON, cut to 40 characters.
    fn shown(v: &serde_json::Value) -> String {
        let text = v.to_string();
        if text.chars().count() <= 40 {
            text
        } else {
            format!("{}...", text.chars().take(37).collect::<String>())
        }
    }
    fn walk(prefix: &str, old: &serde_json::Value, new: &serde_json::Value, out: &mut Vec<String>) {
        use serde_json::Value::{Array, Object};
        match (old, new) {
            (Object(a), Object(b)) => {
                let join = |k: &str| {
                    if prefix.is_empty() {
                        k.to_owned()
                    } else {
                        format!("{prefix}.{k}")
                    }
                };
                let hashed = |k: &str| !(prefix.is_empty() && UNHASHED_KEYS.contains(&k));
                for (k, va) in a.iter().filter(|(k, _)| hashed(k)) {
                    match b.get(k) {
                        Some(vb) => walk(&join(k), va, vb, out),
                        None => out.push(format!("removed `{}`", join(k))),
                    }
                }
                for k in b.keys().filter(|k| !a.contains_key(*k) && hashed(k)) {
                    out.push(format!("added `{}`", join(k)));
                }
            }
            (Array(a), Array(b)) if a.len() == b.len() && !prefix.is_empty() => {
                for (i, (va, vb)) in a.iter().zip(b).enumerate() {
                    walk(&format!("{prefix}[{i}]"), va, vb, out);
                }
            }
            // Numbers as written: `0.0` and `-0.0` are equal numbers but hash differently.
            (serde_json::Value::Number(x), serde_json::Value::Number(y))
                if x.to_string() == y.to_string() => {}
            (a, b) if a == b && !a.is_number() => {}
            _ if prefix.is_empty() => out.push("changed the whole document".to_owned()),
            (Array(a), Array(b)) => out.push(format!(
                "changed `{prefix}` from {} to {} values",
                a.len(),
                b.len()
            )),
            // The same number written another way (`7` and `7.0`, `0.0` and `-0.0`): the hash is
            // of the document's numbers as read (an integer, a decimal, a sign), so say how to
            // match it.
            (serde_json::Value::Number(x), serde_json::Value::Number(y))
                if x.as_f64().is_some() && x.as_f64() == y.as_f64() =>
            {
                out.push(format!(
                    "wrote `{prefix}` as {y} where the results have {x} (an equal number, but a study is known by its numbers as read: an integer, a decimal and a sign differ; write {x})"
                ))
            }
            (a, b) => out.push(format!(
                "changed `{prefix}` from {} to {}",
                shown(a),
                shown(b)
            )),
        }
    }
    let mut out = Vec::new();
    walk("", old, new, &mut out);
    out
}

/// Top-level keys of a study document that its hash leaves out.
const UNHASHED_KEYS: &[&str] = &["description", "outputs", "$schema"];

/// What `manifest.json` says about the audit of its share.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AuditEntry {
    /// Runs audited.
    pub runs: u64,
    /// Worst `|T_LC default - T_LC tight|` over the audited runs and their four wheels [s]
    /// (`None` when no audited run succeeded at both settings).
    pub worst_t_lc_error_s: Option<f64>,
    /// The run with that error.
    pub worst_run_id: Option<u64>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_strings_are_right() {
        assert_eq!(utc_string(0), "1970-01-01T00:00:00Z");
        assert_eq!(utc_string(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(utc_string(1_700_000_000), "2023-11-14T22:13:20Z");
    }

    #[test]
    fn parts_cover_the_study_and_shards_split_it() {
        assert_eq!(part_count(25, 10), 3);
        assert_eq!(part_range(2, 25, 10), 20..25);
        let shards = (0..3).map(|index| share_runs(25, 10, Shard { index, count: 3 }));
        assert_eq!(shards.collect::<Vec<_>>(), vec![10, 10, 5]);
        assert_eq!(share_runs(25, 10, Shard { index: 3, count: 4 }), 0);
    }

    #[test]
    #[allow(clippy::single_range_in_vec_init)] // lists of ranges, here of one
    fn missing_runs_are_the_gaps_between_committed_ranges() {
        assert_eq!(missing_runs(10..20, []), vec![10..20]);
        assert_eq!(
            missing_runs(10..20, [10..13, 13..20]),
            Vec::<std::ops::Range<u64>>::new()
        );
        assert_eq!(
            missing_runs(10..20, std::iter::once(10..13)),
            [13..20].to_vec()
        );
        assert_eq!(
            missing_runs(10..20, [12..14, 16..18]),
            vec![10..12, 14..16, 18..20]
        );
    }

    #[test]
    fn document_changes_name_the_keys() {
        let old = serde_json::json!({"name": "a", "description": "x",
            "road": {"amplitude_m": 0.065, "kind": "sine"}, "t_max_s": 5,
            "sweep": [{"grid": {"speed_kmh": [40, 50]}}, {"zip": {"road.seed": [1, 2]}}]});
        let new = serde_json::json!({"name": "a", "description": "y",
            "road": {"amplitude_m": 0.07, "kind": "sine"}, "speed_kmh": 60,
            "sweep": [{"grid": {"speed_kmh": [40, 55]}}, {"zip": {"road.seed": [1, 2, 3]}}]});
        let c = document_changes(&old, &new);
        assert_eq!(
            c,
            vec![
                "changed `road.amplitude_m` from 0.065 to 0.07",
                "changed `sweep[0].grid.speed_kmh[1]` from 50 to 55",
                "changed `sweep[1].zip.road.seed` from 2 to 3 values",
                "removed `t_max_s`",
                "added `speed_kmh`"
            ]
        );
        assert!(document_changes(&old, &old).is_empty());
        // The description is not hashed: not a change.
        let mut described = old.clone();
        described["description"] = serde_json::json!("another");
        assert!(document_changes(&old, &described).is_empty());
        // The same number written another way is still a change (the hash is of the text),
        // named as such with the spelling that goes on.
        let mut spelt = old.clone();
        spelt["t_max_s"] = serde_json::json!(5.0);
        assert_eq!(
            document_changes(&old, &spelt),
            [
                "wrote `t_max_s` as 5.0 where the results have 5 (an equal number, but a study is known by its numbers as read: an integer, a decimal and a sign differ; write 5)"
            ]
        );
        // `-0.0` for `0.0` was no change here while the hashes differed: the resume was then
        // blamed on another revision of the solver.
        let zero = serde_json::json!({"road": {"amplitude_m": 0.0}});
        let negative = serde_json::json!({"road": {"amplitude_m": -0.0}});
        assert_eq!(document_changes(&zero, &negative).len(), 1);
        assert!(document_changes(&zero, &zero).is_empty());
    }

    #[test]
    fn manifest_names() {
        assert!(is_manifest_name("manifest.json"));
        assert!(is_manifest_name("manifest-shard-2-of-3.json"));
        assert!(!is_manifest_name("manifest-shard-x-of-3.json"));
        assert!(!is_manifest_name(".manifest.json.tmp"));
    }

    #[test]
    fn build_counts_and_round_trips() {
        let study = StudyEntry {
            name: "s".into(),
            path: "s.json".into(),
            description: None,
            hash: "h".into(),
            axes: vec!["speed_kmh".into()],
            runs: 25,
            document: serde_json::json!({"name": "s"}),
            axis_order: Vec::new(),
            results_revision: Some(6),
            data_files: vec![DataFile {
                path: "data/road.csv".into(),
                sha256: "ab".repeat(32),
            }],
            critical_parts: 2,
            critical_cut: crate::dataset::critical::CRITICAL_CUT,
            study_dir: Some("/data/studies".into()),
        };
        let mut parts = BTreeMap::new();
        let footer = |index, rows, failed| PartFooter {
            index,
            first_run_id: index * 10,
            rows,
            ok: rows - failed,
            failed,
            rows_per_part: 10,
            study_runs: 25,
        };
        parts.insert(0, footer(0, 10, 1));
        let m = Manifest::build(
            study.clone(),
            Shard::ALL,
            10,
            &parts,
            Timings::starting_now(),
        );
        assert_eq!(
            m.runs,
            RunCounts {
                total: 25,
                done: 10,
                ok: 9,
                failed: 1,
                missing: 15
            }
        );
        assert!(!m.complete && m.timings.end_utc.is_none());
        parts.insert(1, footer(1, 10, 0));
        parts.insert(2, footer(2, 5, 0));
        let m = Manifest::build(study, Shard::ALL, 10, &parts, m.timings);
        assert!(m.complete && m.timings.end_utc.is_some());
        assert_eq!(m.parts[2].last_run_id, 24);
        let dir = tempfile::tempdir().unwrap();
        m.store(dir.path()).unwrap();
        assert_eq!(
            Manifest::load(&dir.path().join("manifest.json")).unwrap(),
            m
        );
        let (found, temps) = list_manifests(dir.path()).unwrap();
        assert_eq!((found.len(), temps.len()), (1, 0));
    }
}

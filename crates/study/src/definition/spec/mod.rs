//! A loaded, validated study and its runs, each built on demand from its run id.
//!
//! Loading parses the file twice from its text: once into a [`serde_json::Value`] (syntax
//! errors, with line and column; this is [`Study::document`]) and once into the typed
//! [`StudyFile`] through `serde_path_to_error` (shape errors, with the key path). The base run
//! becomes a small typed parameter set; an axis value is applied to a copy of it by a typed
//! setter, which is what the JSON document would say after setting the value at the axis path
//! (setting `speed_kmh` replaces a base `speed_m_s` and vice versa; setting `road.start_s`
//! replaces a `road.start_m` at the same level; setting `road.gd_n0_m3` replaces a
//! `road.class`). Every run is then resolved and checked before [`Study::load`] returns.
//!
//! # Roads
//!
//! The road is a tree of road objects (a `sum` holds `parts`), stored flat with the parts of
//! each sum side by side. Which keys each kind takes is [`RoadKind::keys`]; every number of
//! a road object is sweepable at its path (`road.height_m`, `road.left.start_s`,
//! `road.parts[1].seed`, `road.band_cycles_per_m[1]`, ...). The data of `measured` roads are
//! read when the study loads ([`MeasuredData`]) and shared by its runs.
//!
//! **Random-road seeds.** An `iso8608` road object has a study seed `seed` (default 0, an
//! integer from 0 to 2^53, sweepable). The core draws the road from the run's seed
//!
//! ```text
//! run_seed = SplitMix64(key(path) XOR seed).next_u64()
//! key(path) = first 8 bytes, little-endian, of SHA-256("ridesweep iso8608 road " + path)
//! ```
//!
//! with `path` the road object's key path (`road`, `road.parts[0]`, ...). So a run's road
//! depends on its seed and its place in the file only, never on the run id, thread or shard;
//! two random parts of one sum differ; and every speed, vehicle, contact model and amplitude
//! (`class`, `gd_n0_m3`) of a study meets the same realisation, which makes comparisons
//! across a sweep free of road-to-road scatter (common random numbers). Independent
//! realisations come from sweeping `road.seed`.

use std::fmt::Write as _;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde_json::Value;
use sha2::{Digest, Sha256};

use crate::definition::error::{Problem, StudyError};
use crate::definition::expand::{Block, Cell, Columns};
use crate::definition::file::StudyFile;
use crate::definition::path::Target;
use crate::definition::source::{self, Override};

pub mod limits;
mod loader;
mod measured;
pub(crate) mod misspelt;
mod params;
mod road;
mod run;
mod warnings;

use loader::*;
use params::*;

pub use measured::MeasuredData;
pub use road::{RoadSpec, TrackSpec};
pub use run::RunSpec;
pub use warnings::Warning;

pub use limits::{MAX_RUNS, MAX_SCAN_POINTS, MAX_SEED, MIN_TOLERANCE_KMH};

/// A loaded study: the parsed document, its hash, and random access to its validated runs.
#[derive(Debug, Clone)]
pub struct Study {
    /// Path of the study file, as given (used in messages).
    pub path: PathBuf,
    /// Name of the study.
    pub name: String,
    /// Free-text description, if any.
    pub description: Option<String>,
    /// The study file as parsed JSON, with the keys of every object sorted.
    pub document: Value,
    /// Lower-case hex SHA-256 of `serde_json::to_string(&document)` without its `outputs`
    /// (which select extra outputs, not results), `description` and `$schema`, then, when
    /// [`Study::axis_order`] is not empty, a zero byte, `axis_order` and its JSON, then, for
    /// each data
    /// file of a measured road in document order, by a zero byte and the file's SHA-256: the
    /// same for two files that differ only in whitespace and key order, and different when a
    /// data file changes.
    pub hash: String,
    /// The file order of the axis maps with two or more axes (in the hash; see
    /// [`crate::definition::order`]).
    pub axis_order: Vec<crate::definition::order::SectionOrder>,
    text: String,
    base: Params,
    /// The samples of every measured road, by [`Node::data`].
    data: Vec<Arc<MeasuredData>>,
    blocks: Vec<Block>,
    /// First run id of each block.
    starts: Vec<u64>,
    run_count: u64,
    columns: Columns,
    critical: Vec<CriticalBlock>,
    warnings: Vec<Warning>,
    /// Longest `t_max_s` of any run [s].
    max_t_max_s: f64,
}

/// A `critical_speed` block: a search per combination of its other axes.
#[derive(Debug, Clone)]
pub struct CriticalBlock {
    /// Index of the block in `sweep`.
    pub block_index: usize,
    /// The search.
    pub search: crate::definition::search::CriticalSpeedSearch,
    /// The combinations at the lower speed: the study with `sweep` reduced to this block's
    /// axes (its document says so too), built from the typed parameters and block.
    combos: Box<Study>,
}

/// What the combinations of a critical block take from the study they belong to.
struct Parent<'a> {
    file: &'a Path,
    name: &'a str,
    description: Option<&'a String>,
    document: &'a Value,
    order: &'a [crate::definition::order::SectionOrder],
    base: &'a Params,
    data: &'a [Arc<MeasuredData>],
    valid: &'a [Target],
}

impl CriticalBlock {
    fn new(
        index: usize,
        block: &crate::definition::file::BlockFile,
        c: crate::definition::file::CriticalSpeedFile,
        parent: &Parent<'_>,
    ) -> Result<Self, StudyError> {
        let (document, file) = (parent.document, parent.file);
        let key = format!("sweep[{index}].critical_speed");
        // A centered design is its block's rows; searched instead, it would vanish.
        if block.centered.is_some() {
            return Err(StudyError::Invalid {
                file: file.to_owned(),
                key: format!("sweep[{index}].centered"),
                problem: Problem::CenteredWithCriticalSpeed,
            });
        }
        let [lo, hi] = c.speed_kmh;
        // Each key named on its own (the three were once one message at the block's key).
        let invalid = |sub: &str, problem: Problem| StudyError::Invalid {
            file: file.to_owned(),
            key: format!("{key}.{sub}"),
            problem,
        };
        if !(lo >= limits::MIN_SPEED_KMH && hi > lo && hi <= limits::MAX_SPEED_KMH) {
            return Err(invalid("speed_kmh", Problem::CriticalSpeedRange { lo, hi }));
        }
        // A tolerance below the spacing of floating-point speeds would bisect for ever.
        if !(c.tolerance_kmh >= MIN_TOLERANCE_KMH && c.tolerance_kmh.is_finite()) {
            let problem = Problem::OutOfRange {
                value: c.tolerance_kmh,
                expected: "a finite speed tolerance of at least 1e-6 km/h",
            };
            return Err(invalid("tolerance_kmh", problem));
        }
        if !(2..=MAX_SCAN_POINTS).contains(&c.scan_points) {
            let problem = Problem::WholeOutOfRange {
                value: c.scan_points as u64,
                expected: "a whole number of scanned speeds from 2 to 10000",
            };
            return Err(invalid("scan_points", problem));
        }
        // A bracket no wider than the tolerance is never bisected: the search would report a
        // scanned speed, up to the whole interval above the onset.
        if c.tolerance_kmh >= hi - lo {
            return Err(StudyError::Invalid {
                file: file.to_owned(),
                key: format!("{key}.tolerance_kmh"),
                problem: Problem::CriticalTolerance {
                    tolerance: c.tolerance_kmh,
                    width: hi - lo,
                },
            });
        }
        let mut reduced = document["sweep"][index].clone();
        if let Value::Object(m) = &mut reduced {
            m.remove("critical_speed");
        }
        for section in ["grid", "zip"] {
            if let Some(Value::Object(axes)) = reduced.get(section) {
                for axis in ["speed_kmh", "speed_m_s"] {
                    if axes.contains_key(axis) {
                        return Err(StudyError::Invalid {
                            file: file.to_owned(),
                            key: format!("sweep[{index}].{section}.{axis}"),
                            problem: Problem::CriticalSpeedSwept { axis: axis.into() },
                        });
                    }
                }
            }
        }
        if let Some(Value::Object(ranges)) = reduced.get("sample").and_then(|s| s.get("ranges")) {
            for axis in ["speed_kmh", "speed_m_s"] {
                if ranges.contains_key(axis) {
                    return Err(StudyError::Invalid {
                        file: file.to_owned(),
                        key: format!("sweep[{index}].sample.ranges.{axis}"),
                        problem: Problem::CriticalSpeedSwept { axis: axis.into() },
                    });
                }
            }
        }
        let mut doc = document.clone();
        let has_axes = block.grid.is_some() || block.zip.is_some() || block.sample.is_some();
        doc["sweep"] = if has_axes {
            Value::Array(vec![reduced])
        } else {
            Value::Array(vec![])
        };
        let order = crate::definition::order::block_order(parent.order, index, 0);
        // The block's axes expanded from its typed file, as the study expands a block.
        let mut columns = Columns::default();
        let blocks = if has_axes {
            let built = Block::build(index, block, file, &mut columns, parent.valid)?;
            if let Some(sample) = &block.sample {
                check_sample_ranges(index, &sample.ranges.0, file, &parent.base.road)?;
            }
            vec![built]
        } else {
            Vec::new()
        };
        let run_count = blocks.first().map_or(1, Block::count);
        let template = Study {
            path: file.to_owned(),
            name: parent.name.to_owned(),
            description: parent.description.cloned(),
            document: doc,
            hash: String::new(),
            axis_order: order,
            text: String::new(),
            base: parent.base.clone(),
            data: parent.data.to_vec(),
            blocks,
            starts: vec![0],
            run_count,
            columns,
            critical: Vec::new(),
            warnings: Vec::new(),
            max_t_max_s: 0.0,
        };
        // Every combination must be valid at both ends of the range.
        template.at_speed(hi)?;
        let combos = Box::new(template.at_speed(lo)?);
        Ok(Self {
            block_index: index,
            search: crate::definition::search::CriticalSpeedSearch {
                lo_kmh: lo,
                hi_kmh: hi,
                tolerance_kmh: c.tolerance_kmh,
                scan_points: c.scan_points,
            },
            combos,
        })
    }

    /// Number of combinations searched.
    pub fn combination_count(&self) -> u64 {
        self.combos.run_count()
    }

    /// The axes of the combinations.
    pub fn axes(&self) -> &[String] {
        self.combos.axes()
    }

    /// Axis values of combination `i`.
    pub fn combination(&self, i: u64) -> Result<RunSpec, StudyError> {
        self.combos.run(i)
    }

    /// The combinations as a study at `speed_kmh`: `run(i)` is combination `i` at that speed.
    pub fn study_at(&self, speed_kmh: f64) -> Result<Study, StudyError> {
        self.combos.at_speed(speed_kmh)
    }

    /// Combination `i` at `speed_kmh` (its `run_id` is `i`, the combination's index): the
    /// typed parameters of the combination with the speed set, resolved and checked as any
    /// run.
    pub fn combination_at(&self, i: u64, speed_kmh: f64) -> Result<RunSpec, StudyError> {
        self.combos.build_at(i, true, Some(Speed::Kmh(speed_kmh)))
    }
}

/// The key path in the study document of the value an error is about: for a run's value from
/// a sweep block, the axis in that block (`sweep[0].grid.tyre.length_m`), else the key.
fn document_key(e: &StudyError) -> Option<String> {
    if let StudyError::InvalidRun { key, origin, .. } = e
        && let Some(section) = origin
            .strip_prefix("from ")
            .filter(|s| s.starts_with("sweep["))
    {
        // The axes of a sample are under `ranges`, those of a centered block under `center`.
        let within = if section.ends_with(".sample") {
            ".ranges"
        } else if section.ends_with(".centered") {
            ".center"
        } else {
            ""
        };
        return Some(format!("{section}{within}.{key}"));
    }
    e.key().map(str::to_owned)
}

/// What the message of a point tyre's block with another key says of it.
const POINT_TYRE_EXTRA_KEY: &str = "a point tyre (\"envelope\": \"point\") takes no other key";

/// The key paths in the study document whose values an error is about, for naming the `--set`
/// option that set them: [`document_key`], and for a point tyre's block with another key
/// (`tyre.length_m` under `"envelope": "point"`) also `tyre.envelope`, since the envelope
/// decides which keys the block may hold.
fn blamed_keys(e: &StudyError) -> Vec<String> {
    let mut keys: Vec<String> = document_key(e).into_iter().collect();
    if let StudyError::Shape { key, message, .. } = e
        && key.starts_with("tyre.")
        && message.contains(POINT_TYRE_EXTRA_KEY)
    {
        keys.push("tyre.envelope".to_owned());
    }
    keys
}

/// serde's `message` with `advice` after its text and before its position (` at line L column
/// C`), which the messages of `--set` drop as a whole.
fn with_advice(message: &str, advice: &str) -> String {
    let head = source::without_any_position(message);
    format!("{head}: {advice}{}", &message[head.len()..])
}

/// Where a run's value came from when no sweep block sets it.
const BASE_ORIGIN: &str = "from the base study";

/// The document with the keys of every object in sorted order, whatever serde_json's map type.
fn canonical(value: Value) -> Value {
    match value {
        Value::Object(map) => {
            let mut entries: Vec<(String, Value)> = map.into_iter().collect();
            entries.sort_by(|a, b| a.0.cmp(&b.0));
            Value::Object(
                entries
                    .into_iter()
                    .map(|(k, v)| (k, canonical(v)))
                    .collect(),
            )
        }
        Value::Array(items) => Value::Array(items.into_iter().map(canonical).collect()),
        other => other,
    }
}

/// What hears the checking of a study's runs: `(runs checked, run count)`, from any thread.
pub type CheckProgress<'a> = dyn Fn(u64, u64) + Sync + 'a;

impl Study {
    /// Reads, parses and validates a study file, including every one of its runs.
    ///
    /// A `.toml` file is read as TOML, any other as JSON ([`crate::definition::source`]).
    pub fn load(path: &Path) -> Result<Study, StudyError> {
        Study::load_with(path, &[])
    }

    /// [`Study::load`] with `--set` overrides applied to the document, in order.
    pub fn load_with(path: &Path, overrides: &[Override]) -> Result<Study, StudyError> {
        Study::load_reporting(path, overrides, None)
    }

    /// [`Study::load_with`], calling `progress` while its runs are checked (a study of 1e8
    /// runs takes a minute on 2 cores).
    pub fn load_reporting(
        path: &Path,
        overrides: &[Override],
        progress: Option<&CheckProgress<'_>>,
    ) -> Result<Study, StudyError> {
        let bytes = source::read_document(path).map_err(|source| StudyError::Read {
            file: path.to_owned(),
            source,
        })?;
        let text = source::utf8(bytes, path, "study")?;
        Study::from_text_reporting(&text, path, overrides, progress)
    }

    /// Parses and validates a study from its text in the format of `path`'s extension, with
    /// `overrides` applied; `path` is used in messages and to find the data files of measured
    /// roads (relative to its directory).
    pub fn from_text(text: &str, path: &Path, overrides: &[Override]) -> Result<Study, StudyError> {
        Study::from_text_reporting(text, path, overrides, None)
    }

    fn from_text_reporting(
        text: &str,
        path: &Path,
        overrides: &[Override],
        progress: Option<&CheckProgress<'_>>,
    ) -> Result<Study, StudyError> {
        let text = source::without_bom(text);
        let format = source::Format::of(path);
        let mut tree = match source::parse(text, format, path) {
            Ok(tree) => tree,
            // JSON reports its syntax errors as it always did.
            Err(_) if format == source::Format::Json => {
                return Study::from_json_reporting(text, path, progress);
            }
            Err(e) => return Err(e),
        };
        let vehicle_file = tree.get("vehicle").and_then(|v| v.get("file")).is_some();
        if format == source::Format::Json && overrides.is_empty() && !vehicle_file {
            // A plain JSON study is read from its own text, exactly as before.
            return Study::from_json_reporting(text, path, progress);
        }
        if let Some(key) = tree.too_deep() {
            return Err(StudyError::Shape {
                file: path.to_owned(),
                key,
                message: format!(
                    "the document nests objects and lists more than {} levels deep here; no \
                     key of a study lies that deep: check the file's structure",
                    source::MAX_DEPTH
                ),
            });
        }
        for o in overrides {
            o.apply(&mut tree)
                .map_err(|message| StudyError::BadOverride {
                    file: path.to_owned(),
                    option: o.given.clone(),
                    message,
                })?;
            if tree.too_deep().is_some() {
                return Err(StudyError::BadOverride {
                    file: path.to_owned(),
                    option: o.given.clone(),
                    message: format!(
                        "its key path nests the document more than {} levels deep; no key of \
                         a study lies that deep: check the path (`ridesweep schema` lists the \
                         keys)",
                        source::MAX_DEPTH
                    ),
                });
            }
        }
        let vehicle_file = crate::definition::vehicle::resolve_file(&mut tree, path)?;
        let json = tree.to_json();
        let mut study = Study::from_json_reporting(&json, path, progress).map_err(|mut e| {
            // A vehicle value the study does not set is the vehicle file's: name that file.
            if let (StudyError::InvalidRun { key, origin, .. }, Some(v)) = (&mut e, &vehicle_file)
                && origin == BASE_ORIGIN
                && key
                    .strip_prefix("vehicle.")
                    .is_some_and(|name| v.keys.iter().any(|k| k == name))
            {
                *origin = format!("from the vehicle file {}", v.path.display());
            }
            // A position in the JSON made from the tree would mislead: the key path says where.
            if let StudyError::Shape { message, .. } = &mut e {
                *message = source::without_any_position(message);
            }
            let keys = blamed_keys(&e);
            let by = overrides
                .iter()
                .rev()
                .find(|o| keys.iter().any(|key| o.covers(key)));
            match by {
                Some(o) => StudyError::FromOverride {
                    option: o.given.clone(),
                    source: Box::new(e),
                },
                None => e,
            }
        })?;
        study.text = text.to_owned();
        Ok(study)
    }

    /// The study a run stored: its `document` (as in the manifest or the summary's metadata,
    /// any `--set` overrides and vehicle file already in it) with its axis maps in `axis_order`.
    /// `path` is the study file the run read, for messages and the data files of measured
    /// roads. The hash is that of the run when neither the document nor a data file changed.
    pub fn from_stored(
        document: &Value,
        axis_order: &[crate::definition::order::SectionOrder],
        path: &Path,
    ) -> Result<Study, StudyError> {
        let text = crate::definition::order::ordered_json(document, axis_order);
        Study::from_json_str(&text, path)
    }

    /// Parses and validates a study from its JSON text; `path` is used in messages and to find
    /// the data files of measured roads (relative to its directory).
    pub fn from_json_str(text: &str, path: &Path) -> Result<Study, StudyError> {
        Study::from_json_reporting(text, path, None)
    }

    fn from_json_reporting(
        text: &str,
        path: &Path,
        progress: Option<&CheckProgress<'_>>,
    ) -> Result<Study, StudyError> {
        let text = source::without_bom(text);
        let file = path.to_owned();
        let document: Value = serde_json::from_str(text).map_err(|e| StudyError::Syntax {
            file: file.clone(),
            format: "JSON",
            line: e.line(),
            column: e.column(),
            message: source::without_position(e.to_string(), e.line(), e.column()),
        })?;
        check_objects(&document, &file)?;
        let mut de = serde_json::Deserializer::from_str(text);
        let study: StudyFile = serde_path_to_error::deserialize(&mut de).map_err(|e| {
            let mut key = e.path().to_string();
            let mut message = plain_words(&misspelt::with_suggestion(
                &document,
                &key,
                &e.into_inner().to_string(),
            ));
            // A tyre block without its envelope (`--set tyre.length_m=0.3` on a study with
            // none): say what the block holds.
            if key == "tyre" && message.starts_with("missing field `envelope`") {
                message = with_advice(
                    &message,
                    "a tyre block names its envelope, {\"envelope\": \"point\"} or \
                     {\"envelope\": \"moving_average\", \"length_m\": 0.3}",
                );
            }
            // serde's words for a unit variant with more keys say nothing of the tyre.
            if key == "tyre" && message.contains("there are no fields") {
                if let Some(field) = message
                    .strip_prefix("unknown field `")
                    .and_then(|m| m.split_once('`'))
                    .map(|(f, _)| f.to_owned())
                {
                    key = format!("tyre.{field}");
                }
                message = with_advice(
                    &message,
                    &format!(
                        "{POINT_TYRE_EXTRA_KEY}; remove the key, or write \"envelope\": \
                         \"moving_average\" to use a contact length"
                    ),
                );
            }
            StudyError::Shape {
                file: file.clone(),
                key: if key == "." { String::new() } else { key },
                message,
            }
        })?;

        let (base, data) = base_params(&study, &file)?;
        let document = canonical(document);
        let axis_order = crate::definition::order::axis_order(&study.sweep);
        let hash = study_hash(&document, &axis_order, &data);

        let valid = valid_targets(
            &base.road,
            base.tyre_length_m.is_some(),
            base.ride.is_some(),
        );
        let mut columns = Columns::default();
        let mut blocks = Vec::with_capacity(study.sweep.len());
        let mut starts = Vec::with_capacity(study.sweep.len());
        let mut run_count: u64 = if study.sweep.is_empty() { 1 } else { 0 };
        let mut critical = Vec::new();
        let parent = Parent {
            file: &file,
            name: &study.name,
            description: study.description.as_ref(),
            document: &document,
            order: &axis_order,
            base: &base,
            data: &data,
            valid: &valid,
        };
        for (index, block) in study.sweep.iter().enumerate() {
            if let Some(c) = block.critical_speed {
                critical.push(CriticalBlock::new(index, block, c, &parent)?);
                continue;
            }
            let built = Block::build(index, block, &file, &mut columns, &valid)?;
            if let Some(sample) = &block.sample {
                check_sample_ranges(index, &sample.ranges.0, &file, &base.road)?;
            }
            let block = built;
            starts.push(run_count);
            run_count = run_count
                .checked_add(block.count())
                .filter(|&n| n <= MAX_RUNS)
                .ok_or_else(|| StudyError::Invalid {
                    file: file.clone(),
                    key: "sweep".into(),
                    problem: Problem::TooManyRuns { max: MAX_RUNS },
                })?;
            blocks.push(block);
        }

        let mut study = Study {
            path: file,
            name: study.name,
            description: study.description,
            document,
            hash,
            axis_order,
            text: text.to_owned(),
            base,
            data,
            blocks,
            starts,
            run_count,
            columns,
            critical,
            warnings: Vec::new(),
            max_t_max_s: 0.0,
        };
        let costs = study.validate_runs(progress)?;
        study.warnings = costs.warnings();
        study.max_t_max_s = costs.max_t_max_s;
        // Repeated axis values, of the blocks run and of those searched, in block order.
        let mut repeats: Vec<(usize, Warning)> = Vec::new();
        let searched = study.critical.iter().flat_map(|c| &c.combos.blocks);
        for block in study.blocks.iter().chain(searched) {
            for r in block.repeats() {
                repeats.push((block.index, warnings::repeated_value(&r)));
            }
        }
        repeats.sort_by_key(|(index, _)| *index);
        study.warnings.extend(repeats.into_iter().map(|(_, w)| w));
        Ok(study)
    }

    /// Builds every run once, so that a study that loads has no invalid run, and estimates
    /// what the runs will cost. Blocks of runs are built in parallel (rayon's global pool);
    /// the error is that of the first invalid run and the estimates are those of building
    /// them in order, whatever the threads. `progress` hears the runs checked so far after
    /// each block.
    fn validate_runs(
        &self,
        progress: Option<&CheckProgress<'_>>,
    ) -> Result<warnings::Costs, StudyError> {
        use rayon::prelude::*;
        use std::sync::atomic::{AtomicU64, Ordering};
        const BLOCK: u64 = 1 << 14;
        let checked = AtomicU64::new(0);
        let blocks: Vec<Result<warnings::Costs, StudyError>> = (0..self.run_count.div_ceil(BLOCK))
            .into_par_iter()
            .map(|b| {
                let mut costs = warnings::Costs::default();
                let ids = b * BLOCK..((b + 1) * BLOCK).min(self.run_count);
                let len = ids.end - ids.start;
                for run_id in ids {
                    costs.add(&self.build(run_id, false)?);
                }
                let done = checked.fetch_add(len, Ordering::Relaxed) + len;
                if let Some(progress) = progress {
                    progress(done, self.run_count);
                }
                Ok(costs)
            })
            .collect();
        let mut costs = warnings::Costs::default();
        for block in blocks {
            costs.merge(block?);
        }
        Ok(costs)
    }

    /// Legal values that will cost much or do nothing (module `warnings`), found when the
    /// study loaded; `check` and `run` print them.
    pub fn warnings(&self) -> &[Warning] {
        &self.warnings
    }

    /// A warning when time series of `runs` runs sampled every `sample_dt_s` [s] may exceed
    /// [`warnings::LARGE_SERIES_BYTES`]: `runs (t_max / dt + 1)` samples of
    /// `bytes_per_sample` bytes, with the longest `t_max_s` of the study.
    pub fn time_series_warning(
        &self,
        runs: u64,
        sample_dt_s: f64,
        bytes_per_sample: usize,
    ) -> Option<Warning> {
        let samples = (self.max_t_max_s / sample_dt_s).floor() + 1.0;
        let bytes = runs as f64 * samples * bytes_per_sample as f64;
        (bytes > warnings::LARGE_SERIES_BYTES).then(|| Warning {
            key: "outputs.time_series".into(),
            message: format!(
                "{runs} time series of up to {samples:.0} samples each (t_max_s / sample_dt_s + 1) come to up to {:.1} GB: select fewer runs or give a larger sample_dt_s",
                bytes / 1e9
            ),
        })
    }

    /// The study document as JSON text with its axis maps in file order (what the outputs
    /// store; parsing it gives [`Study::document`] back).
    pub fn document_json(&self) -> String {
        crate::definition::order::ordered_json(&self.document, &self.axis_order)
    }

    /// Number of runs.
    pub fn run_count(&self) -> u64 {
        self.run_count
    }

    /// The `critical_speed` blocks of the study, searched instead of run.
    pub fn critical_blocks(&self) -> &[CriticalBlock] {
        &self.critical
    }

    /// Paths of the swept axes in column order: the union over blocks, in first-appearance
    /// order (within a block: sample, zip, then grid axes, each in file order).
    pub fn axes(&self) -> &[String] {
        &self.columns.paths
    }

    /// The measured-road files the study reads, each with the hex SHA-256 of its bytes (part
    /// of the study's hash): what `--resume` names when a file changed under the same study.
    pub fn data_files(&self) -> Vec<(PathBuf, String)> {
        self.data
            .iter()
            .map(|d| {
                let hex: String = d.digest.iter().map(|b| format!("{b:02x}")).collect();
                (d.path.clone(), hex)
            })
            .collect()
    }

    /// SI unit of each swept axis, aligned with [`Study::axes`] (`km/h`, `m`, `N/m`, ...; empty
    /// for a text-valued axis).
    pub fn axis_units(&self) -> Vec<&'static str> {
        self.columns.targets.iter().map(Target::unit).collect()
    }

    /// Whether each swept axis takes text (`road.class`, `contact`, ...: its values are in
    /// [`RunSpec::axis_texts`] and its column is Utf8), aligned with [`Study::axes`].
    pub fn text_axes(&self) -> Vec<bool> {
        self.columns.targets.iter().map(Target::is_text).collect()
    }

    /// The study file's text as read (without a byte-order mark; TOML for a TOML file).
    pub fn source_text(&self) -> &str {
        &self.text
    }

    /// The sampled blocks: first run id, the design and its axis paths, in block order.
    pub(crate) fn sample_blocks(
        &self,
    ) -> impl Iterator<Item = (u64, &crate::definition::sample::Design, Vec<String>)> + '_ {
        self.blocks
            .iter()
            .zip(&self.starts)
            .filter_map(|(b, &start)| b.design().map(|(d, paths)| (start, d, paths)))
    }

    /// Run `run_id` (`< run_count`), built in constant time from its index.
    pub fn run(&self, run_id: u64) -> Result<RunSpec, StudyError> {
        self.build(run_id, true)
    }

    /// The runs with ids in `ids`, in order.
    pub fn runs(&self, ids: Range<u64>) -> impl Iterator<Item = Result<RunSpec, StudyError>> + '_ {
        ids.map(|id| self.run(id))
    }

    /// This study with its base speed set to `speed_kmh` (in the typed parameters and in the
    /// document, whose hash it then has), every run checked again.
    fn at_speed(&self, speed_kmh: f64) -> Result<Study, StudyError> {
        let mut study = self.clone();
        study.base.speed = Speed::Kmh(speed_kmh);
        if let Value::Object(m) = &mut study.document {
            m.remove("speed_m_s");
            m.insert("speed_kmh".into(), Value::from(speed_kmh));
        }
        study.text = study.document_json();
        study.hash = study_hash(&study.document, &study.axis_order, &study.data);
        let costs = study.validate_runs(None)?;
        study.warnings = costs.warnings();
        study.max_t_max_s = costs.max_t_max_s;
        Ok(study)
    }

    fn build(&self, run_id: u64, with_values: bool) -> Result<RunSpec, StudyError> {
        self.build_at(run_id, with_values, None)
    }

    /// Run `run_id`, at `speed` instead of the base speed when given.
    fn build_at(
        &self,
        run_id: u64,
        with_values: bool,
        speed: Option<Speed>,
    ) -> Result<RunSpec, StudyError> {
        if run_id >= self.run_count {
            return Err(StudyError::NoSuchRun {
                file: self.path.clone(),
                run_id,
                run_count: self.run_count,
            });
        }
        let mut params = self.base.clone();
        if let Some(speed) = speed {
            params.speed = speed;
        }
        let n = if with_values {
            self.columns.paths.len()
        } else {
            0
        };
        let (mut axis_values, mut axis_texts) = (vec![None; n], vec![None; n]);
        let block = if self.blocks.is_empty() {
            None
        } else {
            let b = self.starts.partition_point(|&s| s <= run_id) - 1;
            let block = &self.blocks[b];
            block.for_each_value(run_id - self.starts[b], |slot, value| match value {
                Cell::Number(v) => {
                    params.apply(slot.target, v);
                    if with_values {
                        axis_values[slot.column] = Some(v);
                    }
                }
                Cell::Text(t) => {
                    let Target::Text(target) = slot.target else {
                        unreachable!("text cells are built for text-valued targets")
                    };
                    params.apply_text(target, t);
                    if with_values {
                        axis_texts[slot.column] = Some(t);
                    }
                }
            });
            Some(block)
        };
        params
            .resolve(run_id, (axis_values, axis_texts), &self.data)
            .map_err(|(target, source)| {
                let origin = match block.and_then(|b| b.section_of(target).map(|s| (b.index, s))) {
                    Some((index, section)) => format!("from sweep[{index}].{}", section.name()),
                    None => BASE_ORIGIN.to_owned(),
                };
                StudyError::InvalidRun {
                    file: self.path.clone(),
                    run_id,
                    key: target.path(),
                    origin,
                    source: Box::new(source),
                }
            })
    }
}

/// The study hash of [`Study::hash`]: the document without its free text and outputs, the
/// axis order, the digests of the data files.
fn study_hash(
    document: &Value,
    axis_order: &[crate::definition::order::SectionOrder],
    data: &[Arc<MeasuredData>],
) -> String {
    let mut hasher = Sha256::new();
    let mut hashed = document.clone();
    if let Value::Object(m) = &mut hashed {
        // Neither selects nor changes results: editing them does not block `--resume`.
        for key in ["outputs", "description", "$schema"] {
            m.remove(key);
        }
    }
    hasher.update(serde_json::to_string(&hashed).expect("a JSON value serialises"));
    if !axis_order.is_empty() {
        hasher.update([0u8]);
        hasher.update("axis_order");
        hasher.update(serde_json::to_string(&axis_order).expect("plain data serialises"));
    }
    for d in data {
        hasher.update([0u8]);
        hasher.update(d.digest);
    }
    // The solver's results revision: rows of two solvers that give different numbers for the
    // same study are results of two studies, never resumed into one table (revision 1 was
    // not hashed, so hashes of revision-1 directories differ from every later one).
    hasher.update([0u8]);
    hasher.update("results_revision");
    hasher.update(ridesweep_core::RESULTS_REVISION.to_le_bytes());
    // A Morris design's levels are level indices since 2026-12-24 (a level reached from below
    // and from above was two numbers, 1 ulp apart): the runs of a Morris study from before
    // are those of another design, never resumed into one table.
    let morris = document
        .get("sweep")
        .and_then(Value::as_array)
        .is_some_and(|blocks| {
            blocks.iter().any(|b| {
                b.get("sample").and_then(|s| s.get("method")) == Some(&Value::from("morris"))
            })
        });
    if morris {
        hasher.update([0u8]);
        hasher.update("morris_exact_levels");
    }
    let mut hash = String::with_capacity(64);
    for byte in hasher.finalize() {
        write!(hash, "{byte:02x}").expect("writing to a string");
    }
    hash
}

/// Refuses a sample range with an end outside the range of its axis ([`limits`]): the points
/// between the ends are then all in range (the limits are intervals).
fn check_sample_ranges(
    index: usize,
    ranges: &[(String, [f64; 2])],
    file: &Path,
    road: &[Node],
) -> Result<(), StudyError> {
    for (path, [lo, hi]) in ranges {
        let (name, range) = match Target::parse(path) {
            Some(Target::SpeedKmh) => ("speed_kmh", limits::run_setting("speed_kmh")),
            Some(Target::SpeedMS) => ("speed_m_s", limits::run_setting("speed_m_s")),
            Some(Target::TMax) => ("t_max_s", limits::run_setting("t_max_s")),
            Some(Target::Road(at)) => {
                let name = at.field.name();
                // The range in the words of the road object's kind (a short ramp is a step).
                let range = match node_at(road, at.chain()) {
                    Some(i) => limits::road_setting_of(road[i].kind, name),
                    None => limits::road_setting(name),
                };
                (name, range)
            }
            Some(Target::Vehicle(name)) => (name, limits::vehicle_parameter(name).map(|(r, _)| r)),
            Some(Target::TyreLength) => ("length_m", Some(limits::tyre_length())),
            Some(Target::Ride(key)) => (key.key(), limits::ride_setting(key.key())),
            // The solver settings' ranges are checked in every run (the solver keys' checks).
            Some(Target::Solver(_) | Target::Text(_)) | None => continue,
        };
        let Some(range) = range else { continue };
        if let Some(&value) = [lo, hi].into_iter().find(|v| !range.contains(**v)) {
            return Err(StudyError::Invalid {
                file: file.to_owned(),
                key: format!("sweep[{index}].sample.ranges.{path}"),
                problem: Problem::SampleRangeOutside {
                    lo: *lo,
                    hi: *hi,
                    name,
                    value,
                    expected: range.expected,
                },
            });
        }
    }
    Ok(())
}

/// Refuses an array where the file has an object: serde would read it as the fields in order.
fn check_objects(document: &Value, file: &Path) -> Result<(), StudyError> {
    let refuse = |key: String, found: &Value| StudyError::Shape {
        file: file.to_owned(),
        key,
        message: format!("invalid type: {}, expected an object", kind_of(found)),
    };
    let object = |key: &str, v: &Value| match v {
        Value::Array(_) => Err(refuse(key.to_owned(), v)),
        _ => Ok(()),
    };
    if !document.is_object() {
        let message = format!(
            "invalid type: {}, expected a study: a JSON object with name, vehicle, road, speed_kmh or speed_m_s, t_max_s and optionally contact and sweep",
            kind_of(document)
        );
        return Err(StudyError::Shape {
            file: file.to_owned(),
            key: String::new(),
            message,
        });
    }
    object("vehicle", &document["vehicle"])?;
    // Road objects, with their tracks and parts, all the way down.
    let mut roads = vec![("road".to_owned(), &document["road"])];
    while let Some((key, road)) = roads.pop() {
        object(&key, road)?;
        for track in ["left", "right"] {
            object(&format!("{key}.{track}"), &road[track])?;
        }
        if let Some(parts) = road["parts"].as_array() {
            for (i, part) in parts.iter().enumerate() {
                roads.push((format!("{key}.parts[{i}]"), part));
            }
        }
    }
    if let Some(blocks) = document["sweep"].as_array() {
        for (i, block) in blocks.iter().enumerate() {
            object(&format!("sweep[{i}]"), block)?;
            object(&format!("sweep[{i}].sample"), &block["sample"])?;
        }
    }
    Ok(())
}

fn kind_of(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "boolean",
        Value::Number(_) => "number",
        Value::String(_) => "string",
        Value::Array(_) => "sequence",
        Value::Object(_) => "map",
    }
}

#[cfg(test)]
mod tests;

#[cfg(test)]
mod review_tests;

/// serde's words in a study file's terms: Rust's type names (`f64`, `u64`, the enum of the
/// tyre block) say nothing to the author of the file.
fn plain_words(message: &str) -> String {
    message
        .replace("expected f64", "expected a number")
        .replace(
            "expected u64",
            "expected a whole number (0, 1, 2, ...) written without a decimal point",
        )
        .replace(
            "expected u32",
            "expected a whole number (0, 1, 2, ...) written without a decimal point",
        )
        .replace(
            "expected internally tagged enum TyreFile",
            "expected a tyre: {\"envelope\": \"point\"} or {\"envelope\": \"moving_average\", \"length_m\": 0.3}",
        )
}

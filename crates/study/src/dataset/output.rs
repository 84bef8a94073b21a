//! The summary table: one Parquet part per block of consecutive runs, written crash-safely.
//!
//! Columns: `run_id` (uint64), one float64 column per swept axis named by its path, `status`
//! (`ok` or `failed: <reason>`), then every column of [`RunResult::columns`] (null for failed
//! runs). Each field carries `{"unit", "description"}` Arrow metadata; the file's key-value
//! metadata (and, but for the part entry, the Arrow schema metadata) holds the study document,
//! its hash, the program version, a column-to-unit map and a description of the part itself
//! (`ridesweep.part`), so that a part file alone says what it holds and the manifest can be
//! rebuilt from the parts.
//!
//! **Commit protocol:** a part is written as `summary/.part-NNNNN.parquet.tmp` (a name no reader
//! globs), synced, renamed to `summary/part-NNNNN.parquet` and the directory synced. A part
//! file therefore either exists completely or not at all.
//!
//! **Pieces:** a block whose runs take longer than the commit interval is committed in pieces,
//! `summary/part-NNNNN-rFFFFFFFFFFFF-nCCCCCCCC.parquet` (block `NNNNN`, `CCCCCCCC` consecutive
//! runs from run id `FFFFFFFFFFFF`), written by the same protocol. When the block is complete
//! its pieces are compacted into `part-NNNNN.parquet` (written and renamed first, the pieces
//! deleted after). The pieces of one block never overlap; a piece whose block also has a whole
//! part (a kill between that rename and the deletions) is *shadowed*: [`list_summary`] and
//! every reader here ignore it, and the next `--resume` of its shard deletes it.

use std::fs::{self, File};
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::builder::{Float64Builder, StringBuilder, UInt32Builder, UInt64Builder};
use arrow_array::{ArrayRef, RecordBatch};
use arrow_schema::{ArrowError, DataType, Field, Schema, SchemaRef};
use parquet::arrow::ArrowWriter;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::errors::ParquetError;
use parquet::file::metadata::ParquetMetaData;
use ridesweep_core::{Column, ColumnKind, RunResult, Value};
use serde::{Deserialize, Serialize};
use thiserror::Error;

pub use crate::dataset::part_names::{
    PartName, parse_part_file_name, parse_part_name, parse_temp_name, part_file_name,
    piece_file_name, temp_file_name,
};
use crate::dataset::props::{SUMMARY_ZSTD_LEVEL, writer_properties};

/// Sub-directory of the output directory that holds the parts.
pub const SUMMARY_DIR: &str = "summary";

/// Sub-directory of an output directory that holds the critical-speed table (its parts are
/// written by `execute::critical`, read by [`crate::dataset::critical`]).
pub const CRITICAL_DIR: &str = "critical";

/// Largest default number of runs per part (studies of more than
/// [`DEFAULT_PARTS`] x 2,000 runs).
pub const DEFAULT_ROWS_PER_PART: u64 = 2_000;
/// Fewest runs per part by default: smaller studies get fewer parts, not smaller ones.
pub const MIN_DEFAULT_ROWS_PER_PART: u64 = 20;
/// Parts a study is cut into by default, between the two bounds above: shards own whole
/// parts, so a split of up to this many shards keeps every shard busy.
pub const DEFAULT_PARTS: u64 = 128;

/// Bytes that the copies of the study document in a sweep's parts may take by default: each
/// part carries the study (in `summary/` and in `runs/`), so a study of long explicit lists
/// (a 1.9 MB list of 100,000 speeds) made 1.1 GB of parts for 20 MB of rows.
pub const STUDY_COPIES_BUDGET_BYTES: u64 = 256 << 20;
/// The bytes of study metadata one part carries with its runs part, from the sizes of the
/// study document and of its axis order (JSON): the summary part holds both, the runs part the
/// document, each as a key-value entry and again in the schema stored in `ARROW:schema`
/// (base64, 4/3 of their size). Measured on a study of 10,000 blocks: 3.18 MB and 1.48 MB
/// for a document of 630 kB and an axis order of 719 kB.
pub fn study_bytes_per_part(document_bytes: u64, axis_order_bytes: u64) -> u64 {
    (2 * document_bytes + axis_order_bytes) * 7 / 3
}

/// The largest part size the study document's size may ask for by default (a part is held
/// in memory while it is under way).
pub const MAX_DEFAULT_ROWS_PER_PART: u64 = 100_000;

/// The part size of a sweep of `runs` runs whose parts carry `study_bytes` bytes of study
/// metadata each ([`study_bytes_per_part`]), when `--rows-per-part` is not given:
/// `ceil(runs / 128)` within 20 to 2,000 runs, or more when the parts' copies of the study
/// would exceed [`STUDY_COPIES_BUDGET_BYTES`] (up to [`MAX_DEFAULT_ROWS_PER_PART`]). A function
/// of the study alone, so that every shard of a fresh directory, started at the same moment,
/// cuts the runs the same way (10,000 runs: 79 to a part, 127 parts; 1,000,000 runs: 2,000,
/// 500 parts; 1,000 runs: 20, 50 parts; 20 runs or fewer: one part; a 100,000-entry explicit
/// list of 1.9 MB: 29 parts of 3,449 instead of 128 of 782).
pub fn default_rows_per_part(runs: u64, study_bytes: u64) -> u64 {
    let by_runs = runs
        .div_ceil(DEFAULT_PARTS)
        .clamp(MIN_DEFAULT_ROWS_PER_PART, DEFAULT_ROWS_PER_PART);
    let most_parts = (STUDY_COPIES_BUDGET_BYTES / study_bytes.max(1)).max(1);
    let by_document = runs.div_ceil(most_parts).min(MAX_DEFAULT_ROWS_PER_PART);
    by_runs.max(by_document)
}

/// Key-value metadata key of the study document (JSON).
pub const KEY_STUDY: &str = "ridesweep.study";
/// Key-value metadata key of the study hash (hex SHA-256).
pub const KEY_STUDY_HASH: &str = "ridesweep.study_hash";
/// Key-value metadata key of the program version.
pub const KEY_VERSION: &str = "ridesweep.version";
/// Key-value metadata key of the column-to-unit map (JSON object).
pub const KEY_UNITS: &str = "ridesweep.units";
/// Key-value metadata key of the file order of the study's axis maps (JSON list of
/// [`crate::definition::order::SectionOrder`]).
pub const KEY_AXIS_ORDER: &str = "ridesweep.axis_order";
/// Key-value metadata key of the part description ([`PartFooter`] as JSON).
pub const KEY_PART: &str = "ridesweep.part";

/// Why the summary could not be written or read.
#[derive(Debug, Error)]
pub enum OutputError {
    /// A file-system operation failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The cause.
        source: io::Error,
    },
    /// A file-system operation failed: which one, on which path.
    #[error("could not {op} {}: {source}", path.display())]
    Fs {
        /// What was attempted, e.g. `create the temporary part file`.
        op: &'static str,
        /// The file or directory.
        path: PathBuf,
        /// The cause.
        source: io::Error,
    },
    /// Renaming a finished temporary file into place failed.
    #[error("could not rename {} to {}: {source}", from.display(), to.display())]
    Rename {
        /// The temporary file.
        from: PathBuf,
        /// Its committed name.
        to: PathBuf,
        /// The cause.
        source: io::Error,
    },
    /// The Parquet writer or reader failed.
    #[error("{}", parquet_message(path, source))]
    Parquet {
        /// The part file.
        path: PathBuf,
        /// The cause.
        source: ParquetError,
    },
    /// Building the Arrow batch failed (a bug: the rows do not match the schema).
    #[error("building the record batch of {}: {source}", path.display())]
    Arrow {
        /// The part file.
        path: PathBuf,
        /// The cause.
        source: ArrowError,
    },
    /// A file in `summary/` that looks like a part but is not one of ours.
    #[error("{}: not a ridesweep part ({reason}); move it out of the way and run again", path.display())]
    NotAPart {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// A part whose bytes cannot be decoded (truncated, or a page damaged on disk): its runs
    /// count as missing, and `--resume` moves it aside and computes them again.
    #[error(
        "{}: damaged part ({reason}); `ridesweep run STUDY --out {} --resume` moves it to {}/ and {} again",
        path.display(), out_dir_of(path).display(), out_dir_of(path).join(DAMAGED_DIR).display(),
        redone_as(path)
    )]
    Damaged {
        /// The file.
        path: PathBuf,
        /// What could not be decoded.
        reason: String,
    },
    /// `summary/` holds files that are not parts of the dataset (another study's, copies), or
    /// damaged parts: a reader would mix or miss rows.
    #[error(
        "{}: {problems}; `ridesweep status {}` lists what is wrong there",
        dir.display(), dir.display()
    )]
    NotOneDataset {
        /// The output directory.
        dir: PathBuf,
        /// What was found, file by file.
        problems: String,
        /// Whether a file of another dataset is among them (a conflict); else every problem
        /// is a damaged part (an I/O error, as [`OutputError::Damaged`]).
        foreign: bool,
    },
    /// A manifest file that cannot be read as one.
    #[error("{}: not a ridesweep manifest ({reason}); delete it and run with --resume to rebuild it from the parts", path.display())]
    NotAManifest {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
}

/// `source` with the file named when a folder was to be made where a file is, or inside one
/// (the system's own words, "File exists" or "Not a directory", do not say which file).
pub(crate) fn name_the_file_in_the_way(path: &Path, source: io::Error) -> io::Error {
    if !matches!(
        source.kind(),
        io::ErrorKind::AlreadyExists | io::ErrorKind::NotADirectory
    ) {
        return source;
    }
    let in_the_way = path
        .ancestors()
        .filter(|a| !a.as_os_str().is_empty())
        .find(|a| a.exists() && !a.is_dir());
    match in_the_way {
        Some(file) => io::Error::new(
            source.kind(),
            format!(
                "`{}` is a file, not a folder; choose a path that does not go through it ({source})",
                file.display()
            ),
        ),
        None => source,
    }
}

impl OutputError {
    pub(crate) fn io(path: impl Into<PathBuf>) -> impl FnOnce(io::Error) -> OutputError {
        let path = path.into();
        move |source| OutputError::Io {
            source: name_the_file_in_the_way(&path, source),
            path,
        }
    }

    /// An [`OutputError::Fs`] maker for `map_err`: `op` on `path` failed.
    pub(crate) fn fs(
        op: &'static str,
        path: impl Into<PathBuf>,
    ) -> impl FnOnce(io::Error) -> OutputError {
        let path = path.into();
        move |source| OutputError::Fs {
            op,
            source: name_the_file_in_the_way(&path, source),
            path,
        }
    }

    /// Whether this is a failure of the file system (not of the contents of a file).
    pub fn is_io(&self) -> bool {
        matches!(
            self,
            OutputError::Io { .. } | OutputError::Fs { .. } | OutputError::Rename { .. }
        )
    }

    /// Whether the file was not there: listed, then deleted before it was read (a piece that
    /// another shard's writer compacted into its whole part meanwhile).
    pub fn is_not_found(&self) -> bool {
        matches!(
            self,
            OutputError::Io { source, .. } | OutputError::Fs { source, .. }
                if source.kind() == io::ErrorKind::NotFound
        )
    }
}

/// The outcome of one run, as it goes into the table.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// The run finished; values in the order of [`RunResult::columns`].
    Ok(Vec<Value>),
    /// The run failed; the reason goes into `status` after `failed: `.
    Failed(String),
}

impl Outcome {
    /// Whether the run failed.
    pub fn is_failed(&self) -> bool {
        matches!(self, Outcome::Failed(_))
    }
}

/// One row of the summary table.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Index of the run in expansion order.
    pub run_id: u64,
    /// Numeric axis values, aligned with the study's axes (`None` where a block lacks the
    /// axis, and for text-valued axes).
    pub axis_values: Vec<Option<f64>>,
    /// Text axis values, aligned with the study's axes (`None` for numeric axes; may be
    /// empty when the study has none).
    pub axis_texts: Vec<Option<&'static str>>,
    /// Result or failure.
    pub outcome: Outcome,
}

impl Row {
    /// The `status` column: `ok` or `failed: <reason>`.
    pub fn status(&self) -> String {
        match &self.outcome {
            Outcome::Ok(_) => "ok".to_owned(),
            Outcome::Failed(why) => format!("failed: {why}"),
        }
    }
}

/// What a part file records about itself (key `ridesweep.part`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct PartFooter {
    /// Global index of the part: it holds runs `index * rows_per_part ..`.
    pub index: u64,
    /// First `run_id` in the part.
    pub first_run_id: u64,
    /// Number of rows (consecutive run ids from `first_run_id`).
    pub rows: u64,
    /// Rows with status `ok`.
    pub ok: u64,
    /// Rows with a failed status.
    pub failed: u64,
    /// Part size of the dataset this part belongs to.
    pub rows_per_part: u64,
    /// Runs in the whole study.
    pub study_runs: u64,
}

impl PartFooter {
    /// The part of `by_first` (parts by first run id) whose runs overlap this one's, if any:
    /// the last to start before this one ends, when it ends after this one starts.
    pub fn overlapped_in<'a>(
        &self,
        by_first: &'a std::collections::BTreeMap<u64, PartFooter>,
    ) -> Option<&'a PartFooter> {
        by_first
            .range(..self.first_run_id + self.rows)
            .next_back()
            .map(|(_, q)| q)
            .filter(|q| q.first_run_id + q.rows > self.first_run_id)
    }

    /// Whether this part holds its whole block (else it is a piece of it).
    pub fn is_whole(&self) -> bool {
        let start = self.index * self.rows_per_part;
        let end = (start + self.rows_per_part).min(self.study_runs);
        self.first_run_id == start && self.first_run_id + self.rows == end
    }

    /// Run ids `first..end` of the part.
    pub fn run_range(&self) -> std::ops::Range<u64> {
        self.first_run_id..self.first_run_id + self.rows
    }

    /// The part's file name in `summary/`.
    pub fn file_name(&self) -> String {
        if self.is_whole() {
            part_file_name(self.index)
        } else {
            piece_file_name(self.index, self.first_run_id, self.rows)
        }
    }
}

/// What identifies the study in every part.
#[derive(Debug, Clone)]
pub struct StudyStamp {
    /// Study name.
    pub name: String,
    /// Hex SHA-256 of the study.
    pub hash: String,
    /// The study document, serialised as JSON with its axis maps in file order.
    pub document_json: String,
    /// The file order of the axis maps, as JSON.
    pub axis_order_json: String,
    /// Runs in the study.
    pub runs: u64,
    /// Which axes take text (`road.class`, `contact`, ...: Utf8 columns filled from
    /// [`Row::axis_texts`]), aligned with the axes; an axis past its end is numeric.
    pub text_axes: Vec<bool>,
}

/// A part file as found on disk.
#[derive(Debug, Clone)]
pub struct FoundPart {
    /// The file.
    pub path: PathBuf,
    /// Its self-description.
    pub footer: PartFooter,
    /// Study hash recorded in the part.
    pub study_hash: String,
    /// Study document recorded in the part; `None` also when the part was listed without it
    /// ([`read_listed_part`]: a study of long explicit lists is megabytes in every part, and
    /// a directory's parts held at once ran `plot` of a million-entry zip out of memory;
    /// [`read_part`] reads it).
    pub study_document: Option<serde_json::Value>,
    /// The file order of its axis maps recorded in the part.
    pub axis_order: Vec<crate::definition::order::SectionOrder>,
}

/// Writes the parts of one study's summary table.
#[derive(Debug)]
pub struct SummaryWriter {
    dir: PathBuf,
    schema: SchemaRef,
    columns: Vec<Column>,
    n_axes: usize,
    /// Whether each axis column holds text.
    text_axes: Vec<bool>,
    stamp: StudyStamp,
    units_json: String,
    rows_per_part: u64,
}

impl SummaryWriter {
    /// A writer into `out_dir/summary/` (created) for a study with these axes (paths and
    /// units).
    pub fn new(
        out_dir: &Path,
        axes: &[String],
        axis_units: &[&str],
        stamp: StudyStamp,
        rows_per_part: u64,
    ) -> Result<Self, OutputError> {
        Self::new_in(out_dir, SUMMARY_DIR, axes, axis_units, stamp, rows_per_part)
    }

    /// [`SummaryWriter::new`] into `out_dir/sub_dir/` (the solver audit writes the summary's
    /// schema into `audit/`).
    pub fn new_in(
        out_dir: &Path,
        sub_dir: &str,
        axes: &[String],
        axis_units: &[&str],
        stamp: StudyStamp,
        rows_per_part: u64,
    ) -> Result<Self, OutputError> {
        let dir = out_dir.join(sub_dir);
        fs::create_dir_all(&dir).map_err(OutputError::fs("create the summary folder", &dir))?;
        let columns = RunResult::columns();
        let (schema, units) = schema(axes, axis_units, &stamp.text_axes, &columns);
        let units_json = serde_json::to_string(&units).expect("a map of strings serialises");
        // The same entries as schema metadata: pyarrow shows the schema stored in
        // `ARROW:schema` and not the file's other key-value entries.
        let schema = schema.with_metadata(
            [
                (KEY_STUDY, stamp.document_json.as_str()),
                (KEY_STUDY_HASH, stamp.hash.as_str()),
                (KEY_AXIS_ORDER, stamp.axis_order_json.as_str()),
                (KEY_VERSION, env!("CARGO_PKG_VERSION")),
                (KEY_UNITS, units_json.as_str()),
            ]
            .into_iter()
            .collect::<arrow_schema::Metadata>(),
        );
        Ok(Self {
            dir,
            schema: Arc::new(schema),
            columns,
            n_axes: axes.len(),
            text_axes: (0..axes.len())
                .map(|i| stamp.text_axes.get(i).copied().unwrap_or(false))
                .collect(),
            stamp,
            units_json,
            rows_per_part,
        })
    }

    /// The summary directory the parts go to.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The Arrow schema of every part.
    pub fn schema(&self) -> &SchemaRef {
        &self.schema
    }

    /// Writes and commits the whole part `index` holding `rows` (consecutive run ids, in
    /// order).
    pub fn write_part(
        &self,
        index: u64,
        rows: &[Row],
    ) -> Result<(PathBuf, PartFooter), OutputError> {
        self.write_block(index, &[], rows)
    }

    /// Writes and commits a piece of block `index` holding `rows` (consecutive run ids, in
    /// order, not the whole block), named by its first run id and its length.
    pub fn write_piece(
        &self,
        index: u64,
        rows: &[Row],
    ) -> Result<(PathBuf, PartFooter), OutputError> {
        let footer = self.footer(index, rows, &[]);
        let batch = self.checked_batch(&footer, rows)?;
        let path = self.write_file(&footer, &[batch])?;
        Ok((path, footer))
    }

    /// Commits the whole part `index` from the committed `pieces` of the block (path and
    /// footer) and the `rows` computed since: the part is written and renamed into place,
    /// then the pieces are deleted. Together they must hold exactly the runs of the block.
    pub fn write_block(
        &self,
        index: u64,
        pieces: &[(PathBuf, PartFooter)],
        rows: &[Row],
    ) -> Result<(PathBuf, PartFooter), OutputError> {
        let footer = self.footer(index, rows, pieces);
        let path = self.dir.join(part_file_name(index));
        let mut chunks: Vec<(u64, Vec<RecordBatch>)> = Vec::new();
        for (piece, f) in pieces {
            chunks.push((f.first_run_id, self.read_batches(piece)?));
        }
        if let Some(first) = rows.first() {
            chunks.push((first.run_id, vec![self.checked_batch(&footer, rows)?]));
        }
        chunks.sort_by_key(|(first, _)| *first);
        // The runs must follow each other from the block's first run to its last.
        let mut next = index * self.rows_per_part;
        for (first, batches) in &chunks {
            let n: usize = batches.iter().map(RecordBatch::num_rows).sum();
            if *first != next {
                return Err(OutputError::NotAPart {
                    path: path.clone(),
                    reason: format!(
                        "its pieces and new rows do not follow each other: run {first} where run {next} was expected"
                    ),
                });
            }
            next += n as u64;
        }
        if !footer.is_whole() || next != footer.first_run_id + footer.rows {
            return Err(OutputError::NotAPart {
                path,
                reason: format!(
                    "its pieces and new rows hold runs {}..{next}, not the whole block",
                    footer.first_run_id
                ),
            });
        }
        let batches: Vec<RecordBatch> = chunks.into_iter().flat_map(|(_, b)| b).collect();
        let path = self.write_file(&footer, &batches)?;
        for (piece, _) in pieces {
            fs::remove_file(piece).map_err(OutputError::fs("delete the compacted piece", piece))?;
        }
        if !pieces.is_empty() {
            sync_dir(&self.dir)?;
        }
        Ok((path, footer))
    }

    /// The footer of a part of block `index` made of `pieces` and then `rows`.
    fn footer(&self, index: u64, rows: &[Row], pieces: &[(PathBuf, PartFooter)]) -> PartFooter {
        let ok = rows
            .iter()
            .filter(|r| matches!(r.outcome, Outcome::Ok(_)))
            .count() as u64;
        let mut footer = PartFooter {
            index,
            first_run_id: rows
                .first()
                .map_or(index * self.rows_per_part, |r| r.run_id),
            rows: rows.len() as u64,
            ok,
            failed: rows.len() as u64 - ok,
            rows_per_part: self.rows_per_part,
            study_runs: self.stamp.runs,
        };
        for (_, p) in pieces {
            footer.first_run_id = footer.first_run_id.min(p.first_run_id);
            footer.rows += p.rows;
            footer.ok += p.ok;
            footer.failed += p.failed;
        }
        footer
    }

    fn checked_batch(&self, footer: &PartFooter, rows: &[Row]) -> Result<RecordBatch, OutputError> {
        self.batch(rows).map_err(|source| OutputError::Arrow {
            path: self.dir.join(footer.file_name()),
            source,
        })
    }

    /// The record batches of a committed piece, with this writer's schema.
    fn read_batches(&self, path: &Path) -> Result<Vec<RecordBatch>, OutputError> {
        let file = open_regular(path).map_err(OutputError::fs("open the piece", path))?;
        let perr = |source| OutputError::Parquet {
            path: path.to_owned(),
            source,
        };
        let reader = ParquetRecordBatchReaderBuilder::try_new(file)
            .map_err(perr)?
            .build()
            .map_err(perr)?;
        let mut out = Vec::new();
        for batch in reader {
            let arrow = |source| OutputError::Arrow {
                path: path.to_owned(),
                source,
            };
            let batch = batch.map_err(arrow)?;
            out.push(
                RecordBatch::try_new(self.schema.clone(), batch.columns().to_vec())
                    .map_err(arrow)?,
            );
        }
        Ok(out)
    }

    /// Writes `batches` as the part `footer` describes: temporary file, sync, rename,
    /// directory sync.
    fn write_file(
        &self,
        footer: &PartFooter,
        batches: &[RecordBatch],
    ) -> Result<PathBuf, OutputError> {
        let part = (
            KEY_PART,
            serde_json::to_string(footer).expect("plain struct serialises"),
        );
        self.write_named(&footer.file_name(), part, batches)
    }

    /// Writes `rows` (any run ids, in order) as the file `name` of this writer's directory,
    /// atomically, with the summary's metadata and `meta` (key, JSON) instead of a part footer.
    pub fn write_rows(
        &self,
        name: &str,
        meta: (&str, String),
        rows: &[Row],
    ) -> Result<PathBuf, OutputError> {
        let batch = self.batch(rows).map_err(|source| OutputError::Arrow {
            path: self.dir.join(name),
            source,
        })?;
        self.write_named(name, meta, &[batch])
    }

    fn write_named(
        &self,
        name: &str,
        meta: (&str, String),
        batches: &[RecordBatch],
    ) -> Result<PathBuf, OutputError> {
        let path = self.dir.join(name);
        let tmp = self.dir.join(format!(".{name}.tmp"));
        let props = writer_properties(
            SUMMARY_ZSTD_LEVEL,
            &[
                (KEY_STUDY, &self.stamp.document_json),
                (KEY_STUDY_HASH, &self.stamp.hash),
                (KEY_AXIS_ORDER, &self.stamp.axis_order_json),
                (KEY_VERSION, env!("CARGO_PKG_VERSION")),
                (KEY_UNITS, &self.units_json),
                (meta.0, &meta.1),
            ],
        );
        let file =
            File::create(&tmp).map_err(OutputError::fs("create the temporary part file", &tmp))?;
        let guard = TempFile(&tmp);
        let parquet_err = |source| OutputError::Parquet {
            path: tmp.clone(),
            source,
        };
        let mut writer =
            ArrowWriter::try_new(&file, self.schema.clone(), Some(props)).map_err(parquet_err)?;
        for batch in batches {
            writer.write(batch).map_err(parquet_err)?;
        }
        writer.close().map_err(parquet_err)?;
        file.sync_all()
            .map_err(OutputError::fs("sync the temporary part file", &tmp))?;
        drop(file);
        fs::rename(&tmp, &path).map_err(|source| OutputError::Rename {
            from: tmp.clone(),
            to: path.clone(),
            source,
        })?;
        guard.renamed();
        sync_dir(&self.dir)?;
        Ok(path)
    }

    fn batch(&self, rows: &[Row]) -> Result<RecordBatch, ArrowError> {
        let n = rows.len();
        let mut run_id = UInt64Builder::with_capacity(n);
        let mut axes: Vec<AxisBuilder> = self
            .text_axes
            .iter()
            .map(|&text| match text {
                true => AxisBuilder::Text(StringBuilder::with_capacity(n, 4 * n)),
                false => AxisBuilder::Number(Float64Builder::with_capacity(n)),
            })
            .collect();
        debug_assert_eq!(axes.len(), self.n_axes);
        let mut status = StringBuilder::with_capacity(n, 4 * n);
        let mut metrics: Vec<MetricBuilder> = self
            .columns
            .iter()
            .map(|c| MetricBuilder::new(c.kind, n))
            .collect();
        for row in rows {
            run_id.append_value(row.run_id);
            for (k, b) in axes.iter_mut().enumerate() {
                match b {
                    AxisBuilder::Number(b) => {
                        b.append_option(row.axis_values.get(k).copied().flatten())
                    }
                    AxisBuilder::Text(b) => {
                        b.append_option(row.axis_texts.get(k).copied().flatten())
                    }
                }
            }
            status.append_value(row.status());
            match &row.outcome {
                Outcome::Ok(values) => {
                    for (b, v) in metrics.iter_mut().zip(values) {
                        b.append(Some(*v));
                    }
                }
                Outcome::Failed(_) => metrics.iter_mut().for_each(|b| b.append(None)),
            }
        }
        let mut arrays: Vec<ArrayRef> = vec![Arc::new(run_id.finish())];
        arrays.extend(axes.iter_mut().map(|b| match b {
            AxisBuilder::Number(b) => Arc::new(b.finish()) as ArrayRef,
            AxisBuilder::Text(b) => Arc::new(b.finish()) as ArrayRef,
        }));
        arrays.push(Arc::new(status.finish()));
        arrays.extend(metrics.iter_mut().map(MetricBuilder::finish));
        RecordBatch::try_new(self.schema.clone(), arrays)
    }
}

/// Builder of one axis column: numbers, or the texts of a text-valued axis.
enum AxisBuilder {
    Number(Float64Builder),
    Text(StringBuilder),
}

/// Builder of one metric column.
enum MetricBuilder {
    F64(Float64Builder),
    U32(UInt32Builder),
    U64(UInt64Builder),
}

impl MetricBuilder {
    fn new(kind: ColumnKind, n: usize) -> Self {
        match kind {
            ColumnKind::F64 => Self::F64(Float64Builder::with_capacity(n)),
            ColumnKind::U32 => Self::U32(UInt32Builder::with_capacity(n)),
            ColumnKind::U64 => Self::U64(UInt64Builder::with_capacity(n)),
        }
    }

    /// Appends a value, or null. A value of the wrong kind would be a core bug; it is
    /// written as null rather than crashing the sweep.
    fn append(&mut self, v: Option<Value>) {
        match (self, v) {
            (Self::F64(b), Some(Value::F64(x))) => b.append_option(x),
            (Self::U32(b), Some(Value::U32(x))) => b.append_value(x),
            (Self::U64(b), Some(Value::U64(x))) => b.append_value(x),
            (Self::F64(b), _) => b.append_null(),
            (Self::U32(b), _) => b.append_null(),
            (Self::U64(b), _) => b.append_null(),
        }
    }

    fn finish(&mut self) -> ArrayRef {
        match self {
            Self::F64(b) => Arc::new(b.finish()),
            Self::U32(b) => Arc::new(b.finish()),
            Self::U64(b) => Arc::new(b.finish()),
        }
    }
}

/// The schema of the summary table and the column-to-unit map.
fn schema(
    axes: &[String],
    axis_units: &[&str],
    text_axes: &[bool],
    columns: &[Column],
) -> (Schema, serde_json::Map<String, serde_json::Value>) {
    let mut fields = Vec::new();
    let mut units = serde_json::Map::new();
    let mut field = |name: &str, ty: DataType, nullable: bool, unit: &str, doc: &str| {
        units.insert(name.to_owned(), unit.into());
        fields.push(
            Field::new(name, ty, nullable).with_metadata([("unit", unit), ("description", doc)]),
        );
    };
    field(
        "run_id",
        DataType::UInt64,
        false,
        "",
        "index of the run in expansion order",
    );
    for (i, axis) in axes.iter().enumerate() {
        let text = text_axes.get(i).copied().unwrap_or(false);
        let doc = match text {
            true => format!("swept axis `{axis}` (text)"),
            false => format!("swept axis `{axis}`"),
        };
        field(
            axis,
            if text {
                DataType::Utf8
            } else {
                DataType::Float64
            },
            true,
            axis_units.get(i).copied().unwrap_or(""),
            &doc,
        );
    }
    field(
        "status",
        DataType::Utf8,
        false,
        "",
        "`ok`, or `failed: <reason>`",
    );
    for c in columns {
        let ty = match c.kind {
            ColumnKind::F64 => DataType::Float64,
            ColumnKind::U32 => DataType::UInt32,
            ColumnKind::U64 => DataType::UInt64,
        };
        field(&c.name, ty, true, c.unit, &c.doc);
    }
    (Schema::new(fields), units)
}

/// The message of [`OutputError::Parquet`]: the writer's own I/O failure (a full disk) in the
/// words of the other writes, `could not write PATH: No space left on device`, instead of the
/// parquet crate's `PATH: External: ...`.
fn parquet_message(path: &Path, e: &ParquetError) -> String {
    match e {
        ParquetError::External(inner) => format!("could not write {}: {inner}", path.display()),
        other => format!("{}: {other}", path.display()),
    }
}

/// Syncs a directory so that a rename in it is durable.
pub fn sync_dir(dir: &Path) -> Result<(), OutputError> {
    File::open(dir)
        .and_then(|d| d.sync_all())
        .map_err(OutputError::fs("sync the directory", dir))
}

/// Writes `bytes` to `path` atomically: `.NAME.tmp` beside it, synced, renamed, directory synced.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    write_atomic_with(path, |f, tmp| {
        f.write_all(bytes)
            .map_err(OutputError::fs("write the temporary file", tmp))
    })
}

/// Writes `path` atomically by `write`, which is given the open temporary file `.NAME.tmp`
/// beside `path` (and its path, for messages): synced, renamed, directory synced. On an error
/// the temporary file is deleted, so a full disk leaves the previous file or none.
pub fn write_atomic_with<E: From<OutputError>>(
    path: &Path,
    write: impl FnOnce(&mut File, &Path) -> Result<(), E>,
) -> Result<(), E> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp"));
    // Known before it exists, so that a signal handler that removes what is being written
    // ([`remove_files_being_written`]) never misses it.
    being_written().push(tmp.clone());
    let guard = TempFile(&tmp);
    let mut f = File::create(&tmp).map_err(OutputError::fs("create the temporary file", &tmp))?;
    write(&mut f, &tmp)?;
    f.sync_all()
        .map_err(OutputError::fs("write the temporary file", &tmp))?;
    drop(f);
    fs::rename(&tmp, path).map_err(|source| OutputError::Rename {
        from: tmp.clone(),
        to: path.to_owned(),
        source,
    })?;
    guard.renamed();
    Ok(sync_dir(dir)?)
}

/// The temporary files of [`write_atomic_with`] being written, by every thread.
fn being_written() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    static FILES: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());
    FILES
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// Deletes every temporary file [`write_atomic_with`] is writing, for a handler of SIGINT or
/// SIGTERM that then ends the process: what was renamed into place is whole, and nothing
/// half-written stays behind (`export`, `plot` and `report` left `.NAME.tmp` files). Returns
/// how many it deleted.
pub fn remove_files_being_written() -> usize {
    let files = std::mem::take(&mut *being_written());
    files.iter().filter(|f| fs::remove_file(f).is_ok()).count()
}

/// A temporary file being written: deleted when dropped before [`TempFile::renamed`], so that
/// an error (a full disk, say) leaves nothing half-written behind. A kill leaves it, and the
/// next `--resume` deletes it.
struct TempFile<'a>(&'a Path);

impl TempFile<'_> {
    /// The file is renamed into place: nothing to delete.
    fn renamed(self) {
        forget_written(self.0);
        std::mem::forget(self);
    }
}

/// `path` is no longer being written.
fn forget_written(path: &Path) {
    let mut files = being_written();
    if let Some(k) = files.iter().position(|f| f == path) {
        files.swap_remove(k);
    }
}

impl Drop for TempFile<'_> {
    fn drop(&mut self) {
        let _ = fs::remove_file(self.0);
        forget_written(self.0);
    }
}

/// The output directory of the part `path` (`DIR/summary/NAME`).
fn out_dir_of(path: &Path) -> &Path {
    path.parent()
        .and_then(Path::parent)
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

/// What `--resume` does again for the damaged part `path`: a `critical/` part's searches, or
/// another part's runs.
fn redone_as(path: &Path) -> &'static str {
    let folder = path.parent().and_then(Path::file_name);
    if folder.is_some_and(|f| f == CRITICAL_DIR) {
        "searches its combinations"
    } else {
        "computes its runs"
    }
}

/// Folder of the output directory where `--resume` moves damaged parts.
pub const DAMAGED_DIR: &str = "damaged";

/// Where `--resume` keeps the damaged file named `name` of the output directory `dir`:
/// `dir/damaged/NAME`, or `NAME.1`, `NAME.2`, .. when an earlier one holds that name.
pub(crate) fn damaged_destination(dir: &Path, name: &str) -> PathBuf {
    let mut to = dir.join(DAMAGED_DIR).join(name);
    let mut k = 1;
    while to.exists() {
        to = dir.join(DAMAGED_DIR).join(format!("{name}.{k}"));
        k += 1;
    }
    to
}

/// Moves the damaged file `from` to `to` (from [`damaged_destination`]), creating the folder.
pub(crate) fn move_damaged(from: &Path, to: &Path) -> Result<(), OutputError> {
    let aside = to.parent().expect("DIR/damaged/NAME");
    fs::create_dir_all(aside)
        .map_err(OutputError::fs("create the folder of damaged parts", aside))?;
    fs::rename(from, to).map_err(|source| OutputError::Rename {
        from: from.to_owned(),
        to: to.to_owned(),
        source,
    })
}

/// Reads the self-description of a part file from its footer. A file with the Parquet magic
/// whose footer cannot be read (a truncated part), or shorter than the magic (an empty file),
/// is [`OutputError::Damaged`]; one that starts with other bytes is not a part
/// ([`OutputError::NotAPart`]).
pub fn read_part(path: &Path) -> Result<FoundPart, OutputError> {
    read_part_with(path, true)
}

/// [`read_part`], parsing the study document only when `document`.
fn read_part_with(path: &Path, document: bool) -> Result<FoundPart, OutputError> {
    let mut file = open_regular(path).map_err(OutputError::fs("open the part", path))?;
    // A part's file that starts with the magic, or is cut short before its end (an empty file
    // is what a crash of some file systems leaves), is a damaged part; one that starts with
    // other bytes is not a part.
    use std::io::Read as _;
    let mut head = Vec::with_capacity(4);
    let cut_or_magic = (&mut file)
        .take(4)
        .read_to_end(&mut head)
        .is_ok_and(|_| b"PAR1".starts_with(&head));
    let builder = ParquetRecordBatchReaderBuilder::try_new(file).map_err(|source| {
        if cut_or_magic {
            OutputError::Damaged {
                path: path.to_owned(),
                reason: source.to_string(),
            }
        } else {
            OutputError::NotAPart {
                path: path.to_owned(),
                reason: "not a Parquet file".into(),
            }
        }
    })?;
    let kv = builder.metadata().file_metadata().key_value_metadata();
    let get = |key: &str| {
        kv.and_then(|kv| kv.iter().find(|e| e.key == key))
            .and_then(|e| e.value.clone())
    };
    let not_ours = |reason: &str| OutputError::NotAPart {
        path: path.to_owned(),
        reason: reason.to_owned(),
    };
    let footer: PartFooter = get(KEY_PART)
        .and_then(|s| serde_json::from_str(&s).ok())
        .ok_or_else(|| not_ours("no `ridesweep.part` metadata"))?;
    let study_hash =
        get(KEY_STUDY_HASH).ok_or_else(|| not_ours("no `ridesweep.study_hash` metadata"))?;
    let rows = builder.metadata().file_metadata().num_rows();
    if u64::try_from(rows).ok() != Some(footer.rows) {
        return Err(not_ours(
            "its row count differs from its `ridesweep.part` metadata",
        ));
    }
    let study_document = if document {
        get(KEY_STUDY).and_then(|s| serde_json::from_str(&s).ok())
    } else {
        None
    };
    let axis_order = get(KEY_AXIS_ORDER)
        .and_then(|s| serde_json::from_str(&s).ok())
        .unwrap_or_default();
    Ok(FoundPart {
        path: path.to_owned(),
        footer,
        study_hash,
        study_document,
        axis_order,
    })
}

/// Files in a summary directory: committed parts and pieces, and temporary files.
#[derive(Debug, Default)]
pub struct SummaryListing {
    /// `(block index, path)` of each committed whole part and of each piece that no whole part
    /// shadows, in run order (by block, then by first run id).
    pub parts: Vec<(u64, PathBuf)>,
    /// `(block index, path)` of each piece whose block also has a whole part (left by a kill
    /// during compaction): its runs are in the whole part, readers ignore it.
    pub shadowed: Vec<(u64, PathBuf)>,
    /// `(block index, path)` of each temporary part file left by an interrupted writer.
    pub temps: Vec<(u64, PathBuf)>,
    /// Other files and folders whose names do not start with `.` or `_` (a copy `part-00001
    /// (1).parquet`, someone's `data.parquet`): not parts, but readers of the folder read them.
    pub strays: Vec<PathBuf>,
}

impl SummaryListing {
    /// The error that names stray `path` ([`SummaryListing::strays`]).
    pub fn stray_error(path: &Path) -> OutputError {
        let named = path
            .file_name()
            .and_then(|n| parse_part_file_name(&n.to_string_lossy()))
            .is_some();
        let reason = if named {
            "it has a part's name but is not a regular file (a FIFO, a device or a directory), \
             which a reader would block on or never finish"
        } else {
            "its name is not a part's, `part-NNNNN.parquet`, and readers of `summary/` such as \
             pyarrow's dataset or a glob `summary/*.parquet` would read it"
        };
        OutputError::NotAPart {
            path: path.to_owned(),
            reason: reason.to_owned(),
        }
    }
}

/// The study document stored in the first summary part of `out_dir` (the footer's
/// `ridesweep.study`), `None` when there is no readable part or it holds none.
pub fn stored_document(out_dir: &Path) -> Result<Option<serde_json::Value>, OutputError> {
    Ok(first_part(out_dir)?.and_then(|p| p.study_document))
}

/// The first readable summary part of `out_dir` (its footer and metadata).
fn first_part(out_dir: &Path) -> Result<Option<FoundPart>, OutputError> {
    let listing = list_summary(out_dir)?;
    Ok(listing
        .parts
        .first()
        .and_then(|(_, first)| read_part(first).ok()))
}

/// The study document stored in the first summary part of `out_dir`, as indented JSON text
/// with its axis maps in file order: the document that ran, which parses to the same study
/// (hash and run ids). `None` when there is no readable part or it holds no document.
pub fn stored_study_text(out_dir: &Path) -> Result<Option<String>, OutputError> {
    Ok(first_part(out_dir)?.and_then(|p| {
        p.study_document
            .map(|doc| crate::definition::order::ordered_json_pretty(&doc, &p.axis_order))
    }))
}

/// Whether `r` starts with Parquet's magic bytes `PAR1` (reads four bytes).
pub fn starts_with_parquet_magic(r: &mut impl io::Read) -> bool {
    let mut magic = [0u8; 4];
    r.read_exact(&mut magic).is_ok() && &magic == b"PAR1"
}

/// A file listed in `summary/` as part `index`, as read by [`read_listed_part`].
#[derive(Debug)]
pub enum ListedPart {
    /// A part of ours, named for what it holds (and decoded, when asked).
    Part(FoundPart),
    /// Its bytes cannot be decoded ([`OutputError::Damaged`]).
    Damaged(OutputError),
    /// Not a part of ours, or one under another part's name ([`OutputError::NotAPart`]).
    NotOurs(OutputError),
}

/// Reads the file listed as part `index` at `path`: its footer, that its name is the one of
/// what it holds, and with `decode` every row ([`check_part_data`]). `None` when the file is
/// gone since it was listed (a piece that another shard's writer compacted meanwhile); an
/// error only for I/O. The one rule of `status`, `--resume` and every reader.
pub fn read_listed_part(
    index: u64,
    path: &Path,
    decode: bool,
) -> Result<Option<ListedPart>, OutputError> {
    let classify = |e: OutputError| match e {
        e if e.is_not_found() => Ok(None),
        e if e.is_io() => Err(e),
        e @ OutputError::Damaged { .. } => Ok(Some(ListedPart::Damaged(e))),
        e => Ok(Some(ListedPart::NotOurs(e))),
    };
    let p = match read_part_with(path, false) {
        Ok(p) => p,
        Err(e) => return classify(e),
    };
    let named = path.file_name().map(|n| n.to_string_lossy().into_owned());
    if p.footer.index != index || named != Some(p.footer.file_name()) {
        return Ok(Some(ListedPart::NotOurs(OutputError::NotAPart {
            path: path.to_owned(),
            reason: format!(
                "its name and its metadata disagree: it holds runs {}..{} of part {}",
                p.footer.first_run_id,
                p.footer.first_run_id + p.footer.rows,
                p.footer.index
            ),
        })));
    }
    if decode && let Err(e) = check_part_data(&p) {
        return classify(e);
    }
    Ok(Some(ListedPart::Part(p)))
}

/// Decodes every row of the part `p` (whose footer [`read_part`] read), and checks that its
/// `run_id`s are `first_run_id ..` in order: a page damaged on disk, which the footer does not
/// show, is [`OutputError::Damaged`].
pub fn check_part_data(p: &FoundPart) -> Result<(), OutputError> {
    let damaged = |reason: String| OutputError::Damaged {
        path: p.path.clone(),
        reason,
    };
    let file = open_regular(&p.path).map_err(OutputError::fs("open the part", &p.path))?;
    let reader = ParquetRecordBatchReaderBuilder::try_new(file)
        .and_then(|b| b.build())
        .map_err(|e| damaged(e.to_string()))?;
    let mut next = p.footer.first_run_id;
    for batch in reader {
        let batch = batch.map_err(|e| damaged(e.to_string()))?;
        let ids = batch
            .column_by_name("run_id")
            .and_then(|c| c.as_any().downcast_ref::<arrow_array::UInt64Array>())
            .ok_or_else(|| damaged("no run_id column of unsigned integers".into()))?;
        for id in ids.iter() {
            if id != Some(next) {
                return Err(damaged(format!("run_id {id:?} where {next} was expected")));
            }
            next += 1;
        }
    }
    if next != p.footer.first_run_id + p.footer.rows {
        return Err(damaged(format!(
            "{} rows decoded, {} recorded",
            next - p.footer.first_run_id,
            p.footer.rows
        )));
    }
    Ok(())
}

/// Opens `path` for reading when it is a regular file (or a link to one); a FIFO would block
/// the reader for ever and a device such as `/dev/zero` never end, so they are refused
/// ("not a regular file") before they are opened. Every reader of a result directory's
/// files opens them through this.
pub fn open_regular(path: &Path) -> io::Result<File> {
    if !fs::metadata(path)?.is_file() {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            "not a regular file (a FIFO, a device or a directory)",
        ));
    }
    File::open(path)
}

/// Lists `out_dir/summary/` (empty when it does not exist).
pub fn list_summary(out_dir: &Path) -> Result<SummaryListing, OutputError> {
    let dir = out_dir.join(SUMMARY_DIR);
    let mut out = SummaryListing::default();
    let entries = match fs::read_dir(&dir) {
        Ok(e) => e,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(out),
        Err(e) => {
            return Err(OutputError::fs("list the summary directory", dir)(e));
        }
    };
    let mut found: Vec<(PartName, PathBuf)> = Vec::new();
    for entry in entries {
        let entry = entry.map_err(OutputError::fs("list the summary directory", &dir))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        // A FIFO or device under a part's name would block or never end the reading: it is
        // not a part (a symbolic link to a part is).
        let regular = || fs::metadata(entry.path()).is_ok_and(|m| m.is_file());
        if let Some(n) = parse_part_file_name(&name).filter(|_| regular()) {
            found.push((n, entry.path()));
        } else if let Some(i) = parse_temp_name(&name) {
            out.temps.push((i, entry.path()));
        } else if !name.starts_with('.') && !name.starts_with('_') {
            // Readers of the folder (pyarrow's dataset, a glob such as `summary/*.parquet`)
            // would read it, where ridesweep reads only its parts; hidden names they skip.
            out.strays.push(entry.path());
        }
    }
    out.strays.sort();
    found.sort();
    let whole: std::collections::BTreeSet<u64> = found
        .iter()
        .filter(|(n, _)| n.piece.is_none())
        .map(|(n, _)| n.index)
        .collect();
    for (n, path) in found {
        if n.piece.is_some() && whole.contains(&n.index) {
            out.shadowed.push((n.index, path));
        } else {
            out.parts.push((n.index, path));
        }
    }
    out.temps.sort();
    Ok(out)
}

/// Reads every committed part and piece of `out_dir/summary/` as record batches, in run order
/// (shadowed pieces are left out, so every run is read once).
pub fn read_summary(out_dir: &Path) -> Result<Vec<RecordBatch>, OutputError> {
    let mut batches = Vec::new();
    for (_, path) in list_summary(out_dir)?.parts {
        batches.extend(read_part_batches(&path)?);
    }
    Ok(batches)
}

/// The record batches of one summary part or piece. A piece that is gone since it was listed
/// (a running sweep compacted it into its whole part in between) is read from that part: the
/// rows of its runs, which the part holds unchanged.
pub fn read_part_batches(path: &Path) -> Result<Vec<RecordBatch>, OutputError> {
    match read_file_batches(path) {
        Err(e) if e.is_not_found() => {
            let name = path.file_name().map(|n| n.to_string_lossy().into_owned());
            let Some(PartName {
                index,
                piece: Some((first, rows)),
            }) = name.as_deref().and_then(parse_part_file_name)
            else {
                return Err(e);
            };
            let whole = path.with_file_name(part_file_name(index));
            let batches =
                read_file_batches(&whole).map_err(|w| if w.is_not_found() { e } else { w })?;
            Ok(rows_of_runs(&batches, first..first + rows))
        }
        other => other,
    }
}

/// The rows of `batches` (in run order) whose `run_id` is in `runs`, as slices.
fn rows_of_runs(batches: &[RecordBatch], runs: std::ops::Range<u64>) -> Vec<RecordBatch> {
    let mut out = Vec::new();
    for batch in batches {
        let Some(ids) = batch
            .column_by_name("run_id")
            .and_then(|c| c.as_any().downcast_ref::<arrow_array::UInt64Array>())
        else {
            continue;
        };
        let inside = |id: &u64| runs.contains(id);
        let values = ids.values();
        if let (Some(a), Some(b)) = (
            values.iter().position(inside),
            values.iter().rposition(inside),
        ) {
            out.push(batch.slice(a, b + 1 - a));
        }
    }
    out
}

fn read_file_batches(path: &Path) -> Result<Vec<RecordBatch>, OutputError> {
    let file = open_regular(path).map_err(OutputError::fs("open the part", path))?;
    let perr = |source| OutputError::Parquet {
        path: path.to_owned(),
        source,
    };
    let reader = ParquetRecordBatchReaderBuilder::try_new(file)
        .map_err(perr)?
        .build()
        .map_err(perr)?;
    reader
        .map(|batch| {
            batch.map_err(|e| OutputError::Damaged {
                path: path.to_owned(),
                reason: e.to_string(),
            })
        })
        .collect()
}

/// The footer of the part at `path`: a damaged one is [`OutputError::Damaged`].
fn part_footer(path: &Path) -> Result<Arc<ParquetMetaData>, OutputError> {
    let file = open_regular(path).map_err(OutputError::fs("open the part", path))?;
    let builder =
        ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| OutputError::Damaged {
            path: path.to_owned(),
            reason: e.to_string(),
        })?;
    Ok(builder.metadata().clone())
}

/// The number of rows of the part at `path`, from its footer.
pub fn footer_rows(path: &Path) -> Result<u64, OutputError> {
    Ok(part_footer(path)?.file_metadata().num_rows().max(0) as u64)
}

/// The entries of `keys` in the key-value metadata of the part at `path`, in the order of
/// `keys` (a key the footer lacks is left out).
pub fn footer_entries(path: &Path, keys: &[&str]) -> Result<Vec<(String, String)>, OutputError> {
    let footer = part_footer(path)?;
    let kv = footer.file_metadata().key_value_metadata();
    Ok(keys
        .iter()
        .filter_map(|k| {
            kv?.iter()
                .find(|e| e.key == *k)
                .and_then(|e| e.value.clone())
                .map(|v| ((*k).to_owned(), v))
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The default part size cut every study of up to 2,000 runs into one part, so a 10,000-run
    /// study on 32 array tasks kept 27 of them idle.
    #[test]
    fn the_default_part_size_gives_shards_work_and_keeps_big_parts_big() {
        // A study document of 2 kB, as most are.
        let default_rows_per_part = |runs: u64| super::default_rows_per_part(runs, 2_000);
        let parts = |runs: u64| runs.div_ceil(default_rows_per_part(runs));
        assert_eq!(default_rows_per_part(1), 20);
        assert_eq!(parts(20), 1);
        assert_eq!(parts(21), 2);
        assert_eq!((default_rows_per_part(1_000), parts(1_000)), (20, 50));
        assert_eq!((default_rows_per_part(10_000), parts(10_000)), (79, 127));
        assert_eq!(
            (default_rows_per_part(256_000), parts(256_000)),
            (2_000, 128)
        );
        assert_eq!(
            (default_rows_per_part(1_000_000), parts(1_000_000)),
            (2_000, 500)
        );
        // From 2,560 runs on, 122 to 128 parts (the rounding up of the part size loses a few).
        for runs in (2_560..256_000).step_by(997) {
            assert!(
                (122..=128).contains(&parts(runs)),
                "{runs}: {}",
                parts(runs)
            );
        }
    }

    /// A study of long explicit lists carried its document in each of 128 parts (a 1.9 MB
    /// list of 100,000 speeds: 1.1 GB of parts, 55 s of `run` against 12 s for a linspace of
    /// as many runs): its parts' copies now stay within the budget.
    #[test]
    fn a_large_study_document_gets_fewer_parts_by_default() {
        let cut = |runs: u64, doc: u64, axis_order: u64| {
            let per_part = study_bytes_per_part(doc, axis_order);
            let rows = default_rows_per_part(runs, per_part);
            (rows, runs.div_ceil(rows), runs.div_ceil(rows) * per_part)
        };
        // 100,000 runs of a 1.9 MB list: 29 parts of 3,449, not 128 of 782, within budget.
        let (rows, parts, bytes) = cut(100_000, 1_923_489, 60);
        assert_eq!((rows, parts), (3_449, 29));
        assert!(bytes <= STUDY_COPIES_BUDGET_BYTES);
        // 20,000 runs of 10,000 blocks (document 630 kB, axis order 719 kB, as measured): 58
        // parts of 345 instead of 128 of 157.
        let (rows, parts, bytes) = cut(20_000, 630_164, 718_891);
        assert_eq!((rows, parts), (345, 58));
        assert!(bytes <= STUDY_COPIES_BUDGET_BYTES);
        // A 19 MB list of a million values: parts of at most 100,000 (10 parts, 0.89 GB of
        // copies instead of 44 GB); a document beyond the budget: one part when small.
        assert_eq!(cut(1_000_000, 19_000_000, 60).0, 100_000);
        assert_eq!(cut(50, 400 << 20, 60).1, 1);
        // Ordinary studies are cut by their runs alone, up to where their copies pass the
        // budget (10^8 runs of a 2 kB study: 28,329 parts of 3,530).
        assert_eq!(cut(1_000_000, 50_000, 60).0, 2_000);
        assert_eq!(cut(100_000_000, 2_000, 60).0, 3_530);
    }

    /// `export --out somefile/x.parquet` said "could not create the folder of the long table
    /// somefile: File exists", which names no file in the way.
    #[test]
    fn a_folder_to_make_where_a_file_is_names_the_file() {
        let tmp = tempfile::tempdir().unwrap();
        let file = tmp.path().join("somefile");
        fs::write(&file, b"x").unwrap();
        for target in [file.clone(), file.join("x"), file.join("x/y")] {
            let e = fs::create_dir_all(&target).unwrap_err();
            let text = OutputError::fs("create the folder", &target)(e).to_string();
            assert!(
                text.contains(&format!("`{}` is a file, not a folder", file.display())),
                "{text}"
            );
        }
        let e = fs::create_dir_all(file.join("x")).unwrap_err();
        assert!(
            OutputError::io(file.join("x"))(e)
                .to_string()
                .contains("is a file")
        );
        // Other failures keep the system's words.
        let e = io::Error::from_raw_os_error(28);
        assert!(
            !OutputError::fs("create", &file)(e)
                .to_string()
                .contains("is a file")
        );
    }

    /// A full disk during a part's write said `PATH: External: No space left on device`.
    #[test]
    fn a_writers_io_failure_names_the_write() {
        let e = OutputError::Parquet {
            path: PathBuf::from("d/summary/.part-00032.parquet.tmp"),
            source: ParquetError::External(Box::new(io::Error::from_raw_os_error(28))),
        };
        assert_eq!(
            e.to_string(),
            "could not write d/summary/.part-00032.parquet.tmp: No space left on device (os error 28)"
        );
    }

    /// A write that fails (here the rename, onto a directory that is not empty; on a full
    /// disk, the write) once left its `.NAME.tmp` behind.
    #[test]
    fn a_failed_write_leaves_no_temporary_file() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("manifest.json");
        fs::create_dir_all(target.join("occupied")).unwrap();
        assert!(write_atomic(&target, b"{}").is_err());
        let mut names: Vec<String> = fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(names, ["manifest.json"]);
    }

    #[test]
    fn part_names_round_trip_and_temps_are_not_globbed() {
        assert_eq!(part_file_name(3), "part-00003.parquet");
        assert_eq!(parse_part_name("part-00003.parquet"), Some(3));
        assert_eq!(parse_part_name("part-123456.parquet"), Some(123_456));
        assert_eq!(parse_part_name("part-3.parquet"), None);
        let tmp = temp_file_name(7);
        assert!(tmp.starts_with('.') && !tmp.ends_with(".parquet"));
        assert_eq!(parse_temp_name(&tmp), Some(7));
        assert_eq!(parse_part_name(&tmp), None);
    }

    #[test]
    fn piece_names_round_trip_sort_in_run_order_and_are_not_whole_parts() {
        let name = piece_file_name(3, 6_000, 137);
        assert_eq!(name, "part-00003-r000000006000-n00000137.parquet");
        assert_eq!(
            parse_part_file_name(&name),
            Some(PartName {
                index: 3,
                piece: Some((6_000, 137))
            })
        );
        assert_eq!(parse_part_name(&name), None);
        assert_eq!(parse_temp_name(&format!(".{name}.tmp")), Some(3));
        assert!(parse_part_file_name("part-00003-r6000-n137.parquet").is_none());
        let mut names = [
            part_file_name(4),
            part_file_name(3),
            piece_file_name(3, 6_100, 5),
            piece_file_name(3, 6_000, 100),
        ];
        names.sort();
        assert_eq!(names[0], piece_file_name(3, 6_000, 100));
        assert_eq!(names[1], piece_file_name(3, 6_100, 5));
        assert_eq!(names[2], part_file_name(3));
    }

    fn rows(ids: std::ops::Range<u64>) -> Vec<Row> {
        ids.map(|run_id| Row {
            run_id,
            axis_values: vec![Some(run_id as f64 * 0.1)],
            axis_texts: Vec::new(),
            outcome: if run_id % 3 == 0 {
                Outcome::Failed(format!("r{run_id}"))
            } else {
                Outcome::Ok(RunResult::default().values())
            },
        })
        .collect()
    }

    #[test]
    fn pieces_compact_into_the_part_an_uninterrupted_writer_writes() {
        let stamp = || StudyStamp {
            name: "t".into(),
            hash: "abc".into(),
            document_json: r#"{"name":"t"}"#.into(),
            axis_order_json: "[]".into(),
            runs: 25,
            text_axes: Vec::new(),
        };
        let axes = vec!["speed_kmh".to_owned()];
        let whole = tempfile::tempdir().unwrap();
        let w = SummaryWriter::new(whole.path(), &axes, &["km/h"], stamp(), 10).unwrap();
        let (_, expected) = w.write_part(1, &rows(10..20)).unwrap();
        let pieced = tempfile::tempdir().unwrap();
        let p = SummaryWriter::new(pieced.path(), &axes, &["km/h"], stamp(), 10).unwrap();
        let a = p.write_piece(1, &rows(10..13)).unwrap();
        let b = p.write_piece(1, &rows(13..17)).unwrap();
        assert!(a.0.ends_with("summary/part-00001-r000000000010-n00000003.parquet"));
        assert!(!a.1.is_whole() && b.1.run_range() == (13..17));
        // Pieces count in the listing and in reading; then they compact.
        assert_eq!(read_summary(pieced.path()).unwrap().len(), 2);
        let (path, footer) = p
            .write_block(1, &[b.clone(), a.clone()], &rows(17..20))
            .unwrap();
        assert_eq!(footer, expected);
        assert!(path.ends_with("summary/part-00001.parquet") && !a.0.exists() && !b.0.exists());
        let one = read_summary(whole.path()).unwrap();
        let other = read_summary(pieced.path()).unwrap();
        assert_eq!((one.len(), one[0].num_rows()), (1, 10));
        assert_eq!(one, other);
        // A reader that listed the pieces before the compaction reads their rows from the
        // whole part (plot and export of a running sweep failed with "could not open").
        let gone = read_part_batches(&b.0).unwrap();
        let ids: Vec<u64> = gone
            .iter()
            .flat_map(|batch| {
                let c = batch.column_by_name("run_id").unwrap();
                let c = c
                    .as_any()
                    .downcast_ref::<arrow_array::UInt64Array>()
                    .unwrap();
                c.values().to_vec()
            })
            .collect();
        assert_eq!(ids, (13..17).collect::<Vec<_>>());
        let never = path.with_file_name(piece_file_name(7, 70, 3));
        assert!(read_part_batches(&never).unwrap_err().is_not_found());
        // A piece left beside its whole part (a kill during compaction) is shadowed.
        p.write_piece(1, &rows(10..13)).unwrap();
        p.write_piece(2, &rows(20..22)).unwrap();
        let listing = list_summary(pieced.path()).unwrap();
        assert_eq!(listing.shadowed.len(), 1);
        assert_eq!(listing.parts.len(), 2);
        let n: usize = read_summary(pieced.path())
            .unwrap()
            .iter()
            .map(RecordBatch::num_rows)
            .sum();
        assert_eq!(n, 12);
        // Pieces and rows that do not make the block are refused.
        let gap = p
            .write_block(2, &[], &rows(23..25))
            .unwrap_err()
            .to_string();
        assert!(gap.contains("run 23 where run 20 was expected"), "{gap}");
    }

    #[test]
    fn a_part_is_written_with_metadata_and_read_back() {
        let dir = tempfile::tempdir().unwrap();
        let stamp = StudyStamp {
            name: "t".into(),
            hash: "abc".into(),
            document_json: r#"{"name":"t"}"#.into(),
            axis_order_json: "[]".into(),
            runs: 3,
            text_axes: Vec::new(),
        };
        let axes = vec!["speed_kmh".to_owned()];
        let w = SummaryWriter::new(dir.path(), &axes, &["km/h"], stamp, 2).unwrap();
        let ok = RunResult::default().values();
        let rows = vec![Row {
            run_id: 2,
            axis_values: vec![Some(60.0)],
            axis_texts: Vec::new(),
            outcome: Outcome::Ok(ok),
        }];
        let (path, footer) = w.write_part(1, &rows).unwrap();
        assert!(path.ends_with("summary/part-00001.parquet"));
        assert_eq!((footer.first_run_id, footer.rows, footer.ok), (2, 1, 1));
        let found = read_part(&path).unwrap();
        assert_eq!(found.footer, footer);
        assert_eq!(found.study_hash, "abc");
        w.write_part(
            0,
            &[
                Row {
                    run_id: 0,
                    axis_values: vec![None],
                    axis_texts: Vec::new(),
                    outcome: Outcome::Failed("x".into()),
                },
                Row {
                    run_id: 1,
                    axis_values: vec![Some(50.0)],
                    axis_texts: Vec::new(),
                    outcome: Outcome::Ok(RunResult::default().values()),
                },
            ],
        )
        .unwrap();
        let listing = list_summary(dir.path()).unwrap();
        assert_eq!(listing.parts.len(), 2);
        assert!(listing.temps.is_empty());
        let batches = read_summary(dir.path()).unwrap();
        assert_eq!(batches.len(), 2);
        let f = batches[0]
            .schema()
            .field_with_name("r_max_1_n")
            .unwrap()
            .clone();
        assert_eq!(f.metadata().get("unit").map(String::as_str), Some("N"));
        assert_eq!(
            batches[0].column_by_name("t_lc_1_s").unwrap().null_count(),
            1
        );
    }
}

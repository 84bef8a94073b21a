//! Executes a study: rayon over the runs of one part at a time, a writer thread committing the
//! parts in order, resume and conflict rules for the output directory.
//!
//! **Determinism:** a run's row depends only on its [`RunSpec`]: solvers are cached per worker
//! thread and per vehicle (by the bits of its parameters), and the core promises that a
//! solver's results do not depend on what it computed before. Rows are collected per part in
//! `run_id` order, so any thread count and any shard split give the same bits.
//!
//! **Commits by count and by time:** a part is committed when complete; before that, when
//! [`RunOptions::commit_every`] has passed since the last commit (and on SIGINT/SIGTERM), the
//! finished runs of the part under way are committed as a piece (see [`crate::dataset::output`]); the
//! pieces are compacted into the whole part when it completes. Shards still own whole parts,
//! so which shard computes a run never depends on timing. On resume, the runs held by the
//! parts and pieces on disk are the truth: only the missing ones are computed.
//!
//! **Memory** is flat in the number of runs: at most about three parts of rows exist at once
//! (one being computed, one being written, and the pieces of it read back for compaction).
//!
//! **Output directory rules:** results of another study (another hash) are refused unless
//! `force`, which deletes them; results of this study in this share are refused unless
//! `resume` (keep them, compute the rest) or `force` (delete them); `resume` with a changed
//! study is refused with the changed keys. Other shards' parts of the same study are left alone.
//! Committed parts are found by their file names and footers, never by trusting the manifest.
//!
//! **Failure isolation:** a run whose solver errors, returns a non-finite value or panics gets
//! `status = "failed: <reason>"` and null metrics; the sweep goes on.

use std::collections::BTreeMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::sync_channel;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use rayon::prelude::*;
use ridesweep_core::{RunInput, RunResult, Settings, Solver, Value, Vehicle};
use thiserror::Error;

use crate::dataset::manifest::{
    Manifest, StudyEntry, Timings, document_changes, list_manifests, missing_runs, part_count,
    part_range, share_runs,
};
use crate::dataset::output::{
    DEFAULT_ROWS_PER_PART, FoundPart, Outcome, OutputError, PartFooter, Row, StudyStamp,
    SummaryWriter, list_summary, read_part,
};
use crate::definition::shard::Shard;
use crate::execute::progress::{Progress, ProgressMode};
use crate::{RunSpec, Study, StudyError};

/// Why a sweep could not be run.
#[derive(Debug, Error)]
pub enum RunnerError {
    /// The study is not usable.
    #[error(transparent)]
    Study(#[from] StudyError),
    /// Writing or reading the output failed.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// The directory already holds results of this study.
    #[error(
        "{}: already holds results of this study ({found}); pass --resume to finish them, or --force to delete them and start over",
        dir.display()
    )]
    AlreadyThere {
        /// The output directory.
        dir: PathBuf,
        /// What was found, e.g. `3 parts and manifest.json`.
        found: String,
    },
    /// The directory holds results of another study (or of another version of this one).
    #[error(
        "{}: holds results of {other} ({changes}); choose another --out, or pass --force to delete them and start over",
        dir.display()
    )]
    OtherStudy {
        /// The output directory.
        dir: PathBuf,
        /// `study `x`` or `an earlier version of this study`.
        other: String,
        /// What differs between the documents.
        changes: String,
    },
    /// `--resume` with a study that differs from the one the results were written for.
    #[error(
        "{}: cannot resume: the study changed since these results were written ({changes}); restore the study file, or pass --force instead of --resume to start over",
        dir.display()
    )]
    StudyChanged {
        /// The output directory.
        dir: PathBuf,
        /// What differs between the documents.
        changes: String,
    },
    /// The existing results use another part size.
    #[error(
        "{}: the results there were written with --rows-per-part {existing}, not {requested}; leave --rows-per-part out to continue with {existing}",
        dir.display()
    )]
    RowsPerPart {
        /// The output directory.
        dir: PathBuf,
        /// Part size found.
        existing: u64,
        /// Part size asked for.
        requested: u64,
    },
    /// A part on disk does not fit the study (a different part size or run count).
    #[error("{}: this part does not fit the study ({reason}); move it away, or pass --force to start over", path.display())]
    ForeignPart {
        /// The part file.
        path: PathBuf,
        /// What does not fit.
        reason: String,
    },
    /// `--rows-per-part 0` or `--threads 0`.
    #[error("{what} must be at least 1")]
    Zero {
        /// The option.
        what: &'static str,
    },
    /// Another process writes this shard, or its lock file cannot be used.
    #[error(transparent)]
    Lock(#[from] crate::dataset::lock::LockError),
    /// The worker threads could not be started.
    #[error("could not start the worker threads: {0}")]
    ThreadPool(#[from] rayon::ThreadPoolBuildError),
}

/// Failures to inject into chosen runs, for testing failure isolation end to end.
#[doc(hidden)]
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Faults {
    /// Runs whose solver "fails".
    pub fail: Vec<u64>,
    /// Runs that panic.
    pub panic: Vec<u64>,
    /// Sleep this long in every run [ms] (to make a sweep slow enough to interrupt).
    pub delay_ms: u64,
}

impl Faults {
    /// Parses `fail:3,panic:5,delay_ms:2`.
    pub fn parse(s: &str) -> Option<Self> {
        let mut f = Self::default();
        for item in s.split(',').filter(|i| !i.is_empty()) {
            let (kind, id) = item.split_once(':')?;
            let id = id.parse().ok()?;
            match kind {
                "fail" => f.fail.push(id),
                "panic" => f.panic.push(id),
                "delay_ms" => f.delay_ms = id,
                _ => return None,
            }
        }
        Some(f)
    }
}

/// How to run a study.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Output directory.
    pub out_dir: PathBuf,
    /// Worker threads; `None` for all cores.
    pub threads: Option<usize>,
    /// Finish the results already in `out_dir`.
    pub resume: bool,
    /// Delete conflicting results in `out_dir` first.
    pub force: bool,
    /// Which share of the parts to run.
    pub shard: Shard,
    /// Runs per part; `None` for the existing part size, else [`DEFAULT_ROWS_PER_PART`].
    pub rows_per_part: Option<u64>,
    /// How to show progress.
    pub progress: ProgressMode,
    /// Injected failures (testing only).
    #[doc(hidden)]
    pub faults: Faults,
    /// Set to a signal number (non-zero) to stop: the runs under way finish, the finished runs
    /// of the part being computed are committed as a piece, the manifest is written and
    /// [`RunReport::interrupted`] says so.
    pub stop: Option<Arc<AtomicUsize>>,
    /// Commit the finished runs of the part under way as a piece when this much time has
    /// passed since the last commit (default [`DEFAULT_COMMIT_EVERY`]), so that a kill loses
    /// at most about this much computing.
    pub commit_every: Duration,
    /// After the share is complete, audit this many of its runs at a tight solver setting
    /// (see [`crate::audit`]); `None` keeps the audit parts on disk as they are.
    pub audit: Option<u64>,
}

/// Default of [`RunOptions::commit_every`]: 60 s.
pub const DEFAULT_COMMIT_EVERY: Duration = Duration::from_secs(60);

/// What a session did.
#[derive(Debug, Clone)]
pub struct RunReport {
    /// Output directory.
    pub out_dir: PathBuf,
    /// The manifest written.
    pub manifest_path: PathBuf,
    /// The share run.
    pub shard: Shard,
    /// Runs in the share.
    pub share_runs: u64,
    /// Runs already committed before this session (skipped).
    pub skipped: u64,
    /// Runs computed in this session.
    pub computed: u64,
    /// Runs of the share with status `ok`.
    pub ok: u64,
    /// Runs of the share that failed.
    pub failed: u64,
    /// Whole parts written in this session.
    pub parts_written: u64,
    /// Pieces of parts committed in this session (by time or on a signal).
    pub pieces_written: u64,
    /// Wall time of this session [s].
    pub wall_s: f64,
    /// Worker threads used.
    pub threads: usize,
    /// Stray temporary files deleted.
    pub temps_removed: usize,
    /// The critical-speed searches of this session.
    pub critical: crate::execute::critical::CriticalReport,
    /// The signal number that stopped the session, if one did (the share is then incomplete).
    pub interrupted: Option<usize>,
    /// The share's solver audit: done in this session, or found on disk.
    pub audit: Option<crate::execute::audit::AuditEntry>,
}

/// Builds the worker pool: `threads` threads, or one per core.
pub fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool, RunnerError> {
    if threads == Some(0) {
        return Err(RunnerError::Zero { what: "--threads" });
    }
    let mut b = rayon::ThreadPoolBuilder::new().thread_name(|i| format!("ridesweep-worker-{i}"));
    if let Some(n) = threads {
        b = b.num_threads(n);
    }
    Ok(b.build()?)
}

/// Runs the study's share into `opts.out_dir` (see the module documentation).
pub fn run_study(study: &Study, opts: &RunOptions) -> Result<RunReport, RunnerError> {
    let session_start = Instant::now();
    if opts.rows_per_part == Some(0) {
        return Err(RunnerError::Zero {
            what: "--rows-per-part",
        });
    }
    let pool = thread_pool(opts.threads)?;
    let dir = &opts.out_dir;
    let shard = opts.shard;
    // Before anything is read or removed: a second writer of this shard stops here.
    let _lock = crate::dataset::lock::ShardLock::acquire(dir, shard)?;
    let existing = Existing::scan(dir)?;
    let plan = existing.decide(study, opts)?;

    let rows_per_part = plan.rows_per_part;
    let runs = study.run_count();
    // This share's committed parts and pieces, by first run id.
    let mut committed: BTreeMap<u64, PartFooter> = BTreeMap::new();
    for p in &plan.parts {
        check_fits(p, runs, rows_per_part)?;
        if shard.owns(p.footer.index) {
            let before = committed
                .range(..p.footer.first_run_id + p.footer.rows)
                .next_back();
            if let Some((_, q)) = before
                && q.first_run_id + q.rows > p.footer.first_run_id
            {
                return Err(RunnerError::ForeignPart {
                    path: p.path.clone(),
                    reason: format!(
                        "its runs {}..{} overlap those of {}",
                        p.footer.first_run_id,
                        p.footer.first_run_id + p.footer.rows,
                        q.file_name()
                    ),
                });
            }
            committed.insert(p.footer.first_run_id, p.footer);
        }
    }
    for tmp in &plan.remove {
        match std::fs::remove_file(tmp) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(source) => {
                return Err(OutputError::Fs {
                    op: "delete the stale file",
                    path: tmp.clone(),
                    source,
                }
                .into());
            }
        }
    }
    for d in &plan.remove_dirs {
        match std::fs::remove_dir_all(d) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(source) => {
                return Err(OutputError::Fs {
                    op: "delete the directory",
                    path: d.clone(),
                    source,
                }
                .into());
            }
        }
    }
    for lock in &plan.locks {
        crate::dataset::lock::remove_if_free(lock)?;
    }
    std::fs::create_dir_all(dir).map_err(OutputError::fs("create the output directory", dir))?;

    let entry = study_entry(study);
    let audit_on_disk = crate::execute::audit::entry_on_disk(dir, shard, &study.hash)?;
    let mut timings = plan.timings.unwrap_or_else(Timings::starting_now);
    let previous_wall_s = timings.wall_s;
    let manifest_path = dir.join(shard.manifest_name());
    let store =
        |committed: &BTreeMap<u64, PartFooter>, timings: &mut Timings| -> Result<(), OutputError> {
            timings.wall_s = previous_wall_s + session_start.elapsed().as_secs_f64();
            let m = Manifest::build(
                entry.clone(),
                shard,
                rows_per_part,
                committed,
                timings.clone(),
            );
            let m = Manifest {
                audit: audit_on_disk.clone(),
                ..m
            };
            *timings = m.timings.clone();
            m.store(dir)
        };

    // Blocks of this share with runs still missing, and those runs (the runs covered by the
    // parts and pieces on disk are the truth).
    let todo: Vec<(u64, Vec<std::ops::Range<u64>>)> = (0..part_count(runs, rows_per_part))
        .filter(|&p| shard.owns(p))
        .filter_map(|p| {
            let block = part_range(p, runs, rows_per_part);
            let covered = committed.range(block.clone()).map(|(_, f)| f.run_range());
            let missing = missing_runs(block, covered);
            (!missing.is_empty()).then_some((p, missing))
        })
        .collect();
    if !todo.is_empty() && plan.resumed_manifest {
        timings.sessions += 1;
        timings.end_utc = None;
    }
    // A finished share resumed again writes nothing (so that a read-only directory of finished
    // results can be resumed): its manifest already says everything but the time.
    let unchanged = todo.is_empty()
        && Manifest::load(&manifest_path).is_ok_and(|old| {
            let new = Manifest::build(
                entry.clone(),
                shard,
                rows_per_part,
                &committed,
                old.timings.clone(),
            );
            Manifest {
                timings: old.timings.clone(),
                audit: audit_on_disk.clone(),
                ..new
            } == old
        });
    if !unchanged {
        store(&committed, &mut timings)?;
    }

    let skipped: u64 = committed.values().map(|p| p.rows).sum();
    let share = share_runs(runs, rows_per_part, shard);
    let writer = SummaryWriter::new(
        dir,
        study.axes(),
        &study.axis_units(),
        stamp(study),
        rows_per_part,
    )?;
    let executor = Executor::new(study, pool.current_num_threads(), &opts.faults);
    let progress = Progress::start(opts.progress, share - skipped);
    if skipped > 0 || plan.temps_removed > 0 {
        let temps = match plan.temps_removed {
            0 => String::new(),
            n => format!(", removed {n} temporary files of an interrupted writer"),
        };
        progress.println(&format!(
            "ridesweep: resuming: {skipped} runs already committed{temps}"
        ));
    }

    let stopped = || opts.stop.as_ref().map_or(0, |s| s.load(Ordering::Relaxed));
    // Runs are handed to the pool a few per thread at a time, so that a stop is seen within
    // about the time of a few runs.
    let chunk = (pool.current_num_threads() as u64 * 4).max(1);
    let commit_every = opts.commit_every;
    let mut parts_written = 0;
    let mut pieces_written = 0;
    let result = std::thread::scope(|s| -> Result<BTreeMap<u64, PartFooter>, RunnerError> {
        // A rendezvous channel: computing goes on while the writer commits.
        let (tx, rx) = sync_channel::<Commit>(0);
        let mut committed = committed;
        let mut timings = timings;
        let writer = s.spawn(move || -> Result<BTreeMap<u64, PartFooter>, OutputError> {
            for c in rx {
                let footer = match c {
                    Commit::Piece { index, rows } => writer.write_piece(index, &rows)?.1,
                    Commit::Whole { index, rows } => {
                        let block = part_range(index, runs, rows_per_part);
                        let pieces: Vec<(PathBuf, PartFooter)> = committed
                            .range(block)
                            .map(|(_, f)| (writer.dir().join(f.file_name()), *f))
                            .collect();
                        let (_, footer) = writer.write_block(index, &pieces, &rows)?;
                        for (_, f) in &pieces {
                            committed.remove(&f.first_run_id);
                        }
                        footer
                    }
                };
                committed.insert(footer.first_run_id, footer);
                store(&committed, &mut timings)?;
            }
            Ok(committed)
        });
        let mut last_commit = Instant::now();
        'parts: for (index, missing) in &todo {
            let index = *index;
            let block_end = part_range(index, runs, rows_per_part).end;
            let mut rows: Vec<Row> = Vec::new();
            for (k, range) in missing.iter().enumerate() {
                let mut at = range.start;
                while at < range.end {
                    if stopped() != 0 {
                        // The finished runs of this block are kept, as a piece.
                        if !rows.is_empty() {
                            pieces_written += 1;
                            let _ = tx.send(Commit::Piece { index, rows });
                        }
                        break 'parts;
                    }
                    let end = (at + chunk).min(range.end);
                    let batch: Vec<Row> = pool.install(|| {
                        (at..end)
                            .into_par_iter()
                            .map(|id| {
                                let row = executor.execute(id);
                                progress.run_finished(row.outcome.is_failed());
                                row
                            })
                            .collect()
                    });
                    rows.extend(batch);
                    at = end;
                    let last = k + 1 == missing.len() && at == range.end;
                    // By time: the finished prefix of the block becomes a piece. A piece also
                    // ends where a gap of committed runs begins, so that it is consecutive.
                    let gap = at == range.end && !last && range.end < block_end;
                    if !last && !rows.is_empty() && (gap || last_commit.elapsed() >= commit_every) {
                        pieces_written += 1;
                        last_commit = Instant::now();
                        let piece = Commit::Piece {
                            index,
                            rows: std::mem::take(&mut rows),
                        };
                        if tx.send(piece).is_err() {
                            break 'parts; // the writer stopped on an error, which join reports
                        }
                    }
                }
            }
            parts_written += 1;
            last_commit = Instant::now();
            if tx.send(Commit::Whole { index, rows }).is_err() {
                break; // the writer stopped on an error, which join reports
            }
        }
        drop(tx);
        Ok(writer.join().expect("the writer thread does not panic")?)
    });
    let wall = progress.finish();
    let committed = result?;
    let interrupted = Some(stopped()).filter(|&s| s != 0);
    let (ok, failed) = committed
        .values()
        .fold((0, 0), |(o, f), p| (o + p.ok, f + p.failed));
    // The critical-speed searches, into `critical/`, after the summary runs.
    let critical = if interrupted.is_some() {
        crate::execute::critical::CriticalReport::default()
    } else {
        crate::execute::critical::run_critical(study, dir, &pool, shard)?
    };
    let done: u64 = committed.values().map(|p| p.rows).sum();
    let audit = match opts.audit {
        Some(n) if interrupted.is_none() && done == share => Some(
            crate::execute::audit::run_audit(study, dir, shard, rows_per_part, n, &pool)?,
        ),
        _ => audit_on_disk,
    };
    Ok(RunReport {
        audit,
        critical,
        out_dir: dir.clone(),
        manifest_path,
        shard,
        share_runs: share,
        skipped,
        computed: done - skipped,
        interrupted,
        ok,
        failed,
        parts_written,
        pieces_written,
        wall_s: wall
            .as_secs_f64()
            .max(session_start.elapsed().as_secs_f64()),
        threads: pool.current_num_threads(),
        temps_removed: plan.temps_removed,
    })
}

/// What the computing thread hands to the writer.
enum Commit {
    /// Finished runs of block `index`, not completing it.
    Piece { index: u64, rows: Vec<Row> },
    /// The last runs of block `index`: with its pieces on disk they make the whole part.
    Whole { index: u64, rows: Vec<Row> },
}

fn study_entry(study: &Study) -> StudyEntry {
    StudyEntry {
        name: study.name.clone(),
        path: study.path.clone(),
        description: study.description.clone(),
        hash: study.hash.clone(),
        axes: study.axes().to_vec(),
        runs: study.run_count(),
        document: study.document.clone(),
        axis_order: study.axis_order.clone(),
    }
}

pub(crate) fn stamp(study: &Study) -> StudyStamp {
    StudyStamp {
        name: study.name.clone(),
        hash: study.hash.clone(),
        document_json: study.document_json(),
        axis_order_json: serde_json::to_string(&study.axis_order).expect("plain data serialises"),
        runs: study.run_count(),
    }
}

/// Checks that a part of this study on disk has the layout the runner would write.
fn check_fits(p: &FoundPart, runs: u64, rows_per_part: u64) -> Result<(), RunnerError> {
    let f = &p.footer;
    let range = part_range(f.index, runs, rows_per_part);
    let reason = if f.study_runs != runs {
        Some(format!(
            "it belongs to a study of {} runs, this one has {runs}",
            f.study_runs
        ))
    } else if f.rows_per_part != rows_per_part {
        Some(format!(
            "it was written with {} rows per part, not {rows_per_part}",
            f.rows_per_part
        ))
    } else if f.rows == 0
        || f.first_run_id < range.start
        || f.first_run_id + f.rows > range.end
        || p.path.file_name().is_none_or(|n| *n != *f.file_name())
    {
        Some(format!(
            "it holds runs {}..{} but part {} is runs {}..{}",
            f.first_run_id,
            f.first_run_id + f.rows,
            f.index,
            range.start,
            range.end
        ))
    } else {
        None
    };
    match reason {
        Some(reason) => Err(RunnerError::ForeignPart {
            path: p.path.clone(),
            reason,
        }),
        None => Ok(()),
    }
}

/// What an output directory holds.
#[derive(Debug)]
struct Existing {
    dir: PathBuf,
    manifests: Vec<(PathBuf, Manifest)>,
    bad_manifests: Vec<(PathBuf, OutputError)>,
    parts: Vec<FoundPart>,
    bad_parts: Vec<(u64, PathBuf, OutputError)>,
    part_temps: Vec<(u64, PathBuf)>,
    /// Pieces whose runs are in a whole part (a kill during compaction).
    shadowed: Vec<(u64, PathBuf)>,
    manifest_temps: Vec<PathBuf>,
}

/// The outcome of [`Existing::decide`].
#[derive(Debug)]
struct Plan {
    rows_per_part: u64,
    /// Committed parts of this study (all shards).
    parts: Vec<FoundPart>,
    /// Files to delete before starting.
    remove: Vec<PathBuf>,
    /// Directories to delete before starting (`--force`).
    remove_dirs: Vec<PathBuf>,
    /// Lock files of other shards to delete if no process holds them (`--force`).
    locks: Vec<PathBuf>,
    temps_removed: usize,
    /// Timings carried over from this share's manifest.
    timings: Option<Timings>,
    resumed_manifest: bool,
}

impl Existing {
    fn scan(dir: &Path) -> Result<Self, RunnerError> {
        let (manifest_paths, manifest_temps) = list_manifests(dir)?;
        let mut manifests = Vec::new();
        let mut bad_manifests = Vec::new();
        for path in manifest_paths {
            match Manifest::load(&path) {
                Ok(m) => manifests.push((path, m)),
                Err(e @ OutputError::NotAManifest { .. }) => bad_manifests.push((path, e)),
                Err(e) => return Err(e.into()),
            }
        }
        let listing = list_summary(dir)?;
        let mut parts = Vec::new();
        let mut bad_parts = Vec::new();
        for (index, path) in listing.parts {
            let named = path.file_name().map(|n| n.to_string_lossy().into_owned());
            match read_part(&path) {
                Ok(p) if p.footer.index == index && named == Some(p.footer.file_name()) => {
                    parts.push(p)
                }
                Ok(_) => bad_parts.push((
                    index,
                    path.clone(),
                    OutputError::NotAPart {
                        path,
                        reason: "its name and its metadata disagree".into(),
                    },
                )),
                Err(e) if e.is_io() => return Err(e.into()),
                Err(e) => bad_parts.push((index, path, e)),
            }
        }
        Ok(Self {
            dir: dir.to_owned(),
            manifests,
            bad_manifests,
            parts,
            bad_parts,
            part_temps: listing.temps,
            shadowed: listing.shadowed,
            manifest_temps,
        })
    }

    /// Applies the rules of `--resume` and `--force` (see `ridesweep run --help`).
    fn decide(self, study: &Study, opts: &RunOptions) -> Result<Plan, RunnerError> {
        let shard = opts.shard;
        let hash = &study.hash;
        let dir = self.dir.clone();
        let mut remove: Vec<PathBuf> = Vec::new();

        // Results of another study (or of another version of this one), and unreadable files.
        let other_doc = self
            .manifests
            .iter()
            .find(|(_, m)| &m.study.hash != hash)
            .map(|(_, m)| {
                (
                    m.study.name.clone(),
                    Some(m.study.document.clone()),
                    m.study.axis_order.clone(),
                )
            })
            .or_else(|| {
                self.parts.iter().find(|p| &p.study_hash != hash).map(|p| {
                    (
                        doc_name(p.study_document.as_ref()),
                        p.study_document.clone(),
                        p.axis_order.clone(),
                    )
                })
            });
        let unreadable = self.bad_manifests.len() + self.bad_parts.len();
        if other_doc.is_some() || unreadable > 0 {
            let changes = match &other_doc {
                Some((_, Some(doc), order)) => describe_changes(doc, order, study),
                Some((_, None, _)) => "its study document is not recorded".to_owned(),
                None => format!("{unreadable} unreadable result files"),
            };
            if opts.resume && !opts.force {
                if other_doc.is_none() {
                    let first = self.bad_manifests.into_iter().map(|(_, e)| e);
                    let err = first
                        .chain(self.bad_parts.into_iter().map(|(_, _, e)| e))
                        .next();
                    return Err(err.expect("something is unreadable").into());
                }
                return Err(RunnerError::StudyChanged { dir, changes });
            }
            if !opts.force {
                let other = match &other_doc {
                    Some((name, _, _)) if name == &study.name => {
                        "an earlier version of this study".to_owned()
                    }
                    Some((name, _, _)) => format!("another study, `{name}`"),
                    None => "files that are not readable results".to_owned(),
                };
                return Err(RunnerError::OtherStudy {
                    dir,
                    other,
                    changes,
                });
            }
        }

        let mine = |index: u64| shard.is_all() || shard.owns(index);
        let own_manifest = shard.manifest_name();
        let mut keep_parts = Vec::new();
        let mut carried: Option<Timings> = None;
        let mut found_mine = Vec::new();
        // This study's files: parts of this share and the manifests this run replaces.
        for p in self.parts {
            if &p.study_hash != hash {
                remove.push(p.path); // only reachable with --force
            } else if mine(p.footer.index) && opts.force && !opts.resume {
                remove.push(p.path);
            } else {
                if mine(p.footer.index) {
                    found_mine.push(p.path.clone());
                }
                keep_parts.push(p);
            }
        }
        remove.extend(self.bad_parts.into_iter().map(|(_, p, _)| p));
        remove.extend(self.bad_manifests.into_iter().map(|(p, _)| p));
        let mut manifests_of_study = Vec::new();
        for (path, m) in self.manifests {
            let is_own = path.file_name().is_some_and(|n| n == own_manifest.as_str());
            let replaced =
                &m.study.hash != hash || (opts.force && !opts.resume && (is_own || shard.is_all()));
            if replaced {
                remove.push(path);
            } else {
                if is_own {
                    found_mine.push(path.clone());
                    carried = Some(m.timings.clone());
                }
                manifests_of_study.push(m);
            }
        }
        if !opts.resume && !opts.force && !found_mine.is_empty() {
            let n_parts = found_mine
                .iter()
                .filter(|p| p.extension().is_some_and(|e| e == "parquet"))
                .count();
            let parts = match n_parts {
                1 => "1 part".to_owned(),
                n => format!("{n} parts"),
            };
            let found = if n_parts == found_mine.len() {
                parts
            } else if n_parts == 0 {
                own_manifest.clone()
            } else {
                format!("{parts} and {own_manifest}")
            };
            return Err(RunnerError::AlreadyThere { dir, found });
        }

        // Part size: that of the results kept, else as asked.
        let existing = keep_parts
            .iter()
            .map(|p| p.footer.rows_per_part)
            .chain(manifests_of_study.iter().map(|m| m.rows_per_part))
            .next();
        let rows_per_part = match (existing, opts.rows_per_part) {
            (Some(e), Some(r)) if e != r => {
                return Err(RunnerError::RowsPerPart {
                    dir,
                    existing: e,
                    requested: r,
                });
            }
            (Some(e), _) => e,
            (None, r) => r.unwrap_or(DEFAULT_ROWS_PER_PART),
        };

        // Temporary files of this share were left by an interrupted writer: delete them.
        let mut temps_removed = 0;
        for (index, path) in self.part_temps {
            if mine(index) {
                remove.push(path);
                temps_removed += 1;
            }
        }
        for path in self.manifest_temps.iter().cloned() {
            let name = path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            if shard.is_all() || name == format!(".{own_manifest}.tmp") {
                remove.push(path);
                temps_removed += 1;
            }
        }
        // Pieces already compacted into a whole part of this share: delete them.
        for (index, path) in self.shadowed {
            if mine(index) {
                remove.push(path);
            }
        }
        // --force removes everything the program wrote: all of it for the whole study, or for
        // a shard when no other shard's results of this study are there; else this shard's
        // share and what was drawn from the whole dataset.
        let mut remove_dirs = Vec::new();
        let mut locks = Vec::new();
        if opts.force && !opts.resume {
            // Results of this study's other shards are kept (they may be running).
            let others_there = keep_parts.iter().any(|p| !mine(p.footer.index))
                || manifests_of_study.iter().any(|m| m.shard() != shard);
            let wipe = shard.is_all() || !others_there;
            let dirs: &[&str] = if wipe { GENERATED_DIRS } else { DRAWN_DIRS };
            remove_dirs.extend(dirs.iter().map(|d| dir.join(d)));
            if wipe {
                remove.extend(self.manifest_temps.iter().cloned());
                let own_lock = crate::dataset::lock::lock_name(shard);
                locks.extend(list_names(&dir)?.into_iter().filter_map(|name| {
                    (crate::dataset::lock::is_lock_name(&name) && name != own_lock)
                        .then(|| dir.join(name))
                }));
            } else {
                for sub in ["critical", crate::execute::audit::AUDIT_DIR] {
                    let d = dir.join(sub);
                    for name in list_names(&d)? {
                        if crate::dataset::output::parse_part_name(&name).is_some_and(&mine) {
                            remove.push(d.join(name));
                        }
                    }
                }
            }
        }
        let resumed_manifest = carried.is_some();
        Ok(Plan {
            rows_per_part,
            parts: keep_parts,
            remove,
            remove_dirs,
            locks,
            temps_removed,
            timings: carried,
            resumed_manifest,
        })
    }
}

/// The directories the program writes into an output directory (the summary, critical
/// speeds, time series, plots, report, solver audit and sensitivity indices).
pub const GENERATED_DIRS: &[&str] = &[
    crate::dataset::output::SUMMARY_DIR,
    "critical",
    crate::dataset::timeseries::TIMESERIES_DIR,
    crate::dataset::PLOTS_DIR,
    crate::dataset::REPORT_DIR,
    "audit",
    "sensitivity",
];

/// Those of [`GENERATED_DIRS`] drawn from the whole dataset, stale once a shard starts over.
const DRAWN_DIRS: &[&str] = &[
    crate::dataset::PLOTS_DIR,
    crate::dataset::REPORT_DIR,
    "sensitivity",
];

/// The names of the entries of `dir` (none when it does not exist).
fn list_names(dir: &Path) -> Result<Vec<String>, OutputError> {
    match std::fs::read_dir(dir) {
        Ok(entries) => entries
            .map(|e| {
                e.map(|e| e.file_name().to_string_lossy().into_owned())
                    .map_err(OutputError::fs("list the directory", dir))
            })
            .collect(),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Vec::new()),
        Err(source) => Err(OutputError::Fs {
            op: "list the directory",
            path: dir.to_owned(),
            source,
        }),
    }
}

fn doc_name(doc: Option<&serde_json::Value>) -> String {
    doc.and_then(|d| d.get("name"))
        .and_then(|n| n.as_str())
        .unwrap_or("unnamed")
        .to_owned()
}

fn describe_changes(
    old: &serde_json::Value,
    old_order: &[crate::definition::order::SectionOrder],
    new: &Study,
) -> String {
    let mut changes = crate::definition::order::order_changes(old_order, &new.axis_order);
    changes.extend(document_changes(old, &new.document));
    match changes.len() {
        0 => "the documents are equal but their hashes differ".to_owned(),
        n if n <= 6 => changes.join(", "),
        n => format!("{}, and {} more", changes[..6].join(", "), n - 6),
    }
}

/// Solvers of one worker thread, by vehicle; a handful, since most studies vary few vehicles.
#[derive(Default)]
struct SolverCache {
    solvers: Vec<(([u64; 19], Settings), Solver)>,
}

const SOLVER_CACHE_SIZE: usize = 8;

fn vehicle_key(v: &Vehicle) -> [u64; 19] {
    let mut key = [0u64; 19];
    for (slot, name) in key.iter_mut().zip(Vehicle::parameter_names()) {
        *slot = v.get(name).map_or(0, f64::to_bits);
    }
    key
}

impl SolverCache {
    fn get(
        &mut self,
        v: &Vehicle,
        settings: &Settings,
    ) -> Result<&mut Solver, ridesweep_core::SolveError> {
        let key = (vehicle_key(v), *settings);
        let at = match self.solvers.iter().position(|(k, _)| *k == key) {
            Some(i) => i,
            None => {
                if self.solvers.len() >= SOLVER_CACHE_SIZE {
                    self.solvers.remove(0);
                }
                self.solvers.push((key, Solver::new(v, *settings)?));
                self.solvers.len() - 1
            }
        };
        Ok(&mut self.solvers[at].1)
    }
}

/// Executes single runs of a study on the threads of a pool, one solver cache per thread.
pub struct Executor<'a> {
    study: &'a Study,
    slots: Vec<Mutex<SolverCache>>,
    faults: &'a Faults,
}

impl<'a> Executor<'a> {
    /// An executor for a pool of `threads` threads.
    pub fn new(study: &'a Study, threads: usize, faults: &'a Faults) -> Self {
        Self {
            study,
            slots: (0..threads).map(|_| Mutex::default()).collect(),
            faults,
        }
    }

    /// Runs `run_id` and returns its row; never panics because of the run.
    pub fn execute(&self, run_id: u64) -> Row {
        match self.study.run(run_id) {
            Ok(spec) => {
                let outcome = self.simulate(&spec);
                Row {
                    run_id,
                    axis_values: spec.axis_values,
                    outcome,
                }
            }
            Err(e) => Row {
                run_id,
                axis_values: vec![None; self.study.axes().len()],
                outcome: Outcome::Failed(format!("could not expand the run: {e}")),
            },
        }
    }

    pub(crate) fn simulate(&self, spec: &RunSpec) -> Outcome {
        let slot = rayon::current_thread_index().and_then(|i| self.slots.get(i));
        let mut local = SolverCache::default();
        let mut guard = slot.map(|m| m.lock().unwrap_or_else(|e| e.into_inner()));
        let cache: &mut SolverCache = match guard.as_deref_mut() {
            Some(c) => c,
            None => &mut local,
        };
        let run_id = spec.run_id;
        let result = catch_unwind(AssertUnwindSafe(|| -> Result<RunResult, String> {
            if self.faults.delay_ms > 0 {
                std::thread::sleep(std::time::Duration::from_millis(self.faults.delay_ms));
            }
            if self.faults.panic.contains(&run_id) {
                panic!("injected panic in run {run_id}");
            }
            if self.faults.fail.contains(&run_id) {
                return Err(format!("injected failure in run {run_id}"));
            }
            // Propagators depend on the vehicle and the integration settings only; the ride
            // window changes from run to run and is set per run.
            let settings = spec.settings();
            let solver = cache
                .get(
                    &spec.vehicle,
                    &Settings {
                        ride: None,
                        ..settings
                    },
                )
                .map_err(|e| e.to_string())?;
            solver.set_ride(settings.ride);
            let road = spec.build_road();
            let input = RunInput {
                road: &road,
                speed_m_s: spec.speed_m_s,
                t_max_s: spec.t_max_s,
            };
            solver.simulate(&input).map_err(|e| e.to_string())
        }));
        match result {
            Ok(Ok(r)) if r.is_finite() => Outcome::Ok(r.values()),
            Ok(Ok(r)) => Outcome::Failed(non_finite_reason(&r)),
            Ok(Err(why)) => Outcome::Failed(why),
            Err(payload) => {
                cache.solvers.clear(); // a solver that panicked may be inconsistent
                let msg = payload
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| payload.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "no message".to_owned());
                Outcome::Failed(format!("panicked: {msg}"))
            }
        }
    }
}

fn non_finite_reason(r: &RunResult) -> String {
    let cols = RunResult::columns();
    let bad = cols.iter().zip(r.values()).find_map(|(c, v)| match v {
        Value::F64(Some(x)) if !x.is_finite() => Some(format!("{} = {x}", c.name)),
        _ => None,
    });
    format!("non-finite result ({})", bad.unwrap_or_default())
}

/// Wall-time budget of [`calibrate`] [s]: `check` answers in about this long.
pub const CALIBRATION_BUDGET_S: f64 = 1.0;

/// Simulated time [s] of a calibration run's first, warm-up pass (at most `t_max_s`).
const CALIBRATION_FIRST_S: f64 = 0.02;

/// Timing of a few runs, to size a study.
#[derive(Debug, Clone)]
pub struct Calibration {
    /// Runs timed.
    pub runs: usize,
    /// Of which failed (an error, a non-finite result or a panic).
    pub failed: usize,
    /// The first failures: run id and reason.
    pub failures: Vec<(u64, String)>,
    /// Estimated mean wall time of one whole run on one thread [s].
    pub mean_run_s: f64,
    /// Mean share of `t_max_s` the timed runs simulated (1 when they ran whole).
    pub simulated_fraction: f64,
    /// Threads the estimate assumes.
    pub threads: usize,
    /// Estimated wall time of the whole study [s].
    pub estimated_wall_s: f64,
}

/// [`calibrate_within`] with the budget of `check`, [`CALIBRATION_BUDGET_S`].
pub fn calibrate(study: &Study, pool: &rayon::ThreadPool, n: usize) -> Calibration {
    calibrate_within(study, pool, n, CALIBRATION_BUDGET_S)
}

/// Times `n` runs sampled evenly across the study on all threads of `pool` and extrapolates
/// to the whole study, in about `budget_s` of wall time whatever `t_max_s` is.
///
/// Each run is simulated first over `min(t_max_s, 0.02 s)` (which also builds its solver),
/// then again over a duration grown by up to 8 times per pass while its share of the budget
/// (`budget_s threads / n`) allows; the last pass, scaled by `t_max_s` over its duration, is
/// the run's estimate. A run that fails in any pass counts as failed.
pub fn calibrate_within(
    study: &Study,
    pool: &rayon::ThreadPool,
    n: usize,
    budget_s: f64,
) -> Calibration {
    let total = study.run_count();
    let n = (n as u64).min(total).max(1);
    let ids: Vec<u64> = (0..n).map(|i| i * total / n).collect();
    let faults = Faults::default();
    let threads = pool.current_num_threads();
    let exec = Executor::new(study, threads, &faults);
    let per_run_s = budget_s * threads as f64 / ids.len() as f64;
    let timed: Vec<Result<(f64, f64), String>> = pool.install(|| {
        ids.par_iter()
            .map(|&id| {
                let spec = study.run(id).map_err(|e| e.to_string())?;
                let mut t = spec.t_max_s.min(CALIBRATION_FIRST_S);
                let mut spent = 0.0;
                loop {
                    let start = Instant::now();
                    if let Outcome::Failed(why) = exec.simulate(&spec.truncated(t)) {
                        return Err(why);
                    }
                    let el = start.elapsed().as_secs_f64();
                    spent += el;
                    let remaining = per_run_s - spent;
                    if t >= spec.t_max_s || remaining < 2.0 * el {
                        return Ok((el * spec.t_max_s / t, t / spec.t_max_s));
                    }
                    // At least doubles, so a day of simulated time takes some 22 passes.
                    t = spec.t_max_s.min(t * (remaining / el.max(1e-9)).min(8.0));
                }
            })
            .collect()
    });
    let ok: Vec<(f64, f64)> = timed
        .iter()
        .filter_map(|r| r.as_ref().ok().copied())
        .collect();
    let failures: Vec<(u64, String)> = ids
        .iter()
        .zip(&timed)
        .filter_map(|(&id, r)| r.as_ref().err().map(|why| (id, why.clone())))
        .collect();
    let mean = |f: fn(&(f64, f64)) -> f64| {
        if ok.is_empty() {
            0.0
        } else {
            ok.iter().map(f).sum::<f64>() / ok.len() as f64
        }
    };
    let mean_run_s = mean(|r| r.0);
    Calibration {
        runs: timed.len(),
        failed: failures.len(),
        failures: failures.into_iter().take(5).collect(),
        mean_run_s,
        simulated_fraction: mean(|r| r.1),
        threads,
        estimated_wall_s: mean_run_s * total as f64 / threads as f64,
    }
}

/// Range and count of the values of one axis over all runs.
#[derive(Debug, Clone)]
pub struct AxisStats {
    /// Axis path.
    pub path: String,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// Number of distinct values.
    pub distinct: usize,
    /// Runs in which the axis is set.
    pub runs: u64,
}

/// Statistics of every axis over all runs of the study (in parallel on `pool`).
pub fn axis_stats(study: &Study, pool: &rayon::ThreadPool) -> Result<Vec<AxisStats>, StudyError> {
    use std::collections::HashSet;
    let axes = study.axes();
    type Acc = Vec<(f64, f64, HashSet<u64>, u64)>;
    let empty =
        || -> Acc { vec![(f64::INFINITY, f64::NEG_INFINITY, HashSet::new(), 0); axes.len()] };
    let merged: Acc = pool.install(|| {
        (0..study.run_count())
            .into_par_iter()
            .try_fold(empty, |mut acc, id| {
                let spec = study.run(id)?;
                for (a, v) in acc.iter_mut().zip(&spec.axis_values) {
                    if let Some(v) = *v {
                        a.0 = a.0.min(v);
                        a.1 = a.1.max(v);
                        a.2.insert(v.to_bits());
                        a.3 += 1;
                    }
                }
                Ok::<_, StudyError>(acc)
            })
            .try_reduce(empty, |mut a, b| {
                for (x, y) in a.iter_mut().zip(b) {
                    x.0 = x.0.min(y.0);
                    x.1 = x.1.max(y.1);
                    x.2.extend(y.2);
                    x.3 += y.3;
                }
                Ok(a)
            })
    })?;
    Ok(axes
        .iter()
        .zip(merged)
        .map(|(path, (min, max, set, runs))| AxisStats {
            path: path.clone(),
            min,
            max,
            distinct: set.len(),
            runs,
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faults_parse() {
        let f = Faults::parse("fail:3,panic:5,delay_ms:2").unwrap();
        assert_eq!((f.fail, f.panic, f.delay_ms), (vec![3], vec![5], 2));
        assert!(Faults::parse("explode:1").is_none());
        assert!(Faults::parse("fail:x").is_none());
    }

    #[test]
    fn vehicle_keys_tell_vehicles_apart_by_bits() {
        let a = Vehicle::gaz66();
        let mut b = a;
        b.c_tf = 1_500.000_000_000_001;
        assert_eq!(vehicle_key(&a), vehicle_key(&Vehicle::gaz66()));
        assert_ne!(vehicle_key(&a), vehicle_key(&b));
    }

    #[test]
    fn a_study_runs_then_resumes_with_nothing_to_do() {
        let text = r#"{"name": "unit", "vehicle": {"preset": "gaz66"},
            "road": {"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.2},
            "speed_kmh": 60, "t_max_s": 0.5,
            "sweep": [{"grid": {"speed_kmh": [40, 60, 80]}}]}"#;
        let study = Study::from_json_str(text, Path::new("unit.json")).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let mut opts = RunOptions {
            out_dir: dir.path().join("out"),
            threads: Some(2),
            resume: false,
            force: false,
            shard: Shard::ALL,
            rows_per_part: Some(2),
            progress: ProgressMode::Quiet,
            faults: Faults::default(),
            stop: None,
            commit_every: DEFAULT_COMMIT_EVERY,
            audit: None,
        };
        let r = run_study(&study, &opts).unwrap();
        assert_eq!(
            (r.share_runs, r.computed, r.ok, r.parts_written),
            (3, 3, 3, 2)
        );
        assert!(matches!(
            run_study(&study, &opts),
            Err(RunnerError::AlreadyThere { .. })
        ));
        opts.resume = true;
        let r = run_study(&study, &opts).unwrap();
        assert_eq!((r.skipped, r.computed, r.ok), (3, 0, 3));
        let m = Manifest::load(&r.manifest_path).unwrap();
        assert!(m.complete);
        assert_eq!(m.runs.done, 3);
    }
}

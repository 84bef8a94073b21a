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
//! (one being computed, one being written, and the pieces of it read back for compaction),
//! with the specs of the runs of the blocks being computed and written (for `runs/`).
//!
//! **Batches:** runs are handed to the pool in batches in run order, each at least a few runs
//! per thread and, when runs are fast, as many as take about a tenth of a second, so that the
//! wait for a batch's slowest run stays a few per mille of the sweep; each run is its own job,
//! so a long run holds only its own thread. A commit by time is made between batches; a stop
//! also abandons the runs under way between two solver steps (the solvers read the stop flag),
//! and the finished runs of the block are committed at once as pieces of consecutive runs.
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
use std::path::{Path, PathBuf};
use std::sync::mpsc::sync_channel;
use std::time::Instant;

use rayon::prelude::*;

use crate::dataset::manifest::{
    Manifest, StudyEntry, Timings, missing_runs, part_count, part_range, share_runs,
};
use crate::dataset::output::{OutputError, PartFooter, Row, StudyStamp, SummaryWriter};
use crate::definition::shard::Shard;
use crate::execute::progress::Progress;
use crate::{RunSpec, Study};

pub use crate::execute::calibration::{
    AxisStats, CALIBRATION_BUDGET_S, Calibration, PassEstimates, axis_stats, calibrate,
    calibrate_passes, calibrate_within,
};
pub use crate::execute::executor::{Executor, Stopped};
pub use crate::execute::existing::GENERATED_DIRS;
use crate::execute::existing::{Existing, check_fits};

pub use crate::execute::options::{DEFAULT_COMMIT_EVERY, Faults, RunOptions, RunnerError};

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
    /// Wall time of this session [s]: the runs, the critical-speed searches and the audit.
    pub wall_s: f64,
    /// Wall time of this session's runs alone [s] (what a rate of runs per second divides by).
    pub runs_wall_s: f64,
    /// Worker threads used.
    pub threads: usize,
    /// Stray temporary files deleted.
    pub temps_removed: usize,
    /// The critical-speed searches of this session.
    pub critical: crate::execute::critical::CriticalReport,
    /// The signal number that stopped the session, if one did (the share is then incomplete).
    pub interrupted: Option<usize>,
    /// Whether the signal came during this session's audit (after every run and search).
    pub audit_stopped: bool,
    /// The share's solver audit: done in this session, or found on disk.
    pub audit: Option<crate::execute::audit::AuditEntry>,
    /// Wall time of this session's audit pass [s] (`None` when no audit ran in it; a pass that
    /// found its parts on disk is short).
    pub audit_wall_s: Option<f64>,
}

/// Builds the worker pool: `threads` threads (at most 4 per core, at least 64 allowed), or
/// inside a Slurm job the CPUs it was given (`SLURM_CPUS_PER_TASK`, which a node without CPU
/// binding does not enforce), or one per core.
pub fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool, RunnerError> {
    if threads == Some(0) {
        return Err(RunnerError::Zero { what: "--threads" });
    }
    let source_of = if threads.is_some() {
        "--threads "
    } else {
        "SLURM_CPUS_PER_TASK="
    };
    let threads = threads.or_else(slurm_cpus_per_task);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let max = (4 * cores).max(64);
    if let Some(given) = threads.filter(|&n| n > max) {
        return Err(RunnerError::TooManyThreads {
            source_of,
            given,
            max,
            cores,
        });
    }
    let mut b = rayon::ThreadPoolBuilder::new().thread_name(|i| format!("ridesweep-worker-{i}"));
    if let Some(n) = threads {
        b = b.num_threads(n);
    }
    Ok(b.build()?)
}

/// `rows` (in run order) cut into runs of consecutive run ids.
fn consecutive_runs(rows: impl IntoIterator<Item = Row>) -> Vec<Vec<Row>> {
    let mut out: Vec<Vec<Row>> = Vec::new();
    for row in rows {
        match out.last_mut() {
            Some(last) if last.last().is_some_and(|r| r.run_id + 1 == row.run_id) => last.push(row),
            _ => out.push(vec![row]),
        }
    }
    out
}

/// The CPUs of this Slurm task (`SLURM_CPUS_PER_TASK`), when set to a whole number >= 1.
fn slurm_cpus_per_task() -> Option<usize> {
    std::env::var("SLURM_CPUS_PER_TASK")
        .ok()?
        .trim()
        .parse::<usize>()
        .ok()
        .filter(|&n| n >= 1)
}

/// Runs the study's share into `opts.out_dir` (see the module documentation).
pub fn run_study(study: &Study, opts: &RunOptions) -> Result<RunReport, RunnerError> {
    run_study_holding(study, opts).map(|(report, _lock)| report)
}

/// [`run_study`], returning the share's lock still held: what follows the runs in the same
/// session (the time-series pass, [`write_sweep_series`](crate::execute::series::write_sweep_series))
/// writes under it, so that no second writer of the share, and no `--force`, starts in
/// between or alongside (the lock was released before the pass, reported by a Slurm review).
pub fn run_study_holding(
    study: &Study,
    opts: &RunOptions,
) -> Result<(RunReport, crate::dataset::lock::ShardLock), RunnerError> {
    let session_start = Instant::now();
    if opts.rows_per_part == Some(0) {
        return Err(RunnerError::Zero {
            what: "--rows-per-part",
        });
    }
    let pool = thread_pool(opts.threads)?;
    let dir = &opts.out_dir;
    let shard = opts.shard;
    // A directory of another study (or another version of this one) is refused before the
    // lock is taken: holding it while refusing would make a writer of the directory's own study,
    // started at the same moment, fail as "being written" (reported by a Slurm review). The
    // scan is read-only; the decision is made again under the lock.
    if !opts.force
        && dir.is_dir()
        && let Ok(existing) = Existing::scan(dir, opts.resume)
        && let Err(
            e @ (RunnerError::StudyChanged { .. }
            | RunnerError::OtherStudy { .. }
            | RunnerError::SolverRevision { .. }),
        ) = existing.decide(study, opts)
    {
        return Err(e);
    }
    // Before anything is removed: a second writer of this shard stops here.
    let lock = crate::dataset::lock::ShardLock::acquire(dir, shard)?;
    // One writer at a time decides what the directory holds and claims it with its manifest
    // (below): a writer of another shard waits, then finds that manifest.
    let claim = crate::dataset::lock::ClaimLock::acquire(dir)?;
    let existing = Existing::scan(dir, opts.resume)?;
    let plan = existing.decide(study, opts)?;
    if plan.deletes_others {
        crate::dataset::lock::refuse_if_another_writes(dir, shard)?;
    }

    let rows_per_part = plan.rows_per_part;
    let runs = study.run_count();
    // This share's committed parts and pieces, by first run id.
    let mut committed: BTreeMap<u64, PartFooter> = BTreeMap::new();
    for p in &plan.parts {
        check_fits(p, runs, rows_per_part)?;
        if shard.owns(p.footer.index) {
            if let Some(q) = p.footer.overlapped_in(&committed) {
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
    for (from, to) in &plan.move_aside {
        crate::dataset::output::move_damaged(from, to)?;
    }
    for tmp in &plan.remove {
        // A stray folder where a file of the program belongs (`summary/sub/`) goes with its
        // contents: `--force` deletes what is in the way, and stopping half-way through would
        // leave the old study's manifest over a summary already deleted.
        let removed = match std::fs::symlink_metadata(tmp) {
            Ok(m) if m.is_dir() => std::fs::remove_dir_all(tmp),
            _ => std::fs::remove_file(tmp),
        };
        match removed {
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
    let manifest_path = dir.join(shard.manifest_name());
    // The time-series pass of an earlier session, kept until the pass runs again; with a pass
    // to follow this sweep, recorded as begun until it ends.
    let on_disk = Manifest::load(&manifest_path)
        .ok()
        .filter(|m| m.study.hash == study.hash);
    // An audit stopped in an earlier session stays reported until an audit ends.
    let audit_begun_on_disk = on_disk.as_ref().and_then(|m| m.audit_begun);
    let series_on_disk = on_disk.and_then(|m| m.time_series);
    let series_on_disk = match &opts.series {
        Some(outputs) => Some(crate::execute::series::planned_entry(
            study,
            outputs,
            shard,
            rows_per_part,
            series_on_disk,
        )),
        None => series_on_disk,
    };
    let mut timings = plan.timings.unwrap_or_else(Timings::starting_now);
    let previous_wall_s = timings.wall_s;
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
                audit_begun: audit_begun_on_disk,
                time_series: series_on_disk,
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
    // The resolved parameters of the runs, into `runs/`: here for the blocks already complete
    // on disk that lack their part, the others as they complete (runs_table).
    crate::execute::runs_table::write_complete(
        study,
        dir,
        (0..part_count(runs, rows_per_part))
            .filter(|&p| shard.owns(p))
            .filter(|p| todo.binary_search_by_key(p, |(q, _)| *q).is_err()),
        rows_per_part,
        &pool,
    )?;
    // The long table of `export --long` beside the parts was drawn from fewer runs than the
    // sweep will hold once this session commits: removed, so that a table of part of the runs
    // does not pass for the study's (it would stay unmarked; `export` again when it ends).
    let long = dir.join(crate::dataset::LONG_FILE);
    let stale_long = !todo.is_empty() && long.is_file();
    if stale_long {
        std::fs::remove_file(&long).map_err(OutputError::fs(
            "delete the long table of an unfinished sweep",
            &long,
        ))?;
    }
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
                audit_begun: audit_begun_on_disk,
                time_series: series_on_disk,
                ..new
            } == old
        });
    if !unchanged {
        store(&committed, &mut timings)?;
    }
    drop(claim);

    let skipped: u64 = committed.values().map(|p| p.rows).sum();
    let share = share_runs(runs, rows_per_part, shard);
    let writer = SummaryWriter::new(
        dir,
        study.axes(),
        &study.axis_units(),
        stamp(study),
        rows_per_part,
    )?;
    let executor =
        Executor::new(study, pool.current_num_threads(), &opts.faults).with_stop(opts.stop.clone());
    let progress = Progress::start(opts.progress, share - skipped);
    if share == 0 && runs > 0 {
        // Shards own whole parts: a study of fewer parts than shards leaves some with nothing.
        let parts = part_count(runs, rows_per_part);
        let advice = if runs >= u64::from(shard.count) {
            format!(
                "give every shard work with --rows-per-part {} or less",
                runs / u64::from(shard.count)
            )
        } else {
            format!(
                "the study has fewer runs than the {} shards, so some always have none",
                shard.count
            )
        };
        progress.warn(&format!(
            "ridesweep: warning: shard {shard} owns no part of this study ({runs} runs in {parts} part(s) of --rows-per-part {rows_per_part}; shards own whole parts): {advice}"
        ));
    }
    for (from, to) in &plan.move_aside {
        progress.warn(&format!(
            "ridesweep: warning: {} is damaged (it cannot be decoded); moved it to {}, its runs are computed again",
            from.display(),
            to.display()
        ));
    }
    if stale_long {
        progress.println(&format!(
            "ridesweep: note: removed {}, the long table of the runs done before this session; export it again when the sweep ends",
            long.display()
        ));
    }
    if skipped > 0 || plan.temps_removed > 0 {
        let temps = match plan.temps_removed {
            0 => String::new(),
            n => format!(", removed {n} temporary files of an interrupted writer"),
        };
        progress.println(&format!(
            "ridesweep: resuming: {skipped} runs already committed{temps}"
        ));
    }

    let stopped = || crate::execute::options::stop_signal(opts.stop.as_ref());
    // Runs are handed to the pool in batches: at least a few per thread, so that a stop is seen
    // within about the time of a few runs, and as many as take about `BATCH_S` when runs are
    // fast (see `next_batch`).
    let min_batch = (pool.current_num_threads() as u64 * 4).max(1);
    let mut batch_len = min_batch;
    let commit_every = opts.commit_every;
    let mut parts_written = 0;
    let mut pieces_written = 0;
    let result = std::thread::scope(|s| -> Result<BTreeMap<u64, PartFooter>, RunnerError> {
        // A rendezvous channel: computing goes on while the writer commits.
        let (tx, rx) = sync_channel::<Commit>(0);
        let mut committed = committed;
        let mut timings = timings;
        let writer = s.spawn(move || -> Result<BTreeMap<u64, PartFooter>, RunnerError> {
            for c in rx {
                let footer = match c {
                    Commit::Piece { index, rows } => writer.write_piece(index, &rows)?.1,
                    Commit::Whole { index, rows, specs } => {
                        // The runs part first: a block committed in `summary/` has its runs
                        // part (a kill between the two leaves a runs part that is kept).
                        crate::execute::runs_table::write_block(
                            study,
                            dir,
                            index,
                            rows_per_part,
                            specs,
                        )?;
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
            // The specs of this block's runs, for its runs part when it completes.
            let mut specs: Vec<RunSpec> = Vec::new();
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
                    let end = (at + batch_len).min(range.end);
                    let started = Instant::now();
                    let batch: Vec<Result<(Row, Option<RunSpec>), Stopped>> = pool.install(|| {
                        // One run per job: a long run never holds the runs after it on
                        // its thread while the other threads wait at the batch's end.
                        (0..usize::try_from(end - at).expect("a batch fits in memory"))
                            .into_par_iter()
                            .with_max_len(1)
                            .map(|k| {
                                let done = executor.execute_keeping_spec(at + k as u64);
                                if let Ok((row, _)) = &done {
                                    progress.run_finished(row.outcome.is_failed());
                                }
                                done
                            })
                            .collect()
                    });
                    if batch.iter().any(Result::is_err) {
                        // Stopped inside the batch, whose runs under way were abandoned: the
                        // runs of this block finished so far are kept, as pieces of consecutive
                        // runs (the abandoned runs are the gaps that `--resume` computes).
                        let finished = rows
                            .into_iter()
                            .chain(batch.into_iter().filter_map(Result::ok).map(|(row, _)| row));
                        for piece in consecutive_runs(finished) {
                            pieces_written += 1;
                            let _ = tx.send(Commit::Piece { index, rows: piece });
                        }
                        break 'parts;
                    }
                    let batch = batch
                        .into_iter()
                        .map(|done| done.expect("no run was stopped"));
                    // A batch cut short by the end of a range says little about the rate.
                    if end - at == batch_len {
                        batch_len =
                            next_batch(batch_len, started.elapsed().as_secs_f64(), min_batch);
                    }
                    rows.reserve(batch.len());
                    for (row, spec) in batch {
                        rows.push(row);
                        specs.extend(spec);
                    }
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
            if tx.send(Commit::Whole { index, rows, specs }).is_err() {
                break; // the writer stopped on an error, which join reports
            }
        }
        drop(tx);
        writer.join().expect("the writer thread does not panic")
    });
    let wall = progress.finish();
    let committed = result?;
    let signalled = || Some(stopped()).filter(|&s| s != 0);
    let mut interrupted = signalled();
    let (ok, failed) = committed
        .values()
        .fold((0, 0), |(o, f), p| (o + p.ok, f + p.failed));
    // The critical-speed searches, into `critical/`, after the summary runs.
    let critical = if interrupted.is_some() {
        crate::execute::critical::CriticalReport::default()
    } else {
        crate::execute::critical::run_critical(study, dir, &pool, shard, opts.stop.as_ref())?
    };
    // A signal during the critical-speed or audit pass stops it as it stops the sweep.
    interrupted = interrupted.or_else(signalled);
    let done: u64 = committed.values().map(|p| p.rows).sum();
    let audit_runs = opts.audit.is_some() && interrupted.is_none() && done == share;
    let audit_start = std::time::Instant::now();
    let audit = match opts.audit {
        Some(n) if audit_runs => crate::execute::audit::run_audit(
            study,
            dir,
            shard,
            rows_per_part,
            n,
            &pool,
            opts.stop.as_ref(),
        )?
        .or(audit_on_disk),
        _ => audit_on_disk,
    };
    let audit_wall_s = audit_runs.then(|| audit_start.elapsed().as_secs_f64());
    interrupted = interrupted.or_else(signalled);
    let report = RunReport {
        audit_stopped: audit_runs && interrupted.is_some(),
        audit,
        audit_wall_s,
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
        runs_wall_s: wall.as_secs_f64(),
        wall_s: wall
            .as_secs_f64()
            .max(session_start.elapsed().as_secs_f64()),
        threads: pool.current_num_threads(),
        temps_removed: plan.temps_removed,
    };
    Ok((report, lock))
}

/// What the computing thread hands to the writer.
enum Commit {
    /// Finished runs of block `index`, not completing it.
    Piece { index: u64, rows: Vec<Row> },
    /// The last runs of block `index`: with its pieces on disk they make the whole part.
    /// `specs` are the specs of the block's runs computed in this session, for its runs part.
    Whole {
        index: u64,
        rows: Vec<Row>,
        specs: Vec<RunSpec>,
    },
}

/// About how long a batch of runs handed to the pool should take [s] when runs are fast: each
/// batch ends with the threads waiting for its slowest run, which costs a few per mille of
/// batches of this length at a millisecond a run, and a stop or a commit by time waits for
/// the batch under way.
const BATCH_S: f64 = 0.1;

/// Largest growth of the batch length from one batch to the next, so that runs that turn
/// slower do not make one batch much longer than [`BATCH_S`] from the rate of faster ones.
const BATCH_GROWTH: u64 = 2;

/// The length of the next batch after one of `len` runs took `secs`: as many runs as take
/// about [`BATCH_S`] at that rate, no more than [`BATCH_GROWTH`] times `len`, at least
/// `min_batch`.
fn next_batch(len: u64, secs: f64, min_batch: u64) -> u64 {
    let cap = len.saturating_mul(BATCH_GROWTH).max(min_batch);
    if secs <= 0.0 {
        return cap;
    }
    let at_rate = (len as f64 * BATCH_S / secs).min(cap as f64) as u64;
    at_rate.clamp(min_batch, cap)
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
        results_revision: Some(ridesweep_core::RESULTS_REVISION),
        data_files: study
            .data_files()
            .into_iter()
            .map(|(path, sha256)| crate::dataset::manifest::DataFile { path, sha256 })
            .collect(),
        critical_parts: crate::execute::critical::part_count(study),
        critical_cut: if study.critical_blocks().is_empty() {
            0
        } else {
            crate::dataset::critical::CRITICAL_CUT
        },
        study_dir: std::path::absolute(&study.path)
            .ok()
            .and_then(|p| p.parent().map(Path::to_owned)),
    }
}

pub(crate) fn stamp(study: &Study) -> StudyStamp {
    StudyStamp {
        name: study.name.clone(),
        hash: study.hash.clone(),
        document_json: study.document_json(),
        axis_order_json: serde_json::to_string(&study.axis_order).expect("plain data serialises"),
        runs: study.run_count(),
        text_axes: study.text_axes(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn batches_last_about_a_tenth_of_a_second_and_grow_at_most_twofold() {
        // 8 runs in 4 ms (2000 runs/s): 200 would take 0.1 s, but growth stops at 16.
        assert_eq!(next_batch(8, 0.004, 8), 16);
        // 128 runs in 32 ms (4000 runs/s): 400 take 0.1 s, within 256 only 256.
        assert_eq!(next_batch(128, 0.032, 8), 256);
        // 256 runs in 128 ms (2000 runs/s): 200.
        assert_eq!(next_batch(256, 0.128, 8), 200);
        // Slow runs (50 ms each): never below the minimum of a few per thread.
        assert_eq!(next_batch(8, 0.4, 8), 8);
        // A batch that took no measurable time grows by the factor.
        assert_eq!(next_batch(10, 0.0, 8), 20);
    }

    #[test]
    fn faults_parse() {
        let f = Faults::parse("fail:3,panic:5,delay_ms:2").unwrap();
        assert_eq!((f.fail, f.panic, f.delay_ms), (vec![3], vec![5], 2));
        assert!(Faults::parse("explode:1").is_none());
        assert!(Faults::parse("fail:x").is_none());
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
            threads: Some(2),
            rows_per_part: Some(2),
            ..RunOptions::new(dir.path().join("out"))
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

        // A run of another study into this directory, while this study's writer holds the
        // shard's lock (held here), is told that the study differs, not that the shard is being
        // written; and it never takes the lock, which would make this study's writer fail.
        let other = Study::from_json_str(
            &text.replace("\"unit\"", "\"other\""),
            Path::new("other.json"),
        )
        .unwrap();
        let held = crate::dataset::lock::ShardLock::acquire(&opts.out_dir, Shard::ALL).unwrap();
        for resume in [false, true] {
            opts.resume = resume;
            // Another name is another study, with or without --resume: "the study changed
            // ... pass --force" once sent a user to delete another study's results.
            let e = run_study(&other, &opts).unwrap_err();
            assert!(matches!(e, RunnerError::OtherStudy { .. }), "{e}");
            assert!(e.to_string().contains("another study, `unit`"), "{e}");
        }
        drop(held);
    }

    /// Three runs of 0.3 s on the published sine road, with time series of runs 0 and 2.
    fn series_study() -> (
        Study,
        crate::definition::series_selection::TimeSeriesOutputs,
    ) {
        use crate::definition::series_selection::{RunSelection, TimeSeriesOutputs};
        let text = r#"{"name": "series", "vehicle": {"preset": "gaz66"},
            "road": {"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.2},
            "speed_kmh": 60, "t_max_s": 0.3,
            "sweep": [{"grid": {"speed_kmh": [40, 60, 80]}}]}"#;
        let outputs = TimeSeriesOutputs {
            runs: RunSelection::List(vec![0, 2]),
            sample_dt_s: 0.01,
        };
        (
            Study::from_json_str(text, Path::new("series.json")).unwrap(),
            outputs,
        )
    }

    /// A sweep killed after its summary and before its time-series pass ended left a manifest
    /// that `status` called complete, with no time series: the pass that follows is recorded as
    /// begun from the sweep's manifest on, and marked ended by the pass.
    #[test]
    fn a_time_series_pass_to_follow_is_recorded_until_it_ends() {
        let (study, outputs) = series_study();
        let dir = tempfile::tempdir().unwrap();
        let opts = RunOptions {
            threads: Some(2),
            rows_per_part: Some(2),
            series: Some(outputs.clone()),
            ..RunOptions::new(dir.path().join("out"))
        };
        let (r, held) = run_study_holding(&study, &opts).unwrap();
        let st = crate::dataset::manifest::dir_status(&opts.out_dir)
            .unwrap()
            .unwrap();
        assert_eq!((st.missing, st.series_incomplete.len()), (0, 1));
        assert_eq!(st.series_incomplete[0].1, 2);
        // Until the pass has ended the share stays locked: a second writer of it, or a
        // `--force`, is refused (the lock was released before the pass).
        for force in [false, true] {
            let again = RunOptions {
                resume: !force,
                force,
                ..opts.clone()
            };
            let e = run_study(&study, &again).unwrap_err().to_string();
            assert!(e.contains("is being written by another process"), "{e}");
        }
        let pool = thread_pool(Some(2)).unwrap();
        let rows_per_part = Manifest::load(&r.manifest_path).unwrap().rows_per_part;
        crate::execute::series::write_sweep_series(
            &study,
            &outputs,
            &opts.out_dir,
            &held,
            rows_per_part,
            &pool,
            None,
        )
        .unwrap();
        drop(held);
        let st = crate::dataset::manifest::dir_status(&opts.out_dir)
            .unwrap()
            .unwrap();
        assert!(st.series_incomplete.is_empty());
        // A resume that changes nothing keeps the ended pass.
        let opts = RunOptions {
            resume: true,
            ..opts
        };
        run_study(&study, &opts).unwrap();
        let st = crate::dataset::manifest::dir_status(&opts.out_dir)
            .unwrap()
            .unwrap();
        assert!(st.series_incomplete.is_empty());
    }

    /// A share that selects no time-series run (run 1 is shard 1/2's only run) ended its pass
    /// with nothing to write; `status` said it never ended, and `--resume` did not change that.
    #[test]
    fn a_time_series_pass_with_no_run_in_the_share_ends() {
        let (study, outputs) = series_study();
        let dir = tempfile::tempdir().unwrap();
        let pool = thread_pool(Some(2)).unwrap();
        for shard in ["0/2", "1/2"] {
            let shard: Shard = shard.parse().unwrap();
            let opts = RunOptions {
                threads: Some(2),
                rows_per_part: Some(1),
                series: Some(outputs.clone()),
                shard,
                ..RunOptions::new(dir.path().join("out"))
            };
            let (_, held) = run_study_holding(&study, &opts).unwrap();
            crate::execute::series::write_sweep_series(
                &study,
                &outputs,
                &opts.out_dir,
                &held,
                1,
                &pool,
                None,
            )
            .unwrap();
        }
        let st = crate::dataset::manifest::dir_status(&dir.path().join("out"))
            .unwrap()
            .unwrap();
        assert_eq!(st.missing, 0);
        assert!(
            st.series_incomplete.is_empty(),
            "{:?}",
            st.series_incomplete
        );
    }
}

//! What an output directory already holds, and what a sweep does about it: the committed
//! parts and pieces of this study (all shards), stray temporary files, manifests, and the
//! resume / force / conflict rules of [`crate::execute::runner`] (see its module doc).

use std::path::{Path, PathBuf};

use crate::Study;
use crate::dataset::manifest::{Manifest, Timings, document_changes, list_manifests, part_range};
use crate::dataset::output::{
    FoundPart, ListedPart, OutputError, default_rows_per_part, list_summary, read_listed_part,
};

use crate::execute::options::{RunOptions, RunnerError};

/// Checks that a part of this study on disk has the layout the runner would write.
pub(crate) fn check_fits(p: &FoundPart, runs: u64, rows_per_part: u64) -> Result<(), RunnerError> {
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
pub(crate) struct Existing {
    dir: PathBuf,
    manifests: Vec<(PathBuf, Manifest)>,
    bad_manifests: Vec<(PathBuf, OutputError)>,
    parts: Vec<FoundPart>,
    bad_parts: Vec<(u64, PathBuf, OutputError)>,
    /// Parts whose bytes cannot be decoded (truncated, or a damaged page).
    damaged: Vec<(u64, PathBuf, OutputError)>,
    part_temps: Vec<(u64, PathBuf)>,
    /// Pieces whose runs are in a whole part (a kill during compaction).
    shadowed: Vec<(u64, PathBuf)>,
    manifest_temps: Vec<PathBuf>,
}

/// The outcome of [`Existing::decide`].
#[derive(Debug)]
pub(crate) struct Plan {
    pub(crate) rows_per_part: u64,
    /// Committed parts of this study (all shards).
    pub(crate) parts: Vec<FoundPart>,
    /// Files to delete before starting.
    pub(crate) remove: Vec<PathBuf>,
    /// Directories to delete before starting (`--force`).
    pub(crate) remove_dirs: Vec<PathBuf>,
    /// Lock files of other shards to delete if no process holds them (`--force`).
    pub(crate) locks: Vec<PathBuf>,
    pub(crate) temps_removed: usize,
    /// Damaged parts of this share to move into `DIR/damaged/` (`--resume`), with where to;
    /// their runs are computed again.
    pub(crate) move_aside: Vec<(PathBuf, PathBuf)>,
    /// Timings carried over from this share's manifest.
    pub(crate) timings: Option<Timings>,
    pub(crate) resumed_manifest: bool,
    /// `--force` deletes files that other shards or another study may be writing (whole
    /// folders, another study's results, unreadable or damaged files of any share): refused
    /// while another process holds a lock in the directory.
    pub(crate) deletes_others: bool,
}

impl Existing {
    /// Reads what `dir` holds: every manifest, and every part's footer; with `decode` (for
    /// `--resume`, which keeps the parts) also every part's rows, so that a damaged page is
    /// found before the part is trusted.
    pub(crate) fn scan(dir: &Path, decode: bool) -> Result<Self, RunnerError> {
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
        let mut damaged = Vec::new();
        for (index, path) in listing.parts {
            match read_listed_part(index, &path, decode)? {
                None => {}
                Some(ListedPart::Part(p)) => parts.push(p),
                Some(ListedPart::Damaged(e)) => damaged.push((index, path, e)),
                Some(ListedPart::NotOurs(e)) => bad_parts.push((index, path, e)),
            }
        }
        for path in listing.strays {
            let e = crate::dataset::output::SummaryListing::stray_error(&path);
            bad_parts.push((u64::MAX, path, e));
        }
        Ok(Self {
            dir: dir.to_owned(),
            manifests,
            bad_manifests,
            parts,
            bad_parts,
            damaged,
            part_temps: listing.temps,
            shadowed: listing.shadowed,
            manifest_temps,
        })
    }

    /// Applies the rules of `--resume` and `--force` (see `ridesweep run --help`).
    pub(crate) fn decide(self, study: &Study, opts: &RunOptions) -> Result<Plan, RunnerError> {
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
                    Some(&m.study),
                )
            })
            .or_else(|| {
                self.parts.iter().find(|p| &p.study_hash != hash).map(|p| {
                    // Listed parts carry no document: read this one's.
                    let document = crate::dataset::output::read_part(&p.path)
                        .ok()
                        .and_then(|p| p.study_document);
                    (
                        doc_name(document.as_ref()),
                        document,
                        p.axis_order.clone(),
                        None,
                    )
                })
            });
        let unreadable = self.bad_manifests.len() + self.bad_parts.len();
        let mut deletes_others = opts.force
            && !opts.resume
            && (other_doc.is_some()
                || unreadable > 0
                || self
                    .damaged
                    .iter()
                    .any(|(index, _, _)| !(shard.is_all() || shard.owns(*index))));
        if other_doc.is_some() || unreadable > 0 {
            let changes = match &other_doc {
                Some((_, Some(doc), order, entry)) => describe_changes(doc, order, *entry, study),
                Some((_, None, _, _)) => "its study document is not recorded".to_owned(),
                None => format!("{unreadable} unreadable result files"),
            };
            let same_study = matches!(&other_doc, Some((_, Some(doc), order, _))
                if crate::definition::order::order_changes(order, &study.axis_order).is_empty()
                    && document_changes(doc, &study.document).is_empty());
            let data_changed = other_doc
                .as_ref()
                .and_then(|(_, _, _, entry)| *entry)
                .is_some_and(|e| !data_changes(e, study).is_empty());
            if opts.resume && !opts.force && same_study && !data_changed {
                return Err(RunnerError::SolverRevision { dir });
            }
            if opts.resume && !opts.force {
                if other_doc.is_none() {
                    let first = self.bad_manifests.into_iter().map(|(_, e)| e);
                    let err = first
                        .chain(self.bad_parts.into_iter().map(|(_, _, e)| e))
                        .next();
                    return Err(err.expect("something is unreadable").into());
                }
                // Another name is another study, not an edit of this one: its results are not
                // this study's to resume (or to delete with --force), so say so first.
                let renamed = other_doc
                    .as_ref()
                    .is_some_and(|(name, _, _, _)| name != &study.name);
                if !renamed {
                    return Err(RunnerError::StudyChanged { dir, changes });
                }
            }
            if !opts.force {
                let other = match &other_doc {
                    Some((name, _, _, _)) if name == &study.name => {
                        "an earlier version of this study".to_owned()
                    }
                    Some((name, _, _, _)) => format!("another study, `{name}`"),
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
        // Damaged parts: --resume moves this share's aside and computes their runs again;
        // another share's are left to that share; --force deletes them with the rest.
        let mut move_aside = Vec::new();
        for (index, path, e) in self.damaged {
            if opts.force && !opts.resume {
                remove.push(path);
            } else if !opts.resume {
                return Err(e.into());
            } else if mine(index) {
                let name = path.file_name().unwrap_or_default().to_string_lossy();
                let to = crate::dataset::output::damaged_destination(&dir, &name);
                move_aside.push((path, to));
            }
        }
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
            (None, r) => r.unwrap_or_else(|| {
                let stamp = crate::runner::stamp(study);
                let per_part = crate::dataset::output::study_bytes_per_part(
                    stamp.document_json.len() as u64,
                    stamp.axis_order_json.len() as u64,
                );
                default_rows_per_part(study.run_count(), per_part)
            }),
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
            deletes_others |= wipe;
            let dirs: &[&str] = if wipe { GENERATED_DIRS } else { DRAWN_DIRS };
            remove_dirs.extend(dirs.iter().map(|d| dir.join(d)));
            // The long table of `export --long` is drawn from the whole dataset too.
            let long = dir.join(crate::dataset::LONG_FILE);
            if long.is_file() {
                remove.push(long);
            }
            if wipe {
                remove.extend(self.manifest_temps.iter().cloned());
                let own_lock = crate::dataset::lock::lock_name(shard);
                locks.extend(list_names(&dir)?.into_iter().filter_map(|name| {
                    (crate::dataset::lock::is_lock_name(&name) && name != own_lock)
                        .then(|| dir.join(name))
                }));
            } else {
                for sub in [
                    crate::dataset::critical::CRITICAL_DIR,
                    crate::execute::audit::AUDIT_DIR,
                    crate::dataset::runs::RUNS_DIR,
                ] {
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
            move_aside,
            timings: carried,
            resumed_manifest,
            deletes_others,
        })
    }
}

pub use crate::dataset::GENERATED_DIRS;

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
        Err(source) => Err(OutputError::fs("list the directory", dir)(source)),
    }
}

fn doc_name(doc: Option<&serde_json::Value>) -> String {
    doc.and_then(|d| d.get("name"))
        .and_then(|n| n.as_str())
        .unwrap_or("unnamed")
        .to_owned()
}

/// The measured-road files whose bytes differ from those the results in `old` were computed
/// from, as changes to report (empty when they are the same, or not recorded).
fn data_changes(old: &crate::dataset::manifest::StudyEntry, new: &Study) -> Vec<String> {
    if old.results_revision.is_none() {
        return Vec::new();
    }
    let now = new.data_files();
    let mut changes: Vec<String> = now
        .iter()
        .filter(|(path, sha)| {
            !old.data_files
                .iter()
                .any(|d| d.path == *path && d.sha256 == *sha)
        })
        .map(|(path, _)| {
            format!(
                "the bytes of the road file {} differ from those the results were computed from",
                path.display()
            )
        })
        .collect();
    changes.extend(
        old.data_files
            .iter()
            .filter(|d| !now.iter().any(|(path, _)| *path == d.path))
            .map(|d| format!("the road file {} is no longer read", d.path.display())),
    );
    changes
}

fn describe_changes(
    old: &serde_json::Value,
    old_order: &[crate::definition::order::SectionOrder],
    entry: Option<&crate::dataset::manifest::StudyEntry>,
    new: &Study,
) -> String {
    let mut changes = crate::definition::order::order_changes(old_order, &new.axis_order);
    changes.extend(document_changes(old, &new.document));
    if let Some(e) = entry {
        changes.extend(data_changes(e, new));
    }
    let revision = entry.and_then(|e| e.results_revision);
    match changes.len() {
        0 if revision.is_none() => format!(
            "the study file is the same, but its results there come from another revision of \
             the solver (this build computes results revision {}, which gives other numbers), \
             or a measured-road file it reads changed since",
            ridesweep_core::RESULTS_REVISION
        ),
        0 => format!(
            "the study is the same, but its results there come from another revision of the \
             solver (results revision {}; this build computes revision {}, which gives other \
             numbers)",
            revision.unwrap_or_default(),
            ridesweep_core::RESULTS_REVISION
        ),
        n if n <= 6 => changes.join(", "),
        n => format!("{}, and {} more", changes[..6].join(", "), n - 6),
    }
}

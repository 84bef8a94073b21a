//! The solver audit (`ridesweep run STUDY --audit N`, `ridesweep check STUDY --audit N`): a
//! seeded choice of runs re-run at a tight solver setting, and the worst `T_LC` difference.
//!
//! **Choice:** among the runs of the share with status `ok`, the `ceil(N / 2)` runs with the
//! most contact events (`solver_events`, ties by lower `run_id`) and then `N - ceil(N / 2)`
//! runs drawn uniformly without replacement from the others by a ChaCha8 generator seeded from
//! the study hash. The choice depends only on the summary, so it is deterministic.
//!
//! **Tight setting:** step `min(0.5 ms, step_s / 2)`, `max(8, nodes)` nodes and 4 times the
//! run's `points_per_wavelength` ([`tight`]); everything else of the run is unchanged.
//!
//! **Table:** `DIR/audit/part-NNNNN.parquet` holds the audited runs of summary block `NNNNN`
//! at the tight setting, with the summary's schema and metadata (written by
//! [`SummaryWriter`]) and, instead of a part footer, the key `ridesweep.audit` ([`AuditFooter`]).
//! A block's audit part is kept on `--resume` when it holds exactly the runs chosen now;
//! with shards each shard audits its own share. The manifest's `audit` entry
//! ([`AuditEntry`]) combines the footers of the share's audit parts.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use arrow_array::{Array, Float64Array, StringArray, UInt64Array};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use rand::SeedableRng;
use rayon::prelude::*;
use ridesweep_core::{RunResult, Value};
use serde::{Deserialize, Serialize};

pub use crate::dataset::manifest::AuditEntry;
use crate::manifest::Manifest;
use crate::output::{KEY_STUDY_HASH, Outcome, OutputError, Row, SummaryWriter, part_file_name};
use crate::runner::{Executor, Faults, RunnerError};
use crate::shard::Shard;
use crate::{RunSpec, Study};

/// The audit's directory in an output directory.
pub const AUDIT_DIR: &str = "audit";

/// Metadata key of an audit part's self-description ([`AuditFooter`], JSON).
pub const KEY_AUDIT: &str = "ridesweep.audit";

/// Step of the tight setting [s] (or half the run's step when that is smaller).
pub const TIGHT_STEP_S: f64 = 0.0005;

/// Interpolation nodes of the tight setting (or the run's when more).
pub const TIGHT_NODES: usize = 8;

/// The tight setting's points per wavelength, as a multiple of the run's.
pub const TIGHT_POINTS_FACTOR: f64 = 4.0;

/// What an audit part records about itself (key [`KEY_AUDIT`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AuditFooter {
    /// The summary block whose runs it audits.
    pub index: u64,
    /// The `N` of `--audit N` the choice was made for.
    pub requested: u64,
    /// The audited runs of the block, in order.
    pub run_ids: Vec<u64>,
    /// Worst `T_LC` difference over them [s].
    pub worst_t_lc_error_s: Option<f64>,
    /// The run with it.
    pub worst_run_id: Option<u64>,
}

/// The run at the tight setting (see the module documentation).
pub fn tight(spec: &RunSpec) -> RunSpec {
    let mut t = spec.clone();
    t.step_s = TIGHT_STEP_S.min(spec.step_s / 2.0);
    t.nodes = TIGHT_NODES.max(spec.nodes);
    t.points_per_wavelength = spec.points_per_wavelength * TIGHT_POINTS_FACTOR;
    t
}

/// The seed of the choice: the first 16 hex digits of the study hash.
fn seed(study: &Study) -> u64 {
    u64::from_str_radix(study.hash.get(..16).unwrap_or("0"), 16).unwrap_or(0)
}

/// Chooses `n` of `candidates` (`(run_id, contact events)`): the `ceil(n / 2)` with the most
/// events, then a seeded uniform draw of the others; returns sorted run ids.
pub fn choose(candidates: &[(u64, u64)], n: usize, seed: u64) -> Vec<u64> {
    let mut by_events = candidates.to_vec();
    by_events.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    let n = n.min(by_events.len());
    let top = n.div_ceil(2);
    let mut ids: Vec<u64> = by_events[..top].iter().map(|c| c.0).collect();
    let mut rest: Vec<u64> = by_events[top..].iter().map(|c| c.0).collect();
    rest.sort_unstable();
    // A partial Fisher-Yates shuffle: the first `n - top` of `rest` become a uniform draw.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    for i in 0..n - top {
        let j = rand::Rng::random_range(&mut rng, i..rest.len());
        rest.swap(i, j);
        ids.push(rest[i]);
    }
    ids.sort_unstable();
    ids
}

/// Column indices of `t_lc_1_s .. t_lc_4_s` and `solver_events` in a run's values.
fn columns() -> ([usize; 4], usize) {
    let cols = RunResult::columns();
    let at = |name: &str| {
        cols.iter()
            .position(|c| c.name == name)
            .expect("the summary has the column")
    };
    (
        [
            at("t_lc_1_s"),
            at("t_lc_2_s"),
            at("t_lc_3_s"),
            at("t_lc_4_s"),
        ],
        at("solver_events"),
    )
}

/// `T_LC` of the four wheels and the contact events of a successful run.
fn t_lc_and_events(values: &[Value]) -> Option<([f64; 4], u64)> {
    let (t, e) = columns();
    let f = |i: usize| match values.get(i) {
        Some(Value::F64(Some(x))) => Some(*x),
        _ => None,
    };
    let events = match values.get(e) {
        Some(Value::U64(v)) => *v,
        Some(Value::U32(v)) => u64::from(*v),
        _ => return None,
    };
    Some(([f(t[0])?, f(t[1])?, f(t[2])?, f(t[3])?], events))
}

/// Worst `|a_j - b_j|` over the four wheels.
fn t_lc_error(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// The worst of `(run_id, error)` pairs: largest error, then lowest run id.
fn worst(errors: impl IntoIterator<Item = (u64, f64)>) -> Option<(u64, f64)> {
    errors.into_iter().fold(None, |w, (id, e)| match w {
        Some((wid, we)) if we > e || (we == e && wid < id) => Some((wid, we)),
        _ => Some((id, e)),
    })
}

/// One summary row as the audit needs it.
struct SummaryRun {
    events: u64,
    t_lc_s: [f64; 4],
}

/// The successful runs of `shard`'s share in the summary of `dir`, by run id.
fn read_share(
    dir: &Path,
    shard: Shard,
    rows_per_part: u64,
) -> Result<BTreeMap<u64, SummaryRun>, OutputError> {
    let mut out = BTreeMap::new();
    let summary = dir.join(crate::output::SUMMARY_DIR);
    for batch in crate::dataset::manifest::read_dataset(dir)? {
        let col = |name: &str| {
            batch
                .column_by_name(name)
                .ok_or_else(|| OutputError::NotAPart {
                    path: summary.clone(),
                    reason: format!("no `{name}` column"),
                })
        };
        let bad = |name: &str| OutputError::NotAPart {
            path: summary.clone(),
            reason: format!("the `{name}` column has an unexpected type"),
        };
        let ids = col("run_id")?;
        let ids = ids
            .as_any()
            .downcast_ref::<UInt64Array>()
            .ok_or_else(|| bad("run_id"))?;
        let status = col("status")?;
        let status = status
            .as_any()
            .downcast_ref::<StringArray>()
            .ok_or_else(|| bad("status"))?;
        let events = col("solver_events")?;
        let events = events
            .as_any()
            .downcast_ref::<UInt64Array>()
            .ok_or_else(|| bad("solver_events"))?;
        let mut t = Vec::new();
        for j in 1..=4 {
            let name = format!("t_lc_{j}_s");
            let c = col(&name)?;
            t.push(
                c.as_any()
                    .downcast_ref::<Float64Array>()
                    .ok_or_else(|| bad(&name))?
                    .clone(),
            );
        }
        for i in 0..batch.num_rows() {
            let id = ids.value(i);
            if !shard.owns(id / rows_per_part)
                || status.value(i) != "ok"
                || events.is_null(i)
                || t.iter().any(|c| c.is_null(i))
            {
                continue;
            }
            let t_lc_s = [t[0].value(i), t[1].value(i), t[2].value(i), t[3].value(i)];
            out.insert(
                id,
                SummaryRun {
                    events: events.value(i),
                    t_lc_s,
                },
            );
        }
    }
    Ok(out)
}

/// Reads an audit part's study hash and footer (`None` when it is not an audit part).
fn read_footer(path: &Path) -> Result<Option<(String, AuditFooter)>, OutputError> {
    let file = crate::dataset::output::open_regular(path)
        .map_err(OutputError::fs("open the audit part", path))?;
    let Ok(builder) = ParquetRecordBatchReaderBuilder::try_new(file) else {
        return Ok(None);
    };
    let kv = builder.metadata().file_metadata().key_value_metadata();
    let get = |key: &str| {
        kv.and_then(|kv| kv.iter().find(|e| e.key == key))
            .and_then(|e| e.value.clone())
    };
    let footer = get(KEY_AUDIT).and_then(|s| serde_json::from_str(&s).ok());
    Ok(get(KEY_STUDY_HASH).zip(footer))
}

/// The audit parts of every share in `dir` whose footer cannot be decoded (a truncated or
/// emptied file), for `status`: `--resume --audit N` of their share writes them again.
pub fn undecodable_parts(dir: &Path) -> Result<Vec<PathBuf>, OutputError> {
    let mut out = Vec::new();
    for (_, path) in list_parts(dir, Shard::ALL)? {
        let file = crate::dataset::output::open_regular(&path)
            .map_err(OutputError::fs("open the audit part", &path))?;
        if ParquetRecordBatchReaderBuilder::try_new(file).is_err() {
            out.push(path);
        }
    }
    Ok(out)
}

/// The audit parts of `shard`'s share in `dir` (block index, path), whatever their study.
fn list_parts(dir: &Path, shard: Shard) -> Result<Vec<(u64, PathBuf)>, OutputError> {
    let audit = dir.join(AUDIT_DIR);
    let entries = match std::fs::read_dir(&audit) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(source) => {
            return Err(OutputError::fs("list the audit directory", audit)(source));
        }
    };
    let mut out = Vec::new();
    for e in entries {
        let e = e.map_err(OutputError::fs("list the audit directory", &audit))?;
        let name = e.file_name().to_string_lossy().into_owned();
        if let Some(i) = crate::output::parse_part_name(&name)
            && shard.owns(i)
        {
            out.push((i, e.path()));
        }
    }
    out.sort();
    Ok(out)
}

/// The manifest entry of the audit parts of `shard`'s share of study `hash` on disk (`None`
/// when there are none).
pub fn entry_on_disk(
    dir: &Path,
    shard: Shard,
    hash: &str,
) -> Result<Option<AuditEntry>, OutputError> {
    let mut footers = Vec::new();
    for (_, path) in list_parts(dir, shard)? {
        if let Some((h, f)) = read_footer(&path)?
            && h == hash
        {
            footers.push(f);
        }
    }
    Ok(combine(&footers))
}

fn combine(footers: &[AuditFooter]) -> Option<AuditEntry> {
    if footers.is_empty() {
        return None;
    }
    let w = worst(
        footers
            .iter()
            .filter_map(|f| f.worst_run_id.zip(f.worst_t_lc_error_s)),
    );
    Some(AuditEntry {
        runs: footers.iter().map(|f| f.run_ids.len() as u64).sum(),
        worst_t_lc_error_s: w.map(|w| w.1),
        worst_run_id: w.map(|w| w.0),
    })
}

/// Audits `n` runs of `shard`'s finished share in `dir` (see the module documentation): keeps
/// the audit parts that hold the runs chosen now, writes the others, deletes the share's stale
/// ones, and records the result in the share's manifest (rewritten only when it changes).
///
/// When the stop flag `stop` is set (SIGINT/SIGTERM), the part under way is dropped and `None`
/// is returned without touching the manifest: `--resume` audits again.
pub fn run_audit(
    study: &Study,
    dir: &Path,
    shard: Shard,
    rows_per_part: u64,
    n: u64,
    pool: &rayon::ThreadPool,
    stop: Option<&std::sync::Arc<std::sync::atomic::AtomicUsize>>,
) -> Result<Option<AuditEntry>, RunnerError> {
    use crate::execute::options::stop_signal;
    let share = read_share(dir, shard, rows_per_part)?;
    let candidates: Vec<(u64, u64)> = share.iter().map(|(&id, r)| (id, r.events)).collect();
    let chosen = choose(&candidates, n as usize, seed(study));
    let mut blocks: BTreeMap<u64, Vec<u64>> = BTreeMap::new();
    for id in chosen {
        blocks.entry(id / rows_per_part).or_default().push(id);
    }
    let mut footers: Vec<AuditFooter> = Vec::new();
    for (index, path) in list_parts(dir, shard)? {
        let keep = match (read_footer(&path)?, blocks.get(&index)) {
            (Some((hash, f)), Some(ids)) => {
                hash == study.hash && f.index == index && f.requested == n && f.run_ids == *ids
            }
            _ => false,
        };
        if keep {
            let f = read_footer(&path)?.expect("read above").1;
            blocks.remove(&index);
            footers.push(f);
        } else {
            std::fs::remove_file(&path)
                .map_err(OutputError::fs("delete the stale audit part", &path))?;
        }
    }
    let writer = SummaryWriter::new_in(
        dir,
        AUDIT_DIR,
        study.axes(),
        &study.axis_units(),
        crate::runner::stamp(study),
        rows_per_part,
    )?;
    // The manifest says the audit began, and below that it ended: a stop in between leaves
    // `audit_begun` for `status` to report (an audit that writes nothing rewrites nothing).
    let manifest_path = dir.join(shard.manifest_name());
    if !blocks.is_empty() {
        let mut m = Manifest::load(&manifest_path)?;
        if m.audit_begun != Some(n) {
            m.audit_begun = Some(n);
            m.store(dir)?;
        }
    }
    let faults = Faults::default();
    // The runs under way are abandoned between two solver steps once the flag is raised.
    let exec = Executor::new(study, pool.current_num_threads(), &faults).with_stop(stop.cloned());
    for (index, ids) in blocks {
        let rows: Option<Vec<Row>> = pool.install(|| {
            ids.par_iter()
                .map(|&id| {
                    if stop_signal(stop) != 0 {
                        return None;
                    }
                    Some(match study.run(id) {
                        Ok(spec) => Row {
                            run_id: id,
                            outcome: exec.outcome(&tight(&spec)).ok()?,
                            axis_values: spec.axis_values,
                            axis_texts: spec.axis_texts,
                        },
                        Err(e) => Row {
                            run_id: id,
                            axis_values: vec![None; study.axes().len()],
                            axis_texts: Vec::new(),
                            outcome: Outcome::Failed(format!("could not expand the run: {e}")),
                        },
                    })
                })
                .collect()
        });
        // A signal during the part: its runs are audited again by `--resume`.
        let Some(rows) = rows.filter(|_| stop_signal(stop) == 0) else {
            return Ok(None);
        };
        let w = worst(rows.iter().filter_map(|r| match &r.outcome {
            Outcome::Ok(v) => {
                let (t, _) = t_lc_and_events(v)?;
                Some((r.run_id, t_lc_error(&share.get(&r.run_id)?.t_lc_s, &t)))
            }
            Outcome::Failed(_) => None,
        }));
        let footer = AuditFooter {
            index,
            requested: n,
            run_ids: ids,
            worst_t_lc_error_s: w.map(|w| w.1),
            worst_run_id: w.map(|w| w.0),
        };
        let meta = (
            KEY_AUDIT,
            serde_json::to_string(&footer).expect("plain data serialises"),
        );
        writer.write_rows(&part_file_name(index), meta, &rows)?;
        footers.push(footer);
    }
    let entry = combine(&footers).unwrap_or(AuditEntry {
        runs: 0,
        worst_t_lc_error_s: None,
        worst_run_id: None,
    });
    let mut m = Manifest::load(&manifest_path)?;
    if m.audit.as_ref() != Some(&entry) || m.audit_begun.is_some() {
        m.audit = Some(entry.clone());
        m.audit_begun = None;
        m.store(dir)?;
    }
    Ok(Some(entry))
}

/// `T_LC` of the four wheels [s] and the contact events of a run.
type Wheels = ([f64; 4], u64);

/// What `check --audit N` found.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckAudit {
    /// Runs audited (chosen among the sampled runs that succeeded at their own setting).
    pub runs: usize,
    /// Audited runs that failed at the tight setting.
    pub failed: usize,
    /// The worst `T_LC` difference [s] and its run.
    pub worst: Option<(u64, f64)>,
}

/// `check --audit N`: samples `min(4 N, runs)` runs evenly over the study with a seeded
/// offset, simulates them at their own setting, chooses `N` of them like [`run_audit`] and
/// simulates those at the tight setting; writes nothing.
pub fn check_audit(study: &Study, pool: &rayon::ThreadPool, n: usize) -> CheckAudit {
    use rand::Rng;
    let total = study.run_count();
    let pool_n = (4 * n as u64).min(total);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed(study));
    let offset = rng.random_range(0..total.max(1));
    let mut ids: Vec<u64> = (0..pool_n)
        .map(|i| (offset + (i as u128 * total as u128 / pool_n as u128) as u64) % total)
        .collect();
    ids.sort_unstable();
    ids.dedup();
    let faults = Faults::default();
    let exec = Executor::new(study, pool.current_num_threads(), &faults);
    let simulate = |id: u64, tighten: bool| -> Option<([f64; 4], u64)> {
        let spec = study.run(id).ok()?;
        let spec = if tighten { tight(&spec) } else { spec };
        match exec.simulate(&spec) {
            Outcome::Ok(v) => t_lc_and_events(&v),
            Outcome::Failed(_) => None,
        }
    };
    let default: Vec<(u64, Option<Wheels>)> = pool.install(|| {
        ids.par_iter()
            .map(|&id| (id, simulate(id, false)))
            .collect()
    });
    let ok: BTreeMap<u64, ([f64; 4], u64)> = default
        .iter()
        .filter_map(|(id, r)| r.map(|r| (*id, r)))
        .collect();
    let candidates: Vec<(u64, u64)> = ok.iter().map(|(&id, r)| (id, r.1)).collect();
    let chosen = choose(&candidates, n, seed(study));
    let tightened: Vec<(u64, Option<f64>)> = pool.install(|| {
        chosen
            .par_iter()
            .map(|&id| (id, simulate(id, true).map(|t| t_lc_error(&ok[&id].0, &t.0))))
            .collect()
    });
    CheckAudit {
        runs: chosen.len(),
        failed: tightened.iter().filter(|t| t.1.is_none()).count(),
        worst: worst(tightened.iter().filter_map(|(id, e)| e.map(|e| (*id, e)))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_choice_holds_the_most_events_and_is_seeded() {
        let c: Vec<(u64, u64)> = (0..20).map(|i| (i, (i * 7) % 11)).collect();
        // Events 10 at run 3 and 14, 9 at run 6 and 17.
        let a = choose(&c, 5, 42);
        assert_eq!(a.len(), 5);
        for id in [3, 14, 6] {
            assert!(a.contains(&id), "{a:?}");
        }
        assert_eq!(a, choose(&c, 5, 42));
        let draws: std::collections::BTreeSet<Vec<u64>> =
            (0..20).map(|s| choose(&c, 5, s)).collect();
        assert!(draws.len() > 1, "the seed matters");
        assert_eq!(choose(&c, 50, 1), (0..20).collect::<Vec<_>>());
        assert_eq!(choose(&c, 1, 1), vec![3]);
    }

    #[test]
    fn the_tight_setting_is_tighter_in_every_respect() {
        let text = r#"{"name": "unit", "vehicle": {"preset": "gaz66"},
            "road": {"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0},
            "speed_kmh": 60, "t_max_s": 0.5}"#;
        let study = Study::from_json_str(text, Path::new("unit.json")).unwrap();
        let spec = study.run(0).unwrap();
        let t = tight(&spec);
        assert_eq!((t.step_s, t.nodes), (0.0005, 8));
        assert_eq!(t.points_per_wavelength, 4.0 * spec.points_per_wavelength);
        let mut fine = spec.clone();
        fine.step_s = 0.0002;
        fine.nodes = 10;
        assert_eq!((tight(&fine).step_s, tight(&fine).nodes), (0.0001, 10));
    }

    #[test]
    fn the_worst_is_the_largest_then_the_first() {
        assert_eq!(
            worst([(5, 1.0), (2, 3.0), (1, 3.0), (9, 0.5)]),
            Some((1, 3.0))
        );
        assert_eq!(worst(std::iter::empty()), None);
        assert_eq!(
            t_lc_error(&[1.0, 2.0, 3.0, 4.0], &[1.5, 2.0, 1.0, 4.0]),
            2.0
        );
    }
}

//! Text tables of the command line: `list`, `modes`, `compare` and `status`.

use std::io::Write;
use std::path::Path;

use crate::exit::Result;
use arrow_array::Array;
use arrow_array::cast::AsArray;
use arrow_array::types::{Float64Type, UInt64Type};
use ridesweep_core::Vehicle;
use ridesweep_core::model::COORDINATES;
use ridesweep_core::modes::mode_name;
use ridesweep_core::published::{SINE_SPEEDS_KMH, SINE_TOLERANCE_S, sine_t_lc_s};
use ridesweep_study::Study;
use ridesweep_study::manifest::dir_status;
use ridesweep_study::manifest::read_dataset;

use crate::{Exit, UsageError};

/// Prints lines to stdout; a closed pipe (`| head`) ends the output quietly.
pub fn print_lines(lines: impl IntoIterator<Item = String>) -> Result<Exit> {
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    for line in lines {
        writeln!(out, "{line}")?;
    }
    out.flush()?;
    Ok(Exit::Ok)
}

/// A number for people: at most 10 significant digits, exact when it has fewer.
pub fn num(x: f64) -> String {
    let exact = format!("{x}");
    if exact.len() <= 12 || !x.is_finite() {
        return exact;
    }
    let mag = x.abs().log10().floor() as i32;
    if (-4..10).contains(&mag) {
        let s = format!("{:.*}", (9 - mag).max(0) as usize, x);
        let s = if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.')
        } else {
            &s
        };
        s.to_owned()
    } else {
        format!("{x:.9e}")
    }
}

fn cell(v: Option<f64>) -> String {
    v.map_or_else(|| "-".to_owned(), num)
}

/// `ridesweep list`: run ids and axis values, `limit` runs at most (0: all).
pub fn list(study: &Study, limit: u64) -> Result<Exit> {
    let n = if limit == 0 {
        study.run_count()
    } else {
        limit.min(study.run_count())
    };
    let id_width = study
        .run_count()
        .saturating_sub(1)
        .to_string()
        .len()
        .max("run_id".len());
    let widths: Vec<usize> = study.axes().iter().map(|a| a.len().max(12)).collect();
    let mut header = format!("{:>id_width$}", "run_id");
    for (a, w) in study.axes().iter().zip(&widths) {
        header.push_str(&format!("  {a:>w$}"));
    }
    let rows = (0..n).map(|id| -> Result<String> {
        let spec = study.run(id)?;
        let mut line = format!("{id:>id_width$}");
        for (k, (v, w)) in spec.axis_values.iter().zip(&widths).enumerate() {
            let text = spec.axis_texts.get(k).copied().flatten();
            let value = text.map_or_else(|| cell(*v), str::to_owned);
            line.push_str(&format!("  {value:>w$}"));
        }
        Ok(line)
    });
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    writeln!(out, "{header}")?;
    for row in rows {
        writeln!(out, "{}", row?)?;
    }
    if n < study.run_count() {
        writeln!(
            out,
            "... {} more runs (--limit 0 lists all)",
            study.run_count() - n
        )?;
    }
    out.flush()?;
    Ok(Exit::Ok)
}

/// `ridesweep modes`: undamped and damped modes of the GAZ-66 or of a study's run 0.
pub fn modes(study: Option<&Path>, set: &crate::overrides::SetArgs) -> Result<Exit> {
    let (vehicle, what) = match study {
        None if !set.set.is_empty() => {
            return Err(UsageError(
                "--set changes a study: give the study file, e.g. `ridesweep modes studies/vehicle-sweep.toml --set vehicle.m_b=2400`".into(),
            )
            .into());
        }
        None => (Vehicle::gaz66(), "GAZ-66 preset".to_owned()),
        Some(path) => {
            let study = set.load(path, false)?;
            let vehicle = study.run(0)?.vehicle;
            let swept = study.axes().iter().any(|a| a.starts_with("vehicle."));
            let note = if swept {
                "; the vehicle varies across runs"
            } else {
                ""
            };
            (vehicle, format!("study `{}`, run 0{note}", study.name))
        }
    };
    let m = ridesweep_core::modes::modes(&vehicle);
    let mut lines = vec![
        format!("modes of the vehicle with all wheels on the road ({what})"),
        String::new(),
    ];
    lines.push("undamped".to_owned());
    lines.push(format!(
        "{:>3}  {:<17}  {:>12}  {}",
        "#", "mode", "frequency_hz", "dominant coordinate (share of modal kinetic energy)"
    ));
    for (i, u) in m.undamped.iter().enumerate() {
        let (k, share) = u.dominant_coordinate(&vehicle);
        let (name, unit) = COORDINATES[k];
        lines.push(format!(
            "{:>3}  {:<17}  {:>12.4}  {name} [{unit}], {:.0}%",
            i + 1,
            mode_name(k),
            u.frequency_hz,
            100.0 * share
        ));
    }
    lines.push(String::new());
    lines.push(
        "damped (state matrix eigenvalues: one line per complex pair; a real root is an \
         overdamped mode, which decays without oscillating)"
            .to_owned(),
    );
    let width = m.damped.iter().map(|d| d.name().len()).max().unwrap_or(4);
    lines.push(format!(
        "{:>3}  {:<width$}  {:>12}  {:>13}  {:>16}  {:>15}  {}",
        "#",
        "mode",
        "frequency_hz",
        "damping_ratio",
        "decay_rate_per_s",
        "time_constant_s",
        "dominant coordinate"
    ));
    for (i, d) in m.damped.iter().enumerate() {
        let (coord, unit) = COORDINATES[d.dominant_coordinate];
        let (freq, zeta) = if d.overdamped {
            ("overdamped".to_owned(), "-".to_owned())
        } else {
            (
                format!("{:.4}", d.frequency_hz),
                format!("{:.4}", d.damping_ratio),
            )
        };
        lines.push(format!(
            "{:>3}  {:<width$}  {freq:>12}  {zeta:>13}  {:>16.3}  {:>15.5}  {coord} [{unit}], {:.0}%",
            i + 1,
            d.name(),
            d.decay_rate_per_s,
            d.time_constant_s(),
            100.0 * d.dominant_share
        ));
    }
    print_lines(lines)
}

/// The shards of the directory's split that have no manifest (their tasks never started, or
/// wrote nothing yet), when every manifest is of one split `K/N` with `N > 1`: `status` names
/// them, since their runs are otherwise seen only as missing ids.
fn shards_without_manifest(shares: &[ridesweep_study::manifest::ShareStatus]) -> Option<String> {
    let count = shares.first()?.shard.count;
    if count < 2 || shares.iter().any(|s| s.shard.count != count) {
        return None;
    }
    let absent: Vec<String> = (0..count)
        .filter(|k| !shares.iter().any(|s| s.shard.index == *k))
        .map(|k| format!("{k}/{count}"))
        .collect();
    (!absent.is_empty()).then(|| {
        format!(
            "shards without a manifest (not started, or nothing written yet): {}; run each with `ridesweep run STUDY --out DIR --shard K/N --resume`",
            absent.join(", ")
        )
    })
}

/// Refuses a result directory whose study is not the published sine study at some speeds
/// (another road, vehicle, tyre, contact model or duration), naming what differs: the
/// published table says nothing about it. Every run is checked, or 1000 spread over the
/// study when it has more.
fn check_published_sine(dir: &Path) -> Result<()> {
    // The document alone (one footer), not the summary's rows a second time.
    let Some(document) = ridesweep_study::output::stored_document(dir)? else {
        return Ok(());
    };
    let not_it = |why: String| {
        UsageError(format!(
            "{}: not a result of the published sine study (MODEL.md section 9): {why}; compare needs the result of studies/paper-sine.json",
            dir.display()
        ))
    };
    let study = Study::from_json_str(&document.to_string(), &dir.join("study.json"))
        .map_err(|e| not_it(e.to_string()))?;
    let n = study.run_count();
    let stride = n.div_ceil(1000).max(1);
    for id in (0..n).step_by(stride as usize) {
        let spec = study.run(id).map_err(|e| not_it(e.to_string()))?;
        if let Some(why) = spec.differs_from_published_sine() {
            return Err(not_it(format!("in run {id}, {why}")).into());
        }
    }
    Ok(())
}

/// `ridesweep compare`: model `T_LC` beside the published sine table.
pub fn compare(dir: &Path) -> Result<Exit> {
    let batches = read_dataset(dir)?;
    if batches.is_empty() {
        return Err(UsageError(format!(
            "{}: no summary parts; run `ridesweep run studies/paper-sine.json` first",
            dir.display()
        ))
        .into());
    }
    check_published_sine(dir)?;
    // (speed, run_id, t_lc per wheel) of the ok rows.
    let mut rows: Vec<(f64, u64, [Option<f64>; 4])> = Vec::new();
    for b in &batches {
        let col = |name: &str| {
            b.column_by_name(name).and_then(|c| c.as_primitive_opt::<Float64Type>()).ok_or_else(|| {
                UsageError(format!(
                    "{}: the summary has no float column `{name}`: compare needs the result of studies/paper-sine.json",
                    dir.display()
                ))
            })
        };
        let speed = col("speed_kmh")?;
        let t_lc = [
            col("t_lc_1_s")?,
            col("t_lc_2_s")?,
            col("t_lc_3_s")?,
            col("t_lc_4_s")?,
        ];
        let ids = b
            .column_by_name("run_id")
            .and_then(|c| c.as_primitive_opt::<UInt64Type>());
        for i in 0..b.num_rows() {
            if speed.is_null(i) {
                continue;
            }
            let t = std::array::from_fn(|j| (!t_lc[j].is_null(i)).then(|| t_lc[j].value(i)));
            rows.push((speed.value(i), ids.map_or(0, |a| a.value(i)), t));
        }
    }
    rows.sort_by_key(|r| r.1);
    let mut lines = vec![
        format!(
            "T_LC [s], total time of loss of contact on the sine road: model ({}) vs published",
            dir.display()
        ),
        format!(
            "{:>6} | {:^26} | {:^26} | {:^26} | {:^26}",
            "speed", "wheel 1", "wheel 2", "wheel 3", "wheel 4"
        )
        .trim_end()
        .to_owned(),
        format!(
            "{:>6} | {}",
            "km/h",
            ["  model   paper      diff "; 4].join(" | ")
        )
        .trim_end()
        .to_owned(),
    ];
    let mut worst: Option<(f64, f64, usize)> = None;
    let mut missing = 0;
    for (i, &v) in SINE_SPEEDS_KMH.iter().enumerate() {
        let found = rows.iter().find(|r| (r.0 - v).abs() < 1e-9);
        let mut line = format!("{v:>6.0}");
        for j in 0..4 {
            let paper = sine_t_lc_s(i, j);
            match found.and_then(|r| r.2[j]) {
                Some(model) => {
                    let diff = model - paper;
                    if worst.is_none_or(|w| diff.abs() > w.0.abs()) {
                        worst = Some((diff, v, j));
                    }
                    line.push_str(&format!(" | {model:7.4} {paper:7.4} {diff:+9.4} "));
                }
                None => {
                    missing += 1;
                    line.push_str(&format!(" | {:>7} {paper:7.4} {:>9} ", "-", "-"));
                }
            }
        }
        lines.push(line.trim_end().to_owned());
    }
    let mut exit = Exit::Ok;
    if let Some((diff, v, j)) = worst {
        let verdict = if diff.abs() <= SINE_TOLERANCE_S {
            "within"
        } else {
            exit = Exit::Failed;
            "OUTSIDE"
        };
        lines.push(format!(
            "largest |diff| {:.4} s (at {v} km/h, wheel {}): {verdict} the tolerance of {SINE_TOLERANCE_S} s",
            diff.abs(),
            j + 1
        ));
    }
    if missing > 0 {
        exit = Exit::Failed;
        lines.push(format!(
            "{missing} cells have no ok result in {}",
            dir.display()
        ));
    }
    print_lines(lines)?;
    Ok(exit)
}

/// `ridesweep status`: done, failed and missing runs across all shards.
pub fn status(dir: &Path) -> Result<Exit> {
    // A writer that has not committed anything yet: its lock is there, and at most its
    // manifest's temporary file (which is no sign of an interrupted writer).
    let nothing_yet = |dir: &Path| -> Result<Option<Exit>> {
        let live: Vec<String> = ridesweep_study::lock::shard_locks(dir)
            .into_iter()
            .filter_map(|l| Some(being_written(l.shard, &l.live_holder?, &l.path)))
            .collect();
        if live.is_empty() {
            return Ok(None);
        }
        let mut lines = vec![format!("{}: no results committed yet", dir.display())];
        lines.extend(live);
        print_lines(lines)?;
        Ok(Some(Exit::Failed))
    };
    let Some(st) = dir_status(dir)? else {
        if let Some(exit) = nothing_yet(dir)? {
            return Ok(exit);
        }
        // A writer killed before it committed anything leaves only its lock.
        let stale: Vec<String> = ridesweep_study::lock::shard_locks(dir)
            .into_iter()
            .map(|l| format!("{} of shard {}", l.path.display(), l.shard))
            .collect();
        let left = if stale.is_empty() {
            String::new()
        } else {
            format!(
                " (only the stale lock file {}: a writer was killed before it committed anything; run the study again)",
                stale.join(", ")
            )
        };
        return Err(UsageError(format!(
            "{}: no ridesweep results here{left}",
            dir.display()
        ))
        .into());
    };
    // Only unreadable files or temporaries: no study to report on.
    if st.study_hash.is_empty() {
        if st.foreign.is_empty()
            && st.damaged.is_empty()
            && let Some(exit) = nothing_yet(dir)?
        {
            return Ok(exit);
        }
        let mut why: Vec<String> = st.foreign.iter().chain(&st.damaged).cloned().collect();
        if st.temps > 0 {
            why.push(format!(
                "{} temporary files of an interrupted writer",
                st.temps
            ));
        }
        return Err(UsageError(format!(
            "{}: no readable ridesweep results here ({})",
            dir.display(),
            why.join("; ")
        ))
        .into());
    }
    let mut lines = Vec::new();
    let rpp = st
        .rows_per_part
        .map_or_else(String::new, |r| format!(", {r} runs per part"));
    lines.push(format!(
        "{}: study `{}` (hash {}), {} runs{rpp}",
        dir.display(),
        st.study_name,
        &st.study_hash[..st.study_hash.len().min(12)],
        st.study_runs
    ));
    lines.push(format!(
        "total {}  done {}  ok {}  failed {}  missing {}  ({} committed {}{})",
        st.study_runs,
        st.done,
        st.ok,
        st.failed,
        st.missing,
        st.parts,
        if st.parts == 1 { "part" } else { "parts" },
        match st.pieces {
            0 => String::new(),
            1 => ", 1 piece of a part under way".to_owned(),
            n => format!(", {n} pieces of parts under way"),
        }
    ));
    if !st.missing_ranges.is_empty() {
        let ranges: Vec<String> = st.missing_ranges.iter().map(inclusive).collect();
        let more = if st.missing_ranges.len() >= 5 {
            ", ..."
        } else {
            ""
        };
        lines.push(format!("missing run ids: {}{more}", ranges.join(", ")));
    }
    if !st.shares.is_empty() {
        lines.push("shares:".to_owned());
        let width = st.shares.iter().map(|s| s.file.len()).max().unwrap_or(0);
        for s in &st.shares {
            // A share whose runs are done but whose time-series pass did not end is not
            // complete (the line said so beside the line of the unfinished pass).
            let series_open = st.series_incomplete.iter().any(|(f, _)| *f == s.file);
            let state = match (s.runs.missing, series_open) {
                (0, false) => "complete",
                (0, true) => "runs complete, its time-series pass did not end",
                _ => "incomplete",
            };
            let lag = if s.listed_parts == s.parts_on_disk {
                String::new()
            } else {
                format!(
                    " (manifest lists {} parts, {} on disk; --resume updates it)",
                    s.listed_parts, s.parts_on_disk
                )
            };
            lines.push(format!(
                "  {:width$}  {:>11}  {}/{} runs done, {} failed, {state}, updated {}{lag}",
                s.file,
                if s.shard.is_all() {
                    "all runs".to_owned()
                } else {
                    format!("shard {}", s.shard)
                },
                s.runs.done,
                s.runs.total,
                s.runs.failed,
                s.updated_utc
            ));
        }
    }
    if let Some(line) = shards_without_manifest(&st.shares).filter(|_| st.missing > 0) {
        lines.push(line);
    }
    if st.temps > 0 {
        lines.push(format!(
            "{} temporary files left by an interrupted writer (`run --resume` of the shard that wrote each, or of the whole study, removes them)",
            st.temps
        ));
    }
    // Lock files: a live one says which shard is being written and by whom; one that nobody
    // holds was left by a killed writer (it blocks nothing).
    for l in ridesweep_study::lock::shard_locks(dir) {
        lines.push(match &l.live_holder {
            Some(holder) => being_written(l.shard, holder, &l.path),
            None => format!(
                "stale lock file: {} (no process holds it: a writer of shard {} was killed); it blocks nothing, and the next `run` of that shard or a `run --force` removes it",
                l.path.display(),
                l.shard
            ),
        });
    }
    for f in &st.foreign {
        lines.push(format!("not part of this dataset: {f}"));
    }
    for d in &st.damaged {
        lines.push(format!("damaged: {d}"));
    }
    for r in &st.runs_table {
        lines.push(format!("runs table: {r}"));
    }
    if !st.critical_missing.is_empty() {
        let shown: Vec<String> = st
            .critical_missing
            .iter()
            .take(5)
            .map(|i| format!("part-{i:05}.parquet"))
            .collect();
        let more = if st.critical_missing.len() > 5 {
            ", ..."
        } else {
            ""
        };
        lines.push(format!(
            "critical speeds: {} parts of the critical/ table missing ({}{more}); run again with --resume to search them",
            st.critical_missing.len(),
            shown.join(", ")
        ));
    }
    if st.critical_old_cut {
        lines.push(
            "critical speeds: the critical/ table is in the parts of an earlier version (1000 combinations to a part); run again with --resume to search it in the current cut".to_owned(),
        );
    }
    if st.critical_failed > 0 {
        lines.push(format!(
            "critical speeds: {} searched combinations failed (the `status` of their rows in critical/ says why)",
            st.critical_failed
        ));
    }
    for (file, runs) in &st.series_incomplete {
        lines.push(format!(
            "time series: the pass of {file} ({runs} runs selected) did not end; run again with --resume to write the rest"
        ));
    }
    // An audit part that cannot be decoded (a glob reader of audit/ fails on it): status
    // said complete.
    let audit_damaged = ridesweep_study::audit::undecodable_parts(dir)?;
    for path in &audit_damaged {
        lines.push(format!(
            "damaged: {}: an audit part that cannot be decoded; `ridesweep run STUDY --out {} --resume --audit N` (the N of its audit) writes it again",
            path.display(),
            dir.display()
        ));
    }
    for (file, n) in &st.audit_incomplete {
        lines.push(format!(
            "audit: the audit of {file} ({n} runs) did not end; run again with --resume --audit {n} to finish it"
        ));
    }
    for path in &st.series_unreadable {
        lines.push(format!(
            "time series: {} is not a readable time series of this study; `ridesweep run STUDY --out {} --resume` with the same time-series selection writes it again",
            path.display(),
            dir.display()
        ));
    }
    // A long table beside the parts drawn from another count of runs than are done now (an
    // `export --long` while another shard was still writing): stale, though results are not.
    let long = dir.join(ridesweep_study::view::export::LONG_FILE);
    if let Some((held, of)) = ridesweep_study::view::export::long_table_runs(&long)
        && (held != st.done || of != st.study_runs)
    {
        lines.push(format!(
            "long table: {} holds {held} of the study's {of} runs, {} are done now; export it again with `ridesweep export {} --long`",
            long.display(),
            st.done,
            dir.display()
        ));
    }
    print_lines(lines)?;
    let intact = st.series_incomplete.is_empty()
        && st.audit_incomplete.is_empty()
        && audit_damaged.is_empty()
        && st.series_unreadable.is_empty()
        && st.damaged.is_empty()
        && st.foreign.is_empty()
        && st.runs_table.is_empty()
        && st.critical_missing.is_empty()
        && !st.critical_old_cut
        && st.critical_failed == 0;
    Ok(if st.missing == 0 && st.failed == 0 && intact {
        Exit::Ok
    } else {
        Exit::Failed
    })
}

/// `status`'s line for a shard that a live process writes.
fn being_written(shard: ridesweep_study::shard::Shard, holder: &str, lock: &Path) -> String {
    format!(
        "being written: shard {shard} ({holder}; {})",
        lock.display()
    )
}

/// A range of run ids as people count them, both ends included: `10-14`, or `7` alone.
fn inclusive(ids: &std::ops::Range<u64>) -> String {
    match ids.end.saturating_sub(ids.start) {
        0 => String::new(),
        1 => ids.start.to_string(),
        _ => format!("{}-{}", ids.start, ids.end - 1),
    }
}

#[cfg(test)]
mod run_range_tests {
    use super::inclusive;

    #[test]
    fn run_ranges_are_printed_with_both_ends_included() {
        assert_eq!(inclusive(&(10..15)), "10-14");
        assert_eq!(inclusive(&(7..8)), "7");
        assert_eq!(inclusive(&(0..2)), "0-1");
    }
}

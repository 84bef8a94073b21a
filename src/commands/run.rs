//! `ridesweep run`: a sweep, its time series, and the lines it prints.

use std::path::PathBuf;

use crate::exit::Result;
use ridesweep_study::Study;
use ridesweep_study::manifest::Manifest;
use ridesweep_study::plot::short;
use ridesweep_study::progress::{ProgressMode, human_duration};
use ridesweep_study::runner::{Faults, RunOptions, run_study_holding, thread_pool};
use ridesweep_study::shard::Shard;
use ridesweep_study::timeseries::TimeSeriesOutputs;

use super::study_warnings;
use crate::{Exit, RunArgs, UsageError};

const SIGINT: usize = signal_hook::consts::SIGINT as usize;

/// A flag that SIGINT and SIGTERM set to their number; a second signal ends the process at
/// once (with 130 or 143), for a user who does not want to wait for the runs under way.
fn stop_on_signals() -> Result<std::sync::Arc<std::sync::atomic::AtomicUsize>> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, AtomicUsize};
    let stop = Arc::new(AtomicUsize::new(0));
    let seen = Arc::new(AtomicBool::new(false));
    for (signal, code) in [(SIGINT, 130), (SIGTERM, 143)] {
        signal_hook::flag::register_conditional_shutdown(signal, code, Arc::clone(&seen))?;
        signal_hook::flag::register(signal, Arc::clone(&seen))?;
        signal_hook::flag::register_usize(signal, Arc::clone(&stop), signal as usize)?;
    }
    Ok(stop)
}

/// `results/<name>` with anything but letters and digits (of any script: `Fahrt-ü`, `速度`)
/// and `._-` in the name replaced by `_`.
pub fn default_out_dir(name: &str) -> PathBuf {
    let safe: String = name
        .chars()
        .map(|c| {
            if c.is_alphanumeric() || "._-".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    let safe = if safe.is_empty() || safe.chars().all(|c| c == '.') {
        "unnamed".to_owned()
    } else {
        safe
    };
    // A file name has at most 255 bytes: a longer name keeps its first 180 characters and
    // gets 16 hex digits of the digest of the whole name (a 300-character name stopped the
    // run with an I/O error, "File name too long"; two long names that share the first 180
    // characters stay apart).
    let safe = if safe.len() > MAX_DIR_NAME {
        use sha2::Digest;
        let digest = sha2::Sha256::digest(name.as_bytes());
        let hex: String = digest[..8].iter().map(|b| format!("{b:02x}")).collect();
        let mut end = 180;
        while !safe.is_char_boundary(end) {
            end -= 1;
        }
        format!("{}-{hex}", &safe[..end])
    } else {
        safe
    };
    PathBuf::from("results").join(safe)
}

/// Longest study name kept whole as the name of its default output directory.
const MAX_DIR_NAME: usize = 200;

/// The command line that continues this one: its arguments as given (with every `--set`,
/// `--shard`, `--out` and option that decides the results), without `--force` and with
/// `--resume`, quoted for a POSIX shell.
fn resume_command(args: impl Iterator<Item = String>) -> String {
    let mut words = vec!["ridesweep".to_owned()];
    words.extend(args.filter(|a| a != "--force" && a != "--resume"));
    words.push("--resume".to_owned());
    let quote = |w: &String| {
        let plain = !w.is_empty()
            && w.chars()
                .all(|c| c.is_ascii_alphanumeric() || "_./=:,+-@%".contains(c));
        if plain {
            w.clone()
        } else {
            format!("'{}'", w.replace('\'', r"'\''"))
        }
    };
    words.iter().map(quote).collect::<Vec<_>>().join(" ")
}

/// The longest `--commit-every-s` [s]: a year.
const MAX_COMMIT_EVERY_S: f64 = 31_536_000.0;

pub fn run(args: RunArgs) -> Result<Exit> {
    let study = args.set.load(&args.study, args.quiet)?;
    for w in ridesweep_study::sensitivity::warnings(&study) {
        say!("{w}");
    }
    let shard = match args.shard.as_deref() {
        None => Shard::ALL,
        Some("auto") => Shard::from_env()?,
        Some(s) => s.parse()?,
    };
    let auto_shard = (args.shard.as_deref() == Some("auto")).then_some(shard);
    let faults = match args.inject_faults.as_deref() {
        None => Faults::default(),
        Some(s) => Faults::parse(s).ok_or_else(|| {
            UsageError(format!(
                "invalid --inject-faults `{s}`: expected e.g. fail:3,panic:5"
            ))
        })?,
    };
    let series = time_series_outputs(&study, args.time_series.as_deref())?;
    if let Some(ts) = &series {
        let at = match args.time_series {
            Some(_) => "--time-series: time_series.sample_dt_s".to_owned(),
            None => format!("{}: outputs.time_series.sample_dt_s", study.path.display()),
        };
        ridesweep_study::timeseries::check_outputs(&study, ts, &at)?;
    }
    for w in study_warnings(&study, series.as_ref()) {
        say!("ridesweep: warning: {w}");
    }
    // (beyond a year every sweep ends first; and a Duration holds it)
    if !(args.commit_every_s > 0.0 && args.commit_every_s <= MAX_COMMIT_EVERY_S) {
        return Err(UsageError(format!(
            "invalid --commit-every-s {}: expected a positive number of seconds up to {MAX_COMMIT_EVERY_S} (a year), e.g. 60",
            args.commit_every_s
        ))
        .into());
    }
    let out_dir = args.out.unwrap_or_else(|| default_out_dir(&study.name));
    if let Some((other, folder)) = ridesweep_study::dataset::owning_dataset(&out_dir) {
        return Err(UsageError(format!(
            "--out {}: lies in {}'s `{folder}` folder, which ridesweep writes for the results there (readers of that folder would read this study's files with its own, and its --force would delete them); choose an --out outside that result directory's folders",
            out_dir.display(),
            other.display()
        ))
        .into());
    }
    let stop = stop_on_signals()?;
    let opts = RunOptions {
        commit_every: std::time::Duration::from_secs_f64(args.commit_every_s),
        out_dir,
        threads: args.threads,
        resume: args.resume,
        force: args.force,
        shard,
        rows_per_part: args.rows_per_part,
        progress: ProgressMode::detect(args.quiet),
        faults,
        stop: Some(std::sync::Arc::clone(&stop)),
        audit: args.audit,
        series: series.clone(),
    };
    // The share's lock stays held through the time-series pass below.
    let (r, shard_lock) = run_study_holding(&study, &opts)?;
    // Warnings are printed under --quiet too.
    for (from, to) in &r.critical.moved_aside {
        say!(
            "ridesweep: warning: {} is damaged (it cannot be decoded); moved it to {}, its combinations are searched again",
            from.display(),
            to.display()
        );
    }
    if let Some(signal) = r.interrupted {
        let shard_words = if r.shard.is_all() {
            String::new()
        } else {
            format!(" of shard {}", r.shard)
        };
        let critical = if study.critical_blocks().is_empty() {
            String::new()
        } else {
            format!(
                ", {} critical-speed combinations committed (the searches under way are done again)",
                r.critical.searched + r.critical.skipped
            )
        };
        let audit = match args.audit {
            Some(n) if r.audit_stopped => {
                let runs = if n == 1 { "run" } else { "runs" };
                format!("; the audit of {n} {runs} was under way and is done again")
            }
            _ => String::new(),
        };
        return Ok(stopped_by(
            signal,
            &format!(
                "{} of {} runs{shard_words} committed{critical}{audit}",
                r.skipped + r.computed,
                r.share_runs,
            ),
            auto_shard,
        ));
    }
    if !args.quiet {
        let share = if r.shard.is_all() {
            String::new()
        } else {
            format!(" (shard {})", r.shard)
        };
        // The runs' own time: the critical-speed searches and the audit after them are not
        // runs of the sweep.
        let rate = if r.runs_wall_s > 0.0 {
            r.computed as f64 / r.runs_wall_s
        } else {
            0.0
        };
        let threads = if r.threads == 1 { "thread" } else { "threads" };
        let resumed = if r.skipped > 0 {
            format!(", {} already committed", r.skipped)
        } else {
            String::new()
        };
        let audit = match &r.audit {
            Some(a) => {
                // The pass's time where it ran in this session (its runs found on disk are
                // not run again, so a finished resume's pass is short).
                let took = r
                    .audit_wall_s
                    .map(|s| format!(" in {}", human_duration(s)))
                    .unwrap_or_default();
                let runs = if a.runs == 1 { "run" } else { "runs" };
                match (a.worst_t_lc_error_s, a.worst_run_id) {
                    (Some(e), Some(id)) => format!(
                        "; audit: {} {runs}{took}, worst T_LC error {e:.3e} s (run {id})",
                        a.runs
                    ),
                    _ => format!("; audit: {} {runs}{took}, none succeeded", a.runs),
                }
            }
            None => String::new(),
        };
        say!(
            "ridesweep: {} runs{share}: {} ok, {} failed; computed {} in {}, {rate:.1} runs/s on {} {threads}{resumed}{audit}; results in {}",
            r.share_runs,
            r.ok,
            r.failed,
            r.computed,
            human_duration(r.runs_wall_s),
            r.threads,
            r.out_dir.display()
        );
        if r.failed > 0 {
            let runs = if r.failed == 1 { "run" } else { "runs" };
            say!(
                "ridesweep: {} {runs} failed; their `status` column says why",
                r.failed
            );
        }
        let c = &r.critical;
        if c.searched + c.skipped > 0 {
            say!(
                "ridesweep: critical speeds: {} combinations searched in {}, {} already committed, {} failed; results in {}",
                c.searched,
                human_duration(c.wall_s),
                c.skipped,
                c.failed,
                r.out_dir.join("critical").display()
            );
        }
    }
    // After the summary is complete: runs are deterministic, so the selected ones are simply
    // simulated again with sampling on.
    let series_failed = match &series {
        Some(ts) => {
            match sweep_series(&study, ts, &r, args.threads, args.quiet, &stop, &shard_lock)? {
                Ok(failed) => failed,
                Err((signal, written)) => {
                    return Ok(stopped_by(
                        signal,
                        &format!("every run committed, the time series of {written} runs written"),
                        auto_shard,
                    ));
                }
            }
        }
        None => 0,
    };
    Ok(
        if r.failed > 0 || series_failed > 0 || r.critical.failed > 0 {
            Exit::Failed
        } else {
            Exit::Ok
        },
    )
}

/// The time series a sweep should write: `--time-series` if given, else the study's
/// `outputs.time_series`.
fn time_series_outputs(study: &Study, option: Option<&str>) -> Result<Option<TimeSeriesOutputs>> {
    let Some(text) = option else {
        return Ok(ridesweep_study::timeseries::study_outputs(study)?);
    };
    let value: serde_json::Value = serde_json::from_str(text).map_err(|e| {
        UsageError(format!(
            "--time-series: invalid JSON ({e}); expected e.g. '{{\"runs\": [0, 5]}}'"
        ))
    })?;
    Ok(Some(ridesweep_study::timeseries::parse_time_series(
        &value,
        std::path::Path::new("--time-series"),
        "time_series",
        study.run_count(),
    )?))
}

/// Prints what a SIGINT or SIGTERM (`signal`) left committed (`what`) and the command that
/// continues (and, for a shard read by `--shard auto`, the shard to name by hand outside the
/// job); the exit code says which signal it was.
fn stopped_by(signal: usize, what: &str, auto_shard: Option<Shard>) -> Exit {
    let name = if signal == SIGINT {
        "SIGINT"
    } else {
        "SIGTERM"
    };
    let by_hand = auto_shard.map_or(String::new(), |s| {
        format!("\n  (by hand, outside the job: --shard {s} in place of --shard auto)")
    });
    say!(
        "ridesweep: stopped by {name}: {what}; continue with:\n  {}{by_hand}",
        resume_command(std::env::args().skip(1))
    );
    if signal == SIGINT {
        Exit::Interrupted
    } else {
        Exit::Terminated
    }
}

/// Writes the time series of the selected runs of this share after the summary is complete;
/// returns how many selected runs failed, or the signal that stopped it and how many runs'
/// series are on disk.
fn sweep_series(
    study: &Study,
    ts: &TimeSeriesOutputs,
    r: &ridesweep_study::runner::RunReport,
    threads: Option<usize>,
    quiet: bool,
    stop: &std::sync::Arc<std::sync::atomic::AtomicUsize>,
    held: &ridesweep_study::lock::ShardLock,
) -> Result<std::result::Result<usize, (usize, u64)>> {
    let rows_per_part = Manifest::load(&r.manifest_path)?.rows_per_part;
    let pool = thread_pool(threads)?;
    let rep = ridesweep_study::timeseries::write_sweep_series(
        study,
        ts,
        &r.out_dir,
        held,
        rows_per_part,
        &pool,
        Some(stop),
    )?;
    if let Some(signal) = rep.stopped {
        return Ok(Err((signal, rep.written + rep.kept)));
    }
    for (id, why) in &rep.failed {
        say!("ridesweep: no time series for run {id}: {why}");
    }
    if !quiet {
        let kept = if rep.kept > 0 {
            format!(", {} already there", rep.kept)
        } else {
            String::new()
        };
        say!(
            "ridesweep: time series of {} runs in {} ({} written{kept}, every {} s)",
            rep.written + rep.kept,
            rep.dir.display(),
            rep.written,
            short(ts.sample_dt_s)
        );
    }
    Ok(Ok(rep.failed.len()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 300-character name stopped `run` with "File name too long" (exit 4): long names keep
    /// 180 characters and a digest of the whole name, so two of them stay apart.
    #[test]
    fn a_long_name_gives_a_directory_name_a_file_system_takes() {
        let a = "x".repeat(300);
        let b = format!("{}y", "x".repeat(299));
        let (da, db) = (default_out_dir(&a), default_out_dir(&b));
        let name = |p: &PathBuf| p.file_name().unwrap().to_string_lossy().into_owned();
        assert_eq!(name(&da).len(), 180 + 1 + 16);
        assert!(name(&da).starts_with(&"x".repeat(180)));
        assert_ne!(da, db);
        assert_eq!(default_out_dir(&a), da, "deterministic");
        // Names that fit are kept, sanitised.
        assert_eq!(
            default_out_dir("paper sine"),
            PathBuf::from("results/paper_sine")
        );
        assert_eq!(
            default_out_dir(&"z".repeat(200)),
            PathBuf::from("results").join("z".repeat(200))
        );
        // Reported: letters beyond ASCII became `_`, so `Fahrt-ü` and `Fahrt-ö` shared
        // `results/Fahrt-_` (the second was refused as another study's directory).
        assert_eq!(default_out_dir("Fahrt-ü"), PathBuf::from("results/Fahrt-ü"));
        assert_ne!(default_out_dir("Fahrt-ü"), default_out_dir("Fahrt-ö"));
        assert_eq!(
            default_out_dir("grid-ü-速度 v2"),
            PathBuf::from("results/grid-ü-速度_v2")
        );
        // A long name of two-byte letters is cut at a character, within 255 bytes.
        let long = default_out_dir(&"ü".repeat(150));
        let name = long.file_name().unwrap().to_string_lossy().into_owned();
        assert!(
            name.len() <= 255 && name.starts_with(&"ü".repeat(90)),
            "{name}"
        );
    }

    /// The printed command once dropped `--set`, and running it was refused because the
    /// study had changed.
    #[test]
    fn the_resume_command_keeps_every_option_and_quotes_for_the_shell() {
        let args = [
            "run",
            "iso.json",
            "--set",
            r#"tyre={"envelope":"moving_average","length_m":0.3}"#,
            "--set",
            "name=it's",
            "--force",
            "--out",
            "my results",
            "--shard",
            "1/3",
        ];
        assert_eq!(
            resume_command(args.iter().map(|s| s.to_string())),
            r#"ridesweep run iso.json --set 'tyre={"envelope":"moving_average","length_m":0.3}' --set 'name=it'\''s' --out 'my results' --shard 1/3 --resume"#
        );
        assert_eq!(
            resume_command(["run", "s.json", "--resume"].iter().map(|s| s.to_string())),
            "ridesweep run s.json --resume"
        );
    }
}

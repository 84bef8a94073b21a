//! Progress of a sweep on stderr: an indicatif bar on a terminal, a plain line every few seconds
//! otherwise (cluster logs), or nothing.

use std::io::IsTerminal;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// How progress is shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ProgressMode {
    /// An indicatif bar (stderr is a terminal).
    Bar,
    /// One plain line every `every` (stderr is a log file).
    Plain {
        /// Interval between lines.
        every: Duration,
    },
    /// Nothing.
    Quiet,
}

impl ProgressMode {
    /// A bar when stderr is a terminal, plain lines every 5 s otherwise, nothing when `quiet`.
    pub fn detect(quiet: bool) -> Self {
        if quiet {
            Self::Quiet
        } else if std::io::stderr().is_terminal() {
            Self::Bar
        } else {
            Self::Plain {
                every: Duration::from_secs(5),
            }
        }
    }
}

#[derive(Debug)]
struct Counters {
    done: AtomicU64,
    failed: AtomicU64,
    total: u64,
    start: Instant,
    stop: Mutex<bool>,
    wake: Condvar,
}

impl Counters {
    fn line(&self) -> String {
        let done = self.done.load(Ordering::Relaxed);
        let failed = self.failed.load(Ordering::Relaxed);
        let elapsed = self.start.elapsed().as_secs_f64();
        let rate = if elapsed > 0.0 {
            done as f64 / elapsed
        } else {
            0.0
        };
        let pct = if self.total > 0 {
            100.0 * done as f64 / self.total as f64
        } else {
            100.0
        };
        let eta = if rate > 0.0 {
            human_duration(self.total.saturating_sub(done) as f64 / rate)
        } else {
            "unknown".to_owned()
        };
        format!(
            "ridesweep: {done}/{} runs ({pct:.1}%), {rate:.1} runs/s, elapsed {}, eta {eta}, {failed} failed",
            self.total,
            human_duration(elapsed)
        )
    }
}

/// Live progress of one session; shareable between worker threads.
#[derive(Debug)]
pub struct Progress {
    counters: Arc<Counters>,
    bar: Option<ProgressBar>,
    ticker: Option<JoinHandle<()>>,
}

impl Progress {
    /// Starts showing progress of `total` runs.
    pub fn start(mode: ProgressMode, total: u64) -> Self {
        let counters = Arc::new(Counters {
            done: AtomicU64::new(0),
            failed: AtomicU64::new(0),
            total,
            start: Instant::now(),
            stop: Mutex::new(false),
            wake: Condvar::new(),
        });
        let (bar, ticker) = match mode {
            ProgressMode::Quiet => (None, None),
            ProgressMode::Bar => {
                let style = ProgressStyle::with_template(
                    "{elapsed_precise} [{wide_bar}] {pos}/{len} runs  {per_sec}  eta {eta}  {msg}",
                )
                .expect("the template is valid")
                .progress_chars("=> ");
                let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr())
                    .with_style(style);
                bar.set_message("0 failed");
                (Some(bar), None)
            }
            ProgressMode::Plain { every } => {
                let c = counters.clone();
                let ticker = std::thread::spawn(move || {
                    let mut stop = c.stop.lock().unwrap_or_else(|e| e.into_inner());
                    let mut next = Instant::now() + every;
                    while !*stop {
                        let wait = next.saturating_duration_since(Instant::now());
                        stop = c
                            .wake
                            .wait_timeout(stop, wait)
                            .unwrap_or_else(|e| e.into_inner())
                            .0;
                        if !*stop && Instant::now() >= next {
                            say(&c.line());
                            next += every;
                        }
                    }
                });
                (None, Some(ticker))
            }
        };
        Self {
            counters,
            bar,
            ticker,
        }
    }

    /// Records one finished run.
    pub fn run_finished(&self, failed: bool) {
        self.counters.done.fetch_add(1, Ordering::Relaxed);
        if failed {
            let n = self.counters.failed.fetch_add(1, Ordering::Relaxed) + 1;
            if let Some(bar) = &self.bar {
                bar.set_message(format!("{n} failed"));
            }
        }
        if let Some(bar) = &self.bar {
            bar.inc(1);
        }
    }

    /// Prints a warning without disturbing the bar, also under `--quiet` (which drops the
    /// progress and the notes, not what went wrong).
    pub fn warn(&self, line: &str) {
        match &self.bar {
            Some(bar) => bar.println(line),
            None => say(line),
        }
    }

    /// Prints a line without disturbing the bar.
    pub fn println(&self, line: &str) {
        match &self.bar {
            Some(bar) => bar.println(line),
            None if self.ticker.is_some() => say(line),
            None => {}
        }
    }

    /// Stops showing progress; returns the elapsed wall time.
    pub fn finish(mut self) -> Duration {
        self.stop();
        self.counters.start.elapsed()
    }

    fn stop(&mut self) {
        if let Some(bar) = self.bar.take() {
            bar.finish_and_clear();
        }
        if let Some(t) = self.ticker.take() {
            *self.counters.stop.lock().unwrap_or_else(|e| e.into_inner()) = true;
            self.counters.wake.notify_all();
            let _ = t.join();
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.stop();
    }
}

/// Progress of checking a study's runs before anything runs ([`crate::Study::load_reporting`]):
/// silent for its first [`CheckLine::QUIET_FOR`] (most studies are checked sooner), then one
/// line kept up to date on a terminal, or a plain line every 5 s in a log, and the time it
/// took at the end. Nothing in [`ProgressMode::Quiet`].
#[derive(Debug)]
pub struct CheckLine {
    mode: ProgressMode,
    start: Instant,
    /// When a line was last written and the most runs it reported, once one was.
    shown: Mutex<Option<(Instant, u64)>>,
    /// What is done to the runs, going on and at the end.
    words: (&'static str, &'static str),
}

impl CheckLine {
    /// How long a check goes unreported.
    pub const QUIET_FOR: Duration = Duration::from_secs(2);

    /// A line for a check that starts now.
    pub fn new(mode: ProgressMode) -> Self {
        Self {
            mode,
            start: Instant::now(),
            shown: Mutex::new(None),
            words: ("checking the study's runs", "checked all"),
        }
    }

    /// This line for counting the values of every axis over the runs (`check`).
    pub fn counting(self) -> Self {
        Self {
            words: (
                "counting the axes' values",
                "counted the axes' values of all",
            ),
            ..self
        }
    }

    /// `done` of `total` runs checked (from any thread, in any order).
    pub fn report(&self, done: u64, total: u64) {
        let Some(line) = self.line(done, total, Instant::now()) else {
            return;
        };
        match self.mode {
            ProgressMode::Bar if done < total => say_over(&line),
            ProgressMode::Bar => say(&format!("\r{line}\x1b[K")),
            _ => say(&line),
        }
    }

    /// The line to write at `now`, if one is due.
    fn line(&self, done: u64, total: u64, now: Instant) -> Option<String> {
        let every = match self.mode {
            ProgressMode::Quiet => return None,
            ProgressMode::Bar => Duration::from_millis(200),
            ProgressMode::Plain { every } => every,
        };
        let elapsed = now.duration_since(self.start);
        let mut shown = self.shown.lock().unwrap_or_else(|e| e.into_inner());
        let last = *shown;
        let finished = done >= total;
        let due = match last {
            None => elapsed >= Self::QUIET_FOR && !finished,
            Some((_, most)) if finished => most < total,
            Some((at, most)) => done > most && now.duration_since(at) >= every,
        };
        if !due {
            return None;
        }
        *shown = Some((now, done));
        let took = human_duration(elapsed.as_secs_f64());
        let (doing, did) = self.words;
        Some(if finished {
            format!("ridesweep: {did} {total} runs of the study in {took}")
        } else {
            let pct = 100.0 * done as f64 / total.max(1) as f64;
            format!("ridesweep: {doing}: {done}/{total} ({pct:.0}%), {took}")
        })
    }
}

/// A line on stderr, dropped when stderr cannot be written (a full disk, a closed pipe):
/// progress never turns a run's outcome into a panic.
fn say(line: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr(), "{line}");
}

/// `line` over the one before it on a terminal.
fn say_over(line: &str) {
    use std::io::Write;
    let mut err = std::io::stderr();
    let _ = write!(err, "\r{line}\x1b[K").and_then(|()| err.flush());
}

/// A duration for people: `850 ms`, `12.3 s`, `4 min 05 s`, `3 h 07 min`, `2 d 04 h`.
pub fn human_duration(s: f64) -> String {
    if !s.is_finite() || s < 0.0 {
        return "unknown".to_owned();
    }
    if s < 0.01 {
        return format!("{:.2} ms", s * 1000.0);
    }
    if s < 1.0 {
        return format!("{:.0} ms", s * 1000.0);
    }
    if s < 60.0 {
        return format!("{s:.1} s");
    }
    let total = s.round() as u64;
    let (d, h, m, sec) = (
        total / 86_400,
        total / 3600 % 24,
        total / 60 % 60,
        total % 60,
    );
    if d > 0 {
        format!("{d} d {h:02} h")
    } else if h > 0 {
        format!("{h} h {m:02} min")
    } else {
        format!("{m} min {sec:02} s")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_read_well() {
        assert_eq!(human_duration(0.25), "250 ms");
        assert_eq!(human_duration(0.00123), "1.23 ms");
        assert_eq!(human_duration(12.34), "12.3 s");
        assert_eq!(human_duration(245.0), "4 min 05 s");
        assert_eq!(human_duration(3.0 * 3600.0 + 7.0 * 60.0), "3 h 07 min");
        assert_eq!(human_duration(2.0 * 86_400.0 + 4.0 * 3600.0), "2 d 04 h");
        assert_eq!(human_duration(f64::NAN), "unknown");
    }

    #[test]
    fn a_check_is_reported_only_once_it_takes_long() {
        let every = Duration::from_secs(5);
        let line = CheckLine::new(ProgressMode::Plain { every });
        let at = |s: f64| line.start + Duration::from_secs_f64(s);
        assert_eq!(line.line(10, 100, at(1.0)), None, "quiet for 2 s");
        let first = line.line(20, 100, at(2.5)).unwrap();
        assert!(first.contains("20/100 (20%)"), "{first}");
        assert_eq!(line.line(30, 100, at(4.0)), None, "one line per 5 s");
        assert_eq!(line.line(15, 100, at(9.0)), None, "never backwards");
        assert!(line.line(60, 100, at(8.0)).unwrap().contains("60/100"));
        let last = line.line(100, 100, at(9.0)).unwrap();
        assert!(last.contains("checked all 100 runs"), "{last}");
        assert_eq!(line.line(100, 100, at(10.0)), None, "the end once");

        let fast = CheckLine::new(ProgressMode::Plain { every });
        let at = |s: f64| fast.start + Duration::from_secs_f64(s);
        assert_eq!(fast.line(100, 100, at(3.0)), None, "never a lone end line");
        let quiet = CheckLine::new(ProgressMode::Quiet);
        assert_eq!(
            quiet.line(5, 100, quiet.start + Duration::from_secs(9)),
            None
        );
    }

    #[test]
    fn counts_runs_quietly() {
        let p = Progress::start(
            ProgressMode::Plain {
                every: Duration::from_millis(5),
            },
            3,
        );
        p.run_finished(false);
        p.run_finished(true);
        assert!(p.counters.line().contains("2/3 runs"));
        assert!(p.counters.line().contains("1 failed"));
        p.finish();
    }
}

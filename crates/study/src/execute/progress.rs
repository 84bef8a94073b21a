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
                            eprintln!("{}", c.line());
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

    /// Prints a line without disturbing the bar.
    pub fn println(&self, line: &str) {
        match &self.bar {
            Some(bar) => bar.println(line),
            None if self.ticker.is_some() => eprintln!("{line}"),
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

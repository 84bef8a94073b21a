//! The guard against chattering: contact events that pile up in simulated time.
//!
//! A contact model without a unique solution (Zeno behaviour) switches ever faster and the
//! solver stops advancing; a long run on a rough road switches often but at a bounded rate.
//! The guard therefore limits the events in any window of [`EVENT_WINDOW_S`] of simulated time,
//! not the events of a whole run: a run of 80 s on a class C road has some 50,000 lift-offs per
//! minute and stays legal, while a Zeno sequence reaches the limit within microseconds.

use crate::error::SolveError;

/// The span of simulated time over which [`ChatterGuard`] counts events [s].
pub const EVENT_WINDOW_S: f64 = 1.0;

/// Counts contact events in consecutive windows of [`EVENT_WINDOW_S`].
///
/// Invariant: `in_window` are the events since `window_start_s`, the time of the first event
/// of the current window.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ChatterGuard {
    limit: usize,
    kinks: usize,
    window_start_s: f64,
    in_window: usize,
}

impl ChatterGuard {
    /// A guard that allows `max_events` events in any window, and two switches per wheel at
    /// each of a road's `kinks` on top.
    pub(crate) fn new(max_events: usize, kinks: usize) -> Self {
        Self {
            limit: max_events + 8 * kinks,
            kinks,
            window_start_s: f64::NEG_INFINITY,
            in_window: 0,
        }
    }

    /// Records `n` events at `t_s` [s]; a window begins with the first event at least
    /// `EVENT_WINDOW_S` after the start of the previous one.
    pub(crate) fn record(&mut self, t_s: f64, n: usize) -> Result<(), SolveError> {
        if n == 0 {
            return Ok(());
        }
        if t_s - self.window_start_s >= EVENT_WINDOW_S {
            self.window_start_s = t_s;
            self.in_window = 0;
        }
        self.in_window += n;
        if self.in_window > self.limit {
            return Err(SolveError::TooManyEvents {
                t_s,
                max_events: self.limit,
                window_s: EVENT_WINDOW_S,
                kinks: self.kinks,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn events_spread_over_time_pass_and_a_pile_up_is_stopped() {
        let mut g = ChatterGuard::new(10, 0);
        // 8 events per second for 100 s: 800 in all, never more than 10 in a window.
        for k in 0..800 {
            assert!(g.record(k as f64 / 8.0, 1).is_ok(), "event {k}");
        }
        // Then 11 events within a millisecond.
        let t0 = 200.0;
        let mut last = Ok(());
        for k in 0..12 {
            last = g.record(t0 + k as f64 * 1e-4, 1);
            if last.is_err() {
                assert_eq!(k, 10, "stopped after {} events", k + 1);
                break;
            }
        }
        assert_eq!(
            last,
            Err(SolveError::TooManyEvents {
                t_s: t0 + 10.0 * 1e-4,
                max_events: 10,
                window_s: 1.0,
                kinks: 0
            })
        );
    }
}

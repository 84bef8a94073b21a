//! Typed errors of the core: bad parameters, bad roads and solver failures.

use thiserror::Error;

/// A number as an error message shows it: plain where that is short, in exponent form below
/// 1e-4 and from 1e9 on (`1e-300`, not three hundred zeros).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shown(pub f64);

impl std::fmt::Display for Shown {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let v = self.0;
        let a = v.abs();
        if a != 0.0 && a.is_finite() && !(1e-4..1e9).contains(&a) {
            write!(f, "{v:e}")
        } else {
            write!(f, "{v}")
        }
    }
}

/// A vehicle or road parameter that cannot be used.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ParamError {
    /// The name is not a parameter of the model.
    #[error(
        "unknown vehicle parameter `{name}`: expected one of m_b, m_c1, m_c2, j_bx, j_by, j_c1, j_c2, k_tf, k_tr, c_tf, c_tr, k_lf, k_lr, c_lf, c_lr, a1, a2, b, c"
    )]
    UnknownParameter {
        /// The name that was given.
        name: String,
    },
    /// The value lies outside the physical range of the parameter.
    #[error("vehicle parameter `{name}` = {} {unit}: expected {expected}", Shown(*value))]
    OutOfRange {
        /// Parameter symbol.
        name: &'static str,
        /// Offending value.
        value: f64,
        /// SI unit of the parameter.
        unit: &'static str,
        /// What would have been accepted.
        expected: &'static str,
    },
    /// A road or run setting outside its physical range.
    #[error("`{name}` = {}: expected {expected}", Shown(*value))]
    Setting {
        /// Name of the setting, e.g. `wavelength_m`.
        name: &'static str,
        /// Offending value.
        value: f64,
        /// What would have been accepted.
        expected: &'static str,
    },
}

/// The limit of [`SolveError::TooManyEvents`] split into the setting and the kinks' share
/// (empty without kinks): " (100000 of the setting and 8 for the road's 1 kink, ...)".
fn kink_share(limit: usize, kinks: usize) -> String {
    if kinks == 0 {
        return String::new();
    }
    let plural = if kinks == 1 { "" } else { "s" };
    format!(
        " ({} of the setting max_events and {} for the road's {kinks} kink{plural}, two switches per wheel at each)",
        limit.saturating_sub(8 * kinks),
        8 * kinks
    )
}

/// Why a simulation could not be completed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SolveError {
    /// Contact switched so often that the solver would not advance (chattering).
    #[error(
        "contact chattering at t = {t_s} s: more than {max_events} contact events within {window_s} s of simulated time{}; the contact model has no unique solution here",
        kink_share(*max_events, *kinks)
    )]
    TooManyEvents {
        /// Time of the last event [s].
        t_s: f64,
        /// The event limit that was hit, per window: the setting `max_events` plus 8 per kink.
        max_events: usize,
        /// The window of simulated time the limit applies to [s].
        window_s: f64,
        /// The road's kinks, each of which may switch every wheel twice on top of the setting.
        kinks: usize,
    },
    /// The state became NaN or infinite.
    #[error(
        "the state became non-finite at t = {t_s} s: check the vehicle parameters and the road"
    )]
    NonFinite {
        /// Time at which it was detected [s].
        t_s: f64,
    },
    /// The linear algebra used to prepare the integrator failed.
    #[error("could not prepare the propagator of contact state {state:04b}: {reason}")]
    Setup {
        /// Contact state as bits, wheel 1 in the lowest bit.
        state: u8,
        /// What failed.
        reason: &'static str,
    },
    /// The stop flag given to [`crate::Solver::set_stop`] was raised: the run was abandoned
    /// unfinished (it has no result; compute it again to get one).
    #[error("stopped at t = {t_s} s before the run was finished")]
    Stopped {
        /// Simulated time reached [s].
        t_s: f64,
    },
    /// Invalid settings or run description.
    #[error(transparent)]
    Param(#[from] ParamError),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_in_messages_stay_short() {
        let shown = |v: f64| Shown(v).to_string();
        assert_eq!(shown(1e-300), "1e-300");
        assert_eq!(shown(1e308), "1e308");
        assert_eq!(shown(-2.5e10), "-2.5e10");
        assert_eq!(shown(0.065), "0.065");
        assert_eq!(shown(86400.0), "86400");
        assert_eq!(shown(0.0), "0");
        assert_eq!(shown(f64::NAN), "NaN");
        let e = ParamError::Setting {
            name: "band_cycles_per_m[0]",
            value: 1e-300,
            expected: "x",
        };
        assert_eq!(e.to_string(), "`band_cycles_per_m[0]` = 1e-300: expected x");
    }
}

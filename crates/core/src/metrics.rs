//! What one run reports (MODEL.md section 8), and its flat column layout for tables.
//!
//! Per wheel: total time of loss of contact `T_LC` measured between located contact switches,
//! lift-off count, longest flight, first lift-off time, peak reaction force, static load,
//! dynamic load coefficient (RMS dynamic tyre load over static load) and peak load ratio,
//! suspension stroke extremes, dynamic tyre load. Body: peak and RMS vertical
//! acceleration, peak pitch and roll; ISO 2631-1 ride metrics when requested. Solver statistics.

pub use crate::ride::{RideMetrics, TyreLoadMetrics};

/// Results for one wheel.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WheelMetrics {
    /// Total time with `Rbar_j < 0` over `[0, t_max]` [s].
    pub t_lc_s: f64,
    /// Number of separate lift-offs.
    pub lift_offs: u32,
    /// Longest single flight [s] (0 when the wheel never lifts).
    pub longest_flight_s: f64,
    /// Time of the first lift-off [s], `None` if the wheel never lifts.
    pub first_lift_off_s: Option<f64>,
    /// Peak road reaction force `max R_Dj` [N].
    pub r_max_n: f64,
    /// Static road reaction `R_Dj,static` [N].
    pub static_load_n: f64,
    /// Dynamic load coefficient: RMS of the dynamic tyre load `R_Dj - R_Dj,static` over the
    /// run divided by the static load [-] (the literature's DLC).
    pub dynamic_load_coefficient: f64,
    /// Peak load ratio `max R_Dj / R_Dj,static` [-].
    pub peak_load_ratio: f64,
    /// Largest suspension stroke `z_{j+4} - z_j` [m] (compression positive).
    pub stroke_max_m: f64,
    /// Smallest suspension stroke `z_{j+4} - z_j` [m].
    pub stroke_min_m: f64,
}

/// Results for the body.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BodyMetrics {
    /// Peak absolute vertical acceleration of the body centre of mass [m/s^2].
    pub accel_peak_m_per_s2: f64,
    /// RMS vertical acceleration of the body centre of mass over `[0, t_max]` [m/s^2].
    pub accel_rms_m_per_s2: f64,
    /// Peak absolute pitch angle, measured from the natural position [rad].
    pub pitch_peak_rad: f64,
    /// Peak absolute roll angle [rad].
    pub roll_peak_rad: f64,
}

/// Work counters of the solver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SolverStats {
    /// Integration steps taken (full and partial).
    pub steps: u64,
    /// Right-hand-side evaluations (`x' = A x + B u + g`, including Taylor terms).
    pub rhs_evals: u64,
    /// Evaluations of a road profile under one wheel.
    pub road_evals: u64,
    /// Contact switches (lift-offs plus touch-downs).
    pub events: u64,
    /// Propagators (matrix exponentials) computed for this run.
    pub propagators_built: u64,
}

/// Energy bookkeeping of one run [J], filled when the energy audit is switched on.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EnergyAudit {
    /// Work done by the road on the tyres, `∫ Σ R_Dj z_Dj' dt`.
    pub road_work_j: f64,
    /// Energy dissipated in the suspension dampers.
    pub suspension_dissipation_j: f64,
    /// Energy dissipated in the tyre dampers (while in contact).
    pub tyre_dissipation_j: f64,
    /// Change of kinetic energy.
    pub kinetic_change_j: f64,
    /// Change of potential energy (gravity, suspension springs, tyre springs in contact).
    pub potential_change_j: f64,
    /// Tyre spring energy released at lift-offs minus that taken up at touch-downs.
    pub switch_release_j: f64,
}

impl EnergyAudit {
    /// `road work - (dissipation + change of mechanical energy + switch release)`; zero up to
    /// solver accuracy.
    pub fn residual_j(&self) -> f64 {
        self.road_work_j
            - (self.suspension_dissipation_j
                + self.tyre_dissipation_j
                + self.kinetic_change_j
                + self.potential_change_j
                + self.switch_release_j)
    }
}

/// Everything one simulation reports.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RunResult {
    /// Per wheel, index 0..4 = wheels 1..4.
    pub wheels: [WheelMetrics; 4],
    /// Body motion.
    pub body: BodyMetrics,
    /// Solver work.
    pub stats: SolverStats,
    /// Energy audit, when requested.
    pub energy: Option<EnergyAudit>,
    /// Contact events in time order.
    pub events: Vec<ContactEvent>,
    /// Dynamic tyre load per wheel.
    pub tyre: [TyreLoadMetrics; 4],
    /// Ride metrics, when requested.
    pub ride: Option<RideMetrics>,
}

/// A located contact switch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactEvent {
    /// Time of the switch [s].
    pub t_s: f64,
    /// Wheel index 0..4.
    pub wheel: usize,
    /// `true` for a lift-off, `false` for a touch-down.
    pub lift_off: bool,
    /// Bound on the location error of the root [s]: `|Rbar_j| / |dRbar_j/dt|` at `t_s` on the
    /// step's dense output (0 for a switch at a road kink, where `Rbar_j` jumps).
    pub uncertainty_s: f64,
}

/// Type of a result column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColumnKind {
    /// 64-bit float.
    F64,
    /// 32-bit unsigned count.
    U32,
    /// 64-bit unsigned count.
    U64,
}

/// A column of the flat result table.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Column {
    /// Name with unit suffix, e.g. `t_lc_1_s`.
    pub name: String,
    /// Unit, `""` for dimensionless or counts.
    pub unit: &'static str,
    /// Value type.
    pub kind: ColumnKind,
    /// One-line meaning.
    pub doc: String,
}

/// A value of a result column; `None` means null (e.g. no lift-off).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    /// Float, possibly null.
    F64(Option<f64>),
    /// Count.
    U32(u32),
    /// Count.
    U64(u64),
}

type WheelField = (
    &'static str,
    &'static str,
    &'static str,
    ColumnKind,
    fn(&WheelMetrics) -> Value,
);

const WHEEL_FIELDS: [WheelField; 10] = [
    (
        "t_lc",
        "s",
        "total time of loss of contact",
        ColumnKind::F64,
        |w| Value::F64(Some(w.t_lc_s)),
    ),
    (
        "lift_offs",
        "",
        "number of separate lift-offs",
        ColumnKind::U32,
        |w| Value::U32(w.lift_offs),
    ),
    (
        "longest_flight",
        "s",
        "longest single flight",
        ColumnKind::F64,
        |w| Value::F64(Some(w.longest_flight_s)),
    ),
    (
        "first_lift_off",
        "s",
        "time of the first lift-off (null if none)",
        ColumnKind::F64,
        |w| Value::F64(w.first_lift_off_s),
    ),
    (
        "r_max",
        "n",
        "peak road reaction force",
        ColumnKind::F64,
        |w| Value::F64(Some(w.r_max_n)),
    ),
    (
        "static_load",
        "n",
        "static road reaction",
        ColumnKind::F64,
        |w| Value::F64(Some(w.static_load_n)),
    ),
    (
        "dlc",
        "",
        "dynamic load coefficient, RMS dynamic tyre load over static load",
        ColumnKind::F64,
        |w| Value::F64(Some(w.dynamic_load_coefficient)),
    ),
    (
        "peak_load_ratio",
        "",
        "peak road reaction over static load",
        ColumnKind::F64,
        |w| Value::F64(Some(w.peak_load_ratio)),
    ),
    (
        "stroke_max",
        "m",
        "largest suspension stroke (compression positive)",
        ColumnKind::F64,
        |w| Value::F64(Some(w.stroke_max_m)),
    ),
    (
        "stroke_min",
        "m",
        "smallest suspension stroke",
        ColumnKind::F64,
        |w| Value::F64(Some(w.stroke_min_m)),
    ),
];

type TyreField = (
    &'static str,
    &'static str,
    &'static str,
    fn(&TyreLoadMetrics) -> Option<f64>,
);

const TYRE_FIELDS: [TyreField; 7] = [
    (
        "dyn_load_rms",
        "n",
        "RMS of the dynamic tyre load R_D - R_static",
        |t| Some(t.dyn_load_rms_n),
    ),
    ("dyn_load_min", "n", "smallest dynamic tyre load", |t| {
        Some(t.dyn_load_min_n)
    }),
    ("dyn_load_max", "n", "largest dynamic tyre load", |t| {
        Some(t.dyn_load_max_n)
    }),
    (
        "contact_fraction",
        "",
        "fraction of the run in contact",
        |t| Some(t.contact_fraction),
    ),
    (
        "ss_dyn_load_rms",
        "n",
        "steady state: RMS dynamic tyre load over whole road cycles (null without a `ride` block, off a periodic road, or with no whole road cycle after `settle_s`)",
        |t| t.ss_dyn_load_rms_n,
    ),
    (
        "ss_r_max",
        "n",
        "steady state: peak road reaction force over whole road cycles (null without a `ride` block, off a periodic road, or with no whole road cycle after `settle_s`)",
        |t| t.ss_r_max_n,
    ),
    (
        "ss_t_lc_per_cycle",
        "s",
        "steady state: loss of contact per road cycle (null without a `ride` block, off a periodic road, or with no whole road cycle after `settle_s`)",
        |t| t.ss_t_lc_per_cycle_s,
    ),
];

type RideField = (
    &'static str,
    &'static str,
    &'static str,
    fn(&RideMetrics) -> Option<f64>,
);

const RIDE_FIELDS: [RideField; 8] = [
    (
        "wk_rms_cog_m_per_s2",
        "m/s^2",
        "ISO 2631-1 Wk-weighted RMS vertical acceleration at the body centre of mass",
        |r| Some(r.wk_rms_cog_m_per_s2),
    ),
    (
        "wk_rms_seat_m_per_s2",
        "m/s^2",
        "ISO 2631-1 Wk-weighted RMS vertical acceleration at the seat point",
        |r| Some(r.wk_rms_seat_m_per_s2),
    ),
    (
        "vdv_cog_m_per_s1_75",
        "m/s^1.75",
        "vibration dose value at the body centre of mass",
        |r| Some(r.vdv_cog_m_per_s1_75),
    ),
    (
        "vdv_seat_m_per_s1_75",
        "m/s^1.75",
        "vibration dose value at the seat point",
        |r| Some(r.vdv_seat_m_per_s1_75),
    ),
    (
        "crest_factor_cog",
        "",
        "crest factor of the Wk-weighted acceleration at the centre of mass",
        |r| Some(r.crest_factor_cog),
    ),
    (
        "crest_factor_seat",
        "",
        "crest factor of the Wk-weighted acceleration at the seat point",
        |r| Some(r.crest_factor_seat),
    ),
    (
        "ss_wk_rms_cog_m_per_s2",
        "m/s^2",
        "steady state: Wk RMS at the centre of mass over whole road cycles",
        |r| r.ss_wk_rms_cog_m_per_s2,
    ),
    (
        "ss_wk_rms_seat_m_per_s2",
        "m/s^2",
        "steady state: Wk RMS at the seat over whole road cycles",
        |r| r.ss_wk_rms_seat_m_per_s2,
    ),
];

type BodyField = (
    &'static str,
    &'static str,
    &'static str,
    fn(&BodyMetrics) -> f64,
);

const BODY_FIELDS: [BodyField; 4] = [
    (
        "body_accel_peak_m_per_s2",
        "m/s^2",
        "peak absolute vertical acceleration of the body centre of mass",
        |b| b.accel_peak_m_per_s2,
    ),
    (
        "body_accel_rms_m_per_s2",
        "m/s^2",
        "RMS vertical acceleration of the body centre of mass",
        |b| b.accel_rms_m_per_s2,
    ),
    (
        "body_pitch_peak_rad",
        "rad",
        "peak absolute body pitch from the natural position",
        |b| b.pitch_peak_rad,
    ),
    (
        "body_roll_peak_rad",
        "rad",
        "peak absolute body roll",
        |b| b.roll_peak_rad,
    ),
];

type StatField = (&'static str, &'static str, fn(&SolverStats) -> u64);

const STAT_FIELDS: [StatField; 4] = [
    ("solver_steps", "integration steps", |s| s.steps),
    ("solver_rhs_evals", "right-hand-side evaluations", |s| {
        s.rhs_evals
    }),
    ("solver_road_evals", "road profile evaluations", |s| {
        s.road_evals
    }),
    ("solver_events", "located contact switches", |s| s.events),
];

fn unit_name(suffix: &'static str) -> &'static str {
    match suffix {
        "n" => "N",
        other => other,
    }
}

/// Appends `stem_1_suffix .. stem_4_suffix` (or `stem_1 ..` without a unit).
fn per_wheel_columns(
    out: &mut Vec<Column>,
    stem: &str,
    suffix: &'static str,
    doc: &str,
    kind: ColumnKind,
) {
    for (j, wheel) in crate::model::WHEEL_NAMES.iter().enumerate() {
        let name = if suffix.is_empty() {
            format!("{stem}_{}", j + 1)
        } else {
            format!("{stem}_{}_{suffix}", j + 1)
        };
        out.push(Column {
            name,
            unit: unit_name(suffix),
            kind,
            doc: format!("{doc}, wheel {} ({wheel})", j + 1),
        });
    }
}

impl RunResult {
    /// The flat columns of a run result, in table order: per-wheel fields grouped by
    /// quantity (`t_lc_1_s .. t_lc_4_s`, `lift_offs_1 .. lift_offs_4`, ...), body, solver.
    pub fn columns() -> Vec<Column> {
        let mut out = Vec::new();
        for (stem, suffix, doc, kind, _) in WHEEL_FIELDS {
            per_wheel_columns(&mut out, stem, suffix, doc, kind);
        }
        for (stem, suffix, doc, _) in TYRE_FIELDS {
            per_wheel_columns(&mut out, stem, suffix, doc, ColumnKind::F64);
        }
        for (name, unit, doc, _) in RIDE_FIELDS.iter().copied() {
            out.push(Column {
                name: name.to_owned(),
                unit,
                kind: ColumnKind::F64,
                doc: format!("{doc} (null unless the study asks for ride metrics)"),
            });
        }
        for (name, unit, doc, _) in BODY_FIELDS {
            out.push(Column {
                name: name.to_owned(),
                unit,
                kind: ColumnKind::F64,
                doc: doc.to_owned(),
            });
        }
        for (name, doc, _) in STAT_FIELDS {
            out.push(Column {
                name: name.to_owned(),
                unit: "",
                kind: ColumnKind::U64,
                doc: doc.to_owned(),
            });
        }
        out
    }

    /// Values in the order of [`RunResult::columns`].
    pub fn values(&self) -> Vec<Value> {
        let mut out = Vec::new();
        for (_, _, _, _, get) in WHEEL_FIELDS {
            for w in &self.wheels {
                out.push(get(w));
            }
        }
        for (_, _, _, get) in TYRE_FIELDS {
            for t in &self.tyre {
                out.push(Value::F64(get(t)));
            }
        }
        for (_, _, _, get) in RIDE_FIELDS {
            out.push(Value::F64(self.ride.as_ref().and_then(get)));
        }
        for (_, _, _, get) in BODY_FIELDS {
            out.push(Value::F64(Some(get(&self.body))));
        }
        for (_, _, get) in STAT_FIELDS {
            out.push(Value::U64(get(&self.stats)));
        }
        out
    }

    /// Whether every float the run reports is finite.
    pub fn is_finite(&self) -> bool {
        self.values().iter().all(|v| match v {
            Value::F64(Some(x)) => x.is_finite(),
            _ => true,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_and_values_line_up_and_carry_units() {
        let cols = RunResult::columns();
        let vals = RunResult::default().values();
        assert_eq!(cols.len(), vals.len());
        assert_eq!(cols[0].name, "t_lc_1_s");
        assert_eq!(cols[4].name, "lift_offs_1");
        assert!(cols.iter().any(|c| c.name == "r_max_4_n" && c.unit == "N"));
        for (c, v) in cols.iter().zip(&vals) {
            let ok = matches!(
                (c.kind, v),
                (ColumnKind::F64, Value::F64(_))
                    | (ColumnKind::U32, Value::U32(_))
                    | (ColumnKind::U64, Value::U64(_))
            );
            assert!(ok, "{}", c.name);
        }
    }
}

//! One run's result as exact bits, for the examples that diff two builds (`dump_results`,
//! `profile_iso bits`): every result column, the solver statistics, the events and the
//! energy audit, each line prefixed by the run's label.

use ridesweep_core::{RunResult, Value};

/// The bits of `x` in hexadecimal.
pub fn bits(x: f64) -> String {
    format!("{:016x}", x.to_bits())
}

/// Prints the `values`, `stats`, `events` (time, wheel, lift-off, uncertainty) and, when
/// audited, `energy` lines of `r`.
pub fn print_result(label: &str, r: &RunResult) {
    let values: Vec<String> = r
        .values()
        .into_iter()
        .map(|v| match v {
            Value::F64(Some(x)) => bits(x),
            Value::F64(None) => "null".to_owned(),
            Value::U32(n) => n.to_string(),
            Value::U64(n) => n.to_string(),
        })
        .collect();
    println!("{label}: values {}", values.join(" "));
    println!("{label}: stats {:?}", r.stats);
    let events: Vec<String> = r
        .events
        .iter()
        .map(|e| {
            format!(
                "{}:{}:{}:{}",
                bits(e.t_s),
                e.wheel,
                e.lift_off,
                bits(e.uncertainty_s)
            )
        })
        .collect();
    println!("{label}: events {}", events.join(" "));
    if let Some(e) = &r.energy {
        println!("{label}: energy {e:?}");
    }
}

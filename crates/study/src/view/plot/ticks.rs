//! Tick labels that fit: engineering notation for large values (`600k`, not `600000.0`) with
//! as many decimals as the tick step needs, and a tick count thinned until the widest label,
//! measured with the figure's font, fits its slot with a gap.

use plotters::style::TextStyle;

use super::layout::text_font;

/// Font size of tick labels [px].
pub(crate) const TICK_FONT: u32 = 14;
/// Least empty space between two tick labels [px].
pub(crate) const TICK_GAP_PX: u32 = 18;

/// How to write the ticks of one axis: a power of 1000 with its suffix and the decimals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct TickFormat {
    scale: f64,
    suffix: &'static str,
    decimals: usize,
    /// Whether the axis stays below 0.001, where a fine step is written with exponents.
    tiny: bool,
}

impl TickFormat {
    /// The format for ticks about `step` apart on an axis reaching `max_abs`.
    pub(crate) fn new(max_abs: f64, step: f64) -> Self {
        let (scale, suffix) = if max_abs >= 1e9 {
            (1e9, "G")
        } else if max_abs >= 1e6 {
            (1e6, "M")
        } else if max_abs >= 1e4 {
            (1e3, "k")
        } else {
            (1.0, "")
        };
        let s = (step / scale).abs();
        let decimals = if s > 0.0 && s.is_finite() {
            (-s.log10().floor()).clamp(0.0, 15.0) as usize
        } else {
            0
        };
        Self {
            scale,
            suffix,
            decimals,
            tiny: max_abs < 1e-3,
        }
    }

    /// The label of `v`: `600k`, `1.5M`, `0.065`, `40`, `-2.5e-7` (steps below 0.0001 on
    /// values below 0.001; `89.89983` stays decimal, it read `8.989983e1`); `-0` written `0`.
    pub(crate) fn label(&self, v: f64) -> String {
        if self.decimals > 4 && self.scale == 1.0 && self.tiny {
            if v.abs() < 1e-300 || (v.abs() < 1e-9 * 10f64.powi(-(self.decimals as i32))) {
                return "0".to_owned();
            }
            // As many mantissa digits as the step needs below the value's own power of ten.
            let p = v.abs().log10().floor() as i32;
            let digits = (p + self.decimals as i32).clamp(0, 6) as usize;
            let s = format!("{v:.digits$e}");
            let (mantissa, exp) = s.split_once('e').unwrap_or((&s, "0"));
            let mantissa = if mantissa.contains('.') {
                mantissa.trim_end_matches('0').trim_end_matches('.')
            } else {
                mantissa
            };
            return format!("{mantissa}e{exp}");
        }
        let m = v / self.scale;
        let mut s = format!("{m:.*}", self.decimals);
        if s.contains('.') {
            s = s.trim_end_matches('0').trim_end_matches('.').to_owned();
        }
        if s == "-0" || s == "0" {
            return "0".to_owned();
        }
        format!("{s}{}", self.suffix)
    }

    /// The number a label of this format stands for (`"60k"` -> 60000), `None` for text it
    /// did not write.
    fn value_of(&self, label: &str) -> Option<f64> {
        let digits = label.strip_suffix(self.suffix).unwrap_or(label);
        let scale = if digits.contains('e') {
            1.0
        } else {
            self.scale
        };
        digits.parse::<f64>().ok().map(|m| m * scale)
    }

    /// Whether the label of `v` stands for `v` itself (to 1e-9 relative).
    fn is_exact(&self, v: f64) -> bool {
        self.value_of(&self.label(v))
            .is_some_and(|w| (w - v).abs() <= 1e-9 * v.abs().max(1e-300))
    }
}

/// Labels of the category values `values` (a heat map's cells): in the engineering format of
/// their step (`150k`, `0.065`), with as many decimals as it takes for every label to stand for
/// its value exactly (`0.04`, `0.065`; `47.5`, not `48`), at most 15; trailing zeros dropped,
/// so each label is the shortest decimal of its value at the common scale.
pub(crate) fn exact_labels(values: &[f64]) -> Vec<String> {
    let finite = || values.iter().copied().filter(|v| v.is_finite());
    let max_abs = finite().map(f64::abs).fold(0.0, f64::max);
    let mut sorted: Vec<f64> = finite().collect();
    sorted.sort_by(f64::total_cmp);
    let step = sorted
        .windows(2)
        .map(|p| p[1] - p[0])
        .filter(|d| *d > 0.0)
        .fold(f64::INFINITY, f64::min);
    let mut f = TickFormat::new(max_abs, if step.is_finite() { step } else { 1.0 });
    while f.decimals < 15 && !finite().all(|v| f.is_exact(v)) {
        f.decimals += 1;
    }
    values.iter().map(|v| f.label(*v)).collect()
}

/// Width and height of `text` in the tick font [px].
pub(crate) fn text_size(text: &str, size: u32) -> (u32, u32) {
    let style: TextStyle = text_font(size);
    style
        .font
        .box_size(text)
        .unwrap_or((8 * text.len() as u32, size))
}

/// The finest step of 1, 2 or 5 times a power of ten that puts at most `n` ticks in
/// `[lo, hi]` (what plotters chooses for `x_labels(n)`), and those ticks.
pub(crate) fn nice_ticks(lo: f64, hi: f64, n: usize) -> (f64, Vec<f64>) {
    let span = hi - lo;
    if span.is_nan() || span <= 0.0 || !span.is_finite() {
        return (1.0, vec![lo]);
    }
    let n = n.max(1);
    let mut p = 10f64.powf((span / n as f64).log10().floor() - 1.0);
    loop {
        for m in [1.0, 2.0, 5.0] {
            let step = m * p;
            let first = (lo / step - 1e-9).ceil();
            let last = (hi / step + 1e-9).floor();
            let count = (last - first + 1.0).max(0.0) as usize;
            if count <= n {
                let ticks = (0..count).map(|i| (first + i as f64) * step).collect();
                return (step, ticks);
            }
        }
        p *= 10.0;
    }
}

/// Ticks of `[lo, hi]` and their format such that the labels fit `axis_px` pixels: along x
/// (`horizontal`) the widest label plus a gap per tick, along y the label height plus a gap.
/// Returns the tick count to ask plotters for and the format.
pub(crate) fn fit_ticks(lo: f64, hi: f64, axis_px: u32, horizontal: bool) -> (usize, TickFormat) {
    let max_abs = lo.abs().max(hi.abs());
    let mut n = 11usize;
    loop {
        let (step, ticks) = nice_ticks(lo, hi, n);
        let f = TickFormat::new(max_abs, step);
        let widest = ticks
            .iter()
            .map(|&v| {
                let (w, h) = text_size(&f.label(v), TICK_FONT);
                if horizontal { w } else { h }
            })
            .max()
            .unwrap_or(0);
        let slot = axis_px / ticks.len().max(1) as u32;
        if n <= 2 || widest + TICK_GAP_PX <= slot {
            return (n, f);
        }
        n -= 1;
    }
}

/// Keeps every `k`-th of `n` category ticks so that labels of width `widest` fit `axis_px`.
pub(crate) fn category_stride(n: usize, widest: u32, axis_px: u32) -> usize {
    let mut k = 1;
    while k < n && (n.div_ceil(k) as u32) * (widest + TICK_GAP_PX) > axis_px {
        k += 1;
    }
    k
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn large_values_in_engineering_notation() {
        let f = TickFormat::new(700_000.0, 50_000.0);
        assert_eq!(f.label(650_000.0), "650k");
        let f = TickFormat::new(700_000.0, 25_000.0);
        assert_eq!(f.label(625_000.0), "625k");
        let f = TickFormat::new(2.5e6, 5e5);
        assert_eq!(f.label(1.5e6), "1.5M");
        assert_eq!(f.label(0.0), "0", "no unit prefix on zero");
        let f = TickFormat::new(0.1, 0.005);
        assert_eq!(f.label(0.065), "0.065");
        assert_eq!(f.label(-0.0), "0");
        assert_eq!(TickFormat::new(90.0, 10.0).label(40.0), "40");
        // Audit errors of a few 1e-7 s: exponents, not a column of zeros.
        let f = TickFormat::new(6e-7, 1e-7);
        assert_eq!(f.label(5e-7), "5e-7");
        assert_eq!(f.label(-2e-7), "-2e-7");
        assert_eq!(f.label(0.0), "0");
        let f = TickFormat::new(3e-5, 5e-6);
        assert_eq!(f.label(2.5e-5), "2.5e-5");
        assert_eq!(TickFormat::new(0.01, 0.0005).label(0.0015), "0.0015");
        assert_eq!(TickFormat::new(3e-4, 5e-5).label(2.5e-4), "2.5e-4");
        // The cells of a heat map over 50 speeds from 40 to 90 km/h, six decimals to be
        // exact: decimal, as the other labels (they read `8.989983e1`, found by a review).
        let speeds: Vec<f64> = (0..50).map(|i| 40.0 + 50.0 * f64::from(i) / 49.0).collect();
        let labels = exact_labels(&speeds);
        assert!(labels.iter().all(|l| !l.contains('e')), "{labels:?}");
        assert_eq!(labels[49], "90");
        assert_eq!(labels[1], "41.02040816");
        // An axis that reaches 0.002 with a step of 5e-5: one format, decimals.
        let f = TickFormat::new(0.002, 5e-5);
        assert_eq!(
            (f.label(5e-4), f.label(1.05e-3)),
            ("0.0005".into(), "0.00105".into())
        );
    }

    #[test]
    fn steps_are_nice_and_ticks_thin_out() {
        assert_eq!(
            nice_ticks(0.0, 100.0, 11),
            (10.0, (0..=10).map(|i| f64::from(i) * 10.0).collect())
        );
        assert_eq!(nice_ticks(0.0, 0.08, 10).1.len(), 9);
        assert!((nice_ticks(150_000.0, 350_000.0, 6).0 - 50_000.0).abs() < 1e-6);
        // Ten labels of 150k .. 350k do not fit 150 px; fewer do.
        let (n, _) = fit_ticks(150_000.0, 350_000.0, 150, true);
        assert!(n < 10, "{n}");
        assert_eq!(category_stride(20, 40, 1200), 1);
        assert_eq!(category_stride(20, 40, 300), 4);
    }

    #[test]
    fn category_labels_state_each_value_exactly() {
        assert_eq!(exact_labels(&[0.04, 0.065]), ["0.04", "0.065"]);
        assert_eq!(
            exact_labels(&[45.0, 47.5, 50.0, 52.5, 55.0]),
            ["45", "47.5", "50", "52.5", "55"]
        );
        assert_eq!(
            exact_labels(&[150_000.0, 246_000.0, 300_000.0]),
            ["150k", "246k", "300k"]
        );
        assert_eq!(exact_labels(&[233_700.0, 246_000.0]), ["233.7k", "246k"]);
        assert_eq!(exact_labels(&[1.0, 2.0, 3.0]), ["1", "2", "3"]);
        assert_eq!(exact_labels(&[2.5e-5, 3e-5]), ["2.5e-5", "3e-5"]);
        assert_eq!(exact_labels(&[7.0]), ["7"]);
    }
}

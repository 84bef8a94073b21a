//! Lines of many points: decimation that keeps every peak, and thick lines drawn in pieces.

use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

/// Most points drawn per line; longer series are reduced to the minimum and maximum of each
/// of this many buckets, which keeps every peak.
pub(crate) const MAX_LINE_POINTS: usize = 4000;

/// Reduces `(x, y)` to at most about `max` points, keeping each bucket's minimum and maximum.
pub(crate) fn decimate(x: &[f64], y: &[f64], max: usize) -> Vec<(f64, f64)> {
    let n = x.len().min(y.len());
    decimate_by(n, |k| (x[k], y[k]), max)
}

/// [`decimate`] of points given as pairs (ordered by x).
pub(crate) fn decimate_points(points: &[(f64, f64)], max: usize) -> Vec<(f64, f64)> {
    decimate_by(points.len(), |k| points[k], max)
}

/// The points `at(0..n)` reduced to the first minimum and maximum of each of `max / 2`
/// buckets of consecutive points, in their order; all of them when `n <= max`.
fn decimate_by(n: usize, at: impl Fn(usize) -> (f64, f64), max: usize) -> Vec<(f64, f64)> {
    if n <= max {
        return (0..n).map(at).collect();
    }
    let buckets = (max / 2).max(1);
    let size = n.div_ceil(buckets);
    let mut out = Vec::with_capacity(2 * buckets + 1);
    for start in (0..n).step_by(size) {
        let end = (start + size).min(n);
        let (mut lo, mut hi) = (start, start);
        for k in start..end {
            let y = at(k).1;
            if y < at(lo).1 {
                lo = k;
            }
            if y > at(hi).1 {
                hi = k;
            }
        }
        let (a, b) = if lo <= hi { (lo, hi) } else { (hi, lo) };
        out.push(at(a));
        if b != a {
            out.push(at(b));
        }
    }
    out
}

/// Splits a polyline where it turns back sharply (in pixels), and drops points that fall on
/// the pixel of the point before. plotters draws a thick polyline as one polygon whose inner
/// corners run far out at acute turns (a spike of `R_D` would grow a needle across the
/// plot); pieces that meet at those turns keep the line exact.
pub(crate) fn line_pieces<DB: DrawingBackend>(
    chart: &ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    points: &[(f64, f64)],
) -> Vec<Vec<(f64, f64)>> {
    let mut pieces: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    let mut last_px: Option<(i32, i32)> = None;
    let mut last_dir: Option<(f64, f64)> = None;
    for p in points {
        let q = chart.backend_coord(p);
        if let Some(l) = last_px {
            if q == l {
                continue;
            }
            let (dx, dy) = (f64::from(q.0 - l.0), f64::from(q.1 - l.1));
            let n = dx.hypot(dy);
            let dir = (dx / n, dy / n);
            if let Some(d) = last_dir
                && d.0 * dir.0 + d.1 * dir.1 < -0.5
            {
                let corner = *pieces
                    .last()
                    .and_then(|piece| piece.last())
                    .expect("a turn follows a point");
                pieces.push(vec![corner]);
            }
            last_dir = Some(dir);
        }
        pieces.last_mut().expect("one piece at least").push(*p);
        last_px = Some(q);
    }
    pieces
}

/// Draws a thick line in pieces (see [`line_pieces`]); the last piece carries the label.
macro_rules! thick_line {
    ($chart:expr, $points:expr, $style:expr) => {{
        let mut pieces = line_pieces(&$chart, &$points);
        let last = pieces.pop().unwrap_or_default();
        for piece in pieces {
            $chart.draw_series(LineSeries::new(piece, $style))?;
        }
        $chart.draw_series(LineSeries::new(last, $style))?
    }};
}

/// Like [`thick_line!`], dashed.
macro_rules! thick_dashed_line {
    ($chart:expr, $points:expr, $style:expr) => {{
        let mut pieces = line_pieces(&$chart, &$points);
        let last = pieces.pop().unwrap_or_default();
        for piece in pieces {
            $chart.draw_series(DashedLineSeries::new(piece, 7, 5, $style))?;
        }
        $chart.draw_series(DashedLineSeries::new(last, 7, 5, $style))?
    }};
}
pub(crate) use {thick_dashed_line, thick_line};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_keeps_peaks() {
        let x: Vec<f64> = (0..10_000).map(f64::from).collect();
        let mut y = vec![0.0; 10_000];
        y[4321] = 5.0;
        let d = decimate(&x, &y, 100);
        assert!(d.len() <= 102);
        assert!(d.contains(&(4321.0, 5.0)));
    }

    #[test]
    fn decimated_pairs_keep_both_extremes_in_order() {
        let pts: Vec<(f64, f64)> = (0..1_000_000)
            .map(|k| (f64::from(k), (f64::from(k) * 1e-3).sin()))
            .collect();
        let mut spiky = pts.clone();
        spiky[777_777].1 = -9.0;
        spiky[123_456].1 = 7.0;
        let d = decimate_points(&spiky, 4000);
        assert!(d.len() <= 4001, "{} points", d.len());
        assert!(d.contains(&(777_777.0, -9.0)) && d.contains(&(123_456.0, 7.0)));
        assert!(d.windows(2).all(|w| w[0].0 < w[1].0), "x stays ordered");
        // Short curves are drawn as they are.
        assert_eq!(decimate_points(&pts[..4000], 4000), pts[..4000].to_vec());
    }
}

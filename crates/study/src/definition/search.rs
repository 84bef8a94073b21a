//! Critical-speed search: the lowest speed in a range at which each wheel first loses contact.
//!
//! The range `[lo, hi]` is scanned at `scan_points` evenly spaced speeds; for each wheel the
//! first scanned speed with a lift-off brackets the onset together with the scanned speed
//! before it, and bisection narrows the bracket until it is at most `tolerance_kmh` wide. The
//! result is the upper end of the final bracket: a speed at which the wheel was seen to lift,
//! at most `tolerance_kmh` above the onset. A wheel that lifts already at `lo` reports `lo`;
//! one that never lifts in the scan reports `None`. Onsets narrower than the scan spacing
//! (a wheel that lifts between two scanned speeds but at neither) are not seen: raise
//! `scan_points` for such cases. [`CriticalSpeeds::scan_windows`] counts the runs of lifting
//! scan points: more than one says that lift-off stops and starts again along the range
//! (a pothole, a bump, a low sine road), where a window narrower than the spacing below the
//! result is likely.

//!
//! Pure: the simulation at a speed is the caller's closure ([`crate::execute::critical`] runs it).

/// One critical-speed search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CriticalSpeedSearch {
    /// Lower end of the speed range [km/h].
    pub lo_kmh: f64,
    /// Upper end of the speed range [km/h].
    pub hi_kmh: f64,
    /// Width of the final bracket [km/h].
    pub tolerance_kmh: f64,
    /// Speeds of the initial scan, ends included (at least 2).
    pub scan_points: usize,
}

/// What a search found.
#[derive(Debug, Clone, PartialEq)]
pub struct CriticalSpeeds {
    /// Per wheel, the critical speed [km/h], `None` when the wheel did not lift in the range.
    pub speed_kmh: [Option<f64>; 4],
    /// Simulations run.
    pub simulations: u32,
    /// Per wheel, the separate runs of consecutive scan points at which it lifted (0 when
    /// none did, 1 when lift-off holds from its onset on as far as the scan sees).
    pub scan_windows: [u32; 4],
}

impl CriticalSpeedSearch {
    /// Runs the search with `lifts(speed_kmh)`, which simulates at a speed and says which
    /// wheels lifted off at least once.
    pub fn run<E>(
        &self,
        mut lifts: impl FnMut(f64) -> Result<[bool; 4], E>,
    ) -> Result<CriticalSpeeds, E> {
        let n = self.scan_points.max(2);
        let mut seen: Vec<(f64, [bool; 4])> = Vec::new();
        let mut eval = |v: f64, seen: &mut Vec<(f64, [bool; 4])>| -> Result<[bool; 4], E> {
            if let Some((_, l)) = seen.iter().find(|(s, _)| s.to_bits() == v.to_bits()) {
                return Ok(*l);
            }
            let l = lifts(v)?;
            seen.push((v, l));
            Ok(l)
        };
        let speeds: Vec<f64> = (0..n)
            .map(|i| self.lo_kmh + (self.hi_kmh - self.lo_kmh) * i as f64 / (n - 1) as f64)
            .collect();
        let mut scan = Vec::with_capacity(n);
        for &v in &speeds {
            scan.push(eval(v, &mut seen)?);
        }
        let mut out = [None; 4];
        let scan_windows: [u32; 4] = std::array::from_fn(|j| {
            let starts = scan
                .iter()
                .enumerate()
                .filter(|&(i, l)| l[j] && (i == 0 || !scan[i - 1][j]))
                .count();
            starts as u32
        });
        for (j, slot) in out.iter_mut().enumerate() {
            let Some(first) = scan.iter().position(|l| l[j]) else {
                continue;
            };
            if first == 0 {
                *slot = Some(speeds[0]);
                continue;
            }
            let (mut a, mut b) = (speeds[first - 1], speeds[first]);
            while b - a > self.tolerance_kmh {
                let m = 0.5 * (a + b);
                if eval(m, &mut seen)?[j] {
                    b = m;
                } else {
                    a = m;
                }
            }
            *slot = Some(b);
        }
        Ok(CriticalSpeeds {
            speed_kmh: out,
            simulations: seen.len() as u32,
            scan_windows,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Lift-off in windows along the speed (a pothole: 7.5-9.7, 15.6-21.9 and 29.6-52 km/h
    /// in a review): the search reports the lowest onset it sees, and says that lift-off came
    /// and went along the scan.
    #[test]
    fn windows_of_lift_off_along_the_scan_are_counted() {
        let search = CriticalSpeedSearch {
            lo_kmh: 5.0,
            hi_kmh: 60.0,
            tolerance_kmh: 0.01,
            scan_points: 12,
        };
        let lifts = |v: f64| -> Result<[bool; 4], ()> {
            let window =
                (7.5..9.7).contains(&v) || (15.6..21.9).contains(&v) || (29.6..52.0).contains(&v);
            Ok([window, v >= 30.0, false, true])
        };
        let r = search.run(lifts).unwrap();
        assert_eq!(r.scan_windows, [2, 1, 0, 1]);
        let onset = r.speed_kmh[0].unwrap();
        assert!((15.6..15.61).contains(&onset), "{onset}");
        assert!((30.0..30.01).contains(&r.speed_kmh[1].unwrap()));
        assert_eq!((r.speed_kmh[2], r.speed_kmh[3]), (None, Some(5.0)));
    }
}

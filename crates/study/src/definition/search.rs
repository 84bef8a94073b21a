//! Critical-speed search: the lowest speed in a range at which each wheel first loses contact.
//!
//! The range `[lo, hi]` is scanned at `scan_points` evenly spaced speeds; for each wheel the
//! first scanned speed with a lift-off brackets the onset together with the scanned speed
//! before it, and bisection narrows the bracket until it is at most `tolerance_kmh` wide. The
//! result is the upper end of the final bracket: a speed at which the wheel was seen to lift,
//! at most `tolerance_kmh` above the onset. A wheel that lifts already at `lo` reports `lo`;
//! one that never lifts in the scan reports `None`. Onsets narrower than the scan spacing
//! (a wheel that lifts between two scanned speeds but at neither) are not seen: raise
//! `scan_points` for such cases.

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
        })
    }
}

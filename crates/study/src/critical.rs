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

#[cfg(test)]
mod tests {
    use super::*;
    use ridesweep_core::published::SINE_ROAD;
    use ridesweep_core::{Road, RunInput, Settings, Sine, Solver, Vehicle};

    #[test]
    fn bisection_finds_a_step_to_the_tolerance() {
        let search = CriticalSpeedSearch {
            lo_kmh: 10.0,
            hi_kmh: 100.0,
            tolerance_kmh: 0.01,
            scan_points: 10,
        };
        let onsets = [37.123, 37.123, 80.5, 200.0];
        let r = search
            .run(|v| Ok::<_, ()>(std::array::from_fn(|j| v >= onsets[j])))
            .unwrap();
        for (j, onset) in onsets.iter().enumerate().take(3) {
            let c = r.speed_kmh[j].unwrap();
            assert!(c >= *onset && c - onset <= 0.01, "{j}: {c}");
        }
        assert_eq!(r.speed_kmh[3], None);
        // Wheels 1 and 2 share every simulation.
        assert!(r.simulations < 10 + 2 * 14, "{}", r.simulations);
    }

    #[test]
    fn published_sine_case_lifts_front_between_40_and_50_and_rear_between_50_and_60() {
        let mut solver = Solver::new(&Vehicle::gaz66(), Settings::default()).unwrap();
        let (q, l, t0, t_max) = SINE_ROAD;
        let search = CriticalSpeedSearch {
            lo_kmh: 30.0,
            hi_kmh: 90.0,
            tolerance_kmh: 0.01,
            scan_points: 25,
        };
        let r = search
            .run(|kmh| {
                let v = kmh / 3.6;
                let road = Road::both(Sine::new(q, l, v * t0).unwrap());
                let res = solver.simulate(&RunInput {
                    road: &road,
                    speed_m_s: v,
                    t_max_s: t_max,
                })?;
                Ok::<_, ridesweep_core::SolveError>(std::array::from_fn(|j| {
                    res.wheels[j].lift_offs > 0
                }))
            })
            .unwrap();
        let [f1, f2, r3, r4] = r.speed_kmh.map(Option::unwrap);
        assert_eq!(f1, f2);
        assert_eq!(r3, r4);
        assert!(f1 > 40.0 && f1 < 50.0, "front {f1}");
        assert!(r3 > 50.0 && r3 < 60.0, "rear {r3}");
        // Just below the critical speed the wheel stays on the road.
        let below = {
            let v = (f1 - 0.01) / 3.6;
            let road = Road::both(Sine::new(q, l, v * t0).unwrap());
            solver
                .simulate(&RunInput {
                    road: &road,
                    speed_m_s: v,
                    t_max_s: t_max,
                })
                .unwrap()
        };
        assert_eq!(below.wheels[0].lift_offs, 0);
    }
}

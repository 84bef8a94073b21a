//! The critical-speed pass of a sweep: a search per combination of a `critical_speed` block's other
//! axes ([`CriticalSpeedSearch`]), written to `critical/` beside the summary (the table's
//! format is `dataset::critical`).

pub use crate::definition::search::{CriticalSpeedSearch, CriticalSpeeds};

use crate::dataset::critical::{CRITICAL_DIR, CriticalRow, part_bytes};

/// Most combinations in one part file of the `critical/` table.
pub const COMBINATIONS_PER_PART: u64 = 1000;

/// Parts a block of the `critical/` table is cut into, at least (when it has as many
/// combinations): enough for the shards of a cluster array to share a block, and for a stop to
/// lose a part's searches only, not the block's.
pub const MIN_PARTS_PER_BLOCK: u64 = 64;

/// Combinations per part of a block of `n` combinations: `n / MIN_PARTS_PER_BLOCK` rounded up,
/// from 1 to [`COMBINATIONS_PER_PART`]. A function of the study alone, so that every shard and
/// session cuts a block alike.
pub fn combinations_per_part(n: u64) -> u64 {
    n.div_ceil(MIN_PARTS_PER_BLOCK)
        .clamp(1, COMBINATIONS_PER_PART)
}

/// Part files of the critical-speed table that `study` writes across all shards: each block
/// cut into parts of [`combinations_per_part`], numbered across blocks in order.
pub fn part_count(study: &crate::Study) -> u64 {
    study
        .critical_blocks()
        .iter()
        .map(|b| {
            let n = b.combination_count();
            n.div_ceil(combinations_per_part(n))
        })
        .sum()
}

/// What a critical-speed pass did.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CriticalReport {
    /// Combinations searched in this session.
    pub searched: u64,
    /// Combinations already in committed parts (skipped).
    pub skipped: u64,
    /// Combinations whose search failed.
    pub failed: u64,
    /// Part files written.
    pub parts_written: u64,
    /// Wall time of the searches of this session [s].
    pub wall_s: f64,
    /// Damaged parts moved into `DIR/damaged/` (from, to); their combinations were searched
    /// again.
    pub moved_aside: Vec<(std::path::PathBuf, std::path::PathBuf)>,
}

/// Runs the searches of every `critical_speed` block of `study` whose part belongs to `shard`
/// into `out_dir/critical/part-NNNNN.parquet` (one row per combination and wheel), skipping
/// parts already written. Parts are numbered across blocks in block order; each is written
/// under a temporary name, synced and renamed.
///
/// When the stop flag `stop` is set (SIGINT/SIGTERM), the part under way is dropped and the
/// pass returns: its searches are done again by `--resume`.
pub fn run_critical(
    study: &crate::Study,
    out_dir: &std::path::Path,
    pool: &rayon::ThreadPool,
    shard: crate::definition::shard::Shard,
    stop: Option<&std::sync::Arc<std::sync::atomic::AtomicUsize>>,
) -> Result<CriticalReport, crate::dataset::output::OutputError> {
    let started = std::time::Instant::now();
    let mut report = CriticalReport::default();
    if !study.critical_blocks().is_empty() {
        search_parts(study, out_dir, pool, shard, stop, &mut report)?;
        report.wall_s = started.elapsed().as_secs_f64();
    }
    Ok(report)
}

/// The loop of [`run_critical`] over the parts of this share, counting into `report`; returns
/// early (with what it committed counted) when the stop flag is set.
fn search_parts(
    study: &crate::Study,
    out_dir: &std::path::Path,
    pool: &rayon::ThreadPool,
    shard: crate::definition::shard::Shard,
    stop: Option<&std::sync::Arc<std::sync::atomic::AtomicUsize>>,
    report: &mut CriticalReport,
) -> Result<(), crate::dataset::output::OutputError> {
    use crate::execute::options::stop_signal;
    use rayon::prelude::*;
    let blocks = study.critical_blocks();
    let dir = out_dir.join(CRITICAL_DIR);
    std::fs::create_dir_all(&dir).map_err(crate::dataset::output::OutputError::io(&dir))?;
    let axes = union_axes(blocks);
    let mut part_index = 0u64;
    for block in blocks {
        let n = block.combination_count();
        let per_part = combinations_per_part(n);
        for first in (0..n).step_by(per_part as usize) {
            let index = part_index;
            part_index += 1;
            if !shard.owns(index) {
                continue;
            }
            let last = (first + per_part).min(n);
            let path = dir.join(crate::dataset::output::part_file_name(index));
            // A part of another cut (an earlier version cut blocks into parts of 1000) or of
            // an older schema is searched again and replaced.
            if path.exists()
                && crate::dataset::critical::holds_combinations(
                    &path,
                    block.block_index as u32,
                    first..last,
                )
            {
                report.skipped += last - first;
                continue;
            }
            if stop_signal(stop) != 0 {
                return Ok(());
            }
            // A damaged part is kept for a look, as a damaged summary part is (a part of an
            // older cut or schema is simply replaced).
            if path.exists()
                && matches!(
                    crate::dataset::critical::failed_searches(&path),
                    Err(crate::dataset::output::OutputError::Damaged { .. })
                )
            {
                let name = format!(
                    "{CRITICAL_DIR}-{}",
                    crate::dataset::output::part_file_name(index)
                );
                let to = crate::dataset::output::damaged_destination(out_dir, &name);
                crate::dataset::output::move_damaged(&path, &to)?;
                report.moved_aside.push((path.clone(), to));
            }
            let rows: Option<Vec<CriticalRow>> = pool.install(|| {
                (first..last)
                    .into_par_iter()
                    .map(|i| {
                        (stop_signal(stop) == 0).then(|| {
                            let (values, result) = search_one(block, i, stop);
                            (i, values, result)
                        })
                    })
                    .collect()
            });
            // A signal during the part abandons its searches under way (their simulations stop
            // between two solver steps): the part is not written, `--resume` searches again.
            let Some(rows) = rows.filter(|_| stop_signal(stop) == 0) else {
                return Ok(());
            };
            report.failed += rows.iter().filter(|r| r.2.is_err()).count() as u64;
            report.searched += rows.len() as u64;
            let bytes = part_bytes(study, block, &axes, &rows).map_err(|source| {
                crate::dataset::output::OutputError::Parquet {
                    path: path.clone(),
                    source,
                }
            })?;
            crate::dataset::output::write_atomic(&path, &bytes)?;
            report.parts_written += 1;
        }
    }
    Ok(())
}

fn union_axes(blocks: &[crate::definition::spec::CriticalBlock]) -> Vec<String> {
    let mut axes: Vec<String> = Vec::new();
    for b in blocks {
        for a in b.axes() {
            if !axes.contains(a) {
                axes.push(a.clone());
            }
        }
    }
    axes
}

/// Searches one combination; a failing run or a panic fails only this combination.
fn search_one(
    block: &crate::definition::spec::CriticalBlock,
    i: u64,
    stop: Option<&std::sync::Arc<std::sync::atomic::AtomicUsize>>,
) -> (Vec<Option<f64>>, Result<CriticalSpeeds, String>) {
    use ridesweep_core::{RunInput, Solver};
    let values = match block.combination(i) {
        Ok(spec) => spec.axis_values,
        Err(e) => return (Vec::new(), Err(e.to_string())),
    };
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let mut solver: Option<Solver> = None;
        block.search.run(|kmh| -> Result<[bool; 4], String> {
            let spec = block.combination_at(i, kmh).map_err(|e| e.to_string())?;
            if solver.is_none() {
                let mut s =
                    Solver::new(&spec.vehicle, spec.settings()).map_err(|e| e.to_string())?;
                s.set_stop(stop.cloned());
                solver = Some(s);
            }
            let s = solver.as_mut().expect("built above");
            let road = spec.build_road();
            let r = s
                .simulate(&RunInput {
                    road: &road,
                    speed_m_s: spec.speed_m_s,
                    t_max_s: spec.t_max_s,
                })
                .map_err(|e| e.to_string())?;
            Ok(std::array::from_fn(|j| r.wheels[j].lift_offs > 0))
        })
    }));
    let result = match outcome {
        Ok(r) => r,
        Err(_) => Err("panicked".to_owned()),
    };
    (values, result)
}

#[cfg(test)]
mod tests {
    use super::*;
    use ridesweep_core::published::SINE_ROAD;
    use ridesweep_core::{Road, RunInput, Settings, Sine, Solver, Vehicle};

    /// Writes a study on the published sine road with the given `sweep` into `dir`.
    fn sine_study(dir: &std::path::Path, sweep: &str) -> std::path::PathBuf {
        let path = dir.join("c.json");
        let text = format!(
            r#"{{ "name": "c", "vehicle": {{ "preset": "gaz66" }},
                 "road": {{ "kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.5 }},
                 "speed_kmh": 60, "t_max_s": 5.0, "sweep": {sweep} }}"#
        );
        std::fs::write(&path, text).unwrap();
        path
    }

    #[test]
    fn a_study_block_writes_one_row_per_combination_and_wheel_and_resumes() {
        use arrow_array::Array;
        use arrow_array::cast::AsArray;
        use arrow_array::types::Float64Type;
        let tmp = tempfile::tempdir().unwrap();
        let path = sine_study(
            tmp.path(),
            r#"[ { "critical_speed": { "speed_kmh": [30, 90], "tolerance_kmh": 0.01, "scan_points": 25 },
                   "grid": { "road.amplitude_m": [0.065, 0.0] } } ]"#,
        );
        let study = crate::Study::load(&path).unwrap();
        assert_eq!(study.run_count(), 0);
        assert_eq!(study.critical_blocks()[0].combination_count(), 2);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let out = tmp.path().join("out");
        // One pass of the whole study into `out`.
        let pass = || {
            run_critical(
                &study,
                &out,
                &pool,
                crate::definition::shard::Shard::ALL,
                None,
            )
            .unwrap()
        };
        let r = pass();
        // Two combinations, a part each (a block is cut into up to 64 parts).
        assert_eq!((r.searched, r.failed, r.parts_written), (2, 0, 2));
        let batches: Vec<arrow_array::RecordBatch> = (0..2)
            .map(|k| {
                let path = out.join(format!("critical/part-0000{k}.parquet"));
                let file = std::fs::File::open(path).unwrap();
                parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file)
                    .unwrap()
                    .build()
                    .unwrap()
                    .map(|b| b.unwrap())
                    .next()
                    .unwrap()
            })
            .collect();
        assert_eq!(batches.iter().map(|b| b.num_rows()).sum::<usize>(), 8);
        // The block's axis has its unit (it had none: its unit was looked up among the
        // summary's axes).
        let amplitude = batches[0].schema();
        let amplitude = amplitude.field_with_name("road.amplitude_m").unwrap();
        assert_eq!(
            amplitude.metadata().get("unit").map(String::as_str),
            Some("m")
        );
        let column = |name: &str| -> Vec<Option<f64>> {
            batches
                .iter()
                .flat_map(|b| {
                    let c = b.column_by_name(name).unwrap();
                    let c = arrow_array::cast::AsArray::as_primitive::<Float64Type>(c);
                    (0..c.len()).map(move |k| (!c.is_null(k)).then(|| c.value(k)))
                })
                .collect()
        };
        let speed = column("critical_speed_kmh");
        // The published road: front between 40 and 50 km/h, rear between 50 and 60.
        let (front, rear) = (speed[0].unwrap(), speed[2].unwrap());
        assert!(front > 40.0 && front < 50.0, "{front}");
        assert!(rear > 50.0 && rear < 60.0, "{rear}");
        // A flat road: no lift-off in the range, null.
        assert!(speed[4..8].iter().all(Option::is_none));
        // Lift-off from the onset on (one window of the scan) on the sine road, none on the
        // flat one.
        let windows: Vec<u32> = batches
            .iter()
            .flat_map(|b| {
                b.column_by_name(crate::dataset::critical::SCAN_WINDOWS)
                    .unwrap()
                    .as_primitive::<arrow_array::types::UInt32Type>()
                    .values()
                    .to_vec()
            })
            .collect();
        assert_eq!(windows, [1, 1, 1, 1, 0, 0, 0, 0]);
        // A second pass finds the part and searches nothing.
        let again = pass();
        assert_eq!((again.searched, again.skipped), (0, 2));
        // `status` counts the failed searches (it said "0 failed ... complete" beside a
        // critical/ table of failed rows).
        let part = out.join("critical/part-00000.parquet");
        assert_eq!(crate::dataset::critical::failed_searches(&part).unwrap(), 0);
        let block = &study.critical_blocks()[0];
        let rows: Vec<crate::dataset::critical::CriticalRow> = vec![
            (
                0,
                vec![Some(0.065)],
                Ok(crate::definition::search::CriticalSpeeds {
                    speed_kmh: [Some(45.0), Some(45.0), None, None],
                    simulations: 9,
                    scan_windows: [1, 1, 0, 0],
                }),
            ),
            (
                1,
                vec![Some(0.0)],
                Err("the state became non-finite".to_owned()),
            ),
        ];
        let bytes =
            crate::dataset::critical::part_bytes(&study, block, block.axes(), &rows).unwrap();
        std::fs::write(&part, bytes).unwrap();
        assert_eq!(crate::dataset::critical::failed_searches(&part).unwrap(), 1);
        // That part holds both combinations, as a part of the cut of an earlier version (1000
        // to a part) did: it is not the part of combination 0 alone, so it is searched again.
        let again = pass();
        assert_eq!((again.searched, again.skipped), (1, 1));
        assert!(crate::dataset::critical::holds_combinations(&part, 0, 0..1));
        assert!(!crate::dataset::critical::holds_combinations(
            &part,
            1,
            0..1
        ));
        assert_eq!(crate::dataset::critical::failed_searches(&part).unwrap(), 0);
    }

    /// Blocks are cut into up to 64 parts, of 1 to 1000 combinations: the reviewer's 30
    /// combinations were one part, lost whole at every stop and searched by one shard alone.
    #[test]
    fn blocks_are_cut_into_parts_that_shards_can_share() {
        assert_eq!(combinations_per_part(1), 1);
        assert_eq!(combinations_per_part(30), 1);
        assert_eq!(combinations_per_part(64), 1);
        assert_eq!(combinations_per_part(65), 2);
        assert_eq!(combinations_per_part(10_000), 157);
        assert_eq!(combinations_per_part(64_000), 1000);
        assert_eq!(combinations_per_part(10_000_000), 1000);
        for n in [1u64, 30, 65, 2500, 64_001] {
            let parts = n.div_ceil(combinations_per_part(n));
            assert!(
                parts <= MIN_PARTS_PER_BLOCK.max(n / COMBINATIONS_PER_PART + 1),
                "{n}"
            );
            assert!(parts >= n.min(MIN_PARTS_PER_BLOCK) / 2, "{n}: {parts}");
        }
    }

    #[test]
    fn a_critical_block_may_not_sweep_the_speed() {
        let tmp = tempfile::tempdir().unwrap();
        let path = sine_study(
            tmp.path(),
            r#"[ { "critical_speed": { "speed_kmh": [30, 90] }, "grid": { "speed_kmh": [40, 50] } } ]"#,
        );
        let msg = crate::Study::load(&path).unwrap_err().to_string();
        assert!(
            msg.contains("sweep[0].grid.speed_kmh") && msg.contains("remove `speed_kmh`"),
            "{msg}"
        );
    }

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

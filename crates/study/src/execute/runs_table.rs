//! Writing the `runs/` table of a sweep (format in `dataset::runs`): the resolved parameters of
//! every run of this shard's blocks.
//!
//! A block being computed gets its runs part when it completes, from the specs the executor
//! resolved for its runs ([`write_block`], on the writer thread, just before the block's
//! summary part), so no run is resolved twice and nothing runs before the first simulation. A
//! block already complete on disk whose runs part is missing (a directory written before the
//! table existed, or a `runs/` directory removed) gets it when the session starts
//! ([`write_complete`]). A runs part whose footer carries this study's hash and the block's run
//! count is kept either way.

use std::path::Path;

use rayon::prelude::*;

use crate::dataset::manifest::part_range;
use crate::dataset::output::{OutputError, part_file_name};
use crate::dataset::runs::{RUNS_DIR, read_footer, write_part};
use crate::execute::options::RunnerError;
use crate::{RunSpec, Study};

/// Writes `dir/runs/part-NNNNN.parquet` for each block in `blocks` (complete on disk), resolving
/// its runs, unless a part for this study and block is there; returns the parts written.
pub fn write_complete(
    study: &Study,
    dir: &Path,
    blocks: impl IntoIterator<Item = u64>,
    rows_per_part: u64,
    pool: &rayon::ThreadPool,
) -> Result<u64, RunnerError> {
    let mut written = 0;
    for index in blocks {
        let Some(path) = missing_part(study, dir, index, rows_per_part) else {
            continue;
        };
        let block = part_range(index, study.run_count(), rows_per_part.max(1));
        let specs: Vec<RunSpec> = pool.install(|| {
            block
                .into_par_iter()
                .map(|id| study.run(id))
                .collect::<Result<_, _>>()
        })?;
        store(dir, &path, study, &specs)?;
        written += 1;
    }
    Ok(written)
}

/// Writes the runs part of block `index` when it completes: `specs` are the specs of the runs
/// computed in this session, in run order (their axis vectors may be empty: the table does not
/// hold them); the block's other runs (committed by an earlier session) are resolved here.
/// Keeps a part already there for this study and block; returns whether it wrote one.
pub fn write_block(
    study: &Study,
    dir: &Path,
    index: u64,
    rows_per_part: u64,
    specs: Vec<RunSpec>,
) -> Result<bool, RunnerError> {
    let Some(path) = missing_part(study, dir, index, rows_per_part) else {
        return Ok(false);
    };
    let block = part_range(index, study.run_count(), rows_per_part.max(1));
    let mut given = specs.into_iter().peekable();
    let mut all = Vec::with_capacity((block.end - block.start) as usize);
    for id in block {
        // Specs of runs outside the block, or out of order, are not expected; skipping them
        // keeps the part exactly the block's runs whatever is passed.
        while given.next_if(|s| s.run_id < id).is_some() {}
        match given.next_if(|s| s.run_id == id) {
            Some(spec) => all.push(spec),
            None => all.push(study.run(id)?),
        }
    }
    store(dir, &path, study, &all)?;
    Ok(true)
}

/// The path of block `index`'s runs part when it is not already there for this study (same hash,
/// the block's run count).
fn missing_part(
    study: &Study,
    dir: &Path,
    index: u64,
    rows_per_part: u64,
) -> Option<std::path::PathBuf> {
    let block = part_range(index, study.run_count(), rows_per_part.max(1));
    let path = dir.join(RUNS_DIR).join(part_file_name(index));
    let rows = block.end - block.start;
    let there = read_footer(&path).is_some_and(|(hash, n)| hash == study.hash && n == rows);
    (!there).then_some(path)
}

fn store(dir: &Path, path: &Path, study: &Study, specs: &[RunSpec]) -> Result<(), RunnerError> {
    let runs_dir = dir.join(RUNS_DIR);
    std::fs::create_dir_all(&runs_dir)
        .map_err(OutputError::fs("create the runs directory", &runs_dir))?;
    write_part(path, study, specs)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use arrow_array::RecordBatch;
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

    fn study() -> Study {
        let text = r#"{"name": "unit", "vehicle": {"preset": "gaz66"},
            "road": {"kind": "sine", "amplitude_m": 0.065, "wavelength_m": 7.0, "start_s": 0.2},
            "speed_kmh": 60, "t_max_s": 0.5,
            "sweep": [{"grid": {"speed_kmh": [40, 50, 60, 70, 80], "vehicle.k_tf": [2e5, 3e5]}}]}"#;
        Study::from_json_str(text, Path::new("unit.json")).unwrap()
    }

    fn read(path: &Path) -> Vec<RecordBatch> {
        let file = std::fs::File::open(path).unwrap();
        ParquetRecordBatchReaderBuilder::try_new(file)
            .unwrap()
            .build()
            .unwrap()
            .collect::<Result<_, _>>()
            .unwrap()
    }

    #[test]
    fn a_block_part_from_some_specs_equals_the_part_resolved_from_the_study() {
        let study = study();
        let pool = crate::execute::runner::thread_pool(Some(1)).unwrap();
        let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
        // Blocks of 4 runs: 0..4, 4..8, 8..10. Block 1 resolved from the study alone.
        assert_eq!(write_complete(&study, a.path(), [1], 4, &pool).unwrap(), 1);
        // The same block from the specs of runs 5 and 7 as the executor leaves them (axis
        // vectors taken), with a stray spec of another block; runs 4 and 6 resolved here.
        let specs: Vec<RunSpec> = [2, 5, 7]
            .into_iter()
            .map(|id| {
                let mut s = study.run(id).unwrap();
                s.axis_values.clear();
                s.axis_texts.clear();
                s
            })
            .collect();
        assert!(write_block(&study, b.path(), 1, 4, specs).unwrap());
        let part = |d: &Path| d.join(RUNS_DIR).join(part_file_name(1));
        let (ta, tb) = (read(&part(a.path())), read(&part(b.path())));
        assert_eq!(ta, tb);
        let ids: Vec<u64> = ta[0]
            .column_by_name("run_id")
            .unwrap()
            .as_any()
            .downcast_ref::<arrow_array::UInt64Array>()
            .unwrap()
            .values()
            .to_vec();
        assert_eq!(ids, [4, 5, 6, 7]);
        let k_tf = ta[0]
            .column_by_name("vehicle.k_tf")
            .unwrap()
            .as_any()
            .downcast_ref::<arrow_array::Float64Array>()
            .unwrap()
            .values()
            .to_vec();
        assert_eq!(k_tf, [2e5, 3e5, 2e5, 3e5]);
        // A part already there for this study and block is kept, by either path.
        assert!(!write_block(&study, b.path(), 1, 4, Vec::new()).unwrap());
        assert_eq!(write_complete(&study, b.path(), [1], 4, &pool).unwrap(), 0);
        // The short last block: 2 runs.
        assert!(write_block(&study, b.path(), 2, 4, Vec::new()).unwrap());
        assert_eq!(
            read(&b.path().join(RUNS_DIR).join(part_file_name(2)))[0].num_rows(),
            2
        );
    }
}

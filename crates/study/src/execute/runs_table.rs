//! Writing the `runs/` table of a sweep (format in `dataset::runs`): the resolved parameters of
//! every run of this shard's blocks, written before the runs are simulated.

use std::path::Path;

use rayon::prelude::*;

use crate::dataset::manifest::{part_count, part_range};
use crate::dataset::output::{OutputError, part_file_name};
use crate::dataset::runs::{RUNS_DIR, read_footer, write_part};
use crate::definition::shard::Shard;
use crate::execute::options::RunnerError;
use crate::{RunSpec, Study};

/// Writes `dir/runs/part-NNNNN.parquet` for every block of `rows_per_part` runs that `shard`
/// owns, keeping the parts already written for this study; returns the parts written.
pub fn write_runs(
    study: &Study,
    dir: &Path,
    shard: Shard,
    rows_per_part: u64,
    pool: &rayon::ThreadPool,
) -> Result<u64, RunnerError> {
    let runs = study.run_count();
    let rows_per_part = rows_per_part.max(1);
    let runs_dir = dir.join(RUNS_DIR);
    let mut written = 0;
    for index in (0..part_count(runs, rows_per_part)).filter(|&p| shard.owns(p)) {
        let block = part_range(index, runs, rows_per_part);
        let path = runs_dir.join(part_file_name(index));
        let rows = block.end - block.start;
        if read_footer(&path).is_some_and(|(hash, n)| hash == study.hash && n == rows) {
            continue;
        }
        let specs: Vec<RunSpec> = pool.install(|| {
            block
                .into_par_iter()
                .map(|id| study.run(id))
                .collect::<Result<_, _>>()
        })?;
        std::fs::create_dir_all(&runs_dir)
            .map_err(OutputError::fs("create the runs directory", &runs_dir))?;
        write_part(&path, study, &specs)?;
        written += 1;
    }
    Ok(written)
}

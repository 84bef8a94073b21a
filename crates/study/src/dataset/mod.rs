//! The on-disk contract of a sweep's output directory: directory names, metadata keys, atomic
//! writes, and the readers and writers of the summary ([`output`]), time series
//! ([`timeseries`]), manifests ([`manifest`]) and shard locks ([`lock`]). Uses `definition`
//! only.

pub mod critical;
pub mod lock;
pub mod manifest;
pub mod output;
pub mod part_names;
pub mod props;
pub mod runs;
pub mod timeseries;

/// Sub-directory of an output directory that holds the sweep plots.
pub const PLOTS_DIR: &str = "plots";

/// Sub-directory of the output directory that holds the tables of `ridesweep analyze`.
pub const SENSITIVITY_DIR: &str = "sensitivity";

/// Sub-directory of the output directory that holds the report.
pub const REPORT_DIR: &str = "report";

/// File name of the long table of `ridesweep export --long`, in the output directory by
/// default (drawn from the whole dataset: `--force` deletes it with the dataset).
pub const LONG_FILE: &str = "summary_long.parquet";

/// The directories the program writes into an output directory (the summary, critical
/// speeds, time series, runs table, plots, report, solver audit and sensitivity indices).
pub const GENERATED_DIRS: &[&str] = &[
    output::SUMMARY_DIR,
    critical::CRITICAL_DIR,
    timeseries::TIMESERIES_DIR,
    runs::RUNS_DIR,
    PLOTS_DIR,
    REPORT_DIR,
    "audit",
    SENSITIVITY_DIR,
    output::DAMAGED_DIR,
];

/// `path` resolved for comparison: the nearest existing ancestor canonicalized (links and
/// `..` resolved), with the rest of the path after it.
pub fn resolved(path: &std::path::Path) -> std::path::PathBuf {
    let p = std::path::absolute(path).unwrap_or_else(|_| path.to_owned());
    let mut head = p.clone();
    let mut tail = Vec::new();
    while !head.exists() {
        match (head.file_name().map(|n| n.to_owned()), head.parent()) {
            (Some(name), Some(parent)) => {
                tail.push(name);
                head = parent.to_owned();
            }
            _ => break,
        }
    }
    let mut real = head.canonicalize().unwrap_or(head);
    real.extend(tail.iter().rev());
    real
}

/// The result directory and its folder (one of [`GENERATED_DIRS`]) that `path` lies in or is,
/// if it does: a folder is a result directory's when its parent holds a manifest. A run or a
/// long table written there would join that dataset's files (a glob over its parts reads
/// both) or be deleted by its `--force`.
pub fn owning_dataset(path: &std::path::Path) -> Option<(std::path::PathBuf, String)> {
    let real = resolved(path);
    real.ancestors().find_map(|a| {
        let name = a.file_name()?.to_str()?;
        let parent = a.parent()?;
        if !GENERATED_DIRS.contains(&name) {
            return None;
        }
        let holds_manifest = std::fs::read_dir(parent).ok()?.any(|e| {
            e.ok()
                .and_then(|e| e.file_name().into_string().ok())
                .is_some_and(|n| manifest::is_manifest_name(&n))
        });
        holds_manifest.then(|| (parent.to_owned(), name.to_owned()))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_path_inside_a_result_directorys_folder_is_found() {
        let tmp = tempfile::tempdir().unwrap();
        let ds = tmp.path().join("res/lhs");
        std::fs::create_dir_all(ds.join("summary")).unwrap();
        std::fs::create_dir_all(ds.join("runs")).unwrap();
        std::fs::write(ds.join("manifest.json"), "{}").unwrap();
        let real = ds.canonicalize().unwrap();
        for p in [
            "res/lhs/runs",
            "res/lhs/summary/x.parquet",
            "res/lhs/runs/new/deeper",
        ] {
            let (dir, folder) =
                owning_dataset(&tmp.path().join(p)).unwrap_or_else(|| panic!("{p}"));
            assert_eq!(dir, real);
            assert!(p.contains(&folder), "{p}: {folder}");
        }
        for p in [
            "res/lhs",
            "res/lhs/mine",
            "res/other/summary",
            "res/lhs/x.parquet",
        ] {
            assert_eq!(owning_dataset(&tmp.path().join(p)), None, "{p}");
        }
        // A folder named like one, but not in a result directory.
        std::fs::create_dir_all(tmp.path().join("plain/summary")).unwrap();
        assert_eq!(owning_dataset(&tmp.path().join("plain/summary/a")), None);
    }
}

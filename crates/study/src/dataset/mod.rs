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

//! Running a sweep: the pipeline ([`runner`]: summary parts, resume, shards, signals), the
//! critical-speed pass ([`critical`]) and progress display ([`progress`]). Uses `definition`
//! and `dataset`.

pub mod audit;
mod calibration;
pub mod critical;
mod executor;
mod existing;
mod options;
pub mod progress;
pub mod runner;
pub mod runs_table;
pub mod series;

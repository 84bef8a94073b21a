//! Study files of ridesweep: parsing, validation and expansion of parameter sweeps into runs.
//!
//! A study file (STUDY.md) describes a base run (vehicle, road, speed, duration) and a list of
//! sweep blocks. [`Study::load`] parses it, checks its shape and every one of its runs, and then
//! gives random access to the runs by id ([`Study::run`]) without materialising them, so that
//! a study of millions of runs takes little memory.
//!
//! Module map: [`file`] holds the serde/JSON Schema types of the file, [`values`] the forms of
//! an axis's values, `expand` the axis paths and the block index arithmetic, [`sample`] the
//! seeded sampling designs, [`spec`] the loaded [`Study`] and its [`RunSpec`]s, [`error`] the
//! typed errors. After a run: [`timeseries`] samples single runs and writes them to Parquet,
//! [`plot`] draws runs and sweeps (SVG and PNG), [`report`] writes the HTML report.
#![deny(missing_docs)]

pub mod audit;
pub mod centered;
pub mod critical;
pub mod error;
mod expand;
pub mod file;
mod joe_kuo;
pub mod lock;
pub mod manifest;
pub mod morris;
pub mod order;
pub mod output;
pub mod plot;
pub mod progress;
pub mod report;
pub mod runner;
pub mod sample;
pub mod sensitivity;
pub mod sensitivity_plots;
pub mod shard;
pub mod sobol;
pub mod spec;
pub mod timeseries;
pub mod values;

pub use error::{Problem, StudyError};
pub use file::{RoadKind, SampleMethod, StudyFile, json_schema};
pub use spec::{RoadSpec, RunSpec, Study, TrackSpec};
pub use values::Values;

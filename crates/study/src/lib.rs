//! Study files of ridesweep: parsing, validation and expansion of parameter sweeps into runs.
//!
//! A study file (STUDY.md) describes a base run (vehicle, road, speed, duration) and a list of
//! sweep blocks. [`Study::load`] parses it, checks its shape and every one of its runs, and then
//! gives random access to the runs by id ([`Study::run`]) without materialising them, so that
//! a study of millions of runs takes little memory.
//!
//! The crate is in four role folders with a strict direction: [`definition`] (what a study is:
//! the file types, axis paths, values, sampling designs, expansion, the loaded [`Study`] and its
//! [`RunSpec`]s; pure) <- [`dataset`] (the on-disk contract: directory names, metadata keys,
//! atomic writes, summary, time-series, manifest and lock readers and writers) <- [`execute`]
//! (the sweep pipeline, the critical-speed pass, progress) and [`view`] (plots and the HTML
//! report) and [`analyze`] (sensitivity estimators), which read through `dataset` and never use
//! `execute`. The modules are re-exported here under their short names (`ridesweep_study::spec`,
//! `ridesweep_study::runner`, ...), which is the public API the CLI and the tests use.
#![deny(missing_docs)]

pub mod analyze;
pub mod dataset;
pub mod definition;
pub mod execute;
mod failure;
pub mod view;

pub use failure::{Error, ExitClass};

pub use analyze::sensitivity;
pub use dataset::{lock, manifest, output};
pub use definition::centered;
pub use definition::{error, file, morris, order, sample, shard, sobol, source, spec, values};
pub use execute::audit;
pub use execute::{critical, progress, runner};
pub use view::sensitivity_plots;
pub use view::{plot, report};

/// Time series of single runs, from the three folders that hold their parts: the selection
/// (`definition::series_selection`), the file format (`dataset::timeseries`) and the
/// simulation and sweep pass (`execute::series`).
pub mod timeseries {
    pub use crate::dataset::timeseries::*;
    pub use crate::definition::series_selection::*;
    pub use crate::execute::series::*;
}

pub use error::{Problem, StudyError};
pub use file::{RoadKind, SampleMethod, StudyFile, json_schema};
pub use source::Override;
pub use spec::{RoadSpec, RunSpec, Study, TrackSpec};
pub use values::Values;

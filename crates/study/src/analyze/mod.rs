//! Analysis of a finished sweep: the sensitivity estimators of [`sensitivity`], reading the
//! summary through `dataset` (kept apart from `view`: it writes its own tables).

mod analysis;
mod centered_slopes;
mod estimators;
pub mod sensitivity;
mod summary_scan;
mod tables;

//! Analysis of a finished sweep: the sensitivity estimators of [`sensitivity`], reading the
//! summary through `dataset` (kept apart from `view`: it writes its own tables).

pub mod sensitivity;

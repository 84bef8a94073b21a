//! What a study is, read from its file: pure (no threads, no Parquet, no clock).
//!
//! Layers, each using only those above it: [`error`], `path` (axis paths), [`values`],
//! [`search`] (the critical-speed bisection), [`shard`] (a share of the run ids) and
//! `joe_kuo`/[`sobol`]/[`morris`] (designs) at the bottom; [`file`] (the serde types of the
//! file); `spec::limits`; [`sample`] (sampling designs of a block); `expand` (block index
//! arithmetic); [`order`] (the file order of axis maps); [`spec`] (the loaded `Study` and its
//! `RunSpec`s) on top.

pub mod centered;
pub mod error;
pub(crate) mod expand;
pub mod file;
pub(crate) mod joe_kuo;
pub mod morris;
pub mod order;
pub(crate) mod path;
pub mod sample;
pub mod search;
pub mod series_selection;
pub mod shard;
pub mod sobol;
pub mod source;
pub mod spec;
pub mod values;
pub mod vehicle;

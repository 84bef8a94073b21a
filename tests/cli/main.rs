//! End-to-end tests of the `ridesweep` command line: bad study files, determinism over threads
//! and shards, kill -9 and resume, refusals, failure isolation, `compare` and `status`.
//!
//! Every test builds its studies in a temporary directory and keeps them small (short `t_max_s`,
//! few runs) so that the whole binary runs in seconds.

mod common;

mod analyze;
mod audit;
mod bad_input;
mod inspect;
mod plot_report;
mod plot_tables;
mod resume;
mod run;
mod runs_table;
mod stored_study;
mod study_files;
mod text_axes;
mod timeseries;

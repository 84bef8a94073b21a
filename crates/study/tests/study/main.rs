//! Tests of the study crate's public API (one integration-test binary): the study-file fuzzer
//! and the path a program embedding the crate takes (load, expand, run, read back).

mod api;
mod fuzz;

//! Pictures of a finished sweep: [`plot`] (SVG and PNG) and [`report`] (HTML), reading through
//! `dataset`, never `execute`.

pub mod export;
pub mod findings;
pub mod plot;
pub mod report;
pub mod sensitivity_plots;

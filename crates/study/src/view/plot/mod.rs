//! Plots of one run and of a sweep, drawn with plotters and written as SVG and PNG.
//!
//! One run ([`run_plots`]): the road reactions `R_Dj(t)` of chosen wheels with every flight
//! (located lift-off to located touch-down) shaded, the body's bounce, pitch and roll, and the
//! suspension strokes. A sweep ([`sweep_plots`], from the summary dataset): `T_LC` per wheel
//! against the first swept axis with one curve per value of the second, and a heat map of
//! `T_LC` over the first two axes. Every axis is labelled with its unit, wheels are named
//! (front-left ...), and titles say the study, the road and the speed.
//!
//! Text is rendered with the DejaVu Sans font compiled into the program (the `dejavu` crate,
//! through plotters' `ab_glyph` feature), so PNGs look the same on a machine without fonts.
//! Every file is written under a temporary name and renamed.

mod centered_view;
mod data;
mod design;
mod labels;
mod layout;
mod lines;
mod metric_curves;
mod metric_heat;
mod metric_scatter;
mod run_views;
mod select;
mod sweep;
mod tables;
pub mod text_boxes;
mod ticks;
mod words;

use std::path::PathBuf;

use thiserror::Error;

use crate::dataset::output::OutputError;

pub use crate::dataset::PLOTS_DIR;
pub use centered_view::*;
pub use data::*;
pub use design::*;
pub use labels::*;
pub(crate) use layout::*;
pub(crate) use lines::*;
pub(crate) use metric_curves::*;
pub(crate) use metric_heat::*;
pub(crate) use metric_scatter::*;
pub use run_views::*;
pub use select::*;
pub use sweep::*;
pub use tables::*;
pub(crate) use ticks::*;
pub use words::*;

/// Why a plot could not be drawn or written.
#[derive(Debug, Error)]
pub enum PlotError {
    /// plotters failed to draw.
    #[error("drawing {}: {message}", .path.display())]
    Draw {
        /// The plot file.
        path: PathBuf,
        /// What plotters said.
        message: String,
    },
    /// The PNG encoder failed.
    #[error("encoding {}: {message}", .path.display())]
    Png {
        /// The plot file.
        path: PathBuf,
        /// What the encoder said.
        message: String,
    },
    /// A directory without summary (or critical-speed) parts.
    #[error("{}: no summary parts; run `ridesweep run STUDY --out {}` first (with `--resume` when a run there stopped before its first commit)", .dir.display(), .dir.display())]
    NoSummary {
        /// The output directory.
        dir: PathBuf,
    },
    /// A study of no runs (only critical-speed blocks): no summary to read.
    #[error("{}: the study has no runs (its sweep holds only critical_speed blocks), so there is no summary to export; its results are the critical-speed table, {}", .dir.display(), .dir.join("critical").display())]
    NoRuns {
        /// The output directory.
        dir: PathBuf,
    },
    /// The summary lacks a column this needs.
    #[error("{}: the summary has no column `{column}`; is it a ridesweep result?", .dir.display())]
    MissingColumn {
        /// The output directory.
        dir: PathBuf,
        /// The column.
        column: String,
    },
    /// `ridesweep plot` asked for a metric, axis, wheel or filter value the data does not have.
    #[error("{}: no {what} `{name}`; {known}", .dir.display())]
    Unknown {
        /// The output directory.
        dir: PathBuf,
        /// What was asked for (`metric`, `axis`, ...).
        what: &'static str,
        /// What the user wrote.
        name: String,
        /// What exists (`there are: a, b`) or what to do instead.
        known: String,
    },
    /// Reading or writing a file failed.
    #[error(transparent)]
    Output(#[from] OutputError),
}

#[cfg(test)]
pub(crate) mod figure_test;

//! `--set PATH=VALUE`: values that replace those of the study file for one command.
//!
//! The overrides are applied to the study document before it is read
//! ([`ridesweep_study::Override`]), so they are typed and checked like the file, change the
//! study hash and are part of the stored study document.

use std::path::Path;

use clap::Args;
use ridesweep_study::progress::{CheckLine, ProgressMode};
use ridesweep_study::{Override, Study, StudyError};

/// The `--set` options of a command that reads a study.
#[derive(Debug, Clone, Default, Args)]
pub struct SetArgs {
    /// Replace (or add) the value at a key path of the study file, e.g. `--set
    /// vehicle.c_tf=2000 --set t_max_s=3 --set 'sweep[0].grid.speed_kmh=[40,60]'`; VALUE is
    /// JSON, or text when it is not JSON (`road.class=C`); repeatable, applied in order; part
    /// of the study hash
    #[arg(long = "set", value_name = "PATH=VALUE", value_parser = Override::parse)]
    pub set: Vec<Override>,
}

impl SetArgs {
    /// Loads the study at `path` with these overrides, telling on stderr how the checking of
    /// its runs goes when it takes long (`quiet`: never).
    pub fn load(&self, path: &Path, quiet: bool) -> Result<Study, StudyError> {
        let line = CheckLine::new(ProgressMode::detect(quiet));
        let report = |done, total| line.report(done, total);
        Study::load_reporting(path, &self.set, Some(&report))
    }
}

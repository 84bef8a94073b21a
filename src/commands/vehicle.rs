//! `ridesweep vehicle show [FILE|PRESET]`: the parameters of a vehicle with their units.

use crate::exit::Result;
use clap::Subcommand;
use ridesweep_study::definition::vehicle;

use std::path::Path;

use crate::tables::print_lines;
use crate::{Exit, UsageError};

/// What `ridesweep vehicle` does.
#[derive(Debug, Subcommand)]
pub enum VehicleCommand {
    /// Prints every parameter of a vehicle file or preset with its unit, as a TOML vehicle
    /// file that a study can name as `vehicle.file`
    Show {
        /// A vehicle file (JSON or TOML, by extension) or a preset name
        #[arg(default_value = "gaz66")]
        vehicle: String,
    },
}

/// Runs a `vehicle` command.
pub fn run(command: VehicleCommand) -> Result<Exit> {
    match command {
        VehicleCommand::Show { vehicle: what } => {
            // A bare name that is no preset (a missing path is an I/O error below, exit 4).
            let bare = !what.contains(['/', '\\', '.']);
            if bare
                && ridesweep_core::Vehicle::preset(&what).is_none()
                && !Path::new(&what).exists()
            {
                return Err(UsageError(format!(
                    "`{what}` is neither a vehicle preset ({}) nor a vehicle file (no such file)",
                    ridesweep_core::Vehicle::PRESETS.join(", ")
                ))
                .into());
            }
            let v = vehicle::load(&what)?;
            let title = if ridesweep_core::Vehicle::preset(&what).is_some() {
                format!("vehicle preset `{what}` (ridesweep vehicle show {what})")
            } else {
                format!("vehicle of {what} (ridesweep vehicle show {what})")
            };
            print_lines(vehicle::to_toml(&v, &title).lines().map(str::to_owned))
        }
    }
}

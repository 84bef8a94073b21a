//! The published table of MODEL.md section 9: total time of loss of contact on the sine road.

/// Speeds of the published sine table [km/h].
pub const SINE_SPEEDS_KMH: [f64; 6] = [40.0, 50.0, 60.0, 70.0, 80.0, 90.0];

/// Published `T_LC` [s] of the front wheels (1 and 2) at [`SINE_SPEEDS_KMH`].
pub const SINE_T_LC_FRONT_S: [f64; 6] = [0.0, 0.1227, 1.8661, 1.9940, 2.0715, 2.0522];

/// Published `T_LC` [s] of the rear wheels (3 and 4) at [`SINE_SPEEDS_KMH`].
pub const SINE_T_LC_REAR_S: [f64; 6] = [0.0, 0.0, 1.6051, 2.0024, 2.1795, 2.1509];

/// Sine road of the published table: amplitude [m], wavelength [m], start time [s], `t_max` [s].
pub const SINE_ROAD: (f64, f64, f64, f64) = (0.065, 7.0, 0.5, 5.0);

/// Agreement the model promises with every cell of the table [s].
pub const SINE_TOLERANCE_S: f64 = 0.006;

/// Published `T_LC` [s] of wheel `j` (0-based) at the table's speed index `i`.
pub fn sine_t_lc_s(i: usize, j: usize) -> f64 {
    if j < 2 {
        SINE_T_LC_FRONT_S[i]
    } else {
        SINE_T_LC_REAR_S[i]
    }
}

//! Axis and metric names in words, with units: `vehicle.k_tf` is "front suspension stiffness
//! [N/m]", `road.right.height_m` "right-track bump height [m]", a summary column is described
//! by its Arrow field metadata ("total time of loss of contact, wheel 1 (front-left)").

/// Words for a vehicle parameter (the doc comments of `ridesweep_core::Vehicle`).
fn vehicle_words(key: &str) -> Option<&'static str> {
    Some(match key {
        "m_b" => "body mass",
        "m_c1" => "front axle mass",
        "m_c2" => "rear axle mass",
        "j_bx" => "body roll inertia",
        "j_by" => "body pitch inertia",
        "j_c1" => "front axle roll inertia",
        "j_c2" => "rear axle roll inertia",
        "k_tf" => "front suspension stiffness",
        "k_tr" => "rear suspension stiffness",
        "c_tf" => "front suspension damping",
        "c_tr" => "rear suspension damping",
        "k_lf" => "front tyre stiffness",
        "k_lr" => "rear tyre stiffness",
        "c_lf" => "front tyre damping",
        "c_lr" => "rear tyre damping",
        "a1" => "centre of mass to front axle",
        "a2" => "centre of mass to rear axle",
        "b" => "half track",
        "c" => "half spring base",
        _ => return None,
    })
}

/// Words for the last part of a road path (`height_m` -> "bump height").
fn road_words(key: &str) -> String {
    let (name, _) = split_unit(key);
    match key {
        "band_cycles_per_m[0]" => "lowest road wavenumber".to_owned(),
        "band_cycles_per_m[1]" => "highest road wavenumber".to_owned(),
        "exponent" => "road spectrum exponent".to_owned(),
        "harmonics" => "road harmonics".to_owned(),
        "height_m" => "bump height".to_owned(),
        "depth_m" => "pothole depth".to_owned(),
        "amplitude_m" => "road amplitude".to_owned(),
        "wavelength_m" => "road wavelength".to_owned(),
        "length_m" => "bump length".to_owned(),
        "start_s" => "road start time".to_owned(),
        "start_m" => "road start position".to_owned(),
        "gd_n0_m3" => "road roughness Gd(n0)".to_owned(),
        "seed" => "road seed".to_owned(),
        _ => match key.split_once('[') {
            // An entry of a list: `band_cycles_per_m[1]` -> "road band, entry 2".
            Some((list, rest)) => {
                let i = rest
                    .trim_end_matches(']')
                    .parse::<usize>()
                    .map_or(0, |i| i + 1);
                format!("road {}, entry {i}", split_unit(list).0)
            }
            None => format!("road {name}"),
        },
    }
}

/// An axis path in words, without its unit: `speed`, `front suspension stiffness`,
/// `right-track bump height`, `road part 1 bump height` (of `road.parts[1]`); the path itself
/// when unknown.
pub fn axis_words(path: &str) -> String {
    if path == "speed_kmh" || path == "speed_m_s" {
        return "speed".to_owned();
    }
    if path == "t_max_s" {
        return "simulated duration".to_owned();
    }
    if path == "tyre.length_m" {
        return "tyre envelope length".to_owned();
    }
    if let Some(key) = path.strip_prefix("ride.") {
        return format!("ride {}", split_unit(key).0);
    }
    if let Some(key) = path.strip_prefix("vehicle.") {
        return vehicle_words(key).map_or_else(|| path.to_owned(), str::to_owned);
    }
    if let Some(key) = path.strip_prefix("solver.") {
        return format!("solver {}", split_unit(key).0);
    }
    if let Some(rest) = path.strip_prefix("road.") {
        for side in ["left", "right"] {
            if let Some(key) = rest.strip_prefix(&format!("{side}.")) {
                return format!("{side}-track {}", road_words(key));
            }
        }
        if let Some(rest) = rest.strip_prefix("parts[")
            && let Some((i, key)) = rest.split_once("].")
            && let Ok(i) = i.parse::<usize>()
        {
            // Numbered as in the path the study file writes (`road.parts[0]`) and the
            // column: a part 1 in words beside `parts[0]` invited an off-by-one.
            return format!(
                "road part {i} {}",
                road_words(key).trim_start_matches("road ")
            );
        }
        return road_words(rest);
    }
    path.to_owned()
}

/// `front suspension stiffness [N/m]`: an axis in words with its unit.
pub fn axis_words_unit(path: &str, unit: &str) -> String {
    let unit = shown_unit(unit);
    let words = axis_words(path);
    if unit.is_empty() {
        words
    } else {
        format!("{words} [{unit}]")
    }
}

/// A metric column's description without the wheel and the null note:
/// "total time of loss of contact, wheel 1 (front-left)" -> "total time of loss of contact".
pub fn metric_words(description: &str, name: &str) -> String {
    let mut d = description.to_owned();
    if let Some(i) = d.find(", wheel ") {
        d.truncate(i);
    }
    if let Some(i) = d.find(" (null") {
        d.truncate(i);
    }
    if d.trim().is_empty() {
        name.to_owned()
    } else {
        d
    }
}

/// The unit as printed: none for a dimensionless value (`1`, `-` in the column metadata).
pub(crate) fn shown_unit(unit: &str) -> &str {
    match unit.trim() {
        "1" | "-" => "",
        u => u,
    }
}

/// `amplitude_m` -> (`amplitude`, `m`): a study key split into name and unit.
pub(crate) fn split_unit(key: &str) -> (String, &'static str) {
    const UNITS: [(&str, &str); 7] = [
        ("_cycles_per_m", "cycles/m"),
        ("_m_s", "m/s"),
        ("_kmh", "km/h"),
        ("_hz", "Hz"),
        ("_rad", "rad"),
        ("_m", "m"),
        ("_s", "s"),
    ];
    for (suffix, unit) in UNITS {
        if let Some(name) = key.strip_suffix(suffix) {
            return (name.replace('_', " "), unit);
        }
    }
    (key.replace('_', " "), "")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_read_as_words() {
        assert_eq!(
            axis_words_unit("road.right.height_m", "m"),
            "right-track bump height [m]"
        );
        assert_eq!(
            axis_words_unit("vehicle.k_tf", "N/m"),
            "front suspension stiffness [N/m]"
        );
        assert_eq!(axis_words_unit("speed_kmh", "km/h"), "speed [km/h]");
        assert_eq!(
            axis_words("road.parts[1].height_m"),
            "road part 1 bump height"
        );
        assert_eq!(axis_words("road.amplitude_m"), "road amplitude");
        assert_eq!(axis_words("whatever.x"), "whatever.x");
        assert_eq!(
            metric_words(
                "steady state: RMS (null if not periodic), wheel 2 (front-right)",
                "x"
            ),
            "steady state: RMS"
        );
    }
}

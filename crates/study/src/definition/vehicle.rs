//! Vehicles of a study: a preset or a vehicle file, with overrides by MODEL.md symbol.
//!
//! A vehicle file holds the keys of a study's `vehicle` object (without `file`): a `preset`
//! and overrides, or every parameter and no preset; JSON or TOML by its extension,
//! `studies/trucks/gaz66.toml` lists them all with their units. A study names it as
//! `"vehicle": {"file": "trucks/my-truck.toml", ...overrides}`, the path relative to the study
//! file. Loading puts the file's keys into the study document under `vehicle` (the study's own
//! keys on top), so the stored document says which vehicle was run and the hash changes when
//! the file does.

use std::path::{Path, PathBuf};

use ridesweep_core::Vehicle;
use serde::Deserialize;

use crate::definition::error::{Problem, StudyError};
use crate::definition::file::VehicleFile;
use crate::definition::source::{self, Format, Tree};

/// The vehicle of a `vehicle` object: its preset (or none, when every parameter is given)
/// with its overrides. `file` is the study file, for messages; `key` the object's key path.
pub(crate) fn build(v: &VehicleFile, file: &Path, key: &str) -> Result<Vehicle, StudyError> {
    let mut vehicle = match &v.preset {
        Some(name) => Vehicle::preset(name).ok_or_else(|| StudyError::UnknownPreset {
            file: file.to_owned(),
            preset: name.clone(),
            valid: Vehicle::PRESETS.join(", "),
        })?,
        None => {
            let given: Vec<&str> = v.overrides().map(|(n, _)| n).collect();
            let missing: Vec<&str> = VehicleFile::PARAMETERS
                .iter()
                .copied()
                .filter(|p| !given.contains(p))
                .collect();
            if !missing.is_empty() {
                return Err(StudyError::Invalid {
                    file: file.to_owned(),
                    key: key.to_owned(),
                    problem: Problem::IncompleteVehicle {
                        missing: missing.join(", "),
                        presets: Vehicle::PRESETS.join(", "),
                    },
                });
            }
            Vehicle::gaz66()
        }
    };
    for (name, value) in v.overrides() {
        vehicle
            .set(name, value)
            .expect("the file type lists the core's parameters");
    }
    Ok(vehicle)
}

/// Reads the vehicle file at `path` (what `vehicle.file` names, resolved) into a tree of its
/// keys, checked against the shape of a `vehicle` object. `study` is the study file.
fn read_tree(path: &Path, study: &Path) -> Result<Tree, StudyError> {
    let bytes = source::read_document(path).map_err(|source| StudyError::VehicleRead {
        file: study.to_owned(),
        vehicle: path.to_owned(),
        source,
    })?;
    let text = source::utf8(bytes, path, "vehicle")?;
    let tree = source::parse(source::without_bom(&text), Format::of(path), path)?;
    let checked: VehicleFile = {
        let json = tree.to_json();
        let mut de = serde_json::Deserializer::from_str(&json);
        serde_path_to_error::deserialize(&mut de).map_err(|e| {
            let key = e.path().to_string().trim_start_matches('.').to_owned();
            // A misspelt parameter gets the nearest one, as in a study file.
            let document = serde_json::from_str(&json).unwrap_or(serde_json::Value::Null);
            let message = crate::definition::spec::misspelt::with_suggestion(
                &document,
                &key,
                &e.into_inner().to_string(),
            );
            StudyError::Shape {
                file: path.to_owned(),
                key,
                message: source::without_any_position(&message),
            }
        })?
    };
    if checked.file.is_some() {
        return Err(StudyError::Invalid {
            file: path.to_owned(),
            key: "file".into(),
            problem: Problem::NestedVehicleFile,
        });
    }
    Ok(tree)
}

/// Where the values of a study's vehicle came from when it names a vehicle file.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct FileKeys {
    /// The vehicle file, as resolved against the study file's directory.
    pub(crate) path: PathBuf,
    /// The keys whose values are the file's (the study does not set them).
    pub(crate) keys: Vec<String>,
}

/// Replaces `vehicle.file` of a study document by the file's keys, the study's other
/// `vehicle` keys on top and `file` kept as a record, and says which keys the file gave.
/// Nothing happens without `vehicle.file`.
pub(crate) fn resolve_file(doc: &mut Tree, study: &Path) -> Result<Option<FileKeys>, StudyError> {
    let Tree::Object(top) = doc else {
        return Ok(None);
    };
    let Some((_, Tree::Object(vehicle))) = top.iter_mut().find(|(k, _)| k == "vehicle") else {
        return Ok(None);
    };
    let Some(Tree::String(name)) = vehicle.iter().find(|(k, _)| k == "file").map(|(_, v)| v) else {
        return Ok(None);
    };
    let path = relative_to(study, name);
    let Tree::Object(mut merged) = read_tree(&path, study)? else {
        return Err(StudyError::Shape {
            file: path,
            key: String::new(),
            message: "invalid type, expected a vehicle: an object of `preset` and parameters"
                .into(),
        });
    };
    let mut keys: Vec<String> = merged.iter().map(|(k, _)| k.clone()).collect();
    for (k, v) in vehicle.drain(..) {
        keys.retain(|key| *key != k);
        if k == "preset" {
            // A preset in the study replaces the file's; parameters of the file stay on top.
            merged.retain(|(key, _)| key != "preset");
        }
        match merged.iter_mut().find(|(key, _)| *key == k) {
            Some(slot) => slot.1 = v,
            None => merged.push((k, v)),
        }
    }
    *vehicle = merged;
    Ok(Some(FileKeys { path, keys }))
}

/// `name` relative to the directory of the study file (absolute paths stay as they are).
fn relative_to(study: &Path, name: &str) -> PathBuf {
    study.parent().unwrap_or(Path::new("")).join(name)
}

/// The vehicle of a vehicle file, or of a preset by name (`ridesweep vehicle show`).
pub fn load(file_or_preset: &str) -> Result<Vehicle, StudyError> {
    if let Some(v) = Vehicle::preset(file_or_preset) {
        return Ok(v);
    }
    let path = Path::new(file_or_preset);
    let tree = read_tree(path, path)?;
    let json = tree.to_json();
    let v = VehicleFile::deserialize(&mut serde_json::Deserializer::from_str(&json))
        .expect("checked when read");
    let vehicle = build(&v, path, "")?;
    // The checks of a study's runs (`Params::resolve`), named by the file's key.
    let invalid = |name: &str, e: ridesweep_core::ParamError| StudyError::Invalid {
        file: path.to_owned(),
        key: name.to_owned(),
        problem: Problem::Parameter(e),
    };
    vehicle.validate().map_err(|e| {
        let name = match &e {
            ridesweep_core::ParamError::OutOfRange { name, .. } => *name,
            // `validate` only reports out-of-range values; name the body mass otherwise.
            _ => "m_b",
        };
        invalid(name, e)
    })?;
    crate::definition::spec::limits::check_vehicle_all(&vehicle)
        .map_err(|(name, e)| invalid(name, e))?;
    Ok(vehicle)
}

/// A vehicle file of `vehicle` in TOML: every parameter with its value (shortest text that
/// reads back to the same number), what it is and its unit; `title` is the first comment.
pub fn to_toml(vehicle: &Vehicle, title: &str) -> String {
    let mut out = format!(
        "# {title}\n# Every parameter of MODEL.md section 6, SI units; a vehicle file for `vehicle.file`.\n"
    );
    let lines: Vec<(String, &str)> = VehicleFile::PARAMETERS
        .iter()
        .zip(VehicleFile::DESCRIPTIONS)
        .map(|(name, doc)| {
            let value = vehicle.get(name).expect("a parameter name");
            (format!("{name} = {value:?}"), *doc)
        })
        .collect();
    let width = lines.iter().map(|(l, _)| l.len()).max().unwrap_or(0);
    for (line, doc) in lines {
        out.push_str(&format!("{line:width$} # {doc}\n"));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_toml_of_a_vehicle_reads_back_to_the_same_vehicle() {
        let dir = tempfile::tempdir().unwrap();
        let mut v = Vehicle::gaz66();
        v.set("c_tf", 1234.5678).unwrap();
        v.set("j_c1", 1.0 / 3.0).unwrap();
        let text = to_toml(&v, "test");
        assert!(text.contains("k_tf = 246000.0 "), "{text}");
        assert!(
            text.contains("# Front suspension stiffness per wheel [N/m]."),
            "{text}"
        );
        let path = dir.path().join("v.toml");
        std::fs::write(&path, &text).unwrap();
        let back = load(path.to_str().unwrap()).unwrap();
        assert_eq!(back, v);
        assert_eq!(to_toml(&back, "test"), text);
    }

    #[test]
    fn a_vehicle_file_needs_a_preset_or_every_parameter_and_known_keys() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("v.toml");
        std::fs::write(&path, "m_b = 3000.0\nk_tf = 2e5\n").unwrap();
        let e = load(path.to_str().unwrap()).unwrap_err().to_string();
        assert!(
            e.contains("no `preset` and no value for m_c1, m_c2, j_bx"),
            "{e}"
        );
        std::fs::write(&path, "preset = \"gaz66\"\nk_tx = 2e5\n").unwrap();
        let e = load(path.to_str().unwrap()).unwrap_err().to_string();
        assert!(e.contains("v.toml: k_tx: unknown field `k_tx`"), "{e}");
        // A misspelt parameter gets the nearest one, as in a study file (it had none).
        std::fs::write(&path, "preset = \"gaz66\"\nk_ft = 2e5\n").unwrap();
        let e = load(path.to_str().unwrap()).unwrap_err().to_string();
        assert!(
            e.contains("unknown field `k_ft` (did you mean `k_tf`?)"),
            "{e}"
        );
        std::fs::write(&path, "preset = \"gaz66\"\nm_b = -1.0\n").unwrap();
        // A file given directly: its key, no run and no study.
        let e = load(path.to_str().unwrap()).unwrap_err().to_string();
        let want = format!(
            "{}: m_b: vehicle parameter `m_b` = -1 kg: expected",
            path.display()
        );
        assert!(e.starts_with(&want) && !e.contains("run 0"), "{e}");
        let none = dir.path().join("none.toml");
        let e = load(none.to_str().unwrap()).unwrap_err().to_string();
        assert!(
            e.starts_with(&format!(
                "{}: cannot read the vehicle file: ",
                none.display()
            )) && e.ends_with(
                "; give the path of a vehicle file (JSON or TOML) or a preset name (gaz66)"
            ) && !e.contains("study"),
            "{e}"
        );
        std::fs::write(&path, "preset = \"gaz66\"\nfile = \"other.toml\"\n").unwrap();
        let e = load(path.to_str().unwrap()).unwrap_err().to_string();
        assert!(
            e.contains("file: a vehicle file cannot name another one"),
            "{e}"
        );
    }
}

//! Vehicle parameters of the 7-DOF model (MODEL.md section 6) and their validation.
//!
//! Symbols follow MODEL.md: `m_b` body mass, `j_by` body pitch inertia, `k_tf` front suspension
//! stiffness per wheel, `c_lr` rear tyre damping, `a1`/`a2` distances from the body centre of
//! mass to the front/rear axle, `b` half track, `c` half distance between the suspension
//! attachments. All values are SI: kg, kg m^2, N/m, N s/m, m.

use crate::error::ParamError;

/// Parameters of the two-axle solid-axle vehicle. Left and right are equal per axle.
///
/// There is deliberately no `Default`: pick a preset such as [`Vehicle::gaz66`] and override.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vehicle {
    /// Body (sprung) mass [kg].
    pub m_b: f64,
    /// Front axle mass [kg].
    pub m_c1: f64,
    /// Rear axle mass [kg].
    pub m_c2: f64,
    /// Body roll moment of inertia about the longitudinal axis [kg m^2].
    pub j_bx: f64,
    /// Body pitch moment of inertia about the lateral axis [kg m^2].
    pub j_by: f64,
    /// Front axle roll moment of inertia [kg m^2].
    pub j_c1: f64,
    /// Rear axle roll moment of inertia [kg m^2].
    pub j_c2: f64,
    /// Front suspension stiffness per wheel [N/m].
    pub k_tf: f64,
    /// Rear suspension stiffness per wheel [N/m].
    pub k_tr: f64,
    /// Front suspension damping per wheel [N s/m].
    pub c_tf: f64,
    /// Rear suspension damping per wheel [N s/m].
    pub c_tr: f64,
    /// Front tyre radial stiffness [N/m].
    pub k_lf: f64,
    /// Rear tyre radial stiffness [N/m].
    pub k_lr: f64,
    /// Front tyre radial damping [N s/m].
    pub c_lf: f64,
    /// Rear tyre radial damping [N s/m].
    pub c_lr: f64,
    /// Body centre of mass to front axle, longitudinal [m].
    pub a1: f64,
    /// Body centre of mass to rear axle, longitudinal [m].
    pub a2: f64,
    /// Half track: lateral distance from the axle centre to a tyre contact point [m].
    pub b: f64,
    /// Half distance between the left and right suspension attachments [m].
    pub c: f64,
}

/// What kind of physical quantity a parameter is, which fixes its admissible range.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    /// Must be finite and strictly positive (masses, inertias, stiffnesses, lengths).
    Positive,
    /// Must be finite and non-negative (damping).
    NonNegative,
}

/// Name, unit, kind and accessor of every parameter, in the order of MODEL.md section 6.
const TABLE: [(&str, &str, Kind); 19] = [
    ("m_b", "kg", Kind::Positive),
    ("m_c1", "kg", Kind::Positive),
    ("m_c2", "kg", Kind::Positive),
    ("j_bx", "kg m^2", Kind::Positive),
    ("j_by", "kg m^2", Kind::Positive),
    ("j_c1", "kg m^2", Kind::Positive),
    ("j_c2", "kg m^2", Kind::Positive),
    ("k_tf", "N/m", Kind::Positive),
    ("k_tr", "N/m", Kind::Positive),
    ("c_tf", "N s/m", Kind::NonNegative),
    ("c_tr", "N s/m", Kind::NonNegative),
    ("k_lf", "N/m", Kind::Positive),
    ("k_lr", "N/m", Kind::Positive),
    ("c_lf", "N s/m", Kind::NonNegative),
    ("c_lr", "N s/m", Kind::NonNegative),
    ("a1", "m", Kind::Positive),
    ("a2", "m", Kind::Positive),
    ("b", "m", Kind::Positive),
    ("c", "m", Kind::Positive),
];

impl Vehicle {
    /// The GAZ-66 truck of MODEL.md section 6 (axle roll inertias `M b^2 / 3`).
    pub fn gaz66() -> Self {
        let b: f64 = 0.90;
        Self {
            m_b: 2200.0,
            m_c1: 660.0,
            m_c2: 580.0,
            j_bx: 756.0,
            j_by: 2750.0,
            j_c1: 660.0 * b * b / 3.0,
            j_c2: 580.0 * b * b / 3.0,
            k_tf: 246_000.0,
            k_tr: 196_000.0,
            c_tf: 1500.0,
            c_tr: 1500.0,
            k_lf: 800_000.0,
            k_lr: 800_000.0,
            c_lf: 62_000.0,
            c_lr: 62_000.0,
            a1: 1.563,
            a2: 1.737,
            b,
            c: 0.60,
        }
    }

    /// Looks up a preset by name (`"gaz66"`).
    pub fn preset(name: &str) -> Option<Self> {
        match name {
            "gaz66" => Some(Self::gaz66()),
            _ => None,
        }
    }

    /// Names of all presets, for error messages.
    pub const PRESETS: &'static [&'static str] = &["gaz66"];

    /// Names of all parameters in the order of MODEL.md section 6.
    pub fn parameter_names() -> impl Iterator<Item = &'static str> {
        TABLE.iter().map(|(n, _, _)| *n)
    }

    /// SI unit of a parameter, `None` for an unknown name.
    pub fn unit_of(name: &str) -> Option<&'static str> {
        TABLE
            .iter()
            .find(|(n, _, _)| *n == name)
            .map(|(_, u, _)| *u)
    }

    fn slot_mut(&mut self, name: &str) -> Option<&mut f64> {
        Some(match name {
            "m_b" => &mut self.m_b,
            "m_c1" => &mut self.m_c1,
            "m_c2" => &mut self.m_c2,
            "j_bx" => &mut self.j_bx,
            "j_by" => &mut self.j_by,
            "j_c1" => &mut self.j_c1,
            "j_c2" => &mut self.j_c2,
            "k_tf" => &mut self.k_tf,
            "k_tr" => &mut self.k_tr,
            "c_tf" => &mut self.c_tf,
            "c_tr" => &mut self.c_tr,
            "k_lf" => &mut self.k_lf,
            "k_lr" => &mut self.k_lr,
            "c_lf" => &mut self.c_lf,
            "c_lr" => &mut self.c_lr,
            "a1" => &mut self.a1,
            "a2" => &mut self.a2,
            "b" => &mut self.b,
            "c" => &mut self.c,
            _ => return None,
        })
    }

    /// Value of a parameter by its symbol, `None` for an unknown name.
    pub fn get(&self, name: &str) -> Option<f64> {
        let index = TABLE.iter().position(|(n, _, _)| *n == name)?;
        Some(self.values()[index])
    }

    /// Every parameter's value, in the order of [`Vehicle::parameter_names`].
    pub fn values(&self) -> [f64; 19] {
        [
            self.m_b, self.m_c1, self.m_c2, self.j_bx, self.j_by, self.j_c1, self.j_c2, self.k_tf,
            self.k_tr, self.c_tf, self.c_tr, self.k_lf, self.k_lr, self.c_lf, self.c_lr, self.a1,
            self.a2, self.b, self.c,
        ]
    }

    /// Overrides a parameter by its symbol. Does not validate the value: call
    /// [`Vehicle::validate`] once all overrides are applied.
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), ParamError> {
        match self.slot_mut(name) {
            Some(slot) => {
                *slot = value;
                Ok(())
            }
            None => Err(ParamError::UnknownParameter {
                name: name.to_owned(),
            }),
        }
    }

    /// Checks that every parameter is finite, masses, inertias, stiffnesses and lengths are
    /// positive and damping is non-negative.
    pub fn validate(&self) -> Result<(), ParamError> {
        for ((name, unit, kind), value) in TABLE.into_iter().zip(self.values()) {
            let ok = value.is_finite()
                && match kind {
                    Kind::Positive => value > 0.0,
                    Kind::NonNegative => value >= 0.0,
                };
            if !ok {
                let expected = match kind {
                    Kind::Positive => "a finite value greater than zero",
                    Kind::NonNegative => "a finite value of zero or more",
                };
                return Err(ParamError::OutOfRange {
                    name,
                    value,
                    unit,
                    expected,
                });
            }
        }
        Ok(())
    }

    /// Wheelbase `d_a = a1 + a2` [m].
    pub fn wheelbase_m(&self) -> f64 {
        self.a1 + self.a2
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_parameter_can_be_read_and_overridden() {
        let mut v = Vehicle::gaz66();
        for (i, name) in Vehicle::parameter_names().enumerate() {
            let value = 10.0 + i as f64;
            v.set(name, value).unwrap();
            assert_eq!(v.get(name), Some(value));
            assert_eq!(v.values()[i], value, "{name} is at its place in values()");
        }
        assert!(v.set("k_tx", 1.0).is_err());
    }

    #[test]
    fn validation_names_the_parameter() {
        let mut v = Vehicle::gaz66();
        v.validate().unwrap();
        v.c_tf = 0.0;
        v.validate().unwrap();
        v.m_c1 = -1.0;
        let msg = v.validate().unwrap_err().to_string();
        assert!(msg.contains("m_c1"), "{msg}");
        let mut v = Vehicle::gaz66();
        v.k_lr = f64::NAN;
        assert!(v.validate().unwrap_err().to_string().contains("k_lr"));
    }
}

//! Materials of the two bodies: the composite contact modulus and the yield
//! pressure of the simplified elastic-perfectly plastic model.

/// Errors in material parameters.
#[derive(Clone, Debug, thiserror::Error, PartialEq)]
pub enum MaterialError {
    /// A Young's modulus or a strength that is not positive and finite.
    #[error("{0} must be positive and finite, got {1}")]
    NotPositive(&'static str, f64),
    /// A Poisson's ratio outside `[-1, 0.5]`.
    #[error("{0} must lie in [-1, 0.5], got {1}")]
    Poisson(&'static str, f64),
    /// Two bodies whose composite compliance `1/E*` (1/Pa) is zero: both
    /// rigid, or a rigid one against one of Poisson's ratio -1.
    #[error(
        "the composite compliance 1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2 is {0:e} 1/Pa: the contact would be \
         infinitely stiff (both bodies rigid, or a Poisson's ratio of -1 against a rigid body); give at least one \
         body a finite modulus and a Poisson's ratio above -1"
    )]
    NoCompliance(f64),
}

/// How stiff the contact is: the composite modulus `E*` (Pa) given, or the
/// two bodies' Young's moduli (Pa) and Poisson's ratios.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Stiffness {
    /// `E*` itself (Pa).
    Modulus(f64),
    /// Two bodies: `1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2`; `E2 = infinity`
    /// for a rigid counter-body.
    Bodies {
        /// Young's modulus of body 1 (Pa).
        e1: f64,
        /// Poisson's ratio of body 1.
        nu1: f64,
        /// Young's modulus of body 2 (Pa).
        e2: f64,
        /// Poisson's ratio of body 2.
        nu2: f64,
    },
}

/// Where the contact yields: never (elastic), at a yield pressure `p_max`
/// (Pa), or at `p_max = 3 S` from the softer body's yield strength `S` (Pa).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Yield {
    /// Elastic contact.
    #[default]
    Elastic,
    /// The yield pressure (Pa).
    Pmax(f64),
    /// The yield strength of the softer body (Pa).
    Strength(f64),
}

/// A checked material: the composite modulus and the yield pressure, with
/// what they were made from (for reports).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// Composite contact modulus `E*` (Pa).
    pub modulus: f64,
    /// Yield pressure (Pa); `None` for elastic contact.
    pub pmax: Option<f64>,
    /// How the modulus was given.
    pub stiffness: Stiffness,
    /// How the yield pressure was given.
    pub yield_: Yield,
}

impl Material {
    /// The material of `stiffness` and `yield_`, every number checked: moduli
    /// and strengths positive (`E2` may be infinite), Poisson's ratios in
    /// `[-1, 0.5]`.
    pub fn new(stiffness: Stiffness, yield_: Yield) -> Result<Material, MaterialError> {
        let modulus = match stiffness {
            Stiffness::Modulus(e) => {
                if !(e.is_finite() && e > 0.0) {
                    return Err(MaterialError::NotPositive("modulus", e));
                }
                e
            }
            Stiffness::Bodies { e1, nu1, e2, nu2 } => contact_modulus(e1, nu1, e2, nu2)?,
        };
        let pmax = match yield_ {
            Yield::Elastic => None,
            Yield::Pmax(p) => {
                if !(p.is_finite() && p > 0.0) {
                    return Err(MaterialError::NotPositive("p_max", p));
                }
                Some(p)
            }
            Yield::Strength(s) => Some(yield_pressure(s)?),
        };
        Ok(Material { modulus, pmax, stiffness, yield_ })
    }

    /// The yield strength `S` of the softer body (Pa): as given, or
    /// `p_max / 3` (the inverse of [`yield_pressure`]); `None` for elastic
    /// contact. What the stresses below the surface are read against.
    pub fn yield_strength(&self) -> Option<f64> {
        match self.yield_ {
            Yield::Elastic => None,
            Yield::Pmax(p) => Some(p / 3.0),
            Yield::Strength(s) => Some(s),
        }
    }
}

/// Composite contact modulus `E*` (Pa) of two elastic bodies:
/// `1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2` (Johnson, Contact Mechanics,
/// eq. 4.15); `E1`, `E2` in Pa. A rigid body is `E = infinity`.
pub fn contact_modulus(e1: f64, nu1: f64, e2: f64, nu2: f64) -> Result<f64, MaterialError> {
    for (name, e) in [("E1", e1), ("E2", e2)] {
        if e.is_nan() || e <= 0.0 {
            return Err(MaterialError::NotPositive(name, e));
        }
    }
    for (name, nu) in [("nu1", nu1), ("nu2", nu2)] {
        if !(-1.0..=0.5).contains(&nu) {
            return Err(MaterialError::Poisson(name, nu));
        }
    }
    let compliance = (1.0 - nu1 * nu1) / e1 + (1.0 - nu2 * nu2) / e2;
    if compliance.is_nan() || compliance <= 0.0 {
        return Err(MaterialError::NoCompliance(compliance));
    }
    Ok(1.0 / compliance)
}

/// Yield pressure `p_max = 3 S` (Pa) from the yield strength `S` (Pa) of the
/// softer body (Abbott and Firestone, as cited in the paper).
pub fn yield_pressure(strength: f64) -> Result<f64, MaterialError> {
    if strength.is_finite() && strength > 0.0 {
        Ok(3.0 * strength)
    } else {
        Err(MaterialError::NotPositive("yield strength", strength))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_yield_strength_is_the_given_one_or_a_third_of_p_max() {
        let material = |y| Material::new(Stiffness::Modulus(1e11), y).unwrap();
        assert_eq!(material(Yield::Strength(1e9)).yield_strength(), Some(1e9));
        assert_eq!(material(Yield::Strength(1e9)).pmax, Some(3e9));
        assert_eq!(material(Yield::Pmax(3e9)).yield_strength(), Some(1e9));
        assert_eq!(material(Yield::Elastic).yield_strength(), None);
    }

    #[test]
    fn two_bodies_without_compliance_are_refused_in_the_units_of_a_compliance() {
        let e = contact_modulus(f64::INFINITY, 0.3, f64::INFINITY, 0.3).unwrap_err();
        assert_eq!(e, MaterialError::NoCompliance(0.0));
        let message = e.to_string();
        assert!(message.contains("1/Pa") && !message.contains(" Pa,") && message.contains("infinitely stiff"));
        assert_eq!(contact_modulus(100e9, -1.0, f64::INFINITY, 0.3), Err(MaterialError::NoCompliance(0.0)));
    }

    #[test]
    fn steel_on_steel_contact_modulus() {
        // E = 210 GPa, nu = 0.3 for both: E* = E / (2 (1 - nu^2)).
        let e = contact_modulus(210e9, 0.3, 210e9, 0.3).unwrap();
        assert!((e / (210e9 / (2.0 * 0.91)) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn rigid_counter_body_leaves_the_plane_strain_modulus() {
        let e = contact_modulus(70e9, 0.33, f64::INFINITY, 0.2).unwrap();
        assert!((e / (70e9 / (1.0 - 0.33f64.powi(2))) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn a_material_is_checked_once_whichever_way_it_is_given() {
        let m = Material::new(Stiffness::Modulus(100e9), Yield::Strength(1e9)).unwrap();
        assert_eq!((m.modulus, m.pmax), (100e9, Some(3e9)));
        let b = Material::new(Stiffness::Bodies { e1: 210e9, nu1: 0.3, e2: f64::INFINITY, nu2: 0.3 }, Yield::Elastic);
        assert!((b.unwrap().modulus / (210e9 / 0.91) - 1.0).abs() < 1e-15);
        assert_eq!(
            Material::new(Stiffness::Modulus(0.0), Yield::Elastic),
            Err(MaterialError::NotPositive("modulus", 0.0))
        );
        assert_eq!(
            Material::new(Stiffness::Modulus(1e9), Yield::Pmax(-1.0)),
            Err(MaterialError::NotPositive("p_max", -1.0))
        );
    }

    #[test]
    fn bad_materials_are_refused() {
        assert!(matches!(contact_modulus(0.0, 0.3, 1e9, 0.3), Err(MaterialError::NotPositive("E1", _))));
        assert!(matches!(contact_modulus(1e9, 0.6, 1e9, 0.3), Err(MaterialError::Poisson("nu1", _))));
        assert!(matches!(contact_modulus(1e9, 0.3, f64::NAN, 0.3), Err(MaterialError::NotPositive("E2", _))));
        assert!(contact_modulus(f64::INFINITY, 0.3, f64::INFINITY, 0.3).is_err());
        assert_eq!(yield_pressure(1e9), Ok(3e9));
        assert!(yield_pressure(-1.0).is_err());
    }
}

//! Bead materials: the paper's Table I presets and custom materials.
//!
//! A material is given the way the paper's Table I gives it — the mass of one bead of radius
//! [`PAPER_RADIUS_MM`], Young's modulus and Poisson ratio. A bead of another radius keeps the
//! material's density, so its mass scales as (R / 2.38 mm)³ ([`Material::mass_at_radius_g`]).
//! The contact stiffness of two beads is Hertz's ([`hertz_stiffness`]; the model document,
//! `docs/model.md`, "Contacts and the wall").

use serde::{Deserialize, Serialize};

/// Radius of the paper's beads (mm); the default radius of every scene.
pub const PAPER_RADIUS_MM: f64 = 2.38;

/// Elastic and inertial properties of one bead material.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Material {
    /// Name used in reports (`steel`, `ptfe`, `brass`, or the user's name).
    pub name: String,
    /// Mass (g) of one bead of radius `reference_radius_mm`.
    pub mass_g: f64,
    /// Young's modulus (GPa).
    pub young_gpa: f64,
    /// Poisson ratio (dimensionless, in (−1, 0.5)).
    pub poisson: f64,
    /// Radius (mm) at which `mass_g` is the bead mass; default [`PAPER_RADIUS_MM`].
    pub reference_radius_mm: f64,
}

/// Names of the built-in presets, in the order of the paper's Table I.
pub const PRESET_NAMES: [&str; 3] = ["steel", "ptfe", "brass"];

/// Why a material is not physical.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MaterialError {
    /// A name that is no preset (nor, in a manifest, a `[materials.NAME]` table).
    #[error("unknown material preset '{name}' (expected one of: steel, ptfe, brass)")]
    UnknownPreset {
        /// The name given.
        name: String,
    },
    /// A property that is not finite or out of its range.
    #[error("material '{name}': {field} = {value} is not physical (expected {expected})")]
    NotPhysical {
        /// The material's name.
        name: String,
        /// `mass_g`, `young_gpa`, `poisson` or `reference_radius_mm`.
        field: &'static str,
        /// Its value (g, GPa, dimensionless, mm).
        value: f64,
        /// The range it must be in.
        expected: &'static str,
    },
}

impl Material {
    /// Stainless steel, Table I: m = 0.45 g, E = 193 GPa, ν = 0.30.
    pub fn steel() -> Self {
        Self::custom("steel", 0.45, 193.0, 0.30)
    }
    /// PTFE (teflon), Table I: m = 0.123 g, E = 1.46 GPa, ν = 0.46.
    pub fn ptfe() -> Self {
        Self::custom("ptfe", 0.123, 1.46, 0.46)
    }
    /// Brass, Table I: m = 0.48 g, E = 103 GPa, ν = 0.34.
    pub fn brass() -> Self {
        Self::custom("brass", 0.48, 103.0, 0.34)
    }

    /// A custom material whose `mass_g` is the mass of a bead of the paper's radius.
    pub fn custom(name: &str, mass_g: f64, young_gpa: f64, poisson: f64) -> Self {
        Material {
            name: name.to_string(),
            mass_g,
            young_gpa,
            poisson,
            reference_radius_mm: PAPER_RADIUS_MM,
        }
    }

    /// A preset by name (case-insensitive; `teflon` is accepted for `ptfe`).
    pub fn preset(name: &str) -> Result<Self, MaterialError> {
        match name.to_ascii_lowercase().as_str() {
            "steel" => Ok(Self::steel()),
            "ptfe" | "teflon" => Ok(Self::ptfe()),
            "brass" => Ok(Self::brass()),
            _ => Err(MaterialError::UnknownPreset {
                name: name.to_string(),
            }),
        }
    }

    /// Checks that every property is finite and physical.
    pub fn validate(&self) -> Result<(), MaterialError> {
        let bad = |field, value, expected| MaterialError::NotPhysical {
            name: self.name.clone(),
            field,
            value,
            expected,
        };
        if !(self.mass_g.is_finite() && self.mass_g > 0.0) {
            return Err(bad("mass_g", self.mass_g, "a finite mass > 0 g"));
        }
        if !(self.young_gpa.is_finite() && self.young_gpa > 0.0) {
            return Err(bad("young_gpa", self.young_gpa, "a finite modulus > 0 GPa"));
        }
        if !(self.poisson.is_finite() && self.poisson > -1.0 && self.poisson < 0.5) {
            return Err(bad("poisson", self.poisson, "a ratio in (-1, 0.5)"));
        }
        if !(self.reference_radius_mm.is_finite() && self.reference_radius_mm > 0.0) {
            return Err(bad(
                "reference_radius_mm",
                self.reference_radius_mm,
                "a finite radius > 0 mm",
            ));
        }
        Ok(())
    }

    /// Young's modulus in the code's units, N/mm² (1 GPa = 1000 N/mm²).
    pub fn young_n_mm2(&self) -> f64 {
        self.young_gpa * 1000.0
    }

    /// Density (g/mm³) implied by `mass_g` at `reference_radius_mm`.
    pub fn density_g_mm3(&self) -> f64 {
        self.mass_g / (4.0 / 3.0 * std::f64::consts::PI * self.reference_radius_mm.powi(3))
    }

    /// Mass (g) of a bead of this material with radius `radius_mm` (same density).
    pub fn mass_at_radius_g(&self, radius_mm: f64) -> f64 {
        self.mass_g * (radius_mm / self.reference_radius_mm).powi(3)
    }
}

/// Hertz stiffness `k` (N/mm^{3/2}) of the contact of two spheres: `F = k δ^{3/2}` with
/// `k = (4/3) E* sqrt(R*)`, `1/E* = (1-ν₁²)/E₁ + (1-ν₂²)/E₂`, `1/R* = 1/R₁ + 1/R₂`.
/// For identical beads `k / m` is the model document's (`docs/model.md`)
/// `A = E sqrt(2R) / (3 m (1 - ν²))`.
pub fn hertz_stiffness(m1: &Material, r1_mm: f64, m2: &Material, r2_mm: f64) -> f64 {
    let inv_e = (1.0 - m1.poisson * m1.poisson) / m1.young_n_mm2()
        + (1.0 - m2.poisson * m2.poisson) / m2.young_n_mm2();
    let r_eff = r1_mm * r2_mm / (r1_mm + r2_mm);
    4.0 / 3.0 / inv_e * r_eff.sqrt()
}

/// Hertz stiffness `k` (N/mm^{3/2}) of a sphere (material `bead`, radius `r_mm`) pressed on a
/// flat: `k = (4/3) E* sqrt(R)` (R* = R, the flat's radius being infinite) with
/// `1/E* = (1-ν_b²)/E_b + (1-ν_w²)/E_w` for a flat of Young's modulus `E_w` (GPa) and Poisson ratio
/// `ν_w` given as `wall = Some((young_gpa, poisson))`, or `1/E* = (1-ν_b²)/E_b` for a rigid flat
/// (`None`). A flat of the bead's own material is √2 × the two-sphere [`hertz_stiffness`] of two
/// such beads; a rigid one 2√2 × (the model document, `docs/model.md`, "Crystals").
pub fn flat_stiffness(bead: &Material, r_mm: f64, wall: Option<(f64, f64)>) -> f64 {
    let mut inv_e = (1.0 - bead.poisson * bead.poisson) / bead.young_n_mm2();
    if let Some((young_gpa, poisson)) = wall {
        inv_e += (1.0 - poisson * poisson) / (young_gpa * 1000.0);
    }
    4.0 / 3.0 / inv_e * r_mm.sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The reference values of A (mm^-1/2 ms^-2) for the three presets (`docs/model.md`,
    /// "Reference figures").
    #[test]
    fn a_matches_model_reference() {
        for (mat, a_ref) in [
            (Material::steel(), 342756.0),
            (Material::ptfe(), 10949.2),
            (Material::brass(), 176453.0),
        ] {
            let k = hertz_stiffness(&mat, PAPER_RADIUS_MM, &mat, PAPER_RADIUS_MM);
            let a = k / mat.mass_g;
            // The reference is printed to 6 significant figures.
            assert!((a / a_ref - 1.0).abs() < 1e-5, "{}: A = {a}", mat.name);
            let e = mat.young_n_mm2();
            let a_model = e * (2.0 * PAPER_RADIUS_MM).sqrt()
                / (3.0 * mat.mass_g * (1.0 - mat.poisson.powi(2)));
            assert!((a / a_model - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn presets_validate_and_bad_values_are_named() {
        for n in PRESET_NAMES {
            Material::preset(n).unwrap().validate().unwrap();
        }
        assert!(Material::preset("wood").is_err());
        let mut m = Material::steel();
        m.poisson = 0.5;
        let e = m.validate().unwrap_err().to_string();
        assert!(e.contains("poisson"), "{e}");
    }
}

//! The experiment's geometry: a chain of beads, the striker, an optional wall.
//!
//! Bead 0 is the striker, launched at `impact_velocity_m_s` (= mm/ms) into beads 1..=N, which
//! start at rest, touching, with no precompression (paper, "Model"; the model document,
//! `docs/model.md`, "Chain, striker, wall"). Beads may differ in material and radius (periodic
//! crystals, e.g. a steel–PTFE dimer). Beyond the paper (`docs/model.md`, "Crystals: patterns,
//! strikers, walls, static load"): the wall's contact law ([`WallContact`]) and a static load —
//! a force `precompression_n` pushing bead 1 toward the wall and gravity's share along a guide
//! tilted by `tilt_deg` — from which the chain starts in static equilibrium
//! ([`crate::chain::statics`]).

use crate::chain::material::{
    flat_stiffness, hertz_stiffness, Material, MaterialError, PAPER_RADIUS_MM,
};
use serde::{Deserialize, Serialize};

/// One bead: its material and radius.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Bead {
    /// Its material (mass at the reference radius, E, ν).
    pub material: Material,
    /// Radius (mm).
    pub radius_mm: f64,
}

impl Bead {
    /// Mass (g): the material's density times the bead's volume.
    pub fn mass_g(&self) -> f64 {
        self.material.mass_at_radius_g(self.radius_mm)
    }
}

/// A chain of N beads plus the striker.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    /// `beads[0]` is the striker; `beads[1..=N]` the chain.
    pub beads: Vec<Bead>,
    /// A wall after bead N, its contact law `support.wall_contact` (default in manifests:
    /// true).
    pub wall: bool,
    /// Striker speed at first contact, m/s (= mm/ms).
    pub impact_velocity_m_s: f64,
    /// The wall's contact law and the static load (default: the paper's wall, no load).
    #[serde(flatten)]
    pub support: Support,
}

/// What holds and loads the chain beyond the paper: the wall's contact law and the static load.
/// The default is the paper's: bead N's bead–bead stiffness at the wall, no load.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Support {
    /// The wall's contact law, when there is a wall (default: the paper's, bead N's bead–bead
    /// stiffness).
    #[serde(default, skip_serializing_if = "WallContact::is_bead_like")]
    pub wall_contact: WallContact,
    /// Static force F0 ≥ 0 (N) pushing bead 1 toward the wall at all times (default 0).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub precompression_n: f64,
    /// Tilt of the guide toward the wall, in [0, 90) degrees: every bead feels g·sin θ along
    /// the chain (default 0).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub tilt_deg: f64,
}

impl Support {
    /// Whether there is a static load (precompression or tilt).
    pub fn has_static_load(&self) -> bool {
        self.precompression_n != 0.0 || self.tilt_deg != 0.0
    }
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

/// The elastic constants of a flat wall.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WallMaterial {
    /// Name used in reports and manifests (a preset's, or the user's).
    pub name: String,
    /// Young's modulus (GPa).
    pub young_gpa: f64,
    /// Poisson ratio, in (−1, 0.5).
    pub poisson: f64,
}

impl From<&Material> for WallMaterial {
    fn from(m: &Material) -> Self {
        WallMaterial {
            name: m.name.clone(),
            young_gpa: m.young_gpa,
            poisson: m.poisson,
        }
    }
}

/// How bead N touches the wall (the model document, `docs/model.md`, "Crystals").
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", tag = "kind")]
pub enum WallContact {
    /// The paper's convention (`wall = true`): bead N's own bead–bead stiffness.
    #[default]
    BeadLike,
    /// A flat wall of a material: sphere-on-flat Hertz, R* = R_N, E* from both materials.
    Flat(WallMaterial),
    /// The rigid limit of a flat wall: E* from bead N alone.
    Rigid,
}

impl WallContact {
    /// Whether this is the paper's convention (the default).
    pub fn is_bead_like(&self) -> bool {
        *self == WallContact::BeadLike
    }

    /// Stiffness (N/mm^{3/2}) of the contact of `bead` with this wall.
    pub fn stiffness(&self, bead: &Bead) -> f64 {
        let (m, r) = (&bead.material, bead.radius_mm);
        match self {
            WallContact::BeadLike => hertz_stiffness(m, r, m, r),
            WallContact::Flat(w) => flat_stiffness(m, r, Some((w.young_gpa, w.poisson))),
            WallContact::Rigid => flat_stiffness(m, r, None),
        }
    }
}

/// Why a scene cannot be simulated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SceneError {
    /// No bead besides the striker (the value: N, the beads after it).
    #[error("the chain needs at least 1 bead besides the striker (got {0})")]
    TooFewBeads(usize),
    /// A radius that is not finite and > 0.
    #[error("bead {index}: radius {value} mm is not physical (expected a finite radius > 0)")]
    BadRadius {
        /// The bead (0: the striker).
        index: usize,
        /// Its radius (mm).
        value: f64,
    },
    /// An impact velocity (m/s) that is not finite and > 0.
    #[error("impact velocity {0} m/s is not physical (expected a finite speed > 0)")]
    BadVelocity(f64),
    /// A bead's material is not physical.
    #[error("bead {index}: {source}")]
    Material {
        /// The bead (0: the striker).
        index: usize,
        /// What is wrong with its material.
        #[source]
        source: MaterialError,
    },
    /// A precompression (N) that is not finite and ≥ 0.
    #[error("precompression {0} N is not physical (expected a finite force >= 0 N)")]
    BadPrecompression(f64),
    /// A tilt (degrees) outside [0, 90).
    #[error("tilt {0} degrees is not allowed (expected an angle in [0, 90) degrees)")]
    BadTilt(f64),
    /// A precompression or tilt in a scene without a wall.
    #[error("a static load (precompression or tilt) needs a wall to hold the chain (the scene has none)")]
    StaticLoadWithoutWall,
    /// A flat wall's elastic constant out of range.
    #[error("wall '{name}': {field} = {value} is not physical (expected {expected})")]
    BadWall {
        /// The wall material's name.
        name: String,
        /// `young_gpa` or `poisson`.
        field: &'static str,
        /// Its value (GPa, or dimensionless).
        value: f64,
        /// The range it must be in.
        expected: &'static str,
    },
}

impl Scene {
    /// N identical beads of `material` (radius `radius_mm`), struck by one more of them.
    pub fn uniform(
        material: Material,
        n_beads: usize,
        radius_mm: f64,
        wall: bool,
        impact_velocity_m_s: f64,
    ) -> Self {
        let bead = Bead {
            material,
            radius_mm,
        };
        Scene {
            beads: vec![bead; n_beads + 1],
            wall,
            impact_velocity_m_s,
            support: Support::default(),
        }
    }

    /// The paper's set-up: `n_beads` beads of the paper's radius (2.38 mm) with a wall.
    pub fn paper(material: Material, n_beads: usize, impact_velocity_m_s: f64) -> Self {
        Self::uniform(
            material,
            n_beads,
            PAPER_RADIUS_MM,
            true,
            impact_velocity_m_s,
        )
    }

    /// A periodic chain: bead n (1..=N) takes `cell[(n - 1) % cell.len()]`; the striker is
    /// `striker`.
    pub fn periodic(
        striker: Bead,
        cell: &[Bead],
        n_beads: usize,
        wall: bool,
        impact_velocity_m_s: f64,
    ) -> Self {
        let mut beads = vec![striker];
        beads.extend((0..n_beads).map(|i| cell[i % cell.len()].clone()));
        Scene {
            beads,
            wall,
            impact_velocity_m_s,
            support: Support::default(),
        }
    }

    /// The same scene with a wall of contact law `contact`.
    pub fn with_wall(self, contact: WallContact) -> Self {
        Scene {
            wall: true,
            support: Support {
                wall_contact: contact,
                ..self.support
            },
            ..self
        }
    }

    /// The same scene under a static load: `precompression_n` (N) on bead 1 toward the wall and
    /// a guide tilted by `tilt_deg` (degrees) toward it.
    pub fn with_static_load(self, precompression_n: f64, tilt_deg: f64) -> Self {
        Scene {
            support: Support {
                precompression_n,
                tilt_deg,
                ..self.support
            },
            ..self
        }
    }

    /// Whether the scene has a static load (precompression or tilt): the chain then starts
    /// from its static equilibrium.
    pub fn has_static_load(&self) -> bool {
        self.support.has_static_load()
    }

    /// N, the number of chain beads (the striker not counted).
    pub fn n_beads(&self) -> usize {
        self.beads.len().saturating_sub(1)
    }

    /// Checks the scene is physical.
    pub fn validate(&self) -> Result<(), SceneError> {
        if self.beads.len() < 2 {
            return Err(SceneError::TooFewBeads(self.n_beads()));
        }
        for (index, b) in self.beads.iter().enumerate() {
            b.material
                .validate()
                .map_err(|source| SceneError::Material { index, source })?;
            if !(b.radius_mm.is_finite() && b.radius_mm > 0.0) {
                return Err(SceneError::BadRadius {
                    index,
                    value: b.radius_mm,
                });
            }
        }
        let v = self.impact_velocity_m_s;
        if !(v.is_finite() && v > 0.0) {
            return Err(SceneError::BadVelocity(v));
        }
        self.validate_crystal()
    }

    /// The wall's material and the static load.
    fn validate_crystal(&self) -> Result<(), SceneError> {
        let f0 = self.support.precompression_n;
        if !(f0.is_finite() && f0 >= 0.0) {
            return Err(SceneError::BadPrecompression(f0));
        }
        let tilt = self.support.tilt_deg;
        if !(tilt.is_finite() && (0.0..90.0).contains(&tilt)) {
            return Err(SceneError::BadTilt(tilt));
        }
        if self.has_static_load() && !self.wall {
            return Err(SceneError::StaticLoadWithoutWall);
        }
        if let WallContact::Flat(w) = &self.support.wall_contact {
            let bad = |field, value, expected| SceneError::BadWall {
                name: w.name.clone(),
                field,
                value,
                expected,
            };
            if !(w.young_gpa.is_finite() && w.young_gpa > 0.0) {
                return Err(bad("young_gpa", w.young_gpa, "a finite modulus > 0 GPa"));
            }
            if !(w.poisson.is_finite() && w.poisson > -1.0 && w.poisson < 0.5) {
                return Err(bad("poisson", w.poisson, "a ratio in (-1, 0.5)"));
            }
        }
        Ok(())
    }
}

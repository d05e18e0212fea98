//! The experiment's geometry: a chain of beads, the striker, an optional wall.
//!
//! Bead 0 is the striker, launched at `impact_velocity_m_s` (= mm/ms) into beads 1..=N, which
//! start at rest, touching, with no precompression (paper, "Model"; the model document,
//! `docs/model.md`, "Chain, striker, wall"). Beads may differ in material and radius (periodic
//! crystals, e.g. a steel–PTFE dimer).

use crate::chain::material::{Material, MaterialError, PAPER_RADIUS_MM};
use serde::{Deserialize, Serialize};

/// One bead: its material and radius.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Bead {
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
    /// Rigid wall after bead N (default in manifests: true).
    pub wall: bool,
    /// Striker speed at first contact, m/s (= mm/ms).
    pub impact_velocity_m_s: f64,
}

/// Why a scene cannot be simulated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SceneError {
    #[error("the chain needs at least 1 bead besides the striker (got {0})")]
    TooFewBeads(usize),
    #[error("bead {index}: radius {value} mm is not physical (expected a finite radius > 0)")]
    BadRadius { index: usize, value: f64 },
    #[error("impact velocity {0} m/s is not physical (expected a finite speed > 0)")]
    BadVelocity(f64),
    #[error("bead {index}: {source}")]
    Material {
        index: usize,
        #[source]
        source: MaterialError,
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
        }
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
        Ok(())
    }
}

//! The chain an experiment describes: material, length, radius, wall and impact.
//!
//! [`ChainSpec`] is what a manifest says about the set-up (the model document, `docs/model.md`,
//! "Chain, striker, wall"): `beads` identical beads plus a striker (bead 0) of the same
//! material, all touching at rest, and optionally a rigid wall after bead N. It is held by an
//! [`Experiment`](super::Experiment), a [`SynthSpec`](super::synth::SynthSpec) and a
//! [`Truth`](super::synth::Truth), and [`ChainSpec::scene`] is the one place where such a
//! description becomes a [`Scene`] to simulate.

use crate::chain::material::{Material, PAPER_RADIUS_MM};
use crate::chain::scene::Scene;
use serde::{Deserialize, Serialize};

/// A uniform chain and its impact, as a manifest gives them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChainSpec {
    /// The chain's material (the striker's too).
    pub material: Material,
    /// N, the chain without the striker.
    pub beads: usize,
    /// Bead radius (mm).
    pub radius_mm: f64,
    /// Rigid wall after bead N.
    pub wall: bool,
    /// Striker speed (m/s).
    pub impact_velocity_m_s: f64,
}

impl ChainSpec {
    /// A chain with the manifest defaults: radius 2.38 mm and a wall.
    pub fn new(material: Material, beads: usize, impact_velocity_m_s: f64) -> Self {
        ChainSpec {
            material,
            beads,
            radius_mm: PAPER_RADIUS_MM,
            wall: true,
            impact_velocity_m_s,
        }
    }

    /// The scene to simulate: `beads` identical beads and a striker of the same material.
    pub fn scene(&self) -> Scene {
        Scene::uniform(
            self.material.clone(),
            self.beads,
            self.radius_mm,
            self.wall,
            self.impact_velocity_m_s,
        )
    }
}

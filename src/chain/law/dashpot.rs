//! The `dashpot` law: linear dashpots between touching neighbours, the `laplacian` (and
//! `contact`) law at α = 1, with one parameter θ = (γ) (the model document, `docs/model.md`,
//! "Dissipation laws"): `a_n += −γ L_n`, `L_n = δ̇_n − δ̇_{n+1}`. It dissipates `m γ Σ δ̇_c²`
//! for identical beads.

use super::dissipation::{Damping, Dissipation, N_SENS};
use super::laws::Law;
use super::params::{LawParam, Params};

/// The `dashpot` law: the per-bead term `B(L) = −γ L`; slot 0 is γ, slot 1 is unused.
#[derive(Debug, Clone, Copy)]
pub struct Dashpot {
    gamma: f64,
}

impl Dissipation for Dashpot {
    const LAW: Law = Law::Dashpot;
    const N_PARAMS: usize = 1;
    const BEAD_TERM: bool = true;

    #[inline(always)]
    fn of(p: &Params) -> Self {
        Dashpot {
            gamma: p.value(LawParam::Gamma),
        }
    }
    #[inline(always)]
    fn bead_term(&self, l: f64) -> f64 {
        -self.gamma * l
    }
    #[inline(always)]
    fn bead_term_lin(&self, l: f64) -> Damping {
        let mut d_theta = [0.0; N_SENS];
        d_theta[0] = -l;
        Damping {
            d: -self.gamma * l,
            d_l: -self.gamma,
            d_theta,
        }
    }
}

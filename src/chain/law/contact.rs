//! The `contact` law: a power of each contact's compression rate, equal and opposite on its
//! two beads (the model document, `docs/model.md`, "Dissipation laws"):
//!
//! ```text
//! a_n += g(δ̇_n) − g(δ̇_{n+1}),    g(x) = −γ sgn(x)|x|^α = D(x)
//! ```
//!
//! with `D` the paper's function of [`super::laplacian`] ([`PowerDamping`]: the same safe
//! evaluation at 0, the same fast power and the same θ = (α, γ)). Contact c pushes its right bead c by +g and its left bead c − 1 by −g,
//! so for identical beads without a wall the damping conserves momentum at any α, and it
//! dissipates `m γ Σ |δ̇_c|^{α+1}`. At α = 1 it is the `laplacian` (and `dashpot`) law.

use super::dissipation::{Damping, Dissipation};
use super::laplacian::PowerDamping;
use super::laws::Law;
use super::params::Params;

/// The `contact` law, θ = (α, γ): the per-contact term `g(δ̇) = −γ sgn(δ̇)|δ̇|^α`.
#[derive(Debug, Clone, Copy)]
pub struct ContactDamping(PowerDamping);

impl Dissipation for ContactDamping {
    const LAW: Law = Law::Contact;
    const N_PARAMS: usize = 2;
    const CONTACT_TERM: bool = true;
    const BATCHED: bool = true;

    #[inline(always)]
    fn of(p: &Params) -> Self {
        ContactDamping(PowerDamping::new(p))
    }
    #[inline(always)]
    fn contact_term(&self, rate: f64) -> f64 {
        self.0.value(rate)
    }
    #[inline(always)]
    fn contact_term_lin(&self, rate: f64) -> Damping {
        self.0.lin(rate)
    }
    #[inline(always)]
    fn contact_terms(&self, rate: &[f64], out: &mut [f64]) {
        self.0.values(rate, out)
    }
    #[inline(always)]
    fn contact_terms_lin(&self, rate: &[f64], out: &mut [Damping]) {
        self.0.values_lin(rate, out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bead's damping is `g(left) − g(right)`: at α = 1 the laplacian's `−γ (l − r)`.
    #[test]
    fn equal_and_opposite_on_the_two_beads() {
        let law = ContactDamping::of(&Params::of_law(Law::Contact, &[1.0, -4.0]).unwrap());
        let (l, r) = (0.3, -0.2);
        let a = law.damping_of_rates(l, r);
        assert!((a - 4.0 * (l - r)).abs() < 1e-15, "{a}");
        // A lone contact between beads 0 and 1: the two accelerations sum to 0.
        assert_eq!(
            law.damping_of_rates(0.0, 0.7) + law.damping_of_rates(0.7, 0.0),
            0.0
        );
    }
}

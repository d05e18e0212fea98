//! What a dissipation law gives the chain ([`Dissipation`], `docs/model.md`, "Dissipation
//! laws"): a closed contact's force ([`ContactForce`]), the per-bead and per-contact damping terms
//! with their derivatives ([`Damping`]), and what jumps when a contact opens or closes.

use super::laws::Law;
use super::params::Params;

/// Number of sensitivity slots for θ (the paper's (α, γ); a one-parameter law leaves slot 1 at
/// 0): a state block with sensitivities holds
/// `(y, v)` and then `(∂y/∂θ_p, ∂v/∂θ_p)` for each p.
pub const N_SENS: usize = 2;

/// Damping term `D(L) = -γ sgn(L)|L|^α` and its derivatives, safe at L = 0 (all zero there;
/// `|L|^α ln|L|` → 0 as L → 0).
#[derive(Debug, Clone, Copy, Default)]
pub struct Damping {
    /// D(L), an acceleration (mm/ms²).
    pub d: f64,
    /// ∂D/∂L
    pub d_l: f64,
    /// ∂D/∂θ: ∂D/∂α, ∂D/∂γ.
    pub d_theta: [f64; N_SENS],
}

/// A closed contact's force and its linearisation (δ > 0), for the sensitivities.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactForce {
    /// The force f(δ, δ̇) (N).
    pub f: f64,
    /// ∂f/∂δ (N/mm).
    pub f_d: f64,
    /// ∂f/∂δ̇ (N per mm/ms; 0 for an elastic contact).
    pub f_r: f64,
    /// ∂f/∂θ_q in slot order (0 for an elastic contact).
    pub f_theta: [f64; N_SENS],
}

/// One dissipation law as the chain uses it (the model document, `docs/model.md`,
/// "Dissipation laws"): the three places a law can act, each with its derivatives, and what
/// switches when a contact opens or closes. Bead n's acceleration is
///
/// ```text
/// a_n = (f(δ_n, δ̇_n) − f(δ_{n+1}, δ̇_{n+1})) / m_n  +  B(δ̇_n − δ̇_{n+1})  +  g(δ̇_n) − g(δ̇_{n+1})
/// ```
///
/// with the contact force `f` ([`Dissipation::contact_force`]; elastic `k δ^{3/2}` unless
/// [`Dissipation::VISCOUS_CONTACT`]), the per-bead term `B` of `L_n` ([`Dissipation::bead_term`],
/// if [`Dissipation::BEAD_TERM`]) and the per-contact term `g` ([`Dissipation::contact_term`], if
/// [`Dissipation::CONTACT_TERM`]; applied +g to a contact's right bead and −g to its left one).
/// An open contact has f = 0 and δ̇ = 0. Derivatives with respect to θ come in slot order
/// ([`Law::param_names`]; a one-parameter law leaves slot 1 at 0). The chain is generic over
/// the law (one monomorphisation per law, chosen once per simulation): the flags are constants,
/// so the terms a law does not have cost nothing.
pub trait Dissipation: Copy + Send + Sync + std::fmt::Debug {
    /// The law this type implements.
    const LAW: Law;
    /// Its number of parameters, `LAW.n_params()` (the sensitivity slots past it are 0).
    const N_PARAMS: usize;
    /// The contact force depends on δ̇ and θ (Kuwabara–Kono).
    const VISCOUS_CONTACT: bool = false;
    /// The law has a per-bead term B(L_n) (laplacian, dashpot).
    const BEAD_TERM: bool = false;
    /// The law has a per-contact term g(δ̇_c) (contact).
    const CONTACT_TERM: bool = false;
    /// Beads behind the wave may freeze with contacts compressed below the quiet threshold
    /// (`SimSettings::quiet_force_rel`): the paper's law, whose results (the bundled data,
    /// Table I) these thresholds give. The other laws freeze beads only in exact free flight (both
    /// contacts open), as with `quiet_force_rel = 0`: on a barely closed contact their
    /// linearisation is not small (the dashpot's `∂B/∂L = −γ`, Kuwabara–Kono's `∂f/∂δ ∝
    /// δ^{−1/2}`) and the sensitivities would err by up to 2e-4 of their peak; exact free flight
    /// costs them ≤ 4 % more bead evaluations (`docs/model.md`, "Skipping beads at rest and in
    /// free flight").
    const QUIET_CLOSED_CONTACTS: bool = false;

    /// The law's rate-dependent terms are costly (a power) and are evaluated over a chunk of
    /// beads at once ([`Dissipation::bead_terms`], [`Dissipation::contact_terms`]); the others
    /// are evaluated bead by bead in the one pass over the chunk.
    const BATCHED: bool = false;

    /// The law with the parameters of `p` (validated by the caller).
    fn of(p: &Params) -> Self;

    /// Force of a closed contact of stiffness `k` at compression `d` > 0 (`sq` = √d) and rate
    /// `rate`: elastic `k δ^{3/2}` by default.
    #[inline(always)]
    fn contact_force(&self, k: f64, d: f64, sq: f64, rate: f64) -> f64 {
        let _ = rate;
        k * d * sq
    }

    /// [`Dissipation::contact_force`] with its derivatives.
    #[inline(always)]
    fn contact_force_lin(&self, k: f64, d: f64, sq: f64, rate: f64) -> ContactForce {
        let _ = rate;
        ContactForce {
            f: k * d * sq,
            f_d: 1.5 * k * sq,
            ..Default::default()
        }
    }

    /// The per-bead term `B(L)` (acceleration; 0 unless [`Dissipation::BEAD_TERM`]).
    #[inline(always)]
    fn bead_term(&self, l: f64) -> f64 {
        let _ = l;
        0.0
    }

    /// `B(L)` with `∂B/∂L` and `∂B/∂θ`.
    #[inline(always)]
    fn bead_term_lin(&self, l: f64) -> Damping {
        let _ = l;
        Damping::default()
    }

    /// [`Dissipation::bead_term`] over a batch: `out[i] = B(l[i])` over `l`'s length (a law may
    /// vectorise it; the values are the single ones).
    #[inline(always)]
    fn bead_terms(&self, l: &[f64], out: &mut [f64]) {
        for (o, &x) in out.iter_mut().zip(l) {
            *o = self.bead_term(x);
        }
    }

    /// [`Dissipation::bead_term_lin`] over a batch.
    #[inline(always)]
    fn bead_terms_lin(&self, l: &[f64], out: &mut [Damping]) {
        for (o, &x) in out.iter_mut().zip(l) {
            *o = self.bead_term_lin(x);
        }
    }

    /// The per-contact term `g(δ̇)` (acceleration; 0 unless [`Dissipation::CONTACT_TERM`]).
    #[inline(always)]
    fn contact_term(&self, rate: f64) -> f64 {
        let _ = rate;
        0.0
    }

    /// `g(δ̇)` with `∂g/∂δ̇` (in the `d_l` field) and `∂g/∂θ`.
    #[inline(always)]
    fn contact_term_lin(&self, rate: f64) -> Damping {
        let _ = rate;
        Damping::default()
    }

    /// [`Dissipation::contact_term`] over a batch: `out[i] = g(rate[i])` over `rate`'s length.
    #[inline(always)]
    fn contact_terms(&self, rate: &[f64], out: &mut [f64]) {
        for (o, &x) in out.iter_mut().zip(rate) {
            *o = self.contact_term(x);
        }
    }

    /// [`Dissipation::contact_term_lin`] over a batch.
    #[inline(always)]
    fn contact_terms_lin(&self, rate: &[f64], out: &mut [Damping]) {
        for (o, &x) in out.iter_mut().zip(rate) {
            *o = self.contact_term_lin(x);
        }
    }

    /// The rate-dependent damping acceleration of a bead whose left and right contacts have
    /// rates `left` and `right` (0 while open): `B(left − right) + g(left) − g(right)`. What
    /// jumps when a contact opens or closes with a non-zero rate (the velocity sensitivities'
    /// jump is the difference of this with the contact closed and open); the viscous contact
    /// force of Kuwabara–Kono is continuous through δ = 0 and is not part of it.
    #[inline(always)]
    fn damping_of_rates(&self, left: f64, right: f64) -> f64 {
        let bead = if Self::BEAD_TERM {
            self.bead_term(left - right)
        } else {
            0.0
        };
        if Self::CONTACT_TERM {
            bead + (self.contact_term(left) - self.contact_term(right))
        } else {
            bead
        }
    }
}

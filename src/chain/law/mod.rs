//! The dissipation laws the chain can carry (the model document, `docs/model.md`,
//! "Dissipation laws"), their parameters θ, and the [`Dissipation`] trait through which the
//! chain uses them (one type per law, one file each).
//!
//! | law | acceleration of bead n | θ |
//! |---|---|---|
//! | [`Law::Laplacian`] (the paper's Eq. 1, sign fixed) | `−γ sgn(L_n)|L_n|^α`, `L_n = δ̇_n − δ̇_{n+1}` | (α, γ) |
//! | [`Law::Contact`] | `−γ [s(δ̇_n) − s(δ̇_{n+1})]`, `s(x) = sgn(x)|x|^α` | (α, γ) |
//! | [`Law::Dashpot`] | `−γ L_n` (the two above at α = 1) | (γ) |
//! | [`Law::KuwabaraKono`] | `(f_n − f_{n+1})/m_n`, `f_c = max(0, k_c(δ^{3/2} + (3/2) τ δ^{1/2} δ̇))` | (τ, µs) |
//!
//! The sensors read the elastic Hertz force `k δ^{3/2}` for every law. A law's parameters
//! are, in the order of [`Law::params`] (their table: [`LawParam`]), the sensitivity parameters of a simulation
//! (slot q of a sensitivity block is the law's q-th parameter; a law with one parameter
//! leaves slot 1 at zero).

pub mod contact;
pub mod dashpot;
pub mod fastpow;
pub mod kuwabara_kono;
pub mod laplacian;
mod params;

pub use contact::ContactDamping;
pub use dashpot::Dashpot;
pub use kuwabara_kono::KuwabaraKono;
pub use laplacian::{damping, damping_value, Damping, Laplacian, PowerDamping, N_SENS};
pub use params::{LawParam, LawParamSpec, Params, ParamsError, ScanGrid, StepSize, MAX_LAW_PARAMS};

use serde::{Deserialize, Serialize};

/// A dissipation law (`--law NAME`; default `laplacian`, the paper's).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Law {
    /// The paper's Eq. (1): a power of the velocity Laplacian, θ = (α, γ).
    #[default]
    Laplacian,
    /// A power law of each contact's compression rate, equal and opposite on its two beads,
    /// θ = (α, γ).
    Contact,
    /// Linear dashpots between touching neighbours (α = 1), θ = (γ).
    Dashpot,
    /// Viscoelastic Hertz contacts (Kuwabara–Kono), θ = (τ in µs).
    KuwabaraKono,
}

impl Law {
    /// Every law, in the order of the documentation.
    pub const ALL: [Law; 4] = [
        Law::Laplacian,
        Law::Contact,
        Law::Dashpot,
        Law::KuwabaraKono,
    ];

    /// The law's name as the CLI, manifests and JSON spell it.
    pub const fn name(&self) -> &'static str {
        match self {
            Law::Laplacian => "laplacian",
            Law::Contact => "contact",
            Law::Dashpot => "dashpot",
            Law::KuwabaraKono => "kuwabara-kono",
        }
    }

    /// The law of a name (as [`Law::name`] spells it; case-insensitive).
    pub fn from_name(name: &str) -> Option<Law> {
        Law::ALL
            .into_iter()
            .find(|l| l.name().eq_ignore_ascii_case(name))
    }
}

impl std::fmt::Display for Law {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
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
    /// (`SimSettings::quiet_force_rel`): the paper law's behaviour since the first release
    /// (its numbers do not move). The other laws freeze beads only in exact free flight (both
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

/// Calls `$run` with the [`Dissipation`] type of `$p.law` built from `$p`: the one dispatch
/// of a simulation, e.g. `with_law!(p, |law| self.run_law(law, req))`.
macro_rules! with_law {
    ($p:expr, |$law:ident| $run:expr) => {{
        use $crate::chain::law::{
            ContactDamping, Dashpot, Dissipation, KuwabaraKono, Laplacian, Law,
        };
        let p = &$p;
        match p.law() {
            Law::Laplacian => {
                let $law = Laplacian::of(p);
                $run
            }
            Law::Contact => {
                let $law = ContactDamping::of(p);
                $run
            }
            Law::Dashpot => {
                let $law = Dashpot::of(p);
                $run
            }
            Law::KuwabaraKono => {
                let $law = KuwabaraKono::of(p);
                $run
            }
        }
    }};
}
pub(crate) use with_law;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameter_counts_agree() {
        assert_eq!(Laplacian::N_PARAMS, Laplacian::LAW.n_params());
        assert_eq!(ContactDamping::N_PARAMS, ContactDamping::LAW.n_params());
        assert_eq!(Dashpot::N_PARAMS, Dashpot::LAW.n_params());
        assert_eq!(KuwabaraKono::N_PARAMS, KuwabaraKono::LAW.n_params());
    }
}

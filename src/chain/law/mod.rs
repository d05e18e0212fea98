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
//! are, in the order of [`Law::param_names`], the sensitivity parameters of a simulation
//! (slot q of a sensitivity block is the law's q-th parameter; a law with one parameter
//! leaves slot 1 at zero).

pub mod contact;
pub mod dashpot;
pub mod fastpow;
pub mod kuwabara_kono;
pub mod laplacian;

pub use contact::ContactDamping;
pub use dashpot::Dashpot;
pub use kuwabara_kono::KuwabaraKono;
pub use laplacian::{damping, damping_value, Damping, Laplacian, PowerDamping, N_SENS};

use serde::{Deserialize, Serialize};

/// A dissipation law (`--law NAME`; default `laplacian`, the paper's).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize, clap::ValueEnum,
)]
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
    pub fn name(&self) -> &'static str {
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

    /// The names of the law's parameters θ, in slot order (JSON keys: each also has a
    /// `<name>_std`).
    pub fn param_names(&self) -> &'static [&'static str] {
        match self {
            Law::Laplacian | Law::Contact => &["alpha", "gamma"],
            Law::Dashpot => &["gamma"],
            Law::KuwabaraKono => &["tau_us"],
        }
    }

    /// Number of parameters θ (1 or 2).
    pub fn n_params(&self) -> usize {
        self.param_names().len()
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
        match p.law {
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

/// A law and its parameters: α and γ (γ in mm/ms² per (mm/ms)^α, `docs/model.md`, Units) for
/// the power laws, γ alone for the dashpot (α = 1), τ (µs) for Kuwabara–Kono. The fields a
/// law does not use are ignored by it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Params {
    /// Dissipation exponent α (> 0; 1 for the dashpot).
    pub alpha: f64,
    /// Dissipation prefactor γ (< 0 dissipates; 0 is the Hamiltonian chain).
    pub gamma: f64,
    /// Kuwabara–Kono's viscous time τ (µs, ≥ 0); 0 for the other laws.
    #[serde(default)]
    pub tau_us: f64,
    /// The law (default: [`Law::Laplacian`]).
    #[serde(default)]
    pub law: Law,
}

/// A parameter value the model cannot use.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamsError {
    #[error("alpha = {0} is not allowed (expected a finite exponent > 0)")]
    Alpha(f64),
    #[error("gamma = {0} is not allowed (expected a finite prefactor; < 0 dissipates)")]
    Gamma(f64),
    #[error("tau_us = {0} is not allowed (expected a finite viscous time >= 0 µs)")]
    Tau(f64),
    #[error("law {law} has {expected} parameter(s) ({names}), got {got}")]
    Count {
        law: Law,
        expected: usize,
        names: String,
        got: usize,
    },
}

impl Params {
    /// The paper's law with (α, γ).
    pub const fn new(alpha: f64, gamma: f64) -> Self {
        Params {
            alpha,
            gamma,
            tau_us: 0.0,
            law: Law::Laplacian,
        }
    }

    /// `law` with its parameters θ in the order of [`Law::param_names`]; the dashpot's α is 1.
    pub fn of_law(law: Law, theta: &[f64]) -> Result<Self, ParamsError> {
        if theta.len() != law.n_params() {
            return Err(ParamsError::Count {
                law,
                expected: law.n_params(),
                names: law.param_names().join(", "),
                got: theta.len(),
            });
        }
        let base = Params {
            alpha: 1.0,
            gamma: 0.0,
            tau_us: 0.0,
            law,
        };
        Ok(base.with_theta(theta))
    }

    /// θ, the law's parameters in slot order.
    pub fn theta(&self) -> Vec<f64> {
        match self.law {
            Law::Laplacian | Law::Contact => vec![self.alpha, self.gamma],
            Law::Dashpot => vec![self.gamma],
            Law::KuwabaraKono => vec![self.tau_us],
        }
    }

    /// The same law with θ replaced (entries past the law's parameters are ignored; missing
    /// ones keep their value).
    pub fn with_theta(&self, theta: &[f64]) -> Self {
        let mut p = *self;
        let get = |q: usize, old: f64| theta.get(q).copied().unwrap_or(old);
        match self.law {
            Law::Laplacian | Law::Contact => {
                p.alpha = get(0, p.alpha);
                p.gamma = get(1, p.gamma);
            }
            Law::Dashpot => {
                p.alpha = 1.0;
                p.gamma = get(0, p.gamma);
            }
            Law::KuwabaraKono => p.tau_us = get(0, p.tau_us),
        }
        p
    }

    /// The parameters the law uses are finite, α > 0, τ ≥ 0 (γ of either sign: γ > 0 feeds
    /// energy in, and is allowed).
    pub fn validate(&self) -> Result<(), ParamsError> {
        match self.law {
            Law::Laplacian | Law::Contact | Law::Dashpot => {
                if !(self.alpha.is_finite() && self.alpha > 0.0) {
                    return Err(ParamsError::Alpha(self.alpha));
                }
                if !self.gamma.is_finite() {
                    return Err(ParamsError::Gamma(self.gamma));
                }
            }
            Law::KuwabaraKono => {
                if !(self.tau_us.is_finite() && self.tau_us >= 0.0) {
                    return Err(ParamsError::Tau(self.tau_us));
                }
            }
        }
        Ok(())
    }
}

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

    #[test]
    fn theta_round_trips_for_every_law() {
        for law in Law::ALL {
            let theta: Vec<f64> = (0..law.n_params()).map(|q| 0.3 + q as f64).collect();
            let p = Params::of_law(law, &theta).unwrap();
            assert_eq!(p.theta(), theta, "{law}");
            assert_eq!(Law::from_name(law.name()), Some(law));
        }
        assert_eq!(Params::of_law(Law::Dashpot, &[-2.0]).unwrap().alpha, 1.0);
        assert!(Params::of_law(Law::Contact, &[1.0]).is_err());
    }
}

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
mod dissipation;
pub mod fastpow;
pub mod kuwabara_kono;
pub mod laplacian;
mod laws;
mod params;

pub use contact::ContactDamping;
pub use dashpot::Dashpot;
pub use dissipation::{ContactForce, Damping, Dissipation, N_SENS};
pub use kuwabara_kono::KuwabaraKono;
pub use laplacian::{damping, damping_value, Laplacian, PowerDamping};
pub use laws::Law;
pub use params::{LawParam, LawParamSpec, Params, ParamsError, ScanGrid, StepSize, MAX_LAW_PARAMS};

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

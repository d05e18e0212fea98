//! The paper's Eq. (1): `D(L) = −γ sgn(L) |L|^α` on the relative rate `L_n = δ̇_n − δ̇_{n+1}`,
//! with θ = (α, γ), and its derivatives (the model document, `docs/model.md`, "Equations of
//! motion" and "Units").
//!
//! The law's value ([`damping_value`], the forward solve) and its value with `∂D/∂L` and
//! `∂D/∂θ` ([`damping`], the sensitivities) are the per-bead term of [`Laplacian`], its
//! [`Dissipation`]; the `contact` law applies the same function to each contact's rate
//! ([`super::ContactDamping`]). The arithmetic is the paper law's since the first release:
//! its numbers (the README's Table I) do not move.

use super::{Dissipation, Law, Params};

/// Number of sensitivity slots for θ (the paper's (α, γ); a one-parameter law leaves slot 1 at
/// 0): a state block with sensitivities holds
/// `(y, v)` and then `(∂y/∂θ_p, ∂v/∂θ_p)` for each p.
pub const N_SENS: usize = 2;

/// Damping term `D(L) = -γ sgn(L)|L|^α` and its derivatives, safe at L = 0 (all zero there;
/// `|L|^α ln|L|` → 0 as L → 0).
#[derive(Debug, Clone, Copy, Default)]
pub struct Damping {
    pub d: f64,
    /// ∂D/∂L
    pub d_l: f64,
    /// ∂D/∂θ: ∂D/∂α, ∂D/∂γ.
    pub d_theta: [f64; N_SENS],
}

/// `D(L) = -γ sgn(L)|L|^α` alone (0 at L = 0).
#[inline(always)]
pub fn damping_value(p: &Params, l: f64) -> f64 {
    if l == 0.0 {
        0.0
    } else {
        -p.gamma * l.signum() * (p.alpha * l.abs().ln()).exp()
    }
}

/// `D(L)` with `∂D/∂L` and `∂D/∂θ`.
#[inline(always)]
pub fn damping(p: &Params, l: f64) -> Damping {
    if l == 0.0 {
        return Damping::default();
    }
    let al = l.abs();
    let ln = al.ln();
    let pw = (p.alpha * ln).exp();
    let sign = l.signum();
    Damping {
        d: -p.gamma * sign * pw,
        d_l: -p.gamma * p.alpha * pw / al,
        d_theta: [-p.gamma * sign * pw * ln, -sign * pw],
    }
}

/// The paper's law, θ = (α, γ): the per-bead term `B(L) = D(L)`, elastic contacts.
#[derive(Debug, Clone, Copy)]
pub struct Laplacian(Params);

impl Dissipation for Laplacian {
    const LAW: Law = Law::Laplacian;
    const N_PARAMS: usize = 2;
    const BEAD_TERM: bool = true;
    const QUIET_CLOSED_CONTACTS: bool = true;

    #[inline(always)]
    fn of(p: &Params) -> Self {
        Laplacian(*p)
    }
    #[inline(always)]
    fn bead_term(&self, l: f64) -> f64 {
        damping_value(&self.0, l)
    }
    #[inline(always)]
    fn bead_term_lin(&self, l: f64) -> Damping {
        damping(&self.0, l)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn damping_is_safe_at_zero() {
        for a in [0.5, 1.0, 1.81, 3.0] {
            let d = damping(&Params::new(a, -5.0), 0.0);
            assert_eq!((d.d, d.d_l, d.d_theta), (0.0, 0.0, [0.0; N_SENS]));
            let d = damping(&Params::new(a, -5.0), 1e-300);
            assert!(d.d.is_finite() && d.d_l.is_finite() && d.d_theta[0].is_finite());
        }
    }
}

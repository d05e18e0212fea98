//! The `kuwabara-kono` law: viscoelastic Hertz contacts (the model document, `docs/model.md`,
//! "Dissipation laws"):
//!
//! ```text
//! f_c = max(0, k_c (δ_c^{3/2} + (3/2) τ δ_c^{1/2} δ̇_c)),    a_n = (f_n − f_{n+1}) / m_n
//! ```
//!
//! θ = (τ), in µs in [`Params`] (`tau_us`, [`LawParam::Tau`]) and in the sensitivity slot
//! (∂/∂τ per µs); the model computes in ms. The force is continuous where a contact opens or closes (it vanishes at
//! δ = 0 whatever δ̇), so the velocity sensitivities do not jump there; the clamp `max(0, ·)`
//! (a contact separating faster than `δ < −(3/2) τ δ̇` pulls nothing) is a kink, continuous,
//! with no jump either. `∂f/∂δ = k ((3/2) δ^{1/2} + (3/4) τ δ̇ δ^{−1/2})` is unbounded as
//! δ → 0 on a closing contact: it is evaluated only at δ > 0 (finite there), and the singular
//! term is integrable (∝ (t − t_c)^{−1/2} after a closing at t_c).
//! The energy `½ Σ m v² + (2/5) Σ k δ^{5/2}` decreases at the rate
//! `−Σ (f_c − k δ_c^{3/2}) δ̇_c ≤ 0`, the clamp included.

use super::dissipation::{ContactForce, Dissipation, N_SENS};
use super::laws::Law;
use super::params::{LawParam, Params};

/// The `kuwabara-kono` law, θ = (τ µs): a viscous contact force, no other term.
#[derive(Debug, Clone, Copy)]
pub struct KuwabaraKono {
    /// τ (ms).
    tau_ms: f64,
}

/// ms per µs: the sensitivity slot is per µs of τ.
const MS_PER_US: f64 = 1e-3;

impl Dissipation for KuwabaraKono {
    const LAW: Law = Law::KuwabaraKono;
    const N_PARAMS: usize = 1;
    const VISCOUS_CONTACT: bool = true;

    #[inline(always)]
    fn of(p: &Params) -> Self {
        KuwabaraKono {
            tau_ms: p.value(LawParam::Tau) * MS_PER_US,
        }
    }

    #[inline(always)]
    fn contact_force(&self, k: f64, d: f64, sq: f64, rate: f64) -> f64 {
        let f = k * d * sq + 1.5 * k * self.tau_ms * sq * rate;
        if f > 0.0 {
            f
        } else {
            0.0
        }
    }

    #[inline(always)]
    fn contact_force_lin(&self, k: f64, d: f64, sq: f64, rate: f64) -> ContactForce {
        let f = self.contact_force(k, d, sq, rate);
        if f == 0.0 {
            return ContactForce::default();
        }
        let mut f_theta = [0.0; N_SENS];
        f_theta[0] = 1.5 * k * sq * rate * MS_PER_US;
        ContactForce {
            f,
            f_d: k * (1.5 * sq + 0.75 * self.tau_ms * rate / sq),
            f_r: 1.5 * k * self.tau_ms * sq,
            f_theta,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The linearisation against central differences, on both sides of the clamp, and the
    /// clamp itself.
    #[test]
    fn force_derivatives_match_finite_differences() {
        let law = KuwabaraKono::of(&Params::of_law(Law::KuwabaraKono, &[0.18]).unwrap());
        let k = 2.0e4;
        for (d, rate) in [(1e-3, 0.5), (2e-4, -0.3), (5e-3, -1.0)] {
            let lin = law.contact_force_lin(k, d, d.sqrt(), rate);
            let f = |d: f64, r: f64| law.contact_force(k, d, d.sqrt(), r);
            let (hd, hr) = (1e-7 * d, 1e-7);
            let fd_d = (f(d + hd, rate) - f(d - hd, rate)) / (2.0 * hd);
            let fd_r = (f(d, rate + hr) - f(d, rate - hr)) / (2.0 * hr);
            let ht = 1e-6;
            let at =
                |t: f64| {
                    KuwabaraKono::of(&Params::of_law(Law::KuwabaraKono, &[t]).unwrap())
                        .contact_force(k, d, d.sqrt(), rate)
                };
            let fd_t = (at(0.18 + ht) - at(0.18 - ht)) / (2.0 * ht);
            let scale = lin.f.abs().max(1e-3);
            for (a, b) in [
                (lin.f_d * d, fd_d * d),
                (lin.f_r, fd_r),
                (lin.f_theta[0], fd_t),
            ] {
                assert!((a - b).abs() < 1e-6 * scale, "δ {d}, δ̇ {rate}: {a} vs {b}");
            }
        }
        // Separating fast enough: clamped to 0, with every derivative.
        let lin = law.contact_force_lin(k, 1e-5, 1e-5f64.sqrt(), -1.0);
        assert_eq!(lin, ContactForce::default());
        assert_eq!(law.contact_force(k, 1e-5, 1e-5f64.sqrt(), -1.0), 0.0);
    }
}

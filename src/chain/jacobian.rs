//! The chain's tridiagonal acceleration Jacobian, and the stage matrix of the linearly implicit
//! integrator of the stiff regime built from it (the model document, `docs/model.md`, "Stiff
//! regime"; [`crate::ode::banded`]).
//!
//! Bead n's acceleration `a_n = (f_n − f_{n+1})/m_n + B(δ̇_n − δ̇_{n+1}) + g(δ̇_n) − g(δ̇_{n+1})`
//! (§8, "Dissipation laws") depends on beads n − 1, n, n + 1 only. With, per closed contact c,
//! `f_δ = ∂f/∂δ`, `f_δ̇ = ∂f/∂δ̇` and `g' = ∂g/∂δ̇` (open contacts contribute nothing) and
//! `B' = ∂B/∂L` at `L_n`:
//!
//! ```text
//! ∂a_n/∂(y_{n−1}, y_n, y_{n+1}) = (f_δ,n, −f_δ,n − f_δ,n+1, f_δ,n+1) / m_n
//! ∂a_n/∂(v_{n−1}, v_n, v_{n+1}) = (c_n, −c_n − c_{n+1}, c_{n+1}),   c = f_δ̇/m_n + g' + B'
//! ```
//!
//! (the wall contact has no right bead). Every law supplies these through the linearisations
//! of [`Dissipation`] that the sensitivities already use; the window conventions are
//! [`Chain::eval_window`]'s.
//!
//! **The stage matrix** ([`DampingSlope::Secant`], what the Rosenbrock–W method factors) is this
//! Jacobian with each damping term's tangent slope `B'(L)`, `g'(δ̇)` replaced by its secant
//! through the origin, `B(L)/L`, `g(δ̇)/δ̇` (equal for a linear term). A W-method keeps its order
//! with any matrix, so this only changes how the stiff part is damped. For `B = −γ sgn(L)|L|^α`
//! with α < 1 the tangent is α times the secant: on a rate relaxing towards 0 much faster than
//! the step, the linearly implicit stage with the tangent lands at `L (1 − 1/α)` — past 0, with
//! the same size at α = 1/2 and larger below — so the rates of a long chain's tail chatter
//! about 0 and the error estimate misjudges them (traces 1.6e-3 of the peak off at the default
//! tolerance on 1000 beads at (0.3, −5)); with the secant it lands at 0, and near the slow
//! manifold it relaxes by `1 − α` per step.

use super::model::{Chain, Contacts, Dissipation};
use super::system::ChainSystem;
use crate::ode::{AccelerationJacobian, TridiagonalJacobian};
use std::ops::Range;

/// The slope a damping term (`B` of the rate `L`, `g` of the rate `δ̇`) contributes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DampingSlope {
    /// `∂B/∂L`: the exact Jacobian.
    Tangent,
    /// `B(L)/L` (the tangent at L = 0): the stiff integrator's stage matrix.
    Secant,
}

impl DampingSlope {
    /// The slope of a damping term of value `value` and derivative `tangent` at rate `x`.
    #[inline(always)]
    fn of(self, x: f64, value: impl FnOnce() -> f64, tangent: impl FnOnce() -> f64) -> f64 {
        match self {
            DampingSlope::Secant if x != 0.0 => value() / x,
            _ => tangent(),
        }
    }
}

/// One contact's derivatives for the Jacobian (all 0 while open).
#[derive(Debug, Clone, Copy, Default)]
struct ContactSlopes {
    /// δ̇ (0 while open).
    rate: f64,
    /// ∂f/∂δ (N/mm).
    f_d: f64,
    /// ∂f/∂δ̇ / m_n is added per bead; here ∂f/∂δ̇ (N per mm/ms).
    f_r: f64,
    /// ∂g/∂δ̇ (or its secant).
    g_r: f64,
    /// 1 if closed, else 0 (the factor of B').
    closed: f64,
}

impl Chain {
    /// Contact c's slopes in a state with blocks of `bs`.
    fn contact_slopes<D: Dissipation>(
        &self,
        law: &D,
        z: &[f64],
        bs: usize,
        c: usize,
        slope: DampingSlope,
    ) -> ContactSlopes {
        let contacts = self.contacts();
        let d = contacts.across(c, |i| z[bs * i]);
        if d <= 0.0 {
            return ContactSlopes::default();
        }
        let rate = contacts.across(c, |i| z[bs * i + 1]);
        let lin = law.contact_force_lin(self.k[c], d, d.sqrt(), rate);
        ContactSlopes {
            rate,
            f_d: lin.f_d,
            f_r: lin.f_r,
            g_r: if D::CONTACT_TERM {
                slope.of(
                    rate,
                    || law.contact_term(rate),
                    || law.contact_term_lin(rate).d_l,
                )
            } else {
                0.0
            },
            closed: 1.0,
        }
    }

    /// `∂a_n/∂(y, v)` of beads `lo..=hi` (state blocks of `bs`, position and velocity first) for
    /// the law `law`, into `jac.ay[n]`, `jac.av[n]`, with the damping terms' slopes taken as
    /// `slope` says: bead `lo`'s left contact and bead `hi`'s right one count as open unless
    /// `hi = N` (then the wall, if any, acts).
    pub fn acceleration_jacobian<D: Dissipation>(
        &self,
        law: &D,
        z: &[f64],
        bs: usize,
        (lo, hi): (usize, usize),
        slope: DampingSlope,
        jac: &mut TridiagonalJacobian,
    ) {
        let mut left = ContactSlopes::default();
        for n in lo..=hi {
            let right = if n < hi || (n == self.n && self.wall) {
                self.contact_slopes(law, z, bs, Contacts::right_of(n), slope)
            } else {
                ContactSlopes::default()
            };
            let im = self.inv_mass[n];
            let b_l = if D::BEAD_TERM {
                let l = left.rate - right.rate;
                slope.of(l, || law.bead_term(l), || law.bead_term_lin(l).d_l)
            } else {
                0.0
            };
            jac.ay[n] = [left.f_d * im, -(left.f_d + right.f_d) * im, right.f_d * im];
            let c = |s: &ContactSlopes| s.f_r * im + s.g_r + b_l * s.closed;
            let (cl, cr) = (c(&left), c(&right));
            jac.av[n] = [cl, -(cl + cr), cr];
            left = right;
        }
    }
}

/// The stiff integrator's matrix: the Jacobian with the damping terms' secants
/// ([`DampingSlope::Secant`]).
impl<const NS: usize, D: Dissipation> AccelerationJacobian for ChainSystem<'_, NS, D> {
    fn acceleration_jacobian(
        &mut self,
        _t: f64,
        z: &[f64],
        win: Range<usize>,
        jac: &mut TridiagonalJacobian,
    ) {
        let (lo, hi) = (win.start, win.end - 1);
        self.chain.acceleration_jacobian(
            &self.law,
            z,
            Self::BS,
            (lo, hi),
            DampingSlope::Secant,
            jac,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::chain::law::{Law, Params};
    use crate::chain::material::Material;
    use crate::chain::scene::Scene;

    /// Six steel beads with a wall, every contact closed and every L ≠ 0 (blocks of 2).
    fn closed_chain() -> (Chain, Vec<f64>) {
        let c = Chain::new(&Scene::uniform(Material::steel(), 6, 2.38, true, 1.0)).unwrap();
        let nb = c.n_bodies();
        let mut z = vec![0.0; 2 * nb];
        for i in 0..nb {
            z[2 * i] = 0.02 - 0.003 * i as f64 + 1e-4 * (i as f64).sin();
            z[2 * i + 1] = 0.8 + 0.3 * (1.7 * i as f64).cos();
        }
        (c, z)
    }

    /// Every law's Jacobian against central differences of the right-hand side, on a state
    /// with every contact closed and L ≠ 0 (α < 1 included), over a window and the whole chain.
    #[test]
    fn jacobian_matches_finite_differences() {
        let (c, z) = closed_chain();
        let nb = c.n_bodies();
        for (law, theta) in [
            (Law::Laplacian, vec![0.5, -100.0]),
            (Law::Laplacian, vec![1.74, -4.9]),
            (Law::Contact, vec![0.3, -5.0]),
            (Law::Dashpot, vec![-4.0]),
            (Law::KuwabaraKono, vec![0.3]),
        ] {
            let p = Params::of_law(law, &theta).unwrap();
            crate::chain::law::with_law!(p, |d| {
                for (lo, hi) in [(0, c.n), (2, 4)] {
                    let mut jac = TridiagonalJacobian::default();
                    jac.resize(nb);
                    c.acceleration_jacobian(&d, &z, 2, (lo, hi), DampingSlope::Tangent, &mut jac);
                    let f = |z: &[f64]| {
                        let mut dz = vec![0.0; z.len()];
                        c.eval_window::<0, _>(&d, z, lo, hi, &mut dz);
                        dz
                    };
                    for m in lo..=hi {
                        for (o, name) in [(0, "y"), (1, "v")] {
                            let h = 1e-7 * z[2 * m + o].abs().max(1e-3);
                            let (mut zp, mut zm) = (z.clone(), z.clone());
                            zp[2 * m + o] += h;
                            zm[2 * m + o] -= h;
                            let (fp, fm) = (f(&zp), f(&zm));
                            for n in lo..=hi {
                                let fd = (fp[2 * n + 1] - fm[2 * n + 1]) / (2.0 * h);
                                let row = if o == 0 { jac.ay[n] } else { jac.av[n] };
                                let exact = match m as isize - n as isize {
                                    -1 => row[0],
                                    0 => row[1],
                                    1 => row[2],
                                    _ => 0.0,
                                };
                                assert!(
                                    (fd - exact).abs() < 1e-5 * exact.abs().max(1.0),
                                    "{law} {theta:?} ∂a_{n}/∂{name}_{m}: {fd} vs {exact}"
                                );
                            }
                        }
                    }
                }
            });
        }
    }

    /// The stage matrix's damping slopes are secants: with every contact closed, its velocity
    /// rows times the velocities give each bead's damping acceleration `B(L_n) + g(δ̇_n) −
    /// g(δ̇_{n+1})` exactly, for both power laws at α < 1; and for a linear term (α = 1, the
    /// dashpot) the secant is the tangent.
    #[test]
    fn stage_matrix_slopes_are_secants() {
        let (c, z) = closed_chain();
        let nb = c.n_bodies();
        let rate = |k: usize| z[2 * (k - 1) + 1] - z[2 * k + 1];
        for (law, theta) in [
            (Law::Laplacian, vec![0.5, -100.0]),
            (Law::Contact, vec![0.3, -5.0]),
        ] {
            let p = Params::of_law(law, &theta).unwrap();
            crate::chain::law::with_law!(p, |d| {
                let mut jac = TridiagonalJacobian::default();
                jac.resize(nb);
                c.acceleration_jacobian(&d, &z, 2, (0, c.n), DampingSlope::Secant, &mut jac);
                for n in 1..c.n {
                    let cv: f64 = (0..3).map(|j| jac.av[n][j] * z[2 * (n + j - 1) + 1]).sum();
                    let damping = d.damping_of_rates(rate(n), rate(n + 1));
                    assert!(
                        (cv - damping).abs() < 1e-12 * damping.abs().max(1.0),
                        "{law} bead {n}: {cv} vs {damping}"
                    );
                }
            });
        }
        for (law, theta) in [
            (Law::Laplacian, vec![1.0, -5.0]),
            (Law::Dashpot, vec![-4.0]),
        ] {
            let p = Params::of_law(law, &theta).unwrap();
            crate::chain::law::with_law!(p, |d| {
                let [mut tangent, mut secant] = [
                    TridiagonalJacobian::default(),
                    TridiagonalJacobian::default(),
                ];
                tangent.resize(nb);
                secant.resize(nb);
                c.acceleration_jacobian(&d, &z, 2, (0, c.n), DampingSlope::Tangent, &mut tangent);
                c.acceleration_jacobian(&d, &z, 2, (0, c.n), DampingSlope::Secant, &mut secant);
                for n in 0..nb {
                    assert_eq!(tangent.ay[n], secant.ay[n]);
                    for j in 0..3 {
                        let (a, b) = (tangent.av[n][j], secant.av[n][j]);
                        assert!(
                            (a - b).abs() < 1e-12 * a.abs().max(1.0),
                            "{law} {n} {j}: {a} vs {b}"
                        );
                    }
                }
            });
        }
    }
}

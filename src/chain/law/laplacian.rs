//! The paper's Eq. (1): `D(L) = −γ sgn(L) |L|^α` on the relative rate `L_n = δ̇_n − δ̇_{n+1}`,
//! with θ = (α, γ), and its derivatives (the model document, `docs/model.md`, "Equations of
//! motion" and "Units").
//!
//! [`PowerDamping`] owns the function: its value (the forward solve) and its value with `∂D/∂L`
//! and `∂D/∂θ` (the sensitivities), one at a time or over a batch of rates, with `|L|^α` and
//! `ln|L|` from [`super::fastpow`] (within 4 ulp of the correctly rounded power; the batches
//! are vectorised). It is the per-bead term of [`Laplacian`], its [`Dissipation`]; the
//! `contact` law applies it to each contact's rate ([`super::ContactDamping`]).

use super::dissipation::{Damping, Dissipation};
use super::fastpow::Pow;
use super::laws::Law;
use super::params::{LawParam, Params};

/// Rates per batch of [`PowerDamping::values_lin`]'s scratch arrays.
const BATCH: usize = 32;

/// `D(L) = −γ sgn(L)|L|^α` for one (α, γ).
#[derive(Debug, Clone, Copy)]
pub struct PowerDamping {
    gamma: f64,
    pow: Pow,
}

impl PowerDamping {
    /// The damping at `p`'s α and γ (γ in mm/ms² per (mm/ms)^α).
    pub fn new(p: &Params) -> Self {
        PowerDamping {
            gamma: p.value(LawParam::Gamma),
            pow: Pow::new(p.value(LawParam::Alpha)),
        }
    }

    /// `D(L)` from `|L|^α` (0 at L = 0).
    #[inline(always)]
    fn of_power(&self, l: f64, pw: f64) -> f64 {
        if l == 0.0 {
            0.0
        } else {
            -self.gamma * pw.copysign(l)
        }
    }

    /// `D(L)` with its derivatives from `|L|^α` and `ln|L|` (all 0 at L = 0).
    #[inline(always)]
    fn lin_of_power(&self, l: f64, pw: f64, ln: f64) -> Damping {
        let spw = pw.copysign(l);
        let d = Damping {
            d: -self.gamma * spw,
            d_l: -self.gamma * self.pow.alpha() * pw / l.abs(),
            d_theta: [-self.gamma * spw * ln, -spw],
        };
        if l == 0.0 {
            Damping::default()
        } else {
            d
        }
    }

    /// `D(L)` (0 at L = 0).
    #[inline(always)]
    pub fn value(&self, l: f64) -> f64 {
        self.of_power(l, self.pow.pow(l))
    }

    /// `D(L)` with `∂D/∂L` and `∂D/∂θ`.
    #[inline(always)]
    pub fn lin(&self, l: f64) -> Damping {
        let (pw, ln) = self.pow.pow_ln(l);
        self.lin_of_power(l, pw, ln)
    }

    /// `out[i] = D(l[i])` over `l`'s length, the same values as [`PowerDamping::value`].
    #[inline(always)]
    pub fn values(&self, l: &[f64], out: &mut [f64]) {
        self.pow.pow_batch(l, out);
        for (o, &x) in out.iter_mut().zip(l) {
            *o = self.of_power(x, *o);
        }
    }

    /// `out[i]` = [`PowerDamping::lin`]`(l[i])` over `l`'s length.
    #[inline(always)]
    pub fn values_lin(&self, l: &[f64], out: &mut [Damping]) {
        for (l, out) in l.chunks(BATCH).zip(out.chunks_mut(BATCH)) {
            let (mut pw, mut ln) = ([0.0; BATCH], [0.0; BATCH]);
            self.pow.pow_ln_batch(l, &mut pw, &mut ln);
            for (i, (o, &x)) in out.iter_mut().zip(l).enumerate() {
                *o = self.lin_of_power(x, pw[i], ln[i]);
            }
        }
    }
}

/// `D(L) = -γ sgn(L)|L|^α` alone (0 at L = 0).
#[inline(always)]
pub fn damping_value(p: &Params, l: f64) -> f64 {
    PowerDamping::new(p).value(l)
}

/// `D(L)` with `∂D/∂L` and `∂D/∂θ`.
#[inline(always)]
pub fn damping(p: &Params, l: f64) -> Damping {
    PowerDamping::new(p).lin(l)
}

/// The paper's law, θ = (α, γ): the per-bead term `B(L) = D(L)`, elastic contacts.
#[derive(Debug, Clone, Copy)]
pub struct Laplacian(PowerDamping);

impl Dissipation for Laplacian {
    const LAW: Law = Law::Laplacian;
    const N_PARAMS: usize = 2;
    const BEAD_TERM: bool = true;
    const QUIET_CLOSED_CONTACTS: bool = true;
    const BATCHED: bool = true;

    #[inline(always)]
    fn of(p: &Params) -> Self {
        Laplacian(PowerDamping::new(p))
    }
    #[inline(always)]
    fn bead_term(&self, l: f64) -> f64 {
        self.0.value(l)
    }
    #[inline(always)]
    fn bead_term_lin(&self, l: f64) -> Damping {
        self.0.lin(l)
    }
    #[inline(always)]
    fn bead_terms(&self, l: &[f64], out: &mut [f64]) {
        self.0.values(l, out)
    }
    #[inline(always)]
    fn bead_terms_lin(&self, l: &[f64], out: &mut [Damping]) {
        self.0.values_lin(l, out)
    }
}

#[cfg(test)]
mod tests {
    use super::super::dissipation::N_SENS;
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

    /// The batches give the single values within rounding, and both are the textbook
    /// formulas.
    #[test]
    fn batches_match_single_values() {
        let p = Params::new(1.74, -4.9);
        let law = PowerDamping::new(&p);
        let l: Vec<f64> = (0..77).map(|i| (i as f64 - 38.0) * 0.013).collect();
        let (mut v, mut d) = (vec![0.0; l.len()], vec![Damping::default(); l.len()]);
        law.values(&l, &mut v);
        law.values_lin(&l, &mut d);
        for (i, &x) in l.iter().enumerate() {
            let (one, lin) = (law.value(x), law.lin(x));
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-14 * b.abs();
            assert!(close(v[i], one) && close(d[i].d, lin.d), "{x}");
            assert!(close(d[i].d_l, lin.d_l), "{x}");
            assert!(close(d[i].d_theta[0], lin.d_theta[0]), "{x}");
            assert!(close(d[i].d_theta[1], lin.d_theta[1]), "{x}");
            let want =
                -p.value(LawParam::Gamma) * x.signum() * x.abs().powf(p.value(LawParam::Alpha));
            assert!(
                close(one, want) && close(v[i], want),
                "{x}: {one} vs {want}"
            );
            if x != 0.0 {
                let dl = -p.value(LawParam::Gamma)
                    * p.value(LawParam::Alpha)
                    * x.abs().powf(p.value(LawParam::Alpha) - 1.0);
                assert!(close(lin.d_l, dl), "{x}");
            } else {
                assert_eq!(
                    (v[i], d[i].d, d[i].d_l, d[i].d_theta),
                    (0.0, 0.0, 0.0, [0.0; 2])
                );
            }
        }
    }
}

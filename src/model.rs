//! The dissipative Hertzian chain: the paper's Eq. (1) with MODEL.md's sign fix.
//!
//! ```text
//! δ_k  = max(y_{k-1} - y_k, 0)            contact k between beads k-1 and k (k = N+1: the wall, δ = max(y_N, 0))
//! δ̇_k  = v_{k-1} - v_k while δ_k > 0, else 0
//! L_n  = δ̇_n - δ̇_{n+1}
//! a_n  = (k_n δ_n^{3/2} - k_{n+1} δ_{n+1}^{3/2}) / m_n  -  γ sgn(L_n) |L_n|^α
//! ```
//! Units g, mm, ms (forces in N, speeds in m/s). `k_c` is the two-sphere Hertz stiffness of
//! contact c ([`crate::material::hertz_stiffness`]); the wall contact uses bead N's own
//! bead–bead stiffness (MODEL.md). γ < 0 dissipates.
//!
//! The module owns the right-hand side and its derivatives, one capability at a time:
//! [`Chain::rhs`] (state derivative), [`Chain::jac_vec`] (Jacobian–vector product) and
//! [`Chain::param_derivative`] (∂f/∂θ), fused in [`Chain::rhs_sens`] for the forward
//! sensitivity equations `ṡ = J s + ∂f/∂θ`. The state is stored per bead in blocks:
//! `(y, v)` or, with sensitivities, `(y, v, ∂y/∂α, ∂v/∂α, ∂y/∂γ, ∂v/∂γ)`.

use crate::material::hertz_stiffness;
use crate::scene::{Scene, SceneError};
use serde::{Deserialize, Serialize};

/// The dissipation parameters θ = (α, γ); γ in mm/ms² per (mm/ms)^α (MODEL.md, Units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Params {
    /// Dissipation exponent α (> 0).
    pub alpha: f64,
    /// Dissipation prefactor γ (< 0 dissipates; 0 is the Hamiltonian chain).
    pub gamma: f64,
}

/// A parameter value the model cannot use.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamsError {
    #[error("alpha = {0} is not allowed (expected a finite exponent > 0)")]
    Alpha(f64),
    #[error("gamma = {0} is not allowed (expected a finite prefactor; < 0 dissipates)")]
    Gamma(f64),
}

impl Params {
    pub fn new(alpha: f64, gamma: f64) -> Self {
        Params { alpha, gamma }
    }
    /// α finite and > 0, γ finite.
    pub fn validate(&self) -> Result<(), ParamsError> {
        if !(self.alpha.is_finite() && self.alpha > 0.0) {
            return Err(ParamsError::Alpha(self.alpha));
        }
        if !self.gamma.is_finite() {
            return Err(ParamsError::Gamma(self.gamma));
        }
        Ok(())
    }
}

/// The chain's coefficients, derived once from a [`Scene`].
#[derive(Debug, Clone)]
pub struct Chain {
    /// N, the chain beads (the striker is bead 0).
    pub n: usize,
    /// Bead masses (g), beads 0..=N.
    pub mass: Vec<f64>,
    /// 1 / mass.
    pub inv_mass: Vec<f64>,
    /// Contact stiffness (N/mm^{3/2}) of contact c = 1..=N; index N+1 is the wall (0 without
    /// one); index 0 is unused (0).
    pub k: Vec<f64>,
    pub wall: bool,
    /// Striker speed (mm/ms).
    pub v_imp: f64,
}

/// Damping term `D(L) = -γ sgn(L)|L|^α` and its derivatives, safe at L = 0 (all zero there;
/// `|L|^α ln|L|` → 0 as L → 0).
#[derive(Debug, Clone, Copy, Default)]
pub struct Damping {
    pub d: f64,
    /// ∂D/∂L
    pub d_l: f64,
    /// ∂D/∂α
    pub d_alpha: f64,
    /// ∂D/∂γ
    pub d_gamma: f64,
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

#[inline(always)]
pub fn damping(p: &Params, l: f64) -> Damping {
    if l == 0.0 {
        return Damping::default();
    }
    let al = l.abs();
    let ln = al.ln();
    let pw = (p.alpha * ln).exp();
    let s = l.signum();
    Damping {
        d: -p.gamma * s * pw,
        d_l: -p.gamma * p.alpha * pw / al,
        d_alpha: -p.gamma * s * pw * ln,
        d_gamma: -s * pw,
    }
}

/// One contact's force and rate, with the linearisation used by the sensitivities.
#[derive(Debug, Clone, Copy, Default)]
struct Contact {
    /// k δ^{3/2} (N)
    f: f64,
    /// δ̇ (0 while open)
    rate: f64,
    /// ∂f/∂δ = 1.5 k sqrt(δ)
    f_d: f64,
    /// ∂δ/∂α, ∂δ̇/∂α, ∂δ/∂γ, ∂δ̇/∂γ (sensitivity blocks only)
    s: [f64; 4],
}

impl Chain {
    pub fn new(scene: &Scene) -> Result<Self, SceneError> {
        scene.validate()?;
        let n = scene.n_beads();
        let mass: Vec<f64> = scene.beads.iter().map(|b| b.mass_g()).collect();
        let inv_mass = mass.iter().map(|m| 1.0 / m).collect();
        let mut k = vec![0.0; n + 2];
        for (c, pair) in scene.beads.windows(2).enumerate() {
            let (a, b) = (&pair[0], &pair[1]);
            k[c + 1] = hertz_stiffness(&a.material, a.radius_mm, &b.material, b.radius_mm);
        }
        if scene.wall {
            let b = &scene.beads[n];
            k[n + 1] = hertz_stiffness(&b.material, b.radius_mm, &b.material, b.radius_mm);
        }
        Ok(Chain {
            n,
            mass,
            inv_mass,
            k,
            wall: scene.wall,
            v_imp: scene.impact_velocity_m_s,
        })
    }

    /// Number of beads including the striker.
    pub fn n_bodies(&self) -> usize {
        self.n + 1
    }

    /// Compression scale (mm): the peak overlap of a head-on collision of the striker with
    /// bead 1 alone, `(5 μ v² / (4 k₁))^{2/5}` with μ the reduced mass.
    pub fn delta_scale(&self) -> f64 {
        let mu = self.mass[0] * self.mass[1] / (self.mass[0] + self.mass[1]);
        (5.0 * mu * self.v_imp * self.v_imp / (4.0 * self.k[1])).powf(0.4)
    }

    /// Force scale (N): `k₁ δ_scale^{3/2}`.
    pub fn force_scale(&self) -> f64 {
        self.k[1] * self.delta_scale().powf(1.5)
    }

    /// The state at the striker's first contact: all beads at rest at 0, the striker moving at
    /// `v_imp`; `block` = 2 (state) or 6 (state and sensitivities, which start at 0).
    pub fn initial_state(&self, block: usize) -> Vec<f64> {
        let mut z = vec![0.0; block * self.n_bodies()];
        z[1] = self.v_imp;
        z
    }

    /// Compression of contact c (1..=N+1) in a full state with blocks of `bs`.
    #[inline(always)]
    pub fn compression(&self, z: &[f64], bs: usize, c: usize) -> f64 {
        if c == self.n + 1 {
            if self.wall {
                z[bs * self.n].max(0.0)
            } else {
                0.0
            }
        } else {
            (z[bs * (c - 1)] - z[bs * c]).max(0.0)
        }
    }

    /// Total energy: kinetic + Hertz potential `(2/5) k δ^{5/2}` over all contacts (g mm²/ms²
    /// = µJ). Conserved when γ = 0.
    pub fn energy(&self, z: &[f64], bs: usize) -> f64 {
        let kin: f64 = (0..=self.n)
            .map(|i| 0.5 * self.mass[i] * z[bs * i + 1].powi(2))
            .sum();
        let pot: f64 = (1..=self.n + 1)
            .map(|c| 0.4 * self.k[c] * self.compression(z, bs, c).powf(2.5))
            .sum();
        kin + pot
    }

    /// Total momentum (g mm/ms); conserved for α = 1 without a wall.
    pub fn momentum(&self, z: &[f64], bs: usize) -> f64 {
        (0..=self.n).map(|i| self.mass[i] * z[bs * i + 1]).sum()
    }

    /// Contact c (2..=N) between window beads c-1, c; or the wall (c = N+1) if `wall_side`.
    #[inline(always)]
    fn contact<const SENS: bool>(&self, z: &[f64], c: usize, wall_side: bool) -> Contact {
        let bs = if SENS { 6 } else { 2 };
        let (d, rate) = if wall_side {
            let i = bs * self.n;
            (z[i], z[i + 1])
        } else {
            let (i, j) = (bs * (c - 1), bs * c);
            (z[i] - z[j], z[i + 1] - z[j + 1])
        };
        if d <= 0.0 {
            return Contact::default();
        }
        let kc = self.k[c];
        let sq = d.sqrt();
        let mut out = Contact {
            f: kc * d * sq,
            rate,
            f_d: 1.5 * kc * sq,
            s: [0.0; 4],
        };
        if SENS {
            if wall_side {
                let i = bs * self.n;
                out.s = [z[i + 2], z[i + 3], z[i + 4], z[i + 5]];
            } else {
                let (i, j) = (bs * (c - 1), bs * c);
                out.s = [
                    z[i + 2] - z[j + 2],
                    z[i + 3] - z[j + 3],
                    z[i + 4] - z[j + 4],
                    z[i + 5] - z[j + 5],
                ];
            }
        }
        out
    }

    /// The fused right-hand side over beads `lo..=hi`: bead `lo`'s left contact and bead
    /// `hi`'s right contact are treated as open unless `hi == N` (then the wall, if any, acts).
    /// With `SENS`, blocks hold sensitivities and their equations are evaluated too.
    #[inline(always)]
    pub fn eval_window<const SENS: bool>(
        &self,
        p: &Params,
        z: &[f64],
        lo: usize,
        hi: usize,
        dz: &mut [f64],
    ) {
        let bs = if SENS { 6 } else { 2 };
        let mut left = Contact::default();
        for n in lo..=hi {
            let right = if n < hi {
                self.contact::<SENS>(z, n + 1, false)
            } else if n == self.n && self.wall {
                self.contact::<SENS>(z, n + 1, true)
            } else {
                Contact::default()
            };
            let l = left.rate - right.rate;
            let im = self.inv_mass[n];
            let b = bs * n;
            dz[b] = z[b + 1];
            if SENS {
                let dm = damping(p, l);
                dz[b + 1] = (left.f - right.f) * im + dm.d;
                // α block, then γ block.
                let sa = (left.f_d * left.s[0] - right.f_d * right.s[0]) * im
                    + dm.d_l * (left.s[1] - right.s[1])
                    + dm.d_alpha;
                let sg = (left.f_d * left.s[2] - right.f_d * right.s[2]) * im
                    + dm.d_l * (left.s[3] - right.s[3])
                    + dm.d_gamma;
                dz[b + 2] = z[b + 3];
                dz[b + 3] = sa;
                dz[b + 4] = z[b + 5];
                dz[b + 5] = sg;
            } else {
                dz[b + 1] = (left.f - right.f) * im + damping_value(p, l);
            }
            left = right;
        }
    }

    /// `ż = f(z)` over the whole chain (blocks of 2).
    pub fn rhs(&self, p: &Params, z: &[f64], dz: &mut [f64]) {
        self.eval_window::<false>(p, z, 0, self.n, dz);
    }

    /// Jacobian–vector product `J(z) w` over the whole chain (blocks of 2, away from contact
    /// switches), computed from the exact linearisation.
    pub fn jac_vec(&self, p: &Params, z: &[f64], w: &[f64], out: &mut [f64]) {
        // Reuse the fused kernel: a sensitivity block with direction w and no parameter term
        // is J w plus ∂f/∂α; subtract the latter.
        let (zs, _) = self.pack(z, w, &vec![0.0; z.len()]);
        let mut dzs = vec![0.0; zs.len()];
        self.eval_window::<true>(p, &zs, 0, self.n, &mut dzs);
        let mut pd = vec![0.0; z.len()];
        self.param_derivative(p, z, &mut pd, &mut vec![0.0; z.len()]);
        for i in 0..=self.n {
            out[2 * i] = dzs[6 * i + 2] - pd[2 * i];
            out[2 * i + 1] = dzs[6 * i + 3] - pd[2 * i + 1];
        }
    }

    /// `∂f/∂α` and `∂f/∂γ` over the whole chain (blocks of 2).
    pub fn param_derivative(
        &self,
        p: &Params,
        z: &[f64],
        d_alpha: &mut [f64],
        d_gamma: &mut [f64],
    ) {
        let mut left = Contact::default();
        for n in 0..=self.n {
            let right = if n < self.n {
                self.contact::<false>(z, n + 1, false)
            } else if self.wall {
                self.contact::<false>(z, n + 1, true)
            } else {
                Contact::default()
            };
            let dm = damping(p, left.rate - right.rate);
            d_alpha[2 * n] = 0.0;
            d_gamma[2 * n] = 0.0;
            d_alpha[2 * n + 1] = dm.d_alpha;
            d_gamma[2 * n + 1] = dm.d_gamma;
            left = right;
        }
    }

    /// Interleaves a state (blocks of 2) with two sensitivity directions into blocks of 6.
    pub fn pack(&self, z: &[f64], s_alpha: &[f64], s_gamma: &[f64]) -> (Vec<f64>, usize) {
        let nb = self.n_bodies();
        let mut out = vec![0.0; 6 * nb];
        for i in 0..nb {
            out[6 * i] = z[2 * i];
            out[6 * i + 1] = z[2 * i + 1];
            out[6 * i + 2] = s_alpha[2 * i];
            out[6 * i + 3] = s_alpha[2 * i + 1];
            out[6 * i + 4] = s_gamma[2 * i];
            out[6 * i + 5] = s_gamma[2 * i + 1];
        }
        (out, 6)
    }

    /// `ż` and `ṡ = J s + ∂f/∂θ` over the whole chain (blocks of 6).
    pub fn rhs_sens(&self, p: &Params, z: &[f64], dz: &mut [f64]) {
        self.eval_window::<true>(p, z, 0, self.n, dz);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::Material;

    fn chain(n: usize, wall: bool) -> Chain {
        Chain::new(&Scene::uniform(Material::steel(), n, 2.38, wall, 1.0)).unwrap()
    }

    /// A compressed, moving state with every contact closed and L ≠ 0 at every bead.
    fn busy_state(c: &Chain) -> Vec<f64> {
        let nb = c.n_bodies();
        let mut z = vec![0.0; 2 * nb];
        for i in 0..nb {
            z[2 * i] = 0.02 - 0.003 * i as f64 + 1e-4 * (i as f64).sin();
            z[2 * i + 1] = 0.8 + 0.3 * (1.7 * i as f64).cos();
        }
        z
    }

    #[test]
    fn jacobian_product_matches_finite_differences() {
        let c = chain(6, true);
        for p in [
            Params::new(1.0, -5.0),
            Params::new(1.81, -5.58),
            Params::new(0.7, -2.0),
        ] {
            let z = busy_state(&c);
            let w: Vec<f64> = (0..z.len())
                .map(|i| ((i * 7 % 5) as f64 - 2.0) * 1e-3)
                .collect();
            let mut jw = vec![0.0; z.len()];
            c.jac_vec(&p, &z, &w, &mut jw);
            let h = 1e-6;
            let (mut fp, mut fm) = (vec![0.0; z.len()], vec![0.0; z.len()]);
            let zp: Vec<f64> = z.iter().zip(&w).map(|(a, b)| a + h * b).collect();
            let zm: Vec<f64> = z.iter().zip(&w).map(|(a, b)| a - h * b).collect();
            c.rhs(&p, &zp, &mut fp);
            c.rhs(&p, &zm, &mut fm);
            for i in 0..z.len() {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                let scale = jw[i].abs().max(1.0);
                assert!(
                    (fd - jw[i]).abs() < 1e-6 * scale,
                    "{p:?} comp {i}: {fd} vs {}",
                    jw[i]
                );
            }
        }
    }

    #[test]
    fn parameter_derivative_matches_finite_differences() {
        let c = chain(5, true);
        let z = busy_state(&c);
        let p = Params::new(1.4, -6.0);
        let (mut da, mut dg) = (vec![0.0; z.len()], vec![0.0; z.len()]);
        c.param_derivative(&p, &z, &mut da, &mut dg);
        let h = 1e-6;
        let f = |q: Params| {
            let mut out = vec![0.0; z.len()];
            c.rhs(&q, &z, &mut out);
            out
        };
        let (ap, am) = (f(Params::new(1.4 + h, -6.0)), f(Params::new(1.4 - h, -6.0)));
        let (gp, gm) = (f(Params::new(1.4, -6.0 + h)), f(Params::new(1.4, -6.0 - h)));
        for i in 0..z.len() {
            let fa = (ap[i] - am[i]) / (2.0 * h);
            let fg = (gp[i] - gm[i]) / (2.0 * h);
            assert!((fa - da[i]).abs() < 1e-6 * fa.abs().max(1.0), "alpha {i}");
            assert!((fg - dg[i]).abs() < 1e-6 * fg.abs().max(1.0), "gamma {i}");
        }
    }

    /// For α = 1 the damping power is γ m Σ δ̇² (MODEL.md) and the Hertz forces do no net work
    /// against the potential: dE/dt = γ m Σ δ̇².
    #[test]
    fn linear_dashpot_power() {
        let c = chain(6, true);
        let z = busy_state(&c);
        let p = Params::new(1.0, -3.0);
        let mut dz = vec![0.0; z.len()];
        c.rhs(&p, &z, &mut dz);
        // dE/dt by the chain rule: Σ m v a + Σ k δ^{3/2} δ̇.
        let mut power = 0.0;
        for i in 0..=c.n {
            power += c.mass[i] * z[2 * i + 1] * dz[2 * i + 1];
        }
        let mut diss = 0.0;
        for cc in 1..=c.n + 1 {
            let d = c.compression(&z, 2, cc);
            let rate = if cc == c.n + 1 {
                z[2 * c.n + 1]
            } else {
                z[2 * (cc - 1) + 1] - z[2 * cc + 1]
            };
            if d > 0.0 {
                power += c.k[cc] * d.powf(1.5) * rate;
                diss += rate * rate;
            }
        }
        let expect = p.gamma * c.mass[0] * diss;
        assert!(
            (power - expect).abs() < 1e-9 * expect.abs(),
            "{power} vs {expect}"
        );
        assert!(power < 0.0);
    }

    #[test]
    fn damping_is_safe_at_zero() {
        for a in [0.5, 1.0, 1.81, 3.0] {
            let d = damping(&Params::new(a, -5.0), 0.0);
            assert_eq!((d.d, d.d_l, d.d_alpha, d.d_gamma), (0.0, 0.0, 0.0, 0.0));
            let d = damping(&Params::new(a, -5.0), 1e-300);
            assert!(d.d.is_finite() && d.d_l.is_finite() && d.d_alpha.is_finite());
        }
    }
}

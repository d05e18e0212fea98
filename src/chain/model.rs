//! The dissipative Hertzian chain: the paper's Eq. (1) with the sign fix of the model document,
//! `docs/model.md` ("Equations of motion"), and the other dissipation laws ("Dissipation laws").
//!
//! ```text
//! δ_c  = max(y_{c-1} - y_c, 0)            contact c between beads c-1 and c (c = N+1: the wall, δ = max(y_N, 0))
//! δ̇_c  = v_{c-1} - v_c while δ_c > 0, else 0
//! L_n  = δ̇_n - δ̇_{n+1}
//! a_n  = (f_n - f_{n+1}) / m_n  +  B(L_n)  +  g(δ̇_n) - g(δ̇_{n+1})
//! ```
//! with the law's contact force `f_c` (elastic `k_c δ_c^{3/2}` but for Kuwabara–Kono), per-bead
//! term B (the paper's `−γ sgn(L)|L|^α`, the dashpot's `−γ L`) and per-contact term g (the
//! `contact` law), supplied by a [`Dissipation`] type. Units g, mm, ms (forces in N, speeds in
//! m/s). `k_c` is the two-sphere Hertz stiffness of contact c
//! ([`crate::chain::material::hertz_stiffness`]); the wall contact uses bead N's own bead–bead
//! stiffness (`docs/model.md`, "Contacts and the wall"), or the scene's flat wall
//! ([`crate::chain::scene::WallContact`]). γ < 0 dissipates. Contact indexing is
//! [`Contacts`]'s. A static load (precompression, tilt; `docs/model.md`, "Crystals") adds a
//! constant acceleration per bead, and the chain then starts from its static equilibrium
//! ([`super::statics`]).
//!
//! The module owns the right-hand side and its derivatives, one capability at a time:
//! [`Chain::rhs`] (state derivative), [`Chain::jac_vec`] (Jacobian–vector product) and
//! [`Chain::param_derivative`] (∂f/∂θ), fused in [`Chain::eval_window`] — generic over the law
//! — for the forward sensitivity equations `ṡ = J s + ∂f/∂θ`. The state is stored per bead in
//! blocks of [`block_len`]: `(y, v)` or, with sensitivities, `(y, v, ∂y/∂θ_0, ∂v/∂θ_0, ∂y/∂θ_1,
//! ∂v/∂θ_1)` (θ the law's parameters in slot order, [`Law::param_names`]: (α, γ) for the paper's
//! law; slot 1 stays 0 for a one-parameter law), and with the impact-velocity sensitivity also
//! `(∂y/∂v_imp, ∂v/∂v_imp)`. The velocity is an initial condition: `∂f/∂v_imp = 0`, and its
//! sensitivity starts at the unit vector of the striker's velocity (`docs/model.md`, §8).

pub use super::contacts::Contacts;
use super::law::with_law;
pub use super::law::{
    damping, damping_value, Damping, Dissipation, Law, LawParam, Params, ParamsError, N_SENS,
};

/// Most sensitivity parameters a state block can carry: θ (two slots) and the impact velocity.
pub const MAX_SENS: usize = N_SENS + 1;

/// Index of the impact velocity among the sensitivity parameters (after θ's two slots).
pub const VELOCITY: usize = N_SENS;

/// Beads per chunk of the fused right-hand side ([`Chain::eval_window`]): the law's powers
/// are evaluated over a chunk at once, from stack arrays of this length.
pub const CHUNK: usize = 32;

/// The law's batches run over a multiple of this many beads (one AVX-512 vector, two AVX2
/// ones; a divisor of [`CHUNK`]).
const LANES: usize = 8;
use super::material::hertz_stiffness;
use super::scene::{Scene, SceneError};
use super::statics::Statics;

/// Components per bead: `(y, v)`, and `(∂y/∂θ_p, ∂v/∂θ_p)` for each of `n_sens` sensitivity
/// parameters (0; [`N_SENS`] for θ; [`MAX_SENS`] with the impact velocity).
pub const fn block_len(n_sens: usize) -> usize {
    2 + 2 * n_sens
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
    /// Whether bead N meets a wall (contact N + 1).
    pub wall: bool,
    /// Striker speed (mm/ms).
    pub v_imp: f64,
    /// The static load and the equilibrium the chain starts from (`None`: no load, the paper's
    /// chain at rest at 0; [`super::statics`]).
    pub statics: Option<Statics>,
}

/// One contact's force and rate, with the linearisation used by the sensitivities.
#[derive(Debug, Clone, Copy)]
struct Contact<const NS: usize> {
    /// The law's contact force f(δ, δ̇) (N; elastic `k δ^{3/2}` but for Kuwabara–Kono)
    f: f64,
    /// δ̇ (0 while open)
    rate: f64,
    /// The law's per-contact acceleration g(δ̇) (the `contact` law; 0 otherwise)
    g: f64,
    /// (∂δ/∂θ_p, ∂δ̇/∂θ_p) for each sensitivity parameter p
    s: [[f64; 2]; NS],
    /// ∂f/∂θ_p along the sensitivities: `∂f/∂δ ∂δ/∂θ_p (+ ∂f/∂δ̇ ∂δ̇/∂θ_p + ∂f/∂θ_p)`
    fs: [f64; NS],
    /// ∂g/∂θ_p along the sensitivities: `∂g/∂δ̇ ∂δ̇/∂θ_p + ∂g/∂θ_p`
    gs: [f64; NS],
}

impl<const NS: usize> Contact<NS> {
    /// An open contact (everything 0).
    const OPEN: Self = Contact {
        f: 0.0,
        rate: 0.0,
        g: 0.0,
        s: [[0.0; 2]; NS],
        fs: [0.0; NS],
        gs: [0.0; NS],
    };
}

impl Chain {
    /// The coefficients of `scene` (validated first): masses, Hertz stiffnesses, the wall
    /// contact and, under a static load, its equilibrium.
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
            k[n + 1] = scene.support.wall_contact.stiffness(&scene.beads[n]);
        }
        let s = &scene.support;
        let statics = s
            .has_static_load()
            .then(|| Statics::new(&mass, &k, s.precompression_n, s.tilt_deg));
        Ok(Chain {
            n,
            mass,
            inv_mass,
            k,
            wall: scene.wall,
            v_imp: scene.impact_velocity_m_s,
            statics,
        })
    }

    /// Number of beads including the striker.
    pub fn n_bodies(&self) -> usize {
        self.n + 1
    }

    /// The contact layout.
    #[inline(always)]
    pub fn contacts(&self) -> Contacts {
        Contacts {
            n: self.n,
            wall: self.wall,
        }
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

    /// The state at the striker's first contact: all beads at rest at 0 (with a static load, at
    /// their static equilibrium, [`Statics::position`]), the striker moving at `v_imp`; blocks
    /// of `bs` = [`block_len`] (the sensitivities to θ start at 0; with
    /// blocks of [`block_len`]`(`[`MAX_SENS`]`)` the impact-velocity sensitivity starts at the
    /// unit vector of the striker's velocity, `∂v_0/∂v_imp = 1`).
    pub fn initial_state(&self, bs: usize) -> Vec<f64> {
        let mut z = vec![0.0; bs * self.n_bodies()];
        if let Some(s) = &self.statics {
            for (i, y) in s.position.iter().enumerate() {
                z[bs * i] = *y;
            }
        }
        z[1] = self.v_imp;
        if bs == block_len(MAX_SENS) {
            z[3 + 2 * VELOCITY] = 1.0;
        }
        z
    }

    /// Compression of contact c (1..=N+1) in a full state with blocks of `bs`.
    #[inline(always)]
    pub fn compression(&self, z: &[f64], bs: usize, c: usize) -> f64 {
        let contacts = self.contacts();
        if contacts.is_wall(c) && !self.wall {
            0.0
        } else {
            contacts.across(c, |b| z[bs * b]).max(0.0)
        }
    }

    /// Total energy: kinetic + Hertz potential `(2/5) k δ^{5/2}` over all contacts (g mm²/ms²
    /// = µJ), plus the static forces' potential under a static load ([`Statics::potential`]).
    /// Conserved when γ = 0.
    pub fn energy(&self, z: &[f64], bs: usize) -> f64 {
        let kin: f64 = (0..=self.n)
            .map(|i| 0.5 * self.mass[i] * z[bs * i + 1].powi(2))
            .sum();
        let pot: f64 = (1..=self.n + 1)
            .map(|c| 0.4 * self.k[c] * self.compression(z, bs, c).powf(2.5))
            .sum();
        match &self.statics {
            Some(s) => kin + pot + s.potential(&self.mass, |i| z[bs * i]),
            None => kin + pot,
        }
    }

    /// Total momentum (g mm/ms); conserved for α = 1 without a wall.
    pub fn momentum(&self, z: &[f64], bs: usize) -> f64 {
        (0..=self.n).map(|i| self.mass[i] * z[bs * i + 1]).sum()
    }

    /// Contact c (1..=N+1) in a state with blocks of [`block_len`]`(NS)`.
    #[inline(always)]
    fn contact<const NS: usize, D: Dissipation>(
        &self,
        law: &D,
        z: &[f64],
        c: usize,
    ) -> Contact<NS> {
        let bs = block_len(NS);
        // One branch on the contact's kind, then component `o` of the left block minus the
        // right one's (the wall's is 0).
        match self.contacts().beads(c) {
            (l, Some(r)) => self.contact_from::<NS, D>(law, c, |o| z[bs * l + o] - z[bs * r + o]),
            (l, None) => self.contact_from::<NS, D>(law, c, |o| z[bs * l + o]),
        }
    }

    /// Contact c from `across(o)`, the difference across it of block component `o`.
    #[inline(always)]
    fn contact_from<const NS: usize, D: Dissipation>(
        &self,
        law: &D,
        c: usize,
        across: impl Fn(usize) -> f64,
    ) -> Contact<NS> {
        let d = across(0);
        if d <= 0.0 {
            return Contact::OPEN;
        }
        let kc = self.k[c];
        let sq = d.sqrt();
        let rate = across(1);
        let mut out = Contact {
            rate,
            ..Contact::OPEN
        };
        if NS == 0 {
            out.f = law.contact_force(kc, d, sq, rate);
            return out;
        }
        for (q, s) in out.s.iter_mut().enumerate() {
            *s = [across(2 + 2 * q), across(3 + 2 * q)];
        }
        let lin = law.contact_force_lin(kc, d, sq, rate);
        out.f = lin.f;
        for q in (0..NS).filter(|q| !(D::N_PARAMS..N_SENS).contains(q)) {
            let [sy, sv] = out.s[q];
            out.fs[q] = lin.f_d * sy;
            if D::VISCOUS_CONTACT {
                let f_theta = if q < N_SENS { lin.f_theta[q] } else { 0.0 };
                out.fs[q] += lin.f_r * sv + f_theta;
            }
        }
        out
    }

    /// Contact `c` with the law's per-contact term g (the `contact` law) from its value and
    /// derivatives at the contact's rate (`g(0) = 0` with zero derivatives for an open one).
    #[inline(always)]
    fn with_contact_term<const NS: usize>(mut c: Contact<NS>, g: &Damping) -> Contact<NS> {
        c.g = g.d;
        for q in 0..NS {
            let g_theta = if q < N_SENS { g.d_theta[q] } else { 0.0 };
            c.gs[q] = g.d_l * c.s[q][1] + g_theta;
        }
        c
    }

    /// The rate of bead n's right contact in a window of beads ending at `hi` (0 while open,
    /// as `Chain::right_contact`'s), without its force.
    #[inline(always)]
    fn right_rate<const NS: usize>(&self, z: &[f64], n: usize, hi: usize) -> f64 {
        let bs = block_len(NS);
        if !(n < hi || (n == self.n && self.wall)) {
            return 0.0;
        }
        let (d, rate) = match self.contacts().beads(Contacts::right_of(n)) {
            (l, Some(r)) => (z[bs * l] - z[bs * r], z[bs * l + 1] - z[bs * r + 1]),
            (l, None) => (z[bs * l], z[bs * l + 1]),
        };
        if d <= 0.0 {
            0.0
        } else {
            rate
        }
    }

    /// The right contact of bead n in a window of beads ending at `hi`: open (default) for
    /// the last window bead unless it is bead N facing a wall.
    #[inline(always)]
    fn right_contact<const NS: usize, D: Dissipation>(
        &self,
        law: &D,
        z: &[f64],
        n: usize,
        hi: usize,
    ) -> Contact<NS> {
        if n < hi || (n == self.n && self.wall) {
            self.contact::<NS, D>(law, z, Contacts::right_of(n))
        } else {
            Contact::OPEN
        }
    }

    /// The fused right-hand side over beads `lo..=hi` for the dissipation law `law`: bead
    /// `lo`'s left contact and bead `hi`'s right contact are treated as open unless `hi == N`
    /// (then the wall, if any, acts). With `NS` > 0, blocks hold the sensitivities to the
    /// first `NS` of (θ_0, θ_1, v_imp) — θ the law's parameters in slot order — and their
    /// equations are evaluated too (`∂f/∂v_imp = 0`). Chunk by chunk of [`CHUNK`] beads
    /// (`Chain::eval_chunk`).
    #[inline(always)]
    pub fn eval_window<const NS: usize, D: Dissipation>(
        &self,
        law: &D,
        z: &[f64],
        lo: usize,
        hi: usize,
        dz: &mut [f64],
    ) {
        let mut left = Contact::OPEN;
        let mut first = lo;
        while first <= hi {
            let last = (first + CHUNK - 1).min(hi);
            left = self.eval_chunk::<NS, D>(law, z, (first, last), hi, left, dz);
            first = last + 1;
        }
    }

    /// Beads `first..=last` of the window ending at `hi`, whose first bead's left contact is
    /// `left`: the contact rates first (forward: the contacts), then the law's per-bead and
    /// per-contact terms over the whole chunk at once (vectorised powers), then bead by bead
    /// the contacts (with sensitivities: their linearisations, too large to keep a chunk of)
    /// and the accelerations. Returns the last bead's right contact.
    #[inline(always)]
    fn eval_chunk<const NS: usize, D: Dissipation>(
        &self,
        law: &D,
        z: &[f64],
        (first, last): (usize, usize),
        hi: usize,
        mut left: Contact<NS>,
        dz: &mut [f64],
    ) -> Contact<NS> {
        let bs = block_len(NS);
        let len = last - first + 1;
        // A law without a costly term (no power) keeps the one pass: no batches.
        let batched = D::BATCHED;
        // The batches run over whole vectors of lanes (the rates past `len` are 0).
        let padded = len.next_multiple_of(LANES);
        // rate[j]: bead first + j's right contact (forward: the whole contact, c[j]); l[j] its L.
        let (mut rate, mut l) = ([0.0; CHUNK], [0.0; CHUNK]);
        let mut c = [Contact::<NS>::OPEN; CHUNK];
        // The per-bead term of L_n and the per-contact term, with their derivatives when
        // sensitivities are asked for.
        let (mut bead_d, mut bead) = ([0.0; CHUNK], [Damping::default(); CHUNK]);
        let (mut g_d, mut g) = ([0.0; CHUNK], [Damping::default(); CHUNK]);
        if batched {
            let mut rate_left = left.rate;
            for j in 0..len {
                rate[j] = if NS == 0 {
                    c[j] = self.right_contact::<NS, D>(law, z, first + j, hi);
                    c[j].rate
                } else {
                    self.right_rate::<NS>(z, first + j, hi)
                };
                l[j] = rate_left - rate[j];
                rate_left = rate[j];
            }
            if D::BEAD_TERM && NS > 0 {
                law.bead_terms_lin(&l[..padded], &mut bead[..padded]);
            } else if D::BEAD_TERM {
                law.bead_terms(&l[..padded], &mut bead_d[..padded]);
            }
            if D::CONTACT_TERM && NS > 0 {
                law.contact_terms_lin(&rate[..padded], &mut g[..padded]);
            } else if D::CONTACT_TERM {
                law.contact_terms(&rate[..padded], &mut g_d[..padded]);
            }
        }
        for j in 0..len {
            let n = first + j;
            let mut right = if NS == 0 && batched {
                c[j]
            } else {
                self.right_contact::<NS, D>(law, z, n, hi)
            };
            if !batched {
                // The terms of this bead alone, as a batch of one.
                let l = left.rate - right.rate;
                if D::BEAD_TERM && NS > 0 {
                    bead[j] = law.bead_term_lin(l);
                } else if D::BEAD_TERM {
                    bead_d[j] = law.bead_term(l);
                }
                if D::CONTACT_TERM && NS > 0 {
                    g[j] = law.contact_term_lin(right.rate);
                } else if D::CONTACT_TERM {
                    g_d[j] = law.contact_term(right.rate);
                }
            }
            if D::CONTACT_TERM && NS > 0 {
                right = Self::with_contact_term(right, &g[j]);
            } else if D::CONTACT_TERM {
                right.g = g_d[j];
            }
            let im = self.inv_mass[n];
            let b = bs * n;
            dz[b] = z[b + 1];
            // Bead n's acceleration: its contact forces over its mass, then the law's terms.
            let mut acc = (left.f - right.f) * im;
            if D::BEAD_TERM {
                acc += if NS > 0 { bead[j].d } else { bead_d[j] };
            }
            if D::CONTACT_TERM {
                acc += left.g - right.g;
            }
            dz[b + 1] = acc;
            // Per parameter: ∂v̇/∂θ = (∂f differences) / m + ∂B/∂L ∂L/∂θ + ∂B/∂θ + ∂g
            // differences (the θ-terms are 0 for the impact velocity, an initial condition).
            for q in 0..NS {
                let (sy, sv) = (2 * q, 2 * q + 1);
                dz[b + 2 + sy] = z[b + 2 + sv];
                if (D::N_PARAMS..N_SENS).contains(&q) {
                    // An unused θ slot: no source, starts at 0, stays 0 (its jumps are 0 too).
                    dz[b + 2 + sv] = 0.0;
                    continue;
                }
                let mut ds = (left.fs[q] - right.fs[q]) * im;
                if D::BEAD_TERM {
                    let d_theta = if q < N_SENS { bead[j].d_theta[q] } else { 0.0 };
                    // Two additions in this order, not one expression: the paper law's results
                    // depend on this rounding.
                    ds += bead[j].d_l * (left.s[q][1] - right.s[q][1]);
                    ds += d_theta;
                }
                if D::CONTACT_TERM {
                    ds += left.gs[q] - right.gs[q];
                }
                dz[b + 2 + sv] = ds;
            }
            // The static load (precompression, tilt): a constant acceleration (`statics`).
            if let Some(s) = &self.statics {
                dz[b + 1] += s.accel[n];
            }
            left = right;
        }
        left
    }

    /// `ż = f(z)` over the whole chain (blocks of 2), for `p`'s law.
    pub fn rhs(&self, p: &Params, z: &[f64], dz: &mut [f64]) {
        with_law!(p, |law| self.eval_window::<0, _>(&law, z, 0, self.n, dz));
    }

    /// Jacobian–vector product `J(z) w` over the whole chain (blocks of 2, away from contact
    /// switches), computed from the exact linearisation of `p`'s law.
    pub fn jac_vec(&self, p: &Params, z: &[f64], w: &[f64], out: &mut [f64]) {
        // Reuse the fused kernel: a sensitivity block with direction w and no parameter term
        // is J w plus ∂f/∂θ_0; subtract the latter.
        let bs = block_len(N_SENS);
        let (zs, _) = self.pack(z, w, &vec![0.0; z.len()]);
        let mut dzs = vec![0.0; zs.len()];
        with_law!(p, |law| self
            .eval_window::<N_SENS, _>(&law, &zs, 0, self.n, &mut dzs));
        let mut pd = vec![0.0; z.len()];
        self.param_derivative(p, z, &mut pd, &mut vec![0.0; z.len()]);
        for i in 0..=self.n {
            out[2 * i] = dzs[bs * i + 2] - pd[2 * i];
            out[2 * i + 1] = dzs[bs * i + 3] - pd[2 * i + 1];
        }
    }

    /// `∂f/∂θ_0` and `∂f/∂θ_1` over the whole chain (blocks of 2): the derivatives with
    /// respect to `p`'s law's parameters in slot order (∂f/∂α and ∂f/∂γ for the laplacian and
    /// contact laws; a one-parameter law's `d_theta1` is 0). The sensitivity equations at zero
    /// sensitivities.
    pub fn param_derivative(
        &self,
        p: &Params,
        z: &[f64],
        d_theta0: &mut [f64],
        d_theta1: &mut [f64],
    ) {
        let bs = block_len(N_SENS);
        let zero = vec![0.0; z.len()];
        let (zs, _) = self.pack(z, &zero, &zero);
        let mut dzs = vec![0.0; zs.len()];
        with_law!(p, |law| self
            .eval_window::<N_SENS, _>(&law, &zs, 0, self.n, &mut dzs));
        for n in 0..=self.n {
            d_theta0[2 * n] = 0.0;
            d_theta1[2 * n] = 0.0;
            d_theta0[2 * n + 1] = dzs[bs * n + 3];
            d_theta1[2 * n + 1] = dzs[bs * n + 5];
        }
    }

    /// Interleaves a state (blocks of 2) with two sensitivity directions into blocks of
    /// [`block_len`]`(N_SENS)`.
    pub fn pack(&self, z: &[f64], s_alpha: &[f64], s_gamma: &[f64]) -> (Vec<f64>, usize) {
        let (nb, bs) = (self.n_bodies(), block_len(N_SENS));
        let mut out = vec![0.0; bs * nb];
        for i in 0..nb {
            for (off, x) in [z, s_alpha, s_gamma].iter().enumerate() {
                out[bs * i + 2 * off] = x[2 * i];
                out[bs * i + 2 * off + 1] = x[2 * i + 1];
            }
        }
        (out, bs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::chain::material::Material;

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

    /// `J(z) w` against the central difference of `rhs` along a fixed direction w.
    fn assert_jacobian_product_matches(c: &Chain, p: &Params, z: &[f64]) {
        let w: Vec<f64> = (0..z.len())
            .map(|i| ((i * 7 % 5) as f64 - 2.0) * 1e-3)
            .collect();
        let mut jw = vec![0.0; z.len()];
        c.jac_vec(p, z, &w, &mut jw);
        let h = 1e-6;
        let (mut fp, mut fm) = (vec![0.0; z.len()], vec![0.0; z.len()]);
        let zp: Vec<f64> = z.iter().zip(&w).map(|(a, b)| a + h * b).collect();
        let zm: Vec<f64> = z.iter().zip(&w).map(|(a, b)| a - h * b).collect();
        c.rhs(p, &zp, &mut fp);
        c.rhs(p, &zm, &mut fm);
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

    #[test]
    fn jacobian_product_matches_finite_differences() {
        let c = chain(6, true);
        for p in [
            Params::new(1.0, -5.0),
            Params::new(1.81, -5.58),
            Params::new(0.7, -2.0),
        ] {
            let z = busy_state(&c);
            assert_jacobian_product_matches(&c, &p, &z);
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

    /// The Jacobian product and ∂f/∂θ of every law against central differences of `rhs`, on
    /// a state with every contact closed (Kuwabara–Kono: some contacts clamped, some not).
    #[test]
    fn every_law_linearisation_matches_finite_differences() {
        let c = chain(6, true);
        let z = busy_state(&c);
        for (law, theta) in [
            (Law::Laplacian, vec![1.4, -6.0]),
            (Law::Contact, vec![1.4, -6.0]),
            (Law::Contact, vec![0.7, -2.0]),
            (Law::Dashpot, vec![-4.0]),
            (Law::KuwabaraKono, vec![0.3]),
            (Law::KuwabaraKono, vec![5.0]),
        ] {
            let p = Params::of_law(law, &theta).unwrap();
            let f = |q: &Params, z: &[f64]| {
                let mut out = vec![0.0; z.len()];
                c.rhs(q, z, &mut out);
                out
            };
            assert_jacobian_product_matches(&c, &p, &z);
            let mut pd = [vec![0.0; z.len()], vec![0.0; z.len()]];
            let [d0, d1] = &mut pd;
            c.param_derivative(&p, &z, d0, d1);
            for (q, d) in pd.iter().enumerate() {
                let at = |s: f64| {
                    let mut t = theta.clone();
                    if let Some(x) = t.get_mut(q) {
                        *x += s;
                    }
                    f(&Params::of_law(law, &t).unwrap(), &z)
                };
                let (hq, (ap, am)) = (1e-6, (at(1e-6), at(-1e-6)));
                for i in 0..z.len() {
                    let fd = (ap[i] - am[i]) / (2.0 * hq);
                    let tol = 1e-6 * fd.abs().max(1.0);
                    assert!(
                        (fd - d[i]).abs() < tol,
                        "{law} ∂f/∂θ_{q} {i}: {fd} vs {}",
                        d[i]
                    );
                }
            }
        }
    }

    /// For α = 1 the damping power is γ m Σ δ̇² (`docs/model.md`) and the Hertz forces do no net work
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
            let rate = c.contacts().across(cc, |b| z[2 * b + 1]);
            if d > 0.0 {
                power += c.k[cc] * d.powf(1.5) * rate;
                diss += rate * rate;
            }
        }
        let expect = p.value(LawParam::Gamma) * c.mass[0] * diss;
        assert!(
            (power - expect).abs() < 1e-9 * expect.abs(),
            "{power} vs {expect}"
        );
        assert!(power < 0.0);
    }
}

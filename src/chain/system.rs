//! The chain as an ODE system over a moving window of beads (the model document,
//! `docs/model.md`, "Skipping beads at rest and in free flight").
//!
//! Beads ahead of the wave are at rest and join the window when the force they would feel
//! exceeds `front_force_rel` of the force scale; beads behind it in free flight (both contacts
//! open and separating, negligible damping) are frozen — moved at constant velocity, exactly —
//! and woken when a neighbour comes back. A step whose stages press on a skipped bead harder
//! than the thresholds allow is vetoed and retried with the window widened. The damping of the
//! freeze test is the law's; every law but the paper's freezes beads only in exact free flight
//! ([`Dissipation::QUIET_CLOSED_CONTACTS`]). With
//! sensitivities, each accepted step is searched for contact switches
//! (`switches`), whose jumps are applied before the next step. Under a static load
//! (precompression, tilt) nothing is skipped: every bead is integrated from the start.

use super::model::{block_len, Chain, Dissipation, MAX_SENS, N_SENS};
use super::request::Request;
use super::sensors::{SensorRecorder, SensorSet};
use super::settings::SimSettings;
use crate::ode::{ActiveWindow, DenseStep, ErrorScales, Rhs, StateJumps, StepObserver};
use std::ops::Range;

/// A jump of bead `bead`'s velocity sensitivities, `Δ∂v/∂θ_p`, at a switch at time `tau`
/// (entries past the system's parameters are 0).
#[derive(Debug, Clone, Copy)]
pub(super) struct Jump {
    pub bead: usize,
    pub dv: [f64; MAX_SENS],
    pub tau: f64,
}

/// The chain as an [`crate::ode::OdeSystem`] over a moving window of beads, for the
/// dissipation law `D`, with the sensitivities to the first `NS` of (θ_0, θ_1, v_imp) (`NS` =
/// 0, [`N_SENS`] or [`MAX_SENS`]; θ the law's parameters in slot order).
pub(super) struct ChainSystem<'a, const NS: usize, D: Dissipation> {
    pub chain: &'a Chain,
    pub law: D,
    /// For frozen beads (below the window): the time their block was last valid.
    pub t_frozen: Vec<f64>,
    veto_left: bool,
    veto_right: bool,
    /// A bead ahead of the window joins when the last window bead's compression of it exceeds
    /// this (mm); a step is vetoed above `delta_veto`.
    delta_act: f64,
    delta_veto: f64,
    /// Behind the window: contacts with a frozen bead count as quiet below this compression
    /// (mm), and a step is vetoed above `delta_quiet_veto`; a bead freezes only if its damping
    /// force is below `accel_quiet` (N, times its inverse mass).
    delta_quiet: f64,
    delta_quiet_veto: f64,
    accel_quiet: f64,
    /// End of the integration (ms).
    t_end: f64,
    scales: Vec<f64>,
    skip: bool,
    pub win: Range<usize>,
    pub rec: SensorRecorder,
    /// Sensitivity jumps found in the last step.
    pub jumps: Vec<Jump>,
    /// The domain-of-dependence cut: beads below `cut` are frozen for good (never woken,
    /// their contacts with the window count as open) because nothing they do can reach a
    /// watched bead before the last requested time.
    pub cut: usize,
    reach: Reach,
}

/// What the domain-of-dependence cut needs (`docs/model.md`, "Skipping beads at rest and in
/// free flight"): a disturbance travels along the chain at most at the linear sound speed
/// `c = √(K/m)` beads per unit time of the stiffest contact `K = (3/2) k δ^{1/2}` at the largest
/// compression, on the lightest bead; beyond `c Δt` its amplitude falls off faster than
/// exponentially with the distance (the lattice's Bessel-function front), so a bead farther
/// than `REACH_FACTOR c Δt + REACH_MARGIN` beads from every watched bead, with Δt the time left
/// to the last requested sample, cannot affect any requested output. The compression bound is
/// the smaller of twice the largest compression seen and the compression that would hold
/// [`ENERGY_FACTOR`] times the energy of the beads still integrated (or woken) in one contact,
/// `(2 E / (0.4 k_max))^{2/5}`, while that energy has not grown.
#[derive(Debug, Clone)]
struct Reach {
    /// `SimSettings::dependence_cut`.
    on: bool,
    /// Beads whose state a requested output reads (sensors with their neighbours, the beads
    /// of requested contacts), sorted.
    watched: Vec<usize>,
    /// `(3/2) max k / min m` (1/ms² per mm^{1/2}).
    k_over_m: f64,
    /// The largest contact stiffness `k` (N/mm^{3/2}).
    k_max: f64,
    /// Largest compression seen at the end of an accepted step (mm).
    delta_seen: f64,
    /// The energy bound, from the last energy sampled.
    energy: EnergyBound,
    /// Accepted steps since the last energy sample.
    steps_since_energy: usize,
}

/// Where the cut's energy bound stands.
#[derive(Debug, Clone, Copy, PartialEq)]
enum EnergyBound {
    /// No energy sampled yet: no bound.
    Unsampled,
    /// The sampled energy (mJ) has not grown: it bounds every compression by `delta` (mm).
    Falling { energy: f64, delta: f64 },
    /// The energy grew once (or was not finite): no bound, for good.
    Dropped,
}

/// The compression bound of the cut is this multiple of the largest one seen (the pulse can
/// still steepen, e.g. on reflection at a wall).
const REACH_DELTA_FACTOR: f64 = 2.0;
/// Safety factor on the distance a disturbance can travel.
const REACH_FACTOR: f64 = 1.2;
/// Beads added to that distance (the front's tail).
const REACH_MARGIN: f64 = 30.0;
/// The energy bound holds this multiple of the sampled energy (the paper's damping with α ≠ 1
/// is not dissipative term by term).
const ENERGY_FACTOR: f64 = 2.0;
/// The energy is sampled every this many accepted steps (between samples the last one, if the
/// energy falls, still bounds it).
const ENERGY_EVERY: usize = 16;

impl Reach {
    fn new(chain: &Chain, req: &Request, on: bool) -> Self {
        let n = chain.n;
        let mut watched: Vec<usize> = req
            .sensors
            .iter()
            .flat_map(|&b| [b.saturating_sub(1), b, (b + 1).min(n)])
            .chain(req.contacts.iter().flat_map(|&c| [c - 1, c.min(n)]))
            .collect();
        watched.sort_unstable();
        watched.dedup();
        let k_max = chain.k.iter().copied().fold(0.0, f64::max);
        let m_min = chain.mass.iter().copied().fold(f64::INFINITY, f64::min);
        Reach {
            on,
            watched,
            k_over_m: 1.5 * k_max / m_min,
            k_max,
            delta_seen: chain.delta_scale(),
            energy: EnergyBound::Unsampled,
            steps_since_energy: ENERGY_EVERY,
        }
    }

    /// Takes the energy `e` (mJ) of the beads that can still move: the energy bound from it
    /// while it has not grown since the last sample, none for good once it has.
    fn sample_energy(&mut self, e: f64) {
        self.steps_since_energy = 0;
        let grew = match self.energy {
            EnergyBound::Dropped => return,
            EnergyBound::Falling { energy, .. } => e > energy * (1.0 + 1e-9),
            EnergyBound::Unsampled => false,
        };
        self.energy = if grew || !e.is_finite() {
            EnergyBound::Dropped
        } else {
            EnergyBound::Falling {
                energy: e,
                delta: (ENERGY_FACTOR * e / (0.4 * self.k_max)).powf(0.4),
            }
        };
    }

    /// The energy bound on every compression (mm; infinite without one).
    fn delta_energy(&self) -> f64 {
        match self.energy {
            EnergyBound::Falling { delta, .. } => delta,
            _ => f64::INFINITY,
        }
    }

    /// Whether bead `i` is out of reach of every watched bead for `dt` (ms).
    fn out_of_reach(&self, i: usize, dt: f64) -> bool {
        let delta = (REACH_DELTA_FACTOR * self.delta_seen).min(self.delta_energy());
        let c = (self.k_over_m * delta.sqrt()).sqrt();
        let reach = REACH_FACTOR * c * dt + REACH_MARGIN;
        self.watched.iter().all(|&w| (w.abs_diff(i) as f64) > reach)
    }
}

/// Component `off` of bead `i` at time `t` during `step`: frozen beads (below the window)
/// move at constant velocity from their last valid time, beads ahead of it are at rest at 0.
#[inline(always)]
pub(super) fn bead_value(step: &DenseStep, t_frozen: &[f64], i: usize, off: usize, t: f64) -> f64 {
    let bs = step.block_len;
    if i < step.window.start {
        let b = bs * i;
        let x = step.start()[b + off];
        if off.is_multiple_of(2) {
            x + step.start()[b + off + 1] * (t - t_frozen[i])
        } else {
            x
        }
    } else if i >= step.window.end {
        0.0
    } else {
        step.eval(bs * i + off, t)
    }
}

impl<'a, const NS: usize, D: Dissipation> ChainSystem<'a, NS, D> {
    pub const BS: usize = block_len(NS);
    /// The law has a rate-dependent damping term, which jumps at contact switches.
    pub const RATE_DAMPING: bool = D::BEAD_TERM || D::CONTACT_TERM;

    pub fn new(
        chain: &'a Chain,
        law: D,
        settings: &SimSettings,
        req: &Request,
        win: Range<usize>,
    ) -> Self {
        // A static load sets scales of its own: its compressions and the speed of a bead
        // carrying its force over them.
        let (d_scale, v_scale) = match &chain.statics {
            None => (chain.delta_scale(), chain.v_imp),
            Some(s) => {
                let (d, m) = (
                    s.max_compression(),
                    chain.mass.iter().copied().fold(f64::INFINITY, f64::min),
                );
                let v = (s.max_force() * d / m).sqrt();
                (chain.delta_scale().max(d), chain.v_imp.max(v))
            }
        };
        let sens_scale = if settings.sensitivities_in_error_control {
            1.0
        } else {
            f64::INFINITY
        };
        let mut scales = vec![d_scale, v_scale];
        for q in 0..NS {
            // θ: the state's scales; v_imp: ∂y/∂v ~ δ_scale/v, ∂v/∂v ~ 1.
            let (sy, sv) = if q < N_SENS {
                (d_scale, v_scale)
            } else {
                (d_scale / v_scale, 1.0)
            };
            scales.extend([sy * sens_scale, sv * sens_scale]);
        }
        // The paper's law freezes beads with barely closed contacts; the others only in exact
        // free flight (their damping's linearisation on a barely closed contact is not small).
        let quiet_rel = if D::QUIET_CLOSED_CONTACTS {
            settings.quiet_force_rel
        } else {
            0.0
        };
        let set = SensorSet::new(chain, &req.sensors);
        let mut rec = SensorRecorder::new(set, &req.contacts, &req.times_us, NS);
        if chain.statics.is_some() {
            // Before the impact the sensors read the static equilibrium.
            let (bs, z0) = (Self::BS, chain.initial_state(Self::BS));
            rec.record_at_rest::<NS>(&|i, off| z0[bs * i + off]);
        }
        ChainSystem {
            chain,
            law,
            t_frozen: vec![0.0; chain.n_bodies()],
            veto_left: false,
            veto_right: false,
            delta_act: d_scale * settings.front_force_rel.powf(2.0 / 3.0),
            delta_veto: d_scale * (100.0 * settings.front_force_rel).powf(2.0 / 3.0),
            delta_quiet: d_scale * quiet_rel.powf(2.0 / 3.0),
            delta_quiet_veto: d_scale * (100.0 * quiet_rel).powf(2.0 / 3.0),
            accel_quiet: quiet_rel * chain.force_scale(),
            t_end: req.times_us.last().copied().unwrap_or(0.0) * 1e-3,
            scales,
            skip: settings.skip_inactive && Self::can_skip(chain),
            win,
            rec,
            jumps: Vec::new(),
            cut: 0,
            reach: Reach::new(chain, req, settings.dependence_cut),
        }
    }

    /// The domain-of-dependence cut after an accepted step ending at `t`: updates the largest
    /// compression seen over the window `lo..=hi`, then freezes for good the window's first
    /// beads while they are out of reach of every watched bead (they stay frozen: their
    /// time stays `t_frozen`). Returns the new first bead.
    fn cut_unreachable(&mut self, t: f64, z: &[f64], mut lo: usize, hi: usize) -> usize {
        let contacts = self.chain.contacts();
        let bs = Self::BS;
        let sample = self.reach.on && self.reach.steps_since_energy >= ENERGY_EVERY;
        self.reach.steps_since_energy += 1;
        let mut potential = 0.0;
        for c in lo + 1..=contacts.last_in_window(hi) {
            let d = contacts.across(c, |i| z[bs * i]);
            self.reach.delta_seen = self.reach.delta_seen.max(d);
            if sample && d > 0.0 {
                potential += 0.4 * self.chain.k[c] * d * d * d.sqrt();
            }
        }
        if sample {
            // Every bead not cut can move: the window's and the frozen ones it may wake (their
            // contacts are quiet; the energy factor covers them).
            let kinetic: f64 = (self.cut..=hi)
                .map(|i| 0.5 * self.chain.mass[i] * z[bs * i + 1] * z[bs * i + 1])
                .sum();
            self.reach.sample_energy(kinetic + potential);
        }
        let dt = (self.t_end - t).max(0.0);
        while lo + 1 < hi && self.reach.on && self.reach.out_of_reach(lo, dt) {
            self.t_frozen[lo] = t;
            lo += 1;
            self.cut = lo;
        }
        lo
    }

    /// Whether beads may be skipped at all: not under a static load, where no bead is at rest
    /// at 0 ahead of the wave nor in free flight behind it (every bead is then integrated from
    /// the start; `docs/model.md`, "Crystals").
    pub fn can_skip(chain: &Chain) -> bool {
        chain.statics.is_none()
    }

    /// Position of frozen bead `i` at time t.
    #[inline]
    fn frozen_y(&self, z: &[f64], i: usize, t: f64) -> f64 {
        let b = Self::BS * i;
        z[b] + z[b + 1] * (t - self.t_frozen[i])
    }

    fn unfreeze(&mut self, z: &mut [f64], i: usize, t: f64) {
        let b = Self::BS * i;
        let dt = t - self.t_frozen[i];
        z[b] += z[b + 1] * dt;
        for q in 0..NS {
            z[b + 2 + 2 * q] += z[b + 3 + 2 * q] * dt;
        }
    }

    /// Whether bead `lo`, the first of the window, can freeze at `t`: both contacts quiet
    /// (open, or compressed below `delta_quiet`) now and — if nothing acted — by the end of the
    /// run, neither neighbour approaching, and negligible damping.
    fn can_freeze(&self, t: f64, z: &[f64], lo: usize) -> bool {
        let bs = Self::BS;
        let (y, v) = (z[bs * lo], z[bs * lo + 1]);
        // A bead below the cut is not a neighbour any more (its contact counts as open).
        let (d_left, v_left) = if lo <= self.cut {
            (f64::NEG_INFINITY, f64::NEG_INFINITY)
        } else {
            (self.frozen_y(z, lo - 1, t) - y, z[bs * (lo - 1) + 1])
        };
        let (d_right, v_right) = (y - z[bs * (lo + 1)], z[bs * (lo + 1) + 1]);
        let quiet = |d: f64| d < self.delta_quiet || (self.delta_quiet == 0.0 && d < 0.0);
        // Compressions by the end of the run if nothing acted: the left contact becomes
        // interior to the frozen stretch (never checked again), so it must stay quiet; the
        // right one stays watched by the veto.
        let rest = (self.t_end - t).max(0.0);
        let left_end = d_left + (v_left - v).max(0.0) * rest;
        let right_end = d_right + (v - v_right).max(0.0) * rest;
        if !(quiet(d_left)
            && quiet(left_end)
            && quiet(d_right)
            && right_end < self.delta_quiet_veto)
        {
            return false;
        }
        let rate = |d: f64, r: f64| if d > 0.0 { r } else { 0.0 };
        let (r_left, r_right) = (rate(d_left, v_left - v), rate(d_right, v - v_right));
        // (Laws other than the paper's reach this only with both contacts open: 0.)
        let damp = self.law.damping_of_rates(r_left, r_right).abs() * self.chain.mass[lo];
        #[allow(clippy::neg_cmp_op_on_partial_ord)] // a NaN damping force does not block
        let small = !(damp > self.accel_quiet);
        small
    }
}

impl<const NS: usize, D: Dissipation> Rhs for ChainSystem<'_, NS, D> {
    fn block_len(&self) -> usize {
        Self::BS
    }
    fn n_blocks(&self) -> usize {
        self.chain.n_bodies()
    }
    #[inline(always)]
    fn rhs(&mut self, t: f64, z: &[f64], win: Range<usize>, dz: &mut [f64]) -> bool {
        let (lo, hi) = (win.start, win.end - 1);
        let bs = Self::BS;
        let mut ok = true;
        if self.skip {
            // The contact with the frozen bead behind, and with the bead at rest (at 0) ahead.
            // (No veto from a bead below the cut: its contact counts as open.)
            if lo > self.cut && self.frozen_y(z, lo - 1, t) - z[bs * lo] > self.delta_quiet_veto {
                self.veto_left = true;
                ok = false;
            }
            if hi < self.chain.n && z[bs * hi] > self.delta_veto {
                self.veto_right = true;
                ok = false;
            }
        }
        self.chain.eval_window::<NS, D>(&self.law, z, lo, hi, dz);
        ok
    }
}

impl<const NS: usize, D: Dissipation> ErrorScales for ChainSystem<'_, NS, D> {
    fn error_scales(&self) -> &[f64] {
        &self.scales
    }
}

impl<const NS: usize, D: Dissipation> StepObserver for ChainSystem<'_, NS, D> {
    /// For samples due in the step, and (with sensitivities) for the switches found in it:
    /// they are located on the dense output.
    fn wants_dense(&self, t_end: f64, z0: &[f64], z1: &[f64], window: Range<usize>) -> bool {
        self.rec.next_time_ms().is_some_and(|t| t <= t_end)
            || (NS > 0
                && Self::RATE_DAMPING
                && Self::switches_between(self.chain, z0, z1, window)
                    .next()
                    .is_some())
    }
    fn observe(&mut self, step: &DenseStep) {
        if NS > 0 {
            self.find_switches(step);
        }
        let t_frozen = &self.t_frozen;
        let value = |i: usize, off: usize, t: f64| bead_value(step, t_frozen, i, off, t);
        self.rec.record_step::<NS, _>(step.t_end(), &value);
    }
}

impl<const NS: usize, D: Dissipation> StateJumps for ChainSystem<'_, NS, D> {
    fn apply_jumps(&mut self, t: f64, z: &mut [f64]) -> bool {
        if self.jumps.is_empty() {
            return false;
        }
        for jump in &self.jumps {
            let b = Self::BS * jump.bead;
            for (q, dv) in jump.dv.iter().enumerate().take(NS) {
                z[b + 3 + 2 * q] += dv;
                z[b + 2 + 2 * q] += dv * (t - jump.tau);
            }
        }
        self.jumps.clear();
        true
    }
}

impl<const NS: usize, D: Dissipation> ActiveWindow for ChainSystem<'_, NS, D> {
    fn adapt_window(&mut self, t: f64, z: &mut [f64], win: Range<usize>) -> Range<usize> {
        if !self.skip {
            return win;
        }
        let bs = Self::BS;
        let (mut lo, mut hi) = (win.start, win.end - 1);
        // The bead ahead joins when the last one compresses it (it is at rest at 0).
        while hi < self.chain.n && z[bs * hi] > self.delta_act {
            hi += 1;
        }
        while lo + 1 < hi && self.can_freeze(t, z, lo) {
            self.t_frozen[lo] = t;
            lo += 1;
        }
        let lo = self.cut_unreachable(t, z, lo, hi);
        self.win = lo..hi + 1;
        self.win.clone()
    }
    fn widen_window(&mut self, t: f64, z: &mut [f64], win: Range<usize>) -> Range<usize> {
        let (mut lo, mut hi) = (win.start, win.end - 1);
        if self.veto_left && lo > self.cut {
            self.unfreeze(z, lo - 1, t);
            lo -= 1;
        }
        if self.veto_right && hi < self.chain.n {
            hi += 1;
        }
        self.veto_left = false;
        self.veto_right = false;
        self.win = lo..hi + 1;
        self.win.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::chain::material::Material;
    use crate::*;

    /// The run with the dependence cut (`settings`) and without, checking that the cut leaves
    /// fewer than `percent` % of the bead evaluations.
    fn with_and_without_cut(
        scene: &Scene,
        p: Params,
        req: &Request,
        settings: SimSettings,
        percent: usize,
    ) -> (Simulation, Simulation) {
        let cut = simulate(scene, p, req, settings).unwrap();
        let uncut = SimSettings {
            dependence_cut: false,
            ..settings
        };
        let uncut = simulate(scene, p, req, uncut).unwrap();
        assert!(
            cut.stats.bead_evals < uncut.stats.bead_evals * percent / 100,
            "{:?} vs {:?}",
            cut.stats,
            uncut.stats
        );
        (cut, uncut)
    }

    /// The integrator's AVX2 build (chosen at run time) gives the portable build's results to
    /// the bit: forces and every sensitivity, for a law with a power and one without, with
    /// skipping and the dependence cut on.
    #[test]
    fn avx2_build_matches_portable_build_to_the_bit() {
        let scene = Scene::paper(Material::steel(), 70, 1.55);
        let req = Request::grid(vec![9, 40, 63], 560.0, 0.2, true).with_velocity_sensitivity(true);
        for p in [
            Params::new(1.74, -4.9),
            Params::of_law(crate::chain::model::Law::Dashpot, &[-5.5]).unwrap(),
        ] {
            let run = |portable: bool| {
                crate::ode::integrator::PORTABLE_ONLY.set(portable);
                let sim = simulate(&scene, p, &req, SimSettings::default()).unwrap();
                crate::ode::integrator::PORTABLE_ONLY.set(false);
                sim
            };
            let (fast, portable) = (run(false), run(true));
            let bits = |s: &Simulation| -> Vec<u64> {
                let blocks = std::iter::once(&s.force)
                    .chain(&s.dforce_dtheta)
                    .chain(s.dforce_dvelocity.as_ref());
                blocks.flat_map(|m| m.iter().map(|x| x.to_bits())).collect()
            };
            assert_eq!(fast.stats.accepted, portable.stats.accepted, "{p:?}");
            assert!(bits(&fast) == bits(&portable), "{p:?}: outputs differ");
        }
    }

    /// The domain-of-dependence cut freezes the compressed tail of a dissipative pulse far
    /// behind the sensors late in the run: it saves bead evaluations, and the forces and
    /// their sensitivities match the run without it to far better than the integration's own
    /// accuracy (here 6e-11 of the peak force, 8e-8 in the sensitivities, with 8 % fewer bead
    /// evaluations; skipping against full integration differs by 6e-8 and 1e-6).
    #[test]
    fn dependence_cut_changes_no_output() {
        let scene = Scene::paper(Material::steel(), 120, 1.55);
        let req = Request::grid(vec![100, 120], 800.0, 0.5, true);
        let p = Params::new(1.74, -4.9);
        let tight = SimSettings {
            rtol: 1e-11,
            sensitivities_in_error_control: true,
            ..Default::default()
        };
        let (cut, uncut) = with_and_without_cut(&scene, p, &req, tight, 95);
        assert!(uncut.force.max() > 1.0, "the pulse must reach a sensor");
        let err = cut.relative_error(&uncut);
        assert!(err < 1e-9, "force error {err:e}");
        for (x, y) in cut.dforce_dtheta.iter().zip(&uncut.dforce_dtheta) {
            let e = (x - y).norm() / y.norm();
            assert!(e < 5e-7, "sensitivity error {e:e}");
        }
    }

    /// The energy bound of the cut on a decaying pulse: 1000 steel beads, sensor 500, until
    /// the pulse has passed it (6 ms). At rtol 1e-11 the outputs move by less than that solve's
    /// own error (1e-10 and 1e-11 differ by 3e-5 of the peak; measured 1.4e-6), for at least
    /// 15 % fewer bead evaluations (measured 20 %; the compression bound alone: 10 %).
    #[test]
    fn energy_bound_cut_changes_no_output_beyond_the_integration_error() {
        let scene = Scene::paper(Material::steel(), 1000, 1.55);
        let req = Request::grid(vec![500], 6000.0, 0.5, false);
        let p = Params::new(1.74, -4.9);
        let tight = SimSettings {
            rtol: 1e-11,
            ..Default::default()
        };
        let (cut, uncut) = with_and_without_cut(&scene, p, &req, tight, 85);
        assert!(uncut.force.max() > 0.5, "the pulse must pass the sensor");
        let err = cut.relative_error(&uncut);
        assert!(err < 1e-5, "force error {err:e}");
    }

    /// The energy bound holds while the sampled energy falls and is dropped for good once it
    /// grows.
    #[test]
    fn energy_bound_is_dropped_once_the_energy_grows() {
        let scene = Scene::paper(Material::steel(), 10, 1.55);
        let chain = Chain::new(&scene).unwrap();
        let req = Request::grid(vec![5], 100.0, 1.0, false);
        let mut r = Reach::new(&chain, &req, true);
        assert!(r.delta_energy().is_infinite());
        r.sample_energy(1.0);
        let d1 = r.delta_energy();
        assert!((d1 - (ENERGY_FACTOR / (0.4 * r.k_max)).powf(0.4)).abs() < 1e-12 * d1);
        r.sample_energy(0.5);
        assert!(r.delta_energy() < d1);
        r.sample_energy(0.6);
        assert!(r.delta_energy().is_infinite());
        r.sample_energy(0.1);
        assert!(r.delta_energy().is_infinite(), "dropped for good");
    }
}

//! Simulation: a scene and θ = (α, γ) in, sensor forces and their θ-derivatives out.
//!
//! Integrates the chain of [`crate::model`] with the DOPRI5 integrator of
//! [`crate::integrator`], optionally with the forward sensitivity equations, and samples the
//! sensors of [`crate::sensors`] at the requested times by dense output. It skips what a scene
//! does not need: beads ahead of the wave (at rest, activated when the force they would feel
//! exceeds `front_force_rel` of the force scale), beads behind it in free flight (both contacts
//! open and separating; frozen exactly and woken when a neighbour comes back), sensitivity work
//! when none is asked for, and everything after the last requested time.

use crate::integrator::{
    DenseStep, Integrator, IntegratorError, IntegratorSettings, IntegratorStats, Method, OdeSystem,
};
use crate::model::{Chain, Params, ParamsError};
use crate::scene::{Scene, SceneError};
use crate::sensors::{SensorRecorder, SensorSet};
use nalgebra::DMatrix;
use std::ops::Range;

/// Settings of a simulation; see each field for its default.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimSettings {
    /// Relative tolerance of the integrator's local error test (default 3e-9: traces within
    /// 1e-6 of the peak force of a 1e-13 reference on the paper's scenes; see the README's
    /// work-precision table).
    pub rtol: f64,
    /// Include the sensitivities in the error test (default false: the step sequence is the
    /// state's, and sensitivities ride along).
    pub sensitivities_in_error_control: bool,
    /// Skip beads at rest ahead of the wave and beads in free flight behind it (default true).
    pub skip_inactive: bool,
    /// A bead ahead of the wave joins the integration when the contact force it would feel
    /// exceeds this fraction of the scene's force scale (default 1e-12).
    pub front_force_rel: f64,
    /// A bead behind the wave is frozen (moved at constant velocity, not integrated) when it is
    /// not approaching either neighbour and its contact and damping forces are below this
    /// fraction of the scene's force scale (default 1e-9); woken when a neighbour presses on it
    /// with 100× that. 0 freezes only beads in exact free flight.
    pub quiet_force_rel: f64,
    /// Largest number of attempted steps (default 5 000 000).
    pub max_steps: usize,
    /// Runge–Kutta pair (default DOPRI5).
    pub method: Method,
}

impl Default for SimSettings {
    fn default() -> Self {
        SimSettings {
            rtol: 3e-9,
            sensitivities_in_error_control: false,
            skip_inactive: true,
            front_force_rel: 1e-12,
            quiet_force_rel: 1e-9,
            max_steps: 5_000_000,
            method: Method::default(),
        }
    }
}

/// What to record.
#[derive(Debug, Clone, PartialEq)]
pub struct Request {
    /// Sensor beads (1..=N), in output column order.
    pub sensors: Vec<usize>,
    /// Sample times (µs after the striker's first contact), strictly increasing. Times ≤ 0
    /// read 0 N (the chain is at rest before impact).
    pub times_us: Vec<f64>,
    /// Also compute ∂F/∂α and ∂F/∂γ.
    pub sensitivities: bool,
    /// Contacts (1..=N, and N+1 for the wall) whose force `k δ^{3/2}` to record as well
    /// (default: none).
    pub contacts: Vec<usize>,
}

impl Request {
    /// Samples every `step_us` from 0 to `until_us` (inclusive where it falls on the grid).
    pub fn grid(sensors: Vec<usize>, until_us: f64, step_us: f64, sensitivities: bool) -> Self {
        let n = (until_us / step_us + 1e-9).floor() as usize;
        Request {
            sensors,
            // Rounded to 1e-9 µs so that 0.2-µs grids print as 0.6, not 0.6000000000000001.
            times_us: (0..=n)
                .map(|i| (i as f64 * step_us * 1e9).round() / 1e9)
                .collect(),
            sensitivities,
            contacts: Vec::new(),
        }
    }
}

/// Counters of one simulation.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct SimStats {
    pub accepted: usize,
    pub rejected: usize,
    /// Steps redone because a skipped bead had to join.
    pub vetoed: usize,
    pub rhs_evals: usize,
    /// Bead evaluations summed over right-hand-side calls (the work measure of skipping).
    pub bead_evals: usize,
    pub window_changes: usize,
}

impl From<IntegratorStats> for SimStats {
    fn from(s: IntegratorStats) -> Self {
        SimStats {
            accepted: s.accepted,
            rejected: s.rejected,
            vetoed: s.vetoed,
            rhs_evals: s.rhs_evals,
            bead_evals: s.block_evals,
            window_changes: s.window_changes,
        }
    }
}

/// Sensor forces (N) at the requested times, and their parameter derivatives.
#[derive(Debug, Clone)]
pub struct Simulation {
    pub times_us: Vec<f64>,
    pub sensors: Vec<usize>,
    /// Force, times × sensors (N).
    pub force: DMatrix<f64>,
    /// ∂F/∂α (N), times × sensors, when asked for.
    pub dforce_dalpha: Option<DMatrix<f64>>,
    /// ∂F/∂γ (N per unit γ), times × sensors, when asked for.
    pub dforce_dgamma: Option<DMatrix<f64>>,
    /// Requested contact forces (N), times × contacts.
    pub contact_force: DMatrix<f64>,
    /// The state at the last requested time, `(y_i, v_i)` for beads 0..=N (mm, mm/ms).
    pub final_state: Vec<f64>,
    pub stats: SimStats,
}

impl Simulation {
    /// Max |F − F_ref| over the record divided by the reference's peak force: the accuracy
    /// measure of the work-precision table. Both must record the same times and sensors.
    pub fn relative_error(&self, reference: &Simulation) -> f64 {
        (&self.force - &reference.force).abs().max() / reference.force.max()
    }

    /// Column of sensor bead `bead`, if recorded.
    pub fn column(&self, bead: usize) -> Option<Vec<f64>> {
        let j = self.sensors.iter().position(|&b| b == bead)?;
        Some(self.force.column(j).iter().copied().collect())
    }
}

/// Why a simulation failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error(transparent)]
    Params(#[from] ParamsError),
    #[error("sensor bead {bead} is outside the chain (expected 1..={n})")]
    SensorOutOfRange { bead: usize, n: usize },
    #[error("contact {contact} is outside the chain (expected 1..={max})")]
    ContactOutOfRange { contact: usize, max: usize },
    #[error("sample time {value} µs at index {index} is {problem}")]
    BadTime {
        index: usize,
        value: f64,
        problem: &'static str,
    },
    #[error("invalid settings: {0}")]
    Settings(String),
    #[error("integration failed at t = {t_us:.4} µs near bead {bead}: {source}")]
    Integration {
        t_us: f64,
        bead: usize,
        #[source]
        source: IntegratorError,
    },
}

impl SimSettings {
    /// The reference accuracy of the tests and benchmarks: rtol 1e-13, otherwise default.
    pub fn reference() -> Self {
        SimSettings {
            rtol: 1e-13,
            ..Default::default()
        }
    }

    pub fn validate(&self) -> Result<(), SimError> {
        if !(self.rtol.is_finite() && self.rtol > 0.0 && self.rtol < 1.0) {
            return Err(SimError::Settings(format!(
                "rtol = {} (expected 0 < rtol < 1)",
                self.rtol
            )));
        }
        if !(self.front_force_rel.is_finite()
            && self.front_force_rel > 0.0
            && self.front_force_rel < 1.0)
        {
            return Err(SimError::Settings(format!(
                "front_force_rel = {} (expected in (0, 1))",
                self.front_force_rel
            )));
        }
        if !(self.quiet_force_rel.is_finite() && (0.0..1.0).contains(&self.quiet_force_rel)) {
            return Err(SimError::Settings(format!(
                "quiet_force_rel = {} (expected in [0, 1))",
                self.quiet_force_rel
            )));
        }
        Ok(())
    }
}

/// A scene ready to simulate repeatedly (the fit's inner loop): its coefficients and buffers
/// are kept between runs.
pub struct Simulator {
    pub chain: Chain,
    pub settings: SimSettings,
    integrator: Integrator,
}

impl Simulator {
    pub fn new(scene: &Scene, settings: SimSettings) -> Result<Self, SimError> {
        settings.validate()?;
        Ok(Simulator {
            chain: Chain::new(scene)?,
            settings,
            integrator: Integrator::new(IntegratorSettings::default()),
        })
    }

    /// Checks a request against the chain.
    pub fn check_request(&self, req: &Request) -> Result<(), SimError> {
        for &b in &req.sensors {
            if b < 1 || b > self.chain.n {
                return Err(SimError::SensorOutOfRange {
                    bead: b,
                    n: self.chain.n,
                });
            }
        }
        let max = self.chain.n + usize::from(self.chain.wall);
        if let Some(&c) = req.contacts.iter().find(|&&c| c < 1 || c > max) {
            return Err(SimError::ContactOutOfRange { contact: c, max });
        }
        for (i, &t) in req.times_us.iter().enumerate() {
            if !t.is_finite() {
                return Err(SimError::BadTime {
                    index: i,
                    value: t,
                    problem: "not finite",
                });
            }
            if i > 0 && t <= req.times_us[i - 1] {
                return Err(SimError::BadTime {
                    index: i,
                    value: t,
                    problem: "not after the previous sample (times must increase strictly)",
                });
            }
        }
        Ok(())
    }

    /// Simulates with parameters `p`, recording what `req` asks for.
    pub fn run(&mut self, p: Params, req: &Request) -> Result<Simulation, SimError> {
        p.validate()?;
        self.check_request(req)?;
        if req.sensitivities {
            self.run_impl::<true>(p, req)
        } else {
            self.run_impl::<false>(p, req)
        }
    }

    fn run_impl<const SENS: bool>(
        &mut self,
        p: Params,
        req: &Request,
    ) -> Result<Simulation, SimError> {
        let chain = &self.chain;
        let s = self.settings;
        let bs = if SENS { 6 } else { 2 };
        let d_scale = chain.delta_scale();
        let v_scale = chain.v_imp;
        let sens_scale = if SENS && s.sensitivities_in_error_control {
            1.0
        } else {
            f64::INFINITY
        };
        let scales = [
            d_scale,
            v_scale,
            d_scale * sens_scale,
            v_scale * sens_scale,
            d_scale * sens_scale,
            v_scale * sens_scale,
        ];
        let set = SensorSet::new(chain, &req.sensors);
        let mut sys = ChainSystem::<SENS> {
            chain,
            p,
            t_frozen: vec![0.0; chain.n_bodies()],
            veto_left: false,
            veto_right: false,
            delta_act: d_scale * s.front_force_rel.powf(2.0 / 3.0),
            delta_veto: d_scale * (100.0 * s.front_force_rel).powf(2.0 / 3.0),
            delta_quiet: d_scale * s.quiet_force_rel.powf(2.0 / 3.0),
            delta_quiet_veto: d_scale * (100.0 * s.quiet_force_rel).powf(2.0 / 3.0),
            accel_quiet: s.quiet_force_rel * chain.force_scale(),
            t_end: req.times_us.last().copied().unwrap_or(0.0) * 1e-3,
            scales,
            skip: s.skip_inactive,
            win: 0..0,
            rec: SensorRecorder::new(set, &req.contacts, &req.times_us, SENS),
            jumps: Vec::new(),
        };
        let t_end_ms = req.times_us.last().copied().unwrap_or(0.0) * 1e-3;
        let win = if s.skip_inactive {
            0..2
        } else {
            0..chain.n_bodies()
        };
        sys.win = win.clone();
        let mut z = chain.initial_state(bs);
        self.integrator.settings = IntegratorSettings {
            method: s.method,
            rtol: s.rtol,
            max_steps: s.max_steps,
            ..Default::default()
        };
        let stats = if t_end_ms > 0.0 {
            self.integrator
                .integrate(&mut sys, 0.0, t_end_ms, &mut z, win, |_| {})
                .map_err(|e| {
                    let (t, comp) = match &e {
                        IntegratorError::StepTooSmall { t, component, .. } => (*t, *component),
                        IntegratorError::NonFinite { t, component } => (*t, *component),
                        IntegratorError::MaxSteps { t, .. } => (*t, 0),
                        IntegratorError::Settings(_) => (0.0, 0),
                    };
                    SimError::Integration {
                        t_us: t * 1e3,
                        bead: comp / bs,
                        source: e,
                    }
                })?
        } else {
            IntegratorStats::default()
        };
        // Bring frozen beads up to the final time.
        let (lo, t_frozen) = (sys.win.start, std::mem::take(&mut sys.t_frozen));
        let (force, da, dg, cf) = sys.rec.finish();
        let mut final_state = Vec::with_capacity(2 * chain.n_bodies());
        for i in 0..chain.n_bodies() {
            let (y, v) = (z[bs * i], z[bs * i + 1]);
            let y = if i < lo && s.skip_inactive && t_end_ms > 0.0 {
                y + v * (t_end_ms - t_frozen[i])
            } else {
                y
            };
            final_state.push(y);
            final_state.push(v);
        }
        Ok(Simulation {
            times_us: req.times_us.clone(),
            sensors: req.sensors.clone(),
            force,
            dforce_dalpha: da,
            dforce_dgamma: dg,
            contact_force: cf,
            final_state,
            stats: stats.into(),
        })
    }
}

/// One-call simulation.
pub fn simulate(
    scene: &Scene,
    p: Params,
    req: &Request,
    settings: SimSettings,
) -> Result<Simulation, SimError> {
    Simulator::new(scene, settings)?.run(p, req)
}

/// The chain as an [`OdeSystem`] over a moving window of beads.
struct ChainSystem<'a, const SENS: bool> {
    chain: &'a Chain,
    p: Params,
    /// For frozen beads (below the window): the time their block was last valid.
    t_frozen: Vec<f64>,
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
    scales: [f64; 6],
    skip: bool,
    win: Range<usize>,
    rec: SensorRecorder,
    /// Sensitivity jumps found in the last step: (bead, Δ∂v/∂α, Δ∂v/∂γ, time of the switch).
    jumps: Vec<(usize, f64, f64, f64)>,
}

impl<const SENS: bool> ChainSystem<'_, SENS> {
    const BS: usize = if SENS { 6 } else { 2 };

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
        if SENS {
            z[b + 2] += z[b + 3] * dt;
            z[b + 4] += z[b + 5] * dt;
        }
    }
}

impl<const SENS: bool> ChainSystem<'_, SENS> {
    /// Contacts that opened or closed during the step: locates each switch time τ on the dense
    /// output and records the jump of the velocity sensitivities of the two beads whose damping
    /// term switches, `Δs = (f⁻ - f⁺) dτ/dθ` with `dτ/dθ = -(∂δ/∂θ) / δ̇`.
    fn find_switches(&mut self, step: &DenseStep) {
        let (lo, hi) = (self.win.start, self.win.end - 1);
        let n = self.chain.n;
        let bs = Self::BS;
        let last_contact = if hi == n && self.chain.wall {
            n + 1
        } else {
            hi
        };
        let tf = &self.t_frozen;
        let comp = |i: usize, off: usize, t: f64| -> f64 {
            if i < lo {
                let b = bs * i;
                let x = step.start()[b + off];
                if off.is_multiple_of(2) {
                    x + step.start()[b + off + 1] * (t - tf[i])
                } else {
                    x
                }
            } else if i > hi {
                0.0
            } else {
                step.eval(bs * i + off, t)
            }
        };
        let delta = |c: usize, t: f64| -> f64 {
            if c == n + 1 {
                comp(n, 0, t)
            } else {
                comp(c - 1, 0, t) - comp(c, 0, t)
            }
        };
        let rate = |c: usize, t: f64| -> f64 {
            if c == n + 1 {
                comp(n, 1, t)
            } else {
                comp(c - 1, 1, t) - comp(c, 1, t)
            }
        };
        for c in lo + 1..=last_contact {
            // Signs from the exact end points (the dense output at s = 1 can differ by rounding).
            let ends = |zz: &[f64]| {
                if c == n + 1 {
                    zz[bs * n]
                } else {
                    zz[bs * (c - 1)] - zz[bs * c]
                }
            };
            let (d0, d1) = (ends(step.start()), ends(step.end()));
            if (d0 > 0.0) == (d1 > 0.0) {
                continue;
            }
            let (mut a, mut b) = (step.t0, step.t1());
            for _ in 0..60 {
                let m = 0.5 * (a + b);
                if (delta(c, m) > 0.0) == (d0 > 0.0) {
                    a = m;
                } else {
                    b = m;
                }
            }
            let tau = 0.5 * (a + b);
            let r = rate(c, tau);
            if r == 0.0 {
                continue;
            }
            let sd = |off: usize| {
                if c == n + 1 {
                    comp(n, off, tau)
                } else {
                    comp(c - 1, off, tau) - comp(c, off, tau)
                }
            };
            let (dtau_a, dtau_g) = (-sd(2) / r, -sd(4) / r);
            let rate_k = |k: usize, closed_c: bool| -> f64 {
                if k == 0 || k > last_contact.max(c) {
                    return 0.0;
                }
                let closed = if k == c {
                    closed_c
                } else {
                    delta(k, tau) > 0.0
                };
                if closed {
                    rate(k, tau)
                } else {
                    0.0
                }
            };
            let closing = d1 > 0.0;
            for bead in [c - 1, c] {
                if bead > n || bead < lo {
                    continue;
                }
                let l = |closed_c: bool| rate_k(bead, closed_c) - rate_k(bead + 1, closed_c);
                let before = crate::model::damping(&self.p, l(!closing)).d;
                let after = crate::model::damping(&self.p, l(closing)).d;
                let df = before - after;
                self.jumps.push((bead, df * dtau_a, df * dtau_g, tau));
            }
        }
    }
}

impl<const SENS: bool> OdeSystem for ChainSystem<'_, SENS> {
    fn block_len(&self) -> usize {
        Self::BS
    }
    fn n_blocks(&self) -> usize {
        self.chain.n_bodies()
    }
    #[inline]
    fn rhs(&mut self, t: f64, z: &[f64], win: Range<usize>, dz: &mut [f64]) -> bool {
        let (lo, hi) = (win.start, win.end - 1);
        let bs = Self::BS;
        let mut ok = true;
        if self.skip {
            if lo > 0 && self.frozen_y(z, lo - 1, t) - z[bs * lo] > self.delta_quiet_veto {
                self.veto_left = true;
                ok = false;
            }
            if hi < self.chain.n && z[bs * hi] > self.delta_veto {
                self.veto_right = true;
                ok = false;
            }
        }
        self.chain.eval_window::<SENS>(&self.p, z, lo, hi, dz);
        ok
    }
    fn error_scales(&self) -> &[f64] {
        &self.scales[..Self::BS]
    }
    fn wants_dense(&self, t1: f64) -> bool {
        self.rec.next_time_ms().is_some_and(|t| t <= t1)
    }
    fn apply_jumps(&mut self, t: f64, z: &mut [f64]) -> bool {
        if self.jumps.is_empty() {
            return false;
        }
        let bs = Self::BS;
        for &(i, dva, dvg, tau) in &self.jumps {
            let b = bs * i;
            z[b + 3] += dva;
            z[b + 2] += dva * (t - tau);
            z[b + 5] += dvg;
            z[b + 4] += dvg * (t - tau);
        }
        self.jumps.clear();
        true
    }
    fn observe(&mut self, step: &DenseStep) {
        if SENS {
            self.find_switches(step);
        }
        let (lo, hi) = (self.win.start, self.win.end - 1);
        let t_frozen = &self.t_frozen;
        let bs = Self::BS;
        // Component `off` (0: y, 2: ∂y/∂α, 4: ∂y/∂γ) of bead i at time t.
        let value = |i: usize, off: usize, t: f64| -> f64 {
            if i < lo {
                let b = bs * i;
                step.start()[b + off] + step.start()[b + off + 1] * (t - t_frozen[i])
            } else if i > hi {
                0.0
            } else {
                step.eval(bs * i + off, t)
            }
        };
        self.rec.record_step(step.t1(), &value);
    }
    fn adapt_window(&mut self, t: f64, z: &mut [f64], win: Range<usize>) -> Range<usize> {
        if !self.skip {
            return win;
        }
        let bs = Self::BS;
        let n = self.chain.n;
        let (mut lo, mut hi) = (win.start, win.end - 1);
        while hi < n && z[bs * hi] > self.delta_act {
            hi += 1;
        }
        // Freeze beads at the back that are quiet (contacts open, or compressed below
        // `delta_quiet`, and negligible damping) and not approaching either neighbour.
        while lo + 1 < hi {
            let (y, v) = (z[bs * lo], z[bs * lo + 1]);
            let (d_left, v_left) = if lo == 0 {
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
                break;
            }
            let rate = |d: f64, r: f64| if d > 0.0 { r } else { 0.0 };
            let l = rate(d_left, v_left - v) - rate(d_right, v - v_right);
            let damp = crate::model::damping_value(&self.p, l).abs() * self.chain.mass[lo];
            if damp > self.accel_quiet {
                break;
            }
            self.t_frozen[lo] = t;
            lo += 1;
        }
        self.win = lo..hi + 1;
        self.win.clone()
    }
    fn widen_window(&mut self, t: f64, z: &mut [f64], win: Range<usize>) -> Range<usize> {
        let (mut lo, mut hi) = (win.start, win.end - 1);
        if self.veto_left && lo > 0 {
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

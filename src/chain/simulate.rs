//! Simulation: a scene and a dissipation law with its θ in, sensor forces and their
//! θ-derivatives out (the model document, `docs/model.md`; the laws in "Dissipation laws"), and
//! on request the derivative with respect to the impact velocity (§8): an initial condition,
//! carried by the same forward-sensitivity integration. [`Simulator::run`] dispatches on the
//! law once: the chain, its sensitivities and switches are monomorphised per law.
//!
//! Integrates the chain of [`super::model`] with the integrator of [`crate::ode`] (DOPRI5 by
//! default), optionally with the forward sensitivity equations, and samples the sensors of
//! [`super::sensors`] at the requested times by dense output. It skips what a scene does not
//! need (`chain::system`): beads ahead of the wave, beads behind it in free flight,
//! sensitivity work when none is asked for, and everything after the last requested time.
//!
//! What to record ([`Request`]), how to run ([`SimSettings`]) and why a run failed
//! ([`SimError`]) are defined below the chain system, in `chain::request`, `chain::settings`
//! and `chain::error`, and re-exported here.

pub use super::error::SimError;
use super::law::with_law;
use super::model::{
    block_len, Chain, Dissipation, Law, LawParam, Params, MAX_SENS, N_SENS, VELOCITY,
};
pub use super::request::Request;
use super::scene::{Scene, SceneError};
pub use super::settings::{SimSettings, STIFF_FRONT_FORCE_REL, STIFF_RTOL_PER_RTOL};
use super::system::ChainSystem;
use crate::limits;
use crate::ode::{Integrator, IntegratorError, IntegratorSettings, IntegratorStats, Rosenbrock};
use crate::signal::highpass;
use nalgebra::DMatrix;

/// Counters of one simulation.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct SimStats {
    /// Accepted steps.
    pub accepted: usize,
    /// Steps rejected by the error test (or with a non-finite error).
    pub rejected: usize,
    /// Steps redone because a skipped bead had to join.
    pub vetoed: usize,
    /// Right-hand-side evaluations.
    pub rhs_evals: usize,
    /// Bead evaluations summed over right-hand-side calls (the work measure of skipping).
    pub bead_evals: usize,
    /// Accepted steps after which the integrated window of beads moved or the sensitivities
    /// jumped at a contact switch.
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
    /// The requested sample times (µs after the striker's first contact), one per row.
    pub times_us: Vec<f64>,
    /// The requested sensor beads, one per column.
    pub sensors: Vec<usize>,
    /// The dissipation law simulated.
    pub law: Law,
    /// Force, times × sensors (N): the elastic Hertz force for every law.
    pub force: DMatrix<f64>,
    /// ∂F/∂θ_q, times × sensors, for each of the law's parameters in slot order
    /// ([`Law::params`]; ∂F/∂τ per µs for Kuwabara–Kono), when sensitivities are asked for
    /// (empty otherwise); [`Simulation::dforce_d`] picks one.
    pub dforce_dtheta: Vec<DMatrix<f64>>,
    /// ∂F/∂v_imp (N per m/s), times × sensors, when asked for (`sensitivities` and
    /// `velocity_sensitivity`).
    pub dforce_dvelocity: Option<DMatrix<f64>>,
    /// Requested contact forces (N), times × contacts.
    pub contact_force: DMatrix<f64>,
    /// The state at the last requested time, `(y_i, v_i)` for beads 0..=N (mm, mm/ms).
    pub final_state: Vec<f64>,
    /// The integration's counters.
    pub stats: SimStats,
}

impl Simulation {
    /// Max |F − F_ref| over the record divided by the reference's peak force: the accuracy
    /// measure of the work-precision table. Both must record the same times and sensors.
    pub fn relative_error(&self, reference: &Simulation) -> f64 {
        (&self.force - &reference.force).abs().max() / reference.force.max()
    }

    /// ∂F/∂θ for the law's parameter `param`, times × sensors, if the law has it and the
    /// sensitivities were recorded.
    pub fn dforce_d(&self, param: LawParam) -> Option<&DMatrix<f64>> {
        self.dforce_dtheta.get(self.law.slot(param)?)
    }

    /// [`Simulation::dforce_d`] of the parameter named `name` (`alpha`, `gamma`, `tau_us`).
    pub fn dforce_dparam(&self, name: &str) -> Option<&DMatrix<f64>> {
        self.dforce_d(LawParam::of_name(name)?)
    }

    /// Column of sensor bead `bead`, if recorded.
    pub fn column(&self, bead: usize) -> Option<Vec<f64>> {
        let j = self.sensors.iter().position(|&b| b == bead)?;
        Some(self.force.column(j).iter().copied().collect())
    }
}

/// A scene ready to simulate repeatedly (the fit's inner loop): its coefficients and buffers
/// are kept between runs.
pub struct Simulator {
    /// The scene's coefficients (its impact velocity set by
    /// [`Simulator::set_impact_velocity`]).
    pub chain: Chain,
    /// How every run integrates.
    pub settings: SimSettings,
    integrator: Integrator,
    rosenbrock: Rosenbrock,
}

impl Simulator {
    /// The simulator of `scene`, after checking the scene and `settings`.
    pub fn new(scene: &Scene, settings: SimSettings) -> Result<Self, SimError> {
        settings.validate()?;
        Ok(Simulator {
            chain: Chain::new(scene)?,
            settings,
            integrator: Integrator::new(IntegratorSettings::default()),
            rosenbrock: Rosenbrock::new(IntegratorSettings::default()),
        })
    }

    /// Checks a request against the chain and the [`limits`]: the values it
    /// asks for (samples × (sensors × (1 + sensitivities) + contacts)) at most
    /// [`limits::MAX_VALUES`].
    pub fn check_request(&self, req: &Request) -> Result<(), SimError> {
        let columns = req.sensors.len() * (1 + req.n_sensitivities()) + req.contacts.len();
        limits::check_values(
            format!(
                "a request of {} sample times at {} sensors",
                req.times_us.len(),
                req.sensors.len()
            ),
            req.times_us.len() as f64,
            columns,
        )?;
        for &b in &req.sensors {
            if b < 1 || b > self.chain.n {
                return Err(SimError::SensorOutOfRange {
                    bead: b,
                    n: self.chain.n,
                });
            }
        }
        let max = self.chain.contacts().last();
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

    /// The impact velocity simulated (m/s): the scene's, or the last
    /// [`Simulator::set_impact_velocity`].
    pub fn impact_velocity(&self) -> f64 {
        self.chain.v_imp
    }

    /// Simulates at impact velocity `v_m_s` (m/s, = mm/ms) from now on, without rebuilding the
    /// chain. A velocity that is not finite and > 0 is refused (the current one is kept).
    pub fn set_impact_velocity(&mut self, v_m_s: f64) -> Result<(), SimError> {
        if !(v_m_s.is_finite() && v_m_s > 0.0) {
            return Err(SimError::Scene(SceneError::BadVelocity(v_m_s)));
        }
        self.chain.v_imp = v_m_s;
        Ok(())
    }

    /// Simulates with parameters `p`, recording what `req` asks for.
    pub fn run(&mut self, p: Params, req: &Request) -> Result<Simulation, SimError> {
        p.validate()?;
        self.check_request(req)?;
        // The one dispatch on the law: everything below is monomorphised for it.
        let stiff = self.settings.is_stiff(&p);
        with_law!(p, |law| self.run_law(law, req, stiff))
    }

    fn run_law<D: Dissipation>(
        &mut self,
        law: D,
        req: &Request,
        stiff: bool,
    ) -> Result<Simulation, SimError> {
        // One monomorphisation per parameter count keeps the forward and θ paths as fast as
        // without the velocity.
        match req.n_sensitivities() {
            0 => self.run_impl::<0, D>(law, req, stiff),
            N_SENS => self.run_impl::<N_SENS, D>(law, req, stiff),
            _ => self.run_impl::<MAX_SENS, D>(law, req, stiff),
        }
    }

    fn run_impl<const NS: usize, D: Dissipation>(
        &mut self,
        law: D,
        req: &Request,
        stiff: bool,
    ) -> Result<Simulation, SimError> {
        let chain = &self.chain;
        let mut settings = self.settings;
        if stiff {
            // With α < 1 the damping of a barely closed contact, `|δ̇|^α`, is not small next to
            // its Hertz force: beads join as soon as they are touched (STIFF_FRONT_FORCE_REL)
            // and freeze only in exact free flight (`docs/model.md`, "Stiff regime").
            settings.quiet_force_rel = 0.0;
            settings.front_force_rel = settings.front_force_rel.min(STIFF_FRONT_FORCE_REL);
        }
        let bs = block_len(NS);
        let t_end_ms = req.times_us.last().copied().unwrap_or(0.0) * 1e-3;
        let win = if settings.skip_inactive && ChainSystem::<NS, D>::can_skip(chain) {
            0..2
        } else {
            0..chain.n_bodies()
        };
        let mut sys = ChainSystem::<NS, D>::new(chain, law, &settings, req, win.clone());
        let mut z = chain.initial_state(bs);
        self.integrator.settings = IntegratorSettings {
            method: settings.method,
            rtol: settings.rtol,
            max_steps: settings.max_steps,
            ..Default::default()
        };
        let stats = if t_end_ms > 0.0 && stiff {
            self.rosenbrock.settings = IntegratorSettings {
                rtol: settings.stiff_rtol(),
                max_steps: settings.max_steps,
                ..Default::default()
            };
            self.rosenbrock
                .integrate(&mut sys, 0.0, t_end_ms, &mut z, win, |_| {})
                .map_err(|e| integration_error(e, bs))?
        } else if t_end_ms > 0.0 {
            self.integrator
                .integrate(&mut sys, 0.0, t_end_ms, &mut z, win, |_| {})
                .map_err(|e| integration_error(e, bs))?
        } else {
            IntegratorStats::default()
        };
        // Bring frozen beads up to the final time.
        let (lo, t_frozen) = (sys.win.start, std::mem::take(&mut sys.t_frozen));
        let recording = sys.rec.finish();
        let mut final_state = Vec::with_capacity(2 * chain.n_bodies());
        for i in 0..chain.n_bodies() {
            let (y, v) = (z[bs * i], z[bs * i + 1]);
            let y = if i < lo && settings.skip_inactive && t_end_ms > 0.0 {
                y + v * (t_end_ms - t_frozen[i])
            } else {
                y
            };
            final_state.push(y);
            final_state.push(v);
        }
        // Slots 0..n_params are the law's θ, slot VELOCITY the impact velocity.
        let mut dforce_dtheta = recording.dforce.unwrap_or_default();
        let dforce_dvelocity = if NS > VELOCITY {
            Some(dforce_dtheta.remove(VELOCITY))
        } else {
            None
        };
        dforce_dtheta.truncate(D::LAW.n_params());
        Ok(Simulation {
            times_us: req.times_us.clone(),
            sensors: req.sensors.clone(),
            law: D::LAW,
            force: recording.force,
            dforce_dtheta,
            dforce_dvelocity,
            contact_force: recording.contact_force,
            final_state,
            stats: stats.into(),
        })
    }
}

impl Simulator {
    /// Simulates `req` as read through a sensor's first-order RC high-pass of time constant
    /// `tau_us` (`τ y′ + y = τ F′`, y = 0 before impact; `docs/model.md`, §8): the force and
    /// every sensitivity column are filtered (the filter is linear) by
    /// [`crate::signal::highpass::filter_in_place`], exact for a force linear between nodes,
    /// from t = 0. The nodes are the request's times ≥ 0, preceded, when the first of them is
    /// after 0, by a grid from 0 at the request's first interval. Samples before 0 read 0;
    /// contact forces are not filtered (they are not sensor readings).
    pub fn run_through_rc(
        &mut self,
        p: Params,
        req: &Request,
        tau_us: f64,
    ) -> Result<Simulation, SimError> {
        if !(tau_us.is_finite() && tau_us > 0.0) {
            return Err(SimError::Settings(format!(
                "RC time constant {tau_us} µs (expected a finite time constant > 0 µs)"
            )));
        }
        self.check_request(req)?;
        let times = &req.times_us;
        let first = times.iter().position(|&t| t >= 0.0).unwrap_or(times.len());
        let lead: Vec<f64> = match times.get(first) {
            Some(&t0) if t0 > 0.0 => {
                let step = times.get(first + 1).map_or(t0, |t1| (t1 - t0).min(t0));
                // The lead grid from 0 is part of the request: bounded before it is built.
                let columns = req.sensors.len() * (1 + req.n_sensitivities()) + req.contacts.len();
                limits::check_values(
                    format!("an RC filter from 0 to the first sample at {t0} µs every {step} µs"),
                    (t0 / step).ceil() + times.len() as f64,
                    columns,
                )?;
                (0..)
                    .map(|i| i as f64 * step)
                    .take_while(|&t| t < t0)
                    .collect()
            }
            _ => Vec::new(),
        };
        let nodes: Vec<f64> = lead.iter().chain(&times[first..]).copied().collect();
        let run = self.run(
            p,
            &Request {
                times_us: nodes.clone(),
                ..req.clone()
            },
        )?;
        // Node row k is output row k + shift (rows before `first` read 0).
        let (skip, n_out) = (lead.len(), times.len());
        let filtered = |m: &DMatrix<f64>| -> DMatrix<f64> {
            let mut out = DMatrix::zeros(n_out, m.ncols());
            for j in 0..m.ncols() {
                let mut f: Vec<f64> = m.column(j).iter().copied().collect();
                highpass::filter_in_place(&nodes, tau_us, &mut f);
                for (k, y) in f.iter().enumerate().skip(skip) {
                    out[(first + k - skip, j)] = *y;
                }
            }
            out
        };
        let dforce_dtheta: Vec<_> = run.dforce_dtheta.iter().map(filtered).collect();
        let mut contact_force = DMatrix::zeros(n_out, run.contact_force.ncols());
        for k in skip..nodes.len() {
            contact_force.set_row(first + k - skip, &run.contact_force.row(k));
        }
        Ok(Simulation {
            times_us: times.clone(),
            sensors: run.sensors.clone(),
            law: run.law,
            force: filtered(&run.force),
            dforce_dtheta,
            dforce_dvelocity: run.dforce_dvelocity.as_ref().map(filtered),
            contact_force,
            final_state: run.final_state,
            stats: run.stats,
        })
    }
}

/// The integrator's failure, with its time in µs and the bead of the failing component
/// (blocks of `bs`).
fn integration_error(e: IntegratorError, bs: usize) -> SimError {
    let (t, component) = match &e {
        IntegratorError::StepTooSmall { t, component, .. } => (*t, *component),
        IntegratorError::NonFinite { t, component } => (*t, *component),
        IntegratorError::MaxSteps { t, .. } => (*t, 0),
        IntegratorError::Settings(_) => (0.0, 0),
    };
    SimError::Integration {
        t_us: t * 1e3,
        bead: component / bs,
        source: e,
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

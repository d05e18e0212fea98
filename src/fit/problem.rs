//! The least-squares problem the optimisers see: θ = (α, γ) in, residuals and Jacobian out,
//! through argmin's `Operator`, `Jacobian`, `CostFunction` and `Gradient` traits.
//!
//! With trigger offsets ([`FitProblem::with_trigger`]) θ = (α, γ, t₀_1, …, t₀_E), one offset per
//! member (µs): member e is simulated at its recorded times shifted by t₀_e
//! ([`Target::request_at`]) and its residuals' t₀ column is the time derivative of the
//! interpolated simulation ([`Target::evaluate_with`]); it is zero in the other members' rows.
//!
//! One problem holds one or more *members* (an experiment's [`Target`] and something that
//! simulates its scene): one for a per-experiment fit, all experiments of a material for a
//! pooled fit (their residuals are stacked, their simulations run in parallel). Every
//! evaluation simulates with sensitivities (a Gauss–Newton trial that is accepted needs its
//! Jacobian next, so one simulation serves both) and is cached, so that `apply`, `jacobian`,
//! `cost` and `gradient` at the same θ cost one simulation per member.
//!
//! Where α < 1 the sensitivities do not exist (MODEL.md: `|L|^α` has an unbounded derivative
//! at L = 0) and the Jacobian is a forward difference of three forward simulations instead.
//!
//! A simulation that fails is reported as a [`SimulationFailed`] error, never as NaN; the
//! solvers reject such trial points and shorten the step.

use crate::model::Params;
use crate::objective::{Evaluation, Target};
use crate::simulate::{Request, SimError, Simulation, Simulator};
use argmin::core::{CostFunction, Error, Gradient, Jacobian, Operator};
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use std::cell::{Cell, RefCell};
use std::rc::Rc;
use std::sync::Mutex;

/// Below this α the damping `|L|^α` is not Lipschitz at L = 0 and the forward sensitivities do
/// not exist (they grow without bound); the Jacobian is then taken by forward differences.
pub const FD_BELOW_ALPHA: f64 = 1.0;
/// Forward-difference step in α.
pub const FD_STEP_ALPHA: f64 = 1e-2;
/// Forward-difference step in γ, relative to |γ|.
pub const FD_STEP_GAMMA_REL: f64 = 1e-2;

/// Something that simulates a scene at θ: the [`Simulator`], or a stand-in in tests.
pub trait Evaluator: Send {
    /// Simulates at `p`, recording `req`, with integrator tolerance `rtol`.
    fn simulate(&mut self, p: Params, req: &Request, rtol: f64) -> Result<Simulation, SimError>;
}

impl Evaluator for Simulator {
    fn simulate(&mut self, p: Params, req: &Request, rtol: f64) -> Result<Simulation, SimError> {
        self.settings.rtol = rtol;
        self.run(p, req)
    }
}

/// A trial point where a simulation failed.
#[derive(Debug, Clone, thiserror::Error)]
#[error("simulation failed at alpha = {alpha}, gamma = {gamma} ({experiment}): {source}")]
pub struct SimulationFailed {
    pub alpha: f64,
    pub gamma: f64,
    pub experiment: String,
    #[source]
    pub source: SimError,
}

/// One experiment of a problem.
pub struct Member {
    pub target: Target,
    pub evaluator: Box<dyn Evaluator>,
}

/// Everything computed at one θ.
#[derive(Debug, Clone)]
pub struct Point {
    /// (α, γ[, t₀ per member]).
    pub x: DVector<f64>,
    pub theta: Params,
    pub rtol: f64,
    /// Per member: the simulation and its evaluation.
    pub members: Vec<(Simulation, Evaluation)>,
    pub residuals: DVector<f64>,
    pub jacobian: DMatrix<f64>,
    pub cost: f64,
}

impl Point {
    /// `∇Φ = Jᵀ r`.
    pub fn gradient(&self) -> DVector<f64> {
        self.jacobian.tr_mul(&self.residuals)
    }
}

/// Counters of a problem's work.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct Counts {
    /// Simulations run (each member at each evaluated θ counts one).
    pub simulations: usize,
    /// Of which failed.
    pub failed: usize,
    /// Forward-only simulations (start search) among `simulations`.
    pub forward: usize,
}

/// The fit problem (see the module docs).
pub struct FitProblem {
    members: Vec<Mutex<Member>>,
    rtol: Cell<f64>,
    cache: RefCell<Option<Rc<Point>>>,
    counts: Cell<Counts>,
    trigger: bool,
}

/// (α, γ) of a parameter vector.
pub fn theta_of(p: &DVector<f64>) -> Params {
    Params::new(p[0], p[1])
}

impl FitProblem {
    pub fn new(members: Vec<Member>, rtol: f64) -> Self {
        FitProblem {
            members: members.into_iter().map(Mutex::new).collect(),
            rtol: Cell::new(rtol),
            cache: RefCell::new(None),
            counts: Cell::new(Counts::default()),
            trigger: false,
        }
    }

    /// Fits a trigger offset per member too (see the module docs).
    pub fn with_trigger(mut self, on: bool) -> Self {
        self.trigger = on;
        self
    }

    /// Whether trigger offsets are parameters.
    pub fn fits_trigger(&self) -> bool {
        self.trigger
    }

    /// Number of parameters: 2, plus one per member with trigger offsets.
    pub fn n_params(&self) -> usize {
        2 + if self.trigger { self.members.len() } else { 0 }
    }

    /// The parameter vector of (α, γ) and the trigger offsets `t0` (ignored without trigger
    /// offsets; missing ones are 0).
    pub fn x_of(&self, p: Params, t0: &[f64]) -> DVector<f64> {
        let mut x = DVector::zeros(self.n_params());
        x[0] = p.alpha;
        x[1] = p.gamma;
        for i in 2..x.len() {
            x[i] = t0.get(i - 2).copied().unwrap_or(0.0);
        }
        x
    }

    /// The integrator tolerance of the next evaluations.
    pub fn rtol(&self) -> f64 {
        self.rtol.get()
    }

    pub fn set_rtol(&self, rtol: f64) {
        self.rtol.set(rtol);
    }

    pub fn counts(&self) -> Counts {
        self.counts.get()
    }

    pub fn n_members(&self) -> usize {
        self.members.len()
    }

    /// The members' targets (cloned).
    pub fn targets(&self) -> Vec<Target> {
        self.members
            .iter()
            .map(|m| m.lock().unwrap().target.clone())
            .collect()
    }

    /// Total number of residuals.
    pub fn n_residuals(&self) -> usize {
        self.members
            .iter()
            .map(|m| m.lock().unwrap().target.n_residuals())
            .sum()
    }

    fn count(&self, sims: usize, failed: usize, forward: bool) {
        let mut c = self.counts.get();
        c.simulations += sims;
        c.failed += failed;
        if forward {
            c.forward += sims;
        }
        self.counts.set(c);
    }

    /// Runs every member at x (in parallel when there are several).
    fn run_all(
        &self,
        x: &DVector<f64>,
        forward: bool,
    ) -> Result<Vec<(Simulation, Evaluation)>, SimulationFailed> {
        let rtol = self.rtol.get();
        let theta = theta_of(x);
        let trigger = self.trigger;
        let one = |(i, m): (usize, &Mutex<Member>)| {
            let mut m = m.lock().unwrap();
            let Member { target, evaluator } = &mut *m;
            let req = if trigger {
                target.request_at(x[2 + i], !forward)
            } else if forward {
                target.forward_request()
            } else {
                target.request.clone()
            };
            evaluator
                .simulate(theta, &req, rtol)
                .map(|sim| {
                    let ev = target.evaluate_with(&sim, trigger);
                    (sim, ev)
                })
                .map_err(|source| SimulationFailed {
                    alpha: theta.alpha,
                    gamma: theta.gamma,
                    experiment: target.name.clone(),
                    source,
                })
        };
        let results: Vec<_> = if self.members.len() > 1 {
            self.members.par_iter().enumerate().map(one).collect()
        } else {
            self.members.iter().enumerate().map(one).collect()
        };
        let failed = results.iter().filter(|r| r.is_err()).count();
        self.count(results.len(), failed, forward);
        let mut out = Vec::with_capacity(results.len());
        for r in results {
            out.push(r?);
        }
        // Non-finite output is a failure too (never propagated as NaN).
        if let Some(i) = out
            .iter()
            .position(|(_, ev)| ev.residuals.iter().any(|v| !v.is_finite()))
        {
            let c = self.counts.get();
            self.counts.set(Counts {
                failed: c.failed + 1,
                ..c
            });
            return Err(SimulationFailed {
                alpha: theta.alpha,
                gamma: theta.gamma,
                experiment: self.members[i].lock().unwrap().target.name.clone(),
                source: SimError::Settings("the simulation produced non-finite forces".into()),
            });
        }
        Ok(out)
    }

    /// Forward-difference Jacobians (steps `+FD_STEP_ALPHA` in α and `−FD_STEP_GAMMA_REL·|γ|`
    /// in γ, three forward simulations per member) for where the sensitivities do not exist.
    /// The trigger columns are the interpolant's time derivative as always.
    fn run_fd(&self, x: &DVector<f64>) -> Result<Vec<(Simulation, Evaluation)>, SimulationFailed> {
        let mut base = self.run_all(x, true)?;
        let ha = FD_STEP_ALPHA;
        let hg = -FD_STEP_GAMMA_REL * x[1].abs().max(1e-2);
        let mut xa = x.clone();
        xa[0] += ha;
        let mut xg = x.clone();
        xg[1] += hg;
        let pa = self.run_all(&xa, true)?;
        let pg = self.run_all(&xg, true)?;
        for (((_, ev), (_, ea)), (_, eg)) in base.iter_mut().zip(&pa).zip(&pg) {
            let n = ev.residuals.len();
            let mut j = DMatrix::zeros(n, 2);
            j.set_column(0, &((&ea.residuals - &ev.residuals) / ha));
            j.set_column(1, &((&eg.residuals - &ev.residuals) / hg));
            ev.jacobian = Some(j);
        }
        Ok(base)
    }

    /// The objective `Φ = ½‖r‖²` from forward-only simulations (no Jacobian, not cached).
    pub fn forward_cost(&self, x: &DVector<f64>) -> Result<f64, SimulationFailed> {
        let out = self.run_all(x, true)?;
        Ok(out.iter().map(|(_, ev)| ev.cost()).sum())
    }

    /// Forward-only evaluations of every member at x (no Jacobian, not cached; with trigger
    /// offsets each has its [`Evaluation::trigger_column`]).
    pub fn forward(&self, x: &DVector<f64>) -> Result<Vec<Evaluation>, SimulationFailed> {
        Ok(self
            .run_all(x, true)?
            .into_iter()
            .map(|(_, ev)| ev)
            .collect())
    }

    /// Everything at x, at the current tolerance (cached).
    pub fn point(&self, x: &DVector<f64>) -> Result<Rc<Point>, SimulationFailed> {
        assert_eq!(
            x.len(),
            self.n_params(),
            "parameter vector of the wrong length"
        );
        let rtol = self.rtol.get();
        if let Some(p) = self.cache.borrow().as_ref() {
            if p.x == *x && p.rtol == rtol {
                return Ok(p.clone());
            }
        }
        let theta = theta_of(x);
        let members = if theta.alpha < FD_BELOW_ALPHA {
            self.run_fd(x)?
        } else {
            let mut members = self.run_all(x, false)?;
            let bad = |ev: &Evaluation| {
                ev.jacobian
                    .as_ref()
                    .is_none_or(|j| j.iter().any(|v| !v.is_finite()))
            };
            if members.iter().any(|(_, ev)| bad(ev)) {
                members = self.run_fd(x)?;
            }
            members
        };
        let m: usize = members.iter().map(|(_, e)| e.residuals.len()).sum();
        let mut residuals = DVector::zeros(m);
        let mut jacobian = DMatrix::zeros(m, self.n_params());
        let mut i = 0;
        for (e, (_, ev)) in members.iter().enumerate() {
            let n = ev.residuals.len();
            residuals.rows_mut(i, n).copy_from(&ev.residuals);
            let j = ev
                .jacobian
                .as_ref()
                .expect("evaluations with sensitivities have a Jacobian");
            jacobian.view_mut((i, 0), (n, 2)).copy_from(j);
            if self.trigger {
                let jt = ev
                    .trigger_column
                    .as_ref()
                    .expect("evaluations with trigger offsets have a trigger column");
                jacobian.view_mut((i, 2 + e), (n, 1)).copy_from(jt);
            }
            i += n;
        }
        let cost = 0.5 * residuals.norm_squared();
        let p = Rc::new(Point {
            x: x.clone(),
            theta,
            rtol,
            members,
            residuals,
            jacobian,
            cost,
        });
        *self.cache.borrow_mut() = Some(p.clone());
        Ok(p)
    }
}

impl Operator for FitProblem {
    type Param = DVector<f64>;
    type Output = DVector<f64>;
    fn apply(&self, p: &Self::Param) -> Result<Self::Output, Error> {
        Ok(self.point(p)?.residuals.clone())
    }
}

impl Jacobian for FitProblem {
    type Param = DVector<f64>;
    type Jacobian = DMatrix<f64>;
    fn jacobian(&self, p: &Self::Param) -> Result<Self::Jacobian, Error> {
        Ok(self.point(p)?.jacobian.clone())
    }
}

impl CostFunction for FitProblem {
    type Param = DVector<f64>;
    type Output = f64;
    /// `Φ = ½‖r‖²` (argmin's own Gauss–Newton uses ‖r‖; ours and L-BFGS use Φ).
    fn cost(&self, p: &Self::Param) -> Result<Self::Output, Error> {
        Ok(self.point(p)?.cost)
    }
}

impl Gradient for FitProblem {
    type Param = DVector<f64>;
    type Gradient = DVector<f64>;
    fn gradient(&self, p: &Self::Param) -> Result<Self::Gradient, Error> {
        Ok(self.point(p)?.gradient())
    }
}

/// Whether an argmin error is a failed simulation (a rejected trial, not a bug).
pub fn is_simulation_failure(e: &Error) -> bool {
    e.downcast_ref::<SimulationFailed>().is_some()
}

//! The least-squares problem the optimisers see: the parameter vector of a [`ParameterLayout`]
//! in, residuals and Jacobian out ([`FitProblem::point`], at an integrator tolerance the caller
//! passes; the objective of `docs/model.md` §7).
//!
//! Each Jacobian column comes from what its parameter is ([`ParameterKind`]): the law's
//! parameters from the simulator's sensitivities (every member's rows), a trigger offset t₀_e
//! (µs) from the time derivative of member e's interpolated simulation (member e is simulated
//! at its recorded times shifted by t₀_e, [`Target::request_at`]), a sensor gain and the RC
//! constant from the reading, the impact velocity from the simulator's velocity sensitivity
//! (below), all through [`Target::evaluate_reading`]; zero in the other members' rows.
//! Parameters with a prior add one row each after the members' residuals
//! ([`ParameterLayout::prior_residuals`]).
//!
//! # Impact velocity
//! A member whose impact velocity is a parameter is simulated at that velocity
//! ([`Evaluator::set_impact_velocity`]; nothing is rebuilt) with the simulator's own velocity
//! sensitivity `∂F/∂v` ([`Request::velocity_sensitivity`]: the forward sensitivity that starts
//! from the unit vector at the striker's velocity, with the same switch jumps as α and γ;
//! `docs/model.md` §8), filtered and interpolated like the other series. On the
//! finite-difference path (α < 1) its column is a forward difference too. A member without a
//! velocity parameter runs at its scene's velocity.
//!
//! One problem holds one or more *members* (an experiment's [`Target`] and something that
//! simulates its scene): one for a per-experiment fit, all experiments of a material for a
//! pooled fit (their residuals are stacked, their simulations run in parallel). Every
//! evaluation simulates with sensitivities (a Gauss–Newton trial that is accepted needs its
//! Jacobian next, so one simulation serves both) and is cached: the residuals, Jacobian, cost
//! and gradient at the same θ and tolerance ([`Point`]) cost one simulation per member.
//!
//! Where α < 1 the sensitivities do not exist (`|L|^α` has an unbounded derivative at L = 0;
//! `docs/model.md` §5) and the Jacobian is a forward difference instead: one forward
//! simulation per member at θ, one more per fitted law parameter, and one for all impact
//! velocities.
//!
//! A simulation that fails is reported as a [`SimulationFailed`] error, never as NaN; the
//! solvers reject such trial points and shorten the step.

use super::settings::Structure;
use crate::chain::law::{LawParam, Params};
use crate::chain::simulate::{Request, SimError, Simulation, Simulator};
use crate::estimate::arrow::{ArrowJacobian, Partition, SymArrow};
use crate::estimate::objective::{Columns, Evaluation, Target};
use crate::estimate::parameters::{describe, ParameterKind, ParameterLayout};
use argmin::core::Error;
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use std::cell::{Cell, RefCell};
use std::rc::Rc;
use std::sync::Mutex;

/// Below this α the damping `|L|^α` is not Lipschitz at L = 0 and the forward sensitivities do
/// not exist (they grow without bound); the Jacobian is then taken by forward differences.
pub const FD_BELOW_ALPHA: f64 = 1.0;
/// Forward-difference step in the impact velocity, relative to it.
pub const FD_STEP_VELOCITY_REL: f64 = 1e-3;

/// Something that simulates a scene at θ: the [`Simulator`], or a stand-in in tests.
pub trait Evaluator: Send {
    /// Simulates at `p`, recording `req`, with integrator tolerance `rtol`.
    fn simulate(&mut self, p: Params, req: &Request, rtol: f64) -> Result<Simulation, SimError>;

    /// Simulates at impact velocity `v_m_s` from now on (m/s). The default refuses: an
    /// evaluator that cannot do it cannot fit the velocity.
    fn set_impact_velocity(&mut self, v_m_s: f64) -> Result<(), SimError> {
        Err(SimError::Settings(format!(
            "this evaluator cannot simulate at another impact velocity ({v_m_s} m/s)"
        )))
    }
}

impl Evaluator for Simulator {
    fn simulate(&mut self, p: Params, req: &Request, rtol: f64) -> Result<Simulation, SimError> {
        self.settings.rtol = rtol;
        self.run(p, req)
    }

    fn set_impact_velocity(&mut self, v_m_s: f64) -> Result<(), SimError> {
        Simulator::set_impact_velocity(self, v_m_s)
    }
}

/// A trial point where a simulation failed.
#[derive(Debug, Clone, thiserror::Error)]
#[error("simulation failed at {} ({experiment}): {source}", describe(params))]
pub struct SimulationFailed {
    /// The law and its parameters at the trial point (boxed: errors stay small).
    pub params: Box<Params>,
    /// The name of the experiment whose simulation failed.
    pub experiment: String,
    /// Why it failed.
    #[source]
    pub source: SimError,
}

/// One experiment of a problem.
pub struct Member {
    /// What the experiment's fit compares.
    pub target: Target,
    /// What simulates its scene.
    pub evaluator: Box<dyn Evaluator>,
}

/// Everything computed at one θ.
#[derive(Debug, Clone)]
pub struct Point {
    /// The parameter vector (as the problem's [`ParameterLayout`]).
    pub x: DVector<f64>,
    /// The law and its parameters at `x` (held ones included).
    pub theta: Params,
    /// The integrator tolerance the members were simulated at.
    pub rtol: f64,
    /// Per member: the simulation and its evaluation.
    pub members: Vec<(Simulation, Evaluation)>,
    /// The members' residuals stacked, then the prior residuals.
    pub residuals: DVector<f64>,
    /// `∂r/∂x`, rows as `residuals`, one column per parameter (the layout's entries), by
    /// member: each member's rows over the shared columns and its own
    /// ([`FitProblem::partition`]).
    pub jacobian: ArrowJacobian,
    /// `Φ = ½ ‖r‖²`, prior rows included.
    pub cost: f64,
}

impl Point {
    /// `∇Φ = Jᵀ r`.
    pub fn gradient(&self) -> DVector<f64> {
        self.jacobian.gradient(&self.residuals)
    }

    /// `JᵀJ` (block-arrow; the members' products in parallel when there are several).
    pub fn normal(&self) -> SymArrow {
        self.jacobian.normal(self.members.len() > 1)
    }
}

/// Counters of a problem's work.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct Counts {
    /// Simulations run (each member at each evaluated θ counts one).
    pub simulations: usize,
    /// Of which failed.
    pub failed: usize,
}

/// The fit problem (see the module docs).
pub struct FitProblem {
    members: Vec<Mutex<Member>>,
    layout: ParameterLayout,
    partition: Partition,
    /// The last point evaluated (memoisation: the solvers ask for residuals, Jacobian and cost
    /// at the same θ).
    cache: RefCell<Option<Rc<Point>>>,
    counts: Cell<Counts>,
}

impl FitProblem {
    /// The problem of `members` over the parameters `layout`, its normal equations structured
    /// as [`Structure::Auto`] says (see [`FitProblem::with_structure`]).
    pub fn new(members: Vec<Member>, layout: ParameterLayout) -> Self {
        let partition = layout.partition(members.len(), Structure::Auto.is_arrow(members.len()));
        FitProblem {
            members: members.into_iter().map(Mutex::new).collect(),
            layout,
            partition,
            cache: RefCell::new(None),
            counts: Cell::new(Counts::default()),
        }
    }

    /// The problem with its Jacobian split by `structure`: block-arrow (each member's own
    /// parameters in its own columns) or dense.
    pub fn with_structure(mut self, structure: Structure) -> Self {
        let n = self.members.len();
        self.partition = self.layout.partition(n, structure.is_arrow(n));
        *self.cache.borrow_mut() = None;
        self
    }

    /// Which columns are shared and which each member's own.
    pub fn partition(&self) -> &Partition {
        &self.partition
    }

    /// The members back (targets and evaluators), for a new problem over them.
    pub fn into_members(self) -> Vec<Member> {
        self.members
            .into_iter()
            .map(|m| m.into_inner().unwrap())
            .collect()
    }

    /// The parameters.
    pub fn layout(&self) -> &ParameterLayout {
        &self.layout
    }

    /// The simulations run so far, and how many failed.
    pub fn counts(&self) -> Counts {
        self.counts.get()
    }

    /// Number of members (experiments).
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
            .sum::<usize>()
            + self.layout.n_priors()
    }

    fn count(&self, sims: usize, failed: usize) {
        let c = self.counts.get();
        self.counts.set(Counts {
            simulations: c.simulations + sims,
            failed: c.failed + failed,
        });
    }

    /// Runs every member at x (in parallel when there are several) with integrator tolerance
    /// `rtol`, with sensitivities unless `forward`.
    fn run_all(
        &self,
        x: &DVector<f64>,
        forward: bool,
        rtol: f64,
    ) -> Result<Vec<(Simulation, Evaluation)>, SimulationFailed> {
        let theta = self.layout.params(x);
        let layout = &self.layout;
        let one = |(i, m): (usize, &Mutex<Member>)| {
            let mut m = m.lock().unwrap();
            let Member { target, evaluator } = &mut *m;
            let trigger = layout.trigger(i);
            let req = match trigger {
                Some(j) => target.request_at(x[j], !forward),
                None if forward => target.forward_request(),
                None => target.request.clone(),
            };
            let nuis = layout.member(i);
            let reading = layout.reading(i, x);
            let cols = Columns {
                trigger: trigger.is_some(),
                velocity: nuis.velocity.is_some(),
                rc: nuis.rc.and_then(|r| r.parameter()).is_some(),
                gains: nuis.gains.iter().any(|g| g.parameter().is_some()),
            };
            let req = req.with_velocity_sensitivity(cols.velocity && !forward);
            let run = match reading.velocity_m_s {
                Some(v) if cols.velocity => evaluator.set_impact_velocity(v),
                _ => Ok(()),
            }
            .and_then(|()| evaluator.simulate(theta, &req, rtol));
            run.map(|sim| {
                let ev = target.evaluate_reading(&sim, &reading, cols);
                (sim, ev)
            })
            .map_err(|source| SimulationFailed {
                params: Box::new(theta),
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
        self.count(results.len(), failed);
        let mut out = Vec::with_capacity(results.len());
        for r in results {
            out.push(r?);
        }
        // Non-finite output is a failure too (never propagated as NaN).
        if let Some(i) = out
            .iter()
            .position(|(_, ev)| ev.residuals.iter().any(|v| !v.is_finite()))
        {
            self.count(0, 1);
            return Err(SimulationFailed {
                params: Box::new(theta),
                experiment: self.members[i].lock().unwrap().target.name.clone(),
                source: SimError::Settings("the simulation produced non-finite forces".into()),
            });
        }
        Ok(out)
    }

    /// Forward-difference Jacobians (each law parameter's step of its table,
    /// [`crate::chain::law::LawParamSpec::fd_step`]: +0.01 in α, −0.01·max(|γ|, 0.01) in γ,
    /// +0.01·max(τ, 0.01 µs) in τ; one forward simulation per member and fitted law parameter
    /// more) for where the sensitivities do not exist. The Jacobian has a column
    /// per law parameter (zero for a held one); the trigger columns are the interpolant's time
    /// derivative as always.
    fn run_fd(
        &self,
        x: &DVector<f64>,
        rtol: f64,
    ) -> Result<Vec<(Simulation, Evaluation)>, SimulationFailed> {
        let mut base = self.run_all(x, true, rtol)?;
        let n_slots = self.layout.law().n_params();
        for ev in base.iter_mut().map(|(_, ev)| ev) {
            ev.jacobian = Some(DMatrix::zeros(ev.residuals.len(), n_slots));
        }
        let fitted: Vec<(usize, usize)> = self.layout.fitted_law().collect();
        for (q, e) in fitted {
            let spec = self.layout.law().params()[q].spec();
            let h = spec.sign * spec.fd_step.at(x[e]);
            let mut xq = x.clone();
            xq[e] += h;
            let stepped = self.run_all(&xq, true, rtol)?;
            for ((_, ev), (_, es)) in base.iter_mut().zip(&stepped) {
                let column = (&es.residuals - &ev.residuals) / h;
                ev.jacobian
                    .as_mut()
                    .expect("set above")
                    .set_column(q, &column);
            }
        }
        // Every member's velocity steps at once: each moves only its own member's rows.
        let velocities: Vec<(usize, usize)> = (0..self.members.len())
            .filter_map(|e| self.layout.velocity(e).map(|j| (e, j)))
            .collect();
        if !velocities.is_empty() {
            let mut xv = x.clone();
            for &(_, j) in &velocities {
                xv[j] += FD_STEP_VELOCITY_REL * x[j];
            }
            let pv = self.run_all(&xv, true, rtol)?;
            for &(e, j) in &velocities {
                let h = xv[j] - x[j];
                let column = (&pv[e].1.residuals - &base[e].1.residuals) / h;
                base[e].1.velocity_column = Some(column);
            }
        }
        Ok(base)
    }

    /// Forward-only evaluations of every member at x with integrator tolerance `rtol` (no
    /// Jacobian, not cached; with trigger offsets each has its
    /// [`Evaluation::trigger_column`]).
    pub fn forward(
        &self,
        x: &DVector<f64>,
        rtol: f64,
    ) -> Result<Vec<Evaluation>, SimulationFailed> {
        Ok(self
            .run_all(x, true, rtol)?
            .into_iter()
            .map(|(_, ev)| ev)
            .collect())
    }

    /// Everything at x with integrator tolerance `rtol` (cached).
    pub fn point(&self, x: &DVector<f64>, rtol: f64) -> Result<Rc<Point>, SimulationFailed> {
        assert_eq!(
            x.len(),
            self.layout.len(),
            "parameter vector of the wrong length"
        );
        if let Some(p) = self.cache.borrow().as_ref() {
            if p.x == *x && p.rtol == rtol {
                return Ok(p.clone());
            }
        }
        let theta = self.layout.params(x);
        let members = if !sensitivities_exist(&theta) {
            self.run_fd(x, rtol)?
        } else {
            let mut members = self.run_all(x, false, rtol)?;
            let bad = |ev: &Evaluation| {
                ev.jacobian
                    .as_ref()
                    .is_none_or(|j| j.iter().any(|v| !v.is_finite()))
            };
            if members.iter().any(|(_, ev)| bad(ev)) {
                members = self.run_fd(x, rtol)?;
            }
            members
        };
        let (residuals, jacobian) = self.stack(x, &members);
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

    /// The members' residuals stacked (then the prior rows), and the Jacobian: each member's
    /// block has the columns of the partition it may depend on, each filled from the
    /// evaluation that provides it (see the module docs); the members' blocks in parallel.
    fn stack(
        &self,
        x: &DVector<f64>,
        members: &[(Simulation, Evaluation)],
    ) -> (DVector<f64>, ArrowJacobian) {
        let (prior_r, priors) = self.layout.prior_rows(x);
        let sizes: Vec<usize> = members.iter().map(|(_, e)| e.residuals.len()).collect();
        let m: usize = sizes.iter().sum();
        let mut residuals = DVector::zeros(m + prior_r.len());
        let mut first = 0;
        for ((_, ev), &n) in members.iter().zip(&sizes) {
            residuals.rows_mut(first, n).copy_from(&ev.residuals);
            first += n;
        }
        residuals.rows_mut(m, prior_r.len()).copy_from(&prior_r);
        let (layout, partition) = (&self.layout, &self.partition);
        let block = |(e, (_, ev)): (usize, &(Simulation, Evaluation))| {
            member_block(layout, partition, e, ev)
        };
        let blocks = if members.len() > 1 {
            members.par_iter().enumerate().map(block).collect()
        } else {
            members.iter().enumerate().map(block).collect()
        };
        let jacobian = ArrowJacobian {
            partition: self.partition.clone(),
            blocks,
            priors,
        };
        (residuals, jacobian)
    }
}

/// Member `e`'s block of the Jacobian: its rows, the columns of the partition's block.
fn member_block(
    layout: &ParameterLayout,
    partition: &Partition,
    e: usize,
    ev: &Evaluation,
) -> DMatrix<f64> {
    {
        let n = ev.residuals.len();
        let theta_j = ev
            .jacobian
            .as_ref()
            .expect("evaluations with sensitivities have a Jacobian");
        let nuis = layout.member(e);
        let mut out = DMatrix::zeros(n, partition.width(e));
        for (k, col) in partition.columns(e).enumerate() {
            let p = &layout[col];
            let source = match p.kind {
                ParameterKind::Law(_) => {
                    let q = layout.slot_of(p.kind).expect("a parameter of the law");
                    theta_j.column(q).into_owned()
                }
                ParameterKind::TriggerOffset { experiment } if experiment == e => ev
                    .trigger_column
                    .clone()
                    .expect("evaluations with trigger offsets have a trigger column"),
                ParameterKind::Velocity { experiment } if experiment == e => ev
                    .velocity_column
                    .clone()
                    .expect("evaluations with a velocity have its column"),
                ParameterKind::Gain { .. } => {
                    let mut c = DVector::zeros(n);
                    let mut any = false;
                    for (k, v) in nuis.gains.iter().enumerate() {
                        if v.parameter() == Some(col) {
                            c += &ev.gain_columns[k];
                            any = true;
                        }
                    }
                    if !any {
                        continue;
                    }
                    c
                }
                ParameterKind::Rc { .. } => {
                    if nuis.rc.and_then(|r| r.parameter()) != Some(col) {
                        continue;
                    }
                    ev.rc_column
                        .clone()
                        .expect("evaluations with a fitted RC have its column")
                }
                ParameterKind::TriggerOffset { .. } | ParameterKind::Velocity { .. } => continue,
            };
            out.set_column(k, &source);
        }
        out
    }
}

/// Whether the forward sensitivities exist at `p`: not for a power law with α < 1
/// ([`FD_BELOW_ALPHA`]).
pub fn sensitivities_exist(p: &Params) -> bool {
    p.get(LawParam::Alpha).is_none_or(|a| a >= FD_BELOW_ALPHA)
}

/// Whether an argmin error is a failed simulation (a rejected trial, not a bug).
pub fn is_simulation_failure(e: &Error) -> bool {
    e.downcast_ref::<SimulationFailed>().is_some()
}

//! What a fit can be told ([`FitSettings`]), in the parts each stage reads: what it compares
//! ([`ObjectiveSettings`]), its parameters ([`ParameterSettings`]), where it starts
//! ([`StartSettings`]), the optimiser and its tolerances ([`SolverSettings`]) and the standard
//! errors ([`UncertaintySettings`]). Every field has a documented default.

use crate::chain::law::{Law, LawParam, Params};
use crate::estimate::inference::UncertaintySettings;
use crate::estimate::objective::ObjectiveSettings;
use crate::estimate::parameters::ParameterSettings;
use crate::limits::{self, LimitError};
use crate::settings::{require, SettingsError};
use crate::signal::baseline::BaselineRule;
use serde::Serialize;

/// The optimiser.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum SolverKind {
    /// Bounded Gauss–Newton with a line search ([`super::gauss_newton`]; default).
    #[default]
    GaussNewton,
    /// L-BFGS on box-transformed parameters ([`super::lbfgs`]).
    Lbfgs,
}

/// How the normal equations and the covariance of a fit of several experiments are computed
/// ([`crate::estimate::arrow`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Structure {
    /// Block-arrow when several experiments are fitted together, dense for one (default).
    #[default]
    Auto,
    /// Dense P × P matrices, whatever the fit.
    Dense,
    /// Block-arrow: each experiment's own parameters (trigger offset, velocity, gains, RC) in
    /// its own blocks, the shared ones by a Schur complement.
    Arrow,
}

impl Structure {
    /// Whether a fit of `members` experiments uses the block-arrow structure.
    pub fn is_arrow(self, members: usize) -> bool {
        match self {
            Structure::Auto => members > 1,
            Structure::Dense => false,
            Structure::Arrow => true,
        }
    }
}

/// The optimiser and its tolerances; see each field for its default.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverSettings {
    /// The optimiser (default Gauss–Newton).
    pub kind: SolverKind,
    /// Integrator tolerance while iterating (default 1e-6: 2.8e-4 of the peak, well below 1 %
    /// noise, at a third of the cost of the simulator's default 3e-9).
    pub rtol: f64,
    /// Integrator tolerance of the polish iterations and the reported point (default 1e-7: on
    /// noise-free synthetic data the fit is then within 2e-4 of the true α and 4e-4 of γ,
    /// under 5 % of the standard errors at 1 % noise; at 1e-6 throughout the bias reaches
    /// 2e-3 in α, 0.7 standard errors).
    pub final_rtol: f64,
    /// Most iterations, polish included (default 30; L-BFGS gets P/2 times as many for P
    /// parameters, see [`super::lbfgs`]).
    pub max_iterations: u64,
    /// Convergence: the last step is shorter than this many standard errors (default 0.05;
    /// see [`super::gauss_newton`]); each parameter's own step tolerance is the other test
    /// ([`crate::estimate::parameters::StepTolerances`]).
    pub step_tol_se: f64,
    /// How the normal equations and the covariance are computed (default
    /// [`Structure::Auto`]: block-arrow for several experiments, dense for one; the two agree
    /// to rounding).
    pub structure: Structure,
}

impl Default for SolverSettings {
    fn default() -> Self {
        SolverSettings {
            kind: SolverKind::GaussNewton,
            rtol: 1e-6,
            final_rtol: 1e-7,
            max_iterations: 30,
            step_tol_se: 0.05,
            structure: Structure::Auto,
        }
    }
}

impl SolverSettings {
    /// Checks the sizes of the [`limits`]: `rtol` and `final_rtol` in
    /// [[`MIN_RTOL`](crate::limits::MIN_RTOL), 0.01), `max_iterations` at most
    /// [`MAX_ITERATIONS`](crate::limits::MAX_ITERATIONS). Also part of
    /// [`SolverSettings::validate`].
    pub fn check_limits(&self) -> Result<(), LimitError> {
        limits::check_rtol("rtol", self.rtol, 1e-2)?;
        limits::check_rtol("final_rtol", self.final_rtol, 1e-2)?;
        limits::check_iterations("max_iterations", self.max_iterations)
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<(), SettingsError> {
        for (name, v) in [("rtol", self.rtol), ("final_rtol", self.final_rtol)] {
            let expected = format!("0 < {name} < 0.01");
            require(v.is_finite() && v > 0.0 && v < 1e-2, name, v, &expected)?;
        }
        if self.final_rtol > self.rtol {
            return Err(SettingsError::FinalRtol {
                rtol: self.rtol,
                final_rtol: self.final_rtol,
            });
        }
        require(
            self.max_iterations > 0,
            "max_iterations",
            self.max_iterations,
            ">= 1",
        )?;
        self.check_limits()?;
        let s = self.step_tol_se;
        require(s.is_finite() && s > 0.0, "step_tol_se", s, "> 0")
    }
}

/// Where a fit starts; see each field for its default.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StartSettings {
    /// The law's parameters (default `None`: the deterministic start search of
    /// [`super::start`]).
    pub params: Option<Params>,
    /// The trigger offsets, one per experiment (µs; default `None`: estimated at the start,
    /// see [`super::start`]).
    pub trigger_us: Option<Vec<f64>>,
}

/// Everything a fit can be told, in parts; see each part for its defaults.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FitSettings {
    /// What the fit compares: sensors, windows, peaks, weights, baseline
    /// ([`ObjectiveSettings::default`]).
    pub objective: ObjectiveSettings,
    /// The parameters: law, holds, bounds, trigger offsets, nuisances, step tolerances
    /// ([`ParameterSettings::default`]).
    pub parameters: ParameterSettings,
    /// Where the optimiser starts (default: the start search).
    pub start: StartSettings,
    /// The optimiser and its tolerances ([`SolverSettings::default`]).
    pub solver: SolverSettings,
    /// Standard errors, noise estimates and the numerical budget
    /// ([`UncertaintySettings::default`]).
    pub uncertainty: UncertaintySettings,
}

impl FitSettings {
    /// The default settings, reading the recording with `baseline` and fitting a trigger
    /// offset when `fit_trigger` (what `granfit scan` and `granfit plot` fit).
    pub fn for_recording(baseline: BaselineRule, fit_trigger: bool) -> Self {
        let mut s = FitSettings::default();
        s.objective.baseline = baseline;
        s.parameters.fit_trigger = fit_trigger;
        s
    }

    /// The default settings with the dissipation law `law`.
    pub fn of_law(law: Law) -> Self {
        let mut s = FitSettings::default();
        s.parameters.law = law;
        s
    }

    /// The dissipation law fitted.
    pub fn law(&self) -> Law {
        self.parameters.law
    }

    /// Checks every part, and that the starts are of the fit's law and inside its bounds.
    pub fn validate(&self) -> Result<(), SettingsError> {
        self.parameters.validate()?;
        self.objective.validate()?;
        self.solver.validate()?;
        self.uncertainty.validate()?;
        let p = &self.parameters;
        if let Some(t) = &self.start.trigger_us {
            let (lo, hi) = p.trigger_bounds_us;
            if let Some(&value) = t.iter().find(|v| !(**v >= lo && **v <= hi)) {
                return Err(SettingsError::TriggerStart { value, lo, hi });
            }
        }
        let Some(start) = self.start.params else {
            return Ok(());
        };
        if start.law() != p.law {
            return Err(SettingsError::StartLaw {
                start: start.law(),
                law: p.law,
            });
        }
        if !p.bounds.contains(&start) {
            let join = |f: &dyn Fn(LawParam, f64) -> String| {
                start
                    .iter()
                    .map(|(q, v)| f(q, v))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            return Err(SettingsError::StartOutside {
                values: join(&|q, v| format!("{q} {v}")),
                bounds: join(&|q, _| {
                    let (lo, hi) = p.bounds.of(q);
                    format!("{q} [{lo}, {hi}]")
                }),
            });
        }
        Ok(())
    }
}

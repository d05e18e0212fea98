//! One entry of a fit's parameter vector ([`Parameter`]: kind, bounds, step tolerance, prior),
//! where a member's nuisance value comes from ([`Value`], [`MemberNuisances`]), and a fitted
//! value with its standard error and the bound it ended on ([`Estimate`]). A prior is the
//! Gaussian of `docs/model.md` §8, "Priors and noise units".

use super::kinds::ParameterKind;
use crate::chain::law::StepSize;
use nalgebra::DVector;
use serde::Serialize;

/// Where a member's nuisance value comes from: a constant, or an entry of the parameter vector.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Value {
    /// Held at this value (in the nuisance's unit).
    Fixed(f64),
    /// The entry of the parameter vector with this index.
    Parameter(usize),
}

impl Value {
    /// The value at `x`.
    pub fn at(&self, x: &DVector<f64>) -> f64 {
        match *self {
            Value::Fixed(v) => v,
            Value::Parameter(i) => x[i],
        }
    }
    /// The entry, if a parameter.
    pub fn parameter(&self) -> Option<usize> {
        match *self {
            Value::Fixed(_) => None,
            Value::Parameter(i) => Some(i),
        }
    }
}

/// One experiment's sensor reading `g_n · HP_τ(F_n)` and impact velocity in terms of the
/// parameter vector.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize, Default)]
pub struct MemberNuisances {
    /// The entry of the impact velocity (`None`: the scene's, exactly).
    pub velocity: Option<usize>,
    /// The stated velocity (m/s) the scene simulates at.
    pub stated_velocity_m_s: f64,
    /// Per sensor (the target's order): its gain (empty: every gain 1 exactly).
    pub gains: Vec<Value>,
    /// The RC time constant (µs; `None`: ideal sensors).
    pub rc: Option<Value>,
}

/// A Gaussian prior `θ ~ N(mean, std²)`: one extra residual `(θ − mean)/std`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct Prior {
    /// The prior mean μ (in the parameter's unit): the stated value.
    pub mean: f64,
    /// The prior standard deviation σ (same unit, > 0): the stated standard uncertainty.
    pub std: f64,
}

/// When a step in a parameter counts as converged: below [`StepSize::at`] its value.
pub type StepTolerance = StepSize;

/// One entry of the parameter vector.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct Parameter {
    /// Short name for reports (`alpha`, `gamma`, `tau_us`, `t0[e]`, `velocity[e]`,
    /// `gain[e].bead_n`, `gain.bead_n`, `rc[e]`, `rc`).
    pub name: String,
    /// What the parameter is.
    pub kind: ParameterKind,
    /// Box bounds `(lo, hi)` (in the parameter's unit), enforced on every step.
    pub bounds: (f64, f64),
    /// Convergence tolerance of a step.
    pub step_tolerance: StepTolerance,
    /// Gaussian prior (`None`: none; a stated nuisance's uncertainty, see the docs of
    /// `parameters::layout`).
    pub prior: Option<Prior>,
    /// Where a nuisance starts and, for the report, the value it is held at without a fit: the
    /// prior mean or the stated value (0 for α, γ and t₀, whose starts come from the start
    /// search).
    pub nominal: f64,
}

impl Parameter {
    /// Which bound `v` sits on (within 1e-7 of the box's width).
    pub fn bound_side(&self, v: f64) -> Option<BoundSide> {
        bound_side(v, self.bounds)
    }
}

/// Which bound a parameter ended on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BoundSide {
    /// The lower bound.
    Lower,
    /// The upper bound.
    Upper,
}

/// A fitted parameter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct Estimate {
    /// The fitted (or held) value, in the parameter's unit.
    pub value: f64,
    /// Standard error (same unit; `None` for a held value or when the Hessian is singular).
    /// When `bound` is set it is one-sided: the interval extends only into the box.
    pub std: Option<f64>,
    /// The bound the estimate ended on, if any.
    pub bound: Option<BoundSide>,
}

/// Which bound `v` sits on (within 1e-7 of the box's width).
pub fn bound_side(v: f64, (lo, hi): (f64, f64)) -> Option<BoundSide> {
    let tol = 1e-7 * (hi - lo);
    if v <= lo + tol {
        Some(BoundSide::Lower)
    } else if v >= hi - tol {
        Some(BoundSide::Upper)
    } else {
        None
    }
}

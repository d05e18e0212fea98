//! The fit's parameter vector, written down once: which entry is which parameter, its bounds,
//! its convergence tolerance and (wired, not yet set by any setting) its Gaussian prior.
//!
//! Today a fit has α and γ (the dissipation law of the model document, `docs/model.md`,
//! section "Dissipation") and, with `fit_trigger`, one trigger offset t₀ per experiment (µs; the
//! model is compared as `F(t_file + t₀)`). The order is α, γ, then the trigger offsets by
//! experiment, but nothing outside this module relies on it: the optimisers see
//! [`ParameterLayout::lower`]/[`ParameterLayout::upper`] and per-entry step tolerances, the
//! problem fills the Jacobian column of each [`ParameterKind`] from the evaluation that
//! provides it, and the report reads each estimate by kind.
//!
//! A new parameter (an impact velocity per experiment, a sensor gain per sensor bead, the piezo
//! time constant) is a new [`ParameterKind`], its entries in [`ParameterLayout::for_fit`] and
//! its Jacobian column in the problem. A parameter with a [`Prior`] adds one residual
//! `(θ − μ)/σ` ([`ParameterLayout::prior_residuals`]).

use super::settings::FitSettings;
use super::BoundSide;
use crate::model::Params;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// What a parameter is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ParameterKind {
    /// The dissipation exponent α.
    Alpha,
    /// The dissipation prefactor γ (mm/ms² per (mm/ms)^α).
    Gamma,
    /// The trigger offset t₀ (µs) of one experiment (its index in the fit).
    TriggerOffset { experiment: usize },
}

/// A Gaussian prior `θ ~ N(mean, std²)`: one extra residual `(θ − mean)/std`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Prior {
    pub mean: f64,
    pub std: f64,
}

/// When a step in a parameter counts as converged.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum StepTolerance {
    /// `|Δθ| ≤ this`.
    Absolute(f64),
    /// `|Δθ| ≤ factor · max(|θ|, floor)`.
    Relative { factor: f64, floor: f64 },
}

impl StepTolerance {
    /// The largest converged step at θ = `value`.
    pub fn at(&self, value: f64) -> f64 {
        match *self {
            StepTolerance::Absolute(t) => t,
            StepTolerance::Relative { factor, floor } => factor * value.abs().max(floor),
        }
    }
}

/// One entry of the parameter vector.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Parameter {
    /// Short name for reports (`alpha`, `gamma`, `t0[e]`).
    pub name: String,
    pub kind: ParameterKind,
    /// Box bounds `(lo, hi)`, enforced on every step.
    pub bounds: (f64, f64),
    /// Convergence tolerance of a step.
    pub step_tolerance: StepTolerance,
    /// Gaussian prior (none today; see the module docs).
    pub prior: Option<Prior>,
}

impl Parameter {
    /// Which bound `v` sits on (within 1e-7 of the box's width).
    pub fn bound_side(&self, v: f64) -> Option<BoundSide> {
        super::bound_side(v, self.bounds)
    }
}

/// The parameter vector of a fit (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ParameterLayout {
    parameters: Vec<Parameter>,
    alpha: usize,
    gamma: usize,
}

impl ParameterLayout {
    /// A layout from its entries; α and γ must each appear exactly once.
    pub fn new(parameters: Vec<Parameter>) -> Self {
        let find = |k: ParameterKind| {
            let at: Vec<usize> = (0..parameters.len())
                .filter(|&i| parameters[i].kind == k)
                .collect();
            assert_eq!(at.len(), 1, "{k:?} must appear exactly once");
            at[0]
        };
        let (alpha, gamma) = (find(ParameterKind::Alpha), find(ParameterKind::Gamma));
        ParameterLayout {
            parameters,
            alpha,
            gamma,
        }
    }

    /// The parameters of a fit of `experiments` experiments with `settings`: α and γ, then a
    /// trigger offset per experiment when `settings.fit_trigger` is on.
    pub fn for_fit(settings: &FitSettings, experiments: usize) -> Self {
        let mut p = vec![
            Parameter {
                name: "alpha".into(),
                kind: ParameterKind::Alpha,
                bounds: settings.bounds.alpha,
                step_tolerance: StepTolerance::Absolute(settings.xtol_alpha),
                prior: None,
            },
            Parameter {
                name: "gamma".into(),
                kind: ParameterKind::Gamma,
                bounds: settings.bounds.gamma,
                step_tolerance: StepTolerance::Relative {
                    factor: settings.xtol_gamma_rel,
                    floor: 1e-3,
                },
                prior: None,
            },
        ];
        if settings.fit_trigger {
            p.extend((0..experiments).map(|e| Parameter {
                name: format!("t0[{e}]"),
                kind: ParameterKind::TriggerOffset { experiment: e },
                bounds: settings.trigger_bounds_us,
                step_tolerance: StepTolerance::Absolute(settings.xtol_trigger_us),
                prior: None,
            }));
        }
        ParameterLayout::new(p)
    }

    pub fn len(&self) -> usize {
        self.parameters.len()
    }

    pub fn is_empty(&self) -> bool {
        self.parameters.is_empty()
    }

    pub fn iter(&self) -> std::slice::Iter<'_, Parameter> {
        self.parameters.iter()
    }

    /// The entry of `kind`, if the fit has it.
    pub fn index_of(&self, kind: ParameterKind) -> Option<usize> {
        self.parameters.iter().position(|p| p.kind == kind)
    }

    /// The entry of α.
    pub fn alpha(&self) -> usize {
        self.alpha
    }

    /// The entry of γ.
    pub fn gamma(&self) -> usize {
        self.gamma
    }

    /// The entry of experiment `e`'s trigger offset, if fitted.
    pub fn trigger(&self, experiment: usize) -> Option<usize> {
        self.index_of(ParameterKind::TriggerOffset { experiment })
    }

    /// `(experiment, entry)` of every trigger offset, by experiment.
    pub fn triggers(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.parameters
            .iter()
            .enumerate()
            .filter_map(|(i, p)| match p.kind {
                ParameterKind::TriggerOffset { experiment } => Some((experiment, i)),
                _ => None,
            })
    }

    /// Lower bounds, by entry.
    pub fn lower(&self) -> Vec<f64> {
        self.parameters.iter().map(|p| p.bounds.0).collect()
    }

    /// Upper bounds, by entry.
    pub fn upper(&self) -> Vec<f64> {
        self.parameters.iter().map(|p| p.bounds.1).collect()
    }

    /// The box of a step from `x`: `lo_i − x_i ≤ p_i ≤ hi_i − x_i`.
    pub fn step_bounds(&self, x: &DVector<f64>) -> (Vec<f64>, Vec<f64>) {
        self.check(x);
        let pairs = self.parameters.iter().zip(x.iter());
        let lo = pairs.clone().map(|(p, v)| p.bounds.0 - v).collect();
        let hi = pairs.map(|(p, v)| p.bounds.1 - v).collect();
        (lo, hi)
    }

    /// `x` clipped into the bounds.
    pub fn clip(&self, x: &DVector<f64>) -> DVector<f64> {
        self.check(x);
        DVector::from_iterator(
            x.len(),
            self.parameters
                .iter()
                .zip(x.iter())
                .map(|(p, v)| v.clamp(p.bounds.0, p.bounds.1)),
        )
    }

    /// (α, γ) of a parameter vector.
    pub fn params(&self, x: &DVector<f64>) -> Params {
        Params::new(x[self.alpha], x[self.gamma])
    }

    /// The parameter vector of (α, γ) and the trigger offsets `t0` by experiment (missing
    /// ones are 0; ignored without trigger offsets).
    pub fn vector(&self, p: Params, t0: &[f64]) -> DVector<f64> {
        DVector::from_iterator(
            self.len(),
            self.parameters.iter().map(|q| match q.kind {
                ParameterKind::Alpha => p.alpha,
                ParameterKind::Gamma => p.gamma,
                ParameterKind::TriggerOffset { experiment } => {
                    t0.get(experiment).copied().unwrap_or(0.0)
                }
            }),
        )
    }

    /// The trigger offsets of `x`, by experiment (empty without them).
    pub fn trigger_values(&self, x: &DVector<f64>) -> Vec<f64> {
        self.triggers().map(|(_, i)| x[i]).collect()
    }

    /// Whether some entry of `x` is on one of its bounds.
    pub fn on_bound(&self, x: &DVector<f64>) -> bool {
        self.check(x);
        self.parameters
            .iter()
            .zip(x.iter())
            .any(|(p, v)| p.bound_side(*v).is_some())
    }

    /// Whether the step `step` from `x` is below every entry's step tolerance.
    pub fn step_is_small(&self, x: &DVector<f64>, step: &DVector<f64>) -> bool {
        self.check(x);
        self.parameters
            .iter()
            .zip(x.iter().zip(step.iter()))
            .all(|(p, (v, s))| s.abs() <= p.step_tolerance.at(*v))
    }

    /// Number of parameters with a prior (the prior residuals' rows).
    pub fn n_priors(&self) -> usize {
        self.parameters.iter().filter(|p| p.prior.is_some()).count()
    }

    /// The prior residuals `(θ_i − μ_i)/σ_i` of the entries with a prior and their Jacobian
    /// (one row each, `1/σ_i` in column i); empty without priors.
    pub fn prior_residuals(&self, x: &DVector<f64>) -> (DVector<f64>, DMatrix<f64>) {
        self.check(x);
        let with: Vec<(usize, Prior)> = self
            .parameters
            .iter()
            .enumerate()
            .filter_map(|(i, p)| p.prior.map(|q| (i, q)))
            .collect();
        let mut r = DVector::zeros(with.len());
        let mut j = DMatrix::zeros(with.len(), self.len());
        for (row, (i, q)) in with.into_iter().enumerate() {
            r[row] = (x[i] - q.mean) / q.std;
            j[(row, i)] = 1.0 / q.std;
        }
        (r, j)
    }

    fn check(&self, x: &DVector<f64>) {
        assert_eq!(x.len(), self.len(), "parameter vector of the wrong length");
    }
}

impl std::ops::Index<usize> for ParameterLayout {
    type Output = Parameter;
    fn index(&self, i: usize) -> &Parameter {
        &self.parameters[i]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_of_a_fit() {
        let s = FitSettings {
            fit_trigger: true,
            ..FitSettings::default()
        };
        let l = ParameterLayout::for_fit(&s, 2);
        assert_eq!(l.len(), 4);
        assert_eq!((l.alpha(), l.gamma()), (0, 1));
        assert_eq!(l.trigger(1), Some(3));
        assert_eq!(l.triggers().collect::<Vec<_>>(), vec![(0, 2), (1, 3)]);
        let x = l.vector(Params::new(1.8, -5.0), &[0.5]);
        assert_eq!(x.as_slice(), &[1.8, -5.0, 0.5, 0.0]);
        assert_eq!(l.params(&x), Params::new(1.8, -5.0));
        assert!(!l.on_bound(&x));
        let plain = ParameterLayout::for_fit(&FitSettings::default(), 2);
        assert_eq!(plain.len(), 2);
        assert_eq!(plain.trigger(0), None);
        // No priors: no prior residuals.
        assert_eq!(l.prior_residuals(&x).0.len(), 0);
    }

    #[test]
    fn priors_add_one_residual_each() {
        let mut p: Vec<Parameter> = ParameterLayout::for_fit(&FitSettings::default(), 1)
            .iter()
            .cloned()
            .collect();
        p[1].prior = Some(Prior {
            mean: -5.0,
            std: 0.5,
        });
        let l = ParameterLayout::new(p);
        let (r, j) = l.prior_residuals(&DVector::from_vec(vec![1.8, -4.0]));
        assert_eq!(r.as_slice(), &[2.0]);
        assert_eq!(j.row(0).iter().copied().collect::<Vec<_>>(), vec![0.0, 2.0]);
    }
}

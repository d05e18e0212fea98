//! The fit's parameter vector, written down once: which entry is which parameter, its bounds,
//! its convergence tolerance and its Gaussian prior; and, for every experiment of the fit, what
//! its sensor reading holds fixed ([`MemberNuisances`]).
//!
//! A fit has the law's parameters (α and γ for the paper's law; `docs/model.md` §8,
//! "Dissipation laws") and, as the experiment requires (§8, "Beyond the paper"), *nuisance*
//! parameters:
//!
//! | kind | unit | one per | default ([`NuisanceMode::Manifest`]) |
//! |---|---|---|---|
//! | [`ParameterKind::TriggerOffset`] t₀ | µs | experiment | fitted with `fit_trigger`, no prior |
//! | [`ParameterKind::Velocity`] v | m/s | experiment | prior N(v_stated, `impact_velocity_sd_m_s`) when stated, else fixed at v_stated |
//! | [`ParameterKind::Gain`] g_n | 1 | sensor and experiment (`shared_gains`: sensor bead) | prior N(gain, gain_sd) from `[sensors]` when a gain_sd is stated, else fixed at the stated gain (1) |
//! | [`ParameterKind::Rc`] τ | µs | experiment (shared in a pooled fit when the manifests agree) | prior N(rc_us, rc_sd_us) when both are stated, fixed at rc_us when only it is, else no RC |
//!
//! [`NuisanceMode::Fixed`] holds a group at the manifest's value, [`NuisanceMode::Free`] fits
//! it without a prior. A manifest that states no standard uncertainty (`impact_velocity_sd_m_s`,
//! `gain_sd`, `rc_sd_us`) therefore makes no nuisance a parameter: the fit has the law's
//! parameters (and t₀) only, no priors, and the objective of `docs/model.md` §7 (a stated gain
//! or RC is held in the reading).
//!
//! The order is the law's parameters, the trigger offsets by experiment, then the velocities,
//! gains and RC constants, but nothing outside this module relies on it: the optimisers see
//! [`ParameterLayout::lower`]/[`ParameterLayout::upper`] and per-entry step tolerances, the
//! problem fills the Jacobian column of each [`ParameterKind`] from the evaluation that
//! provides it, and the report reads each estimate by kind. A parameter with a [`Prior`] adds
//! one residual `(θ − μ)/σ` ([`ParameterLayout::prior_residuals`]), in noise units like the
//! data rows ([`Target::scale_to_noise`]).
//!
//! [`NuisanceMode::Manifest`]: super::NuisanceMode::Manifest
//! [`NuisanceMode::Fixed`]: super::NuisanceMode::Fixed
//! [`NuisanceMode::Free`]: super::NuisanceMode::Free
//! [`Target::scale_to_noise`]: crate::estimate::objective::Target::scale_to_noise

use super::entry::{MemberNuisances, Parameter, Prior, StepTolerance};
use super::kinds::{NuisanceGroup, ParameterKind};
use super::nuisances::NuisanceBuilder;
use super::settings::ParameterSettings;
use crate::chain::law::{Law, LawParam, Params};
use crate::estimate::arrow::Partition;
use crate::estimate::objective::{Reading, Stated};
use crate::settings::SettingsError;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// The law's parameters of `p` as `name = value` pairs (`alpha = 1.8, gamma = -5.6`).
pub fn describe(p: &Params) -> String {
    p.describe()
}

/// The parameter vector of a fit (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct ParameterLayout {
    parameters: Vec<Parameter>,
    /// The law and the values of its parameters that are not fitted (the dashpot's α = 1, the
    /// held ones of [`ParameterSettings::hold`]).
    base: Params,
    /// Per law parameter (slot order): its entry, `None` when held at `base`'s value.
    law_entries: Vec<Option<usize>>,
    /// Per member (experiment): its reading in terms of the parameters (empty: ideal sensors,
    /// stated velocities).
    members: Vec<MemberNuisances>,
}

impl ParameterLayout {
    /// A layout of the paper's law from its entries; α and γ must each appear exactly once.
    pub fn new(parameters: Vec<Parameter>) -> Self {
        Self::of_law(Params::new(1.0, 0.0), parameters)
    }

    /// A layout of `base.law` from its entries: each of the law's parameters appears at most
    /// once; those that do not are held at `base`'s values.
    pub fn of_law(base: Params, parameters: Vec<Parameter>) -> Self {
        let law_entries = ParameterKind::of_law(base.law())
            .into_iter()
            .map(|k| {
                let at: Vec<usize> = (0..parameters.len())
                    .filter(|&i| parameters[i].kind == k)
                    .collect();
                assert!(at.len() <= 1, "{k:?} must appear at most once");
                at.first().copied()
            })
            .collect();
        assert!(
            parameters
                .iter()
                .all(|p| !p.kind.is_law() || ParameterKind::of_law(base.law()).contains(&p.kind)),
            "a parameter of another law than {}",
            base.law()
        );
        ParameterLayout {
            parameters,
            base,
            law_entries,
            members: Vec::new(),
        }
    }

    /// The entry of one law parameter for a fit with `settings`.
    fn law_parameter(settings: &ParameterSettings, param: LawParam) -> Parameter {
        Parameter {
            name: param.name().into(),
            kind: ParameterKind::Law(param),
            bounds: settings.bounds.of(param),
            step_tolerance: settings.tolerances.of(param),
            prior: None,
            nominal: 0.0,
        }
    }

    /// The parameters of a fit of `experiments` experiments with `settings`: the parameters of
    /// `settings.law` (α and γ for the paper's) except those `settings.hold` holds, then a
    /// trigger offset per experiment when `settings.fit_trigger` is on.
    pub fn for_fit(settings: &ParameterSettings, experiments: usize) -> Self {
        let mut base = Params::of_law(settings.law, &vec![0.0; settings.law.n_params()])
            .expect("the law's own parameter count");
        let mut p = Vec::new();
        for &param in settings.law.params() {
            match settings.hold.iter().find(|(k, _)| *k == param) {
                Some(&(_, v)) => base = base.with(param, v),
                None => p.push(Self::law_parameter(settings, param)),
            }
        }
        if settings.fit_trigger {
            p.extend((0..experiments).map(|e| Parameter {
                name: format!("t0[{e}]"),
                kind: ParameterKind::TriggerOffset { experiment: e },
                bounds: settings.trigger_bounds_us,
                step_tolerance: StepTolerance::Absolute(settings.tolerances.trigger_us),
                prior: None,
                nominal: 0.0,
            }));
        }
        ParameterLayout::of_law(base, p)
    }

    /// The parameters of a fit of experiments stating `stated` (one per member, the fit's
    /// order) with `settings`: [`ParameterLayout::for_fit`]'s, then the nuisances each
    /// [`NuisanceMode`](super::NuisanceMode) and each manifest make parameters (see the module
    /// docs and [`super::nuisances`]), with the members' readings. Bad statements (a zero sd,
    /// `--free rc` without a stated RC, shared gains whose priors disagree) are errors naming
    /// the experiment.
    pub fn for_members(
        settings: &ParameterSettings,
        stated: &[Stated],
    ) -> Result<Self, SettingsError> {
        let base = ParameterLayout::for_fit(settings, stated.len());
        let law_base = base.base;
        let (parameters, members) = NuisanceBuilder::new(settings, base.parameters, stated)
            .velocities()?
            .gains()?
            .rc()?
            .finish();
        let mut out = ParameterLayout::of_law(law_base, parameters);
        out.members = members;
        Ok(out)
    }

    /// The same parameters without priors (nuisances with a prior become free): the
    /// preliminary fit that estimates the noise from residuals.
    pub fn without_priors(&self) -> Self {
        let mut out = self.clone();
        for p in &mut out.parameters {
            p.prior = None;
        }
        out
    }

    /// Member `e`'s nuisances (default: stated velocity, ideal sensors).
    pub fn member(&self, e: usize) -> MemberNuisances {
        self.members.get(e).cloned().unwrap_or_default()
    }

    /// Member `e`'s reading at `x`.
    pub fn reading(&self, e: usize, x: &DVector<f64>) -> Reading {
        let Some(m) = self.members.get(e) else {
            return Reading::default();
        };
        Reading {
            velocity_m_s: m.velocity.map(|i| x[i]),
            gains: m.gains.iter().map(|g| g.at(x)).collect(),
            tau_us: m.rc.map(|r| r.at(x)),
        }
    }

    /// Whether any parameter has a prior (the data rows are then in noise units).
    pub fn has_priors(&self) -> bool {
        self.n_priors() > 0
    }

    /// Entries of the nuisance group `g`.
    pub fn group(&self, g: NuisanceGroup) -> Vec<usize> {
        (0..self.len())
            .filter(|&i| self.parameters[i].kind.group() == Some(g))
            .collect()
    }

    /// Number of parameters (entries of the vector).
    pub fn len(&self) -> usize {
        self.parameters.len()
    }

    /// Whether there is no parameter.
    pub fn is_empty(&self) -> bool {
        self.parameters.is_empty()
    }

    /// The parameters, by entry.
    pub fn iter(&self) -> std::slice::Iter<'_, Parameter> {
        self.parameters.iter()
    }

    /// The entry of `kind`, if the fit has it.
    pub fn index_of(&self, kind: ParameterKind) -> Option<usize> {
        self.parameters.iter().position(|p| p.kind == kind)
    }

    /// The law of the fit.
    pub fn law(&self) -> Law {
        self.base.law()
    }

    /// Per law parameter (slot order of [`Law::param_names`]): its entry, `None` when held.
    pub fn law_entries(&self) -> &[Option<usize>] {
        &self.law_entries
    }

    /// The fitted law parameters: `(slot, entry)`.
    pub fn fitted_law(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.law_entries
            .iter()
            .enumerate()
            .filter_map(|(q, e)| e.map(|e| (q, e)))
    }

    /// The sensitivity slot of a law parameter's kind (its place in [`Law::param_names`]).
    pub fn slot_of(&self, kind: ParameterKind) -> Option<usize> {
        ParameterKind::of_law(self.law())
            .iter()
            .position(|k| *k == kind)
    }

    /// The entries of the first two fitted law parameters, for the (α, γ)-shaped summaries
    /// (standard deviations, correlation, budget): with one fitted law parameter both are its
    /// entry; with none (every law parameter held: a profile point) the first entry, twice.
    /// Panics on an empty layout (the driver refuses to fit one).
    pub fn pair(&self) -> [usize; 2] {
        assert!(!self.is_empty(), "a fit has at least one parameter");
        let mut it = self.fitted_law().map(|(_, e)| e);
        let a = it.next().unwrap_or(0);
        [a, it.next().unwrap_or(a)]
    }

    /// The entry of α (the paper's law: always), if fitted.
    pub fn alpha_entry(&self) -> Option<usize> {
        self.index_of(ParameterKind::Law(LawParam::Alpha))
    }

    /// The entry of γ, if fitted.
    pub fn gamma_entry(&self) -> Option<usize> {
        self.index_of(ParameterKind::Law(LawParam::Gamma))
    }

    /// The entry of α. Panics when α is not fitted (see [`ParameterLayout::alpha_entry`]).
    pub fn alpha(&self) -> usize {
        self.alpha_entry().expect("alpha is a fitted parameter")
    }

    /// The entry of γ. Panics when γ is not fitted (see [`ParameterLayout::gamma_entry`]).
    pub fn gamma(&self) -> usize {
        self.gamma_entry().expect("gamma is a fitted parameter")
    }

    /// The entry of the trigger offset of experiment `experiment`, if fitted.
    pub fn trigger(&self, experiment: usize) -> Option<usize> {
        self.index_of(ParameterKind::TriggerOffset { experiment })
    }

    /// The entry of the impact velocity of experiment `experiment`, if fitted.
    pub fn velocity(&self, experiment: usize) -> Option<usize> {
        self.members.get(experiment).and_then(|m| m.velocity)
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

    /// The law and its parameters at a parameter vector (held ones at their values).
    pub fn params(&self, x: &DVector<f64>) -> Params {
        let mut theta = self.base.theta().to_vec();
        for (q, e) in self.fitted_law() {
            theta[q] = x[e];
        }
        self.base.with_theta(&theta)
    }

    /// The law's parameters held fixed (the dashpot's α and [`ParameterSettings::hold`]'s), with
    /// the law.
    pub fn base(&self) -> Params {
        self.base
    }

    /// The parameter vector of the law's parameters `p` and the trigger offsets `t0` by
    /// experiment (missing ones are 0; ignored without trigger offsets).
    pub fn vector(&self, p: Params, t0: &[f64]) -> DVector<f64> {
        DVector::from_iterator(
            self.len(),
            self.parameters.iter().map(|q| match q.kind {
                ParameterKind::Law(param) => p.value(param),
                ParameterKind::TriggerOffset { experiment } => {
                    t0.get(experiment).copied().unwrap_or(0.0)
                }
                _ => q.nominal,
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
        let (r, rows) = self.prior_rows(x);
        let mut j = DMatrix::zeros(rows.len(), self.len());
        for (row, (i, d)) in rows.into_iter().enumerate() {
            j[(row, i)] = d;
        }
        (r, j)
    }

    /// [`ParameterLayout::prior_residuals`] with each prior row as the column it depends on
    /// and its derivative there (`1/σ`).
    pub fn prior_rows(&self, x: &DVector<f64>) -> (DVector<f64>, Vec<(usize, f64)>) {
        self.check(x);
        let with: Vec<(usize, Prior)> = self
            .parameters
            .iter()
            .enumerate()
            .filter_map(|(i, p)| p.prior.map(|q| (i, q)))
            .collect();
        let r = DVector::from_iterator(
            with.len(),
            with.iter().map(|(i, q)| (x[*i] - q.mean) / q.std),
        );
        (r, with.iter().map(|(i, q)| (*i, 1.0 / q.std)).collect())
    }

    /// The columns of a fit of `members` experiments split into shared ones and each
    /// experiment's own (its trigger offset, velocity, gains and RC), for the block-arrow
    /// normal equations; with `arrow` false every column shared (dense).
    pub fn partition(&self, members: usize, arrow: bool) -> Partition {
        if !arrow {
            return Partition::dense(self.len(), members);
        }
        let mut shared = Vec::new();
        let mut locals = vec![Vec::new(); members];
        for (i, p) in self.parameters.iter().enumerate() {
            let own = match p.kind {
                ParameterKind::Law(_) => None,
                ParameterKind::TriggerOffset { experiment }
                | ParameterKind::Velocity { experiment } => Some(experiment),
                ParameterKind::Gain { experiment, .. } | ParameterKind::Rc { experiment } => {
                    experiment
                }
            };
            match own.filter(|&e| e < members) {
                Some(e) => locals[e].push(i),
                None => shared.push(i),
            }
        }
        Partition {
            n: self.len(),
            shared,
            locals,
        }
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
        let s = ParameterSettings {
            fit_trigger: true,
            ..Default::default()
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
        let plain = ParameterLayout::for_fit(&ParameterSettings::default(), 2);
        assert_eq!(plain.len(), 2);
        assert_eq!(plain.trigger(0), None);
        // No priors: no prior residuals.
        assert_eq!(l.prior_residuals(&x).0.len(), 0);
    }

    #[test]
    fn priors_add_one_residual_each() {
        let mut p: Vec<Parameter> = ParameterLayout::for_fit(&ParameterSettings::default(), 1)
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

//! What a fit knows of its own uncertainty: every recorded sample's influence on the estimate
//! ([`mod@influence`]), the sandwich covariance with a HAC residual covariance ([`uncertainty`]),
//! the diagnostics of a fitted recording — nuisance estimates, the uncertainty budget and
//! the goodness of fit ([`diagnostics`]; `docs/model.md` §7–8) — and the covariance a fit would
//! report on a recording of a known noise model ([`expected`], §14).

pub mod diagnostics;
pub mod expected;
pub mod influence;
pub mod uncertainty;

pub use diagnostics::{
    budget, goodness_of_fit, has_nuisances, nuisance_estimates, Budget, BudgetLine, GoodnessOfFit,
    NuisanceEstimates,
};
pub use influence::influence;
pub use uncertainty::{
    sandwich_with_priors, Block, CovarianceMethod, NumericalBudget, Uncertainty,
    UncertaintySettings,
};

//! The fit's parameter vector (`docs/model.md` §7, "Optimiser"; §8 for the nuisances): what each
//! entry is ([`kinds`]), one entry and an estimate of it ([`entry`]), what a fit is told about
//! its parameters ([`settings`]), the nuisances a manifest makes parameters ([`nuisances`]) and
//! the whole vector ([`layout`], [`ParameterLayout`]).

pub mod entry;
pub mod kinds;
pub mod layout;
pub mod nuisances;
pub mod settings;

pub use entry::{
    bound_side, BoundSide, Estimate, MemberNuisances, Parameter, Prior, StepTolerance, Value,
};
pub use kinds::{NuisanceGroup, NuisanceMode, ParameterKind};
pub use layout::{describe, ParameterLayout};
pub use settings::{Bounds, ParameterSettings, StepTolerances, DEFAULT_TRIGGER_BOUNDS_US};

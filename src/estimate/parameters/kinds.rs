//! What each entry of a fit's parameter vector is ([`ParameterKind`]), the nuisance groups of
//! the uncertainty budget ([`NuisanceGroup`]) and how a group is treated ([`NuisanceMode`]);
//! the nuisances are those of `docs/model.md` §8.

use crate::chain::law::{Law, LawParam};
use serde::Serialize;

/// What a parameter is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ParameterKind {
    /// A parameter of the dissipation law (α, γ, τ).
    Law(LawParam),
    /// The trigger offset t₀ (µs) of one experiment.
    TriggerOffset {
        /// The experiment's index in the fit.
        experiment: usize,
    },
    /// The impact velocity (m/s) of one experiment.
    Velocity {
        /// The experiment's index in the fit.
        experiment: usize,
    },
    /// The gain (dimensionless; the sensor reads `g_n F_n`) of one sensor in one experiment.
    Gain {
        /// The sensor bead.
        bead: usize,
        /// The experiment's index in the fit (`None`: shared by every experiment that records
        /// that bead, `ParameterSettings::shared_gains`).
        experiment: Option<usize>,
    },
    /// The sensors' RC time constant τ (µs) of one experiment.
    Rc {
        /// The experiment's index in the fit (`None`: shared by all).
        experiment: Option<usize>,
    },
}

impl ParameterKind {
    /// Whether this is a nuisance (anything but a dissipation law's parameter).
    pub fn is_nuisance(&self) -> bool {
        !self.is_law()
    }

    /// Whether this is a dissipation law's parameter (α, γ or τ).
    pub fn is_law(&self) -> bool {
        matches!(self, ParameterKind::Law(_))
    }

    /// The law parameter, if it is one.
    pub fn law_param(&self) -> Option<LawParam> {
        match self {
            ParameterKind::Law(p) => Some(*p),
            _ => None,
        }
    }

    /// The parameters of `law`, in its slot order.
    pub fn of_law(law: Law) -> Vec<ParameterKind> {
        law.params()
            .iter()
            .map(|&p| ParameterKind::Law(p))
            .collect()
    }

    /// The nuisance group of the uncertainty budget (`None` for the law's parameters).
    pub fn group(&self) -> Option<NuisanceGroup> {
        match self {
            ParameterKind::Law(_) => None,
            ParameterKind::TriggerOffset { .. } => Some(NuisanceGroup::Trigger),
            ParameterKind::Velocity { .. } => Some(NuisanceGroup::Velocity),
            ParameterKind::Gain { .. } => Some(NuisanceGroup::Gains),
            ParameterKind::Rc { .. } => Some(NuisanceGroup::Rc),
        }
    }
}

/// The nuisance groups (the rows of the uncertainty budget and the names of `--fix`/`--free`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum NuisanceGroup {
    /// The impact velocity of each experiment.
    Velocity,
    /// The sensor gains.
    Gains,
    /// The sensors' RC time constant.
    Rc,
    /// The trigger offsets (only via `fit_trigger`; not a `--fix`/`--free` name).
    Trigger,
}

/// How a nuisance group is treated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum NuisanceMode {
    /// As the manifest says (default): a stated standard uncertainty makes it a parameter with
    /// that Gaussian prior, none holds it fixed at the stated value.
    #[default]
    Manifest,
    /// Held at the manifest's value (`--fix`).
    Fixed,
    /// A parameter without a prior (`--free`), started at the manifest's value.
    Free,
}

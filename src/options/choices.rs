//! The named values of the options that choose (`--law`, `--solver`, `--covariance`,
//! `--baseline`, `--fix`/`--free`, `--numerical-budget`, `--protocol`, `--material`): each
//! value's name, aliases and help, in one table per type ([`Choice`]).

use crate::chain::law::Law;
use crate::chain::material::Material;
use crate::estimate::inference::{CovarianceMethod, NumericalBudget};
use crate::estimate::parameters::NuisanceGroup;
use crate::estimate::studies::batch::Protocol;
use crate::estimate::studies::design::DesignTarget;
use crate::estimate::{SolverKind, Structure};
use crate::io::did_you_mean;
use crate::signal::baseline::BaselineRule;

/// One named value: its name, other accepted spellings and what it means.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChoiceDoc {
    /// The name (what the help shows and the JSON writes).
    pub name: &'static str,
    /// Other spellings accepted.
    pub aliases: &'static [&'static str],
    /// What it means.
    pub help: &'static str,
}

impl ChoiceDoc {
    /// Whether `s` names it (case-insensitive; name or alias).
    pub fn names(&self, s: &str) -> bool {
        self.name.eq_ignore_ascii_case(s) || self.aliases.iter().any(|a| a.eq_ignore_ascii_case(s))
    }
}

/// A type whose values an option names ([`ChoiceDoc`] `i` describes `all()[i]`).
pub trait Choice: Copy + PartialEq + 'static {
    /// Every value.
    fn all() -> &'static [Self];
    /// Their names, in the same order.
    fn docs() -> &'static [ChoiceDoc];

    /// The name of this value.
    fn choice_name(self) -> &'static str {
        let i = Self::all()
            .iter()
            .position(|v| *v == self)
            .expect("every value is listed");
        Self::docs()[i].name
    }
}

/// The index of the choice `s` names in `docs`, else an error for option `option` with a "did
/// you mean" and the names there are.
pub fn find_choice(option: &str, docs: &[ChoiceDoc], s: &str) -> Result<usize, String> {
    let t = s.trim();
    docs.iter().position(|d| d.names(t)).ok_or_else(|| {
        let names = choice_names(docs);
        let hint = did_you_mean(t, &names)
            .map(|h| format!(" (did you mean '{h}'?)"))
            .unwrap_or_default();
        format!(
            "`{option}` = '{s}' is not allowed{hint} (expected one of: {})",
            names.join(", ")
        )
    })
}

/// The names of `docs`.
pub fn choice_names(docs: &[ChoiceDoc]) -> Vec<&'static str> {
    docs.iter().map(|d| d.name).collect()
}

macro_rules! choice {
    ($ty:ty, [$($value:expr => $name:expr $(, [$($alias:literal),*])? ; $help:literal),+ $(,)?]) => {
        impl Choice for $ty {
            fn all() -> &'static [Self] {
                const ALL: &[$ty] = &[$($value),+];
                ALL
            }
            fn docs() -> &'static [ChoiceDoc] {
                const DOCS: &[ChoiceDoc] =
                    &[$(ChoiceDoc { name: $name, aliases: &[$($($alias),*)?], help: $help }),+];
                DOCS
            }
        }
    };
}

choice!(Law, [
    Law::Laplacian => Law::Laplacian.name(); "the paper's Eq. (1): a power of the velocity Laplacian, θ = (α, γ)",
    Law::Contact => Law::Contact.name(); "a power of each contact's compression rate, equal and opposite on its two beads, θ = (α, γ)",
    Law::Dashpot => Law::Dashpot.name(); "linear dashpots between touching neighbours (α = 1), θ = (γ)",
    Law::KuwabaraKono => Law::KuwabaraKono.name(); "viscoelastic Hertz contacts (Kuwabara–Kono), θ = (τ in µs)",
]);

choice!(SolverKind, [
    SolverKind::GaussNewton => "gn", ["gauss-newton", "gauss_newton"]; "bounded Gauss–Newton with a line search",
    SolverKind::Lbfgs => "lbfgs", ["l-bfgs"]; "L-BFGS on box-transformed parameters",
]);

choice!(Structure, [
    Structure::Auto => "auto"; "block-arrow for several experiments, dense for one",
    Structure::Dense => "dense"; "dense P × P normal equations and covariance",
    Structure::Arrow => "arrow", ["block-arrow"]; "each experiment's own parameters in its own blocks, the shared ones by a Schur complement",
]);

choice!(DesignTarget, [
    DesignTarget::Alpha => "alpha"; "the predicted sd of α",
    DesignTarget::Gamma => "gamma"; "the predicted sd of γ",
    DesignTarget::Det => "det", ["d-optimal"]; "the determinant of the predicted covariance of the law's parameters (D-optimality)",
]);

choice!(CovarianceMethod, [
    CovarianceMethod::Hac => "hac"; "AR(1)-prewhitened Newey–West with Andrews' bandwidth",
    CovarianceMethod::White => "white"; "independent samples (right for white noise only)",
]);

choice!(BaselineRule, [
    BaselineRule::PrePulse => "pre-pulse", ["prepulse", "pre_pulse"]; "subtract each sensor's mean before its window (t_peak − 3 rise times; at least 20 samples, else 0 and the report says so)",
    BaselineRule::None => "none", ["off"]; "trust the recording's zero",
]);

choice!(NuisanceGroup, [
    NuisanceGroup::Velocity => "velocity"; "the impact velocity of each experiment",
    NuisanceGroup::Gains => "gains"; "the sensor gains",
    NuisanceGroup::Rc => "rc"; "the sensors' RC time constant",
]);

choice!(NumericalBudget, [
    NumericalBudget::Auto => "auto"; "in fits with velocity, gain or RC parameters",
    NumericalBudget::Always => "always"; "in every fit",
    NumericalBudget::Never => "never"; "never (the budget's `numerical` is then null)",
]);

choice!(Protocol, [
    Protocol::Joint => "joint"; "all sensors in one fit per experiment",
    Protocol::Paper => "paper", ["both"]; "also the paper's protocol beside it (one fit per sensor at four sensors spread along the chain, averaged)",
]);

/// A material preset of `--material`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Preset {
    /// Steel ([`Material::steel`]).
    Steel,
    /// PTFE ([`Material::ptfe`]).
    Ptfe,
    /// Brass ([`Material::brass`]).
    Brass,
}

impl Preset {
    /// The material.
    pub fn material(self) -> Material {
        match self {
            Preset::Steel => Material::steel(),
            Preset::Ptfe => Material::ptfe(),
            Preset::Brass => Material::brass(),
        }
    }
}

choice!(Preset, [
    Preset::Steel => "steel"; "steel beads (0.45 g at R = 2.38 mm, 193 GPa, ν 0.30)",
    Preset::Ptfe => "ptfe", ["teflon"]; "PTFE beads (0.123 g, 1.46 GPa, ν 0.46)",
    Preset::Brass => "brass"; "brass beads (0.48 g, 103 GPa, ν 0.34)",
]);

#[cfg(test)]
mod tests {
    use super::*;

    fn check<C: Choice + std::fmt::Debug>() {
        assert_eq!(C::all().len(), C::docs().len());
        for (v, d) in C::all().iter().zip(C::docs()) {
            assert_eq!(v.choice_name(), d.name, "{v:?}");
            assert_eq!(
                find_choice("x", C::docs(), &d.name.to_uppercase()),
                Ok(C::all().iter().position(|w| w == v).unwrap())
            );
        }
    }

    #[test]
    fn every_choice_is_named_once() {
        check::<Law>();
        check::<SolverKind>();
        check::<Structure>();
        check::<DesignTarget>();
        check::<CovarianceMethod>();
        check::<BaselineRule>();
        check::<NuisanceGroup>();
        check::<NumericalBudget>();
        check::<Protocol>();
        check::<Preset>();
        for law in Law::ALL {
            assert_eq!(law.choice_name(), law.name());
        }
        let e = find_choice("law", Law::docs(), "laplacain").unwrap_err();
        assert!(e.contains("did you mean 'laplacian'"), "{e}");
        assert_eq!(find_choice("solver", SolverKind::docs(), "L-BFGS"), Ok(1));
    }
}

//! The parameters θ of the dissipation laws, declared once: [`LawParam`] names one, its
//! [`LawParamSpec`] (from [`LawParam::spec`]) says everything the rest of granfit shows or
//! assumes of it — its name (JSON key, Python keyword and attribute, CLI flag `--<name>` with
//! `-` for `_`), symbol, unit, column header, the default box of a fit, the start flag, the
//! convergence and finite-difference steps, the start scan's grid and the value a law without
//! it holds it at. [`Law::params`] lists a law's parameters in slot order (the order of the
//! sensitivity slots, `docs/model.md`, "Dissipation laws"); [`Params`] is a law with values.
//!
//! | name | symbol | unit | laws | default box |
//! |---|---|---|---|---|
//! | `alpha` | α | 1 | laplacian, contact (the dashpot holds α = 1) | [0.5, 3] |
//! | `gamma` | γ | mm/ms² per (mm/ms)^α | laplacian, contact, dashpot | [−50, −1e-6] (γ < 0 dissipates) |
//! | `tau_us` | τ | µs | kuwabara-kono | [0, 10] |

use super::laws::Law;
use serde::{Deserialize, Serialize};

/// One parameter of a dissipation law (see the module docs for the table).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LawParam {
    /// The dissipation exponent α (laplacian, contact).
    Alpha,
    /// The dissipation prefactor γ, mm/ms² per (mm/ms)^α (laplacian, contact, dashpot).
    Gamma,
    /// Kuwabara–Kono's viscous time τ, µs.
    Tau,
}

/// A step in a parameter: absolute, or relative to the value with a floor under it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub enum StepSize {
    /// `this`.
    Absolute(f64),
    /// `factor · max(|θ|, floor)`.
    Relative {
        /// Multiplies the value.
        factor: f64,
        /// Smallest value the factor multiplies.
        floor: f64,
    },
}

impl StepSize {
    /// The step at θ = `value`.
    pub fn at(&self, value: f64) -> f64 {
        match *self {
            StepSize::Absolute(t) => t,
            StepSize::Relative { factor, floor } => factor * value.abs().max(floor),
        }
    }
}

/// The values the start scan of a fit tries for a parameter, within the fit's box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ScanGrid {
    /// `first · 2^k`, k = 0…7, those inside the box (when at least three are), else
    /// [`ScanGrid::Spread`].
    Doubling {
        /// The first value.
        first: f64,
    },
    /// Eight points over the box: geometric when both bounds have one sign, else even.
    Spread,
}

/// What a law parameter is (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawParamSpec {
    /// The parameter.
    pub param: LawParam,
    /// Its name: JSON key (with `<name>_std`, `<name>_bound`), Python keyword and attribute,
    /// CLI flag `--<name>` with `-` for `_`.
    pub name: &'static str,
    /// Its symbol in text and figures.
    pub symbol: &'static str,
    /// Its unit (empty for a pure number).
    pub unit: &'static str,
    /// Its row header in text tables (`α`, `τ (µs)`).
    pub header: &'static str,
    /// Its column header of `value ± sd` cells (`α ± sd`, `τ ± sd (µs)`).
    pub column: &'static str,
    /// What follows a value of it in labels (` µs` for τ; empty where the unit is 1 or too
    /// long for a legend).
    pub label_unit: &'static str,
    /// What it is, for help texts.
    pub description: &'static str,
    /// The name of its start option (`alpha0`: `--alpha0` and Python's `alpha0=`).
    pub start_name: &'static str,
    /// The default box of a fit, `(lo, hi)`.
    pub bounds: (f64, f64),
    /// The value the start scan holds it at while it scans another parameter (α: the paper's
    /// common exponent 1.75), and a typical value.
    pub typical: f64,
    /// The values the start scan tries when it scans this parameter.
    pub scan: ScanGrid,
    /// Whether the start scan's grid is one-signed in this parameter's sign (γ < 0, τ > 0), so
    /// that the best point can be refined by a parabola in `ln|θ|`.
    pub log_scan: bool,
    /// The sign of its dissipative values (−1 for γ): the log scan refines `ln(sign · θ)`, and
    /// finite differences step this way.
    pub sign: f64,
    /// The value a law without this parameter holds it at (α = 1: linear; γ = 0, τ = 0: no
    /// damping).
    pub neutral: f64,
    /// A fit's step in it counts as converged below this (default of the fit settings).
    pub xtol: StepSize,
    /// The forward-difference step of the Jacobian where the sensitivities do not exist, taken
    /// towards [`LawParamSpec::sign`].
    pub fd_step: StepSize,
}

const ALPHA: LawParamSpec = LawParamSpec {
    param: LawParam::Alpha,
    name: "alpha",
    symbol: "α",
    unit: "",
    header: "α",
    column: "α ± sd",
    label_unit: "",
    description: "dissipation exponent α > 0",
    start_name: "alpha0",
    bounds: (0.5, 3.0),
    typical: 1.75,
    scan: ScanGrid::Spread,
    log_scan: false,
    sign: 1.0,
    neutral: 1.0,
    xtol: StepSize::Absolute(1e-4),
    fd_step: StepSize::Absolute(1e-2),
};

const GAMMA: LawParamSpec = LawParamSpec {
    param: LawParam::Gamma,
    name: "gamma",
    symbol: "γ",
    unit: "mm/ms² per (mm/ms)^α",
    header: "γ",
    column: "γ ± sd",
    label_unit: "",
    description: "dissipation prefactor γ, mm/ms² per (mm/ms)^α; < 0 dissipates",
    start_name: "gamma0",
    bounds: (-50.0, -1e-6),
    typical: -5.0,
    scan: ScanGrid::Doubling { first: -0.25 },
    log_scan: true,
    sign: -1.0,
    neutral: 0.0,
    xtol: StepSize::Relative {
        factor: 1e-4,
        floor: 1e-3,
    },
    fd_step: StepSize::Relative {
        factor: 1e-2,
        floor: 1e-2,
    },
};

const TAU: LawParamSpec = LawParamSpec {
    param: LawParam::Tau,
    name: "tau_us",
    symbol: "τ",
    unit: "µs",
    header: "τ (µs)",
    column: "τ ± sd (µs)",
    label_unit: " µs",
    description: "Kuwabara–Kono's viscous time τ ≥ 0, µs",
    start_name: "tau0_us",
    bounds: (0.0, 10.0),
    typical: 0.2,
    scan: ScanGrid::Doubling { first: 0.02 },
    log_scan: true,
    sign: 1.0,
    neutral: 0.0,
    xtol: StepSize::Relative {
        factor: 1e-4,
        floor: 1e-3,
    },
    fd_step: StepSize::Relative {
        factor: 1e-2,
        floor: 0.01,
    },
};

impl LawParam {
    /// Every law parameter.
    pub const ALL: [LawParam; 3] = [LawParam::Alpha, LawParam::Gamma, LawParam::Tau];

    /// What the parameter is.
    pub const fn spec(self) -> &'static LawParamSpec {
        match self {
            LawParam::Alpha => &ALPHA,
            LawParam::Gamma => &GAMMA,
            LawParam::Tau => &TAU,
        }
    }

    /// Its name (`alpha`, `gamma`, `tau_us`).
    pub const fn name(self) -> &'static str {
        self.spec().name
    }

    /// Its symbol (`α`, `γ`, `τ`).
    pub const fn symbol(self) -> &'static str {
        self.spec().symbol
    }

    /// The parameter of a name (as [`LawParam::name`] spells it).
    pub fn of_name(name: &str) -> Option<LawParam> {
        LawParam::ALL.into_iter().find(|p| p.name() == name)
    }

    /// Every parameter's name.
    pub fn names() -> [&'static str; 3] {
        LawParam::ALL.map(LawParam::name)
    }

    /// `<name>_std`, the JSON key of its standard error.
    pub fn std_key(self) -> String {
        format!("{}_std", self.name())
    }

    /// Whether `v` is a value the model can use (finite; α > 0; τ ≥ 0; γ of either sign: γ > 0
    /// feeds energy in, and is allowed).
    pub fn allows(self, v: f64) -> bool {
        v.is_finite()
            && match self {
                LawParam::Alpha => v > 0.0,
                LawParam::Gamma => true,
                LawParam::Tau => v >= 0.0,
            }
    }

    /// What [`LawParam::allows`] expects, for error messages.
    pub fn expected(self) -> &'static str {
        match self {
            LawParam::Alpha => "a finite exponent > 0",
            LawParam::Gamma => "a finite prefactor; < 0 dissipates",
            LawParam::Tau => "a finite viscous time >= 0 µs",
        }
    }
}

impl std::fmt::Display for LawParam {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Most parameters a law has (the sensitivity slots of θ).
pub const MAX_LAW_PARAMS: usize = 2;

/// A law and the values of its parameters θ, in slot order ([`Law::params`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Params {
    law: Law,
    /// θ in slot order; the slots past the law's parameters are 0.
    theta: [f64; MAX_LAW_PARAMS],
}

/// A parameter value the model cannot use, or a θ of the wrong length.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamsError {
    /// A value outside what the parameter allows ([`LawParam::allows`]).
    #[error("{} = {value} is not allowed (expected {})", .param.name(), .param.expected())]
    Value {
        /// The parameter.
        param: LawParam,
        /// Its value.
        value: f64,
    },
    /// θ of another length than the law's parameters.
    #[error("law {law} has {expected} parameter(s) ({names}), got {got}")]
    Count {
        /// The law.
        law: Law,
        /// Its number of parameters.
        expected: usize,
        /// Their names, comma separated.
        names: String,
        /// The number given.
        got: usize,
    },
}

impl Params {
    /// The paper's law with (α, γ).
    pub const fn new(alpha: f64, gamma: f64) -> Self {
        Params {
            law: Law::Laplacian,
            theta: [alpha, gamma],
        }
    }

    /// `law` with its parameters θ in slot order ([`Law::params`]).
    pub fn of_law(law: Law, theta: &[f64]) -> Result<Self, ParamsError> {
        if theta.len() != law.n_params() {
            return Err(ParamsError::Count {
                law,
                expected: law.n_params(),
                names: law.param_names().join(", "),
                got: theta.len(),
            });
        }
        let mut p = Params {
            law,
            theta: [0.0; MAX_LAW_PARAMS],
        };
        p.theta[..theta.len()].copy_from_slice(theta);
        Ok(p)
    }

    /// `law` with each of its parameters at its [`LawParamSpec::typical`] value.
    pub fn typical(law: Law) -> Self {
        let theta: Vec<f64> = law.params().iter().map(|p| p.spec().typical).collect();
        Params::of_law(law, &theta).expect("one value per parameter")
    }

    /// The law.
    pub fn law(&self) -> Law {
        self.law
    }

    /// θ, the law's parameters in slot order.
    pub fn theta(&self) -> &[f64] {
        &self.theta[..self.law.n_params()]
    }

    /// The value of `param` if the law has it.
    pub fn get(&self, param: LawParam) -> Option<f64> {
        self.law.slot(param).map(|q| self.theta[q])
    }

    /// The value of `param`: the law's, or the value a law without it holds it at
    /// ([`LawParamSpec::neutral`]: the dashpot's α = 1).
    pub fn value(&self, param: LawParam) -> f64 {
        self.get(param).unwrap_or(param.spec().neutral)
    }

    /// The same law with `param` at `v` (unchanged if the law does not have it).
    pub fn with(&self, param: LawParam, v: f64) -> Self {
        let mut p = *self;
        if let Some(q) = self.law.slot(param) {
            p.theta[q] = v;
        }
        p
    }

    /// The same law with θ replaced (entries past the law's parameters are ignored; missing
    /// ones keep their value).
    pub fn with_theta(&self, theta: &[f64]) -> Self {
        let mut p = *self;
        for (q, v) in theta.iter().take(self.law.n_params()).enumerate() {
            p.theta[q] = *v;
        }
        p
    }

    /// `(parameter, value)` in slot order.
    pub fn iter(&self) -> impl Iterator<Item = (LawParam, f64)> + '_ {
        self.law
            .params()
            .iter()
            .copied()
            .zip(self.theta().iter().copied())
    }

    /// Every parameter the law uses is one the model can use ([`LawParam::allows`]).
    pub fn validate(&self) -> Result<(), ParamsError> {
        let bad = self.iter().find(|(p, v)| !p.allows(*v));
        match bad {
            Some((param, value)) => Err(ParamsError::Value { param, value }),
            None => Ok(()),
        }
    }

    /// The law's parameters as a legend, `decimals` each: `(α, γ) = (1.81, -5.58)`,
    /// `γ = -5.580`, `τ = 0.180 µs`.
    pub fn label_with(&self, decimals: usize) -> String {
        let d = decimals;
        match self.theta() {
            [v] => {
                let s = self.law.params()[0].spec();
                format!("{} = {v:.d$}{}", s.symbol, s.label_unit)
            }
            theta => {
                let symbols: Vec<&str> = self.law.params().iter().map(|p| p.symbol()).collect();
                let values: Vec<String> = theta.iter().map(|v| format!("{v:.d$}")).collect();
                format!("({}) = ({})", symbols.join(", "), values.join(", "))
            }
        }
    }

    /// [`Params::label_with`] with two decimals for two parameters, three for one.
    pub fn label(&self) -> String {
        self.label_with(if self.law.n_params() > 1 { 2 } else { 3 })
    }

    /// The law's parameters as `name = value` pairs (`alpha = 1.8, gamma = -5.6`).
    pub fn describe(&self) -> String {
        self.iter()
            .map(|(p, v)| format!("{} = {v}", p.name()))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// Written as `{"alpha", "gamma", "tau_us", "law"}`: every parameter's [`Params::value`].
impl Serialize for Params {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mut m = s.serialize_struct("Params", 4)?;
        m.serialize_field("alpha", &self.value(LawParam::Alpha))?;
        m.serialize_field("gamma", &self.value(LawParam::Gamma))?;
        m.serialize_field("tau_us", &self.value(LawParam::Tau))?;
        m.serialize_field("law", &self.law)?;
        m.end()
    }
}

/// Read from what [`Serialize`] writes: the law's own parameters give θ.
impl<'de> serde::Deserialize<'de> for Params {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(serde::Deserialize)]
        struct Written {
            alpha: f64,
            gamma: f64,
            tau_us: f64,
            law: Law,
        }
        let w = Written::deserialize(d)?;
        let mut theta = [0.0; MAX_LAW_PARAMS];
        for (slot, p) in theta.iter_mut().zip(w.law.params()) {
            *slot = match p {
                LawParam::Alpha => w.alpha,
                LawParam::Gamma => w.gamma,
                LawParam::Tau => w.tau_us,
            };
        }
        // As written (not validated again): a report's base may hold any value it was fitted at.
        Ok(Params { law: w.law, theta })
    }
}

impl Law {
    /// The law's parameters θ, in slot order.
    pub const fn params(&self) -> &'static [LawParam] {
        match self {
            Law::Laplacian | Law::Contact => &[LawParam::Alpha, LawParam::Gamma],
            Law::Dashpot => &[LawParam::Gamma],
            Law::KuwabaraKono => &[LawParam::Tau],
        }
    }

    /// The slot of `param` in the law, if it has it.
    pub fn slot(&self, param: LawParam) -> Option<usize> {
        self.params().iter().position(|p| *p == param)
    }

    /// Whether the law has `param`.
    pub fn has(&self, param: LawParam) -> bool {
        self.slot(param).is_some()
    }

    /// The names of the law's parameters θ, in slot order (JSON keys: each also has a
    /// `<name>_std`).
    pub fn param_names(&self) -> Vec<&'static str> {
        self.params().iter().map(|p| p.name()).collect()
    }

    /// Number of parameters θ (1 or 2).
    pub const fn n_params(&self) -> usize {
        self.params().len()
    }

    /// Whether the law's parameters are (α, γ) (the paper's protocol, pooled fits, Table I and
    /// the D/Δ scan combine or map them).
    pub fn is_alpha_gamma(&self) -> bool {
        self.params() == [LawParam::Alpha, LawParam::Gamma]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn theta_round_trips_for_every_law() {
        for law in Law::ALL {
            let theta: Vec<f64> = (0..law.n_params()).map(|q| 0.3 + q as f64).collect();
            let p = Params::of_law(law, &theta).unwrap();
            assert_eq!(p.theta(), theta.as_slice(), "{law}");
            assert_eq!(Law::from_name(law.name()), Some(law));
            for (q, param) in law.params().iter().enumerate() {
                assert_eq!(p.get(*param), Some(theta[q]));
                assert_eq!(LawParam::of_name(param.name()), Some(*param));
            }
        }
        assert_eq!(
            Params::of_law(Law::Dashpot, &[-2.0])
                .unwrap()
                .value(LawParam::Alpha),
            1.0
        );
        assert!(Params::of_law(Law::Contact, &[1.0]).is_err());
    }

    #[test]
    fn validation_names_the_parameter() {
        let e = Params::new(-1.0, -5.0).validate().unwrap_err();
        assert_eq!(
            e.to_string(),
            "alpha = -1 is not allowed (expected a finite exponent > 0)"
        );
        let k = Params::of_law(Law::KuwabaraKono, &[-0.1]).unwrap();
        assert!(k
            .validate()
            .unwrap_err()
            .to_string()
            .starts_with("tau_us = -0.1"));
        assert!(Params::new(1.8, 3.0).validate().is_ok());
    }

    #[test]
    fn every_default_box_allows_its_typical_value() {
        for p in LawParam::ALL {
            let s = p.spec();
            assert_eq!(s.param, p);
            assert!(s.bounds.0 < s.bounds.1, "{p}");
            assert!(
                s.typical >= s.bounds.0 && s.typical <= s.bounds.1,
                "{p}: {}",
                s.typical
            );
            assert!(p.allows(s.typical) && p.allows(s.neutral), "{p}");
        }
    }
}

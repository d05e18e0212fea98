//! A setting the library cannot use: [`SettingsError`], what every `validate` of a settings
//! struct returns (objective, parameters, solver, uncertainty, scans, profiles). Each variant
//! names the setting and says what was expected; the command line and Python translate the
//! name into their spelling of the option that set it.

use crate::chain::law::{Law, LawParam};
use crate::limits::LimitError;

/// A setting outside what it may be (see the module docs).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SettingsError {
    /// A number outside its range.
    #[error("{name} = {value} (expected {expected})")]
    Value {
        /// The setting.
        name: String,
        /// Its value, as written.
        value: String,
        /// What it may be.
        expected: String,
    },
    /// A box `[lo, hi]` that is empty, not finite, or outside what its parameter allows.
    #[error("{name} [{lo}, {hi}]{unit} (expected {expected}, finite)")]
    Bounds {
        /// What is bounded (`alpha bounds`, `gain bounds`).
        name: String,
        /// The lower bound.
        lo: f64,
        /// The upper bound.
        hi: f64,
        /// ` µs` for a time, else empty.
        unit: &'static str,
        /// The rule (`0 < lo < hi`).
        expected: &'static str,
    },
    /// A size beyond the limits of [`crate::limits`].
    #[error(transparent)]
    Limit(#[from] LimitError),
    /// The polish tolerance is looser than the loop's.
    #[error(
        "final_rtol = {final_rtol} is looser than rtol = {rtol} (expected final_rtol <= rtol)"
    )]
    FinalRtol {
        /// The loop's tolerance.
        rtol: f64,
        /// The polish tolerance.
        final_rtol: f64,
    },
    /// A start of another law than the fit's.
    #[error("start is of law {start} but the fit's law is {law}")]
    StartLaw {
        /// The start's law.
        start: Law,
        /// The fit's law.
        law: Law,
    },
    /// A start outside the bounds.
    #[error("start ({values}) is outside the bounds {bounds}")]
    StartOutside {
        /// `alpha 4, gamma -5`.
        values: String,
        /// `alpha [0.5, 3], gamma [-50, -0.000001]`.
        bounds: String,
    },
    /// A trigger start outside the trigger bounds.
    #[error("trigger start {value} µs is outside the trigger bounds [{lo}, {hi}] µs")]
    TriggerStart {
        /// The start (µs).
        value: f64,
        /// The lower bound (µs).
        lo: f64,
        /// The upper bound (µs).
        hi: f64,
    },
    /// Not one trigger start per experiment.
    #[error("{given} trigger starts for {experiments} experiments (expected one per experiment)")]
    TriggerStarts {
        /// Starts given.
        given: usize,
        /// Experiments in the fit.
        experiments: usize,
    },
    /// A held parameter the law does not have.
    #[error("hold: {param:?} is not a parameter of law {law} (expected one of {names})")]
    HoldForeign {
        /// The parameter.
        param: LawParam,
        /// The fit's law.
        law: Law,
        /// The law's parameters, comma separated.
        names: String,
    },
    /// A parameter held twice.
    #[error("hold: {0:?} is held twice")]
    HoldTwice(LawParam),
    /// A parameter held outside its bounds.
    #[error("hold: {param} = {value} is outside its bounds [{lo}, {hi}]")]
    HoldOutside {
        /// The parameter.
        param: LawParam,
        /// Its held value.
        value: f64,
        /// Its lower bound.
        lo: f64,
        /// Its upper bound.
        hi: f64,
    },
    /// An empty list where one item is needed.
    #[error("{name}: empty list (expected at least one {item})")]
    EmptyList {
        /// The setting (`sensors`, `laws`).
        name: &'static str,
        /// What it lists (`bead`, `law`).
        item: &'static str,
    },
    /// An item named twice.
    #[error("{name}: {item} is named twice")]
    Twice {
        /// The setting.
        name: &'static str,
        /// The item.
        item: String,
    },
    /// Every parameter held.
    #[error(
        "nothing to fit: every parameter is held (hold fewer law parameters, or state a \
         nuisance's uncertainty)"
    )]
    NothingToFit,
    /// A manifest's statement a fit cannot use (a zero sd).
    #[error("experiment {experiment}: {name} = {value} (expected > 0)")]
    Stated {
        /// The experiment's index in the fit.
        experiment: usize,
        /// The statement (`impact_velocity_sd_m_s`, `gain_sd of bead 9`).
        name: String,
        /// Its value.
        value: f64,
    },
    /// A free RC without a stated one to start from.
    #[error("experiment {0}: rc is free but the manifest states no rc_us to start from")]
    FreeRcWithoutStart(usize),
    /// Shared gains whose priors disagree between experiments.
    #[error(
        "shared gains: bead {bead} has gain {mean} ± {sd:?} in experiment {experiment} but \
         {mean0} ± {sd0:?} before"
    )]
    SharedGains {
        /// The sensor bead.
        bead: usize,
        /// The experiment that disagrees.
        experiment: usize,
        /// Its stated gain and sd.
        mean: f64,
        /// Its stated sd.
        sd: Option<f64>,
        /// The gain stated before.
        mean0: f64,
        /// The sd stated before.
        sd0: Option<f64>,
    },
    /// A parameter name that no law has.
    #[error(
        "unknown parameter '{name}'{}: expected one of {} (law {law})",
        hint.as_ref().map_or(String::new(), |h| format!(" (did you mean {h}?)")),
        law.param_names().join(", ")
    )]
    UnknownParameter {
        /// The name given.
        name: String,
        /// The nearest name, if one is near.
        hint: Option<String>,
        /// The fit's law.
        law: Law,
    },
    /// A parameter of another law.
    #[error(
        "law {law} has no parameter {name} (its parameters: {})",
        law.param_names().join(", ")
    )]
    ForeignParameter {
        /// The name given.
        name: String,
        /// The fit's law.
        law: Law,
    },
    /// A parameter the settings hold, asked to move.
    #[error("parameter {0} is held by the fit settings: it cannot be profiled")]
    HeldParameter(String),
    /// No parameter named where one is needed.
    #[error("no parameter to profile (expected one or more of the law's parameters)")]
    NoParameter,
}

impl SettingsError {
    /// A [`SettingsError::Value`] of setting `name`.
    pub fn value(
        name: impl Into<String>,
        value: impl ToString,
        expected: impl Into<String>,
    ) -> Self {
        SettingsError::Value {
            name: name.into(),
            value: value.to_string(),
            expected: expected.into(),
        }
    }
}

/// `Err(SettingsError::value(..))` unless `ok`.
pub fn require(
    ok: bool,
    name: &str,
    value: impl ToString,
    expected: &str,
) -> Result<(), SettingsError> {
    if ok {
        Ok(())
    } else {
        Err(SettingsError::value(name, value, expected))
    }
}

/// Checks a box: finite, `lo < hi`, and `lo_ok(lo)`.
pub fn check_box(
    name: impl Into<String>,
    (lo, hi): (f64, f64),
    unit: &'static str,
    lo_ok: impl Fn(f64) -> bool,
    expected: &'static str,
) -> Result<(), SettingsError> {
    if lo.is_finite() && hi.is_finite() && lo_ok(lo) && lo < hi {
        Ok(())
    } else {
        Err(SettingsError::Bounds {
            name: name.into(),
            lo,
            hi,
            unit,
            expected,
        })
    }
}

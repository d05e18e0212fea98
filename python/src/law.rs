//! The dissipation law as keyword arguments: `law="laplacian"` (default) with `alpha`/`gamma`
//! (laplacian, contact), `gamma` (dashpot) or `tau_us` (kuwabara-kono), checked exactly as the
//! CLI's `LawArgs` checks `--law`, `--alpha`, `--gamma` and `--tau-us` (`src/cli/mod.rs`): each
//! parameter is given exactly when the law has it. The laws are the model document's
//! (`docs/model.md`, "Dissipation laws").

use crate::error;
use crate::options::get_str;
use granfit::chain::law::Law;
use granfit::io::did_you_mean;
use granfit::Params;
use pyo3::prelude::*;

/// Every law's name, in the order of the documentation.
fn law_names() -> Vec<&'static str> {
    Law::ALL.iter().map(|l| l.name()).collect()
}

/// A law by name (case-insensitive), else the error the loaders give: the value, a "did you
/// mean" and the laws there are.
pub fn law_of_name(key: &str, name: &str) -> Result<Law, String> {
    Law::from_name(name.trim()).ok_or_else(|| {
        let names = law_names();
        let hint = did_you_mean(name, &names)
            .map(|s| format!(" (did you mean '{s}'?)"))
            .unwrap_or_default();
        format!(
            "{key} = '{name}' is not a dissipation law{hint}; expected one of: {}",
            names.join(", ")
        )
    })
}

/// A `law=` (or `laws=` item) keyword value: a str naming a law.
pub fn get_law(key: &str, v: &Bound<'_, PyAny>) -> PyResult<Law> {
    let s = get_str(key, v)?;
    law_of_name(key, &s).map_err(error)
}

/// The law's parameters from the keywords `alpha`, `gamma`, `tau_us`: each given exactly when
/// the law has it (as the CLI's `LawArgs::params`), then validated.
pub fn law_params(
    law: Law,
    alpha: Option<f64>,
    gamma: Option<f64>,
    tau_us: Option<f64>,
) -> Result<Params, String> {
    let given = [("alpha", alpha), ("gamma", gamma), ("tau_us", tau_us)];
    let names = law.param_names();
    let expected = names.join(" and ");
    if let Some((n, _)) = given
        .iter()
        .find(|(n, v)| v.is_some() && !names.contains(n))
    {
        return Err(format!(
            "{n} is not a parameter of law {law} (expected {expected})"
        ));
    }
    let mut theta = Vec::new();
    for n in names {
        match given.iter().find(|(m, _)| m == n).and_then(|(_, v)| *v) {
            Some(v) => theta.push(v),
            None => return Err(format!("law {law} needs {n} (expected {expected})")),
        }
    }
    let p = Params::of_law(law, &theta).map_err(|e| e.to_string())?;
    p.validate().map_err(|e| {
        let shown: Vec<String> = names
            .iter()
            .zip(&theta)
            .map(|(n, v)| format!("{n} = {v}"))
            .collect();
        format!("{}: {e}", shown.join(", "))
    })?;
    Ok(p)
}

/// A law with α and γ, else the error of `what` (the CLI's: the paper's protocol, pooled fits
/// and Table I combine (α, γ) fits; a scan maps the (α, γ) plane).
pub fn require_alpha_gamma(law: Law, what: &str) -> Result<(), String> {
    if law.param_names() != ["alpha", "gamma"] {
        return Err(format!(
            "{what}; law {law} has {} (expected law='laplacian' or 'contact')",
            law.param_names().join(", ")
        ));
    }
    Ok(())
}

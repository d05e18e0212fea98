//! The priors of the law's parameters in a posterior (`docs/model.md` §15): uniform within the
//! fit's box by default, or a normal density stated as `alpha=normal(1.8,0.1)` ([`LawPrior`],
//! [`parse_prior`]). The nuisances' priors are the manifest's (Gaussian rows of the fit,
//! [`crate::estimate::parameters::Prior`]); a nuisance without one has a flat prior within its
//! bounds.

use crate::chain::law::{Law, LawParam};
use serde::Serialize;

/// The prior density of one law parameter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum LawPrior {
    /// Uniform within the fit's box (the default).
    Uniform,
    /// Normal of this mean and sd (in the parameter's unit), truncated to the fit's box.
    Normal {
        /// The mean.
        mean: f64,
        /// The standard deviation (> 0).
        sd: f64,
    },
}

impl LawPrior {
    /// `log p(x)` up to a constant and its derivative.
    pub fn log_density(&self, x: f64) -> (f64, f64) {
        match *self {
            LawPrior::Uniform => (0.0, 0.0),
            LawPrior::Normal { mean, sd } => {
                let z = (x - mean) / sd;
                (-0.5 * z * z, -z / sd)
            }
        }
    }

    /// `−∂² log p/∂x²` (what the prior adds to the Laplace approximation's Hessian).
    pub fn curvature(&self) -> f64 {
        match *self {
            LawPrior::Uniform => 0.0,
            LawPrior::Normal { sd, .. } => 1.0 / (sd * sd),
        }
    }
}

impl std::fmt::Display for LawPrior {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LawPrior::Uniform => write!(f, "uniform within the fit's box"),
            LawPrior::Normal { mean, sd } => write!(f, "normal({mean}, {sd})"),
        }
    }
}

/// A prior that does not parse or names no parameter of the law.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PriorError {
    /// Not `NAME=normal(MEAN,SD)` or `NAME=uniform`.
    #[error("prior '{text}': {problem} (expected NAME=normal(MEAN,SD) or NAME=uniform, e.g. alpha=normal(1.8,0.1))")]
    Malformed {
        /// The text given.
        text: String,
        /// What is wrong with it.
        problem: String,
    },
    /// The name is no parameter of the law.
    #[error("prior on '{name}': the {law} law has no such parameter (it has {known}){hint}")]
    Unknown {
        /// The name given.
        name: String,
        /// The law.
        law: Law,
        /// Its parameters, comma separated.
        known: String,
        /// `; did you mean '…'?`, or empty.
        hint: String,
    },
    /// The same parameter twice.
    #[error("two priors on '{0}'")]
    Repeated(String),
}

/// Parses one prior, `NAME=normal(MEAN,SD)` or `NAME=uniform`, of a parameter of `law`.
pub fn parse_prior(text: &str, law: Law) -> Result<(LawParam, LawPrior), PriorError> {
    // Names are quoted '…': a front end spells only option names between backticks.
    let malformed = |problem: &str| PriorError::Malformed {
        text: text.to_string(),
        problem: problem.to_string(),
    };
    let (name, dist) = text.split_once('=').ok_or_else(|| malformed("no '='"))?;
    let name = name.trim();
    let param = law
        .params()
        .iter()
        .copied()
        .find(|p| p.name() == name)
        .ok_or_else(|| unknown(name, law))?;
    let dist = dist.trim().to_ascii_lowercase();
    if dist == "uniform" {
        return Ok((param, LawPrior::Uniform));
    }
    let args = dist
        .strip_prefix("normal(")
        .and_then(|r| r.strip_suffix(')'))
        .ok_or_else(|| malformed("the density is not normal(MEAN,SD) or uniform"))?;
    let nums: Vec<&str> = args.split(',').map(str::trim).collect();
    let [mean, sd] = nums.as_slice() else {
        return Err(malformed("normal takes two numbers, MEAN and SD"));
    };
    let num = |s: &str| s.parse::<f64>().ok().filter(|v| v.is_finite());
    let mean =
        num(mean).ok_or_else(|| malformed(&format!("MEAN '{mean}' is not a finite number")))?;
    let sd = num(sd)
        .filter(|v| *v > 0.0)
        .ok_or_else(|| malformed(&format!("SD '{sd}' is not a finite number > 0")))?;
    Ok((param, LawPrior::Normal { mean, sd }))
}

/// Parses every prior of `texts` (each parameter at most once); the others are uniform.
pub fn parse_priors(texts: &[String], law: Law) -> Result<Vec<(LawParam, LawPrior)>, PriorError> {
    let mut out: Vec<(LawParam, LawPrior)> = Vec::new();
    for t in texts {
        let (p, prior) = parse_prior(t, law)?;
        if out.iter().any(|(q, _)| *q == p) {
            return Err(PriorError::Repeated(p.name().to_string()));
        }
        out.push((p, prior));
    }
    Ok(out)
}

fn unknown(name: &str, law: Law) -> PriorError {
    let names: Vec<&str> = law.params().iter().map(|p| p.name()).collect();
    let all = LawParam::names();
    let best = names
        .iter()
        .chain(all.iter())
        .map(|n| (strsim::jaro_winkler(name, n), *n))
        .fold((0.0, ""), |b, c| if c.0 > b.0 { c } else { b });
    let hint = if best.0 >= 0.8 {
        format!("; did you mean '{}'?", best.1)
    } else {
        String::new()
    };
    PriorError::Unknown {
        name: name.to_string(),
        law,
        known: names.join(", "),
        hint,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn priors_parse_and_bad_ones_say_why() {
        let law = Law::default();
        assert_eq!(
            parse_prior("alpha=normal(1.8, 0.1)", law).unwrap(),
            (LawParam::Alpha, LawPrior::Normal { mean: 1.8, sd: 0.1 })
        );
        assert_eq!(
            parse_prior("gamma = uniform", law).unwrap(),
            (LawParam::Gamma, LawPrior::Uniform)
        );
        let e = parse_prior("alpah=normal(1.8,0.1)", law)
            .unwrap_err()
            .to_string();
        assert!(e.contains("did you mean 'alpha'"), "{e}");
        let e = parse_prior("tau_us=normal(1,1)", law)
            .unwrap_err()
            .to_string();
        assert!(e.contains("has no such parameter"), "{e}");
        for bad in [
            "alpha",
            "alpha=normal(1.8)",
            "alpha=normal(1.8,-1)",
            "alpha=cauchy(0,1)",
        ] {
            assert!(
                matches!(parse_prior(bad, law), Err(PriorError::Malformed { .. })),
                "{bad}"
            );
        }
        let two = ["alpha=uniform".to_string(), "alpha=normal(2,1)".to_string()];
        assert!(matches!(
            parse_priors(&two, law),
            Err(PriorError::Repeated(_))
        ));
        let (lp, d) = LawPrior::Normal { mean: 1.0, sd: 0.5 }.log_density(2.0);
        assert!((lp + 2.0).abs() < 1e-15 && (d + 4.0).abs() < 1e-15);
    }
}

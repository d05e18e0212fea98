//! A dissipation law and its parameters as options, generated from the law parameter table
//! ([`crate::chain::law::LawParam`]): `law` and one option per parameter (`alpha`, `gamma`,
//! `tau_us`) for the commands that simulate at given values ([`LawOptions`]), and the start
//! options (`alpha0`, `gamma0`, `tau0_us`) of the fits ([`StartOptions`]). Each law's
//! parameters are given exactly when the law has them.

use super::choices::Choice;
use super::{Kind, OptionDef, OptionError};
use crate::chain::law::{Law, LawParam, Params};

/// A law and the values given for the parameters (by [`LawParam`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LawOptions {
    /// The law (default the paper's, `laplacian`).
    pub law: Law,
    /// The value given for each parameter, by [`LawParam`] (`None`: not given).
    pub values: [Option<f64>; 3],
}

/// The `law` option of a command whose options `T` hold a law at `get`.
pub fn law_option<T: 'static>(
    get: impl Fn(&mut T) -> &mut Law + Copy + Send + Sync + 'static,
) -> OptionDef<T> {
    OptionDef::new(
        "law",
        Kind::Choice(Law::docs()),
        "Dissipation law: laplacian (the paper's Eq. 1: α, γ), contact (a power of each \
         contact's compression rate: α, γ), dashpot (α = 1: γ) or kuwabara-kono (viscoelastic \
         Hertz contacts: τ in µs).",
        move |t, v| {
            *get(t) = v.choice();
            Ok(())
        },
    )
    .default(Law::default().name())
}

/// `law` and one option per law parameter, for options `T` holding [`LawOptions`] at `get`.
pub fn law_options<T: 'static>(
    get: impl Fn(&mut T) -> &mut LawOptions + Copy + Send + Sync + 'static,
) -> Vec<OptionDef<T>> {
    let mut defs = vec![law_option(move |t: &mut T| &mut get(t).law)];
    for p in LawParam::ALL {
        let s = p.spec();
        let laws: Vec<&str> = Law::ALL
            .iter()
            .filter(|l| l.has(p))
            .map(|l| l.name())
            .collect();
        let help = format!("{} ({}).", capitalised(s.description), laws.join(", "));
        defs.push(
            OptionDef::new(s.name, Kind::Number, help, move |t, v| {
                get(t).values[p as usize] = Some(v.number());
                Ok(())
            })
            .negative(),
        );
    }
    defs
}

/// `s` with its first letter upper case.
fn capitalised(s: &str) -> String {
    let mut c = s.chars();
    match c.next() {
        Some(f) => f.to_uppercase().chain(c).collect(),
        None => String::new(),
    }
}

/// `` `name` `` for every parameter of `law`, joined by " and ".
fn expected(law: Law) -> String {
    law.params()
        .iter()
        .map(|p| format!("`{}`", p.name()))
        .collect::<Vec<_>>()
        .join(" and ")
}

impl LawOptions {
    /// The law's parameters: each given exactly when the law has it, then validated.
    pub fn params(&self) -> Result<Params, OptionError> {
        let law = self.law;
        if let Some(p) = LawParam::ALL
            .into_iter()
            .find(|p| self.values[*p as usize].is_some() && !law.has(*p))
        {
            return Err(OptionError::invalid(format!(
                "`{}` is not a parameter of law {law} (expected {})",
                p.name(),
                expected(law)
            )));
        }
        let mut theta = Vec::new();
        for p in law.params() {
            match self.values[*p as usize] {
                Some(v) => theta.push(v),
                None => {
                    return Err(OptionError::invalid(format!(
                        "law {law} needs `{}` (expected {})",
                        p.name(),
                        expected(law)
                    )))
                }
            }
        }
        let params = Params::of_law(law, &theta).expect("one value per parameter");
        params.validate().map_err(|e| {
            let shown: Vec<String> = params
                .iter()
                .map(|(p, v)| format!("`{}` {v}", p.name()))
                .collect();
            OptionError::invalid(format!("{}: {e}", shown.join(" ")))
        })?;
        Ok(params)
    }
}

/// The start values given for the law's parameters (`alpha0`, `gamma0`, `tau0_us`), by
/// [`LawParam`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StartOptions {
    /// The value given for each parameter (`None`: not given).
    pub values: [Option<f64>; 3],
}

/// One start option per law parameter, for options `T` holding [`StartOptions`] at `get`.
pub fn start_options<T: 'static>(
    get: impl Fn(&mut T) -> &mut StartOptions + Copy + Send + Sync + 'static,
) -> Vec<OptionDef<T>> {
    LawParam::ALL
        .into_iter()
        .map(|p| {
            let s = p.spec();
            let help = match p {
                LawParam::Alpha => "Start α (with `gamma0`, for the laws with α).".to_string(),
                LawParam::Gamma => "Start γ (with `alpha0`; alone for the dashpot).".to_string(),
                LawParam::Tau => format!("Start τ ({}) with law kuwabara-kono.", s.unit),
            };
            let help = format!("{help} Default: the start scan.");
            OptionDef::new(s.start_name, Kind::Number, help, move |t, v| {
                get(t).values[p as usize] = Some(v.number());
                Ok(())
            })
            .negative()
        })
        .collect()
}

impl StartOptions {
    /// The start of `law` the options give, if any: all of its parameters or none (the start
    /// options of another law's parameters are errors).
    pub fn params(&self, law: Law) -> Result<Option<Params>, OptionError> {
        let given = |p: LawParam| self.values[p as usize];
        let name = |p: LawParam| p.spec().start_name;
        let (tau, alpha, gamma) = (LawParam::Tau, LawParam::Alpha, LawParam::Gamma);
        if given(tau).is_some() && !law.has(tau) {
            return Err(OptionError::invalid(format!(
                "`{}` is a start of `law` kuwabara-kono (the law is {law})",
                name(tau)
            )));
        }
        if law.has(tau) && (given(alpha).is_some() || given(gamma).is_some()) {
            return Err(OptionError::invalid(format!(
                "`{}`/`{}` start laws with α and γ; kuwabara-kono starts with `{}`",
                name(alpha),
                name(gamma),
                name(tau)
            )));
        }
        if law.has(alpha) && given(alpha).is_some() != given(gamma).is_some() {
            return Err(OptionError::invalid(format!(
                "`{}` and `{}` go together (give both or neither)",
                name(alpha),
                name(gamma)
            )));
        }
        if !law.has(alpha) && law.has(gamma) && given(alpha).is_some() {
            return Err(OptionError::invalid(format!(
                "`{}` is not a parameter of law {law} (α = 1; it starts with `{}`)",
                name(alpha),
                name(gamma)
            )));
        }
        let theta: Option<Vec<f64>> = law.params().iter().map(|p| given(*p)).collect();
        Ok(theta.map(|t| Params::of_law(law, &t).expect("one value per parameter")))
    }
}

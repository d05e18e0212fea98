//! Profile likelihoods of the law's parameters, with calibrated 95 % intervals
//! (`granfit profile`; the model document, `docs/model.md`, §7 "Profile likelihood").
//!
//! This module owns the profile of one parameter θ of the dissipation law (α, γ or τ): the fit
//! is done once, then θ is held on a grid of values around θ̂ ([`ParameterSettings::hold`]) and
//! every other parameter — the law's other parameter, the impact velocity, the gains, the RC
//! constant and the trigger offsets, as the fit settings and the manifest make them — is
//! re-fitted at each grid point. The profile is `Φ_p(θ) = min_{others} Φ`, reported as
//! `ΔΦ(θ) = Φ_p(θ) − Φ(θ̂)` (Φ = ½‖r‖², the fit's objective).
//!
//! # The grid
//! From θ̂ outwards in both directions, `points_per_side` steps of `h = width_sd · s / points_per_side`
//! (s the reported sandwich sd of θ̂; defaults 4 sd and 10 points: 21 points with θ̂), clipped to
//! the parameter's bounds, and up to `max_extra_points` more steps of h on a side whose profile
//! has not crossed the threshold at the end of the grid. Each point is warm-started from its
//! neighbour towards θ̂, the other law parameters and t₀ extrapolated along the profile path
//! (the first step along the regression of the others on θ in `(JᵀJ)⁻¹`, then the secant of the
//! last two points). The parameters and the two directions are walked in parallel (rayon).
//!
//! # The calibrated threshold
//! The reported sd are sandwich (HAC) standard errors, `s² = (H⁻¹ S H⁻¹)_θθ`, `H = JᵀJ`; the
//! curvature of Φ alone gives `s_H² = (H⁻¹)_θθ`, which is the sd only for white noise of unit
//! variance in the residuals' units. Near θ̂ the profile of a least-squares objective is
//! `ΔΦ(θ) ≈ ½ (θ − θ̂)² / s_H²` (minimising the quadratic model over the other parameters
//! leaves the Schur complement `1/(H⁻¹)_θθ`). The Wald interval is `θ̂ ± z s`, z = 1.959964;
//! requiring the profile interval `{θ : ΔΦ(θ) ≤ ΔΦ*}` to equal it for a parabola gives
//!
//! ```text
//! ΔΦ* = ½ z² (s / s_H)²
//! ```
//!
//! (for white unit-variance residuals s = s_H and this is the likelihood-ratio threshold
//! χ²₁(0.95)/2 = 1.92). Where Φ is not a parabola the profile interval follows its shape (it is
//! invariant under a reparametrisation of θ, the Wald interval is not) with the scale the
//! sandwich calibrates. Crossings are found between grid points by linear interpolation of the
//! signed root `r(θ) = √(2 ΔΦ(θ))`, exact for a parabola; the first crossing walking outwards
//! counts. A side whose profile reaches the bound (or a failed fit) before crossing is open
//! (`None`, `null` in JSON).
//!
//! [`ParameterSettings::hold`]: crate::estimate::parameters::ParameterSettings::hold

use crate::chain::law::LawParam;
use crate::chain::law::{Law, Params};
use crate::chain::simulate::{SimSettings, Simulator};
use crate::estimate::fit::{fit_experiment, FitError, FitReport, FitSettings, FitStatus};
use crate::estimate::inference::NumericalBudget;
use crate::estimate::objective::Target;
use crate::estimate::parameters::{describe, ParameterKind};
use crate::io::{did_you_mean, Experiment};
use crate::settings::{require, SettingsError};
use crate::signal::noise::NoiseSource;
use rayon::prelude::*;
use serde::Serialize;
use serde_json::{json, Value};

/// The normal quantile of a two-sided 95 % interval, Φ⁻¹(0.975).
pub const Z_95: f64 = 1.959_963_984_540_054;

/// Most grid points per side (`points_per_side + max_extra_points`): each one is a fit.
pub const MAX_POINTS_PER_SIDE: usize = 1000;

/// What a profile is asked for; see each field for its default.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProfileSettings {
    /// The parameters to profile, by name (`alpha`, `gamma`, `tau_us`; default `None`: every
    /// fitted parameter of the fit's law, in the order of [`Law::param_names`]).
    pub params: Option<Vec<String>>,
    /// Half-width of the grid in reported standard deviations of θ̂ (default 4: twice the Wald
    /// half-width, so that a near-parabolic profile crosses its threshold mid-grid).
    pub width_sd: f64,
    /// Grid points on each side of θ̂ (default 10: 21 points with θ̂, steps of 0.4 sd).
    pub points_per_side: usize,
    /// More steps of the same size on a side that has not crossed the threshold at the grid's
    /// end (default 10: the grid reaches 8 sd at most).
    pub max_extra_points: usize,
    /// Stop a side at its first point past the threshold (default false: the whole grid, for
    /// the figure; true for interval-only uses such as coverage studies).
    pub stop_at_crossing: bool,
}

impl Default for ProfileSettings {
    fn default() -> Self {
        ProfileSettings {
            params: None,
            width_sd: 4.0,
            points_per_side: 10,
            max_extra_points: 10,
            stop_at_crossing: false,
        }
    }
}

impl ProfileSettings {
    /// Checks the grid's fields: `width_sd` finite and > 0, `points_per_side` ≥ 1, and
    /// `points_per_side + max_extra_points` ≤ [`MAX_POINTS_PER_SIDE`].
    pub fn validate(&self) -> Result<(), SettingsError> {
        let w = self.width_sd;
        let sd = "a finite number of sd > 0";
        require(w.is_finite() && w > 0.0, "profile width_sd", w, sd)?;
        let p = self.points_per_side;
        require(p > 0, "profile points_per_side", p, "at least 1")?;
        let n = p.saturating_add(self.max_extra_points);
        let at_most = format!("at most {MAX_POINTS_PER_SIDE}: each point is a fit");
        let name = "profile points_per_side + max_extra_points";
        require(n <= MAX_POINTS_PER_SIDE, name, n, &at_most)
    }

    /// The parameters to profile for a fit of `law` holding `held` (names checked: an unknown
    /// name gets a "did you mean", a parameter of another law or a held one is an error).
    pub fn resolve(&self, law: Law, held: &[LawParam]) -> Result<Vec<LawParam>, FitError> {
        let free = |k: &LawParam| !held.contains(k);
        let Some(names) = &self.params else {
            return Ok(law.params().iter().copied().filter(free).collect());
        };
        if names.is_empty() {
            return Err(SettingsError::NoParameter.into());
        }
        let mut out = Vec::new();
        for name in names {
            let param = resolve_name(name.trim(), law)?;
            if !free(&param) {
                return Err(SettingsError::HeldParameter(name.clone()).into());
            }
            if !out.contains(&param) {
                out.push(param);
            }
        }
        Ok(out)
    }
}

/// The parameter of `law` a name names.
fn resolve_name(name: &str, law: Law) -> Result<LawParam, SettingsError> {
    let own = law.param_names();
    if let Some(q) = own.iter().position(|n| n.eq_ignore_ascii_case(name)) {
        return Ok(law.params()[q]);
    }
    let all = LawParam::names();
    let name = name.to_string();
    if all.iter().any(|n| n.eq_ignore_ascii_case(&name)) {
        return Err(SettingsError::ForeignParameter { name, law });
    }
    let hint = did_you_mean(&name, &own)
        .or_else(|| did_you_mean(&name, &all))
        .map(str::to_string);
    Err(SettingsError::UnknownParameter { name, hint, law })
}

/// One grid point of a profile.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct ProfilePoint {
    /// The value θ is held at.
    pub value: f64,
    /// Φ with every other parameter re-fitted.
    pub cost: f64,
    /// `cost − Φ(θ̂)`.
    pub delta: f64,
    /// Whether the re-fit converged.
    pub converged: bool,
    /// The law's parameters at the point (θ held, the others re-fitted).
    pub params: Params,
}

/// The profile of one parameter.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct ParameterProfile {
    /// `alpha`, `gamma` or `tau_us` ([`LawParam::name`]; read back from `param`).
    #[serde(skip_deserializing)]
    pub name: &'static str,
    /// The parameter.
    pub param: LawParam,
    /// θ̂.
    pub estimate: f64,
    /// The reported (sandwich) sd of θ̂.
    pub std: f64,
    /// `√(H⁻¹)_θθ`, the sd Φ's curvature alone gives.
    pub hessian_std: f64,
    /// ΔΦ* = ½ z² (std / hessian_std)² (module docs).
    pub threshold: f64,
    /// Φ(θ̂).
    pub cost_at_estimate: f64,
    /// The grid, by increasing value, θ̂ included (its `delta` is 0).
    pub points: Vec<ProfilePoint>,
    /// The profile 95 % interval; a side is `None` when the profile did not cross the threshold
    /// before a bound (or a failed re-fit).
    pub interval: [Option<f64>; 2],
    /// The Wald 95 % interval θ̂ ± z·std.
    pub wald: [f64; 2],
    /// θ's bounds in the fit.
    pub bounds: (f64, f64),
    /// What the profile must say (failed re-fits, noise units that move with the point).
    pub notes: Vec<String>,
}

impl ParameterProfile {
    /// `[[value, cost], …]`, the JSON's `profile`.
    pub fn value_cost(&self) -> Vec<[f64; 2]> {
        self.points.iter().map(|p| [p.value, p.cost]).collect()
    }
}

/// A fit and the profiles of its parameters.
#[derive(Debug, Clone)]
pub struct ProfileReport {
    /// The fit the profiles are centred on.
    pub fit: FitReport,
    /// The profiles, in the order of [`ProfileSettings::resolve`].
    pub parameters: Vec<ParameterProfile>,
}

impl ProfileReport {
    /// The `granfit profile --json` document: `{"name", "law", "converged", "parameters": [{"name",
    /// "estimate", "std", "interval_95", "wald_95", "threshold", "hessian_std",
    /// "cost_at_estimate", "profile": [[value, cost], …], "notes"}, …]}`.
    pub fn document(&self) -> Value {
        let num = |v: f64| if v.is_finite() { json!(v) } else { Value::Null };
        let side = |v: Option<f64>| v.map_or(Value::Null, num);
        let parameters: Vec<Value> = self
            .parameters
            .iter()
            .map(|p| {
                json!({
                    "name": p.name,
                    "estimate": num(p.estimate),
                    "std": num(p.std),
                    "interval_95": [side(p.interval[0]), side(p.interval[1])],
                    "wald_95": [num(p.wald[0]), num(p.wald[1])],
                    "threshold": num(p.threshold),
                    "hessian_std": num(p.hessian_std),
                    "cost_at_estimate": num(p.cost_at_estimate),
                    "profile": p.points.iter().map(|q| json!([num(q.value), num(q.cost)])).collect::<Vec<_>>(),
                    "notes": p.notes,
                })
            })
            .collect();
        json!({
            "name": self.fit.name,
            "law": self.fit.law.name(),
            "converged": self.fit.converged,
            "parameters": parameters,
        })
    }
}

/// Fits `exp` with `settings` and profiles the parameters `profile.params` names (module docs).
///
/// Errors: bad settings or parameter names ([`FitError::Settings`]), and the central fit's
/// errors; a re-fit that fails ends its side of the grid (the report's notes say so).
pub fn profile(
    exp: &Experiment,
    settings: &FitSettings,
    profile: &ProfileSettings,
) -> Result<ProfileReport, FitError> {
    profile.validate()?;
    settings.validate()?;
    let held: Vec<LawParam> = settings.parameters.hold.iter().map(|(k, _)| *k).collect();
    let kinds = profile.resolve(settings.law(), &held)?;
    let fit = fit_experiment(exp, settings)?;
    let centres: Vec<Centre> = kinds
        .iter()
        .map(|&k| Centre::of(&fit, settings, k))
        .collect::<Result<_, _>>()?;
    let walks: Vec<(usize, f64)> = (0..centres.len())
        .flat_map(|i| [(i, -1.0), (i, 1.0)])
        .collect();
    let sides: Vec<Side> = walks
        .par_iter()
        .map(|&(i, dir)| walk(exp, settings, profile, &fit, &centres[i], dir))
        .collect();
    let shifting_units = fit.noise_units
        && fit
            .noise
            .iter()
            .flatten()
            .any(|n| n.source != NoiseSource::PrePulse);
    let parameters = centres
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let (down, up) = (&sides[2 * i], &sides[2 * i + 1]);
            let mut p = assemble(c, &fit, down, up);
            if shifting_units {
                p.notes.push(
                    "some sensors' noise comes from fit residuals: each re-fit scales the \
                     objective by its own noise estimate, so the profile's costs are on \
                     slightly different scales"
                        .into(),
                );
            }
            p
        })
        .collect();
    Ok(ProfileReport { fit, parameters })
}

/// What a profile of one parameter starts from.
struct Centre {
    param: LawParam,
    name: &'static str,
    estimate: f64,
    std: f64,
    hessian_std: f64,
    bounds: (f64, f64),
    /// d(other law parameters, t₀)/dθ along the quadratic model's profile path, in the order
    /// of the law's slots then the trigger offsets (0 for θ itself).
    slope_law: Vec<f64>,
    slope_trigger: Vec<f64>,
}

impl Centre {
    fn of(fit: &FitReport, settings: &FitSettings, param: LawParam) -> Result<Self, FitError> {
        let layout = &fit.parameters;
        let name = param.name();
        let i = layout
            .index_of(ParameterKind::Law(param))
            .ok_or_else(|| SettingsError::HeldParameter(name.to_string()))?;
        let est = fit.law_estimate(param).expect("the law's parameter");
        let no_sd = || {
            FitError::Solver(format!(
                "the fit has no standard error of {name} (singular normal equations): no grid \
                 and no threshold for its profile"
            ))
        };
        let std = est
            .std
            .filter(|s| s.is_finite() && *s > 0.0)
            .ok_or_else(no_sd)?;
        let (jtj, _) = fit.normal_equations.as_ref().ok_or_else(no_sd)?;
        let inv = jtj.clone().try_inverse().ok_or_else(no_sd)?;
        let var_h = inv[(i, i)];
        if !(var_h.is_finite() && var_h > 0.0) {
            return Err(no_sd());
        }
        let regress = |e: Option<usize>| e.map_or(0.0, |e| inv[(e, i)] / var_h);
        let slope_law = layout
            .law_entries()
            .iter()
            .map(|&e| if e == Some(i) { 0.0 } else { regress(e) })
            .collect();
        let slope_trigger = layout.triggers().map(|(_, e)| regress(Some(e))).collect();
        Ok(Centre {
            param,
            name,
            estimate: est.value,
            std,
            hessian_std: var_h.sqrt(),
            bounds: settings.parameters.bounds.of(param),
            slope_law,
            slope_trigger,
        })
    }

    fn threshold(&self) -> f64 {
        0.5 * Z_95 * Z_95 * (self.std / self.hessian_std).powi(2)
    }
}

/// One side of a profile: its points walking outwards from θ̂, and why it ended early.
struct Side {
    points: Vec<ProfilePoint>,
    note: Option<String>,
}

/// Where the last fit of a walk ended: the law's parameters θ and the trigger offsets.
#[derive(Clone)]
struct State {
    value: f64,
    theta: Vec<f64>,
    trigger: Vec<f64>,
}

/// The next warm start at `value`: the last state moved along `slope` (law parameters, then
/// trigger offsets), clipped into the bounds.
fn extrapolate(
    last: &State,
    slope: (&[f64], &[f64]),
    value: f64,
    slot: usize,
    settings: &FitSettings,
) -> State {
    let dv = value - last.value;
    let mut theta: Vec<f64> = last
        .theta
        .iter()
        .zip(slope.0)
        .map(|(t, s)| t + s * dv)
        .collect();
    theta[slot] = value;
    let (tl, th) = settings.parameters.trigger_bounds_us;
    let trigger = last
        .trigger
        .iter()
        .zip(slope.1)
        .map(|(t, s)| (t + s * dv).clamp(tl, th))
        .collect();
    State {
        value,
        theta,
        trigger,
    }
}

/// Walks one side (`dir` = ±1) of a profile.
fn walk(
    exp: &Experiment,
    settings: &FitSettings,
    profile: &ProfileSettings,
    fit: &FitReport,
    c: &Centre,
    dir: f64,
) -> Side {
    let law = fit.law;
    let slot = fit.law.slot(c.param).expect("a law parameter");
    let h = profile.width_sd * c.std / profile.points_per_side as f64;
    let edge = if dir > 0.0 { c.bounds.1 } else { c.bounds.0 };
    let threshold = c.threshold();
    let mut states = vec![State {
        value: c.estimate,
        theta: fit.params().theta().to_vec(),
        trigger: fit.trigger_values_us(),
    }];
    let mut points = Vec::new();
    let mut crossed = false;
    let most = profile.points_per_side + profile.max_extra_points;
    for step in 1..=most {
        if (step > profile.points_per_side || profile.stop_at_crossing) && crossed {
            break;
        }
        let raw = c.estimate + dir * step as f64 * h;
        let value = if (raw - edge) * dir >= 0.0 { edge } else { raw };
        if (value - states.last().expect("a state").value) * dir <= 0.0 {
            break; // θ̂ (or the point before this one) is on the bound
        }
        let last = states.last().expect("a state");
        let start = match states.len() {
            1 => extrapolate(
                last,
                (&c.slope_law, &c.slope_trigger),
                value,
                slot,
                settings,
            ),
            n => {
                let prev = &states[n - 2];
                let dv = last.value - prev.value;
                let secant = |a: &[f64], b: &[f64]| -> Vec<f64> {
                    a.iter().zip(b).map(|(x, y)| (x - y) / dv).collect()
                };
                let sl = secant(&last.theta, &prev.theta);
                let st = secant(&last.trigger, &prev.trigger);
                extrapolate(last, (&sl, &st), value, slot, settings)
            }
        };
        let s = point_settings(settings, c.param, law, &start);
        // With nothing else to re-fit (a one-parameter law, no nuisances) the profile is the
        // objective itself at the held value.
        let refit = if fit.parameters.len() == 1 {
            let p = fit.params().with_theta(&[value]);
            cost_at(exp, &s, p).map(|cost| (cost, true, p, Vec::new()))
        } else {
            fit_experiment(exp, &s).map(|r| {
                let converged = r.status == FitStatus::Converged;
                (r.cost, converged, r.params(), r.trigger_values_us())
            })
        };
        let (cost, converged, params, trigger) = match refit {
            Ok(r) => r,
            Err(e) => {
                return Side {
                    points,
                    note: Some(format!("the re-fit at {} = {value} failed: {e}", c.name)),
                }
            }
        };
        let delta = cost - fit.cost;
        crossed |= delta >= threshold;
        points.push(ProfilePoint {
            value,
            cost,
            delta,
            converged,
            params,
        });
        states.push(State {
            value,
            theta: params.theta().to_vec(),
            trigger,
        });
        if value == edge {
            break;
        }
    }
    Side { points, note: None }
}

/// The objective Φ of `exp` at `p` as the fit computes it at its final tolerance (for a fit
/// without any other parameter: nothing to re-fit).
fn cost_at(exp: &Experiment, settings: &FitSettings, p: Params) -> Result<f64, FitError> {
    let target = Target::new(exp, &settings.objective)?;
    let sim_settings = SimSettings {
        rtol: settings.solver.final_rtol,
        ..Default::default()
    };
    let mut sim = Simulator::new(&exp.scene(), sim_settings).map_err(FitError::Scene)?;
    let out = sim
        .run(p, &target.forward_request())
        .map_err(|e| FitError::Solver(format!("simulation at {}: {e}", describe(&p))))?;
    Ok(target.evaluate(&out).cost())
}

/// The fit settings of one grid point: `settings` with θ held at `start.value` (after the
/// settings' own holds), started at `start`, without the numerical budget (it does not move Φ).
fn point_settings(settings: &FitSettings, param: LawParam, law: Law, start: &State) -> FitSettings {
    let mut s = settings.clone();
    s.parameters.hold.push((param, start.value));
    let p = Params::of_law(law, &start.theta).expect("the law's own parameters");
    s.start.params = Some(settings.parameters.bounds.clip(p));
    s.start.trigger_us = settings
        .parameters
        .fit_trigger
        .then(|| start.trigger.clone());
    s.uncertainty.numerical_budget = NumericalBudget::Never;
    s
}

/// A side's crossing of `threshold` walking outwards from θ̂ (signed-root interpolation).
fn crossing(c: &Centre, side: &[ProfilePoint], threshold: f64) -> Option<f64> {
    let root = |d: f64| (2.0 * d.max(0.0)).sqrt();
    let target = root(threshold);
    let (mut v0, mut r0) = (c.estimate, 0.0);
    for p in side {
        let r = root(p.delta);
        if r >= target {
            let t = if r > r0 {
                (target - r0) / (r - r0)
            } else {
                1.0
            };
            return Some(v0 + t * (p.value - v0));
        }
        (v0, r0) = (p.value, r);
    }
    None
}

/// The profile of one parameter from its two sides.
fn assemble(c: &Centre, fit: &FitReport, down: &Side, up: &Side) -> ParameterProfile {
    let threshold = c.threshold();
    let centre = ProfilePoint {
        value: c.estimate,
        cost: fit.cost,
        delta: 0.0,
        converged: fit.converged,
        params: fit.params(),
    };
    let mut points: Vec<ProfilePoint> = down.points.iter().rev().cloned().collect();
    points.push(centre);
    points.extend(up.points.iter().cloned());
    let mut notes: Vec<String> = [&down.note, &up.note]
        .into_iter()
        .flatten()
        .cloned()
        .collect();
    let unconverged = points.iter().filter(|p| !p.converged).count();
    if unconverged > 0 {
        notes.push(format!(
            "{unconverged} of {} profile fits did not converge",
            points.len()
        ));
    }
    let half = Z_95 * c.std;
    ParameterProfile {
        name: c.name,
        param: c.param,
        estimate: c.estimate,
        std: c.std,
        hessian_std: c.hessian_std,
        threshold,
        cost_at_estimate: fit.cost,
        interval: [
            crossing(c, &down.points, threshold),
            crossing(c, &up.points, threshold),
        ],
        wald: [c.estimate - half, c.estimate + half],
        bounds: c.bounds,
        points,
        notes,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_resolve_with_suggestions() {
        let s = |v: &[&str]| ProfileSettings {
            params: Some(v.iter().map(|x| x.to_string()).collect()),
            ..ProfileSettings::default()
        };
        let all = ProfileSettings::default();
        assert_eq!(
            all.resolve(Law::Laplacian, &[]).unwrap(),
            vec![LawParam::Alpha, LawParam::Gamma]
        );
        assert_eq!(
            all.resolve(Law::KuwabaraKono, &[]).unwrap(),
            vec![LawParam::Tau]
        );
        assert_eq!(
            s(&["gamma", "alpha", "gamma"])
                .resolve(Law::Laplacian, &[])
                .unwrap(),
            vec![LawParam::Gamma, LawParam::Alpha]
        );
        let e = s(&["alpah"]).resolve(Law::Laplacian, &[]).unwrap_err();
        assert!(e.to_string().contains("did you mean alpha?"), "{e}");
        let e = s(&["tau_us"]).resolve(Law::Laplacian, &[]).unwrap_err();
        assert!(e.to_string().contains("has no parameter tau_us"), "{e}");
        let e = s(&["alpha"]).resolve(Law::Dashpot, &[]).unwrap_err();
        assert!(e.to_string().contains("its parameters: gamma"), "{e}");
        let e = s(&["alpha"])
            .resolve(Law::Laplacian, &[LawParam::Alpha])
            .unwrap_err();
        assert!(e.to_string().contains("held"), "{e}");
        assert!(s(&[]).resolve(Law::Laplacian, &[]).is_err());
    }

    #[test]
    fn settings_are_checked() {
        assert!(ProfileSettings::default().validate().is_ok());
        for bad in [
            ProfileSettings {
                width_sd: 0.0,
                ..Default::default()
            },
            ProfileSettings {
                width_sd: f64::NAN,
                ..Default::default()
            },
            ProfileSettings {
                points_per_side: 0,
                ..Default::default()
            },
            ProfileSettings {
                max_extra_points: MAX_POINTS_PER_SIDE,
                ..Default::default()
            },
        ] {
            assert!(bad.validate().is_err());
        }
    }

    #[test]
    fn signed_root_interpolation_is_exact_for_a_parabola() {
        let c = Centre {
            param: LawParam::Alpha,
            name: "alpha",
            estimate: 1.8,
            std: 0.01,
            hessian_std: 0.004,
            bounds: (0.5, 3.0),
            slope_law: vec![0.0, 0.0],
            slope_trigger: vec![],
        };
        let pt = |v: f64| ProfilePoint {
            value: v,
            cost: 0.0,
            delta: 0.5 * ((v - c.estimate) / c.hessian_std).powi(2),
            converged: true,
            params: Params::new(v, -5.0),
        };
        let up: Vec<ProfilePoint> = (1..=10).map(|i| pt(1.8 + 0.004 * i as f64)).collect();
        let hi = crossing(&c, &up, c.threshold()).unwrap();
        assert!((hi - (1.8 + Z_95 * c.std)).abs() < 1e-12, "{hi}");
        assert_eq!(crossing(&c, &up[..3], c.threshold()), None);
    }
}

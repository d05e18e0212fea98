//! The options of a fit ([`FitOptions`], shared by `fit`, `table`, `compare` and `profile`):
//! which sensors, the law and its start and bounds, windows and weights, the integrator and
//! optimiser tolerances, the standard errors, how the recording is read, the trigger offsets and
//! the nuisances; [`FitOptions::settings`] makes the [`FitSettings`]. `fit` adds the output and
//! the protocols ([`FitCommand`]), `table` its CSV and protocols ([`TableCommand`]).

use super::choices::Choice;
use super::law::{law_option, start_options, StartOptions};
use super::results::{results_options, ResultsOptions};
use super::{exactly, CommandOptions, Front, Kind, OptionDef, OptionError, Options, Value};
use crate::chain::law::{Law, LawParam};
use crate::estimate::inference::{CovarianceMethod, NumericalBudget};
use crate::estimate::parameters::{NuisanceGroup, NuisanceMode};
use crate::estimate::studies::batch::Protocol;
use crate::estimate::{FitSettings, SolverKind, Structure};
use crate::signal::baseline::BaselineRule;
use std::path::PathBuf;

/// How a recording is read (`scan` and `plot` share these with the fits): the baseline rule and
/// whether a trigger offset is fitted.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RecordingOptions {
    /// The baseline rule (default `pre-pulse`).
    pub baseline: BaselineRule,
    /// Fit a trigger offset t₀ (default off).
    pub fit_trigger: bool,
}

/// `baseline` and `fit_trigger`, for options `T` holding [`RecordingOptions`] at `get`.
pub fn recording_options<T: 'static>(
    get: impl Fn(&mut T) -> &mut RecordingOptions + Copy + Send + Sync + 'static,
) -> Vec<OptionDef<T>> {
    vec![
        OptionDef::new(
            "baseline",
            Kind::Choice(BaselineRule::docs()),
            "Baseline correction per sensor: pre-pulse (subtract the mean of the samples before \
             the window, t_peak - 3 rise times; at least 20 of them, else the baseline is taken \
             as 0 and the report says so) or none.",
            move |t, v| {
                get(t).baseline = v.choice();
                Ok(())
            },
        )
        .default("pre-pulse"),
        OptionDef::new(
            "fit_trigger",
            Kind::Switch,
            "Also fit a trigger offset t0 per experiment (µs; the model is compared at t_file + \
             t0). Real recordings should use it: their t = 0 is rarely exactly the striker's \
             first contact, and 0.5 µs off biases α by many standard errors. Off by default \
             (synthetic data have a perfect time axis).",
            move |t, v| {
                get(t).fit_trigger = v.switch();
                Ok(())
            },
        ),
    ]
}

impl RecordingOptions {
    /// The default fit settings with this recording rule ([`FitSettings::for_recording`]).
    pub fn fit_settings(&self) -> FitSettings {
        FitSettings::for_recording(self.baseline, self.fit_trigger)
    }
}

/// The options of a fit as given (see the module docs; each field's default is its option's).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FitOptions {
    /// `sensors`.
    pub sensors: Option<Vec<usize>>,
    /// `law`.
    pub law: Law,
    /// `alpha0`, `gamma0`, `tau0_us`.
    pub start: StartOptions,
    /// `tau_bounds_us`.
    pub tau_bounds_us: Option<(f64, f64)>,
    /// `solver`.
    pub solver: SolverKind,
    /// `structure`.
    pub structure: Structure,
    /// `bounds`: α lo, hi, γ lo, hi.
    pub bounds: Option<[f64; 4]>,
    /// `window_us`.
    pub window_us: Option<f64>,
    /// `weights`: peaks, shapes.
    pub weights: Option<(f64, f64)>,
    /// `rtol`.
    pub rtol: Option<f64>,
    /// `final_rtol`.
    pub final_rtol: Option<f64>,
    /// `max_iterations`.
    pub max_iterations: Option<u64>,
    /// `covariance`.
    pub covariance: CovarianceMethod,
    /// `baseline`, `fit_trigger`.
    pub recording: RecordingOptions,
    /// `trigger_bound_us`.
    pub trigger_bound_us: Option<f64>,
    /// `fix`.
    pub fix: Vec<NuisanceGroup>,
    /// `free`.
    pub free: Vec<NuisanceGroup>,
    /// `shared_gains`.
    pub shared_gains: bool,
    /// `numerical_budget`.
    pub numerical_budget: NumericalBudget,
}

/// The fit options, for options `T` holding [`FitOptions`] at `get` (see the module docs).
pub fn fit_options<T: 'static>(
    get: impl Fn(&mut T) -> &mut FitOptions + Copy + Send + Sync + 'static,
) -> Vec<OptionDef<T>> {
    let mut defs = vec![
        OptionDef::new(
            "sensors",
            Kind::Beads,
            "Sensor beads to fit, comma separated (default: every recorded sensor).",
            move |t, v| {
                get(t).sensors = Some(v.beads());
                Ok(())
            },
        ),
        law_option(move |t: &mut T| &mut get(t).law),
    ];
    defs.extend(start_options(move |t: &mut T| &mut get(t).start));
    defs.extend(bound_options(get));
    defs.extend(objective_options(get));
    defs.extend(recording_options(move |t: &mut T| &mut get(t).recording));
    defs.extend(nuisance_options(get));
    defs
}

/// `tau_bounds_us`, `solver` and `bounds`: what is searched, and how.
fn bound_options<T: 'static>(
    get: impl Fn(&mut T) -> &mut FitOptions + Copy + Send + Sync + 'static,
) -> Vec<OptionDef<T>> {
    let d = FitSettings::default();
    vec![
        OptionDef::new(
            "tau_bounds_us",
            Kind::Numbers(&["LO", "HI"]),
            "Bounds of τ with law kuwabara-kono, in µs.",
            move |t, v| {
                let b = exactly("tau_bounds_us", v.numbers(), &["LO", "HI"])?;
                get(t).tau_bounds_us = Some((b[0], b[1]));
                Ok(())
            },
        )
        .default(pair(d.parameters.bounds.of(LawParam::Tau))),
        OptionDef::new(
            "solver",
            Kind::Choice(SolverKind::docs()),
            "Optimiser: gn (bounded Gauss-Newton with a line search) or lbfgs.",
            move |t, v| {
                get(t).solver = v.choice();
                Ok(())
            },
        )
        .default(d.solver.kind.choice_name()),
        OptionDef::new(
            "structure",
            Kind::Choice(Structure::docs()),
            "How the normal equations and the covariance of a fit of several experiments are \
             computed: auto (block-arrow for several experiments, dense for one), dense or \
             arrow (each experiment's own parameters in its own blocks, the shared ones by a \
             Schur complement; linear in the number of experiments). The results agree to \
             rounding.",
            move |t, v| {
                get(t).structure = v.choice();
                Ok(())
            },
        )
        .default(d.solver.structure.choice_name()),
        OptionDef::new(
            "bounds",
            Kind::Numbers(&["ALPHA_LO", "ALPHA_HI", "GAMMA_LO", "GAMMA_HI"]),
            "Bounds of α and γ.",
            move |t, v| {
                let names = ["ALPHA_LO", "ALPHA_HI", "GAMMA_LO", "GAMMA_HI"];
                let b = exactly("bounds", v.numbers(), &names)?;
                get(t).bounds = Some([b[0], b[1], b[2], b[3]]);
                Ok(())
            },
        )
        .default({
            let (a, g) = (
                d.parameters.bounds.of(LawParam::Alpha),
                d.parameters.bounds.of(LawParam::Gamma),
            );
            format!("{},{}", pair(a), pair(g))
        })
        .negative(),
    ]
}

/// `window_us` … `covariance`: the objective, the integrator and the standard errors.
fn objective_options<T: 'static>(
    get: impl Fn(&mut T) -> &mut FitOptions + Copy + Send + Sync + 'static,
) -> Vec<OptionDef<T>> {
    let d = FitSettings::default();
    vec![
        OptionDef::new(
            "window_us",
            Kind::Number,
            "Shortest comparison window T per sensor, µs (slower pulses get 10 rise times).",
            move |t, v| {
                get(t).window_us = Some(v.number());
                Ok(())
            },
        )
        .default(d.objective.window.min_length_us.to_string()),
        OptionDef::new(
            "weights",
            Kind::Numbers(&["WD", "WS"]),
            "Weights of the peak (D) and shape (Δ) residuals.",
            move |t, v| {
                let w = exactly("weights", v.numbers(), &["WD", "WS"])?;
                get(t).weights = Some((w[0], w[1]));
                Ok(())
            },
        )
        .default({
            let w = d.objective.weights;
            format!("{},{}", w.peaks, w.shapes)
        }),
        OptionDef::new(
            "rtol",
            Kind::Number,
            "Integrator tolerance while iterating.",
            move |t, v| {
                get(t).rtol = Some(v.number());
                Ok(())
            },
        )
        .default(d.solver.rtol.to_string()),
        OptionDef::new(
            "final_rtol",
            Kind::Number,
            "Integrator tolerance of the polish and the reported point (at most `rtol`).",
            move |t, v| {
                get(t).final_rtol = Some(v.number());
                Ok(())
            },
        )
        .default(d.solver.final_rtol.to_string()),
        OptionDef::new(
            "max_iterations",
            Kind::Count,
            "Most optimiser iterations.",
            move |t, v| {
                get(t).max_iterations = Some(v.count());
                Ok(())
            },
        )
        .default(d.solver.max_iterations.to_string()),
        OptionDef::new(
            "covariance",
            Kind::Choice(CovarianceMethod::docs()),
            "Residual covariance for the standard errors: hac (AR(1)-prewhitened Newey-West, \
             Andrews' bandwidth) or white (independent samples).",
            move |t, v| {
                get(t).covariance = v.choice();
                Ok(())
            },
        )
        .default(d.uncertainty.method.choice_name()),
    ]
}

/// `trigger_bound_us` … `numerical_budget`: the nuisances and the uncertainty budget.
fn nuisance_options<T: 'static>(
    get: impl Fn(&mut T) -> &mut FitOptions + Copy + Send + Sync + 'static,
) -> Vec<OptionDef<T>> {
    let d = FitSettings::default();
    vec![
        OptionDef::new(
            "trigger_bound_us",
            Kind::Number,
            "Bounds of the trigger offset with `fit_trigger`: t0 in [-B, B] µs.",
            move |t, v| {
                get(t).trigger_bound_us = Some(v.number());
                Ok(())
            },
        )
        .default(d.parameters.trigger_bounds_us.1.to_string())
        .requires(&["fit_trigger"]),
        OptionDef::new(
            "fix",
            Kind::Choices(NuisanceGroup::docs()),
            "Hold these nuisance groups at the manifest's values, comma separated: velocity, \
             gains, rc (default: none; a group with a stated uncertainty is fitted with that \
             prior, one without is held).",
            move |t, v| {
                get(t).fix = v.choices();
                Ok(())
            },
        ),
        OptionDef::new(
            "free",
            Kind::Choices(NuisanceGroup::docs()),
            "Fit these nuisance groups without a prior, comma separated: velocity, gains, rc \
             (default: none). Free gains lose the peak decay's information; free rc needs the \
             manifest's rc_us as a start.",
            move |t, v| {
                get(t).free = v.choices();
                Ok(())
            },
        ),
        OptionDef::new(
            "shared_gains",
            Kind::Switch,
            "In a pooled fit, one gain per sensor bead shared by every experiment that records \
             it (default: a gain per sensor per experiment).",
            move |t, v| {
                get(t).shared_gains = v.switch();
                Ok(())
            },
        ),
        OptionDef::new(
            "numerical_budget",
            Kind::Choice(NumericalBudget::docs()),
            "When to compute the numerical part of the uncertainty budget (the optimum \
             re-solved at a 10x tighter integrator tolerance; one extra simulation): auto (in \
             fits with velocity, gain or RC parameters), always or never.",
            move |t, v| {
                get(t).numerical_budget = v.choice();
                Ok(())
            },
        )
        .default(d.uncertainty.numerical_budget.choice_name()),
    ]
}

/// `lo,hi`.
fn pair((lo, hi): (f64, f64)) -> String {
    format!("{lo},{hi}")
}

impl FitOptions {
    /// The fit settings these options describe (the defaults for anything not given), checked.
    pub fn settings(&self) -> Result<FitSettings, OptionError> {
        let d = FitSettings::default();
        let mut s = d.clone();
        let p = &mut s.parameters;
        p.law = self.law;
        if let Some([alo, ahi, glo, ghi]) = self.bounds {
            p.bounds = p
                .bounds
                .with(LawParam::Alpha, (alo, ahi))
                .with(LawParam::Gamma, (glo, ghi));
        }
        if let Some(t) = self.tau_bounds_us {
            p.bounds = p.bounds.with(LawParam::Tau, t);
        }
        p.fit_trigger = self.recording.fit_trigger;
        if let Some(b) = self.trigger_bound_us {
            if !p.fit_trigger {
                return Err(OptionError::invalid(
                    "`trigger_bound_us` needs `fit_trigger`",
                ));
            }
            if !(b.is_finite() && b > 0.0) {
                return Err(OptionError::invalid(format!(
                    "`trigger_bound_us` {b} (expected a bound > 0 µs)"
                )));
            }
            p.trigger_bounds_us = (-b, b);
        }
        if let Some(g) = self.fix.iter().find(|g| self.free.contains(g)) {
            return Err(OptionError::invalid(format!(
                "`fix` and `free` both name {} (expected each group in at most one)",
                g.choice_name()
            )));
        }
        let mode = |g: NuisanceGroup| {
            if self.fix.contains(&g) {
                NuisanceMode::Fixed
            } else if self.free.contains(&g) {
                NuisanceMode::Free
            } else {
                NuisanceMode::Manifest
            }
        };
        p.velocity = mode(NuisanceGroup::Velocity);
        p.gains = mode(NuisanceGroup::Gains);
        p.rc = mode(NuisanceGroup::Rc);
        p.shared_gains = self.shared_gains;
        s.start.params = self.start.params(self.law)?;
        let o = &mut s.objective;
        o.sensors = self.sensors.clone();
        o.baseline = self.recording.baseline;
        if let Some(w) = self.window_us {
            o.window.min_length_us = w;
        }
        if let Some((peaks, shapes)) = self.weights {
            o.weights.peaks = peaks;
            o.weights.shapes = shapes;
        }
        let solver = &mut s.solver;
        solver.kind = self.solver;
        solver.structure = self.structure;
        solver.rtol = self.rtol.unwrap_or(d.solver.rtol);
        solver.final_rtol = self
            .final_rtol
            .unwrap_or(d.solver.final_rtol.min(solver.rtol));
        solver.max_iterations = self.max_iterations.unwrap_or(d.solver.max_iterations);
        s.uncertainty.method = self.covariance;
        s.uncertainty.numerical_budget = self.numerical_budget;
        s.solver.check_limits().map_err(OptionError::Limit)?;
        s.validate()?;
        Ok(s)
    }

    /// The paper's protocol and the pooled fits combine (α, γ): refused for a law without both.
    pub fn require_alpha_gamma(&self, what: &str) -> Result<(), OptionError> {
        if self.law.is_alpha_gamma() {
            return Ok(());
        }
        Err(OptionError::invalid(format!(
            "{what} combine (alpha, gamma) fits; law {} has {} (expected `law` laplacian or \
             contact with them)",
            self.law,
            self.law.param_names().join(", ")
        )))
    }
}

/// `granfit fit`'s options: the fit's, the output and the protocols.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FitCommand {
    /// The fit options.
    pub fit: FitOptions,
    /// `json` (command line: one JSON document instead of the table).
    pub json: bool,
    /// `protocol`.
    pub protocol: Protocol,
    /// `pooled`.
    pub pooled: bool,
    /// `results`, `resume`, `shard`.
    pub results: ResultsOptions,
}

impl CommandOptions for FitCommand {
    const COMMAND: &'static str = "fit";

    /// The options of `granfit fit` (`granfit.fit`).
    fn options() -> Options<Self> {
        let mut defs = fit_options(|c: &mut Self| &mut c.fit);
        defs.extend(protocol_options(
            |c: &mut Self| &mut c.protocol,
            |c| &mut c.pooled,
        ));
        defs.push(json_option(|c: &mut Self| &mut c.json));
        defs.extend(results_options(|c: &mut Self| &mut c.results));
        Options::new(defs)
    }
}

impl FitCommand {
    /// Checks the combination: the paper's protocol and pooling need (α, γ).
    pub fn check(&self) -> Result<(), OptionError> {
        if self.protocol == Protocol::Paper || self.pooled {
            self.fit
                .require_alpha_gamma("`protocol` paper and `pooled`")?;
        }
        Ok(())
    }
}

/// `protocol` and `pooled`.
fn protocol_options<T: 'static>(
    protocol: impl Fn(&mut T) -> &mut Protocol + Copy + Send + Sync + 'static,
    pooled: impl Fn(&mut T) -> &mut bool + Copy + Send + Sync + 'static,
) -> Vec<OptionDef<T>> {
    vec![
        OptionDef::new(
            "protocol",
            Kind::Choice(Protocol::docs()),
            "joint: all sensors in one fit per experiment; paper (alias both): also the paper's \
             protocol beside it (one fit per sensor at four sensors spread along the chain, \
             averaged; each started from the joint fit, which is always done).",
            move |t, v| {
                *protocol(t) = v.choice();
                Ok(())
            },
        )
        .default(Protocol::default().choice_name()),
        OptionDef::new(
            "pooled",
            Kind::Switch,
            "Also fit one (α, γ) shared by all experiments of each material.",
            move |t, v| {
                *pooled(t) = v.switch();
                Ok(())
            },
        ),
    ]
}

/// `json`: the command line's JSON output (Python returns the document as a dict).
pub fn json_option<T: 'static>(
    get: impl Fn(&mut T) -> &mut bool + Copy + Send + Sync + 'static,
) -> OptionDef<T> {
    OptionDef::new(
        "json",
        Kind::Switch,
        "One JSON document on stdout instead of the text report.",
        move |t, v| {
            *get(t) = v.switch();
            Ok(())
        },
    )
    .only(Front::Cli)
}

/// Where `granfit table` writes its CSV when `csv` is not given (the current folder); Python's
/// `granfit.table` writes none then.
pub const TABLE_CSV: &str = "granfit-table.csv";

/// `granfit table`'s options: the fit's, the CSV and the protocols.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TableCommand {
    /// The fit options.
    pub fit: FitOptions,
    /// `csv`.
    pub csv: Option<PathBuf>,
    /// `paper`.
    pub paper: bool,
    /// `no_pooled`.
    pub no_pooled: bool,
    /// `results`, `resume`, `shard`.
    pub results: ResultsOptions,
}

impl CommandOptions for TableCommand {
    const COMMAND: &'static str = "table";

    /// The options of `granfit table` (`granfit.table`).
    fn options() -> Options<Self> {
        let mut defs = fit_options(|c: &mut Self| &mut c.fit);
        defs.extend([
            OptionDef::new(
                "csv",
                Kind::Path,
                format!(
                    "CSV output, never one of the inputs (default: the command line writes \
                     {TABLE_CSV} in the current folder; Python writes none)."
                ),
                |c: &mut Self, v| {
                    c.csv = Some(v.path());
                    Ok(())
                },
            ),
            OptionDef::new(
                "paper",
                Kind::Switch,
                "Also run the paper's per-sensor protocol (four sensors per experiment, averaged).",
                |c: &mut Self, v| {
                    c.paper = v.switch();
                    Ok(())
                },
            ),
            OptionDef::new(
                "no_pooled",
                Kind::Switch,
                "Skip the pooled fits (one (α, γ) per material).",
                |c: &mut Self, v| {
                    c.no_pooled = v.switch();
                    Ok(())
                },
            ),
        ]);
        defs.extend(results_options(|c: &mut Self| &mut c.results));
        Options::new(defs)
    }
}

impl TableCommand {
    /// Checks the combination: Table I combines (α, γ) fits.
    pub fn check(&self) -> Result<(), OptionError> {
        self.fit.require_alpha_gamma("Table I and the pooled fits")
    }
}

/// The [`Value`] a documented default text stands for, parsed as the command line parses it:
/// the tests compare it with the library's default.
pub fn parse_default<T>(def: &OptionDef<T>) -> Option<Result<Value, OptionError>> {
    def.default
        .as_deref()
        .map(|text| super::parse_text(def.name, def.kind, text))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every documented default, applied, gives the settings of no option at all.
    #[test]
    fn documented_defaults_are_the_library_defaults() {
        let opts = FitCommand::options();
        let none = FitCommand::default().fit.settings().unwrap();
        assert_eq!(none, FitSettings::default());
        for def in opts.iter() {
            let Some(v) = parse_default(def) else {
                continue;
            };
            let v = v.unwrap_or_else(|e| panic!("{}: {e}", def.name));
            let mut c = FitCommand::default();
            if def.name == "trigger_bound_us" {
                c.fit.recording.fit_trigger = true;
            }
            def.set(&mut c, v).unwrap();
            let mut want = none.clone();
            want.parameters.fit_trigger = c.fit.recording.fit_trigger;
            assert_eq!(c.fit.settings().unwrap(), want, "{}", def.name);
        }
    }

    #[test]
    fn options_name_the_option() {
        let opts = FitCommand::options();
        let mut c = FitCommand::default();
        let e = opts
            .set(&mut c, "weights", Value::Numbers(vec![1.0]))
            .unwrap_err();
        assert_eq!(
            e.render(super::super::Spelling::Cli),
            "--weights takes 2 numbers WD,WS (got 1)"
        );
        c.fit.start.values[LawParam::Alpha as usize] = Some(1.7);
        let e = c.fit.settings().unwrap_err();
        assert_eq!(
            e.render(super::super::Spelling::Python),
            "alpha0 and gamma0 go together (give both or neither)"
        );
        let mut c = FitCommand::default();
        c.fit.rtol = Some(0.5);
        let e = c.fit.settings().unwrap_err();
        assert!(
            e.render(super::super::Spelling::Cli)
                .starts_with("--rtol 0.5 is not allowed"),
            "{e}"
        );
    }
}

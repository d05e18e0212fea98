//! What a fit can be told: the (α, γ) box, the optimiser, the integrator tolerances, the
//! convergence tolerances, the trigger offsets, and how each nuisance group (impact velocity,
//! sensor gains, RC) is treated ([`NuisanceMode`]: as the manifest says by default). [`super::parameters::ParameterLayout::for_fit`]
//! turns these into the fit's parameter vector.

pub use super::parameters::{NuisanceGroup, NuisanceMode, ParameterKind};
use super::uncertainty::UncertaintySettings;
use super::FitError;
use crate::chain::law::{Law, LawParam, Params, StepSize};
use crate::estimate::objective::ObjectiveSettings;
use crate::limits::{self, LimitError};
use crate::signal::baseline::BaselineRule;
use serde::Serialize;

/// Box bounds on the law's parameters θ, enforced on every step: one `(lo, hi)` per
/// [`LawParam`], by default its table's ([`crate::chain::law::LawParamSpec::bounds`]: α ∈
/// [0.5, 3], γ ∈ [−50, −1e-6], τ ∈ [0, 10] µs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    boxes: [(f64, f64); 3],
}

impl Default for Bounds {
    fn default() -> Self {
        Bounds {
            boxes: LawParam::ALL.map(|p| p.spec().bounds),
        }
    }
}

impl Bounds {
    /// The box of `param`.
    pub fn of(&self, param: LawParam) -> (f64, f64) {
        self.boxes[param as usize]
    }

    /// The same bounds with `param` in `[lo, hi]`.
    pub fn with(mut self, param: LawParam, lo_hi: (f64, f64)) -> Self {
        self.boxes[param as usize] = lo_hi;
        self
    }

    /// Each box is finite with lo < hi, and lo a value its parameter allows (α > 0, τ ≥ 0).
    pub fn validate(&self) -> Result<(), String> {
        for p in LawParam::ALL {
            let (lo, hi) = self.of(p);
            if !(lo.is_finite() && hi.is_finite() && p.allows(lo) && lo < hi) {
                let rule = match p {
                    LawParam::Alpha => "0 < lo < hi",
                    LawParam::Gamma => "lo < hi",
                    LawParam::Tau => "0 <= lo < hi",
                };
                return Err(format!(
                    "{} bounds [{lo}, {hi}] (expected {rule}, finite)",
                    p.name()
                ));
            }
        }
        Ok(())
    }

    /// θ clipped into the box.
    pub fn clip(&self, p: Params) -> Params {
        let theta: Vec<f64> = p
            .iter()
            .map(|(q, v)| {
                let (lo, hi) = self.of(q);
                v.clamp(lo, hi)
            })
            .collect();
        p.with_theta(&theta)
    }

    /// Whether the law's parameters of `p` are inside the box.
    pub fn contains(&self, p: &Params) -> bool {
        p.iter().all(|(q, v)| {
            let (lo, hi) = self.of(q);
            v >= lo && v <= hi
        })
    }
}

/// The optimiser. On the command line: `gn` (alias `gauss-newton`, `gauss_newton`) or `lbfgs`
/// (alias `l-bfgs`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum SolverKind {
    /// Bounded Gauss–Newton with a line search ([`super::gauss_newton`]; default).
    #[default]
    #[value(name = "gn", alias = "gauss-newton", alias = "gauss_newton")]
    GaussNewton,
    /// L-BFGS on box-transformed parameters ([`super::lbfgs`]).
    #[value(alias = "l-bfgs")]
    Lbfgs,
}

impl std::str::FromStr for SolverKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        <Self as clap::ValueEnum>::from_str(s, true)
            .map_err(|_| format!("unknown solver '{s}' (expected gn or lbfgs)"))
    }
}

/// Everything a fit can be told; see each field for its default.
#[derive(Debug, Clone, PartialEq)]
pub struct FitSettings {
    /// The dissipation law (default [`Law::Laplacian`], the paper's Eq. 1).
    pub law: Law,
    /// Law parameters held at a value instead of fitted (default none; `granfit profile`
    /// holds one at a time). Each must be a parameter of `law`, at most once, inside its bounds.
    pub hold: Vec<(LawParam, f64)>,
    /// Sensor beads to fit (default `None`: every recorded sensor).
    pub sensors: Option<Vec<usize>>,
    /// Optimiser (default Gauss–Newton).
    pub solver: SolverKind,
    /// Start (default `None`: the deterministic start search of [`super::start`]).
    pub start: Option<Params>,
    /// Bounds (default α ∈ [0.5, 3], γ ∈ [−50, −1e-6], τ ∈ [0, 10] µs).
    pub bounds: Bounds,
    /// Objective: windows, peak estimator, weights (default [`ObjectiveSettings::default`]).
    pub objective: ObjectiveSettings,
    /// Integrator tolerance while iterating (default 1e-6: 2.8e-4 of the peak, well below 1 %
    /// noise, at a third of the cost of the default 3e-9).
    pub rtol: f64,
    /// Integrator tolerance of the polish iterations and the reported point (default 1e-7: on
    /// noise-free synthetic data the fit is then within 2e-4 of the true α and 4e-4 of γ,
    /// under 5 % of the standard errors at 1 % noise; at 1e-6 throughout the bias reaches
    /// 2e-3 in α, 0.7 standard errors).
    pub final_rtol: f64,
    /// Most iterations, polish included (default 30; L-BFGS gets P/2 times as many for P
    /// parameters, see [`super::lbfgs`]).
    pub max_iterations: u64,
    /// Convergence: the last step is shorter than this many standard errors (default 0.05;
    /// see [`super::gauss_newton`]).
    pub step_tol_se: f64,
    /// Convergence, alternatively: last step |Δα| ≤ this (default 1e-4).
    pub xtol_alpha: f64,
    /// Convergence: last step |Δγ| ≤ this × |γ| (default 1e-4).
    pub xtol_gamma_rel: f64,
    /// Convergence: last step |Δτ| ≤ this × max(τ, 1e-3 µs) (Kuwabara–Kono; default 1e-4).
    pub xtol_tau_rel: f64,
    /// Standard errors (default HAC with Andrews' bandwidth).
    pub uncertainty: UncertaintySettings,
    /// Also fit a trigger offset t₀ (µs) per experiment: the model is compared as
    /// `F(t_file + t₀)`, for recordings whose t = 0 is not exactly the striker's first contact
    /// (default false; real recordings should turn it on). See [`super::problem`].
    pub fit_trigger: bool,
    /// Bounds of every trigger offset (µs; default ±5: an oscilloscope's trigger is a fraction
    /// of a µs to a few µs off; a steel pulse rises in ≈ 7 µs).
    pub trigger_bounds_us: (f64, f64),
    /// Start of the trigger offsets, one per experiment (default `None`: estimated at the
    /// start, see [`super::start`]).
    pub trigger_start_us: Option<Vec<f64>>,
    /// Convergence: last step |Δt₀| ≤ this for every trigger offset (µs; default 1e-4, a few
    /// percent of a steel experiment's standard error of t₀).
    pub xtol_trigger_us: f64,
    /// The impact velocity (default [`NuisanceMode::Manifest`]: fitted with the prior
    /// N(v, `impact_velocity_sd_m_s`) when the manifest states that sd, else fixed at v).
    pub velocity: NuisanceMode,
    /// The sensor gains (default [`NuisanceMode::Manifest`]: fitted with the prior
    /// N(gain, gain_sd) of `[sensors]` when a gain_sd is stated, else fixed at the stated gain).
    pub gains: NuisanceMode,
    /// The sensors' RC time constant (default [`NuisanceMode::Manifest`]: fitted with the prior
    /// N(rc_us, rc_sd_us) when both are stated, fixed at rc_us when only it is, else no RC).
    pub rc: NuisanceMode,
    /// In a pooled fit, one gain per sensor bead shared by every experiment that records it
    /// (default false: a gain per sensor per experiment; their priors must then agree).
    pub shared_gains: bool,
    /// A fitted velocity stays within `v_stated · (1 ± this)` (default 0.2).
    pub velocity_bounds_rel: f64,
    /// Bounds of a fitted gain (default [0.5, 2]; widened to hold the stated gain).
    pub gain_bounds: (f64, f64),
    /// Bounds of a fitted RC constant (µs; default [10, 1e6]; widened to hold the stated one).
    pub rc_bounds_us: (f64, f64),
    /// Convergence: last step |Δv| ≤ this × v (default 1e-5).
    pub xtol_velocity_rel: f64,
    /// Convergence: last step |Δg| ≤ this (default 1e-5).
    pub xtol_gain: f64,
    /// Convergence: last step |Δτ| ≤ this × τ (default 1e-4).
    pub xtol_rc_rel: f64,
    /// When to report the numerical part of the uncertainty budget: the optimum re-solved (one
    /// Gauss–Newton step from it) at a 10× tighter integrator tolerance, and how far α̂, γ̂ move
    /// (default [`NumericalBudget::Auto`]: in fits with velocity, gain or RC parameters; it costs
    /// one simulation at `final_rtol / 10`, as much as the rest of a plain fit for PTFE).
    pub numerical_budget: NumericalBudget,
    /// Fewest pre-pulse samples the per-sensor noise (sd and lag-1 autocorrelation) is
    /// estimated from (default 50); with fewer, and priors in the fit, from the residuals of a
    /// preliminary fit without priors ([`crate::signal::noise`]).
    pub min_noise_samples: usize,
}

impl Default for FitSettings {
    fn default() -> Self {
        FitSettings {
            law: Law::Laplacian,
            hold: Vec::new(),
            sensors: None,
            solver: SolverKind::GaussNewton,
            start: None,
            bounds: Bounds::default(),
            objective: ObjectiveSettings::default(),
            rtol: 1e-6,
            final_rtol: 1e-7,
            max_iterations: 30,
            step_tol_se: 0.05,
            xtol_alpha: 1e-4,
            xtol_gamma_rel: 1e-4,
            xtol_tau_rel: 1e-4,
            uncertainty: UncertaintySettings::default(),
            fit_trigger: false,
            trigger_bounds_us: DEFAULT_TRIGGER_BOUNDS_US,
            trigger_start_us: None,
            xtol_trigger_us: 1e-4,
            velocity: NuisanceMode::Manifest,
            gains: NuisanceMode::Manifest,
            rc: NuisanceMode::Manifest,
            shared_gains: false,
            velocity_bounds_rel: 0.2,
            gain_bounds: (0.5, 2.0),
            rc_bounds_us: (10.0, 1e6),
            xtol_velocity_rel: 1e-5,
            xtol_gain: 1e-5,
            xtol_rc_rel: 1e-4,
            numerical_budget: NumericalBudget::Auto,
            min_noise_samples: 50,
        }
    }
}

/// Default bounds of a fitted trigger offset (µs).
pub const DEFAULT_TRIGGER_BOUNDS_US: (f64, f64) = (-5.0, 5.0);

impl FitSettings {
    /// The convergence tolerance of a step in the law parameter `param` (`xtol_alpha`,
    /// `xtol_gamma_rel`, `xtol_tau_rel`).
    pub fn law_xtol(&self, param: LawParam) -> StepSize {
        let factor = match param {
            LawParam::Alpha => return StepSize::Absolute(self.xtol_alpha),
            LawParam::Gamma => self.xtol_gamma_rel,
            LawParam::Tau => self.xtol_tau_rel,
        };
        match param.spec().xtol {
            StepSize::Relative { floor, .. } => StepSize::Relative { factor, floor },
            StepSize::Absolute(_) => StepSize::Absolute(factor),
        }
    }

    /// The default settings, reading the recording with `baseline` and fitting a trigger
    /// offset when `fit_trigger` (what `granfit scan` and `granfit plot` fit).
    pub fn for_recording(baseline: BaselineRule, fit_trigger: bool) -> Self {
        let mut s = FitSettings::default();
        s.objective.baseline = baseline;
        s.fit_trigger = fit_trigger;
        s
    }

    /// Checks the sizes of the [`limits`]: `rtol` and `final_rtol` in
    /// [[`MIN_RTOL`](crate::limits::MIN_RTOL), 0.01), `max_iterations` at most
    /// [`MAX_ITERATIONS`](crate::limits::MAX_ITERATIONS). Also part of
    /// [`FitSettings::validate`].
    pub fn check_limits(&self) -> Result<(), LimitError> {
        limits::check_rtol("rtol", self.rtol, 1e-2)?;
        limits::check_rtol("final_rtol", self.final_rtol, 1e-2)?;
        limits::check_iterations("max_iterations", self.max_iterations)
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<(), FitError> {
        let bad = |m: String| Err(FitError::Settings(m));
        self.bounds.validate().map_err(FitError::Settings)?;
        let (tl, th) = self.trigger_bounds_us;
        if !(tl.is_finite() && th.is_finite() && tl < th) {
            return bad(format!(
                "trigger bounds [{tl}, {th}] µs (expected lo < hi, finite)"
            ));
        }
        if let Some(t) = &self.trigger_start_us {
            if let Some(v) = t.iter().find(|v| !(**v >= tl && **v <= th)) {
                return bad(format!(
                    "trigger start {v} µs is outside the trigger bounds [{tl}, {th}] µs"
                ));
            }
        }
        self.objective.validate()?;
        for (name, v) in [("rtol", self.rtol), ("final_rtol", self.final_rtol)] {
            if !(v.is_finite() && v > 0.0 && v < 1e-2) {
                return bad(format!("{name} = {v} (expected 0 < {name} < 0.01)"));
            }
        }
        if self.final_rtol > self.rtol {
            return bad(format!(
                "final_rtol = {} is looser than rtol = {} (expected final_rtol <= rtol)",
                self.final_rtol, self.rtol
            ));
        }
        if self.max_iterations == 0 {
            return bad("max_iterations = 0 (expected >= 1)".into());
        }
        self.check_limits()
            .map_err(|e| FitError::Settings(e.to_string()))?;
        for (name, v) in [
            ("step_tol_se", self.step_tol_se),
            ("xtol_alpha", self.xtol_alpha),
            ("xtol_gamma_rel", self.xtol_gamma_rel),
            ("xtol_tau_rel", self.xtol_tau_rel),
            ("xtol_trigger_us", self.xtol_trigger_us),
            ("xtol_velocity_rel", self.xtol_velocity_rel),
            ("xtol_gain", self.xtol_gain),
            ("xtol_rc_rel", self.xtol_rc_rel),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(format!("{name} = {v} (expected > 0)"));
            }
        }
        if let Some(p) = self.start {
            let b = &self.bounds;
            if p.law() != self.law {
                return bad(format!(
                    "start is of law {} but the fit's law is {}",
                    p.law(),
                    self.law
                ));
            }
            if !b.contains(&p) {
                let join = |f: &dyn Fn(LawParam, f64) -> String| {
                    p.iter()
                        .map(|(q, v)| f(q, v))
                        .collect::<Vec<_>>()
                        .join(", ")
                };
                return bad(format!(
                    "start ({}) is outside the bounds {}",
                    join(&|q, v| format!("{q} {v}")),
                    join(&|q, _| {
                        let (lo, hi) = b.of(q);
                        format!("{q} [{lo}, {hi}]")
                    })
                ));
            }
        }
        for (i, (k, v)) in self.hold.iter().enumerate() {
            if !self.law.has(*k) {
                return bad(format!(
                    "hold: {k:?} is not a parameter of law {} (expected one of {})",
                    self.law,
                    self.law.param_names().join(", ")
                ));
            }
            if self.hold[..i].iter().any(|(x, _)| x == k) {
                return bad(format!("hold: {k:?} is held twice"));
            }
            let (lo, hi) = self.bounds.of(*k);
            if !(v.is_finite() && *v >= lo && *v <= hi) {
                return bad(format!(
                    "hold: {k} = {v} is outside its bounds [{lo}, {hi}]"
                ));
            }
        }
        // Every law parameter may be held (a profile of a one-parameter law): the fit then
        // moves the nuisances only, and a fit with nothing left to move is refused by the driver.
        if let Some(s) = &self.sensors {
            if s.is_empty() {
                return bad("sensors: empty list (expected at least one bead)".into());
            }
        }
        let r = self.velocity_bounds_rel;
        if !(r.is_finite() && r > 0.0 && r < 1.0) {
            return bad(format!("velocity_bounds_rel = {r} (expected 0 < r < 1)"));
        }
        let (gl, gh) = self.gain_bounds;
        if !(gl.is_finite() && gh.is_finite() && gl > 0.0 && gl < gh) {
            return bad(format!(
                "gain bounds [{gl}, {gh}] (expected 0 < lo < hi, finite)"
            ));
        }
        let (rl, rh) = self.rc_bounds_us;
        if !(rl.is_finite() && rh.is_finite() && rl > 0.0 && rl < rh) {
            return bad(format!(
                "rc bounds [{rl}, {rh}] µs (expected 0 < lo < hi, finite)"
            ));
        }
        if self.min_noise_samples < 10 {
            return bad(format!(
                "min_noise_samples = {} (expected >= 10)",
                self.min_noise_samples
            ));
        }
        if let Some(b) = self.uncertainty.bandwidth_samples {
            if !(b.is_finite() && b >= 1.0) {
                return bad(format!("bandwidth_samples = {b} (expected >= 1)"));
            }
        }
        Ok(())
    }
}

/// When the numerical part of the uncertainty budget is computed
/// ([`FitSettings::numerical_budget`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum NumericalBudget {
    /// In fits with velocity, gain or RC parameters (the default), where the budget matters
    /// most; plain (α, γ[, t₀]) fits keep their speed.
    #[default]
    Auto,
    /// In every fit.
    Always,
    /// Never (the budget's `numerical` is then null).
    Never,
}

impl NumericalBudget {
    /// Whether a fit with (`true`) or without velocity, gain or RC parameters computes it.
    pub fn applies(self, has_nuisances: bool) -> bool {
        match self {
            NumericalBudget::Auto => has_nuisances,
            NumericalBudget::Always => true,
            NumericalBudget::Never => false,
        }
    }
}

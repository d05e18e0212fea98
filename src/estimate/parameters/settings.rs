//! What a fit is told about its parameters ([`ParameterSettings`]): the law and the law
//! parameters it holds, the box of each law parameter ([`Bounds`]), the trigger offsets, how each
//! nuisance group (impact velocity, sensor gains, RC) is treated ([`NuisanceMode`]: as the
//! manifest says by default) and bounded, and when a step in each counts as converged
//! ([`StepTolerances`]); the bounds of `docs/model.md` §7 ("Optimiser") and the nuisances of §8.
//! [`super::ParameterLayout::for_members`] turns them into the fit's parameter vector.

use super::kinds::NuisanceMode;
use crate::chain::law::{Law, LawParam, Params, StepSize};
use crate::settings::{check_box, require, SettingsError};

/// Default bounds of a fitted trigger offset (µs): an oscilloscope's trigger is a fraction of a
/// µs to a few µs off; a steel pulse rises in ≈ 7 µs.
pub const DEFAULT_TRIGGER_BOUNDS_US: (f64, f64) = (-5.0, 5.0);

/// Everything a fit is told about its parameters; see each field for its default.
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterSettings {
    /// The dissipation law (default [`Law::Laplacian`], the paper's Eq. 1).
    pub law: Law,
    /// Law parameters held at a value instead of fitted (default none; `granfit profile`
    /// holds one at a time). Each must be a parameter of `law`, at most once, inside its bounds.
    pub hold: Vec<(LawParam, f64)>,
    /// Bounds of the law's parameters (default: their table's, α ∈ [0.5, 3], γ ∈ [−50, −1e-6],
    /// τ ∈ [0, 10] µs).
    pub bounds: Bounds,
    /// Also fit a trigger offset t₀ (µs) per experiment: the model is compared as
    /// `F(t_file + t₀)`, for recordings whose t = 0 is not exactly the striker's first contact
    /// (default false; real recordings should turn it on).
    pub fit_trigger: bool,
    /// Bounds of every trigger offset (µs; default ±5, [`DEFAULT_TRIGGER_BOUNDS_US`]).
    pub trigger_bounds_us: (f64, f64),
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
    /// When a step in each parameter counts as converged (default [`StepTolerances::default`]).
    pub tolerances: StepTolerances,
}

impl Default for ParameterSettings {
    fn default() -> Self {
        ParameterSettings {
            law: Law::Laplacian,
            hold: Vec::new(),
            bounds: Bounds::default(),
            fit_trigger: false,
            trigger_bounds_us: DEFAULT_TRIGGER_BOUNDS_US,
            velocity: NuisanceMode::Manifest,
            gains: NuisanceMode::Manifest,
            rc: NuisanceMode::Manifest,
            shared_gains: false,
            velocity_bounds_rel: 0.2,
            gain_bounds: (0.5, 2.0),
            rc_bounds_us: (10.0, 1e6),
            tolerances: StepTolerances::default(),
        }
    }
}

impl ParameterSettings {
    /// Checks every field (the law parameters' starts are checked by the fit settings).
    pub fn validate(&self) -> Result<(), SettingsError> {
        self.bounds.validate()?;
        check_box(
            "trigger bounds",
            self.trigger_bounds_us,
            " µs",
            |_| true,
            "lo < hi",
        )?;
        self.tolerances.validate()?;
        for (i, (k, v)) in self.hold.iter().enumerate() {
            if !self.law.has(*k) {
                return Err(SettingsError::HoldForeign {
                    param: *k,
                    law: self.law,
                    names: self.law.param_names().join(", "),
                });
            }
            if self.hold[..i].iter().any(|(x, _)| x == k) {
                return Err(SettingsError::HoldTwice(*k));
            }
            let (lo, hi) = self.bounds.of(*k);
            if !(v.is_finite() && *v >= lo && *v <= hi) {
                return Err(SettingsError::HoldOutside {
                    param: *k,
                    value: *v,
                    lo,
                    hi,
                });
            }
        }
        let r = self.velocity_bounds_rel;
        require(
            r.is_finite() && r > 0.0 && r < 1.0,
            "velocity_bounds_rel",
            r,
            "0 < r < 1",
        )?;
        check_box(
            "gain bounds",
            self.gain_bounds,
            "",
            |lo| lo > 0.0,
            "0 < lo < hi",
        )?;
        check_box(
            "rc bounds",
            self.rc_bounds_us,
            " µs",
            |lo| lo > 0.0,
            "0 < lo < hi",
        )
    }
}

/// When a step in a parameter counts as converged; see each field for its default.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepTolerances {
    /// Per law parameter (by [`LawParam`]): its table's ([`crate::chain::law::LawParamSpec::xtol`]:
    /// |Δα| ≤ 1e-4, |Δγ| ≤ 1e-4 × max(|γ|, 1e-3), |Δτ| ≤ 1e-4 × max(τ, 1e-3 µs)).
    pub law: [StepSize; 3],
    /// |Δt₀| ≤ this for every trigger offset (µs; default 1e-4, a few percent of a steel
    /// experiment's standard error of t₀).
    pub trigger_us: f64,
    /// |Δv| ≤ this × max(v, 1e-3 m/s) (default 1e-5).
    pub velocity_rel: f64,
    /// |Δg| ≤ this (default 1e-5).
    pub gain: f64,
    /// |Δτ_RC| ≤ this × max(τ_RC, 1 µs) (default 1e-4).
    pub rc_rel: f64,
}

impl Default for StepTolerances {
    fn default() -> Self {
        StepTolerances {
            law: LawParam::ALL.map(|p| p.spec().xtol),
            trigger_us: 1e-4,
            velocity_rel: 1e-5,
            gain: 1e-5,
            rc_rel: 1e-4,
        }
    }
}

impl StepTolerances {
    /// The tolerance of law parameter `param`.
    pub fn of(&self, param: LawParam) -> StepSize {
        self.law[param as usize]
    }

    /// Every tolerance is finite and > 0.
    pub fn validate(&self) -> Result<(), SettingsError> {
        for p in LawParam::ALL {
            let (StepSize::Absolute(v) | StepSize::Relative { factor: v, .. }) = self.of(p);
            require(v.is_finite() && v > 0.0, &format!("xtol of {p}"), v, "> 0")?;
        }
        for (name, v) in [
            ("xtol_trigger_us", self.trigger_us),
            ("xtol_velocity_rel", self.velocity_rel),
            ("xtol_gain", self.gain),
            ("xtol_rc_rel", self.rc_rel),
        ] {
            require(v.is_finite() && v > 0.0, name, v, "> 0")?;
        }
        Ok(())
    }
}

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
    pub fn validate(&self) -> Result<(), SettingsError> {
        for p in LawParam::ALL {
            let rule = match p {
                LawParam::Alpha => "0 < lo < hi",
                LawParam::Gamma => "lo < hi",
                LawParam::Tau => "0 <= lo < hi",
            };
            check_box(
                format!("{p} bounds"),
                self.of(p),
                "",
                |lo| p.allows(lo),
                rule,
            )?;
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

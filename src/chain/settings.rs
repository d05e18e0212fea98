//! How a simulation is run ([`SimSettings`]): the integrator's tolerances and method, when the
//! stiff solver takes over, and which beads are skipped; with their defaults and checks.

use super::error::SimError;
use super::model::{LawParam, Params};
use crate::limits;
use crate::ode::{Method, StiffSolver};

/// Settings of a simulation; see each field for its default.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimSettings {
    /// Relative tolerance of the integrator's local error test (default 3e-9: traces within
    /// 1e-6 of the peak force of a 1e-13 reference on the paper's scenes; see the README's
    /// work-precision table).
    pub rtol: f64,
    /// Include the sensitivities in the error test (default false: the step sequence is the
    /// state's, and sensitivities ride along).
    pub sensitivities_in_error_control: bool,
    /// Skip beads at rest ahead of the wave and beads in free flight behind it (default true).
    pub skip_inactive: bool,
    /// A bead ahead of the wave joins the integration when the contact force it would feel
    /// exceeds this fraction of the scene's force scale (default 1e-12).
    pub front_force_rel: f64,
    /// A bead behind the wave is frozen (moved at constant velocity, not integrated) when it is
    /// not approaching either neighbour and its contact and damping forces are below this
    /// fraction of the scene's force scale (default 1e-9); woken when a neighbour presses on it
    /// with 100× that. 0 freezes only beads in exact free flight — what every law but the
    /// paper's `laplacian` does whatever this value (`docs/model.md`, "Dissipation laws").
    pub quiet_force_rel: f64,
    /// With `skip_inactive`: also freeze for good the beads behind the wave that no
    /// disturbance can carry to a requested output before the last requested time (a
    /// domain-of-dependence cut: farther from every sensor bead, its neighbours and every
    /// requested contact than 1.2 × the chain's largest sound speed × the time left + 30 beads,
    /// the speed bounded by the largest compression seen and by the energy left;
    /// `docs/model.md`, "Skipping beads at rest and in free flight"). Default true; the
    /// `final_state` of beads so cut is their constant-velocity extrapolation from the cut.
    pub dependence_cut: bool,
    /// Largest number of attempted steps (default 5 000 000).
    pub max_steps: usize,
    /// Runge–Kutta pair (default DOPRI5).
    pub method: Method,
    /// When to integrate with the linearly implicit Rosenbrock–W method instead of `method`
    /// (default [`StiffSolver::Auto`]: for `laplacian` and `contact` with α < 1, the stiff
    /// regime; `docs/model.md`, "Stiff regime").
    pub stiff: StiffSolver,
    /// Relative tolerance of the Rosenbrock–W method (default `None`: [`STIFF_RTOL_PER_RTOL`]
    /// × `rtol`, 1e-8 at the default `rtol`: traces within 2.1e-6 of the peak of a tight
    /// reference on the benchmark scene at (0.5, −100)).
    pub stiff_rtol: Option<f64>,
}

/// The Rosenbrock–W method's default relative tolerance per unit of `rtol` (1e-8 at the
/// default 3e-9; measured in `tests/it/stiff.rs`).
pub const STIFF_RTOL_PER_RTOL: f64 = 1e-8 / 3e-9;

/// The stiff path's [`SimSettings::front_force_rel`] (at most): a bead joins the integration
/// as soon as it is touched. With α < 1 a contact's damping `|δ̇|^α` is far larger than its
/// Hertz force while the compression is tiny: at the default 1e-12 neglecting it ahead of the
/// wave cost 4.5e-5 of the peak on the benchmark scene at (0.5, −100), at 1e-30 1.3e-6 (the
/// rtol-level error), and below that nothing changes. The sub-linear damping carries the
/// disturbance far ahead of the pulse anyway: 875 rather than 866 beads per evaluation on
/// average on the 1000-bead 5 m/s chain.
pub const STIFF_FRONT_FORCE_REL: f64 = 1e-200;

impl Default for SimSettings {
    fn default() -> Self {
        SimSettings {
            rtol: 3e-9,
            sensitivities_in_error_control: false,
            skip_inactive: true,
            front_force_rel: 1e-12,
            quiet_force_rel: 1e-9,
            dependence_cut: true,
            max_steps: 5_000_000,
            method: Method::default(),
            stiff: StiffSolver::default(),
            stiff_rtol: None,
        }
    }
}

impl SimSettings {
    /// The reference accuracy of the tests and benchmarks: rtol 1e-13, otherwise default.
    pub fn reference() -> Self {
        SimSettings {
            rtol: 1e-13,
            ..Default::default()
        }
    }

    /// Whether a run with `p` uses the Rosenbrock–W method ([`SimSettings::stiff`]).
    pub fn is_stiff(&self, p: &Params) -> bool {
        match self.stiff {
            StiffSolver::Never => false,
            StiffSolver::Always => true,
            StiffSolver::Auto => p.get(LawParam::Alpha).is_some_and(|a| a < 1.0),
        }
    }

    /// The Rosenbrock–W method's relative tolerance ([`SimSettings::stiff_rtol`]).
    pub fn stiff_rtol(&self) -> f64 {
        self.stiff_rtol
            .unwrap_or((STIFF_RTOL_PER_RTOL * self.rtol).min(0.1))
    }

    /// Checks the ranges: `rtol` and `stiff_rtol` in [[`limits::MIN_RTOL`], 1),
    /// `front_force_rel` in (0, 1), `quiet_force_rel` in [0, 1).
    pub fn validate(&self) -> Result<(), SimError> {
        if let Some(r) = self.stiff_rtol {
            if !(r.is_finite() && r > 0.0 && r < 1.0) {
                return Err(SimError::Settings(format!(
                    "stiff_rtol = {r} (expected 0 < stiff_rtol < 1)"
                )));
            }
            limits::check_rtol("stiff_rtol", r, 1.0)?;
        }
        if !(self.rtol.is_finite() && self.rtol > 0.0 && self.rtol < 1.0) {
            return Err(SimError::Settings(format!(
                "rtol = {} (expected 0 < rtol < 1)",
                self.rtol
            )));
        }
        limits::check_rtol("rtol", self.rtol, 1.0)?;
        if !(self.front_force_rel.is_finite()
            && self.front_force_rel > 0.0
            && self.front_force_rel < 1.0)
        {
            return Err(SimError::Settings(format!(
                "front_force_rel = {} (expected in (0, 1))",
                self.front_force_rel
            )));
        }
        if !(self.quiet_force_rel.is_finite() && (0.0..1.0).contains(&self.quiet_force_rel)) {
            return Err(SimError::Settings(format!(
                "quiet_force_rel = {} (expected in [0, 1))",
                self.quiet_force_rel
            )));
        }
        Ok(())
    }
}

//! What the step loop ([`super::driver`]) asks of a one-step method: the [`Stepper`] trait.
//!
//! A stepper owns its buffers and does everything that differs between methods for one
//! attempted step from `(t, z)` with step `h` over a window of blocks: the stages, the candidate
//! solution and its scaled error norm, the continuous extension of an accepted step, and the
//! first-step guess. The stepper also holds the derivative at the step's start: the loop has it
//! evaluated ([`Stepper::eval_start`]) at the start and whenever the window moves or the state
//! jumps, and the stepper carries it from one accepted step to the next (the FSAL stage of an
//! explicit pair, `f(z₁)` of a Rosenbrock step).

use super::settings::IntegratorStats;
use super::system::{OdeSystem, Rhs};
use super::tableau::ControllerConstants;
use std::ops::Range;

/// The error test's tolerance: the norm divides component i's error by
/// `rtol * (scales[j] + max(|z_i|, |z₁_i|))`, j its index in its block, z and z₁ the step's
/// start and candidate (see [`super::system::ErrorScales`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ErrorControl {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute scale per component of a block (`f64::INFINITY`: outside the error test).
    pub scales: Vec<f64>,
}

/// How an attempted step ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Attempt {
    /// A stage left the window's domain ([`Rhs::rhs`] returned `false`).
    Vetoed,
    /// The candidate's scaled error norm (≤ 1 passes; NaN or infinite: retried with a tenth of
    /// the step) and the component that contributed most to it.
    Done {
        /// The scaled error norm.
        err: f64,
        /// Index in the state of the component with the largest scaled error.
        worst: usize,
    },
}

/// One adaptive one-step method for the system `S`, with caller-reusable buffers.
pub trait Stepper<S: OdeSystem> {
    /// The constants of the PI controller for this method's error estimate.
    fn controller(&self) -> &ControllerConstants;
    /// Sizes the buffers for a state of `n_blocks` blocks of `block_len` components.
    fn resize(&mut self, n_blocks: usize, block_len: usize);
    /// Evaluates `f(t, z)` over `win` (counted, with [`evaluate`]) as the derivative at the
    /// step's start; false if `z` is outside the window's domain.
    fn eval_start(
        &mut self,
        sys: &mut S,
        st: &mut IntegratorStats,
        t: f64,
        z: &[f64],
        win: Range<usize>,
    ) -> bool;
    /// The first step over `span` from `(t, z)`, with the start derivative in place.
    #[allow(clippy::too_many_arguments)]
    fn first_step(
        &mut self,
        sys: &mut S,
        st: &mut IntegratorStats,
        t: f64,
        z: &[f64],
        win: Range<usize>,
        span: f64,
        tol: &ErrorControl,
    ) -> f64;
    /// Attempts the step `(t, h)` from `z` over `win`: the stages, the candidate
    /// ([`Stepper::candidate`]) and its error norm.
    fn attempt(
        &mut self,
        sys: &mut S,
        st: &mut IntegratorStats,
        step: (f64, f64),
        z: &[f64],
        win: Range<usize>,
        tol: &ErrorControl,
    ) -> Attempt;
    /// The last attempt's candidate solution (the window's entries count).
    fn candidate(&self) -> &[f64];
    /// The continuous extension of the accepted step `(t, h)` from `z` over `win`, into
    /// [`Stepper::dense_coefficients`] (called only for steps that need dense output).
    fn dense(
        &mut self,
        sys: &mut S,
        st: &mut IntegratorStats,
        step: (f64, f64),
        z: &[f64],
        win: Range<usize>,
    );
    /// The coefficients of [`super::dense::DenseStep`] for the accepted step.
    fn dense_coefficients(&self) -> &[Vec<f64>];
    /// After the candidate became the state: the derivative at the step's end becomes the next
    /// step's start derivative.
    fn advance(&mut self);
}

/// The one place that evaluates the right-hand side: counts the evaluation and its blocks.
#[inline(always)]
pub fn evaluate<S: Rhs>(
    sys: &mut S,
    stats: &mut IntegratorStats,
    t: f64,
    z: &[f64],
    win: Range<usize>,
    dz: &mut [f64],
) -> bool {
    stats.rhs_evals += 1;
    stats.block_evals += win.len();
    sys.rhs(t, z, win, dz)
}

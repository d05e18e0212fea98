//! What the step loop asks of a system, one capability per trait (in the style of diffsol's
//! operator traits): the right-hand side over a window of blocks ([`Rhs`]), the error scales
//! ([`ErrorScales`]), what to do with accepted steps and whether they need dense output
//! ([`StepObserver`]), jumps of the state at events located inside a step ([`StateJumps`]), and
//! how the window of integrated blocks moves ([`ActiveWindow`]). Every capability but the first
//! two has a default that does nothing; [`OdeSystem`] is all five together.

use super::dense::DenseStep;
use std::ops::Range;

/// A system of ODEs whose state is made of equal blocks, and its right-hand side over a window
/// of them.
pub trait Rhs {
    /// Components per block.
    fn block_len(&self) -> usize;
    /// Number of blocks in the full state.
    fn n_blocks(&self) -> usize;
    /// Writes `dz = f(t, z)` for the blocks in `win` (other entries of `dz` are left alone).
    /// Returns `false` if `z` lies outside the domain where the window is valid (the step is then
    /// retried after [`ActiveWindow::widen_window`]).
    fn rhs(&mut self, t: f64, z: &[f64], win: Range<usize>, dz: &mut [f64]) -> bool;
}

/// Absolute error scale of each component of a block: the error norm uses
/// `rtol * (scale + |z|)`; a scale of `f64::INFINITY` excludes the component from error
/// control.
pub trait ErrorScales {
    /// One scale per component of a block (`block_len` of them).
    fn error_scales(&self) -> &[f64];
}

/// What the system does with accepted steps.
pub trait StepObserver {
    /// Whether the accepted step ending at `t_end`, from `z0` to `z1` over the blocks in
    /// `window`, needs dense output (DOP853 then spends three extra stages): a system that reads
    /// the dense output in [`StepObserver::observe`] must say yes whenever it will (without
    /// dense output the step's continuous extension is not computed). Default: always.
    fn wants_dense(&self, _t_end: f64, _z0: &[f64], _z1: &[f64], _window: Range<usize>) -> bool {
        true
    }
    /// Called after every accepted step, before the window moves. Default: nothing.
    fn observe(&mut self, _step: &DenseStep) {}
}

/// Jumps of the state at events inside a step (the sensitivities' jumps at switching points).
pub trait StateJumps {
    /// After an accepted step ending at `t`, the system may change `z` (e.g. at events found by
    /// [`StepObserver::observe`]); returns whether it did. Default: no jumps.
    fn apply_jumps(&mut self, _t: f64, _z: &mut [f64]) -> bool {
        false
    }
}

/// The window of integrated blocks; blocks outside it are the system's business.
pub trait ActiveWindow {
    /// After an accepted step ending at `t`: the new window. Default: keep it.
    fn adapt_window(&mut self, _t: f64, _z: &mut [f64], win: Range<usize>) -> Range<usize> {
        win
    }
    /// After a vetoed step starting at (`t`, `z`): the widened window. Default: keep it (the
    /// integrator then shortens the step).
    fn widen_window(&mut self, _t: f64, _z: &mut [f64], win: Range<usize>) -> Range<usize> {
        win
    }
}

/// Everything the step loop ([`super::driver::integrate`]) needs.
pub trait OdeSystem: Rhs + ErrorScales + StepObserver + StateJumps + ActiveWindow {}

impl<T: Rhs + ErrorScales + StepObserver + StateJumps + ActiveWindow> OdeSystem for T {}

//! Dense output: the continuous extension of one accepted step.
//!
//! Both pairs share the cubic Hermite part `z₀ + s (r₀ + s' (r₁ + s r₂ …))` (s the position in
//! the step, s' = 1 − s) and add their own terms in the same alternating nested form: one for
//! DOPRI5 (order 4), four for DOP853 (order 7) (Hairer, Nørsett & Wanner, *Solving ODEs I*,
//! §II.6; the coefficients are filled in by the explicit stepper, [`super::explicit`], from
//! [`super::tableau::Tableau::dense`]). The Rosenbrock–W stepper's extension is the Hermite
//! part alone (order 3).

use std::ops::Range;

/// One accepted step, for dense output: evaluates any component of the window at any time in
/// `[t, t + h]` with the method's continuous extension.
pub struct DenseStep<'a> {
    /// Time at the start of the step.
    pub t: f64,
    /// Step size (the step ends at `t + h`).
    pub h: f64,
    /// Blocks integrated in this step.
    pub window: Range<usize>,
    /// Components per block.
    pub block_len: usize,
    pub(super) z0: &'a [f64],
    pub(super) z1: &'a [f64],
    /// `rcont[j][i]`: coefficient j of component i (4 for DOPRI5, 7 for DOP853).
    pub(super) rcont: &'a [Vec<f64>],
}

/// `r[0] + s' (r[1] + s (r[2] + s' (…)))` over the `m` coefficients at component i, innermost
/// first: the factor after `r[j]` is s' for even j and s for odd j.
#[inline(always)]
fn nested(r: &[Vec<f64>], i: usize, s: f64, m: usize) -> f64 {
    let s1 = 1.0 - s;
    let mut acc = r[m - 1][i];
    for j in (0..m - 1).rev() {
        let w = if j % 2 == 0 { s1 } else { s };
        acc = r[j][i] + w * acc;
    }
    acc
}

impl DenseStep<'_> {
    /// Component `i` (global index, inside the window) at time `t`.
    #[inline]
    pub fn eval(&self, i: usize, t: f64) -> f64 {
        let s = (t - self.t) / self.h;
        // Unrolled for the two pairs' lengths (the hot path of sensor recording).
        let acc = match self.rcont.len() {
            4 => nested(self.rcont, i, s, 4),
            7 => nested(self.rcont, i, s, 7),
            m => nested(self.rcont, i, s, m),
        };
        self.z0[i] + s * acc
    }
    /// The state at the start of the step.
    pub fn start(&self) -> &[f64] {
        self.z0
    }
    /// The state at the end of the step.
    pub fn end(&self) -> &[f64] {
        self.z1
    }
    /// Time at the end of the step.
    pub fn t_end(&self) -> f64 {
        self.t + self.h
    }
}

//! The Jacobian of a chain of second-order blocks and the linear solves of the linearly implicit
//! stages ([`super::rosenbrock`]).
//!
//! A block holds pairs of components `(x_p, ẋ_p)` — a position and its velocity: the state's
//! and, with sensitivities, each parameter derivative's. Block n's acceleration depends on the
//! positions and velocities of blocks n − 1, n, n + 1 only (a chain of nearest-neighbour
//! contacts), so the state's Jacobian is
//!
//! ```text
//! J = [ 0  I ]      K = ∂a/∂y, C = ∂a/∂v, both tridiagonal over the blocks
//!     [ K  C ]
//! ```
//!
//! and a stage system `(g I − J) (x, w) = (r₁, r₂)` (g = 1/(hγ)) reduces to one tridiagonal
//! system for the velocity part, `(g² I − g C − K) w = g r₂ + K r₁`, then `x = (r₁ + w)/g`.
//! It is factored once per step (the Thomas algorithm: the matrix is diagonally dominant for a
//! dissipative chain, `C`'s rows being `D_L (1, −2, 1)` with `D_L ≥ 0` and `K`'s the Hertz
//! stiffnesses `(f', −f' − f'', f'')/m`) and solved for every pair of every stage: the
//! sensitivities reuse the state's factorisation (the W-method's block-diagonal Jacobian of the
//! variational system, `docs/model.md`, "Stiff regime").

use std::ops::Range;

/// `∂a_n/∂(y, v)_{n−1, n, n+1}` for every block: `ay[n] = (∂a_n/∂y_{n−1}, ∂a_n/∂y_n,
/// ∂a_n/∂y_{n+1})`, `av[n]` likewise for the velocities (entries beyond the window are 0).
#[derive(Debug, Clone, Default)]
pub struct TridiagonalJacobian {
    /// `∂a_n/∂y_{n−1}, ∂a_n/∂y_n, ∂a_n/∂y_{n+1}` per block n (the rows of K).
    pub ay: Vec<[f64; 3]>,
    /// `∂a_n/∂v_{n−1}, ∂a_n/∂v_n, ∂a_n/∂v_{n+1}` per block n (the rows of C).
    pub av: Vec<[f64; 3]>,
}

impl TridiagonalJacobian {
    /// Room for `n` blocks, all entries 0.
    pub fn resize(&mut self, n: usize) {
        self.ay.resize(n, [0.0; 3]);
        self.av.resize(n, [0.0; 3]);
    }
}

/// A system that supplies its tridiagonal acceleration Jacobian over a window of blocks.
pub trait AccelerationJacobian {
    /// Writes `jac.ay[n]`, `jac.av[n]` for the blocks n in `win` at (t, z), with the same
    /// window conventions as [`super::Rhs::rhs`] (couplings across the window's edges count as
    /// absent).
    fn acceleration_jacobian(
        &mut self,
        t: f64,
        z: &[f64],
        win: Range<usize>,
        jac: &mut TridiagonalJacobian,
    );
}

/// The factored velocity system `M = g² I − g C − K` over a window.
#[derive(Debug, Clone, Default)]
pub struct StageMatrix {
    g: f64,
    /// Sub-diagonal of M (row n's coefficient of block n − 1) times row n's inverse pivot (the
    /// forward sweep's recurrence is then one multiply-add long).
    sub_inv: Vec<f64>,
    /// Thomas coefficients: the modified super-diagonal and the inverse pivots.
    cp: Vec<f64>,
    inv: Vec<f64>,
    /// Forward-sweep scratch.
    tmp: Vec<f64>,
}

impl StageMatrix {
    /// Factors `g² I − g C − K` over the blocks of `win`; false if a pivot is not finite and
    /// non-zero (the step is then retried smaller).
    pub fn factor(&mut self, jac: &TridiagonalJacobian, win: Range<usize>, g: f64) -> bool {
        let n = jac.ay.len();
        for v in [
            &mut self.sub_inv,
            &mut self.cp,
            &mut self.inv,
            &mut self.tmp,
        ] {
            v.resize(n, 0.0);
        }
        self.g = g;
        let mut cp_prev = 0.0;
        for i in win.clone() {
            let (k, c) = (jac.ay[i], jac.av[i]);
            let sub = if i > win.start { -g * c[0] - k[0] } else { 0.0 };
            let sup = if i + 1 < win.end {
                -g * c[2] - k[2]
            } else {
                0.0
            };
            let pivot = g * g - g * c[1] - k[1] - sub * cp_prev;
            if !(pivot.is_finite() && pivot != 0.0) {
                return false;
            }
            let inv = 1.0 / pivot;
            self.sub_inv[i] = sub * inv;
            self.inv[i] = inv;
            self.cp[i] = sup * inv;
            cp_prev = self.cp[i];
        }
        true
    }

    /// Solves `(g I − J) u = r` for every (position, velocity) pair of the blocks of `win`
    /// (blocks of `bs` components), `J` the block-diagonal Jacobian of [`TridiagonalJacobian`]
    /// acting alike on each pair.
    pub fn solve(
        &mut self,
        jac: &TridiagonalJacobian,
        win: Range<usize>,
        bs: usize,
        r: &[f64],
        u: &mut [f64],
    ) {
        let g = self.g;
        for p in (0..bs).step_by(2) {
            let r1 = |i: usize| r[bs * i + p];
            let mut prev = 0.0;
            for i in win.clone() {
                let k = jac.ay[i];
                let mut kr = k[1] * r1(i);
                if i > win.start {
                    kr += k[0] * r1(i - 1);
                }
                if i + 1 < win.end {
                    kr += k[2] * r1(i + 1);
                }
                let b = g * r[bs * i + p + 1] + kr;
                prev = b * self.inv[i] - self.sub_inv[i] * prev;
                self.tmp[i] = prev;
            }
            let mut next = 0.0;
            for i in win.clone().rev() {
                let w = self.tmp[i] - self.cp[i] * next;
                u[bs * i + p + 1] = w;
                u[bs * i + p] = (r1(i) + w) / g;
                next = w;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `(g I − J) u = r` holds to rounding for a random-ish tridiagonal K, C and two pairs.
    #[test]
    fn solve_inverts_the_stage_matrix() {
        let (n, bs, g) = (6usize, 4usize, 3.0);
        let mut jac = TridiagonalJacobian::default();
        jac.resize(n);
        for i in 0..n {
            let x = i as f64;
            jac.ay[i] = [0.7 + 0.1 * x, -1.9 - 0.05 * x, 0.8];
            jac.av[i] = [0.3, -0.9 + 0.02 * x, 0.4 + 0.1 * x.sin()];
        }
        let win = 1..5;
        let mut m = StageMatrix::default();
        assert!(m.factor(&jac, win.clone(), g));
        let r: Vec<f64> = (0..n * bs).map(|i| ((i * 13 % 7) as f64) - 3.0).collect();
        let mut u = vec![0.0; n * bs];
        m.solve(&jac, win.clone(), bs, &r, &mut u);
        for i in win.clone() {
            for p in (0..bs).step_by(2) {
                let at = |j: usize, o: usize| {
                    if win.contains(&j) {
                        u[bs * j + p + o]
                    } else {
                        0.0
                    }
                };
                let (x, w) = (u[bs * i + p], u[bs * i + p + 1]);
                assert!((g * x - w - r[bs * i + p]).abs() < 1e-12);
                let mut ju = 0.0;
                for (d, j) in [(0usize, i.wrapping_sub(1)), (1, i), (2, i + 1)] {
                    ju += jac.ay[i][d] * at(j, 0) + jac.av[i][d] * at(j, 1);
                }
                assert!((g * w - ju - r[bs * i + p + 1]).abs() < 1e-12);
            }
        }
    }
}

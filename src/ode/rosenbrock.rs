//! The linearly implicit Rosenbrock–W stepper for stiff chains, [`RosenbrockW`], and its
//! integrator [`Rosenbrock`] (the step loop of [`super::driver`], with error control, dense
//! output and the same moving window as the explicit pairs): the model document's stiff path
//! (`docs/model.md`, "Stiff regime").
//!
//! The method is Rang & Angermann's ROS34PW2 (*BIT* 45, 2005): 4 stages, order 3 with an
//! embedded order-2 estimate, L-stable and stiffly accurate, and a **W-method** — its order
//! does not depend on the Jacobian being exact. The state part uses the system's tridiagonal
//! acceleration matrix ([`super::banded`]; for the chain, its Jacobian with the damping terms'
//! secant slopes, `chain::jacobian`); the sensitivity pairs reuse it (the
//! block-diagonal approximation of the variational system's Jacobian, which a W-method allows
//! without losing order). In Hairer & Wanner's transformed variables (*Solving ODEs II*,
//! §IV.7): `(1/(hγ) − J) U_i = f(z + Σ_j a_ij U_j) + Σ_j (c_ij / h) U_j`,
//! `z₁ = z + Σ m_i U_i`, error `Σ e_i U_i`. The system is autonomous (no `∂f/∂t` term).
//! Dense output is the cubic Hermite interpolant of the step's end points and derivatives (order
//! 3, the method's); the derivative at the end is the next step's first stage, so it costs no
//! extra evaluation. The step-size controller is the [`super::controller::PiController`] with
//! exponent 1/3 (the embedded order 2).

use super::banded::{AccelerationJacobian, StageMatrix, TridiagonalJacobian};
use super::dense::DenseStep;
use super::driver;
use super::settings::{IntegratorError, IntegratorSettings, IntegratorStats};
use super::stepper::{evaluate, Attempt, ErrorControl, Stepper};
use super::system::{OdeSystem, Rhs};
use super::tableau::ControllerConstants;
use std::ops::Range;

/// Stages of ROS34PW2.
const S: usize = 4;
// The step's combination in `RosenbrockW::stages` is written out for four stages.
const _: () = assert!(S == 4);

/// A Rosenbrock method as published (untransformed): `(I − hγJ) k_i = h f(z + Σ α_ij k_j) +
/// hJ Σ γ_ij k_j`, `z₁ = z + Σ b_i k_i`, embedded `b̂`.
#[derive(Debug, Clone, Copy)]
pub struct RosenbrockTableau {
    /// The method's name.
    pub name: &'static str,
    /// The diagonal γ of every stage.
    pub gamma: f64,
    /// Strictly lower triangular.
    pub alpha: [[f64; S]; S],
    /// Strictly lower triangular (the diagonal is `gamma`).
    pub gamma_ij: [[f64; S]; S],
    /// Solution weights (order 3).
    pub b: [f64; S],
    /// Embedded solution weights (order 2).
    pub b_hat: [f64; S],
}

/// ROS34PW2 (Rang & Angermann 2005), the digits as published.
#[allow(clippy::excessive_precision)]
pub const ROS34PW2: RosenbrockTableau = RosenbrockTableau {
    name: "ROS34PW2",
    gamma: 4.358_665_215_084_590e-1,
    alpha: [
        [0.0; S],
        [8.717_330_430_169_180e-1, 0.0, 0.0, 0.0],
        [
            8.445_706_001_536_942e-1,
            -1.129_906_423_648_419e-1,
            0.0,
            0.0,
        ],
        [0.0, 0.0, 1.0, 0.0],
    ],
    gamma_ij: [
        [0.0; S],
        [-8.717_330_430_169_180e-1, 0.0, 0.0, 0.0],
        [
            -9.033_805_701_304_408e-1,
            5.418_067_238_809_533e-2,
            0.0,
            0.0,
        ],
        [
            2.421_238_070_609_535e-1,
            -1.223_250_583_904_515,
            5.452_602_553_351_021e-1,
            0.0,
        ],
    ],
    b: [
        2.421_238_070_609_535e-1,
        -1.223_250_583_904_515,
        1.545_260_255_335_102,
        4.358_665_215_084_590e-1,
    ],
    b_hat: [
        3.781_090_314_581_937e-1,
        -9.604_229_221_242_318e-2,
        5.0e-1,
        2.179_332_607_542_295e-1,
    ],
};

/// The coefficients in transformed variables: `a = α Γ⁻¹`, `c = diag(1/γ) − Γ⁻¹`, `m = b Γ⁻¹`,
/// `e = (b − b̂) Γ⁻¹`, Γ the full lower-triangular `γ_ij` with diagonal γ.
#[derive(Debug, Clone, Copy)]
pub struct Transformed {
    /// The diagonal γ (the stage matrix is `1/(hγ) − J`).
    pub gamma: f64,
    /// Stage nodes `Σ_j α_ij`.
    pub node: [f64; S],
    /// `a_ij`: stage i's argument is `z + Σ_j a_ij U_j` (strictly lower triangular).
    pub a: [[f64; S]; S],
    /// `c_ij`: stage i's right-hand side adds `Σ_j (c_ij / h) U_j` (strictly lower triangular).
    pub c: [[f64; S]; S],
    /// Solution weights: `z₁ = z + Σ m_i U_i`.
    pub m: [f64; S],
    /// Error weights: the local error estimate is `Σ e_i U_i`.
    pub e: [f64; S],
}

impl RosenbrockTableau {
    /// The transformed coefficients.
    pub fn transformed(&self) -> Transformed {
        // Γ⁻¹ by forward substitution (lower triangular).
        let mut gi = [[0.0; S]; S];
        for i in 0..S {
            let mut row = [0.0; S];
            row[i] = 1.0 / self.gamma;
            for (j, x) in row.iter_mut().enumerate().take(i) {
                let s: f64 = (j..i).map(|k| self.gamma_ij[i][k] * gi[k][j]).sum();
                *x = -s / self.gamma;
            }
            gi[i] = row;
        }
        let row_times = |v: &[f64; S]| -> [f64; S] {
            std::array::from_fn(|j| (0..S).map(|i| v[i] * gi[i][j]).sum())
        };
        let a = std::array::from_fn(|i| row_times(&self.alpha[i]));
        let c =
            std::array::from_fn(|i| std::array::from_fn(|j| if j < i { -gi[i][j] } else { 0.0 }));
        let diff: [f64; S] = std::array::from_fn(|i| self.b[i] - self.b_hat[i]);
        Transformed {
            gamma: self.gamma,
            node: std::array::from_fn(|i| self.alpha[i].iter().sum()),
            a,
            c,
            m: row_times(&self.b),
            e: row_times(&diff),
        }
    }
}

/// Controller constants: the embedded order is 2; steps grow at most 5× and shrink at most 6×.
const CONTROLLER: ControllerConstants = ControllerConstants {
    exponent: 1.0 / 3.0,
    beta: 0.0,
    fac_min: 0.2,
    fac_max: 6.0,
};

/// The ROS34PW2 stepper, with caller-reusable buffers.
pub struct RosenbrockW {
    tab: Transformed,
    /// Stage increments `U_i`.
    u: [Vec<f64>; S],
    /// f at the step's start and at its end (the next start).
    f0: Vec<f64>,
    f1: Vec<f64>,
    /// Stage argument and stage right-hand side.
    ytmp: Vec<f64>,
    rhs: Vec<f64>,
    y1: Vec<f64>,
    err: Vec<f64>,
    rcont: Vec<Vec<f64>>,
    jac: TridiagonalJacobian,
    /// Where the Jacobian was last evaluated: one Jacobian per step start (rejections and a
    /// shorter step reuse it).
    jacobian_at: Option<(f64, Range<usize>)>,
    lu: StageMatrix,
}

/// The Rosenbrock–W integrator. `settings.method` is ignored (the method is ROS34PW2);
/// `settings.beta` is the PI exponent (default 0).
pub struct Rosenbrock {
    /// Tolerance and step limits of every integration (`method` ignored).
    pub settings: IntegratorSettings,
    stepper: RosenbrockW,
}

impl Rosenbrock {
    /// The ROS34PW2 integrator with `settings`.
    pub fn new(settings: IntegratorSettings) -> Self {
        Rosenbrock {
            settings,
            stepper: RosenbrockW::new(&ROS34PW2),
        }
    }

    /// Integrates `z` in place from `t_start` to `t_end` over the initial window `win` with the
    /// step loop of [`super::driver`] (observers, jumps, window moves) and ROS34PW2.
    pub fn integrate<S: OdeSystem + AccelerationJacobian, F: FnMut(&DenseStep)>(
        &mut self,
        sys: &mut S,
        t_start: f64,
        t_end: f64,
        z: &mut [f64],
        win: Range<usize>,
        observe: F,
    ) -> Result<IntegratorStats, IntegratorError> {
        let span = (t_start, t_end);
        driver::integrate(&mut self.stepper, self.settings, sys, span, z, win, observe)
    }
}

impl RosenbrockW {
    /// The stepper of `tableau` (transformed once), its buffers empty until the first step
    /// sizes them.
    pub fn new(tableau: &RosenbrockTableau) -> Self {
        RosenbrockW {
            tab: tableau.transformed(),
            u: Default::default(),
            f0: Vec::new(),
            f1: Vec::new(),
            ytmp: Vec::new(),
            rhs: Vec::new(),
            y1: Vec::new(),
            err: Vec::new(),
            rcont: vec![Vec::new(); 3],
            jac: TridiagonalJacobian::default(),
            jacobian_at: None,
            lu: StageMatrix::default(),
        }
    }

    /// The four stages of the step (t, h) from z with f0 in place and the stage matrix
    /// factored: the candidate into y1, its error estimate into err and f(y1) into f1; false if
    /// an evaluation was vetoed.
    fn stages<Sys: OdeSystem>(
        &mut self,
        sys: &mut Sys,
        st: &mut IntegratorStats,
        (t, h): (f64, f64),
        z: &[f64],
        win: Range<usize>,
    ) -> bool {
        let bl = sys.block_len();
        let r = bl * win.start..bl * win.end;
        let tab = self.tab;
        let n = r.len();
        for i in 0..S {
            if i == 0 {
                self.rhs[r.clone()].copy_from_slice(&self.f0[r.clone()]);
            } else {
                let u: [&[f64]; S] = std::array::from_fn(|j| &self.u[j][r.clone()]);
                stage_argument(
                    &mut self.ytmp[r.clone()],
                    &z[r.clone()],
                    &u[..i],
                    &tab.a[i][..i],
                );
                let ti = t + tab.node[i] * h;
                if !eval(sys, st, ti, &self.ytmp, win.clone(), &mut self.rhs) {
                    return false;
                }
                let c: [f64; S] = std::array::from_fn(|j| tab.c[i][j] / h);
                add_combination(&mut self.rhs[r.clone()], &u[..i], &c[..i]);
            }
            self.lu
                .solve(&self.jac, win.clone(), bl, &self.rhs, &mut self.u[i]);
        }
        let u: [&[f64]; S] = std::array::from_fn(|j| &self.u[j][r.clone()]);
        let (y1, err, z) = (
            &mut self.y1[r.clone()],
            &mut self.err[r.clone()],
            &z[r.clone()],
        );
        assert!(y1.len() == n && err.len() == n && z.len() == n && u.iter().all(|u| u.len() == n));
        let (m, e) = (tab.m, tab.e);
        for k in 0..n {
            let (u0, u1, u2, u3) = (u[0][k], u[1][k], u[2][k], u[3][k]);
            y1[k] = z[k] + (m[0] * u0 + m[1] * u1 + m[2] * u2 + m[3] * u3);
            err[k] = e[0] * u0 + e[1] * u1 + e[2] * u2 + e[3] * u3;
        }
        eval(sys, st, t + h, &self.y1, win, &mut self.f1)
    }

    /// The scaled RMS error of the candidate over the error-controlled components, and the
    /// worst component.
    fn error_norm(&self, z: &[f64], r: Range<usize>, tol: &ErrorControl) -> (f64, usize) {
        let (rtol, scales) = (tol.rtol, &tol.scales[..]);
        let bl = scales.len();
        let (mut sum, mut cnt, mut worst) = (0.0, 0usize, (0.0, r.start));
        for i in r {
            let sc = scales[i % bl];
            if sc.is_infinite() {
                if !self.y1[i].is_finite() {
                    return (f64::NAN, i);
                }
                continue;
            }
            let q = (self.err[i] / (rtol * (sc + z[i].abs().max(self.y1[i].abs())))).powi(2);
            if q.is_nan() || q > worst.0 {
                worst = (q, i);
            }
            sum += q;
            cnt += 1;
        }
        if cnt == 0 {
            (0.0, worst.1)
        } else {
            ((sum / cnt as f64).sqrt(), worst.1)
        }
    }

    /// A first step from the scaled sizes of z and f: `0.01 ‖z‖/‖f‖` (Hairer's first guess),
    /// at most the order-3 local error's `rtol^{1/3}` fraction of that.
    fn first_guess(&self, z: &[f64], r: Range<usize>, tol: &ErrorControl) -> f64 {
        let (rtol, scales) = (tol.rtol, &tol.scales[..]);
        let bl = scales.len();
        let (mut dny, mut dnf) = (0.0f64, 0.0f64);
        for i in r.filter(|i| scales[i % bl].is_finite()) {
            let sc = rtol * (scales[i % bl] + z[i].abs());
            dny = dny.max((z[i] / sc).abs()).max(scales[i % bl] / sc);
            dnf = dnf.max((self.f0[i] / sc).abs());
        }
        if dnf <= 1e-10 {
            1e-6
        } else {
            0.01 * rtol.cbrt() * dny / dnf
        }
    }
}

impl<Sys: OdeSystem + AccelerationJacobian> Stepper<Sys> for RosenbrockW {
    fn controller(&self) -> &ControllerConstants {
        &CONTROLLER
    }

    fn resize(&mut self, n_blocks: usize, block_len: usize) {
        let n = n_blocks * block_len;
        let bufs = self.u.iter_mut().chain(self.rcont.iter_mut());
        for v in bufs.chain([
            &mut self.f0,
            &mut self.f1,
            &mut self.ytmp,
            &mut self.rhs,
            &mut self.y1,
            &mut self.err,
        ]) {
            v.resize(n, 0.0);
        }
        self.jac.resize(n_blocks);
        self.jacobian_at = None;
    }

    /// Into f0.
    fn eval_start(
        &mut self,
        sys: &mut Sys,
        st: &mut IntegratorStats,
        t: f64,
        z: &[f64],
        win: Range<usize>,
    ) -> bool {
        eval(sys, st, t, z, win, &mut self.f0)
    }

    fn first_step(
        &mut self,
        sys: &mut Sys,
        _st: &mut IntegratorStats,
        _t: f64,
        z: &[f64],
        win: Range<usize>,
        _span: f64,
        tol: &ErrorControl,
    ) -> f64 {
        let bl = sys.block_len();
        self.first_guess(z, bl * win.start..bl * win.end, tol)
    }

    /// The Jacobian at the step's start (once per start), the stage matrix's factorisation (if
    /// it fails, the error is NaN and the step is retried smaller), the stages and the norm.
    fn attempt(
        &mut self,
        sys: &mut Sys,
        st: &mut IntegratorStats,
        (t, h): (f64, f64),
        z: &[f64],
        win: Range<usize>,
        tol: &ErrorControl,
    ) -> Attempt {
        if self.jacobian_at != Some((t, win.clone())) {
            sys.acceleration_jacobian(t, z, win.clone(), &mut self.jac);
            self.jacobian_at = Some((t, win.clone()));
        }
        let bl = sys.block_len();
        let r = bl * win.start..bl * win.end;
        let g = 1.0 / (h * self.tab.gamma);
        if !self.lu.factor(&self.jac, win.clone(), g) {
            return Attempt::Done {
                err: f64::NAN,
                worst: r.start,
            };
        }
        if !self.stages(sys, st, (t, h), z, win) {
            return Attempt::Vetoed;
        }
        let (err, worst) = self.error_norm(z, r, tol);
        Attempt::Done { err, worst }
    }

    fn candidate(&self) -> &[f64] {
        &self.y1
    }

    /// The cubic Hermite interpolant's coefficients from z, y1, f0 and f1.
    fn dense(
        &mut self,
        sys: &mut Sys,
        _st: &mut IntegratorStats,
        (_t, h): (f64, f64),
        z: &[f64],
        win: Range<usize>,
    ) {
        let bl = sys.block_len();
        let r = bl * win.start..bl * win.end;
        for i in r {
            let ydiff = self.y1[i] - z[i];
            let bspl = h * self.f0[i] - ydiff;
            self.rcont[0][i] = ydiff;
            self.rcont[1][i] = bspl;
            self.rcont[2][i] = ydiff - h * self.f1[i] - bspl;
        }
    }

    fn dense_coefficients(&self) -> &[Vec<f64>] {
        &self.rcont
    }

    /// f at the candidate becomes the next step's f0.
    fn advance(&mut self) {
        std::mem::swap(&mut self.f0, &mut self.f1);
    }
}

/// [`evaluate`], as a function of its own: the system's right-hand side is compiled once for
/// the stiff path, apart from the step loop, rather than inlined at every call.
#[inline(never)]
fn eval<Sys: Rhs>(
    sys: &mut Sys,
    st: &mut IntegratorStats,
    t: f64,
    z: &[f64],
    win: Range<usize>,
    dz: &mut [f64],
) -> bool {
    evaluate(sys, st, t, z, win, dz)
}

/// `out = base + Σ_j coef_j u_j` (the stage argument), for 1 to 3 stages, elementwise.
#[inline(always)]
fn stage_argument(out: &mut [f64], base: &[f64], u: &[&[f64]], coef: &[f64]) {
    let n = out.len();
    assert!(base.len() == n && u.iter().all(|u| u.len() == n));
    match (u, coef) {
        ([u0], [a0]) => {
            for k in 0..n {
                out[k] = base[k] + a0 * u0[k];
            }
        }
        ([u0, u1], [a0, a1]) => {
            for k in 0..n {
                out[k] = base[k] + (a0 * u0[k] + a1 * u1[k]);
            }
        }
        _ => {
            let ([u0, u1, u2], [a0, a1, a2]) = (u, coef) else {
                unreachable!("three stages at most")
            };
            for k in 0..n {
                out[k] = base[k] + (a0 * u0[k] + a1 * u1[k] + a2 * u2[k]);
            }
        }
    }
}

/// `out += Σ_j coef_j u_j` (the stage right-hand side's correction), for 1 to 3 stages.
#[inline(always)]
fn add_combination(out: &mut [f64], u: &[&[f64]], coef: &[f64]) {
    let n = out.len();
    assert!(u.iter().all(|u| u.len() == n));
    match (u, coef) {
        ([u0], [c0]) => {
            for k in 0..n {
                out[k] += c0 * u0[k];
            }
        }
        ([u0, u1], [c0, c1]) => {
            for k in 0..n {
                out[k] += c0 * u0[k] + c1 * u1[k];
            }
        }
        _ => {
            let ([u0, u1, u2], [c0, c1, c2]) = (u, coef) else {
                unreachable!("three stages at most")
            };
            for k in 0..n {
                out[k] += c0 * u0[k] + c1 * u1[k] + c2 * u2[k];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ode::system::{ActiveWindow, ErrorScales, Rhs, StateJumps, StepObserver};

    /// A Duffing-like chain of two blocks: x₀'' = −x₀ − x₀³ + (x₁ − x₀), x₁'' = −x₁ + (x₀ − x₁)
    /// − c x₁', with the Jacobian exact (`exact`) or zero (a W-method keeps its order).
    struct Pair {
        exact: bool,
        c: f64,
        scales: [f64; 2],
    }
    impl Rhs for Pair {
        fn block_len(&self) -> usize {
            2
        }
        fn n_blocks(&self) -> usize {
            2
        }
        fn rhs(&mut self, _t: f64, z: &[f64], _w: Range<usize>, dz: &mut [f64]) -> bool {
            let (x0, v0, x1, v1) = (z[0], z[1], z[2], z[3]);
            dz[0] = v0;
            dz[1] = -x0 - x0.powi(3) + (x1 - x0);
            dz[2] = v1;
            dz[3] = -x1 + (x0 - x1) - self.c * v1;
            true
        }
    }
    impl AccelerationJacobian for Pair {
        fn acceleration_jacobian(
            &mut self,
            _t: f64,
            z: &[f64],
            _w: Range<usize>,
            jac: &mut TridiagonalJacobian,
        ) {
            if !self.exact {
                jac.ay.iter_mut().for_each(|x| *x = [0.0; 3]);
                jac.av.iter_mut().for_each(|x| *x = [0.0; 3]);
                return;
            }
            jac.ay[0] = [0.0, -2.0 - 3.0 * z[0] * z[0], 1.0];
            jac.av[0] = [0.0; 3];
            jac.ay[1] = [1.0, -2.0, 0.0];
            jac.av[1] = [0.0, -self.c, 0.0];
        }
    }
    impl ErrorScales for Pair {
        fn error_scales(&self) -> &[f64] {
            &self.scales
        }
    }
    impl StepObserver for Pair {}
    impl StateJumps for Pair {}
    impl ActiveWindow for Pair {}

    fn solve(exact: bool, c: f64, h: Option<f64>, rtol: f64) -> (Vec<f64>, IntegratorStats) {
        let mut sys = Pair {
            exact,
            c,
            scales: [1.0, 1.0],
        };
        let mut settings = IntegratorSettings {
            rtol,
            ..Default::default()
        };
        if let Some(h) = h {
            settings.rtol = 0.999;
            settings.h_init = Some(h);
            settings.h_max = h;
        }
        let mut z = vec![1.0, 0.0, 0.0, 0.5];
        let st = Rosenbrock::new(settings)
            .integrate(&mut sys, 0.0, 2.0, &mut z, 0..2, |_| {})
            .unwrap();
        (z, st)
    }

    /// Global error falls as h³ with the exact Jacobian and with none (the W property).
    #[test]
    fn fixed_step_order_three_with_any_jacobian() {
        let reference = solve(true, 0.3, None, 1e-12).0;
        for exact in [true, false] {
            let e = |h: f64| {
                let z = solve(exact, 0.3, Some(h), 0.0).0;
                (0..4)
                    .map(|i| (z[i] - reference[i]).abs())
                    .fold(0.0, f64::max)
            };
            let order = (e(0.02) / e(0.01)).log2();
            assert!((order - 3.0).abs() < 0.3, "exact {exact}: order {order}");
        }
    }

    /// A very stiff damper (c = 1e6: eigenvalue −1e6) is integrated in a few hundred steps,
    /// where an explicit method would need ~1e6.
    #[test]
    fn stiff_damper_takes_large_steps() {
        let (z, st) = solve(true, 1e6, None, 1e-8);
        assert!(st.accepted < 2000, "{st:?}");
        assert!(z.iter().all(|x| x.is_finite()));
    }

    #[test]
    fn transformed_coefficients_are_consistent() {
        let t = ROS34PW2.transformed();
        // Stiff accuracy: the solution is the last stage's argument plus its increment, so
        // m = (a₄ row, 0) + e₄.
        for j in 0..S {
            let expect = t.a[3][j] + if j == 3 { 1.0 } else { 0.0 };
            assert!(
                (t.m[j] - expect).abs() < 1e-12,
                "m[{j}] {} vs {expect}",
                t.m[j]
            );
        }
    }
}

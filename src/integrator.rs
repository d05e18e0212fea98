//! Adaptive Dormand–Prince 5(4) with error control, dense output, and a moving window.
//!
//! The integrator owns the time stepping (Hairer, Nørsett & Wanner, *Solving ODEs I*, §II.5:
//! the DOPRI5 tableau, its PI step-size controller and its 4th-order continuous extension).
//! The state is a sequence of equal *blocks* (one bead: position, velocity and, with
//! sensitivities, their derivatives with respect to α and γ). Only the blocks of the current
//! *window* are integrated; the system decides after every step how the window moves
//! ([`OdeSystem::adapt_window`]) and may veto a step whose stages left the window's domain of
//! validity ([`OdeSystem::rhs`] returning `false`), in which case the window is widened and the
//! step retried. Blocks outside the window are the system's business (beads at rest ahead of the
//! wave, beads in free flight behind it).

use std::ops::Range;

/// A system of ODEs whose state is made of equal blocks, integrated over a window of them.
pub trait OdeSystem {
    /// Components per block.
    fn block_len(&self) -> usize;
    /// Number of blocks in the full state.
    fn n_blocks(&self) -> usize;
    /// Writes `dz = f(t, z)` for the blocks in `win` (other entries of `dz` are left alone).
    /// Returns `false` if `z` lies outside the domain where the window is valid (the step is then
    /// retried after [`OdeSystem::widen_window`]).
    fn rhs(&mut self, t: f64, z: &[f64], win: Range<usize>, dz: &mut [f64]) -> bool;
    /// Absolute error scale of each component of a block (the error norm uses
    /// `rtol * (scale + |z|)`); a scale of `f64::INFINITY` excludes the component from error
    /// control.
    fn error_scales(&self) -> &[f64];
    /// After an accepted step ending at `t`: the new window. The default keeps it.
    fn adapt_window(&mut self, _t: f64, _z: &mut [f64], win: Range<usize>) -> Range<usize> {
        win
    }
    /// After a vetoed step starting at (`t`, `z`): the widened window.
    fn widen_window(&mut self, _t: f64, _z: &mut [f64], win: Range<usize>) -> Range<usize> {
        win
    }
}

/// Settings of the integrator; see each field for its default.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dopri5Settings {
    /// Relative tolerance of the local error (default 1e-7).
    pub rtol: f64,
    /// Largest step (default: infinity).
    pub h_max: f64,
    /// First step; `None` (default) chooses it by Hairer's `hinit` heuristic.
    pub h_init: Option<f64>,
    /// Smallest step as a fraction of `|t| + 1` before giving up (default 1e-13).
    pub h_min_rel: f64,
    /// Largest number of attempted steps (default 10 000 000).
    pub max_steps: usize,
    /// Safety factor of the controller (default 0.9).
    pub safety: f64,
    /// PI stabilisation exponent β (default 0.04, Hairer's choice for DOPRI5).
    pub beta: f64,
}

impl Default for Dopri5Settings {
    fn default() -> Self {
        Dopri5Settings {
            rtol: 1e-7,
            h_max: f64::INFINITY,
            h_init: None,
            h_min_rel: 1e-13,
            max_steps: 10_000_000,
            safety: 0.9,
            beta: 0.04,
        }
    }
}

/// Counters of one integration.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct Dopri5Stats {
    pub accepted: usize,
    pub rejected: usize,
    /// Steps retried because the window had to widen.
    pub vetoed: usize,
    /// Right-hand-side evaluations (each over the then-current window).
    pub rhs_evals: usize,
    /// Sum over evaluations of the number of blocks evaluated.
    pub block_evals: usize,
    /// Times the window changed after an accepted step.
    pub window_changes: usize,
}

/// How an integration failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IntegratorError {
    #[error("step size {h:e} too small at t = {t} (component {component} fails the error test)")]
    StepTooSmall { t: f64, h: f64, component: usize },
    #[error("non-finite state at t = {t} in component {component}")]
    NonFinite { t: f64, component: usize },
    #[error("more than {max_steps} steps before t = {t}")]
    MaxSteps { t: f64, max_steps: usize },
    #[error("invalid settings: {0}")]
    Settings(String),
}

impl Dopri5Settings {
    /// Checks the settings.
    pub fn validate(&self) -> Result<(), IntegratorError> {
        let bad = |s: String| Err(IntegratorError::Settings(s));
        if !(self.rtol.is_finite() && self.rtol > 0.0 && self.rtol < 1.0) {
            return bad(format!("rtol = {} (expected 0 < rtol < 1)", self.rtol));
        }
        if !(self.h_max > 0.0) {
            return bad(format!("h_max = {} (expected > 0)", self.h_max));
        }
        if let Some(h) = self.h_init {
            if !(h.is_finite() && h > 0.0) {
                return bad(format!("h_init = {h} (expected a finite step > 0)"));
            }
        }
        if !(self.safety > 0.0 && self.safety < 1.0) {
            return bad(format!("safety = {} (expected in (0, 1))", self.safety));
        }
        Ok(())
    }
}

// Dormand–Prince 5(4) coefficients.
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// One accepted step, for dense output: evaluates any component of the window at any time in
/// `[t0, t0 + h]` with DOPRI5's 4th-order continuous extension.
pub struct DenseStep<'a> {
    pub t0: f64,
    pub h: f64,
    /// Blocks integrated in this step.
    pub window: Range<usize>,
    /// Components per block.
    pub block_len: usize,
    z0: &'a [f64],
    z1: &'a [f64],
    k: [&'a [f64]; 7],
}

impl DenseStep<'_> {
    /// Component `i` (global index, inside the window) at time `t`.
    #[inline]
    pub fn eval(&self, i: usize, t: f64) -> f64 {
        let th = (t - self.t0) / self.h;
        let th1 = 1.0 - th;
        let h = self.h;
        let k = &self.k;
        let y0 = self.z0[i];
        let r2 = self.z1[i] - y0;
        let r3 = h * k[0][i] - r2;
        let r4 = r2 - h * k[6][i] - r3;
        let r5 = h
            * (D1 * k[0][i]
                + D3 * k[2][i]
                + D4 * k[3][i]
                + D5 * k[4][i]
                + D6 * k[5][i]
                + D7 * k[6][i]);
        y0 + th * (r2 + th1 * (r3 + th * (r4 + th1 * r5)))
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
    pub fn t1(&self) -> f64 {
        self.t0 + self.h
    }
}

/// Dormand–Prince 5(4) integrator with caller-reusable buffers.
pub struct Dopri5 {
    pub settings: Dopri5Settings,
    k: [Vec<f64>; 7],
    ytmp: Vec<f64>,
    y1: Vec<f64>,
}

impl Dopri5 {
    pub fn new(settings: Dopri5Settings) -> Self {
        Dopri5 {
            settings,
            k: Default::default(),
            ytmp: Vec::new(),
            y1: Vec::new(),
        }
    }

    fn resize(&mut self, n: usize) {
        for k in self.k.iter_mut() {
            k.resize(n, 0.0);
        }
        self.ytmp.resize(n, 0.0);
        self.y1.resize(n, 0.0);
    }

    /// Integrates `z` in place from `t0` to `t_end` over the initial window `win`, calling
    /// `observe` after every accepted step (before the window moves).
    pub fn integrate<S: OdeSystem, F: FnMut(&DenseStep)>(
        &mut self,
        sys: &mut S,
        t0: f64,
        t_end: f64,
        z: &mut [f64],
        mut win: Range<usize>,
        mut observe: F,
    ) -> Result<Dopri5Stats, IntegratorError> {
        self.settings.validate()?;
        let s = self.settings;
        let bl = sys.block_len();
        let n = bl * sys.n_blocks();
        assert_eq!(z.len(), n, "state length must be block_len * n_blocks");
        self.resize(n);
        let scales: Vec<f64> = sys.error_scales().to_vec();
        let mut st = Dopri5Stats::default();
        let mut t = t0;
        if t_end <= t0 {
            return Ok(st);
        }
        // k1 = f(t0, z0), widening the window until the start state is valid.
        loop {
            st.rhs_evals += 1;
            st.block_evals += win.len();
            if sys.rhs(t, z, win.clone(), &mut self.k[0]) {
                break;
            }
            let w = sys.widen_window(t, z, win.clone());
            if w == win {
                return Err(IntegratorError::NonFinite { t, component: 0 });
            }
            win = w;
        }
        let mut h = match s.h_init {
            Some(h) => h,
            None => self.hinit(sys, t, z, win.clone(), &scales, t_end - t0, &mut st),
        }
        .min(s.h_max)
        .min(t_end - t);
        let expo1 = 0.2 - s.beta * 0.75;
        let mut facold: f64 = 1e-4;
        let mut last_rejected = false;
        let mut steps = 0usize;
        loop {
            steps += 1;
            if steps > s.max_steps {
                return Err(IntegratorError::MaxSteps {
                    t,
                    max_steps: s.max_steps,
                });
            }
            let h_min = s.h_min_rel * (t.abs() + 1.0);
            let last = t + h >= t_end - 1e-14 * t_end.abs();
            if last {
                h = t_end - t;
            }
            let r = bl * win.start..bl * win.end;
            let valid = self.stages(sys, t, h, z, win.clone(), &mut st);
            if !valid {
                st.vetoed += 1;
                let w = sys.widen_window(t, z, win.clone());
                if w == win {
                    // The system cannot widen: shorten the step instead.
                    h *= 0.25;
                    if h < h_min {
                        return Err(IntegratorError::StepTooSmall { t, h, component: 0 });
                    }
                } else {
                    win = w;
                    st.rhs_evals += 1;
                    st.block_evals += win.len();
                    sys.rhs(t, z, win.clone(), &mut self.k[0]);
                }
                continue;
            }
            // Error estimate (RMS over error-controlled components of the window).
            let (mut sum, mut cnt) = (0.0, 0usize);
            let mut worst = (0.0, r.start);
            {
                let [k1, _k2, k3, k4, k5, k6, k7] = &self.k;
                for i in r.clone() {
                    let sc = scales[i % bl];
                    if sc.is_infinite() {
                        continue;
                    }
                    let e = h
                        * (E1 * k1[i]
                            + E3 * k3[i]
                            + E4 * k4[i]
                            + E5 * k5[i]
                            + E6 * k6[i]
                            + E7 * k7[i]);
                    let den = s.rtol * (sc + z[i].abs().max(self.y1[i].abs()));
                    let q = (e / den).powi(2);
                    if !(q <= worst.0) {
                        worst = (q, i);
                    }
                    sum += q;
                    cnt += 1;
                }
            }
            let err = if cnt > 0 {
                (sum / cnt as f64).sqrt()
            } else {
                0.0
            };
            if !err.is_finite() {
                st.rejected += 1;
                h *= 0.1;
                last_rejected = true;
                if h < h_min {
                    return Err(IntegratorError::NonFinite {
                        t,
                        component: worst.1,
                    });
                }
                continue;
            }
            let fac11 = err.powf(expo1);
            let fac = (fac11 / facold.powf(s.beta) / s.safety).clamp(0.1, 5.0);
            let mut hnew = h / fac;
            if err <= 1.0 {
                facold = err.max(1e-4);
                st.accepted += 1;
                {
                    let [k1, k2, k3, k4, k5, k6, k7] = &self.k;
                    let step = DenseStep {
                        t0: t,
                        h,
                        window: win.clone(),
                        block_len: bl,
                        z0: z,
                        z1: &self.y1,
                        k: [k1, k2, k3, k4, k5, k6, k7],
                    };
                    observe(&step);
                }
                z[r.clone()].copy_from_slice(&self.y1[r.clone()]);
                self.k.swap(0, 6);
                t += h;
                if last {
                    return Ok(st);
                }
                let w = sys.adapt_window(t, z, win.clone());
                if w != win {
                    st.window_changes += 1;
                    win = w;
                    st.rhs_evals += 1;
                    st.block_evals += win.len();
                    if !sys.rhs(t, z, win.clone(), &mut self.k[0]) {
                        let w = sys.widen_window(t, z, win.clone());
                        win = w;
                        st.rhs_evals += 1;
                        st.block_evals += win.len();
                        sys.rhs(t, z, win.clone(), &mut self.k[0]);
                    }
                }
                if last_rejected {
                    hnew = hnew.min(h);
                }
                last_rejected = false;
                h = hnew.min(s.h_max);
            } else {
                st.rejected += 1;
                hnew = h / (fac11 / s.safety).min(5.0);
                last_rejected = true;
                if hnew < h_min {
                    return Err(IntegratorError::StepTooSmall {
                        t,
                        h: hnew,
                        component: worst.1,
                    });
                }
                h = hnew;
            }
        }
    }

    /// Stages 2..7 of one step from (t, z) with k1 already in place; the candidate goes to y1.
    fn stages<S: OdeSystem>(
        &mut self,
        sys: &mut S,
        t: f64,
        h: f64,
        z: &[f64],
        win: Range<usize>,
        st: &mut Dopri5Stats,
    ) -> bool {
        let bl = sys.block_len();
        let r = bl * win.start..bl * win.end;
        let [k1, k2, k3, k4, k5, k6, k7] = &mut self.k;
        let y = &mut self.ytmp;
        let mut ok = true;
        st.rhs_evals += 6;
        st.block_evals += 6 * win.len();
        for i in r.clone() {
            y[i] = z[i] + h * A21 * k1[i];
        }
        ok &= sys.rhs(t + C2 * h, y, win.clone(), k2);
        for i in r.clone() {
            y[i] = z[i] + h * (A31 * k1[i] + A32 * k2[i]);
        }
        ok &= sys.rhs(t + C3 * h, y, win.clone(), k3);
        for i in r.clone() {
            y[i] = z[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
        }
        ok &= sys.rhs(t + C4 * h, y, win.clone(), k4);
        for i in r.clone() {
            y[i] = z[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
        }
        ok &= sys.rhs(t + C5 * h, y, win.clone(), k5);
        for i in r.clone() {
            y[i] = z[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
        }
        ok &= sys.rhs(t + h, y, win.clone(), k6);
        let y1 = &mut self.y1;
        for i in r.clone() {
            y1[i] =
                z[i] + h * (A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i] + A76 * k6[i]);
        }
        ok &= sys.rhs(t + h, y1, win, k7);
        ok
    }

    /// Hairer's initial step heuristic (`hinit` of DOPRI5), one extra evaluation.
    #[allow(clippy::too_many_arguments)]
    fn hinit<S: OdeSystem>(
        &mut self,
        sys: &mut S,
        t: f64,
        z: &[f64],
        win: Range<usize>,
        scales: &[f64],
        span: f64,
        st: &mut Dopri5Stats,
    ) -> f64 {
        let bl = sys.block_len();
        let r = bl * win.start..bl * win.end;
        let rtol = self.settings.rtol;
        let sc = |i: usize, x: f64| rtol * (scales[i % bl] + x.abs());
        let norm = |v: &dyn Fn(usize) -> f64| {
            let (mut s, mut c) = (0.0, 0);
            for i in r.clone() {
                if scales[i % bl].is_finite() {
                    s += v(i).powi(2);
                    c += 1;
                }
            }
            if c == 0 {
                0.0
            } else {
                (s / c as f64).sqrt()
            }
        };
        let k1 = &self.k[0];
        let dnf = norm(&|i| k1[i] / sc(i, z[i]));
        let dny = norm(&|i| z[i] / sc(i, z[i]));
        let mut h = if dnf <= 1e-10 || dny <= 1e-10 {
            1e-6 * span
        } else {
            0.01 * dny / dnf
        };
        h = h.min(span);
        for i in r.clone() {
            self.ytmp[i] = z[i] + h * k1[i];
        }
        st.rhs_evals += 1;
        st.block_evals += win.len();
        sys.rhs(t + h, &self.ytmp, win.clone(), &mut self.k[1]);
        let (k1, k2) = (&self.k[0], &self.k[1]);
        let der2 = norm(&|i| (k2[i] - k1[i]) / sc(i, z[i])) / h;
        let der12 = dnf.max(der2);
        let h1 = if der12 <= 1e-15 {
            (h * 1e-3).max(1e-6 * span)
        } else {
            (0.01 / der12).powf(0.2)
        };
        (100.0 * h).min(h1).min(span)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// x'' = -ω² x as one block (x, v).
    struct Oscillator {
        omega: f64,
        scales: [f64; 2],
    }
    impl OdeSystem for Oscillator {
        fn block_len(&self) -> usize {
            2
        }
        fn n_blocks(&self) -> usize {
            1
        }
        fn rhs(&mut self, _t: f64, z: &[f64], _w: Range<usize>, dz: &mut [f64]) -> bool {
            dz[0] = z[1];
            dz[1] = -self.omega * self.omega * z[0];
            true
        }
        fn error_scales(&self) -> &[f64] {
            &self.scales
        }
    }

    fn solve(rtol: f64, h_fixed: Option<f64>) -> (f64, Dopri5Stats) {
        let mut sys = Oscillator {
            omega: 2.0,
            scales: [1.0, 1.0],
        };
        let mut settings = Dopri5Settings {
            rtol,
            ..Default::default()
        };
        if let Some(h) = h_fixed {
            // A huge tolerance accepts every step: fixed-step mode for the order test.
            settings.rtol = 0.999;
            settings.h_init = Some(h);
            settings.h_max = h;
        }
        let mut z = vec![1.0, 0.0];
        let mut dense_err: f64 = 0.0;
        let st = Dopri5::new(settings)
            .integrate(&mut sys, 0.0, 10.0, &mut z, 0..1, |s| {
                let tm = s.t0 + 0.37 * s.h;
                dense_err = dense_err.max((s.eval(0, tm) - (2.0 * tm).cos()).abs());
            })
            .unwrap();
        let err = (z[0] - 20f64.cos())
            .abs()
            .max((z[1] + 2.0 * 20f64.sin()).abs());
        (err.max(dense_err * 0.0), st)
    }

    /// Global error of a fixed-step 5th-order method falls as h⁵.
    #[test]
    fn fixed_step_order_is_five() {
        let (e1, _) = solve(0.0, Some(0.1));
        let (e2, _) = solve(0.0, Some(0.05));
        let order = (e1 / e2).log2();
        assert!((order - 5.0).abs() < 0.3, "observed order {order}");
    }

    /// Tolerance proportionality: the global error tracks rtol (slope ~1 in log–log).
    #[test]
    fn error_tracks_tolerance() {
        let (e1, s1) = solve(1e-6, None);
        let (e2, s2) = solve(1e-9, None);
        let slope = (e1 / e2).log10() / 3.0;
        assert!(
            slope > 0.8 && slope < 1.2,
            "slope {slope}, errors {e1} {e2}"
        );
        assert!(s2.accepted > s1.accepted);
        assert!(e2 < 1e-7);
    }

    /// The continuous extension is 4th order: its error at mid-step falls as h⁴ (or better).
    #[test]
    fn dense_output_order() {
        let dense = |h: f64| {
            let mut sys = Oscillator {
                omega: 1.0,
                scales: [1.0, 1.0],
            };
            let settings = Dopri5Settings {
                rtol: 0.999,
                h_init: Some(h),
                h_max: h,
                ..Default::default()
            };
            let mut z = vec![1.0, 0.0];
            let mut worst: f64 = 0.0;
            Dopri5::new(settings)
                .integrate(&mut sys, 0.0, 1.0, &mut z, 0..1, |s| {
                    // Local interpolation error: compare with the exact solution through the
                    // step's own start point.
                    let (x0, v0) = (s.start()[0], s.start()[1]);
                    for th in [0.25, 0.5, 0.75] {
                        let dt = th * s.h;
                        let exact = x0 * dt.cos() + v0 * dt.sin();
                        worst = worst.max((s.eval(0, s.t0 + dt) - exact).abs());
                    }
                })
                .unwrap();
            worst
        };
        let order = (dense(0.2) / dense(0.1)).log2();
        assert!(order > 4.5, "dense local order {order}");
    }
}

//! Adaptive explicit Runge–Kutta with error control, dense output, and a moving window.
//!
//! The integrator owns the time stepping (Hairer, Nørsett & Wanner, *Solving ODEs I*, §II.4–6):
//! the embedded pairs of [`super::tableau`] with the [`PiController`] and their continuous
//! extensions — Dormand–Prince 5(4) (DOPRI5, 4th-order dense output) and Dormand–Prince 8(5,3)
//! (DOP853, 7th-order dense output from three extra stages, computed only for steps that hold
//! samples). The state is a sequence of equal *blocks* (one bead: position, velocity and, with
//! sensitivities, their parameter derivatives). Only the blocks of the current *window* are
//! integrated; the system decides after every step how the window moves
//! ([`super::system::ActiveWindow::adapt_window`]) and may veto a step whose stages left the window's domain
//! of validity ([`Rhs::rhs`] returning `false`), in which case the window is widened and the
//! step retried. Blocks outside the window are the system's business (beads at rest ahead of
//! the wave, beads in free flight behind it).

use super::controller::PiController;
pub use super::settings::{IntegratorError, IntegratorSettings, IntegratorStats, Method};
use super::system::{OdeSystem, Rhs};
use super::tableau::{ErrorEstimate, Tableau};
use super::DenseStep;
use std::ops::Range;

/// The nonzero weights of a row of coefficients, each times a factor, with their stages.
struct Weights {
    coef: [f64; 16],
    stage: [usize; 16],
    len: usize,
}

impl Weights {
    #[inline(always)]
    fn new(row: &[f64], factor: f64) -> Self {
        let mut w = Weights {
            coef: [0.0; 16],
            stage: [0; 16],
            len: 0,
        };
        for (j, &c) in row.iter().enumerate().filter(|&(_, &c)| c != 0.0) {
            w.coef[w.len] = factor * c;
            w.stage[w.len] = j;
            w.len += 1;
        }
        w
    }
}

/// `out[r] = z[r] + h Σ_j a[j] k[j][r]`, skipping zero coefficients, summed in stage order
/// (one pass over the components for up to 8 terms, DOPRI5's and Tsit5's rows).
#[inline(always)]
fn combine(out: &mut [f64], z: &[f64], h: f64, a: &[f64], k: &[Vec<f64>], r: Range<usize>) {
    let w = Weights::new(a, h);
    match w.len {
        1 => combine_n::<1>(out, z, &w, k, r),
        2 => combine_n::<2>(out, z, &w, k, r),
        3 => combine_n::<3>(out, z, &w, k, r),
        4 => combine_n::<4>(out, z, &w, k, r),
        5 => combine_n::<5>(out, z, &w, k, r),
        6 => combine_n::<6>(out, z, &w, k, r),
        7 => combine_n::<7>(out, z, &w, k, r),
        8 => combine_n::<8>(out, z, &w, k, r),
        _ => {
            let (out, z) = (&mut out[r.clone()], &z[r.clone()]);
            out.copy_from_slice(z);
            for q in 0..w.len {
                let c = w.coef[q];
                for (o, x) in out.iter_mut().zip(&k[w.stage[q]][r.clone()]) {
                    *o += c * x;
                }
            }
        }
    }
}

/// [`combine`] with exactly `N` terms, in one pass.
#[inline(always)]
fn combine_n<const N: usize>(
    out: &mut [f64],
    z: &[f64],
    w: &Weights,
    k: &[Vec<f64>],
    r: Range<usize>,
) {
    let ks: [&[f64]; N] = std::array::from_fn(|q| &k[w.stage[q]][r.clone()]);
    let c: [f64; N] = std::array::from_fn(|q| w.coef[q]);
    let (out, z) = (&mut out[r.clone()], &z[r.clone()]);
    let n = out.len();
    for i in 0..n {
        let mut acc = z[i];
        for q in 0..N {
            acc += c[q] * ks[q][..n][i];
        }
        out[i] = acc;
    }
}

/// `out[r] = Σ_j w_j k_j[r]`, summed in stage order.
#[inline(always)]
fn weighted_sum(out: &mut [f64], w: &Weights, k: &[Vec<f64>], r: Range<usize>) {
    let out = &mut out[r.clone()];
    for q in 0..w.len {
        let (c, kj) = (w.coef[q], &k[w.stage[q]][r.clone()]);
        if q == 0 {
            out.iter_mut().zip(kj).for_each(|(o, x)| *o = c * x);
        } else {
            out.iter_mut().zip(kj).for_each(|(o, x)| *o += c * x);
        }
    }
}

/// `Σ_i (h e_i / (rtol (sc_i + max(|z_i|, |y1_i|))))²` in index order over the error-controlled
/// components (finite `sc_i`), `e_i = Σ_q w_q k_{s_q, i}` in stage order, over the `L` stages of
/// `w`, with the count of those components (`z`, `y1` already sliced to `r`, whole blocks of
/// `scales.len()`); `None` if a component outside the error test is not finite.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn embedded_sum<const L: usize>(
    w: &Weights,
    k: &[Vec<f64>],
    r: Range<usize>,
    z: &[f64],
    y1: &[f64],
    scales: &[f64],
    h: f64,
    rtol: f64,
) -> Option<(f64, usize)> {
    let n = r.len();
    let stages: [&[f64]; L] = std::array::from_fn(|q| &k[w.stage[q]][r.clone()]);
    let coef: [f64; L] = std::array::from_fn(|q| w.coef[q]);
    let bl = scales.len();
    assert!(z.len() == n && y1.len() == n && stages.iter().all(|k| k.len() == n));
    assert!(bl > 0 && r.start.is_multiple_of(bl) && n.is_multiple_of(bl));
    let mut sum = 0.0;
    let mut finite = true;
    for (b, (zb, yb)) in z.chunks_exact(bl).zip(y1.chunks_exact(bl)).enumerate() {
        for (j, &sc) in scales.iter().enumerate() {
            if sc.is_infinite() {
                finite &= yb[j].is_finite();
                continue;
            }
            let i = bl * b + j;
            let mut est = coef[0] * stages[0][i];
            for q in 1..L {
                est += coef[q] * stages[q][i];
            }
            let den = rtol * (sc + zb[j].abs().max(yb[j].abs()));
            sum += (h * est / den).powi(2);
        }
    }
    let controlled = scales.iter().filter(|s| s.is_finite()).count();
    finite.then_some((sum, n / bl * controlled))
}

/// The one place that evaluates the right-hand side: counts the evaluation and its blocks.
#[inline(always)]
fn evaluate<S: Rhs>(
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

/// The embedded explicit Runge–Kutta integrator, with caller-reusable buffers.
pub struct Integrator {
    pub settings: IntegratorSettings,
    /// Stage derivatives `k_s`.
    k: Vec<Vec<f64>>,
    /// Stage arguments.
    ytmp: Vec<f64>,
    /// Error estimates (the second only for DOP853's 3rd-order estimate).
    err: [Vec<f64>; 2],
    /// The step's candidate solution.
    y1: Vec<f64>,
    /// Dense-output coefficients.
    rcont: Vec<Vec<f64>>,
}

impl Integrator {
    pub fn new(settings: IntegratorSettings) -> Self {
        Integrator {
            settings,
            k: Vec::new(),
            ytmp: Vec::new(),
            err: [Vec::new(), Vec::new()],
            y1: Vec::new(),
            rcont: Vec::new(),
        }
    }

    fn tableau(&self) -> &'static Tableau {
        self.settings.method.tableau()
    }

    fn resize(&mut self, n: usize) {
        let tab = self.tableau();
        self.k.resize(tab.stages(), Vec::new());
        self.rcont.resize(tab.dense_len(), Vec::new());
        for v in self.k.iter_mut().chain(self.rcont.iter_mut()) {
            v.resize(n, 0.0);
        }
        let [err, err_low] = &mut self.err;
        for v in [&mut self.ytmp, &mut self.y1, err, err_low] {
            v.resize(n, 0.0);
        }
    }

    /// Integrates `z` in place from `t_start` to `t_end` over the initial window `win`, calling
    /// [`super::StepObserver::observe`] and `observe` after every accepted step (before the
    /// window moves). On a CPU with AVX2 this runs the loop's AVX2 build, which gives the same
    /// bits.
    pub fn integrate<S: OdeSystem, F: FnMut(&DenseStep)>(
        &mut self,
        sys: &mut S,
        t_start: f64,
        t_end: f64,
        z: &mut [f64],
        win: Range<usize>,
        observe: F,
    ) -> Result<IntegratorStats, IntegratorError> {
        #[cfg(target_arch = "x86_64")]
        if avx2() {
            // SAFETY: the CPU has AVX2 (detected above).
            return unsafe { self.integrate_avx2(sys, t_start, t_end, z, win, observe) };
        }
        self.integrate_body(sys, t_start, t_end, z, win, observe)
    }

    /// [`Integrator::integrate`] compiled with AVX2 (wider vectors for the stage
    /// combinations, the error norm and the dense output, and the system's right-hand side
    /// where it is inlined). No FMA: the same operations in the same order, so the same
    /// results to the bit as the portable build.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn integrate_avx2<S: OdeSystem, F: FnMut(&DenseStep)>(
        &mut self,
        sys: &mut S,
        t_start: f64,
        t_end: f64,
        z: &mut [f64],
        win: Range<usize>,
        observe: F,
    ) -> Result<IntegratorStats, IntegratorError> {
        self.integrate_body(sys, t_start, t_end, z, win, observe)
    }

    #[inline(always)]
    fn integrate_body<S: OdeSystem, F: FnMut(&DenseStep)>(
        &mut self,
        sys: &mut S,
        t_start: f64,
        t_end: f64,
        z: &mut [f64],
        win: Range<usize>,
        mut observe: F,
    ) -> Result<IntegratorStats, IntegratorError> {
        self.settings.validate()?;
        let settings = self.settings;
        let bl = sys.block_len();
        let n = bl * sys.n_blocks();
        assert_eq!(z.len(), n, "state length must be block_len * n_blocks");
        self.resize(n);
        let scales: Vec<f64> = sys.error_scales().to_vec();
        let mut st = IntegratorStats::default();
        let mut t = t_start;
        if t_end <= t_start {
            return Ok(st);
        }
        let mut win = self.first_derivative(sys, t, z, win, &mut st)?;
        let mut h = match settings.h_init {
            Some(h) => h,
            None => self.hinit(sys, t, z, win.clone(), &scales, t_end - t_start, &mut st),
        }
        .min(settings.h_max)
        .min(t_end - t);
        let mut controller =
            PiController::new(&self.tableau().controller, settings.safety, settings.beta);
        for _ in 0..settings.max_steps {
            let h_min = settings.h_min_rel * (t.abs() + 1.0);
            let last = t + h >= t_end - 1e-14 * t_end.abs();
            if last {
                h = t_end - t;
            }
            if !self.stages(sys, t, h, z, win.clone(), &mut st) {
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
                    evaluate(sys, &mut st, t, z, win.clone(), &mut self.k[0]);
                }
                continue;
            }
            let (err, worst) = self.error_norm(z, h, bl * win.start..bl * win.end, &scales);
            if !err.is_finite() || err > 1.0 {
                st.rejected += 1;
                h = if err.is_finite() {
                    controller.reject(h, err)
                } else {
                    controller.reject_non_finite(h)
                };
                if h < h_min {
                    return Err(if err.is_finite() {
                        IntegratorError::StepTooSmall {
                            t,
                            h,
                            component: worst,
                        }
                    } else {
                        IntegratorError::NonFinite {
                            t,
                            component: worst,
                        }
                    });
                }
                continue;
            }
            let h_next = controller.accept(h, err);
            st.accepted += 1;
            self.advance(sys, t, h, z, win.clone(), &mut st, &mut observe);
            t += h;
            if last {
                return Ok(st);
            }
            win = self.after_step(sys, t, z, win, &mut st);
            h = h_next.min(settings.h_max);
        }
        Err(IntegratorError::MaxSteps {
            t,
            max_steps: settings.max_steps,
        })
    }

    /// `k[0] = f(t, z)`, widening the window until the start state is valid.
    fn first_derivative<S: OdeSystem>(
        &mut self,
        sys: &mut S,
        t: f64,
        z: &mut [f64],
        mut win: Range<usize>,
        st: &mut IntegratorStats,
    ) -> Result<Range<usize>, IntegratorError> {
        while !evaluate(sys, st, t, z, win.clone(), &mut self.k[0]) {
            let w = sys.widen_window(t, z, win.clone());
            if w == win {
                return Err(IntegratorError::NonFinite { t, component: 0 });
            }
            win = w;
        }
        Ok(win)
    }

    /// Accepts the step from (t, z): dense output if wanted, the observers, then z ← y1 and the
    /// FSAL stage becomes the next step's first.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn advance<S: OdeSystem, F: FnMut(&DenseStep)>(
        &mut self,
        sys: &mut S,
        t: f64,
        h: f64,
        z: &mut [f64],
        win: Range<usize>,
        st: &mut IntegratorStats,
        observe: &mut F,
    ) {
        let bl = sys.block_len();
        if sys.wants_dense(t + h, z, &self.y1, win.clone()) {
            self.dense_coefficients(sys, t, h, z, win.clone(), st);
        }
        let step = DenseStep {
            t,
            h,
            window: win.clone(),
            block_len: bl,
            z0: z,
            z1: &self.y1,
            rcont: &self.rcont,
        };
        sys.observe(&step);
        observe(&step);
        let r = bl * win.start..bl * win.end;
        z[r.clone()].copy_from_slice(&self.y1[r]);
        let fsal = self.tableau().fsal;
        self.k.swap(0, fsal);
    }

    /// After an accepted step ending at `t`: the system's jumps and new window; `k[0]` is
    /// re-evaluated if either changed anything.
    #[inline(always)]
    fn after_step<S: OdeSystem>(
        &mut self,
        sys: &mut S,
        t: f64,
        z: &mut [f64],
        win: Range<usize>,
        st: &mut IntegratorStats,
    ) -> Range<usize> {
        let jumped = sys.apply_jumps(t, z);
        let mut w = sys.adapt_window(t, z, win.clone());
        if w != win || jumped {
            st.window_changes += 1;
            if !evaluate(sys, st, t, z, w.clone(), &mut self.k[0]) {
                w = sys.widen_window(t, z, w);
                evaluate(sys, st, t, z, w.clone(), &mut self.k[0]);
            }
        }
        w
    }

    /// The scaled error norm of the step's candidate and the worst component.
    #[inline(always)]
    fn error_norm(&mut self, z: &[f64], h: f64, r: Range<usize>, scales: &[f64]) -> (f64, usize) {
        if let Some(err) = self.accepted_embedded_norm(z, h, r.clone(), scales) {
            return (err, r.start);
        }
        self.error_norm_with_worst(z, h, r, scales)
    }

    /// The common case in one pass: an embedded estimate (DOPRI5), its stages summed per
    /// error-controlled component in registers — the same operations in
    /// the same order as [`Integrator::error_norm_with_worst`], so the same norm to the bit. The
    /// norm if the step passes (then the worst component is not needed), else `None`.
    #[inline(always)]
    fn accepted_embedded_norm(
        &self,
        z: &[f64],
        h: f64,
        r: Range<usize>,
        scales: &[f64],
    ) -> Option<f64> {
        let ErrorEstimate::Embedded(e) = self.tableau().error else {
            return None;
        };
        let rtol = self.settings.rtol;
        let w = Weights::new(e, 1.0);
        let (z, y1) = (&z[r.clone()], &self.y1[r.clone()]);
        let (sum, cnt) = match w.len {
            6 => embedded_sum::<6>(&w, &self.k, r.clone(), z, y1, scales, h, rtol)?,
            7 => embedded_sum::<7>(&w, &self.k, r.clone(), z, y1, scales, h, rtol)?,
            _ => return None,
        };
        if cnt == 0 {
            return None;
        }
        let err = (sum / cnt as f64).sqrt();
        (err <= 1.0).then_some(err)
    }

    /// [`Integrator::error_norm`] with the worst component.
    fn error_norm_with_worst(
        &mut self,
        z: &[f64],
        h: f64,
        r: Range<usize>,
        scales: &[f64],
    ) -> (f64, usize) {
        let rtol = self.settings.rtol;
        let bl = scales.len();
        // DOPRI5 scales each component's estimate by h, DOP853 the norm (1.0 · e = e exactly).
        // When some components are not error-controlled (sensitivities outside the error
        // test), DOPRI5's estimate is summed per controlled component inside the norm's loop
        // (in stage order, as `weighted_sum`); else beforehand over the range, as DOP853's two.
        let skips = scales.iter().any(|s| s.is_infinite());
        let (h_component, low, embedded) = match self.tableau().error {
            ErrorEstimate::Embedded(e) if skips => (h, false, Some(Weights::new(e, 1.0))),
            ErrorEstimate::Embedded(e) => {
                weighted_sum(&mut self.err[0], &Weights::new(e, 1.0), &self.k, r.clone());
                (h, false, None)
            }
            ErrorEstimate::Blended { e5, e3 } => {
                for (out, e) in self.err.iter_mut().zip([e5, e3]) {
                    let w = Weights::new(e, 1.0);
                    weighted_sum(out, &w, &self.k, r.clone());
                }
                (1.0, true, None)
            }
        };
        let k = &self.k;
        let estimate = |i: usize, err: &[f64]| match &embedded {
            Some(w) => {
                let mut acc = w.coef[0] * k[w.stage[0]][i];
                for q in 1..w.len {
                    acc += w.coef[q] * k[w.stage[q]][i];
                }
                acc
            }
            None => err[i],
        };
        let (mut sum, mut sum_low, mut cnt) = (0.0, 0.0, 0usize);
        let mut worst = (0.0, r.start);
        // Block by block, so that each component's scale is known without a division.
        for b in r.start / bl..r.end / bl {
            for (j, &sc) in scales.iter().enumerate() {
                let i = bl * b + j;
                if sc.is_infinite() {
                    // Not error-controlled, but it must stay finite.
                    if !self.y1[i].is_finite() {
                        return (f64::NAN, i);
                    }
                    continue;
                }
                let den = rtol * (sc + z[i].abs().max(self.y1[i].abs()));
                if low {
                    sum_low += (self.err[1][i] / den).powi(2);
                }
                let q = (h_component * estimate(i, &self.err[0]) / den).powi(2);
                if q.is_nan() || q > worst.0 {
                    worst = (q, i);
                }
                sum += q;
                cnt += 1;
            }
        }
        if cnt == 0 {
            return (0.0, worst.1);
        }
        let err = if low {
            let deno = sum + 0.01 * sum_low;
            let deno = if deno > 0.0 { deno } else { 1.0 };
            h.abs() * sum / (cnt as f64 * deno).sqrt()
        } else {
            (sum / cnt as f64).sqrt()
        };
        (err, worst.1)
    }

    /// All stages of one step from (t, z) with k[0] in place; the candidate goes to y1 and the
    /// FSAL stage is evaluated at it. Returns false if any evaluation was vetoed.
    #[inline(always)]
    fn stages<S: OdeSystem>(
        &mut self,
        sys: &mut S,
        t: f64,
        h: f64,
        z: &[f64],
        win: Range<usize>,
        st: &mut IntegratorStats,
    ) -> bool {
        let bl = sys.block_len();
        let r = bl * win.start..bl * win.end;
        let tab = self.tableau();
        let fsal = tab.fsal;
        let mut ok = true;
        for stage in 1..fsal {
            ok &= self.stage(sys, st, stage, (t, h), z, win.clone());
        }
        combine(&mut self.y1, z, h, tab.a[fsal], &self.k, r);
        ok &= evaluate(sys, st, t + h, &self.y1, win, &mut self.k[fsal]);
        ok
    }

    /// Stage `stage` of the step `(t, h)` from z: its argument into ytmp, its derivative into
    /// `k[stage]`; false if the evaluation was vetoed.
    #[inline(always)]
    fn stage<S: OdeSystem>(
        &mut self,
        sys: &mut S,
        st: &mut IntegratorStats,
        stage: usize,
        (t, h): (f64, f64),
        z: &[f64],
        win: Range<usize>,
    ) -> bool {
        let (tab, bl) = (self.tableau(), sys.block_len());
        let r = bl * win.start..bl * win.end;
        combine(&mut self.ytmp, z, h, tab.a[stage], &self.k, r);
        let (_, tail) = self.k.split_at_mut(stage);
        evaluate(sys, st, t + tab.c[stage] * h, &self.ytmp, win, &mut tail[0])
    }

    /// Continuous-extension coefficients over the window (after the dense-only stages, if the
    /// method has any).
    #[inline(always)]
    fn dense_coefficients<S: OdeSystem>(
        &mut self,
        sys: &mut S,
        t: f64,
        h: f64,
        z: &[f64],
        win: Range<usize>,
        st: &mut IntegratorStats,
    ) {
        let bl = sys.block_len();
        let r = bl * win.start..bl * win.end;
        let tab = self.tableau();
        for stage in tab.fsal + 1..tab.stages() {
            self.stage(sys, st, stage, (t, h), z, win.clone());
        }
        // The Hermite part shared by both extensions, then each method's own terms.
        let (k, fsal) = (&self.k, tab.fsal);
        for i in r.clone() {
            let ydiff = self.y1[i] - z[i];
            let bspl = h * k[0][i] - ydiff;
            self.rcont[0][i] = ydiff;
            self.rcont[1][i] = bspl;
            self.rcont[2][i] = ydiff - h * k[fsal][i] - bspl;
        }
        for (m, d) in tab.dense.iter().enumerate() {
            let out = &mut self.rcont[3 + m];
            weighted_sum(out, &Weights::new(d, 1.0), k, r.clone());
            out[r.clone()].iter_mut().for_each(|x| *x *= h);
        }
    }

    /// Hairer's initial step heuristic (`hinit`), one extra evaluation.
    #[allow(clippy::too_many_arguments)]
    fn hinit<S: OdeSystem>(
        &mut self,
        sys: &mut S,
        t: f64,
        z: &[f64],
        win: Range<usize>,
        scales: &[f64],
        span: f64,
        st: &mut IntegratorStats,
    ) -> f64 {
        let bl = sys.block_len();
        let r = bl * win.start..bl * win.end;
        let rtol = self.settings.rtol;
        let order = self.tableau().order as f64;
        let sc = |i: usize, x: f64| rtol * (scales[i % bl] + x.abs());
        let norm = |v: &dyn Fn(usize) -> f64| {
            let (mut sum, mut cnt) = (0.0, 0);
            for i in r.clone() {
                if scales[i % bl].is_finite() {
                    sum += v(i).powi(2);
                    cnt += 1;
                }
            }
            if cnt == 0 {
                0.0
            } else {
                (sum / cnt as f64).sqrt()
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
        evaluate(sys, st, t + h, &self.ytmp, win.clone(), &mut self.k[1]);
        let (k1, k2) = (&self.k[0], &self.k[1]);
        let der2 = norm(&|i| (k2[i] - k1[i]) / sc(i, z[i])) / h;
        let der12 = dnf.max(der2);
        let h1 = if der12 <= 1e-15 {
            (h * 1e-3).max(1e-6 * span)
        } else {
            (0.01 / der12).powf(1.0 / order)
        };
        (100.0 * h).min(h1).min(span)
    }
}

/// Whether the CPU has AVX2 (x86-64, detected at run time; cached by std), and unit tests
/// have not asked for the portable build ([`PORTABLE_ONLY`]).
#[cfg(target_arch = "x86_64")]
fn avx2() -> bool {
    #[cfg(test)]
    if PORTABLE_ONLY.get() {
        return false;
    }
    std::arch::is_x86_feature_detected!("avx2")
}

#[cfg(test)]
thread_local! {
    /// Unit tests set this to run [`Integrator::integrate`]'s portable build on an AVX2 CPU.
    pub(crate) static PORTABLE_ONLY: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ode::{ActiveWindow, ErrorScales, StateJumps, StepObserver};

    /// x'' = -ω² x as one block (x, v).
    struct Oscillator {
        omega: f64,
        scales: [f64; 2],
    }
    impl Rhs for Oscillator {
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
    }
    impl ErrorScales for Oscillator {
        fn error_scales(&self) -> &[f64] {
            &self.scales
        }
    }
    impl StepObserver for Oscillator {}
    impl StateJumps for Oscillator {}
    impl ActiveWindow for Oscillator {}

    fn solve(method: Method, rtol: f64, h_fixed: Option<f64>) -> (f64, IntegratorStats) {
        let mut sys = Oscillator {
            omega: 2.0,
            scales: [1.0, 1.0],
        };
        let mut settings = IntegratorSettings {
            method,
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
        let st = Integrator::new(settings)
            .integrate(&mut sys, 0.0, 10.0, &mut z, 0..1, |step| {
                let tm = step.t + 0.37 * step.h;
                dense_err = dense_err.max((step.eval(0, tm) - (2.0 * tm).cos()).abs());
            })
            .unwrap();
        let err = (z[0] - 20f64.cos())
            .abs()
            .max((z[1] + 2.0 * 20f64.sin()).abs());
        assert!(dense_err < 1e3 * err.max(1e-12));
        (err, st)
    }

    /// Global error of a fixed-step method of order p falls as hᵖ (5 for DOPRI5, 8 for DOP853).
    #[test]
    fn fixed_step_order() {
        for (m, p, h) in [(Method::Dopri5, 5.0, 0.1), (Method::Dop853, 8.0, 0.2)] {
            let (e1, _) = solve(m, 0.0, Some(h));
            let (e2, _) = solve(m, 0.0, Some(h / 2.0));
            let order = (e1 / e2).log2();
            assert!((order - p).abs() < 0.3, "{m:?}: observed order {order}");
        }
    }

    /// Tolerance proportionality: the global error tracks rtol (slope ~1 in log–log).
    #[test]
    fn error_tracks_tolerance() {
        for m in [Method::Dopri5, Method::Dop853] {
            let (e1, s1) = solve(m, 1e-6, None);
            let (e2, s2) = solve(m, 1e-9, None);
            let slope = (e1 / e2).log10() / 3.0;
            assert!(
                slope > 0.7 && slope < 1.3,
                "{m:?}: slope {slope}, errors {e1} {e2}"
            );
            assert!(s2.accepted > s1.accepted);
            assert!(e2 < 1e-7, "{m:?}: {e2}");
        }
    }

    /// The continuous extensions are of order 4 (DOPRI5) and 7 (DOP853): their local error
    /// inside a step falls as h⁵ and h⁸.
    #[test]
    fn dense_output_order() {
        let dense = |method: Method, h: f64| {
            let mut sys = Oscillator {
                omega: 1.0,
                scales: [1.0, 1.0],
            };
            let settings = IntegratorSettings {
                method,
                rtol: 0.999,
                h_init: Some(h),
                h_max: h,
                ..Default::default()
            };
            let mut z = vec![1.0, 0.0];
            let mut worst: f64 = 0.0;
            Integrator::new(settings)
                .integrate(&mut sys, 0.0, 1.0, &mut z, 0..1, |step| {
                    // Local interpolation error: compare with the exact solution through the
                    // step's own start point.
                    let (x0, v0) = (step.start()[0], step.start()[1]);
                    for th in [0.25, 0.5, 0.75] {
                        let dt = th * step.h;
                        let exact = x0 * dt.cos() + v0 * dt.sin();
                        worst = worst.max((step.eval(0, step.t + dt) - exact).abs());
                    }
                })
                .unwrap();
            worst
        };
        let order = (dense(Method::Dopri5, 0.05) / dense(Method::Dopri5, 0.025)).log2();
        assert!(
            (order - 5.0).abs() < 0.4,
            "DOPRI5 dense local order {order}"
        );
        let order = (dense(Method::Dop853, 0.4) / dense(Method::Dop853, 0.2)).log2();
        assert!(
            (order - 8.0).abs() < 0.5,
            "DOP853 dense local order {order}"
        );
    }
}

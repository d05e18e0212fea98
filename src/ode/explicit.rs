//! The explicit embedded Runge–Kutta stepper: one type for every pair of [`super::tableau`],
//! the method given as data (Hairer, Nørsett & Wanner, *Solving ODEs I*, §II.4–6): Dormand–Prince
//! 5(4) (DOPRI5, 4th-order dense output) and Dormand–Prince 8(5,3) (DOP853, 7th-order dense
//! output from three extra stages, computed only for steps that hold samples), with Hairer's
//! error norms and first-step heuristic (`hinit`).

use super::settings::IntegratorStats;
use super::stepper::{evaluate, Attempt, ErrorControl, Stepper};
use super::system::OdeSystem;
use super::tableau::{ControllerConstants, ErrorEstimate, Tableau};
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

/// The explicit Runge–Kutta stepper of one [`Tableau`], with caller-reusable buffers.
pub struct ExplicitRk {
    tab: &'static Tableau,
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

impl ExplicitRk {
    /// The stepper of `tab`, its buffers empty until the first step sizes them.
    pub fn new(tab: &'static Tableau) -> Self {
        ExplicitRk {
            tab,
            k: Vec::new(),
            ytmp: Vec::new(),
            err: [Vec::new(), Vec::new()],
            y1: Vec::new(),
            rcont: Vec::new(),
        }
    }

    /// The method's coefficients.
    pub fn tableau(&self) -> &'static Tableau {
        self.tab
    }

    /// Changes the method (the buffers are kept).
    pub fn set_tableau(&mut self, tab: &'static Tableau) {
        self.tab = tab;
    }

    /// The scaled error norm of the step's candidate and the worst component.
    #[inline(always)]
    fn error_norm(
        &mut self,
        z: &[f64],
        h: f64,
        r: Range<usize>,
        tol: &ErrorControl,
    ) -> (f64, usize) {
        if let Some(err) = self.accepted_embedded_norm(z, h, r.clone(), tol) {
            return (err, r.start);
        }
        self.error_norm_with_worst(z, h, r, tol)
    }

    /// The common case in one pass: an embedded estimate (DOPRI5), its stages summed per
    /// error-controlled component in registers — the same operations in
    /// the same order as [`ExplicitRk::error_norm_with_worst`], so the same norm to the bit. The
    /// norm if the step passes (then the worst component is not needed), else `None`.
    #[inline(always)]
    fn accepted_embedded_norm(
        &self,
        z: &[f64],
        h: f64,
        r: Range<usize>,
        tol: &ErrorControl,
    ) -> Option<f64> {
        let ErrorEstimate::Embedded(e) = self.tab.error else {
            return None;
        };
        let (rtol, scales) = (tol.rtol, &tol.scales[..]);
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

    /// [`ExplicitRk::error_norm`] with the worst component.
    fn error_norm_with_worst(
        &mut self,
        z: &[f64],
        h: f64,
        r: Range<usize>,
        tol: &ErrorControl,
    ) -> (f64, usize) {
        let (rtol, scales) = (tol.rtol, &tol.scales[..]);
        let bl = scales.len();
        // DOPRI5 scales each component's estimate by h, DOP853 the norm (1.0 · e = e exactly).
        // When some components are not error-controlled (sensitivities outside the error
        // test), DOPRI5's estimate is summed per controlled component inside the norm's loop
        // (in stage order, as `weighted_sum`); else beforehand over the range, as DOP853's two.
        let skips = scales.iter().any(|s| s.is_infinite());
        let (h_component, low, embedded) = match self.tab.error {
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
        st: &mut IntegratorStats,
        (t, h): (f64, f64),
        z: &[f64],
        win: Range<usize>,
    ) -> bool {
        let bl = sys.block_len();
        let r = bl * win.start..bl * win.end;
        let tab = self.tab;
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
        let (tab, bl) = (self.tab, sys.block_len());
        let r = bl * win.start..bl * win.end;
        combine(&mut self.ytmp, z, h, tab.a[stage], &self.k, r);
        let (_, tail) = self.k.split_at_mut(stage);
        evaluate(sys, st, t + tab.c[stage] * h, &self.ytmp, win, &mut tail[0])
    }
}

impl<S: OdeSystem> Stepper<S> for ExplicitRk {
    #[inline(always)]
    fn controller(&self) -> &ControllerConstants {
        &self.tab.controller
    }

    fn resize(&mut self, n_blocks: usize, block_len: usize) {
        let n = n_blocks * block_len;
        let tab = self.tab;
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

    /// Into `k[0]`.
    #[inline(always)]
    fn eval_start(
        &mut self,
        sys: &mut S,
        st: &mut IntegratorStats,
        t: f64,
        z: &[f64],
        win: Range<usize>,
    ) -> bool {
        evaluate(sys, st, t, z, win, &mut self.k[0])
    }

    /// Hairer's initial step heuristic (`hinit`), one extra evaluation.
    fn first_step(
        &mut self,
        sys: &mut S,
        st: &mut IntegratorStats,
        t: f64,
        z: &[f64],
        win: Range<usize>,
        span: f64,
        tol: &ErrorControl,
    ) -> f64 {
        let bl = sys.block_len();
        let r = bl * win.start..bl * win.end;
        let (rtol, scales) = (tol.rtol, &tol.scales[..]);
        let order = self.tab.order as f64;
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

    /// The stages, then the error norm unless a stage was vetoed.
    #[inline(always)]
    fn attempt(
        &mut self,
        sys: &mut S,
        st: &mut IntegratorStats,
        (t, h): (f64, f64),
        z: &[f64],
        win: Range<usize>,
        tol: &ErrorControl,
    ) -> Attempt {
        if !self.stages(sys, st, (t, h), z, win.clone()) {
            return Attempt::Vetoed;
        }
        let bl = sys.block_len();
        let (err, worst) = self.error_norm(z, h, bl * win.start..bl * win.end, tol);
        Attempt::Done { err, worst }
    }

    #[inline(always)]
    fn candidate(&self) -> &[f64] {
        &self.y1
    }

    /// The continuous extension over the window, after the dense-only stages if the method has
    /// any.
    #[inline(always)]
    fn dense(
        &mut self,
        sys: &mut S,
        st: &mut IntegratorStats,
        (t, h): (f64, f64),
        z: &[f64],
        win: Range<usize>,
    ) {
        let bl = sys.block_len();
        let r = bl * win.start..bl * win.end;
        let tab = self.tab;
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

    #[inline(always)]
    fn dense_coefficients(&self) -> &[Vec<f64>] {
        &self.rcont
    }

    /// The FSAL stage, `f` at the candidate, becomes the next step's first.
    #[inline(always)]
    fn advance(&mut self) {
        self.k.swap(0, self.tab.fsal);
    }
}

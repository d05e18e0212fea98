//! Adaptive explicit Runge–Kutta with error control, dense output, and a moving window.
//!
//! The integrator owns the time stepping (Hairer, Nørsett & Wanner, *Solving ODEs I*, §II.5
//! and §II.10): two embedded pairs with their step-size controllers and continuous extensions —
//! Dormand–Prince 5(4) (DOPRI5, 4th-order dense output) and Dormand–Prince 8(5,3) (DOP853,
//! 7th-order dense output from three extra stages, computed only for steps that hold samples).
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
    /// After an accepted step ending at `t`, the system may change `z` (the jump of the
    /// sensitivities at a switching point found by [`OdeSystem::observe`]); returns whether it
    /// did. The default does nothing.
    fn apply_jumps(&mut self, _t: f64, _z: &mut [f64]) -> bool {
        false
    }
    /// After an accepted step ending at `t`: the new window. The default keeps it.
    fn adapt_window(&mut self, _t: f64, _z: &mut [f64], win: Range<usize>) -> Range<usize> {
        win
    }
    /// Called after every accepted step, before the window moves (dense output).
    fn observe(&mut self, _step: &DenseStep) {}
    /// Whether the step ending at `t1` needs dense output (DOP853 then spends three extra
    /// stages). Default: always.
    fn wants_dense(&self, _t1: f64) -> bool {
        true
    }
    /// After a vetoed step starting at (`t`, `z`): the widened window.
    fn widen_window(&mut self, _t: f64, _z: &mut [f64], win: Range<usize>) -> Range<usize> {
        win
    }
}

/// Which embedded Runge–Kutta pair.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum Method {
    /// Dormand–Prince 5(4), 6 evaluations per step (FSAL); the default. The Hertz force
    /// `δ^{3/2}` makes the solution only C³ where a contact opens or closes, which caps every
    /// method's order there; DOPRI5 is the cheaper pair on the chain at 1e-6 accuracy
    /// (measured: about 2× fewer evaluations than DOP853, which rejects many steps at the
    /// contact switches).
    #[default]
    Dopri5,
    /// Dormand–Prince 8(5,3), 12 evaluations per step (FSAL) + 3 for dense output.
    Dop853,
}

/// Settings of the integrator; see each field for its default.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IntegratorSettings {
    /// The Runge–Kutta pair (default [`Method::Dopri5`]).
    pub method: Method,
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
    /// PI stabilisation exponent β (default `None`: Hairer's choice, 0.04 for DOPRI5 and 0
    /// for DOP853).
    pub beta: Option<f64>,
}

impl Default for IntegratorSettings {
    fn default() -> Self {
        IntegratorSettings {
            method: Method::default(),
            rtol: 1e-7,
            h_max: f64::INFINITY,
            h_init: None,
            h_min_rel: 1e-13,
            max_steps: 10_000_000,
            safety: 0.9,
            beta: None,
        }
    }
}

/// Counters of one integration.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct IntegratorStats {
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

impl IntegratorSettings {
    /// Checks the settings.
    pub fn validate(&self) -> Result<(), IntegratorError> {
        let bad = |s: String| Err(IntegratorError::Settings(s));
        if !(self.rtol.is_finite() && self.rtol > 0.0 && self.rtol < 1.0) {
            return bad(format!("rtol = {} (expected 0 < rtol < 1)", self.rtol));
        }
        if self.h_max.is_nan() || self.h_max <= 0.0 {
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

// Dormand–Prince 5(4) (DOPRI5) coefficients. Row 6 of A is the solution weight b (FSAL).
const DOPRI5_C: [f64; 7] = [0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0];
#[rustfmt::skip]
const DOPRI5_A: [[f64; 7]; 7] = [
    [0.0; 7],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0, 0.0],
    [19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0.0, 0.0, 0.0],
    [9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0, 0.0, 0.0],
    [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0, 0.0],
];
#[rustfmt::skip]
const DOPRI5_E: [f64; 7] = [
    71.0 / 57600.0, 0.0, -71.0 / 16695.0, 71.0 / 1920.0, -17253.0 / 339200.0, 22.0 / 525.0, -1.0 / 40.0,
];
#[rustfmt::skip]
const DOPRI5_D: [f64; 7] = [
    -12715105075.0 / 11282082432.0, 0.0, 87487479700.0 / 32700410799.0, -10690763975.0 / 1880347072.0,
    701980252875.0 / 199316789632.0, -1453857185.0 / 822651844.0, 69997945.0 / 29380423.0,
];

// Dormand–Prince 8(5,3) (DOP853) coefficients, Hairer, Nørsett & Wanner, Solving ODEs I.
// Stages 0..=11 advance the solution, stage 12 is the FSAL evaluation at the new point,
// stages 13..=15 serve only the 7th-order dense output.
const DOP853_C: [f64; 16] = [
    0.0,
    0.05260015195876773,
    0.0789002279381516,
    0.1183503419072274,
    0.2816496580927726,
    0.3333333333333333,
    0.25,
    0.3076923076923077,
    0.6512820512820513,
    0.6,
    0.8571428571428571,
    1.0,
    1.0,
    0.1,
    0.2,
    0.7777777777777778,
];
#[rustfmt::skip]
const DOP853_A: [[f64; 16]; 16] = [
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.05260015195876773, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.0197250569845379, 0.0591751709536137, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.02958758547680685, 0.0, 0.08876275643042054, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.2413651341592667, 0.0, -0.8845494793282861, 0.924834003261792, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.037037037037037035, 0.0, 0.0, 0.17082860872947386, 0.12546768756682242, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.037109375, 0.0, 0.0, 0.17025221101954405, 0.06021653898045596, -0.017578125, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.03709200011850479, 0.0, 0.0, 0.17038392571223998, 0.10726203044637328, -0.015319437748624402, 0.008273789163814023, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.6241109587160757, 0.0, 0.0, -3.3608926294469414, -0.868219346841726, 27.59209969944671, 20.154067550477894, -43.48988418106996, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.47766253643826434, 0.0, 0.0, -2.4881146199716677, -0.590290826836843, 21.230051448181193, 15.279233632882423, -33.28821096898486, -0.020331201708508627, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [-0.9371424300859873, 0.0, 0.0, 5.186372428844064, 1.0914373489967295, -8.149787010746927, -18.52006565999696, 22.739487099350505, 2.4936055526796523, -3.0467644718982196, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [2.273310147516538, 0.0, 0.0, -10.53449546673725, -2.0008720582248625, -17.9589318631188, 27.94888452941996, -2.8589982771350235, -8.87285693353063, 12.360567175794303, 0.6433927460157636, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.054293734116568765, 0.0, 0.0, 0.0, 0.0, 4.450312892752409, 1.8915178993145003, -5.801203960010585, 0.3111643669578199, -0.1521609496625161, 0.20136540080403034, 0.04471061572777259, 0.0, 0.0, 0.0, 0.0],
    [0.056167502283047954, 0.0, 0.0, 0.0, 0.0, 0.0, 0.25350021021662483, -0.2462390374708025, -0.12419142326381637, 0.15329179827876568, 0.00820105229563469, 0.007567897660545699, -0.008298, 0.0, 0.0, 0.0],
    [0.03183464816350214, 0.0, 0.0, 0.0, 0.0, 0.028300909672366776, 0.053541988307438566, -0.05492374857139099, 0.0, 0.0, -0.00010834732869724932, 0.0003825710908356584, -0.00034046500868740456, 0.1413124436746325, 0.0, 0.0],
    [-0.42889630158379194, 0.0, 0.0, 0.0, 0.0, -4.697621415361164, 7.683421196062599, 4.06898981839711, 0.3567271874552811, 0.0, 0.0, 0.0, -0.0013990241651590145, 2.9475147891527724, -9.15095847217987, 0.0],
];
const DOP853_E5: [f64; 12] = [
    0.01312004499419488,
    0.0,
    0.0,
    0.0,
    0.0,
    -1.2251564463762044,
    -0.4957589496572502,
    1.6643771824549864,
    -0.35032884874997366,
    0.3341791187130175,
    0.08192320648511571,
    -0.022355307863886294,
];
const DOP853_E3: [f64; 12] = [
    -0.18980075407240762,
    0.0,
    0.0,
    0.0,
    0.0,
    4.450312892752409,
    1.8915178993145003,
    -5.801203960010585,
    -0.4226823213237919,
    -0.1521609496625161,
    0.20136540080403034,
    0.02265179219836082,
];
#[rustfmt::skip]
const DOP853_D: [[f64; 16]; 4] = [
    [-8.428938276109013, 0.0, 0.0, 0.0, 0.0, 0.5667149535193777, -3.0689499459498917, 2.38466765651207, 2.117034582445028, -0.871391583777973, 2.2404374302607883, 0.6315787787694688, -0.08899033645133331, 18.148505520854727, -9.194632392478356, -4.436036387594894],
    [10.427508642579134, 0.0, 0.0, 0.0, 0.0, 242.28349177525817, 165.20045171727028, -374.5467547226902, -22.113666853125306, 7.733432668472264, -30.674084731089398, -9.332130526430229, 15.697238121770845, -31.139403219565178, -9.35292435884448, 35.81684148639408],
    [19.985053242002433, 0.0, 0.0, 0.0, 0.0, -387.0373087493518, -189.17813819516758, 527.8081592054236, -11.57390253995963, 6.8812326946963, -1.0006050966910838, 0.7777137798053443, -2.778205752353508, -60.19669523126412, 84.32040550667716, 11.99229113618279],
    [-25.69393346270375, 0.0, 0.0, 0.0, 0.0, -154.18974869023643, -231.5293791760455, 357.6391179106141, 93.40532418362432, -37.45832313645163, 104.0996495089623, 29.8402934266605, -43.53345659001114, 96.32455395918828, -39.17726167561544, -149.72683625798564],
];

/// `out[r] = z[r] + h Σ_j a[j] k[j][r]`, skipping zero coefficients.
#[inline(always)]
fn combine(out: &mut [f64], z: &[f64], h: f64, a: &[f64], k: &[Vec<f64>], r: Range<usize>) {
    let mut coef = [0.0; 16];
    let mut idx = [0usize; 16];
    let mut m = 0;
    for (j, &c) in a.iter().enumerate() {
        if c != 0.0 {
            coef[m] = h * c;
            idx[m] = j;
            m += 1;
        }
    }
    let (out, z) = (&mut out[r.clone()], &z[r.clone()]);
    out.copy_from_slice(z);
    for q in 0..m {
        let c = coef[q];
        for (o, x) in out.iter_mut().zip(&k[idx[q]][r.clone()]) {
            *o += c * x;
        }
    }
}

/// One accepted step, for dense output: evaluates any component of the window at any time in
/// `[t0, t0 + h]` with the method's continuous extension (order 4 for DOPRI5, 7 for DOP853).
pub struct DenseStep<'a> {
    pub t0: f64,
    pub h: f64,
    /// Blocks integrated in this step.
    pub window: Range<usize>,
    /// Components per block.
    pub block_len: usize,
    z0: &'a [f64],
    z1: &'a [f64],
    rcont: &'a [Vec<f64>],
    method: Method,
}

impl DenseStep<'_> {
    /// Component `i` (global index, inside the window) at time `t`.
    #[inline]
    pub fn eval(&self, i: usize, t: f64) -> f64 {
        let s = (t - self.t0) / self.h;
        let s1 = 1.0 - s;
        let r = self.rcont;
        match self.method {
            Method::Dopri5 => {
                self.z0[i] + s * (r[0][i] + s1 * (r[1][i] + s * (r[2][i] + s1 * r[3][i])))
            }
            Method::Dop853 => {
                let par = r[3][i] + s * (r[4][i] + s1 * (r[5][i] + s * r[6][i]));
                self.z0[i] + s * (r[0][i] + s1 * (r[1][i] + s * (r[2][i] + s1 * par)))
            }
        }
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

/// The embedded explicit Runge–Kutta integrator, with caller-reusable buffers.
pub struct Integrator {
    pub settings: IntegratorSettings,
    k: Vec<Vec<f64>>,
    ytmp: Vec<f64>,
    y1: Vec<f64>,
    rcont: Vec<Vec<f64>>,
}

impl Integrator {
    pub fn new(settings: IntegratorSettings) -> Self {
        Integrator {
            settings,
            k: Vec::new(),
            ytmp: Vec::new(),
            y1: Vec::new(),
            rcont: Vec::new(),
        }
    }

    fn resize(&mut self, n: usize) {
        let (nk, nr) = match self.settings.method {
            Method::Dopri5 => (7, 4),
            Method::Dop853 => (16, 7),
        };
        self.k.resize(nk, Vec::new());
        self.rcont.resize(nr, Vec::new());
        for v in self.k.iter_mut().chain(self.rcont.iter_mut()) {
            v.resize(n, 0.0);
        }
        self.ytmp.resize(n, 0.0);
        self.y1.resize(n, 0.0);
    }

    /// Index of the FSAL stage (the derivative at the end of the step).
    fn fsal(&self) -> usize {
        match self.settings.method {
            Method::Dopri5 => 6,
            Method::Dop853 => 12,
        }
    }

    /// Integrates `z` in place from `t0` to `t_end` over the initial window `win`, calling
    /// [`OdeSystem::observe`] and `observe` after every accepted step (before the window moves).
    pub fn integrate<S: OdeSystem, F: FnMut(&DenseStep)>(
        &mut self,
        sys: &mut S,
        t0: f64,
        t_end: f64,
        z: &mut [f64],
        mut win: Range<usize>,
        mut observe: F,
    ) -> Result<IntegratorStats, IntegratorError> {
        self.settings.validate()?;
        let s = self.settings;
        let bl = sys.block_len();
        let n = bl * sys.n_blocks();
        assert_eq!(z.len(), n, "state length must be block_len * n_blocks");
        self.resize(n);
        let scales: Vec<f64> = sys.error_scales().to_vec();
        let mut st = IntegratorStats::default();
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
        let (order_exp, beta, fac_min, fac_max) = match s.method {
            Method::Dopri5 => (0.2, s.beta.unwrap_or(0.04), 0.1, 5.0),
            Method::Dop853 => (0.125, s.beta.unwrap_or(0.0), 1.0 / 6.0, 3.0),
        };
        let expo1 = order_exp - beta * 0.75;
        let fsal = self.fsal();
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
            let (err, worst) = self.error_norm(z, h, r.clone(), &scales, bl);
            if !err.is_finite() {
                st.rejected += 1;
                h *= 0.1;
                last_rejected = true;
                if h < h_min {
                    return Err(IntegratorError::NonFinite {
                        t,
                        component: worst,
                    });
                }
                continue;
            }
            let fac11 = err.powf(expo1);
            let fac = (fac11 / facold.powf(beta) / s.safety).clamp(fac_min, fac_max);
            let mut hnew = h / fac;
            if err <= 1.0 {
                facold = err.max(1e-4);
                st.accepted += 1;
                let dense = sys.wants_dense(t + h);
                if dense {
                    self.dense_coefficients(sys, t, h, z, win.clone(), &mut st);
                }
                {
                    let step = DenseStep {
                        t0: t,
                        h,
                        window: win.clone(),
                        block_len: bl,
                        z0: z,
                        z1: &self.y1,
                        rcont: &self.rcont,
                        method: s.method,
                    };
                    sys.observe(&step);
                    observe(&step);
                }
                z[r.clone()].copy_from_slice(&self.y1[r.clone()]);
                self.k.swap(0, fsal);
                t += h;
                if last {
                    return Ok(st);
                }
                let jumped = sys.apply_jumps(t, z);
                let w = sys.adapt_window(t, z, win.clone());
                if w != win || jumped {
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
                hnew = h / (fac11 / s.safety).min(1.0 / fac_min);
                last_rejected = true;
                if hnew < h_min {
                    return Err(IntegratorError::StepTooSmall {
                        t,
                        h: hnew,
                        component: worst,
                    });
                }
                h = hnew;
            }
        }
    }

    /// The scaled error norm of the step's candidate and the worst component.
    fn error_norm(
        &self,
        z: &[f64],
        h: f64,
        r: Range<usize>,
        scales: &[f64],
        bl: usize,
    ) -> (f64, usize) {
        let rtol = self.settings.rtol;
        let k = &self.k;
        let (mut sum, mut sum3, mut cnt) = (0.0, 0.0, 0usize);
        let mut worst = (0.0, r.start);
        for i in r {
            let c = i % bl;
            let sc = scales[c];
            if sc.is_infinite() {
                // Not error-controlled, but it must stay finite.
                if !self.y1[i].is_finite() {
                    return (f64::NAN, i);
                }
                continue;
            }
            let den = rtol * (sc + z[i].abs().max(self.y1[i].abs()));
            let q = match self.settings.method {
                Method::Dopri5 => {
                    let e = h
                        * (DOPRI5_E[0] * k[0][i]
                            + DOPRI5_E[2] * k[2][i]
                            + DOPRI5_E[3] * k[3][i]
                            + DOPRI5_E[4] * k[4][i]
                            + DOPRI5_E[5] * k[5][i]
                            + DOPRI5_E[6] * k[6][i]);
                    (e / den).powi(2)
                }
                Method::Dop853 => {
                    let (mut e5, mut e3) = (0.0, 0.0);
                    for j in 0..12 {
                        e5 += DOP853_E5[j] * k[j][i];
                        e3 += DOP853_E3[j] * k[j][i];
                    }
                    sum3 += (e3 / den).powi(2);
                    (e5 / den).powi(2)
                }
            };
            if q.is_nan() || q > worst.0 {
                worst = (q, i);
            }
            sum += q;
            cnt += 1;
        }
        if cnt == 0 {
            return (0.0, worst.1);
        }
        let err = match self.settings.method {
            Method::Dopri5 => (sum / cnt as f64).sqrt(),
            Method::Dop853 => {
                let deno = sum + 0.01 * sum3;
                let deno = if deno > 0.0 { deno } else { 1.0 };
                h.abs() * sum / (cnt as f64 * deno).sqrt()
            }
        };
        (err, worst.1)
    }

    /// All stages of one step from (t, z) with k[0] in place; the candidate goes to y1 and the
    /// FSAL stage is evaluated at it. Returns false if any evaluation was vetoed.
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
        let method = self.settings.method;
        let c: &'static [f64] = match method {
            Method::Dopri5 => &DOPRI5_C,
            Method::Dop853 => &DOP853_C[..13],
        };
        let a = |s: usize| -> &'static [f64] {
            match method {
                Method::Dopri5 => &DOPRI5_A[s],
                Method::Dop853 => &DOP853_A[s],
            }
        };
        let fsal = c.len() - 1;
        let mut ok = true;
        st.rhs_evals += fsal;
        st.block_evals += fsal * win.len();
        for (sidx, &cs) in c.iter().enumerate().take(fsal).skip(1) {
            combine(&mut self.ytmp, z, h, &a(sidx)[..sidx], &self.k, r.clone());
            let (_, tail) = self.k.split_at_mut(sidx);
            ok &= sys.rhs(t + cs * h, &self.ytmp, win.clone(), &mut tail[0]);
        }
        combine(&mut self.y1, z, h, &a(fsal)[..fsal], &self.k, r);
        ok &= sys.rhs(t + h, &self.y1, win, &mut self.k[fsal]);
        ok
    }

    /// Continuous-extension coefficients over the window (DOP853: three extra stages).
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
        if self.settings.method == Method::Dop853 {
            st.rhs_evals += 3;
            st.block_evals += 3 * win.len();
            for sidx in 13..16 {
                combine(
                    &mut self.ytmp,
                    z,
                    h,
                    &DOP853_A[sidx][..sidx],
                    &self.k,
                    r.clone(),
                );
                let (_, tail) = self.k.split_at_mut(sidx);
                sys.rhs(
                    t + DOP853_C[sidx] * h,
                    &self.ytmp,
                    win.clone(),
                    &mut tail[0],
                );
            }
        }
        // The Hermite part shared by both extensions, then each method's own terms.
        let fsal = self.fsal();
        let k = &self.k;
        for i in r {
            let ydiff = self.y1[i] - z[i];
            let bspl = h * k[0][i] - ydiff;
            self.rcont[0][i] = ydiff;
            self.rcont[1][i] = bspl;
            self.rcont[2][i] = ydiff - h * k[fsal][i] - bspl;
            match self.settings.method {
                Method::Dopri5 => {
                    self.rcont[3][i] = h * (0..7).map(|j| DOPRI5_D[j] * k[j][i]).sum::<f64>();
                }
                Method::Dop853 => {
                    for (m, d) in DOP853_D.iter().enumerate() {
                        let acc: f64 = (0..16)
                            .filter(|&j| d[j] != 0.0)
                            .map(|j| d[j] * k[j][i])
                            .sum();
                        self.rcont[3 + m][i] = h * acc;
                    }
                }
            }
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
        let order = match self.settings.method {
            Method::Dopri5 => 5.0,
            Method::Dop853 => 8.0,
        };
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
            (0.01 / der12).powf(1.0 / order)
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
            .integrate(&mut sys, 0.0, 10.0, &mut z, 0..1, |s| {
                let tm = s.t0 + 0.37 * s.h;
                dense_err = dense_err.max((s.eval(0, tm) - (2.0 * tm).cos()).abs());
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

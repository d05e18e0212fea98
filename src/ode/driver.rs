//! The adaptive step loop, written once for every [`Stepper`]: accept/reject with the
//! [`PiController`] (Hairer, Nørsett & Wanner, *Solving ODEs I*, §II.4), the moving window of
//! blocks, state jumps, dense-output observation, counters, limits and errors.
//!
//! Only the blocks of the current *window* are integrated; the system decides after every
//! accepted step how the window moves ([`super::system::ActiveWindow::adapt_window`]) and may
//! veto a step whose stages left the window's domain of validity ([`super::system::Rhs::rhs`]
//! returning `false`): the window is then widened
//! ([`super::system::ActiveWindow::widen_window`]) and the step retried, or, if it cannot
//! widen, the step is shortened. Blocks outside the window are the system's business. After an
//! accepted step the system may also change the state ([`super::system::StateJumps`]); a jump
//! or a window move costs one evaluation at the new point.

use super::controller::PiController;
use super::dense::DenseStep;
use super::settings::{IntegratorError, IntegratorSettings, IntegratorStats};
use super::stepper::{Attempt, ErrorControl, Stepper};
use super::system::OdeSystem;
use std::ops::Range;

/// Integrates `z` in place over `(t_start, t_end)` from the initial window `win` with `stepper`,
/// calling [`super::system::StepObserver::observe`] and `observe` after every accepted step
/// (before the window moves).
#[inline(always)]
pub fn integrate<S: OdeSystem, M: Stepper<S>, F: FnMut(&DenseStep)>(
    stepper: &mut M,
    settings: IntegratorSettings,
    sys: &mut S,
    (t_start, t_end): (f64, f64),
    z: &mut [f64],
    win: Range<usize>,
    mut observe: F,
) -> Result<IntegratorStats, IntegratorError> {
    settings.validate()?;
    let (bl, nb) = (sys.block_len(), sys.n_blocks());
    assert_eq!(
        z.len(),
        bl * nb,
        "state length must be block_len * n_blocks"
    );
    stepper.resize(nb, bl);
    let tol = ErrorControl {
        rtol: settings.rtol,
        scales: sys.error_scales().to_vec(),
    };
    let mut st = IntegratorStats::default();
    let mut t = t_start;
    if t_end <= t_start {
        return Ok(st);
    }
    let mut win = start_window(stepper, sys, &mut st, t, z, win)?;
    let mut h = match settings.h_init {
        Some(h) => h,
        None => stepper.first_step(sys, &mut st, t, z, win.clone(), t_end - t_start, &tol),
    }
    .min(settings.h_max)
    .min(t_end - t);
    let mut controller = PiController::new(stepper.controller(), settings.safety, settings.beta);
    for _ in 0..settings.max_steps {
        let h_min = settings.h_min_rel * (t.abs() + 1.0);
        let last = t + h >= t_end - 1e-14 * t_end.abs();
        if last {
            h = t_end - t;
        }
        let (err, worst) = match stepper.attempt(sys, &mut st, (t, h), z, win.clone(), &tol) {
            Attempt::Done { err, worst } => (err, worst),
            Attempt::Vetoed => {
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
                    stepper.eval_start(sys, &mut st, t, z, win.clone());
                }
                continue;
            }
        };
        if !err.is_finite() || err > 1.0 {
            st.rejected += 1;
            h = retry(&mut controller, h, (err, worst), (t, h_min))?;
            continue;
        }
        let h_next = controller.accept(h, err);
        st.accepted += 1;
        accept(stepper, sys, &mut st, (t, h), z, win.clone(), &mut observe);
        t += h;
        if last {
            return Ok(st);
        }
        win = after_step(stepper, sys, &mut st, t, z, win);
        h = h_next.min(settings.h_max);
    }
    Err(IntegratorError::MaxSteps {
        t,
        max_steps: settings.max_steps,
    })
}

/// The start derivative at (t, z), widening the window until the start state is valid.
fn start_window<S: OdeSystem, M: Stepper<S>>(
    stepper: &mut M,
    sys: &mut S,
    st: &mut IntegratorStats,
    t: f64,
    z: &mut [f64],
    mut win: Range<usize>,
) -> Result<Range<usize>, IntegratorError> {
    while !stepper.eval_start(sys, st, t, z, win.clone()) {
        let w = sys.widen_window(t, z, win.clone());
        if w == win {
            return Err(IntegratorError::NonFinite { t, component: 0 });
        }
        win = w;
    }
    Ok(win)
}

/// The retry after rejecting a step `h` with scaled error `err` (worst component `worst`; not
/// finite: a tenth of the step), or the failure if it falls below `h_min` at time `t`.
#[inline(always)]
fn retry(
    controller: &mut PiController,
    h: f64,
    (err, worst): (f64, usize),
    (t, h_min): (f64, f64),
) -> Result<f64, IntegratorError> {
    let finite = err.is_finite();
    let h = match finite {
        true => controller.reject(h, err),
        false => controller.reject_non_finite(h),
    };
    match (h < h_min, finite) {
        (false, _) => Ok(h),
        (true, true) => Err(IntegratorError::StepTooSmall {
            t,
            h,
            component: worst,
        }),
        (true, false) => Err(IntegratorError::NonFinite {
            t,
            component: worst,
        }),
    }
}

/// Accepts the step `(t, h)` from z: the continuous extension if the system wants it, the
/// observers, then z ← the candidate and the stepper's end derivative becomes the next start's.
#[inline(always)]
fn accept<S: OdeSystem, M: Stepper<S>, F: FnMut(&DenseStep)>(
    stepper: &mut M,
    sys: &mut S,
    st: &mut IntegratorStats,
    (t, h): (f64, f64),
    z: &mut [f64],
    win: Range<usize>,
    observe: &mut F,
) {
    let bl = sys.block_len();
    if sys.wants_dense(t + h, z, stepper.candidate(), win.clone()) {
        stepper.dense(sys, st, (t, h), z, win.clone());
    }
    let step = DenseStep {
        t,
        h,
        window: win.clone(),
        block_len: bl,
        z0: z,
        z1: stepper.candidate(),
        rcont: stepper.dense_coefficients(),
    };
    sys.observe(&step);
    observe(&step);
    let r = bl * win.start..bl * win.end;
    z[r.clone()].copy_from_slice(&stepper.candidate()[r]);
    stepper.advance();
}

/// After an accepted step ending at `t`: the system's jumps and new window; the start
/// derivative is re-evaluated if either changed anything.
#[inline(always)]
fn after_step<S: OdeSystem, M: Stepper<S>>(
    stepper: &mut M,
    sys: &mut S,
    st: &mut IntegratorStats,
    t: f64,
    z: &mut [f64],
    win: Range<usize>,
) -> Range<usize> {
    let jumped = sys.apply_jumps(t, z);
    let mut w = sys.adapt_window(t, z, win.clone());
    if w != win || jumped {
        st.window_changes += 1;
        if !stepper.eval_start(sys, st, t, z, w.clone()) {
            w = sys.widen_window(t, z, w);
            stepper.eval_start(sys, st, t, z, w.clone());
        }
    }
    w
}

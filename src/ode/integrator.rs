//! The explicit Runge–Kutta integrator: [`Integrator`], the step loop of [`super::driver`] with
//! the [`ExplicitRk`] stepper of the pair chosen by [`IntegratorSettings::method`] (DOPRI5 or
//! DOP853, Hairer, Nørsett & Wanner, *Solving ODEs I*, §II.4–6), and the loop's AVX2 build,
//! chosen at run time, which gives the portable build's results to the bit.

use super::dense::DenseStep;
use super::driver;
use super::explicit::ExplicitRk;
pub use super::settings::{IntegratorError, IntegratorSettings, IntegratorStats, Method};
use super::system::OdeSystem;
use std::ops::Range;

/// The embedded explicit Runge–Kutta integrator, with caller-reusable buffers.
pub struct Integrator {
    /// Tolerance, method and step limits of every integration.
    pub settings: IntegratorSettings,
    stepper: ExplicitRk,
}

impl Integrator {
    /// The integrator of `settings.method`.
    pub fn new(settings: IntegratorSettings) -> Self {
        Integrator {
            settings,
            stepper: ExplicitRk::new(settings.method.tableau()),
        }
    }

    /// Integrates `z` in place from `t_start` to `t_end` over the initial window `win`, calling
    /// [`super::system::StepObserver::observe`] and `observe` after every accepted step (before
    /// the window moves; see [`super::driver`]). On a CPU with AVX2 this runs the loop's AVX2
    /// build, which gives the same bits.
    pub fn integrate<S: OdeSystem, F: FnMut(&DenseStep)>(
        &mut self,
        sys: &mut S,
        t_start: f64,
        t_end: f64,
        z: &mut [f64],
        win: Range<usize>,
        observe: F,
    ) -> Result<IntegratorStats, IntegratorError> {
        self.stepper.set_tableau(self.settings.method.tableau());
        let (stepper, settings) = (&mut self.stepper, self.settings);
        #[cfg(target_arch = "x86_64")]
        if avx2() {
            // SAFETY: the CPU has AVX2 (detected above).
            return unsafe {
                integrate_avx2(stepper, settings, sys, (t_start, t_end), z, win, observe)
            };
        }
        driver::integrate(stepper, settings, sys, (t_start, t_end), z, win, observe)
    }
}

/// [`driver::integrate`] with the explicit stepper compiled with AVX2 (wider vectors for the
/// stage combinations, the error norm and the dense output, and the system's right-hand side
/// where it is inlined). No FMA: the same operations in the same order, so the same results to
/// the bit as the portable build.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn integrate_avx2<S: OdeSystem, F: FnMut(&DenseStep)>(
    stepper: &mut ExplicitRk,
    settings: IntegratorSettings,
    sys: &mut S,
    span: (f64, f64),
    z: &mut [f64],
    win: Range<usize>,
    observe: F,
) -> Result<IntegratorStats, IntegratorError> {
    driver::integrate(stepper, settings, sys, span, z, win, observe)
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
    use crate::ode::system::{ActiveWindow, ErrorScales, Rhs, StateJumps, StepObserver};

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

    /// Three masses on springs, the first displaced: the window starts at the first block and
    /// a step is vetoed when the last integrated block moves (the window then widens); a
    /// velocity jump at t = 1.
    struct Ladder {
        scales: [f64; 2],
        jumped: bool,
    }
    impl Rhs for Ladder {
        fn block_len(&self) -> usize {
            2
        }
        fn n_blocks(&self) -> usize {
            3
        }
        fn rhs(&mut self, _t: f64, z: &[f64], w: Range<usize>, dz: &mut [f64]) -> bool {
            let x = |b: usize| if b < 3 { z[2 * b] } else { 0.0 };
            for b in w.clone() {
                let left = if b == 0 { 0.0 } else { x(b - 1) };
                dz[2 * b] = z[2 * b + 1];
                dz[2 * b + 1] = left + x(b + 1) - 2.0 * x(b) - 0.1 * x(b).powi(3);
            }
            w.end == 3 || z[2 * (w.end - 1)].abs() < 1e-3
        }
    }
    impl ErrorScales for Ladder {
        fn error_scales(&self) -> &[f64] {
            &self.scales
        }
    }
    impl StepObserver for Ladder {}
    impl StateJumps for Ladder {
        fn apply_jumps(&mut self, t: f64, z: &mut [f64]) -> bool {
            if t < 1.0 || self.jumped {
                return false;
            }
            self.jumped = true;
            z[1] += 0.1;
            true
        }
    }
    impl ActiveWindow for Ladder {
        fn widen_window(&mut self, _t: f64, _z: &mut [f64], w: Range<usize>) -> Range<usize> {
            w.start..(w.end + 1).min(3)
        }
    }

    /// The AVX2 build of the step loop (chosen at run time) gives the portable build's bits:
    /// the state, every dense-output sample and the counters, for both pairs, with and without
    /// a component outside the error test, through window widening and a state jump.
    #[test]
    fn avx2_build_matches_portable_build_to_the_bit() {
        for method in [Method::Dopri5, Method::Dop853] {
            for scales in [[1.0, 1.0], [1.0, f64::INFINITY]] {
                let run = |portable: bool| {
                    PORTABLE_ONLY.set(portable);
                    let mut sys = Ladder {
                        scales,
                        jumped: false,
                    };
                    let settings = IntegratorSettings {
                        method,
                        rtol: 1e-9,
                        ..Default::default()
                    };
                    let mut z = vec![0.5, 0.0, 0.0, 0.0, 0.0, 0.0];
                    let mut samples = Vec::new();
                    let st = Integrator::new(settings)
                        .integrate(&mut sys, 0.0, 3.0, &mut z, 0..1, |step| {
                            for i in 0..2 * step.window.end {
                                samples.push(step.eval(i, step.t + 0.3 * step.h).to_bits());
                            }
                        })
                        .unwrap();
                    PORTABLE_ONLY.set(false);
                    samples.extend(z.iter().map(|x| x.to_bits()));
                    (st, samples)
                };
                let ((fast_st, fast), (portable_st, portable)) = (run(false), run(true));
                assert!(
                    fast_st.vetoed > 0 && fast_st.window_changes > 0,
                    "{fast_st:?}"
                );
                assert_eq!(fast_st, portable_st, "{method:?} {scales:?}");
                assert!(fast == portable, "{method:?} {scales:?}: outputs differ");
            }
        }
    }
}

//! The piezo sensor's first-order high-pass (docs/model.md, §8 "Beyond the paper"): a piezo with its
//! amplifier's input resistance reads `y` with `τ y′ + y = τ F′`, `y = 0` before the pulse,
//! τ = RC. For a force linear between samples `t_{i−1}`, `t_i` (Δt = t_i − t_{i−1}) the
//! recursion
//!
//! ```text
//! y_i = a y_{i−1} + (τ/Δt)(1 − a)(F_i − F_{i−1}),   a = exp(−Δt/τ)
//! ```
//!
//! is exact. The filter is linear, so every parameter sensitivity ∂F/∂θ is filtered the same
//! way; `∂y/∂τ` follows by differentiating the recursion. Filters work in place on
//! caller-owned slices (one column at a time).

/// One sample step of the recursion: `(a, b, ∂a/∂τ, ∂b/∂τ)` with `y_i = a y_{i−1} + b ΔF`.
#[inline]
fn coefficients(dt: f64, tau: f64) -> (f64, f64, f64, f64) {
    let x = dt / tau;
    let a = (-x).exp();
    // (τ/Δt)(1 − a) = (1 − e^{−x})/x, computed without cancellation for small x.
    let b = if x > 1e-8 {
        -(-x).exp_m1() / x
    } else {
        1.0 - 0.5 * x
    };
    let da = a * dt / (tau * tau);
    // ∂b/∂τ = (1 − a)/Δt − a/τ = (b − a)/τ.
    let db = (b - a) / tau;
    (a, b, da, db)
}

/// Filters `f` (sampled at `times_us`, strictly increasing) in place with time constant
/// `tau_us` > 0. The sensor starts at rest: `y_0 = f_0` (exact when the force is 0 at the first
/// sample, as it is before the pulse arrives).
pub fn filter_in_place(times_us: &[f64], tau_us: f64, f: &mut [f64]) {
    debug_assert_eq!(times_us.len(), f.len());
    let Some(&first) = f.first() else { return };
    let (mut prev_f, mut y) = (first, first);
    for i in 1..f.len() {
        let (a, b, _, _) = coefficients(times_us[i] - times_us[i - 1], tau_us);
        let fi = f[i];
        y = a * y + b * (fi - prev_f);
        prev_f = fi;
        f[i] = y;
    }
}

/// Filters `f` in place as [`filter_in_place`] and writes `∂y/∂τ` (per µs) into `dtau`.
pub fn filter_with_tau_derivative(times_us: &[f64], tau_us: f64, f: &mut [f64], dtau: &mut [f64]) {
    debug_assert_eq!(times_us.len(), f.len());
    debug_assert_eq!(dtau.len(), f.len());
    let Some(&first) = f.first() else { return };
    let (mut prev_f, mut y, mut dy) = (first, first, 0.0);
    dtau[0] = 0.0;
    for i in 1..f.len() {
        let (a, b, da, db) = coefficients(times_us[i] - times_us[i - 1], tau_us);
        let fi = f[i];
        let step = fi - prev_f;
        dy = da * y + a * dy + db * step;
        y = a * y + b * step;
        prev_f = fi;
        f[i] = y;
        dtau[i] = dy;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize, dt: f64) -> Vec<f64> {
        (0..n).map(|i| i as f64 * dt).collect()
    }

    /// A ramp F = t is piecewise linear: the recursion reproduces y = τ(1 − e^{−t/τ}) to
    /// rounding, on an uneven grid too.
    #[test]
    fn exact_for_piecewise_linear_force() {
        let tau = 37.0;
        let t: Vec<f64> = (0..400).map(|i| (i as f64).powf(1.3) * 0.2).collect();
        let mut y = t.clone();
        filter_in_place(&t, tau, &mut y);
        for (ti, yi) in t.iter().zip(&y) {
            let exact = tau * (1.0 - (-ti / tau).exp());
            assert!((yi - exact).abs() <= 1e-12 * tau, "{ti}: {yi} vs {exact}");
        }
    }

    /// A smooth pulse: the piecewise-linear recursion converges at second order in Δt to the
    /// exact convolution y(t) = F(t) − (1/τ) ∫ e^{−(t−s)/τ} F(s) ds.
    #[test]
    fn second_order_for_smooth_force() {
        let tau = 50.0;
        let force = |t: f64| (-(t - 30.0).powi(2) / 40.0).exp();
        // Reference: the exact response at t = 60 by fine quadrature (Simpson).
        let t_end = 60.0;
        let n = 200_000;
        let h = t_end / n as f64;
        let integral: f64 = (0..=n)
            .map(|i| {
                let s = i as f64 * h;
                let w = if i == 0 || i == n {
                    1.0
                } else if i % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                w * (-(t_end - s) / tau).exp() * force(s)
            })
            .sum::<f64>()
            * h
            / 3.0;
        let exact = force(t_end) - integral / tau;
        let err = |dt: f64| {
            let t = grid((t_end / dt).round() as usize + 1, dt);
            let mut y: Vec<f64> = t.iter().map(|&s| force(s)).collect();
            filter_in_place(&t, tau, &mut y);
            (y[y.len() - 1] - exact).abs()
        };
        let (e1, e2) = (err(0.5), err(0.25));
        let order = (e1 / e2).log2();
        assert!((order - 2.0).abs() < 0.2, "order {order} ({e1:e}, {e2:e})");
    }

    /// ∂y/∂τ against central finite differences.
    #[test]
    fn tau_derivative_matches_finite_differences() {
        let t = grid(3000, 0.2);
        let force: Vec<f64> = t
            .iter()
            .map(|&s| 40.0 * (-(s - 100.0).powi(2) / 30.0).exp())
            .collect();
        let tau = 1000.0;
        let mut y = force.clone();
        let mut d = vec![0.0; t.len()];
        filter_with_tau_derivative(&t, tau, &mut y, &mut d);
        let h = 1e-3 * tau;
        let run = |tau: f64| {
            let mut y = force.clone();
            filter_in_place(&t, tau, &mut y);
            y
        };
        let (p, m) = (run(tau + h), run(tau - h));
        let scale = d.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        for i in 0..t.len() {
            let fd = (p[i] - m[i]) / (2.0 * h);
            assert!((fd - d[i]).abs() <= 1e-6 * scale, "{i}: {fd} vs {}", d[i]);
        }
        // The filtered series is the same with or without the derivative.
        let plain = run(tau);
        assert!(plain.iter().zip(&y).all(|(a, b)| a == b));
    }

    /// A long RC leaves the pulse nearly intact and a negative tail of about −(area)/τ.
    #[test]
    fn long_time_constant_leaves_negative_tail() {
        let t = grid(5000, 0.2);
        let mut y: Vec<f64> = t
            .iter()
            .map(|&s| 40.0 * (-(s - 100.0).powi(2) / 30.0).exp())
            .collect();
        let area: f64 = y.iter().sum::<f64>() * 0.2;
        let peak_in = 40.0;
        filter_in_place(&t, 1000.0, &mut y);
        let peak = y.iter().cloned().fold(f64::MIN, f64::max);
        assert!(peak < peak_in && peak > 0.98 * peak_in, "{peak}");
        let tail = y[1000]; // t = 200 µs, after the pulse
        let expect = -area / 1000.0 * (-(200.0 - 100.0) / 1000.0f64).exp();
        assert!(
            (tail - expect).abs() < 0.02 * expect.abs(),
            "{tail} vs {expect}"
        );
    }
}

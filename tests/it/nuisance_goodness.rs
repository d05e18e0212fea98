//! The goodness-of-fit verdict: a recording made by the fitted model explains itself; one
//! simulated without the wall, or with another dissipation law (the `contact` law of
//! docs/model.md §8, integrated here by an independent fixed-step RK4), fitted with the
//! granfit model, does not.

use crate::fit_support;

use fit_support::lab::{ar1_noise, Lab};
use granfit::estimate::{fit_experiment, FitReport, FitSettings};
use granfit::io::Experiment;
use granfit::LawParam;
use granfit::Params;

fn verdict(e: &Experiment) -> FitReport {
    let r = fit_experiment(e, &FitSettings::default()).expect("fit");
    let g = r.goodness_of_fit.as_ref().unwrap();
    for s in &g.sensors {
        println!(
            "  bead {:>2}: rms {:.4} N, noise {:.4} N, ratio {:.3} (threshold {:.3}), autocorr {:.2}",
            s.bead, s.rms_n, s.noise_n, s.ratio, s.threshold, s.autocorrelation
        );
    }
    println!("  {} (reduced chi2 {:.2})", g.verdict, g.reduced_chi2);
    r
}

/// 70 steel beads, 1.55 m/s, the paper's sensors, 0.5 % white noise.
fn lab() -> Lab {
    Lab {
        v_stated: 1.55,
        noise_frac: 0.005,
        ..Lab::steel()
    }
}

#[test]
fn the_fitted_model_explains_its_own_recording() {
    let (e, _) = lab().recording(21);
    let r = verdict(&e);
    let g = r.goodness_of_fit.unwrap();
    assert!(g.explains, "{}", g.verdict);
    assert_eq!(g.verdict, "the model explains the recording");
    assert!(
        (g.reduced_chi2 - 1.0).abs() < 0.1,
        "reduced chi2 {}",
        g.reduced_chi2
    );
}

#[test]
fn a_chain_without_its_wall_is_not_explained() {
    // A sensor near the end: within its window the pulse meets the wall (or, without one, the
    // free end) and comes back.
    let l = Lab {
        wall: false,
        sensors: Some(vec![9, 24, 40, 56, 66]),
        ..lab()
    };
    let (e, _) = l.recording(22);
    assert!(e.chain.wall, "the manifest states a wall");
    let r = verdict(&e);
    let g = r.goodness_of_fit.unwrap();
    assert!(!g.explains, "{}", g.verdict);
    assert!(g
        .verdict
        .starts_with("the model does not explain sensor(s)"));
}

/// The `contact` law: `a_n = A (δ_n^{3/2} − δ_{n+1}^{3/2}) − γ [s(δ̇_n) − s(δ̇_{n+1})]`,
/// `s(x) = sgn(x)|x|^α`, δ̇ = 0 for an open contact; wall after bead N with the beads' A. Units
/// g, mm, ms. Returns the sensor forces `m A (δ_n^{3/2} + δ_{n+1}^{3/2})/2` at `times_us`.
fn contact_law_chain(
    n: usize,
    a: f64,
    mass_g: f64,
    v_imp: f64,
    p: Params,
    sensors: &[usize],
    times_us: &[f64],
) -> Vec<Vec<f64>> {
    let nb = n + 1; // beads 0..=n
    let s = |x: f64| x.signum() * x.abs().powf(p.value(LawParam::Alpha));
    let accel = |y: &[f64], v: &[f64], out: &mut [f64]| {
        // Contacts 1..=n+1 (n+1: the wall): compression and rate.
        let contact = |c: usize| -> (f64, f64) {
            let (d, dd) = if c <= n {
                (y[c - 1] - y[c], v[c - 1] - v[c])
            } else {
                (y[n], v[n])
            };
            if d > 0.0 {
                (d, dd)
            } else {
                (0.0, 0.0)
            }
        };
        let mut left: (f64, f64) = (0.0, 0.0);
        for (i, o) in out.iter_mut().enumerate().take(nb) {
            let right = contact(i + 1);
            *o = a * (left.0.powf(1.5) - right.0.powf(1.5))
                - p.value(LawParam::Gamma) * (s(left.1) - s(right.1));
            left = right;
        }
    };
    let mut y = vec![0.0; nb];
    let mut v = vec![0.0; nb];
    v[0] = v_imp;
    let h = 1e-5; // ms = 0.01 µs
    let sensor_force = |y: &[f64]| -> Vec<f64> {
        sensors
            .iter()
            .map(|&b| {
                let d1 = (y[b - 1] - y[b]).max(0.0);
                let d2 = if b < n {
                    (y[b] - y[b + 1]).max(0.0)
                } else {
                    y[n].max(0.0)
                };
                mass_g * a * (d1.powf(1.5) + d2.powf(1.5)) / 2.0
            })
            .collect()
    };
    let mut out = vec![Vec::with_capacity(times_us.len()); sensors.len()];
    let mut t = 0.0;
    let (mut k1y, mut k1v) = (vec![0.0; nb], vec![0.0; nb]);
    let (mut k2v, mut k3v, mut k4v) = (vec![0.0; nb], vec![0.0; nb], vec![0.0; nb]);
    let mut tmp_y = vec![0.0; nb];
    let mut tmp_v = vec![0.0; nb];
    for &tu in times_us {
        let target = tu * 1e-3;
        while t + 0.5 * h <= target {
            k1y.copy_from_slice(&v);
            accel(&y, &v, &mut k1v);
            for i in 0..nb {
                tmp_y[i] = y[i] + 0.5 * h * k1y[i];
                tmp_v[i] = v[i] + 0.5 * h * k1v[i];
            }
            let k2y = tmp_v.clone();
            accel(&tmp_y, &tmp_v, &mut k2v);
            for i in 0..nb {
                tmp_y[i] = y[i] + 0.5 * h * k2y[i];
                tmp_v[i] = v[i] + 0.5 * h * k2v[i];
            }
            let k3y = tmp_v.clone();
            accel(&tmp_y, &tmp_v, &mut k3v);
            for i in 0..nb {
                tmp_y[i] = y[i] + h * k3y[i];
                tmp_v[i] = v[i] + h * k3v[i];
            }
            let k4y = tmp_v.clone();
            accel(&tmp_y, &tmp_v, &mut k4v);
            for i in 0..nb {
                y[i] += h / 6.0 * (k1y[i] + 2.0 * k2y[i] + 2.0 * k3y[i] + k4y[i]);
                v[i] += h / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i]);
            }
            t += h;
        }
        for (o, f) in out.iter_mut().zip(sensor_force(&y)) {
            o.push(f);
        }
    }
    out
}

#[test]
fn another_dissipation_law_is_not_explained() {
    let l = lab();
    let (mut e, truth) = l.clean();
    let (m, r) = (&e.chain.material, e.chain.radius_mm);
    let mass = m.mass_at_radius_g(r);
    let a = granfit::chain::material::hertz_stiffness(m, r, m, r) / mass;
    let tr = e.traces.as_mut().unwrap();
    tr.forces = contact_law_chain(
        e.chain.beads,
        a,
        mass,
        l.v_true(),
        Params::new(1.5, -9.0),
        &tr.beads,
        &tr.time_us,
    );
    let e = ar1_noise(&e, l.noise_frac * truth.clean_peak_n, 0.0, 23);
    let r = verdict(&e);
    let g = r.goodness_of_fit.unwrap();
    assert!(!g.explains, "{}", g.verdict);
}

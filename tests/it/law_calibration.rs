//! Recovery and calibration of every dissipation law's parameters: over 200 white-noise
//! replicates (σ = 1 % of the largest clean peak) of one synthetic steel experiment per law, the
//! mean estimate is within 3 standard errors of the mean of the truth, and the truth lies within ±1
//! reported sd in 60–76 % and ±2 sd in 90–98 % of the fits (`fit_support::assert_coverage`),
//! for each parameter of `contact`, `dashpot` and `kuwabara-kono` (the paper's law has its own
//! calibration tests, tests/fit_calibration.rs).

use crate::fit_support;

use fit_support::{add_noise, assert_coverage, synth};
use granfit::chain::law::{Law, Params};
use granfit::chain::material::Material;
use granfit::estimate::{fit_experiment, FitSettings, FitStatus};
use rayon::prelude::*;

const REPLICATES: u64 = 200;

fn calibrate(law: Law, theta: &[f64], seed0: u64) {
    let truth = Params::of_law(law, theta).unwrap();
    let (clean, t) = synth(law.name(), Material::steel(), 1.40, truth, 0.0, 1);
    let sigma = 0.01 * t.clean_peak_n;
    let settings = FitSettings::of_law(law);
    let fits: Vec<Vec<(f64, f64)>> = (0..REPLICATES)
        .into_par_iter()
        .map(|r| {
            let e = add_noise(&clean, sigma, 0.0, seed0 + r);
            let f = fit_experiment(&e, &settings).expect("fit");
            assert_eq!(f.status, FitStatus::Converged, "{law} replicate {r}");
            f.law_estimates
                .iter()
                .map(|(_, e)| (e.value, e.std.expect("an sd")))
                .collect()
        })
        .collect();
    for (q, (name, true_value)) in law.param_names().iter().zip(theta).enumerate() {
        let n = fits.len() as f64;
        let z: Vec<f64> = fits
            .iter()
            .map(|f| (f[q].0 - true_value) / f[q].1)
            .collect();
        let within = |k: f64| z.iter().filter(|v| v.abs() <= k).count() as f64 / n;
        let mean = fits.iter().map(|f| f[q].0).sum::<f64>() / n;
        let mean_sd = fits.iter().map(|f| f[q].1).sum::<f64>() / n;
        println!(
            "{law} {name}: truth {true_value}, mean {mean:.6}, mean sd {mean_sd:.2e}, within 1 sd {:.1} %, 2 sd {:.1} %",
            100.0 * within(1.0),
            100.0 * within(2.0)
        );
        // Recovery: the mean of the estimates is unbiased to 3 standard errors of a mean.
        assert!(
            (mean - true_value).abs() <= 3.0 * mean_sd / n.sqrt(),
            "{law} {name}: mean {mean} vs truth {true_value} (sd {mean_sd})"
        );
        assert_coverage(&format!("{law} {name}"), within(1.0), within(2.0));
    }
}

#[test]
fn contact_law_is_calibrated() {
    calibrate(Law::Contact, &[1.5, -9.0], 40_000);
}

#[test]
fn dashpot_is_calibrated() {
    calibrate(Law::Dashpot, &[-5.5], 50_000);
}

#[test]
fn kuwabara_kono_is_calibrated() {
    calibrate(Law::KuwabaraKono, &[0.18], 60_000);
}

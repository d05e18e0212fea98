//! Calibration of the standard errors: over 200 noise replicates of one synthetic experiment
//! the truth lies within ±1 sd in 60–76 % of them and within ±2 sd in 90–98 % (white noise); and
//! with strongly correlated errors (AR(1), ρ = 0.9 per 0.2 µs sample) the HAC errors stay
//! honest while the white-noise ones are overconfident. With a trigger offset and baselines in
//! the recording, fitted (`fit_trigger`, pre-pulse baselines): the same bands for α, γ and t₀
//! (200 replicates, measured 66/95 %, 66/94 %, 67/95 %).

use crate::fit_support;

use fit_support::{add_noise, recording, synth};
use granfit::chain::material::Material;
use granfit::estimate::inference::uncertainty::{CovarianceMethod, UncertaintySettings};
use granfit::estimate::ParameterSettings;
use granfit::estimate::{fit_experiment, FitReport, FitSettings, FitStatus};
use granfit::LawParam;
use granfit::Params;
use rayon::prelude::*;

const REPLICATES: u64 = 200;
const TRUTH: Params = Params::new(1.81, -5.58);

/// Fits `REPLICATES` noise replicates (noise σ = 1 % of the largest clean peak, lag-1
/// correlation `rho`).
fn replicate_fits(rho: f64, seed0: u64, settings: &FitSettings) -> Vec<FitReport> {
    let (clean, truth) = synth("calib", Material::steel(), 1.40, TRUTH, 0.0, 1);
    let sigma = 0.01 * truth.clean_peak_n;
    (0..REPLICATES)
        .into_par_iter()
        .map(|r| {
            let e = add_noise(&clean, sigma, rho, seed0 + r);
            let f = fit_experiment(&e, settings).expect("fit");
            assert_eq!(f.status, FitStatus::Converged);
            f
        })
        .collect()
}

/// Fractions of fits with the truth within ±1 and ±2 of (α, γ)'s standard errors, computed
/// from `std` (the reported ones, or the white-noise ones).
fn coverage(fits: &[FitReport], std: impl Fn(&FitReport) -> [f64; 2]) -> [[f64; 2]; 2] {
    let mut c = [[0.0; 2]; 2];
    for f in fits {
        let s = std(f);
        let z = [
            (f.alpha().value - TRUTH.value(LawParam::Alpha)) / s[0],
            (f.gamma().value - TRUTH.value(LawParam::Gamma)) / s[1],
        ];
        for p in 0..2 {
            for (k, lim) in [1.0, 2.0].iter().enumerate() {
                if z[p].abs() <= *lim {
                    c[p][k] += 1.0 / fits.len() as f64;
                }
            }
        }
    }
    c
}

fn reported(f: &FitReport) -> [f64; 2] {
    [f.alpha().std.unwrap(), f.gamma().std.unwrap()]
}

fn white(f: &FitReport) -> [f64; 2] {
    f.uncertainty.as_ref().unwrap().white_std
}

#[test]
fn standard_errors_are_calibrated_for_white_noise() {
    let fits = replicate_fits(0.0, 10_000, &FitSettings::default());
    let c = coverage(&fits, reported);
    let mean_sd = |k: usize| fits.iter().map(|f| reported(f)[k]).sum::<f64>() / fits.len() as f64;
    let spread = |k: usize| {
        let v: Vec<f64> = fits
            .iter()
            .map(|f| {
                if k == 0 {
                    f.alpha().value
                } else {
                    f.gamma().value
                }
            })
            .collect();
        let m = v.iter().sum::<f64>() / v.len() as f64;
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() as f64 - 1.0)).sqrt()
    };
    println!(
        "white noise, {REPLICATES} replicates: alpha within 1 sd {:.1} %, 2 sd {:.1} %; gamma {:.1} %, {:.1} %",
        100.0 * c[0][0],
        100.0 * c[0][1],
        100.0 * c[1][0],
        100.0 * c[1][1]
    );
    println!(
        "  mean reported sd: alpha {:.5}, gamma {:.5}; sd of the estimates: alpha {:.5}, gamma {:.5}",
        mean_sd(0),
        mean_sd(1),
        spread(0),
        spread(1)
    );
    for (p, name) in ["alpha", "gamma"].iter().enumerate() {
        fit_support::assert_coverage(name, c[p][0], c[p][1]);
    }
    // The HAC estimate reduces to the white-noise one for white noise.
    let infl: f64 = fits
        .iter()
        .map(|f| f.uncertainty.as_ref().unwrap().inflation[0])
        .sum::<f64>()
        / fits.len() as f64;
    assert!(
        (infl - 1.0).abs() < 0.05,
        "mean HAC inflation {infl} for white noise"
    );
}

#[test]
fn hac_errors_are_not_overconfident_for_correlated_errors() {
    let fits = replicate_fits(0.9, 20_000, &FitSettings::default());
    let hac = coverage(&fits, reported);
    let naive = coverage(&fits, white);
    let infl: f64 = fits
        .iter()
        .map(|f| f.uncertainty.as_ref().unwrap().inflation[0])
        .sum::<f64>()
        / fits.len() as f64;
    println!(
        "AR(1) rho 0.9: HAC within 1 sd {:.1} % / {:.1} %, 2 sd {:.1} % / {:.1} % (alpha / gamma); \
         white-noise errors: 2 sd {:.1} % / {:.1} %; mean inflation {infl:.2}",
        100.0 * hac[0][0],
        100.0 * hac[1][0],
        100.0 * hac[0][1],
        100.0 * hac[1][1],
        100.0 * naive[0][1],
        100.0 * naive[1][1]
    );
    for p in 0..2 {
        assert!(hac[p][1] >= 0.88, "HAC: {:.3} within 2 sd", hac[p][1]);
        assert!(hac[p][0] >= 0.55, "HAC: {:.3} within 1 sd", hac[p][0]);
        // The white-noise errors would be overconfident by a large factor.
        assert!(
            naive[p][1] < 0.75,
            "white-noise errors: {:.3} within 2 sd",
            naive[p][1]
        );
    }
    assert!(infl > 2.5, "mean inflation {infl}");
    // Asking for the white-noise covariance gives exactly those.
    let s = FitSettings {
        uncertainty: UncertaintySettings {
            method: CovarianceMethod::White,
            ..Default::default()
        },
        ..Default::default()
    };
    let (clean, truth) = synth("calib", Material::steel(), 1.40, TRUTH, 0.0, 1);
    let e = add_noise(&clean, 0.01 * truth.clean_peak_n, 0.9, 20_000);
    let w = fit_experiment(&e, &s).unwrap();
    assert!((w.alpha().std.unwrap() / white(&fits[0])[0] - 1.0).abs() < 1e-6);
}

#[test]
fn standard_errors_are_calibrated_with_a_fitted_trigger_offset_and_baselines() {
    // The same bands as for white noise: about ±2.4 binomial sd around 68 % and 95 %.
    const N: u64 = REPLICATES;
    const OFFSET_US: f64 = 0.5;
    let (clean, truth) = recording(
        "calib-trigger",
        Material::steel(),
        1.40,
        TRUTH,
        0.0,
        OFFSET_US,
        1.0,
        0.5,
        3,
    );
    let sigma = 0.01 * truth.clean_peak_n;
    let settings = FitSettings {
        parameters: ParameterSettings {
            fit_trigger: true,
            ..Default::default()
        },
        ..Default::default()
    };
    let fits: Vec<FitReport> = (0..N)
        .into_par_iter()
        .map(|r| {
            let e = add_noise(&clean, sigma, 0.0, 30_000 + r);
            let f = fit_experiment(&e, &settings).expect("fit");
            assert_eq!(f.status, FitStatus::Converged);
            f
        })
        .collect();
    let mut c = [[0.0; 2]; 3];
    let mut mean_sd = [0.0; 3];
    for f in &fits {
        let t = f.trigger_offset().unwrap();
        let z = [
            (f.alpha().value - TRUTH.value(LawParam::Alpha)) / f.alpha().std.unwrap(),
            (f.gamma().value - TRUTH.value(LawParam::Gamma)) / f.gamma().std.unwrap(),
            (t.value - OFFSET_US) / t.std.unwrap(),
        ];
        for p in 0..3 {
            for (k, lim) in [1.0, 2.0].iter().enumerate() {
                if z[p].abs() <= *lim {
                    c[p][k] += 1.0 / N as f64;
                }
            }
        }
        mean_sd[0] += f.alpha().std.unwrap() / N as f64;
        mean_sd[1] += f.gamma().std.unwrap() / N as f64;
        mean_sd[2] += t.std.unwrap() / N as f64;
    }
    let spread = |g: &dyn Fn(&FitReport) -> f64| {
        let v: Vec<f64> = fits.iter().map(g).collect();
        let m = v.iter().sum::<f64>() / v.len() as f64;
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() as f64 - 1.0)).sqrt()
    };
    let spreads = [
        spread(&|f| f.alpha().value),
        spread(&|f| f.gamma().value),
        spread(&|f| f.trigger_offset().unwrap().value),
    ];
    println!(
        "trigger offset {OFFSET_US} µs and baselines fitted, {N} replicates: within 1 sd / 2 sd: \
         alpha {:.0} / {:.0} %, gamma {:.0} / {:.0} %, t0 {:.0} / {:.0} %",
        100.0 * c[0][0],
        100.0 * c[0][1],
        100.0 * c[1][0],
        100.0 * c[1][1],
        100.0 * c[2][0],
        100.0 * c[2][1]
    );
    println!(
        "  mean reported sd: alpha {:.5}, gamma {:.5}, t0 {:.5} µs; sd of the estimates: {:.5}, {:.5}, {:.5} µs",
        mean_sd[0],
        mean_sd[1],
        mean_sd[2],
        spreads[0],
        spreads[1],
        spreads[2]
    );
    for (p, name) in ["alpha", "gamma", "t0"].iter().enumerate() {
        fit_support::assert_coverage(name, c[p][0], c[p][1]);
        // The reported sd is the spread of the estimates (within the ±10 % a sample sd of 200
        // replicates has, at 2 sd).
        let ratio = mean_sd[p] / spreads[p];
        assert!(
            (0.8..=1.25).contains(&ratio),
            "{name}: mean reported sd / spread = {ratio:.3}"
        );
    }
}

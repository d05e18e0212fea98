//! Calibration of the standard errors on lab-like recordings (`tests/fit_support/lab.rs`), 600
//! replicates: each with its own impact velocity off by N(0, 2 %) while the manifest states the
//! nominal one with a 2 % sd, its own gains N(1, 3 %) with `gain_sd = 0.03` stated, baselines,
//! a 0.4 µs trigger offset (fitted) and AR(1) noise (ρ = 0.8, 1 % of the largest peak). The
//! truth must lie within ±1 sd in 60–76 % and within ±2 sd in 90–98 % of the fits, for α and
//! for γ: the bands, about 4 (±1 sd) and 5 (±2 sd) binomial sd of 600 replicates from the
//! nominal 68.3 % and 95.4 %. (With 200 replicates the bands are only ≈ 2 binomial sd wide, and
//! one seed set in 10–20 fails them even with exact standard errors; on seeds 50000..50200 the
//! spread of the estimates was 1.12× the reported sd while the same fits' linearisation matched
//! to correlation 0.999 and the reported sd the exact sandwich of the true noise to 0.5 %, and
//! the same influences on fresh noise gave 1.00–1.02: the seeds' luck, not the method.)

use crate::fit_support;

use fit_support::lab::Lab;
use granfit::estimate::ParameterSettings;
use granfit::estimate::{fit_experiment, FitReport, FitSettings, FitStatus};
use granfit::LawParam;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;

const REPLICATES: u64 = 600;

#[test]
fn standard_errors_are_calibrated_with_velocity_gains_trigger_baselines_and_ar1_noise() {
    let settings = FitSettings {
        parameters: ParameterSettings {
            fit_trigger: true,
            ..Default::default()
        },
        ..Default::default()
    };
    let labs: Vec<Lab> = (0..REPLICATES)
        .map(|r| {
            let mut rng = rand::rngs::StdRng::seed_from_u64(90_000 + r);
            let verr = Normal::new(0.0, 0.02).unwrap().sample(&mut rng);

            Lab {
                velocity_error: verr,
                velocity_sd_rel: Some(0.02),
                gain_sd: 0.03,
                gain_sd_stated: Some(0.03),
                trigger_us: 0.4,
                baseline_sigmas: (2.0, 1.0),
                rho: 0.8,
                seed: 1000 + r,
                ..Lab::steel()
            }
        })
        .collect();
    let fits: Vec<(f64, FitReport)> = labs
        .par_iter()
        .enumerate()
        .map(|(r, lab)| {
            let (e, _) = lab.recording(50_000 + r as u64);
            let f = fit_experiment(&e, &settings).expect("fit");
            assert_eq!(f.status, FitStatus::Converged);
            (lab.v_true(), f)
        })
        .collect();
    let truth = Lab::steel().params;
    let mut c = [[0.0; 2]; 3];
    let n = fits.len() as f64;
    for (v, f) in &fits {
        let vel = &f.nuisances[0].velocity_m_s;
        let z = [
            (f.alpha().value - truth.value(LawParam::Alpha)) / f.alpha().std.unwrap(),
            (f.gamma().value - truth.value(LawParam::Gamma)) / f.gamma().std.unwrap(),
            (vel.value - v) / vel.std.unwrap(),
        ];
        for p in 0..3 {
            for (k, lim) in [1.0, 2.0].iter().enumerate() {
                if z[p].abs() <= *lim {
                    c[p][k] += 1.0 / n;
                }
            }
        }
    }
    let spread = |g: &dyn Fn(&FitReport) -> f64| {
        let v: Vec<f64> = fits.iter().map(|(_, f)| g(f)).collect();
        let m = v.iter().sum::<f64>() / n;
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    };
    let mean = |g: &dyn Fn(&FitReport) -> f64| fits.iter().map(|(_, f)| g(f)).sum::<f64>() / n;
    println!(
        "  alpha: mean sd {:.5}, spread {:.5}, mean bias {:+.5}; gamma: mean sd {:.5}, spread {:.5}, mean bias {:+.5}",
        mean(&|f| f.alpha().std.unwrap()),
        spread(&|f| f.alpha().value),
        mean(&|f| f.alpha().value) - truth.value(LawParam::Alpha),
        mean(&|f| f.gamma().std.unwrap()),
        spread(&|f| f.gamma().value),
        mean(&|f| f.gamma().value) - truth.value(LawParam::Gamma)
    );
    let ms = fits.iter().map(|(_, f)| f.seconds).sum::<f64>() / n * 1e3;
    println!(
        "{REPLICATES} lab replicates: within 1 sd / 2 sd: alpha {:.1} / {:.1} %, gamma {:.1} / {:.1} %, \
         velocity {:.1} / {:.1} %; mean fit {ms:.0} ms",
        100.0 * c[0][0],
        100.0 * c[0][1],
        100.0 * c[1][0],
        100.0 * c[1][1],
        100.0 * c[2][0],
        100.0 * c[2][1]
    );
    for (p, name) in ["alpha", "gamma"].iter().enumerate() {
        fit_support::assert_coverage(name, c[p][0], c[p][1]);
    }
}

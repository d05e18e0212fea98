//! `granfit compare`: recordings synthesised with each dissipation law are attributed to that
//! law by BIC, and the criteria and weights are consistent (the model document,
//! `docs/model.md`, "Comparing laws").

use crate::fit_support;

use fit_support::synth;
use granfit::chain::law::{Law, Params};
use granfit::chain::material::Material;
use granfit::estimate::studies::compare::{compare, compare_experiment, CompareSettings};

/// The truths: the model document's reference parameters of each law (steel, 1.55 m/s).
fn truth(law: Law) -> Params {
    match law {
        Law::Laplacian => Params::new(1.74, -4.9),
        Law::Contact => Params::of_law(Law::Contact, &[1.5, -9.0]).unwrap(),
        Law::Dashpot => Params::of_law(Law::Dashpot, &[-5.5]).unwrap(),
        Law::KuwabaraKono => Params::of_law(Law::KuwabaraKono, &[0.18]).unwrap(),
    }
}

#[test]
fn each_law_is_attributed_to_itself() {
    let settings = CompareSettings::default();
    for law in Law::ALL {
        // Three noise replicates at 1 % of the peak (the bundled data's level).
        for seed in [11, 12, 13] {
            let name = format!("{}-{seed}", law.name());
            let (exp, _) = synth(&name, Material::steel(), 1.55, truth(law), 0.01, seed);
            let c = compare_experiment(&exp, &settings);
            let table: Vec<String> = c
                .laws
                .iter()
                .map(|l| format!("{} ΔBIC {:.1} w {:.3}", l.law, l.delta_bic, l.akaike_weight))
                .collect();
            assert_eq!(c.best, Some(law), "{name}: {table:?}");
            for l in &c.laws {
                assert!(l.fit.is_ok(), "{name}: {} failed", l.law);
                assert!(l.delta_bic >= 0.0 && l.aic.is_finite() && l.bic.is_finite());
            }
            let w: f64 = c.laws.iter().map(|l| l.akaike_weight).sum();
            assert!((w - 1.0).abs() < 1e-12);
            // The true law's fit recovers its parameters within 5 of its sd.
            let fit = c.laws.iter().find(|l| l.law == law).unwrap();
            let r = fit.fit.as_ref().unwrap();
            for ((n, e), t) in r.law_estimates.iter().zip(truth(law).theta()) {
                let sd = e.std.expect("an sd");
                assert!(
                    (e.value - t).abs() <= 5.0 * sd,
                    "{name}: {n} {} ± {sd} vs {t}",
                    e.value
                );
            }
        }
    }
}

#[test]
fn batch_totals_sum_the_experiments() {
    let exps: Vec<_> = [21, 22]
        .iter()
        .map(|&s| {
            synth(
                &format!("k{s}"),
                Material::steel(),
                1.55,
                truth(Law::Laplacian),
                0.01,
                s,
            )
            .0
        })
        .collect();
    let settings = CompareSettings {
        laws: vec![Law::Laplacian, Law::Dashpot],
        ..Default::default()
    };
    let c = compare(&exps, &settings);
    assert_eq!(c.best, Some(Law::Laplacian));
    for t in &c.totals {
        let sum: f64 = c
            .experiments
            .iter()
            .map(|e| e.laws.iter().find(|l| l.law == t.law).unwrap().bic)
            .sum();
        assert!((t.bic - sum).abs() <= 1e-9 * sum.abs());
    }
    assert_eq!(c.totals[0].wins, 2);
    assert!(settings.validate().is_ok());
    let twice = CompareSettings {
        laws: vec![Law::Dashpot, Law::Dashpot],
        ..Default::default()
    };
    assert!(twice.validate().is_err());
}

//! Pooled fits by the block-arrow structure (`docs/model.md` §7, "Pooled fits"): the same
//! estimates, standard errors, covariance and budget as the dense computation, and the pooled
//! estimates of lab-like shots (each with its own velocity, eight gains and trigger offset)
//! recovered within their standard errors.

use crate::fit_support;

use fit_support::lab::{z, Lab};
use granfit::chain::law::Params;
use granfit::estimate::{
    fit_experiments, FitReport, FitSettings, FitStatus, ParameterSettings, SolverSettings,
    StartSettings, Structure,
};
use granfit::io::Experiment;
use granfit::LawParam;

/// Shot `k` of a lab campaign: steel at one of four velocities, each 1–2 % off its stated
/// value (sd 2 % stated), gains 3 % off (`gain_sd = 0.03` stated), a 0.4 µs trigger offset.
fn shot(k: usize) -> Lab {
    let v = [1.77, 1.55, 1.40, 1.04][k % 4];
    Lab {
        v_stated: v,
        velocity_error: [0.012, -0.015, 0.018, -0.01][k % 4],
        velocity_sd_rel: Some(0.02),
        gain_sd: 0.03,
        gain_sd_stated: Some(0.03),
        trigger_us: 0.4,
        seed: 40 + k as u64,
        ..Lab::steel()
    }
}

fn recordings(n: usize, noise_seed: u64) -> (Vec<Lab>, Vec<Experiment>) {
    let labs: Vec<Lab> = (0..n).map(shot).collect();
    let exps = labs
        .iter()
        .enumerate()
        .map(|(k, l)| l.recording(noise_seed + k as u64).0)
        .collect();
    (labs, exps)
}

fn settings(structure: Structure) -> FitSettings {
    FitSettings {
        parameters: ParameterSettings {
            fit_trigger: true,
            ..Default::default()
        },
        start: StartSettings {
            params: Some(Params::new(1.75, -5.2)),
            trigger_us: None,
        },
        solver: SolverSettings {
            structure,
            ..Default::default()
        },
        ..Default::default()
    }
}

/// `|a − b| ≤ tol · scale`.
fn agree(what: &str, a: f64, b: f64, scale: f64, tol: f64) {
    assert!(
        (a - b).abs() <= tol * scale.abs().max(f64::MIN_POSITIVE),
        "{what}: {a} vs {b} (scale {scale})"
    );
}

/// Ten shots with 10 parameters each (102 in all): the block-arrow fit takes the same steps as
/// the dense one and ends at the same estimates with the same standard errors, covariance and
/// budget, to 1e-9 relative (rounding in the Schur complement and in the sums' order is
/// ~1e-13; the optimiser's path amplifies it by the conditioning, and both stop after the same
/// iterations).
#[test]
fn the_block_arrow_fit_is_the_dense_fit() {
    let (_, exps) = recordings(10, 500);
    let e: Vec<&Experiment> = exps.iter().collect();
    let dense = fit_experiments(&e, &settings(Structure::Dense)).expect("dense fit");
    let arrow = fit_experiments(&e, &settings(Structure::Arrow)).expect("arrow fit");
    assert_eq!(dense.parameters.len(), 2 + 10 * 10);
    assert_eq!(dense.status, FitStatus::Converged);
    assert_eq!(arrow.status, dense.status);
    assert_eq!(arrow.iterations, dense.iterations);
    assert_eq!(arrow.simulations, dense.simulations);
    let (ud, ua) = (
        dense.uncertainty.as_ref().unwrap(),
        arrow.uncertainty.as_ref().unwrap(),
    );
    const TOL: f64 = 1e-9;
    let worst = |f: &dyn Fn(usize) -> f64| (0..dense.x.len()).map(f).fold(0.0, f64::max);
    println!(
        "largest relative differences: estimates {:.1e}, sd {:.1e} ({} iterations, {:.2} s dense, \
         {:.2} s arrow)",
        worst(&|i| ((arrow.x[i] - dense.x[i]) / dense.x[i]).abs()),
        worst(&|i| ((ua.full_std[i] - ud.full_std[i]) / ud.full_std[i]).abs()),
        dense.iterations,
        dense.seconds,
        arrow.seconds
    );
    for (i, p) in dense.parameters.iter().enumerate() {
        let sd = ud.full_std[i];
        agree(&p.name, arrow.x[i], dense.x[i], dense.x[i], TOL);
        agree(&format!("sd {}", p.name), ua.full_std[i], sd, sd, TOL);
    }
    let n = ud.full_covariance.len();
    for i in 0..n {
        for j in 0..n {
            let scale = (ud.full_covariance[i][i] * ud.full_covariance[j][j]).sqrt();
            let (a, d) = (ua.full_covariance[i][j], ud.full_covariance[i][j]);
            agree(&format!("covariance ({i}, {j})"), a, d, scale, TOL);
        }
    }
    for k in 0..2 {
        agree(
            "white sd",
            ua.white_std[k],
            ud.white_std[k],
            ud.white_std[k],
            TOL,
        );
    }
    agree(
        "correlation",
        arrow.correlation,
        dense.correlation,
        1.0,
        TOL,
    );
    agree("cost", arrow.cost, dense.cost, dense.cost, TOL);
    let (bd, ba) = (
        dense.budget.as_ref().unwrap(),
        arrow.budget.as_ref().unwrap(),
    );
    for (ld, la) in [(&bd.alpha, &ba.alpha), (&bd.gamma, &ba.gamma)] {
        for (d, a) in [
            (ld.statistical, la.statistical),
            (ld.velocity, la.velocity),
            (ld.gains, la.gains),
            (ld.trigger, la.trigger),
            (ld.total, la.total),
        ] {
            let (d, a) = (d.expect("a budget line"), a.expect("a budget line"));
            // A nuisance's share is √(sd_with² − sd_without²): relative to the total.
            agree("budget", a, d, ld.total.unwrap(), TOL);
        }
    }
    let (hd, _) = dense.normal_equations.as_ref().unwrap();
    let (ha, _) = arrow.normal_equations.as_ref().unwrap();
    agree("JᵀJ", (ha - hd).amax(), 0.0, hd.amax(), TOL);
}

/// Eight shots pooled with every shot's velocity, gains and trigger offset: (α, γ), every
/// velocity and every gain within 3 of their standard errors of the truth (one fixed seed; a
/// 3-sd band holds a correct estimate 99.7 % of the time), and the pooled (α, γ) at least
/// twice as precise as one shot's.
#[test]
fn a_pooled_fit_recovers_every_shot() {
    let (labs, exps) = recordings(8, 900);
    let e: Vec<&Experiment> = exps.iter().collect();
    let r: FitReport = fit_experiments(&e, &settings(Structure::Auto)).expect("pooled fit");
    assert_eq!(r.status, FitStatus::Converged);
    let truth = labs[0].params;
    for q in [LawParam::Alpha, LawParam::Gamma] {
        let est = r.law_estimate(q).unwrap();
        let zq = z(est.value, est.std, truth.value(q));
        println!(
            "{q:?}: {:.5} ± {:.5} (z {zq:+.2})",
            est.value,
            est.std.unwrap()
        );
        assert!(zq.abs() <= 3.0, "{q:?}: z = {zq}");
    }
    for (k, (l, n)) in labs.iter().zip(&r.nuisances).enumerate() {
        let v = &n.velocity_m_s;
        let zv = z(v.value, v.std, l.v_true());
        assert!(zv.abs() <= 3.0, "shot {k} velocity: z = {zv}");
        let (_, t) = l.clean();
        for ((bead, g), s) in n.gains.iter().zip(&t.sensors) {
            let zg = z(g.value, g.std, s.gain);
            assert!(zg.abs() <= 3.0, "shot {k} gain {bead}: z = {zg}");
        }
    }
    let one = fit_experiments(&e[..1], &settings(Structure::Auto)).expect("one shot");
    assert!(r.alpha().std.unwrap() * 2.0 < one.alpha().std.unwrap());
}

/// Coverage of the pooled standard errors over 100 noise replicates of a 4-shot campaign
/// (each shot its own velocity off by N(0, 2 %) with a 2 % sd stated, gains N(1, 3 %) with
/// `gain_sd = 0.03` stated, a fitted 0.4 µs trigger offset; 42 parameters): the truth within
/// ±1 sd in 55–82 % and within ±2 sd in 88–100 % of the fits, for α, for γ and for the 400
/// velocities — about 3 binomial sd of 100 replicates around the nominal 68.3 % and 95.4 %
/// (an sd too small by a third would cover ±2 sd in ~85 %).
#[test]
fn pooled_standard_errors_cover_the_truth() {
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    use rayon::prelude::*;
    const REPLICATES: u64 = 100;
    let truth = Lab::steel().params;
    let z: Vec<([f64; 2], Vec<f64>)> = (0..REPLICATES)
        .into_par_iter()
        .map(|r| {
            let mut rng = rand::rngs::StdRng::seed_from_u64(70_000 + r);
            let labs: Vec<Lab> = (0..4)
                .map(|k| Lab {
                    velocity_error: Normal::new(0.0, 0.02).unwrap().sample(&mut rng),
                    seed: 3000 + 4 * r + k as u64,
                    ..shot(k)
                })
                .collect();
            let exps: Vec<Experiment> = labs
                .iter()
                .enumerate()
                .map(|(k, l)| l.recording(80_000 + 4 * r + k as u64).0)
                .collect();
            let e: Vec<&Experiment> = exps.iter().collect();
            let f = fit_experiments(&e, &settings(Structure::Auto)).expect("pooled fit");
            assert_eq!(f.status, FitStatus::Converged);
            let zt = [LawParam::Alpha, LawParam::Gamma].map(|q| {
                let est = f.law_estimate(q).unwrap();
                (est.value - truth.value(q)) / est.std.unwrap()
            });
            let zv = labs
                .iter()
                .zip(&f.nuisances)
                .map(|(l, n)| z(n.velocity_m_s.value, n.velocity_m_s.std, l.v_true()))
                .collect();
            (zt, zv)
        })
        .collect();
    let cover = |zs: &[f64], lim: f64| {
        zs.iter().filter(|v| v.abs() <= lim).count() as f64 / zs.len() as f64
    };
    let series: [(&str, Vec<f64>); 3] = [
        ("alpha", z.iter().map(|(t, _)| t[0]).collect()),
        ("gamma", z.iter().map(|(t, _)| t[1]).collect()),
        ("velocity", z.iter().flat_map(|(_, v)| v.clone()).collect()),
    ];
    for (name, zs) in &series {
        let (c1, c2) = (cover(zs, 1.0), cover(zs, 2.0));
        println!(
            "{name}: ±1 sd {:.1} %, ±2 sd {:.1} % of {}",
            100.0 * c1,
            100.0 * c2,
            zs.len()
        );
        assert!((0.55..=0.82).contains(&c1), "{name}: ±1 sd covers {c1}");
        assert!(c2 >= 0.88, "{name}: ±2 sd covers {c2}");
    }
}

//! Recovery of known parameters: the bundled synthetic data (with the paper's averaged
//! protocol beside it), other truths, starts in the wrong part of the D valley, L-BFGS, pooled
//! fits.

use crate::fit_support;

use fit_support::{assert_close, synth};
use granfit::chain::material::Material;
use granfit::estimate::objective::{ObjectiveSettings, Target};
use granfit::estimate::studies::batch::{run_batch, BatchOptions};
use granfit::estimate::SolverSettings;
use granfit::estimate::StartSettings;
use granfit::estimate::{
    fit_experiment, fit_paper_protocol, fit_pooled, FitSettings, FitStatus, SolverKind,
};
use granfit::io::synth::Truth;
use granfit::LawParam;
use granfit::{Params, SimSettings, Simulator};
use std::path::{Path, PathBuf};

fn check_recovery(what: &str, got: Params, truth: Params) {
    assert!(
        (got.value(LawParam::Alpha) - truth.value(LawParam::Alpha)).abs() <= 0.02,
        "{what}: alpha {} vs true {} (target |Δα| ≤ 0.02)",
        got.value(LawParam::Alpha),
        truth.value(LawParam::Alpha)
    );
    assert!(
        (got.value(LawParam::Gamma) - truth.value(LawParam::Gamma)).abs()
            <= 0.02 * truth.value(LawParam::Gamma).abs(),
        "{what}: gamma {} vs true {} (target 2 %)",
        got.value(LawParam::Gamma),
        truth.value(LawParam::Gamma)
    );
}

#[test]
fn bundled_data_is_recovered_for_every_experiment() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/paper");
    // The bundled data are tracked in git: their absence is a failure, not a skip.
    assert!(dir.is_dir(), "{} is missing", dir.display());
    let opts = BatchOptions {
        paper: true,
        pooled: true,
    };
    let res = run_batch(&[dir], &FitSettings::default(), &opts, &|_| {});
    assert_eq!(res.entries.len(), 30);
    let (mut worst_a, mut worst_g, mut worst_pa, mut worst_pg) = (0f64, 0f64, 0f64, 0f64);
    println!("experiment   joint Δα    joint Δγ/γ   paper Δα    paper Δγ/γ");
    for e in &res.entries {
        let f = e.result.as_ref().expect("every bundled experiment fits");
        let truth = Truth::load(&e.path.with_extension("truth.json")).unwrap();
        let tp = Params::new(truth.alpha, truth.gamma);
        let r = &f.report;
        assert_eq!(r.status, FitStatus::Converged, "{}", r.name);
        check_recovery(&r.name, r.params(), tp);
        let p = f.paper.as_ref().unwrap();
        let (da, dg) = (
            r.alpha().value - tp.value(LawParam::Alpha),
            (r.gamma().value - tp.value(LawParam::Gamma)) / tp.value(LawParam::Gamma).abs(),
        );
        let (pa, pg) = (
            p.alpha - tp.value(LawParam::Alpha),
            (p.gamma - tp.value(LawParam::Gamma)) / tp.value(LawParam::Gamma).abs(),
        );
        println!(
            "{:<12} {da:+.4}     {:+.3} %     {pa:+.4}     {:+.3} %",
            r.name,
            100.0 * dg,
            100.0 * pg
        );
        worst_a = worst_a.max(da.abs());
        worst_g = worst_g.max(dg.abs());
        worst_pa = worst_pa.max(pa.abs());
        worst_pg = worst_pg.max(pg.abs());
    }
    println!(
        "worst: joint |Δα| {worst_a:.4}, |Δγ/γ| {:.2} %; paper protocol |Δα| {worst_pa:.4}, |Δγ/γ| {:.2} %",
        100.0 * worst_g,
        100.0 * worst_pg
    );
    // Table I rows and pooled fits.
    let rows = res.rows();
    assert_eq!(
        rows.iter().map(|r| r.material.as_str()).collect::<Vec<_>>(),
        ["steel", "ptfe", "brass"]
    );
    for (row, (a, g)) in rows
        .iter()
        .zip([(1.81, -5.58), (1.68, -1.56), (1.85, -6.84)])
    {
        assert_eq!(row.summary.n, 10);
        assert_close("Table I alpha", row.summary.alpha_mean, a, 0.01);
        assert_close("Table I gamma", row.summary.gamma_mean, g, 0.01 * g.abs());
        let p = row.pooled.as_ref().unwrap().report;
        check_recovery(
            &format!("pooled {}", row.material),
            p.params(),
            Params::new(a, g),
        );
        // The pooled standard errors are honest: the truth within 4 of them.
        assert!(
            (p.alpha().value - a).abs() < 4.0 * p.alpha().std.unwrap(),
            "pooled alpha {} ± {:?}",
            p.alpha().value,
            p.alpha().std
        );
        assert!(
            (p.gamma().value - g).abs() < 4.0 * p.gamma().std.unwrap(),
            "pooled gamma {} ± {:?}",
            p.gamma().value,
            p.gamma().std
        );
    }
}

#[test]
fn other_truths_are_recovered_from_the_default_start() {
    for (i, (material, v, a, g)) in [
        (Material::steel(), 1.55, 1.3, -8.0),
        (Material::steel(), 1.55, 0.8, -4.0), // α < 1: finite-difference Jacobian
        (Material::ptfe(), 1.04, 2.2, -1.0),
        (Material::brass(), 1.40, 1.0, -3.0),
        (Material::steel(), 1.77, 2.6, -12.0),
    ]
    .into_iter()
    .enumerate()
    {
        let truth = Params::new(a, g);
        let (e, _) = synth(&format!("t{i}"), material, v, truth, 0.01, 10 + i as u64);
        let r = fit_experiment(&e, &FitSettings::default()).unwrap();
        assert_eq!(r.status, FitStatus::Converged);
        check_recovery(&format!("truth ({a}, {g})"), r.params(), truth);
        let (sa, sg) = (r.alpha().std.unwrap(), r.gamma().std.unwrap());
        assert!(
            (r.alpha().value - a).abs() < 4.0 * sa && (r.gamma().value - g).abs() < 4.0 * sg,
            "{r:?}"
        );
    }
}

/// D (Eq. 2) at θ, from forward simulations.
fn paper_d(e: &granfit::io::Experiment, t: &Target, p: Params) -> f64 {
    let mut sim = Simulator::new(
        &e.scene(),
        SimSettings {
            rtol: 1e-8,
            ..Default::default()
        },
    )
    .unwrap();
    t.paper_metrics(&sim.run(p, &t.forward_request()).unwrap())
        .d
}

#[test]
fn a_start_in_the_wrong_part_of_the_d_valley_converges_to_the_truth() {
    let truth = Params::new(1.81, -5.58);
    let (e, _) = synth("valley", Material::steel(), 1.77, truth, 0.01, 21);
    let target = Target::new(&e, &ObjectiveSettings::default()).unwrap();
    // The paper's Fig. 3 points (1, −5.5) and (1.4, −6) lie on the D valley of (1.81, −5.58);
    // so does a point beyond the truth, found here along γ at α = 2.6.
    let far = (0..=40)
        .map(|i| Params::new(2.6, -4.0 - 0.1 * i as f64))
        .min_by(|a, b| paper_d(&e, &target, *a).total_cmp(&paper_d(&e, &target, *b)))
        .unwrap();
    let off_valley = paper_d(&e, &target, Params::new(1.81, -3.0));
    for start in [Params::new(1.0, -5.5), Params::new(1.4, -6.0), far] {
        let d = paper_d(&e, &target, start);
        assert!(
            d < 0.25 * off_valley,
            "start {start:?} is not in the D valley: D = {d}, {off_valley} off it"
        );
        let s = FitSettings {
            start: StartSettings {
                params: Some(start),
                ..Default::default()
            },
            ..Default::default()
        };
        let r = fit_experiment(&e, &s).unwrap();
        assert_eq!(r.status, FitStatus::Converged);
        check_recovery(&format!("start {start:?}"), r.params(), truth);
    }
}

#[test]
fn lbfgs_agrees_with_gauss_newton() {
    let truth = Params::new(1.85, -6.84);
    let (e, _) = synth("lbfgs", Material::brass(), 1.40, truth, 0.01, 31);
    let gn = fit_experiment(&e, &FitSettings::default()).unwrap();
    let lb = fit_experiment(
        &e,
        &FitSettings {
            solver: SolverSettings {
                kind: SolverKind::Lbfgs,
                ..Default::default()
            },
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(lb.status, FitStatus::Converged);
    assert_eq!(lb.solver, SolverKind::Lbfgs);
    let (sa, sg) = (gn.alpha().std.unwrap(), gn.gamma().std.unwrap());
    assert!(
        (lb.alpha().value - gn.alpha().value).abs() < 0.2 * sa,
        "{} vs {}",
        lb.alpha().value,
        gn.alpha().value
    );
    assert!(
        (lb.gamma().value - gn.gamma().value).abs() < 0.2 * sg,
        "{} vs {}",
        lb.gamma().value,
        gn.gamma().value
    );
    check_recovery("L-BFGS", lb.params(), truth);
}

#[test]
fn paper_protocol_and_pooled_fit() {
    let truth = Params::new(1.81, -5.58);
    let (a, _) = synth("p-a", Material::steel(), 1.55, truth, 0.01, 41);
    let (b, _) = synth("p-b", Material::steel(), 0.79, truth, 0.01, 42);
    let s = FitSettings::default();
    let paper = fit_paper_protocol(&a, &s, None).unwrap();
    assert_eq!(paper.sensors, vec![9, 24, 50, 63]);
    assert_eq!(paper.fits.len(), 4);
    for f in &paper.fits {
        assert_eq!(f.sensors.len(), 1);
    }
    // The average of four single-sensor fits: the paper's estimate, much less precise.
    assert!(
        (paper.alpha - truth.value(LawParam::Alpha)).abs() < 0.15,
        "{paper:?}"
    );
    assert!(
        (paper.gamma - truth.value(LawParam::Gamma)).abs()
            < 0.1 * truth.value(LawParam::Gamma).abs(),
        "{paper:?}"
    );
    let ja = fit_experiment(&a, &s).unwrap();
    let jb = fit_experiment(&b, &s).unwrap();
    let pooled = fit_pooled(&[&a, &b], &s, &[&ja, &jb]).unwrap();
    assert_eq!(pooled.name, "p-a+p-b");
    assert_eq!(pooled.metrics.len(), 2);
    assert_eq!(pooled.status, FitStatus::Converged);
    check_recovery("pooled", pooled.params(), truth);
    // Pooling two experiments is more precise than either alone.
    assert!(pooled.alpha().std.unwrap() < ja.alpha().std.unwrap().min(jb.alpha().std.unwrap()));
    // Started from the combination of the joint fits, it needs one simulation per experiment
    // (and at most one more step).
    assert!(
        pooled.simulations <= 4,
        "pooled fit took {} simulations",
        pooled.simulations
    );
    // Without the joint fits it is an ordinary fit of the stacked residuals, to the same point.
    let cold = fit_pooled(&[&a, &b], &s, &[]).unwrap();
    assert!((cold.alpha().value - pooled.alpha().value).abs() < 0.2 * pooled.alpha().std.unwrap());
}

#[test]
fn library_reads_a_bundled_manifest() {
    let m: PathBuf = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/paper/steel-01.toml");
    assert!(m.exists(), "{} is missing", m.display());
    let e = granfit::io::load_manifest(&m).unwrap();
    let r = fit_experiment(&e, &FitSettings::default()).unwrap();
    assert_eq!(r.name, "steel-01");
    check_recovery("steel-01", r.params(), Params::new(1.81, -5.58));
    assert!(r.seconds > 0.0 && r.simulations >= r.iterations as usize);
}

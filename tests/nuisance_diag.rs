//! Diagnostics of the nuisance calibration (ignored; run with `--ignored --nocapture`).
//! `diag`: per configuration (env `DIAG`, e.g. `v+g+t+b+ar`; `fixed`: nuisances held at the
//! truth; `TIGHT=10`: 10x tighter tolerances; `N` replicates), the spread of the estimates over
//! the mean reported sd, bias, coverage. `lin`: the actual error against the linear prediction
//! from the known noise and prior draws, the reported sd against the exact sandwich of the true
//! AR(1) covariance, and the data part with another seed's noise (env `SHIFT`); writes `OUT`.
mod fit_support;

use fit_support::lab::Lab;
use granfit::estimate::{fit_experiment, FitSettings, ParameterKind};
use granfit::io::calibration::BeadCalibration;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;

fn env(k: &str, d: &str) -> String {
    std::env::var(k).unwrap_or_else(|_| d.to_string())
}

#[test]
#[ignore]
fn diag() {
    let cfg = env("DIAG", "all_ar");
    let n: u64 = env("N", "200").parse().unwrap();
    let tight: f64 = env("TIGHT", "1").parse().unwrap();
    let has = |s: &str| cfg.split('+').any(|c| c == s);
    let mut settings = FitSettings {
        fit_trigger: has("t"),
        ..Default::default()
    };
    if tight > 1.0 {
        settings.rtol /= tight;
        settings.final_rtol /= tight;
        settings.step_tol_se /= tight;
        settings.xtol_alpha /= tight;
        settings.xtol_gamma_rel /= tight;
        settings.xtol_velocity_rel /= tight;
        settings.xtol_gain /= tight;
        settings.xtol_trigger_us /= tight;
    }
    if has("white") {
        settings.uncertainty.method = granfit::estimate::uncertainty::CovarianceMethod::White;
    }
    let truth_fixed = has("fixed");
    let rows: Vec<Vec<(String, f64, f64, f64)>> = (0..n)
        .into_par_iter()
        .map(|r| {
            let mut rng = rand::rngs::StdRng::seed_from_u64(90_000 + r);
            let verr = Normal::new(0.0, 0.02).unwrap().sample(&mut rng);
            let mut lab = Lab {
                seed: 1000 + r,
                ..Lab::steel()
            };
            if has("v") {
                lab.velocity_error = verr;
                lab.velocity_sd_rel = Some(0.02);
            }
            if has("g") {
                lab.gain_sd = 0.03;
                lab.gain_sd_stated = Some(0.03);
            }
            if has("t") {
                lab.trigger_us = 0.4;
            }
            if has("b") {
                lab.baseline_sigmas = (2.0, 1.0);
            }
            if has("ar") {
                lab.rho = 0.8;
            }
            let (mut e, truth) = lab.recording(50_000 + r);
            let v_true = lab.v_true();
            if truth_fixed {
                e.chain.impact_velocity_m_s = v_true;
                e.impact_velocity_sd_m_s = None;
                e.calibration.gain_sd = None;
                for s in &truth.sensors {
                    e.calibration.per_bead.insert(
                        s.bead,
                        BeadCalibration {
                            gain: Some(s.gain),
                            gain_sd: None,
                        },
                    );
                }
            }
            let f = fit_experiment(&e, &settings).expect("fit");
            let u = f.uncertainty.as_ref().unwrap();
            let mut out = Vec::new();
            for (i, p) in f.parameters.iter().enumerate() {
                let (val, tru) = match p.kind {
                    ParameterKind::Alpha => (f.alpha.value, lab.params.alpha),
                    ParameterKind::Gamma => (f.gamma.value, lab.params.gamma),
                    ParameterKind::Velocity { .. } => (f.nuisances[0].velocity_m_s.value, v_true),
                    ParameterKind::TriggerOffset { .. } => {
                        (f.trigger_offsets[0].value, lab.trigger_us)
                    }
                    ParameterKind::Gain { bead, .. } => {
                        let g = f.nuisances[0]
                            .gains
                            .iter()
                            .find(|(b, _)| *b == bead)
                            .unwrap();
                        let t = truth.sensors.iter().find(|s| s.bead == bead).unwrap();
                        (g.1.value, t.gain)
                    }
                    _ => continue,
                };
                out.push((p.name.clone(), val, tru, u.full_std[i]));
            }
            // alpha-velocity reported correlation
            if let Some(iv) = f
                .parameters
                .iter()
                .position(|p| matches!(p.kind, ParameterKind::Velocity { .. }))
            {
                let c = &u.full_covariance;
                let ia = f.parameters.alpha();
                out.push((
                    "corr_av".into(),
                    c[ia][iv] / (c[ia][ia] * c[iv][iv]).sqrt(),
                    0.0,
                    1.0,
                ));
            }
            out.push(("iters".into(), f.iterations as f64, 0.0, 1.0));
            out.push(("starts".into(), f.starts as f64, 0.0, 1.0));
            out
        })
        .collect();
    let nf = rows.len() as f64;
    if let Ok(path) = std::env::var("OUT") {
        let mut t = String::new();
        for r in &rows {
            let line: Vec<String> = r
                .iter()
                .map(|(_, v, tr, s)| format!("{},{},{}", v, tr, s))
                .collect();
            t += &line.join(",");
            t += "\n";
        }
        std::fs::write(path, t).unwrap();
    }
    println!("config {cfg} tight {tight} n {n}");
    println!(
        "{:>16} {:>10} {:>9} {:>9} {:>8} {:>7} {:>6} {:>6}",
        "param", "mean sd", "spread/sd", "bias/sd", "rms z", "sdCV", "1sd%", "2sd%"
    );
    for k in 0..rows[0].len() {
        let name = &rows[0][k].0;
        if name == "corr_av" || name == "iters" || name == "starts" {
            let m = rows.iter().map(|r| r[k].1).sum::<f64>() / nf;
            println!("{name:>16} mean {m:.4}");
            continue;
        }
        let err: Vec<f64> = rows.iter().map(|r| r[k].1 - r[k].2).collect();
        let sds: Vec<f64> = rows.iter().map(|r| r[k].3).collect();
        let msd = sds.iter().sum::<f64>() / nf;
        let me = err.iter().sum::<f64>() / nf;
        let sp = (err.iter().map(|e| (e - me).powi(2)).sum::<f64>() / (nf - 1.0)).sqrt();
        let cv = (sds.iter().map(|s| (s - msd).powi(2)).sum::<f64>() / nf).sqrt() / msd;
        let z: Vec<f64> = err.iter().zip(&sds).map(|(e, s)| e / s).collect();
        let rz = (z.iter().map(|v| v * v).sum::<f64>() / nf).sqrt();
        let c1 = z.iter().filter(|v| v.abs() <= 1.0).count() as f64 / nf;
        let c2 = z.iter().filter(|v| v.abs() <= 2.0).count() as f64 / nf;
        println!(
            "{name:>16} {msd:>10.5} {:>9.3} {:>+9.3} {rz:>8.3} {cv:>7.3} {:>6.1} {:>6.1}",
            sp / msd,
            me / msd,
            100.0 * c1,
            100.0 * c2
        );
    }
    // empirical correlation of alpha and velocity errors
    if rows[0]
        .iter()
        .any(|r| r.0.starts_with("velocity") || r.0.starts_with("v"))
    {
        let ia = 0;
        if let Some(iv) = rows[0].iter().position(|r| r.0.contains("veloc")) {
            let ea: Vec<f64> = rows.iter().map(|r| r[ia].1 - r[ia].2).collect();
            let ev: Vec<f64> = rows.iter().map(|r| r[iv].1 - r[iv].2).collect();
            let ma = ea.iter().sum::<f64>() / nf;
            let mv = ev.iter().sum::<f64>() / nf;
            let cov: f64 = ea
                .iter()
                .zip(&ev)
                .map(|(a, v)| (a - ma) * (v - mv))
                .sum::<f64>();
            let va: f64 = ea.iter().map(|a| (a - ma).powi(2)).sum::<f64>();
            let vv: f64 = ev.iter().map(|v| (v - mv).powi(2)).sum::<f64>();
            println!("empirical corr(alpha, v) {:.4}", cov / (va * vv).sqrt());
        }
    }
}

/// Linear theory per replicate: the actual error θ̂ − θ against the linear prediction from the
/// known noise and prior errors, and the reported sd against the oracle sandwich (true AR(1)
/// covariance of the noise).
#[test]
#[ignore]
fn lin() {
    use granfit::estimate::influence::influence;
    use granfit::estimate::objective::Target;
    use granfit::estimate::problem::{FitProblem, Member};
    use granfit::simulate::{SimSettings, Simulator};
    use nalgebra::{DMatrix, DVector};
    let n: u64 = env("N", "200").parse().unwrap();
    let rho: f64 = env("RHO", "0.8").parse().unwrap();
    let settings = FitSettings {
        fit_trigger: true,
        ..Default::default()
    };
    let rows: Vec<Vec<[f64; 8]>> = (0..n)
        .into_par_iter()
        .map(|r| {
            let mut rng = rand::rngs::StdRng::seed_from_u64(90_000 + r);
            let verr = Normal::new(0.0, 0.02).unwrap().sample(&mut rng);
            let lab = Lab {
                velocity_error: verr,
                velocity_sd_rel: Some(0.02),
                gain_sd: 0.03,
                gain_sd_stated: Some(0.03),
                trigger_us: 0.4,
                baseline_sigmas: (2.0, 1.0),
                rho,
                seed: 1000 + r,
                ..Lab::steel()
            };
            let (clean, truth) = lab.clean();
            let sigma = lab.noise_frac * truth.clean_peak_n;
            let e = fit_support::lab::ar1_noise(&clean, sigma, lab.rho, 50_000 + r);
            let f = fit_experiment(&e, &settings).expect("fit");
            let layout = f.parameters.clone();
            let np = layout.len();
            let mut x = DVector::zeros(np);
            let mut tru = DVector::zeros(np);
            for (i, p) in layout.iter().enumerate() {
                let (val, t) = match p.kind {
                    ParameterKind::Alpha => (f.alpha.value, lab.params.alpha),
                    ParameterKind::Gamma => (f.gamma.value, lab.params.gamma),
                    ParameterKind::Velocity { .. } => {
                        (f.nuisances[0].velocity_m_s.value, lab.v_true())
                    }
                    ParameterKind::TriggerOffset { .. } => {
                        (f.trigger_offsets[0].value, lab.trigger_us)
                    }
                    ParameterKind::Gain { bead, .. } => {
                        let g = f.nuisances[0]
                            .gains
                            .iter()
                            .find(|(b, _)| *b == bead)
                            .unwrap();
                        let t = truth.sensors.iter().find(|s| s.bead == bead).unwrap();
                        (g.1.value, t.gain)
                    }
                    _ => unreachable!(),
                };
                x[i] = val;
                tru[i] = t;
            }
            let mut target = Target::new(&e, None, &settings.objective).unwrap();
            if f.noise_units {
                let sd: Vec<f64> = f.noise[0].iter().map(|n| n.long_run_sd()).collect();
                target.scale_to_noise(&sd);
            }
            let sim = Simulator::new(&e.scene(), SimSettings::default()).unwrap();
            let problem = FitProblem::new(
                vec![Member {
                    target: target.clone(),
                    evaluator: Box::new(sim),
                }],
                layout.clone(),
            );
            let pt = problem.point(&x, settings.final_rtol).unwrap();
            let jac = &pt.jacobian;
            let m = jac.nrows() - layout.n_priors();
            let (sim, ev) = &pt.members[0];
            let blocks = influence(&target, sim, ev, &jac.rows(0, m).into_owned());
            let h = jac.tr_mul(jac);
            let hinv = h.clone().try_inverse().unwrap();
            let mut gsum = DVector::zeros(np);
            let mut s = DMatrix::zeros(np, np);
            let tr = e.traces.as_ref().unwrap();
            let ctr = clean.traces.as_ref().unwrap();
            for (st, (_, g)) in target.sensors.iter().zip(&blocks) {
                let c = tr.beads.iter().position(|b| *b == st.bead).unwrap();
                let start = st.first_sample - st.pre_force.len();
                let len = g.ncols();
                let eps: Vec<f64> = (0..len)
                    .map(|k| tr.forces[c][start + k] - ctr.forces[c][start + k])
                    .collect();
                gsum += g * DVector::from_vec(eps);
                // oracle: G C Gᵀ, C = σ² ρ^|k-l|; via AR recursion: q_k = Σ_l ρ^|k-l| g_l
                let mut fwd = DMatrix::zeros(np, len);
                let mut bwd = DMatrix::zeros(np, len);
                for k in 0..len {
                    let prev = if k > 0 {
                        fwd.column(k - 1) * rho
                    } else {
                        DVector::zeros(np)
                    };
                    fwd.set_column(k, &(g.column(k) + prev));
                }
                for k in (0..len).rev() {
                    let next = if k + 1 < len {
                        bwd.column(k + 1) * rho
                    } else {
                        DVector::zeros(np)
                    };
                    bwd.set_column(k, &(g.column(k) + next));
                }
                let q = &fwd + &bwd - g;
                s += (g * q.transpose()) * (sigma * sigma);
            }
            // prior part
            let mut xi_term = DVector::zeros(np);
            let jp = jac.rows(m, layout.n_priors()).into_owned();
            let mut row = 0;
            for (i, p) in layout.iter().enumerate() {
                if let Some(q) = p.prior {
                    let xi = (q.mean - tru[i]) / q.std;
                    xi_term += jp.row(row).transpose() * xi;
                    row += 1;
                }
            }
            let covp = &hinv * jp.tr_mul(&jp) * &hinv;
            s += jp.tr_mul(&jp);
            if r < env("FRESH", "0").parse::<u64>().unwrap() {
                // many fresh noise draws with the same G: empirical var of the data part vs oracle
                let k = 2000;
                let mut acc = DVector::zeros(np);
                for d in 0..k {
                    let en = fit_support::lab::ar1_noise(&clean, sigma, rho, 7_000_000 + d);
                    let trn = en.traces.as_ref().unwrap();
                    let mut gs = DVector::zeros(np);
                    for (st, (_, g)) in target.sensors.iter().zip(&blocks) {
                        let c = trn.beads.iter().position(|b| *b == st.bead).unwrap();
                        let start = st.first_sample - st.pre_force.len();
                        let eps: Vec<f64> = (0..g.ncols())
                            .map(|k| trn.forces[c][start + k] - ctr.forces[c][start + k])
                            .collect();
                        gs += g * DVector::from_vec(eps);
                    }
                    let dd = &hinv * gs;
                    acc += dd.component_mul(&dd);
                }
                let covd = &hinv * (&s - jp.tr_mul(&jp)) * &hinv;
                for i in 0..4 {
                    println!(
                        "replicate {r} param {i}: empirical data-part sd / oracle {:.4}",
                        (acc[i] / k as f64).sqrt() / covd[(i, i)].sqrt()
                    );
                }
            }
            let alt = {
                let shift: u64 = env("SHIFT", "1").parse().unwrap();
                let en = fit_support::lab::ar1_noise(&clean, sigma, rho, 50_000 + r + shift);
                let trn = en.traces.as_ref().unwrap();
                let mut gs = DVector::zeros(np);
                for (st, (_, g)) in target.sensors.iter().zip(&blocks) {
                    let c = trn.beads.iter().position(|b| *b == st.bead).unwrap();
                    let start = st.first_sample - st.pre_force.len();
                    let eps: Vec<f64> = (0..g.ncols())
                        .map(|k| trn.forces[c][start + k] - ctr.forces[c][start + k])
                        .collect();
                    gs += g * DVector::from_vec(eps);
                }
                let covd = &hinv * (&s - jp.tr_mul(&jp)) * &hinv;
                (-(&hinv * gs), covd)
            };
            let dprior = &hinv * &xi_term;
            let dlin = &hinv * (xi_term - gsum);
            let cov = &hinv * s * &hinv;
            let u = f.uncertainty.as_ref().unwrap();
            (0..np)
                .map(|i| {
                    [
                        x[i] - tru[i],
                        dlin[i],
                        u.full_std[i],
                        cov[(i, i)].sqrt(),
                        dprior[i],
                        covp[(i, i)].sqrt(),
                        alt.0[i],
                        alt.1[(i, i)].sqrt(),
                    ]
                })
                .collect()
        })
        .collect();
    let nf = rows.len() as f64;
    println!("rho {rho}: per parameter: spread(err)/mean rep sd, spread(lin)/mean oracle sd, mean rep/oracle sd, corr(err,lin), spread(err-lin)/spread(err), mean err, mean lin (in mean rep sd)");
    let names = [
        "alpha", "gamma", "t0", "v", "g9", "g16", "g24", "g31", "g40", "g50", "g56", "g63",
    ];
    let mut out = String::new();
    for r in &rows {
        let l: Vec<String> = r
            .iter()
            .map(|a| {
                format!(
                    "{},{},{},{},{},{},{},{}",
                    a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7]
                )
            })
            .collect();
        out += &l.join(",");
        out += "\n";
    }
    std::fs::write(env("OUT", "/tmp/lin.csv"), out).unwrap();
    for k in 0..rows[0].len() {
        let col = |j: usize| rows.iter().map(|r| r[k][j]).collect::<Vec<f64>>();
        let (er, li, rs, os) = (col(0), col(1), col(2), col(3));
        let mean = |v: &[f64]| v.iter().sum::<f64>() / nf;
        let sd = |v: &[f64]| {
            let m = mean(v);
            (v.iter().map(|a| (a - m).powi(2)).sum::<f64>() / (nf - 1.0)).sqrt()
        };
        let diff: Vec<f64> = er.iter().zip(&li).map(|(a, b)| a - b).collect();
        let (me, ml) = (mean(&er), mean(&li));
        let c = er
            .iter()
            .zip(&li)
            .map(|(a, b)| (a - me) * (b - ml))
            .sum::<f64>()
            / (nf - 1.0)
            / (sd(&er) * sd(&li));
        println!(
            "{:>6} {:.3} {:.3} {:.3} {:.4} {:.3} {:+.3} {:+.3}",
            names.get(k).unwrap_or(&"?"),
            sd(&er) / mean(&rs),
            sd(&li) / mean(&os),
            mean(&rs) / mean(&os),
            c,
            sd(&diff) / sd(&er),
            me / mean(&rs),
            ml / mean(&rs)
        );
    }
}

//! Planning an experiment (`docs/model.md` §14): the standard deviation `granfit design`
//! predicts is the spread of what `granfit fit` estimates on replicates of the recording, and
//! the sensors it chooses are the best of the layouts it could have chosen.

use crate::fit_support;

use fit_support::lab::Lab;
use granfit::chain::law::Params;
use granfit::estimate::studies::design::{
    choose_sensors, predict, DesignSettings, DesignTarget, NoiseModel,
};
use granfit::estimate::{fit_experiment, FitSettings, FitStatus, ParameterSettings};
use granfit::LawParam;
use rayon::prelude::*;

/// Sample sd of `v`.
fn spread(v: &[f64]) -> f64 {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
}

/// The benchmark scene: 70 steel beads at 1.55 m/s, (1.74, −4.9), the paper's sensors.
fn benchmark_lab() -> Lab {
    Lab {
        params: Params::new(1.74, -4.9),
        v_stated: 1.55,
        ..Lab::steel()
    }
}

/// The predicted sd of α of design `d` of `scene` at `sensors`, with the noise sd `sd_n` (N)
/// whatever the sensors (infinite when the design determines nothing).
fn sd_alpha_at(
    scene: &granfit::io::Experiment,
    settings: &FitSettings,
    d: &DesignSettings,
    sd_n: f64,
    sensors: &[usize],
) -> f64 {
    let dd = DesignSettings {
        noise: NoiseModel {
            sd_n: Some(sd_n),
            ..d.noise
        },
        sensors: Some(sensors.to_vec()),
        ..d.clone()
    };
    predict(scene, settings, &dd).map_or(f64::INFINITY, |p| p.std_of(LawParam::Alpha).unwrap())
}

/// The predicted sd of α and γ against the spread of α̂, γ̂ over `n` noise replicates of `lab`
/// fitted with `settings`: within `tol` (relative). With 300 replicates the sample sd has a
/// relative standard error of 1/√598 = 4.1 %.
fn check_prediction(what: &str, lab: &Lab, settings: &FitSettings, n: u64, tol: f64) {
    let (clean, _) = lab.clean();
    let d = DesignSettings {
        noise: NoiseModel {
            frac: lab.noise_frac,
            rho: lab.rho,
            sd_n: None,
        },
        ..DesignSettings::at(lab.params)
    };
    let p = predict(&clean, settings, &d).expect("a prediction");
    let fits: Vec<[f64; 4]> = (0..n)
        .into_par_iter()
        .map(|r| {
            let (e, _) = lab.recording(20_000 + r);
            let f = fit_experiment(&e, settings).expect("fit");
            assert_eq!(f.status, FitStatus::Converged);
            let (a, g) = (f.alpha(), f.gamma());
            [a.value, g.value, a.std.unwrap(), g.std.unwrap()]
        })
        .collect();
    for (k, q) in [LawParam::Alpha, LawParam::Gamma].into_iter().enumerate() {
        let predicted = p.std_of(q).unwrap();
        let values: Vec<f64> = fits.iter().map(|f| f[k]).collect();
        let observed = spread(&values);
        let reported = fits.iter().map(|f| f[2 + k]).sum::<f64>() / n as f64;
        println!(
            "{what}, {q:?}: predicted sd {predicted:.4e}, spread of {n} fits {observed:.4e} \
             ({:+.1} %), mean reported sd {reported:.4e}",
            100.0 * (predicted / observed - 1.0)
        );
        assert!(
            (predicted / observed - 1.0).abs() <= tol,
            "{what}, {q:?}: predicted {predicted} against a spread of {observed}"
        );
    }
}

/// The benchmark scene: 70 steel beads, 1.55 m/s, (1.74, −4.9), the paper's 8 sensors, every
/// 0.2 µs, 1 % noise, white and AR(1) with ρ 0.8: the prediction within ±10 % of the spread of
/// 300 fits.
#[test]
fn the_prediction_is_the_spread_of_fitted_replicates() {
    let lab = benchmark_lab();
    let fit = FitSettings::default();
    check_prediction("steel, white noise", &lab, &fit, 300, 0.10);
    let ar1 = Lab { rho: 0.8, ..lab };
    check_prediction("steel, AR(1) 0.8", &ar1, &fit, 300, 0.10);
}

/// The bundled PTFE and brass scenes (70 beads, 1.77 m/s, Table I's (α, γ), the paper's
/// sensors, 1 % white noise): the prediction within ±10 % of the spread of 300 fits each.
#[test]
fn the_prediction_holds_for_ptfe_and_brass() {
    use granfit::chain::material::Material;
    for (material, params) in [
        (Material::ptfe(), Params::new(1.68, -1.56)),
        (Material::brass(), Params::new(1.85, -6.84)),
    ] {
        let name = material.name.clone();
        let lab = Lab {
            material,
            params,
            v_stated: 1.77,
            ..Lab::steel()
        };
        check_prediction(&name, &lab, &FitSettings::default(), 300, 0.10);
    }
}

/// With the velocity stated to 2 %, gains to 3 % (the replicates drawn from those priors: each
/// its own velocity error and gains) and a fitted trigger offset, under AR(1) noise (ρ 0.8):
/// within ±15 % of the spread of 300 fits.
#[test]
fn the_prediction_holds_with_nuisances_and_ar1_noise() {
    let settings = FitSettings {
        parameters: ParameterSettings {
            fit_trigger: true,
            ..Default::default()
        },
        ..Default::default()
    };
    let lab = Lab {
        velocity_sd_rel: Some(0.02),
        gain_sd_stated: Some(0.03),
        rho: 0.8,
        ..Lab::steel()
    };
    let (clean, _) = lab.clean();
    let d = DesignSettings {
        noise: NoiseModel {
            frac: lab.noise_frac,
            rho: lab.rho,
            sd_n: None,
        },
        ..DesignSettings::at(lab.params)
    };
    let p = predict(&clean, &settings, &d).expect("a prediction");
    assert_eq!(p.parameters.len(), 2 + 1 + 1 + 8);
    let n = 300;
    let fits: Vec<[f64; 2]> = (0..n)
        .into_par_iter()
        .map(|r| {
            use rand::SeedableRng;
            use rand_distr::{Distribution, Normal};
            let mut rng = rand::rngs::StdRng::seed_from_u64(30_000 + r);
            let l = Lab {
                velocity_error: Normal::new(0.0, 0.02).unwrap().sample(&mut rng),
                gain_sd: 0.03,
                seed: 5_000 + r,
                ..lab.clone()
            };
            let (e, _) = l.recording(40_000 + r);
            let f = fit_experiment(&e, &settings).expect("fit");
            assert_eq!(f.status, FitStatus::Converged);
            [f.alpha().value, f.gamma().value]
        })
        .collect();
    for (k, q) in [LawParam::Alpha, LawParam::Gamma].into_iter().enumerate() {
        let predicted = p.std_of(q).unwrap();
        let observed = spread(&fits.iter().map(|f| f[k]).collect::<Vec<_>>());
        println!(
            "nuisances + AR(1), {q:?}: predicted {predicted:.4e}, spread {observed:.4e} ({:+.1} %)",
            100.0 * (predicted / observed - 1.0)
        );
        assert!((predicted / observed - 1.0).abs() <= 0.15, "{q:?}");
    }
    // The budget adds up: statistical² + each group's growth² ≈ total² only when the groups
    // are uncorrelated; at least every part is below the total.
    for (name, b) in &p.budget {
        assert!(b.statistical <= b.total * (1.0 + 1e-9), "{name}: {b:?}");
        for g in [b.velocity, b.gains, b.trigger].into_iter().flatten() {
            assert!(g <= b.total, "{name}: {b:?}");
        }
    }
}

/// Choosing 3 of 8 candidate beads for α: the choice is the best of all 56 layouts (checked
/// by exhaustive search at the same noise sd, the choice's), and it beats the paper's first
/// three sensors.
#[test]
fn the_chosen_sensors_are_the_best_layout() {
    let lab = benchmark_lab();
    let (clean, _) = lab.clean();
    let settings = FitSettings::default();
    let d = DesignSettings::at(lab.params);
    let candidates = [5, 12, 20, 30, 40, 50, 60, 68];
    let c = choose_sensors(&clean, &settings, &d, 3, &candidates, DesignTarget::Alpha)
        .expect("a choice");
    let sd_at = |sensors: Vec<usize>| {
        sd_alpha_at(&clean, &settings, &d, c.prediction.noise_sd_n[0], &sensors)
    };
    let mut best = (f64::INFINITY, vec![]);
    for i in 0..8 {
        for j in i + 1..8 {
            for k in j + 1..8 {
                let s = vec![candidates[i], candidates[j], candidates[k]];
                let m = sd_at(s.clone());
                if m < best.0 {
                    best = (m, s);
                }
            }
        }
    }
    println!(
        "chosen {:?} (sd α {:.4e}, {} evaluations), exhaustive best {:?} ({:.4e})",
        c.sensors, c.merit, c.evaluations, best.1, best.0
    );
    // The choice's designs are sliced from one simulation, the exhaustive ones simulated
    // each: they agree to the integrator's tolerance, far below the designs' differences.
    assert!(
        c.merit <= best.0 * (1.0 + 1e-4),
        "{:?} against {:?}",
        c.sensors,
        best.1
    );
    assert!(c.merit <= sd_at(vec![9, 16, 24]));
}

/// Four of the 70 beads for α: the chosen layout's predicted sd is at most that of each of 200
/// random 4-sensor layouts and of the paper's 9, 24, 40, 63 (at the same noise sd); and over
/// 200 noise replicates fitted with each, the spread of α̂ with the chosen sensors is smaller
/// than with the paper's by the predicted factor, within ±15 %.
#[test]
fn four_chosen_sensors_beat_random_layouts_and_the_replicates_confirm_it() {
    use rand::seq::SliceRandom;
    use rand::SeedableRng;
    let lab = benchmark_lab();
    let (clean, _) = lab.clean();
    let settings = FitSettings::default();
    let d = DesignSettings::at(lab.params);
    let all: Vec<usize> = (1..=70).collect();
    let c = choose_sensors(&clean, &settings, &d, 4, &all, DesignTarget::Alpha).expect("a choice");
    let sd = c.prediction.noise_sd_n[0];
    let sd_at = |sensors: &[usize]| sd_alpha_at(&clean, &settings, &d, sd, sensors);
    let mut rng = rand::rngs::StdRng::seed_from_u64(4);
    let layouts: Vec<Vec<usize>> = (0..200)
        .map(|_| {
            let mut s: Vec<usize> = all.choose_multiple(&mut rng, 4).copied().collect();
            s.sort_unstable();
            s
        })
        .collect();
    let worst_beaten = layouts
        .par_iter()
        .map(|s| sd_at(s))
        .reduce(|| f64::INFINITY, f64::min);
    let paper = [9, 24, 40, 63];
    let sd_paper = sd_at(&paper);
    println!(
        "chosen {:?}: predicted sd α {:.4e}; best of 200 random layouts {worst_beaten:.4e}; \
         paper {paper:?} {sd_paper:.4e}",
        c.sensors, c.merit
    );
    assert!(c.merit <= worst_beaten * (1.0 + 1e-4));
    assert!(c.merit <= sd_paper);
    // Replicates at the same noise sd (N) for both layouts.
    let spread_of = |sensors: &[usize]| {
        let l = Lab {
            sensors: Some(sensors.to_vec()),
            ..lab.clone()
        };
        let peak = l.clean().1.clean_peak_n;
        let l = Lab {
            noise_frac: sd / peak,
            ..l
        };
        let a: Vec<f64> = (0..200u64)
            .into_par_iter()
            .map(|r| {
                let (e, _) = l.recording(60_000 + r);
                let f = fit_experiment(&e, &settings).expect("fit");
                assert_eq!(f.status, FitStatus::Converged);
                f.alpha().value
            })
            .collect();
        spread(&a)
    };
    let (chosen, paper_spread) = (spread_of(&c.sensors), spread_of(&paper));
    let predicted = c.merit / sd_paper;
    let observed = chosen / paper_spread;
    println!("gain: predicted {predicted:.3}, observed {observed:.3} over 200 replicates each");
    assert!(
        (observed / predicted - 1.0).abs() <= 0.15,
        "{observed} against {predicted}"
    );
}

/// A campaign of one shot at each of 1.77 and 1.04 m/s, pooled: the predicted sd of (α, γ)
/// against the spread of 150 pooled fits of noise replicates (each pair fitted together, each
/// shot its own trigger offset), within ±15 % (the sample sd of 150 has a relative standard
/// error of 5.8 %); and the pooled prediction is below either velocity's alone.
#[test]
fn a_pooled_campaign_is_predicted() {
    use granfit::estimate::fit_experiments;
    let settings = FitSettings {
        parameters: ParameterSettings {
            fit_trigger: true,
            ..Default::default()
        },
        ..Default::default()
    };
    let labs = [1.77, 1.04].map(|v| Lab {
        v_stated: v,
        ..Lab::steel()
    });
    let (scene, _) = labs[0].clean();
    let d = DesignSettings {
        velocities: Some(vec![1.77, 1.04]),
        ..DesignSettings::at(labs[0].params)
    };
    let p = predict(&scene, &settings, &d).expect("a prediction");
    let sensors = p.sensors.clone();
    let each = granfit::estimate::studies::design::per_velocity(&scene, &settings, &d, &sensors)
        .expect("each velocity");
    let fits: Vec<[f64; 2]> = (0..150u64)
        .into_par_iter()
        .map(|r| {
            let exps: Vec<_> = labs
                .iter()
                .enumerate()
                .map(|(k, l)| l.recording(70_000 + 2 * r + k as u64).0)
                .collect();
            let e: Vec<_> = exps.iter().collect();
            let f = fit_experiments(&e, &settings).expect("pooled fit");
            assert_eq!(f.status, FitStatus::Converged);
            [f.alpha().value, f.gamma().value]
        })
        .collect();
    for (k, q) in [LawParam::Alpha, LawParam::Gamma].into_iter().enumerate() {
        let predicted = p.std_of(q).unwrap();
        let observed = spread(&fits.iter().map(|f| f[k]).collect::<Vec<_>>());
        println!(
            "pooled 1.77 + 1.04 m/s, {q:?}: predicted {predicted:.4e}, spread {observed:.4e} \
             ({:+.1} %); alone {:.4e}, {:.4e}",
            100.0 * (predicted / observed - 1.0),
            each[0].std_of(q).unwrap(),
            each[1].std_of(q).unwrap()
        );
        assert!((predicted / observed - 1.0).abs() <= 0.15, "{q:?}");
        assert!(each.iter().all(|e| predicted < e.std_of(q).unwrap()));
    }
}

/// `granfit design` on the bundled steel-01: the text report names the predicted sd, `--json`
/// the document's keys; a bad option and a missing manifest are bad input (exit 2).
#[test]
fn the_command_line_reports_and_refuses_bad_input() {
    use std::process::Command;
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_granfit"))
            .arg("design")
            .args(args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .expect("run granfit")
    };
    let m = "data/paper/steel-01.toml";
    let text = run(&[m, "--alpha", "1.74", "--gamma", "-4.9"]);
    assert!(text.status.success());
    let out = String::from_utf8_lossy(&text.stdout);
    assert!(
        out.contains("predicted sd") && out.contains("identifiability"),
        "{out}"
    );
    let json = run(&[m, "--json", "--velocities", "1.77,1.04"]);
    assert!(json.status.success());
    let doc: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    for key in [
        "parameters",
        "correlation",
        "identifiability",
        "design",
        "per_velocity",
    ] {
        assert!(doc.get(key).is_some(), "{key}");
    }
    assert!(doc["parameters"][0]["budget"]["total"].as_f64().unwrap() > 0.0);
    let out = std::env::temp_dir().join(format!("granfit-design-out-{}", std::process::id()));
    let figures = run(&[m, "--out", out.to_str().unwrap()]);
    assert!(figures.status.success());
    for f in ["design-sensors", "design-velocity", "design-budget"] {
        for ext in ["svg", "png"] {
            let p = out.join(format!("{f}.{ext}"));
            assert!(
                std::fs::metadata(&p).is_ok_and(|m| m.len() > 1000),
                "{}",
                p.display()
            );
        }
    }
    let written: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("design.json")).unwrap()).unwrap();
    assert!(written.get("parameters").is_some());
    let _ = std::fs::remove_dir_all(&out);
    let strict = run(&[m, "--tolerance", "alpha=1e-4"]);
    let out = String::from_utf8_lossy(&strict.stdout);
    assert!(
        out.contains("warning: alpha is not determined to the stated tolerance"),
        "{out}"
    );
    for bad in [
        vec![m, "--tolerance", "beta=0.1"],
        vec![m, "--tolerance", "alpha"],
        vec![m, "--noise-rho", "1.5"],
        vec![m, "--alpha", "1.7"],
        vec!["no-such.toml"],
        vec![m, "--choose-sensors", "1"],
    ] {
        let o = run(&bad);
        assert_eq!(
            o.status.code(),
            Some(2),
            "{bad:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
}

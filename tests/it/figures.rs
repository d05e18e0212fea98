//! The validation figures on the bundled (synthetic) data: what they show is checked, not only
//! that they render.

use granfit::figures::Style;
use granfit::figures::*;
use granfit::io::load_manifest;
use granfit::io::synth::Truth;
use std::path::{Path, PathBuf};

fn manifest(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("data/paper")
        .join(format!("{name}.toml"))
}

fn out(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("figures");
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

/// Fig. 2d: log V against log F_m from the recorded arrival times has a slope near the
/// solitary wave's 1/6 (the paper measures 0.17). The pulses decay, so they are not exact
/// solitary waves; 0.015 allows for that and for the peak-time noise.
#[test]
fn velocity_slope_is_near_one_sixth() {
    for k in 1..=10 {
        let exp = load_manifest(&manifest(&format!("steel-{k:02}"))).unwrap();
        let (pts, slope) =
            pulse_velocities(&View::stated(&exp, granfit::Params::new(1.8, -5.0))).unwrap();
        assert_eq!(pts.len(), 7);
        let s = slope.unwrap();
        assert!((s - 1.0 / 6.0).abs() < 0.015, "steel-{k:02}: slope {s}");
    }
}

/// Fig. 2c: at the true parameters, every recorded peak agrees with the model within 4 of its
/// own error bars, and the error bars are the size 1 % noise implies for a parabola fit over
/// ~35 samples (σ/√35·c with c≈1.5: between 0.05 % and 1 % of the peak).
#[test]
fn peak_profile_agrees_with_the_truth() {
    let path = manifest("steel-05");
    let exp = load_manifest(&path).unwrap();
    let truth = Truth::load(&Truth::path_for_manifest(&path)).unwrap();
    let fig = peak_profile(&View::stated(&exp, truth.params())).unwrap();
    let model = fig.series.iter().find(|s| s.style == Style::Line).unwrap();
    let rec = fig
        .series
        .iter()
        .find(|s| matches!(s.style, Style::ErrorBars(_)))
        .unwrap();
    let Style::ErrorBars(bars) = &rec.style else {
        unreachable!()
    };
    for (&(b, f), &e) in rec.points.iter().zip(bars) {
        let m = model.points[b as usize - 1].1;
        assert!(
            e > 5e-4 * f && e < 1e-2 * f,
            "bead {b}: error bar {e} on {f}"
        );
        assert!(
            (f - m).abs() < 4.0 * e,
            "bead {b}: recorded {f} vs model {m} (± {e})"
        );
    }
    // Without a fit there is no covariance, and no band.
    assert!(!fig.series.iter().any(|s| matches!(s.style, Style::Band(_))));
    fig.save(&out("fm.svg")).unwrap();
    let svg = std::fs::read_to_string(out("fm.svg")).unwrap();
    for text in ["bead n", "peak force F_m (N)", "recording", "model"] {
        assert!(svg.contains(text), "missing '{text}'");
    }
}

/// The band of a fit's peak profile is the full covariance propagated linearly: for a fit of
/// (α, γ) alone it lies between the envelope of the models at the ±1 sd points along the
/// covariance's principal axes (|J e_k| √λ_k for the larger k) and √2 times that envelope
/// (√Σ_k (J e_k)² λ_k), where the model is linear over ±1 sd; 5 % allows for its curvature.
#[test]
fn peak_band_is_the_covariance_propagated() {
    use granfit::estimate::{fit_experiment, FitSettings, Readout};
    let exp = load_manifest(&manifest("steel-05")).unwrap();
    let fit = fit_experiment(&exp, &FitSettings::default()).unwrap();
    let view = View::of_fit(&exp, &fit);
    let mut sim = view.simulator().unwrap();
    let sd = peak_band(&view, &mut sim).unwrap().expect("a band");
    let line = model_peaks(&view, &mut sim, &view.readout).unwrap();
    let cov = fit.uncertainty.as_ref().unwrap().covariance;
    let m = nalgebra::Matrix2::new(cov[0][0], cov[0][1], cov[1][0], cov[1][1]);
    let eig = m.symmetric_eigen();
    let mut envelope = vec![0.0f64; line.len()];
    for k in 0..2 {
        let l = eig.eigenvalues[k].max(0.0).sqrt();
        let e = eig.eigenvectors.column(k);
        let theta = view.readout.params.theta().to_vec();
        for sign in [-1.0, 1.0] {
            let p = view
                .readout
                .params
                .with_theta(&[theta[0] + sign * l * e[0], theta[1] + sign * l * e[1]]);
            let peaks = model_peaks(
                &view,
                &mut sim,
                &Readout {
                    params: p,
                    ..view.readout.clone()
                },
            )
            .unwrap();
            for (n, (q, p0)) in peaks.iter().zip(&line).enumerate() {
                envelope[n] = envelope[n].max((q.1 - p0.1).abs());
            }
        }
    }
    for n in 8..line.len() {
        let (s, env) = (sd[n], envelope[n]);
        assert!(
            s >= 0.95 * env && s <= 1.05 * std::f64::consts::SQRT_2 * env,
            "bead {}: band sd {s} vs envelope {env}",
            n + 1
        );
    }
}

#[test]
fn traces_and_residuals_render() {
    let path = manifest("ptfe-03");
    let exp = load_manifest(&path).unwrap();
    let truth = Truth::load(&Truth::path_for_manifest(&path)).unwrap();
    let view = View::stated(&exp, truth.params());
    let models: Vec<_> = [granfit::Params::new(1.0, -1.56), truth.params()]
        .iter()
        .map(|p| view.readout.at(*p))
        .collect();
    let fig = traces_vs_models(&view, 40, &models).unwrap();
    assert_eq!(fig.series.len(), 3);
    fig.save(&out("ptfe-40.png")).unwrap();
    let res = residuals(&view).unwrap();
    // At the truth the residual is the noise: its RMS about each sensor's shift is close to
    // the stated σ.
    let mut all = Vec::new();
    for s in &res.series {
        let m = s.points.iter().map(|p| p.1).sum::<f64>() / s.points.len() as f64;
        all.extend(s.points.iter().map(|p| p.1 - m));
    }
    let rms = (all.iter().map(|r| r * r).sum::<f64>() / all.len() as f64).sqrt();
    assert!(
        (rms / truth.noise_sigma_n - 1.0).abs() < 0.05,
        "rms {rms} vs σ {}",
        truth.noise_sigma_n
    );
    res.save(&out("ptfe-res.svg")).unwrap();
    assert!(traces_vs_models(&view, 41, &models).is_err());
}

/// The work-precision figure of a small synthetic table (two methods, forward and with
/// sensitivities, three tolerances): both files are written and hold the whole figure — every
/// curve's legend entry, every marker and its rtol label — and lower errors are drawn lower.
#[test]
fn work_precision_figure_renders_every_marker() {
    use granfit::ode::Method;
    let mut rows = Vec::new();
    for (method, order, cost) in [(Method::Dopri5, 5.0, 1.0), (Method::Dop853, 8.0, 1.6)] {
        for (sensitivities, factor) in [(false, 1.0), (true, 1.8)] {
            for rtol in [1e-6, 1e-8, 1e-10] {
                rows.push(WorkPrecisionRow {
                    method,
                    sensitivities,
                    rtol,
                    median_ms: cost * factor * rtol.powf(-1.0 / order) / 10.0,
                    error: 50.0 * rtol,
                });
            }
        }
    }
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("work_precision");
    let _ = std::fs::remove_dir_all(&dir);
    let [svg, png] = save_work_precision(&rows, "synthetic work-precision", &dir).unwrap();
    let text = std::fs::read_to_string(&svg).unwrap();
    for label in [
        "DOPRI5, forward",
        "DOPRI5, forward + sensitivities",
        "DOP853, forward",
        "DOP853, forward + sensitivities",
        "median run time (ms)",
        "1e-6",
        "1e-8",
        "1e-10",
    ] {
        assert!(text.contains(label), "missing '{label}'");
    }
    // The rtol labels are the left-anchored texts (tick labels are anchored at their end).
    let notes: Vec<&str> = text
        .split("<text")
        .filter(|t| t.contains("text-anchor=\"start\""))
        .filter_map(|t| Some(t.split_once('>')?.1.split_once("</text>")?.0.trim()))
        .collect();
    for rtol in ["1e-6", "1e-8", "1e-10"] {
        let n = notes.iter().filter(|t| **t == rtol).count();
        assert_eq!(n, 4, "rtol {rtol}: one label per curve");
    }
    // The markers (radius 4) in drawing order: per curve, rtol 1e-6, 1e-8, 1e-10.
    let cy: Vec<f64> = text
        .split("<circle")
        .skip(1)
        .filter(|c| c.contains("r=\"4\""))
        .map(|c| {
            let v = c.split("cy=\"").nth(1).unwrap();
            v[..v.find('"').unwrap()].parse().unwrap()
        })
        .collect();
    assert_eq!(cy.len(), rows.len());
    for curve in cy.chunks(3) {
        assert!(curve[0] < curve[1] && curve[1] < curve[2], "{curve:?}");
    }
    let bytes = std::fs::read(&png).unwrap();
    assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"));
    // IHDR: width and height as big-endian u32 at bytes 16..24.
    let dim = |i: usize| u32::from_be_bytes(bytes[i..i + 4].try_into().unwrap());
    assert_eq!((dim(16), dim(20)), (960, 640));
    // A blank 960 × 640 PNG compresses to a few kB; text, curves and markers take far more.
    assert!(bytes.len() > 20_000, "PNG of {} bytes", bytes.len());
}

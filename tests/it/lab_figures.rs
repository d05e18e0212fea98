//! The figures of a lab recording fitted with its nuisances (gains, impact velocity, RC
//! constant and trigger offset) draw the model as the sensors read it: the residual figure is
//! the fit's own residual, the traces' model is the fit's reading, the recorded peaks are
//! calibrated by the fitted gains, and the titles say what was fitted.

use crate::fit_support::lab::Lab;
use granfit::chain::simulate::{SimSettings, Simulator};
use granfit::estimate::fit::{FitProblem, Member};
use granfit::estimate::{fit_experiment, FitSettings, ParameterSettings, Readout, Target};
use granfit::figures::{peak_profile, residuals, traces_vs_models, Style, View};

/// A steel recording with every impairment: gains 3 % (sd stated), the stated velocity 2 % off
/// (sd stated), an RC of 1 ms stated as 0.9 ± 0.2 ms, a 0.4 µs trigger offset, baselines and
/// AR(1) noise; fitted with its trigger offset.
fn lab_fit() -> (
    granfit::io::Experiment,
    granfit::estimate::FitReport,
    FitSettings,
) {
    let lab = Lab {
        velocity_error: -0.02,
        velocity_sd_rel: Some(0.02),
        gain_sd: 0.03,
        gain_sd_stated: Some(0.03),
        rc_true_us: Some(1000.0),
        rc_stated_us: Some(900.0),
        rc_sd_us: Some(200.0),
        trigger_us: 0.4,
        baseline_sigmas: (3.0, 2.0),
        rho: 0.8,
        ..Lab::steel()
    };
    let settings = FitSettings {
        parameters: ParameterSettings {
            fit_trigger: true,
            ..Default::default()
        },
        ..Default::default()
    };
    let (exp, _) = lab.recording(18);
    let fit = fit_experiment(&exp, &settings).expect("fit");
    (exp, fit, settings)
}

/// The residual figure's data are the fit's residuals at its end point: the point rebuilt from
/// the report (its parameter vector over its layout, the rows in noise units as the fit had
/// them) has the report's cost, and each sensor's series is recording − reading of that point
/// at its window's samples (model time), to rounding. The traces' model, simulated on the
/// recording's own samples, agrees with the same reading to the interpolation error of the fit's
/// node grid (four-point Lagrange on nodes 1/15 of a rise time apart: ≲ 1e-4 of the peak).
#[test]
fn the_residual_figure_is_the_fits_residual() {
    let (exp, fit, settings) = lab_fit();
    let mut target = Target::new(&exp, &settings.objective).unwrap();
    assert!(fit.noise_units, "the lab fit has priors");
    let sd: Vec<f64> = fit.noise[0].iter().map(|n| n.long_run_sd()).collect();
    target.scale_to_noise(&sd);
    let sim = Simulator::new(&exp.scene(), SimSettings::default()).unwrap();
    let member = Member {
        target: target.clone(),
        evaluator: Box::new(sim),
    };
    let problem = FitProblem::new(vec![member], fit.parameters.clone());
    let point = problem.point(&fit.x, settings.solver.final_rtol).unwrap();
    assert!(
        (point.cost - fit.cost).abs() <= 1e-9 * fit.cost,
        "rebuilt cost {} vs the fit's {}",
        point.cost,
        fit.cost
    );
    let readings = &point.members[0].1.readings;
    let view = View::of_fit(&exp, &fit);
    let t0 = fit.trigger_offset().unwrap().value;
    let fig = residuals(&view).unwrap();
    assert_eq!(fig.series.len(), target.sensors.len());
    for ((series, s), model) in fig.series.iter().zip(&target.sensors).zip(readings) {
        assert_eq!(series.points.len(), s.times_us.len());
        let peak = s.peak.value;
        let shift = series.points[0].1 - (s.force[0] - model[0]);
        for (k, &(t, v)) in series.points.iter().enumerate() {
            assert!((t - (s.times_us[k] + t0)).abs() < 1e-9);
            let r = s.force[k] - model[k];
            assert!(
                (v - shift - r).abs() <= 1e-9 * peak,
                "bead {} sample {k}: figure {} vs the fit's residual {r}",
                s.bead,
                v - shift
            );
        }
        // The traces' model at the same samples.
        let trace = traces_vs_models(&view, s.bead, std::slice::from_ref(&view.readout)).unwrap();
        let line = &trace.series[1];
        let mut compared = 0;
        for (k, &t) in s.times_us.iter().enumerate() {
            let at = t + t0;
            if let Some(p) = line.points.iter().find(|p| (p.0 - at).abs() < 1e-9) {
                assert!(
                    (p.1 - model[k]).abs() <= 1e-4 * peak,
                    "bead {} at {at} µs: trace model {} vs the fit's reading {}",
                    s.bead,
                    p.1,
                    model[k]
                );
                compared += 1;
            }
        }
        assert!(
            compared > s.times_us.len() / 2,
            "bead {}: {compared} samples",
            s.bead
        );
    }
}

/// The ideal model at the stated velocity, without gains, RC or trigger offset, is not the
/// fit's reading: the check above would fail for a figure that drew it (its residual at the
/// pulse is many times the noise).
#[test]
fn the_stated_model_is_not_the_fits_reading() {
    let (exp, fit, settings) = lab_fit();
    let target = Target::new(&exp, &settings.objective).unwrap();
    let view = View::of_fit(&exp, &fit);
    let ideal = Readout {
        velocity_m_s: granfit::estimate::fit::readout::Nuisance::stated(
            exp.chain.impact_velocity_m_s,
        ),
        trigger_us: None,
        rc_us: None,
        gains: vec![],
        ..view.readout.clone()
    };
    // The largest gap over every sensor's trace.
    let mut gap = 0.0f64;
    for s in &target.sensors {
        let fitted = traces_vs_models(&view, s.bead, std::slice::from_ref(&view.readout)).unwrap();
        let stated = traces_vs_models(&view, s.bead, std::slice::from_ref(&ideal)).unwrap();
        let g = fitted.series[1]
            .points
            .iter()
            .zip(&stated.series[1].points)
            .map(|(a, b)| (a.1 - b.1).abs())
            .fold(0.0, f64::max);
        println!("bead {}: gap {g:.3} N", s.bead);
        gap = gap.max(g);
    }
    let noise = fit.noise[0].iter().map(|n| n.sd_n).fold(0.0, f64::max);
    assert!(gap > 5.0 * noise, "gap {gap} N vs noise {noise} N");
}

/// The peak profile of the lab fit: the recorded peaks divided by the fitted gains agree with
/// the calibrated model within 4 of their error bars (noise and gain sd); the band is drawn, at
/// least 2 % of the axis wide (exaggerated by the factor its label states); the subtitle says
/// which nuisances were fitted, with the stated velocity.
#[test]
fn the_peak_profile_is_calibrated_by_the_fitted_gains() {
    let (exp, fit, _) = lab_fit();
    let view = View::of_fit(&exp, &fit);
    let fig = peak_profile(&view).unwrap();
    let model = fig.series.iter().find(|s| s.style == Style::Line).unwrap();
    let rec = fig
        .series
        .iter()
        .find(|s| matches!(s.style, Style::ErrorBars(_)))
        .unwrap();
    assert!(rec.label.contains("fitted gain"), "{}", rec.label);
    let Style::ErrorBars(bars) = &rec.style else {
        unreachable!()
    };
    let gains = &fit.nuisances[0].gains;
    for (&(b, f), &e) in rec.points.iter().zip(bars) {
        let g = gains.iter().find(|(q, _)| *q == b as usize).unwrap().1;
        let sd_g = g.std.unwrap();
        // The gain's sd is in the bar.
        assert!(e >= f * sd_g / g.value * 0.999, "bead {b}: bar {e}");
        let m = model.points[b as usize - 1].1;
        assert!(
            (f - m).abs() < 4.0 * e,
            "bead {b}: {f} vs model {m} (± {e})"
        );
    }
    let band = fig
        .series
        .iter()
        .find(|s| matches!(s.style, Style::Band(_)))
        .expect("a band");
    let Style::Band(up) = &band.style else {
        unreachable!()
    };
    let top = model.points.iter().map(|p| p.1).fold(0.0, f64::max);
    let widest = band
        .points
        .iter()
        .zip(up)
        .map(|(lo, hi)| hi - lo.1)
        .fold(0.0, f64::max);
    assert!(widest >= 0.02 * top * 0.999, "band {widest} on {top}");
    assert_ne!(band.color, model.color);
    for what in ["v ", "gains", "RC", "t₀"] {
        assert!(fig.subtitle.contains(what), "{what}: {}", fig.subtitle);
    }
    assert!(fig.subtitle.contains("fitted"), "{}", fig.subtitle);
    assert!(
        fig.subtitle
            .contains(&format!("({} stated)", exp.chain.impact_velocity_m_s)),
        "{}",
        fig.subtitle
    );
}

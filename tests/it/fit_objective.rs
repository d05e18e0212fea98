//! The objective: unbiased peaks, the paper's D and Δ_n as defined, and the Jacobian of the
//! least-squares form against finite differences.

use crate::fit_support;

use fit_support::{add_noise, synth};
use granfit::chain::material::Material;
use granfit::estimate::objective::{
    find_pulse, parabola_peak, ObjectiveSettings, PeakRule, Target,
};
use granfit::LawParam;
use granfit::{Params, SimSettings, Simulator};

const STEEL: (f64, f64) = (1.81, -5.58);

#[test]
fn parabola_peak_is_exact_on_a_parabola_and_linear_in_the_samples() {
    let t: Vec<f64> = (0..101).map(|i| i as f64 * 0.2).collect();
    let y: Vec<f64> = t.iter().map(|x| 7.0 - 0.3 * (x - 10.13).powi(2)).collect();
    let p = parabola_peak(&t, &y, 50, 3.0).unwrap();
    assert!((p.value - 7.0).abs() < 1e-10, "{}", p.value);
    assert!((p.time_us - 10.13).abs() < 1e-9, "{}", p.time_us);
    // The weights reproduce the value and sum to one (a constant shift moves the peak by it).
    let v: f64 = p
        .weights
        .iter()
        .enumerate()
        .map(|(j, w)| w * y[p.first + j])
        .sum();
    assert!((v - p.value).abs() < 1e-9);
    assert!((p.weights.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    // An upward parabola has no peak.
    let up: Vec<f64> = y.iter().map(|v| -v).collect();
    assert!(parabola_peak(&t, &up, 50, 3.0).is_none());
}

/// Mean relative error of the peak estimate (and of the raw sample maximum) over `reps` noise
/// realisations, per sensor.
fn peak_bias(
    material: Material,
    v: f64,
    p: Params,
    rel_to_own_peak: bool,
    reps: u64,
) -> Vec<(usize, f64, f64)> {
    let (clean, truth) = synth("bias", material, v, p, 0.0, 1);
    let tr = clean.traces.as_ref().unwrap();
    let rule = PeakRule::default();
    let mut out = Vec::new();
    for (k, (bead, y)) in tr.iter().enumerate() {
        // The continuous peak of the clean trace: 3-point parabola at the top sample.
        let i = (1..y.len() - 1).fold(1, |b, i| if y[i] > y[b] { i } else { b });
        let true_peak =
            y[i] + (y[i + 1] - y[i - 1]).powi(2) / (8.0 * (2.0 * y[i] - y[i - 1] - y[i + 1]));
        assert!((true_peak / truth.sensors[k].clean_peak_n - 1.0).abs() < 1e-3);
        let sigma = 0.01
            * if rel_to_own_peak {
                true_peak
            } else {
                truth.clean_peak_n
            };
        let (mut est, mut raw) = (0.0, 0.0);
        for r in 0..reps {
            let noisy = add_noise(&clean, sigma, 0.0, 1000 + r);
            let yn = noisy
                .traces
                .as_ref()
                .unwrap()
                .column(bead)
                .unwrap()
                .to_vec();
            let pulse = find_pulse(&tr.time_us, &yn, &rule).unwrap();
            est += pulse.peak.value / true_peak - 1.0;
            raw += yn.iter().cloned().fold(f64::MIN, f64::max) / true_peak - 1.0;
        }
        out.push((bead, est / reps as f64, raw / reps as f64));
    }
    out
}

#[test]
fn peak_estimate_bias_is_below_0_2_percent_at_1_percent_noise() {
    // σ = 1 % of each sensor's own peak (steel), and 1 % of the experiment's largest peak
    // (the synthetic data's convention: up to 2.5 % of the smallest pulse), and PTFE's slow
    // pulses; 400 realisations each.
    for (material, p, own) in [
        (Material::steel(), Params::new(STEEL.0, STEEL.1), true),
        (Material::steel(), Params::new(STEEL.0, STEEL.1), false),
        (Material::ptfe(), Params::new(1.68, -1.56), false),
    ] {
        let name = material.name.clone();
        for (bead, bias, raw) in peak_bias(material, 1.55, p, own, 400) {
            println!(
                "{name} (σ = 1 % of {}) bead {bead}: peak bias {:+.3} %, raw max {:+.2} %",
                if own { "own peak" } else { "largest peak" },
                100.0 * bias,
                100.0 * raw
            );
            assert!(
                bias.abs() < 0.002,
                "{name} bead {bead}: mean peak bias {:.3} % (raw max {:.2} %)",
                100.0 * bias,
                100.0 * raw
            );
            // The raw maximum would fail the same test: it is biased by about 2σ.
            assert!(
                raw > 0.008,
                "{name} bead {bead}: raw-max bias only {:.3} %",
                100.0 * raw
            );
        }
    }
}

fn steel_target(noise: f64) -> (granfit::io::Experiment, Target) {
    let (e, _) = synth(
        "steel",
        Material::steel(),
        1.77,
        Params::new(STEEL.0, STEEL.1),
        noise,
        3,
    );
    let t = Target::new(&e, &ObjectiveSettings::default()).unwrap();
    (e, t)
}

#[test]
fn paper_d_and_delta_follow_their_definitions() {
    let (e, target) = steel_target(0.0);
    let mut sim = Simulator::new(
        &e.scene(),
        SimSettings {
            rtol: 1e-10,
            ..Default::default()
        },
    )
    .unwrap();
    let at_truth = sim
        .run(Params::new(STEEL.0, STEEL.1), &target.request)
        .unwrap();
    let m = target.paper_metrics(&at_truth);
    assert!(m.d < 1e-4, "D at the truth of a clean recording: {}", m.d);
    for (b, d) in &m.delta {
        assert!(*d < 1e-6, "Δ_{b} at the truth: {d}");
    }
    // Eq. (3) by hand for one sensor at another θ: (1/T) ∫ |s F_exp − F| dt / ∫ s F_exp dt.
    let off = sim.run(Params::new(1.5, -6.5), &target.request).unwrap();
    let m = target.paper_metrics(&off);
    let s = &target.sensors[3];
    let (_, fe, fnum) = m.peaks[3];
    let sc = fnum / fe;
    let tr = e.traces.as_ref().unwrap();
    // The simulation at the recorded times, directly.
    let req = granfit::Request {
        sensors: vec![s.bead],
        times_us: s.times_us.clone(),
        sensitivities: false,
        velocity_sensitivity: false,
        contacts: vec![],
    };
    let direct = sim.run(Params::new(1.5, -6.5), &req).unwrap();
    let y = tr.column(s.bead).unwrap();
    let i0 = tr.time_us.iter().position(|&t| t == s.times_us[0]).unwrap();
    let (mut num, mut den) = (0.0, 0.0);
    for k in 0..s.times_us.len() - 1 {
        let h = s.times_us[k + 1] - s.times_us[k];
        let a = (sc * y[i0 + k] - direct.force[(k, 0)]).abs();
        let b = (sc * y[i0 + k + 1] - direct.force[(k + 1, 0)]).abs();
        num += 0.5 * h * (a + b);
        den += 0.5 * h * sc * (y[i0 + k] + y[i0 + k + 1]);
    }
    let t_len = s.times_us.last().unwrap() - s.times_us[0];
    let by_hand = num / den / t_len;
    let (_, reported) = m.delta[3];
    assert!(
        (reported / by_hand - 1.0).abs() < 1e-3,
        "Δ: reported {reported}, by hand {by_hand}"
    );
    // D by hand: mean |F̂_exp − F_num| / mean F̂_exp.
    let fbar = m.peaks.iter().map(|p| p.1).sum::<f64>() / m.peaks.len() as f64;
    let d = m.peaks.iter().map(|p| (p.1 - p.2).abs()).sum::<f64>() / m.peaks.len() as f64 / fbar;
    assert!((m.d - d).abs() < 1e-12);

    // A recording 10 % too strong: D = 0.1/1.1, Δ unchanged (the recording is rescaled).
    let mut strong = e.clone();
    for c in &mut strong.traces.as_mut().unwrap().forces {
        c.iter_mut().for_each(|v| *v *= 1.1);
    }
    let t2 = Target::new(&strong, &ObjectiveSettings::default()).unwrap();
    let m2 = t2.paper_metrics(&at_truth);
    assert!(
        (m2.d - 0.1 / 1.1).abs() < 2e-4,
        "D of a 10 % gain: {}",
        m2.d
    );
    for (b, d) in &m2.delta {
        assert!(*d < 1e-6, "Δ_{b} of a 10 % gain: {d}");
    }
}

#[test]
fn jacobian_matches_finite_differences() {
    let (e, target) = steel_target(0.01);
    let mut sim = Simulator::new(
        &e.scene(),
        SimSettings {
            rtol: 1e-11,
            ..Default::default()
        },
    )
    .unwrap();
    let p0 = Params::new(1.6, -5.0);
    let ev = target.evaluate(&sim.run(p0, &target.request).unwrap());
    let j = ev.jacobian.clone().unwrap();
    let fwd = target.forward_request();
    for k in 0..2 {
        let h = 1e-4 * if k == 0 { 1.0 } else { 5.0 };
        let shift = |d: f64| {
            if k == 0 {
                Params::new(p0.value(LawParam::Alpha) + d, p0.value(LawParam::Gamma))
            } else {
                Params::new(p0.value(LawParam::Alpha), p0.value(LawParam::Gamma) + d)
            }
        };
        let rp = target.evaluate(&sim.run(shift(h), &fwd).unwrap()).residuals;
        let rm = target
            .evaluate(&sim.run(shift(-h), &fwd).unwrap())
            .residuals;
        let fd = (rp - rm) / (2.0 * h);
        let col = j.column(k);
        // Sensitivities are accurate to ~1e-3 near contact switches: compare the whole column
        // and the gradient of the (smooth) objective.
        let err = (&fd - col).norm() / fd.norm();
        assert!(err < 1e-2, "Jacobian column {k}: relative error {err:.2e}");
        let (g_fd, g) = (fd.dot(&ev.residuals), col.dot(&ev.residuals));
        assert!(
            (g - g_fd).abs() <= 1e-2 * g_fd.abs(),
            "gradient {k}: {g} vs FD {g_fd}"
        );
    }
}

#[test]
fn windows_follow_the_rule_and_sampling_is_interpolated_accurately() {
    let (e, target) = steel_target(0.01);
    for s in &target.sensors {
        let tau = s.rise_time_us;
        assert!(tau > 5.0 && tau < 12.0, "steel half-rise time {tau}");
        let (a, b) = s.window_us;
        assert!((s.peak.time_us - a - 3.0 * tau).abs() < 0.3, "lead");
        let len = 100f64.max(10.0 * tau);
        let end = e.traces.as_ref().unwrap().time_us.last().copied().unwrap();
        assert!(
            (b - a - len).abs() < 0.3 || (b - end).abs() < 1e-9,
            "length {}",
            b - a
        );
    }
    // Fewer simulated samples than recorded ones (every 2nd for steel), and the interpolation
    // is accurate.
    let every = Target::new(
        &e,
        &ObjectiveSettings {
            sample_step_rise_times: 0.0,
            ..Default::default()
        },
    )
    .unwrap();
    let (n, n_all) = (target.request.times_us.len(), every.request.times_us.len());
    assert!(
        2 * n <= n_all + 16,
        "{n} simulated times for {n_all} recorded ones"
    );
    let mut sim = Simulator::new(
        &e.scene(),
        SimSettings {
            rtol: 1e-9,
            ..Default::default()
        },
    )
    .unwrap();
    let p = Params::new(STEEL.0, STEEL.1);
    let a = target.evaluate(&sim.run(p, &target.request).unwrap());
    let b = every.evaluate(&sim.run(p, &every.request).unwrap());
    let d = (&a.residuals - &b.residuals).amax();
    assert!(d < 5e-5, "interpolated residuals differ by {d:.2e}");
}

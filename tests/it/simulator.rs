//! Physics and numerics of the simulator, against known solutions and the reference figures of
//! the model document, `docs/model.md` (independent scipy DOP853 solves; see [`reference`]).

use crate::reference;

use granfit::chain::material::Material;
use granfit::chain::model::Chain;
use granfit::chain::scene::Bead;
use granfit::chain::simulate::SimError;
use granfit::*;
use reference::*;

fn tight() -> SimSettings {
    SimSettings {
        rtol: 1e-12,
        ..Default::default()
    }
}

fn peak(col: &[f64], times: &[f64]) -> (f64, f64) {
    let (i, &m) = col
        .iter()
        .enumerate()
        .fold((0, &f64::MIN), |a, (i, v)| if v > a.1 { (i, v) } else { a });
    (m, times[i])
}

/// Peak value and time by a parabola through the largest sample and its neighbours.
fn peak_refined(col: &[f64], times: &[f64]) -> (f64, f64) {
    let (_, t) = peak(col, times);
    let i = times.iter().position(|&x| x == t).unwrap();
    let (a, b, c) = (col[i - 1], col[i], col[i + 1]);
    let dt = times[i + 1] - times[i];
    let den = a - 2.0 * b + c;
    let off = 0.5 * (a - c) / den;
    (b - 0.25 * (a - c) * off, times[i] + off * dt)
}

#[test]
fn reference_figures_gamma_zero() {
    let scene = Scene::paper(Material::steel(), 70, 1.77);
    let mut req = Request::grid(vec![40], 400.0, 0.2, false);
    req.contacts = vec![20, 40, 50];
    let sim = simulate(&scene, Params::new(1.0, 0.0), &req, tight()).unwrap();
    let t = &sim.times_us;
    let c = |j: usize| {
        sim.contact_force
            .column(j)
            .iter()
            .copied()
            .collect::<Vec<_>>()
    };
    // docs/model.md: 93.45 N contact peak in the bulk, 66.11 N sensor peak, on its 0.2 µs grid
    // (printed to 4 figures).
    // The converged peak is 93.4656 N at every bulk contact; a 0.2 µs grid maximum falls
    // below the true peak by up to ½|F''|(0.1 µs)² ≈ 0.02 N depending on the grid's phase,
    // which is the reference's last-figure uncertainty.
    let (f40, _) = peak_refined(&c(1), t);
    assert!(
        f40 > UNDAMPED_CONTACT_PEAK_N - 0.006 && f40 < UNDAMPED_CONTACT_PEAK_N + 0.02,
        "contact peak {f40}"
    );
    let (s40, _) = peak(&sim.column(40).unwrap(), t);
    assert!(
        (s40 - UNDAMPED_SENSOR_PEAK_N).abs() < 0.006,
        "sensor peak {s40}"
    );
    let (_, t20) = peak_refined(&c(0), t);
    let (_, t50) = peak_refined(&c(2), t);
    let speed = 30.0 * 2.0 * 2.38 / (t50 - t20) * 1e3; // mm/µs → m/s
                                                       // The reference times its peaks on a 0.2 µs grid: ±0.2 µs on a 194.6 µs transit is
                                                       // ±0.75 m/s.
    assert!(
        (speed - UNDAMPED_WAVE_SPEED_M_S).abs() < 0.8,
        "wave speed {speed} m/s"
    );
}

#[test]
fn reference_figures_dissipative() {
    let scene = Scene::paper(Material::steel(), 70, 1.77);
    let req = Request::grid(PAPER_SENSORS.to_vec(), 520.0, 0.2, false);
    let sim = simulate(
        &scene,
        Params::new(1.81, -5.58),
        &req,
        SimSettings::default(),
    )
    .unwrap();
    let (peaks, times) = (DISSIPATIVE_PEAKS_N, DISSIPATIVE_PEAK_TIMES_US);
    for (j, &b) in PAPER_SENSORS.iter().enumerate() {
        let (m, t) = peak(&sim.column(b).unwrap(), &sim.times_us);
        // Figures are printed to 0.01 N; the grid maximum is compared with the grid maximum.
        assert!(
            (m - peaks[j]).abs() < 0.006,
            "bead {b}: peak {m} vs {}",
            peaks[j]
        );
        // Times are printed rounded to the µs.
        assert!(
            (t - times[j]).abs() <= 0.5,
            "bead {b}: time {t} vs {}",
            times[j]
        );
    }
}

/// Nesterenko's long-wave soliton speed for the measured contact peak, and the exact
/// `V ∝ F_m^{1/6}` scaling of the undamped chain without precompression.
#[test]
fn wave_speed_follows_nesterenko() {
    let mat = Material::steel();
    let (r, e, nu) = (2.38, mat.young_n_mm2(), mat.poisson);
    let rho = mat.density_g_mm3();
    let mut logs = Vec::new();
    for v in [0.3, 0.6, 1.0, 1.77, 3.0] {
        let scene = Scene::uniform(mat.clone(), 60, r, false, v);
        // The wave speed scales as v^{1/5} (734 m/s at 1.77 m/s): record until it has passed
        // contact 50 with a margin.
        let until = 1.3 * 55.0 * 2.0 * r / (734.0 * (v / 1.77f64).powf(0.2)) * 1e3;
        let mut req = Request::grid(vec![], until, 0.05, false);
        req.contacts = vec![20, 50];
        let sim = simulate(&scene, Params::new(1.0, 0.0), &req, tight()).unwrap();
        let col = |j: usize| {
            sim.contact_force
                .column(j)
                .iter()
                .copied()
                .collect::<Vec<_>>()
        };
        let (f20, t20) = peak_refined(&col(0), &sim.times_us);
        let (_, t50) = peak_refined(&col(1), &sim.times_us);
        let speed = 30.0 * 2.0 * r / (t50 - t20) * 1e3; // m/s
                                                        // V_s = 0.6802 [2E / (a ρ^{3/2} (1-ν²))]^{1/3} F_m^{1/6}, a = 2R; in g-mm-ms units
                                                        // the result is in mm/ms = m/s.
        let a = 2.0 * r;
        let nest = 0.6802
            * (2.0 * e / (a * rho.powf(1.5) * (1.0 - nu * nu))).powf(1.0 / 3.0)
            * f20.powf(1.0 / 6.0);
        assert!(
            (speed / nest - 1.0).abs() < 0.02,
            "v {v}: {speed} vs Nesterenko {nest}"
        );
        logs.push((f20.ln(), speed.ln()));
    }
    // Least-squares slope of log V against log F_m.
    let n = logs.len() as f64;
    let (mx, my) = (
        logs.iter().map(|p| p.0).sum::<f64>() / n,
        logs.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxy: f64 = logs.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = logs.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let slope = sxy / sxx;
    assert!((slope - 1.0 / 6.0).abs() < 0.005, "slope {slope}");
}

#[test]
fn energy_conserved_without_dissipation() {
    for wall in [true, false] {
        let scene = Scene::uniform(Material::steel(), 30, 2.38, wall, 1.5);
        let chain = Chain::new(&scene).unwrap();
        let e0 = chain.energy(&chain.initial_state(2), 2);
        // Through the reflection at the wall and back.
        let req = Request::grid(vec![5], 400.0, 1.0, false);
        let sim = simulate(&scene, Params::new(1.8, 0.0), &req, tight()).unwrap();
        let e1 = chain.energy(&sim.final_state, 2);
        assert!(((e1 - e0) / e0).abs() < 1e-8, "wall {wall}: {e0} -> {e1}");
    }
}

#[test]
fn energy_decreases_with_dissipation() {
    let scene = Scene::paper(Material::steel(), 30, 1.5);
    let chain = Chain::new(&scene).unwrap();
    let mut last = chain.energy(&chain.initial_state(2), 2);
    for until in [50.0, 100.0, 150.0, 200.0] {
        let req = Request::grid(vec![5], until, 1.0, false);
        let sim = simulate(&scene, Params::new(1.5, -5.0), &req, tight()).unwrap();
        let e = chain.energy(&sim.final_state, 2);
        assert!(e < last, "energy rose to {e} at {until} µs");
        last = e;
    }
}

#[test]
fn momentum_conserved_for_linear_dashpots_without_wall() {
    let scene = Scene::uniform(Material::brass(), 25, 2.38, false, 1.2);
    let chain = Chain::new(&scene).unwrap();
    let p0 = chain.momentum(&chain.initial_state(2), 2);
    let req = Request::grid(vec![3], 250.0, 1.0, false);
    let sim = simulate(&scene, Params::new(1.0, -8.0), &req, SimSettings::default()).unwrap();
    let p1 = chain.momentum(&sim.final_state, 2);
    // Explicit Runge–Kutta methods preserve linear invariants up to rounding.
    assert!(((p1 - p0) / p0).abs() < 1e-12, "{p0} -> {p1}");
}

/// Skipping beads at rest and in free flight changes nothing beyond the front threshold.
#[test]
fn skipping_matches_full_integration() {
    let scene = Scene::paper(Material::steel(), 70, 1.55);
    let req = Request::grid(PAPER_SENSORS.to_vec(), 560.0, 0.2, true);
    let p = Params::new(1.74, -4.9);
    let full = SimSettings {
        skip_inactive: false,
        sensitivities_in_error_control: true,
        ..tight()
    };
    let a = simulate(
        &scene,
        p,
        &req,
        SimSettings {
            sensitivities_in_error_control: true,
            ..tight()
        },
    )
    .unwrap();
    let b = simulate(&scene, p, &req, full).unwrap();
    assert!(a.relative_error(&b) < 1e-8);
    for (x, y) in [
        (a.dforce_d(LawParam::Alpha), b.dforce_d(LawParam::Alpha)),
        (a.dforce_d(LawParam::Gamma), b.dforce_d(LawParam::Gamma)),
    ] {
        let (x, y) = (x.unwrap(), y.unwrap());
        assert!(
            (x - y).norm() < 1e-6 * y.norm(),
            "{:e}",
            (x - y).norm() / y.norm()
        );
    }

    assert!(
        a.stats.bead_evals < b.stats.bead_evals / 2,
        "{:?} vs {:?}",
        a.stats,
        b.stats
    );
}

/// ∂F/∂θ from the sensitivity equations (with their jumps at contact switches) against finite
/// differences of tight solves, through contact openings and closings and the reflection at
/// the wall. The difference quotient is the 4-point stencil (truncation O(h⁴)); h = 2e-3 (×|γ|
/// for γ, ÷|γ| up to 1e-2 for α when |γ| < 1) keeps the adaptive solver's step-sequence noise
/// (~4e-8 N / h, measured) below 1e-5 of ∂F/∂θ even at γ = -0.2, where ∂F/∂α is small.
#[test]
fn sensitivities_match_finite_differences() {
    let scene = Scene::paper(Material::steel(), 20, 1.6);
    let req = Request::grid(vec![3, 8, 15, 20], 220.0, 0.2, true);
    let fwd = Request {
        sensitivities: false,
        ..req.clone()
    };
    let (settings, exact) = fd_settings();
    for (a, g) in [
        (1.0, -5.0),
        (1.02, -3.0),
        (1.81, -5.58),
        (1.5, -0.2),
        (2.2, -40.0),
    ] {
        let sim = simulate(&scene, Params::new(a, g), &req, settings).unwrap();
        for (which, analytic) in [
            (0, sim.dforce_d(LawParam::Alpha).unwrap().clone()),
            (1, sim.dforce_d(LawParam::Gamma).unwrap().clone()),
        ] {
            // ∂F/∂α ∝ γ: at small |γ| the solver noise (∝ 1/h) needs a longer α step; the
            // stencil's O(h⁴) truncation stays far below 1e-5 up to h = 1e-2.
            let h = if which == 0 {
                (2e-3 / g.abs().min(1.0)).min(1e-2)
            } else {
                2e-3 * g.abs().max(1.0)
            };
            let at = |d: f64| {
                let p = if which == 0 {
                    Params::new(a + d, g)
                } else {
                    Params::new(a, g + d)
                };
                simulate(&scene, p, &fwd, exact).unwrap().force
            };
            let fd = ((at(h) - at(-h)) * 8.0 - (at(2.0 * h) - at(-2.0 * h))) / (12.0 * h);
            let rel = (&fd - &analytic).norm() / analytic.norm();
            assert!(
                rel < 1e-5,
                "(α, γ) = ({a}, {g}), param {which}: relative error {rel:e}"
            );
        }
    }
}

/// ∂F/∂v_imp from the sensitivity equations (initial condition `s_v(0)` = the striker's unit
/// velocity, the same switch jumps as α and γ) against the 4-point central difference of tight
/// forward solves at v ± h, v ± 2h, through contact openings and closings and the reflection at
/// the wall: max |error| ≤ 1e-5 of the derivative's peak. At a sample within ~h |dτ/dv| of a
/// switch, F is only C¹ in v (the damping switches there), and the stencil's truncation is
/// O(h) instead of O(h⁴) (measured: max error 4e-3 of the peak at h = 1e-2 v, 3e-4 at
/// 3e-3 v, 1e-4 at 1e-3 v, 6e-7 at 3e-4 v for (1.5, −0.2)): h = 3e-4 v, with 1e-13 solves
/// keeping the step-sequence noise below that.
#[test]
fn velocity_sensitivity_matches_finite_differences() {
    let v = 1.6;
    let scene = Scene::paper(Material::steel(), 20, v);
    let mut req =
        Request::grid(vec![3, 8, 15, 20], 220.0, 0.2, true).with_velocity_sensitivity(true);
    req.contacts = (1..=21).collect();
    let fwd = Request {
        sensitivities: false,
        ..req.clone()
    };
    let (settings, exact) = fd_settings();
    let mut fd_sim = Simulator::new(&scene, exact).unwrap();
    for (a, g) in [(1.81, -5.58), (1.5, -0.2), (2.2, -40.0)] {
        let p = Params::new(a, g);
        let sim = simulate(&scene, p, &req, settings).unwrap();
        let analytic = sim.dforce_dvelocity.unwrap();
        let h = 3e-4 * v;
        let mut at = |d: f64| {
            fd_sim.set_impact_velocity(v + d).unwrap();
            fd_sim.run(p, &fwd).unwrap().force
        };
        let fd = ((at(h) - at(-h)) * 8.0 - (at(2.0 * h) - at(-2.0 * h))) / (12.0 * h);
        let rel = (&fd - &analytic).abs().max() / analytic.abs().max();
        assert!(rel < 1e-5, "(α, γ) = ({a}, {g}): relative error {rel:e}");
        // Switches were exercised: every contact closes as the wave arrives; count the
        // openings (a contact force back to 0 after the pulse).
        let cf = &sim.contact_force;
        let openings: usize = (0..cf.ncols())
            .map(|j| {
                (1..cf.nrows())
                    .filter(|&i| cf[(i - 1, j)] > 0.0 && cf[(i, j)] == 0.0)
                    .count()
            })
            .sum();
        assert!(openings > 0, "(α, γ) = ({a}, {g}): no contact opened");
        eprintln!(
            "velocity FD (α, γ) = ({a}, {g}): max error / peak = {rel:.2e}, {openings} openings"
        );
    }
}

/// Asking for ∂F/∂v_imp changes nothing else: the force and ∂F/∂α, ∂F/∂γ are bit-identical
/// (the default settings keep the sensitivities out of the error test, so the step sequence
/// is the state's).
#[test]
fn velocity_sensitivity_leaves_the_rest_unchanged() {
    let scene = Scene::paper(Material::steel(), 70, 1.55);
    let req = Request::grid(PAPER_SENSORS.to_vec(), 560.0, 0.2, true);
    let p = Params::new(1.74, -4.9);
    let mut sim = Simulator::new(&scene, SimSettings::default()).unwrap();
    let two = sim.run(p, &req).unwrap();
    let three = sim
        .run(p, &req.clone().with_velocity_sensitivity(true))
        .unwrap();
    assert!(two.dforce_dvelocity.is_none());
    assert_eq!(two.force, three.force);
    assert_eq!(
        two.dforce_d(LawParam::Alpha),
        three.dforce_d(LawParam::Alpha)
    );
    assert_eq!(
        two.dforce_d(LawParam::Gamma),
        three.dforce_d(LawParam::Gamma)
    );
    assert_eq!(two.stats, three.stats);
    let dv = three.dforce_dvelocity.unwrap();
    assert_eq!(dv.shape(), three.force.shape());
    // Without `sensitivities` the velocity flag asks for nothing.
    let fwd =
        Request::grid(PAPER_SENSORS.to_vec(), 560.0, 0.2, false).with_velocity_sensitivity(true);
    let f = sim.run(p, &fwd).unwrap();
    assert!(f.dforce_d(LawParam::Alpha).is_none() && f.dforce_dvelocity.is_none());
    assert_eq!(f.force, two.force);
}

/// The sensitivities do not depend on where the samples are or on what the simulator ran
/// before: the step sequence is the state's, switches inside steps without samples are located
/// on that step's own dense output, so a sparse request and a reused simulator read exactly
/// the values of a dense request on a fresh one.
#[test]
fn sensitivities_do_not_depend_on_sampling_or_history() {
    let scene = Scene::paper(Material::steel(), 30, 1.4);
    let p = Params::new(1.81, -5.58);
    let dense = Request::grid(vec![4, 17, 30], 300.0, 0.2, true).with_velocity_sensitivity(true);
    let every = 50; // a sample every 10 µs
    let sparse = Request {
        times_us: dense.times_us.iter().step_by(every).copied().collect(),
        ..dense.clone()
    };
    let reference = simulate(&scene, p, &dense, SimSettings::default()).unwrap();
    let mut sim = Simulator::new(&scene, SimSettings::default()).unwrap();
    // Runs of other block lengths first (forward, then (α, γ) only, on other grids).
    sim.run(p, &Request::grid(vec![5], 300.0, 1.0, false))
        .unwrap();
    sim.run(p, &Request::grid(vec![5], 300.0, 0.7, true))
        .unwrap();
    for run in [sim.run(p, &sparse).unwrap(), sim.run(p, &dense).unwrap()] {
        let step = if run.times_us.len() == sparse.times_us.len() {
            every
        } else {
            1
        };
        let rows: Vec<usize> = (0..run.times_us.len()).map(|i| i * step).collect();
        for (a, b) in [
            (&run.force, &reference.force),
            (
                run.dforce_d(LawParam::Alpha).unwrap(),
                reference.dforce_d(LawParam::Alpha).unwrap(),
            ),
            (
                run.dforce_d(LawParam::Gamma).unwrap(),
                reference.dforce_d(LawParam::Gamma).unwrap(),
            ),
            (
                run.dforce_dvelocity.as_ref().unwrap(),
                reference.dforce_dvelocity.as_ref().unwrap(),
            ),
        ] {
            for (k, &i) in rows.iter().enumerate() {
                for j in 0..a.ncols() {
                    assert_eq!(
                        a[(k, j)],
                        b[(i, j)],
                        "t = {} µs, sensor {j}",
                        reference.times_us[i]
                    );
                }
            }
        }
    }
}

/// Hertz scaling: without dissipation and precompression `F(t; λv) = λ^{6/5} F(λ^{1/5} t; v)`,
/// so `∂F/∂v = (1/v) [(6/5) F + (1/5) t ∂F/∂t]` for any α (`docs/model.md`, §8); ∂F/∂t by a
/// 4-point central difference (h = 1e-4 µs) of the same solve.
#[test]
fn velocity_sensitivity_follows_hertz_scaling() {
    for (wall, v, alpha) in [(true, 1.77, 1.81), (false, 0.9, 1.0)] {
        let scene = Scene::uniform(Material::steel(), 30, 2.38, wall, v);
        // F(t) is only C¹ where a contact opens or closes (F ∝ δ^{3/2}): the time stencil's
        // error there is O(h^{3/2}), amplified by t/(5v) — hence the short h.
        let h = 1e-4;
        let base: Vec<f64> = (1..=1000).map(|i| i as f64 * 0.3).collect();
        let times: Vec<f64> = base
            .iter()
            .flat_map(|&t| [t - 2.0 * h, t - h, t, t + h, t + 2.0 * h])
            .collect();
        let req = Request {
            sensors: vec![1, 10, 20, 30],
            times_us: times,
            sensitivities: true,
            velocity_sensitivity: true,
            contacts: vec![],
        };
        let sim = simulate(&scene, Params::new(alpha, 0.0), &req, tight()).unwrap();
        let dv = sim.dforce_dvelocity.as_ref().unwrap();
        let (mut worst, mut peak) = (0.0f64, 0.0f64);
        for j in 0..req.sensors.len() {
            for (k, &t) in base.iter().enumerate() {
                let f = |o: usize| sim.force[(5 * k + o, j)];
                let dfdt = (8.0 * (f(3) - f(1)) - (f(4) - f(0))) / (12.0 * h);
                let expected = (1.2 * f(2) + 0.2 * t * dfdt) / v;
                worst = worst.max((dv[(5 * k + 2, j)] - expected).abs());
                peak = peak.max(expected.abs());
            }
        }
        assert!(
            worst < 1e-6 * peak,
            "wall {wall}: max error {worst:e} of peak {peak:e}"
        );
        eprintln!(
            "Hertz scaling (wall {wall}): max error / peak = {:.2e}",
            worst / peak
        );
    }
}

/// `set_impact_velocity` runs the same simulator at another velocity exactly as a scene with
/// that velocity would; bad velocities are typed errors that keep the old one.
#[test]
fn impact_velocity_can_change_without_rebuilding() {
    let req = Request::grid(vec![5, 12], 150.0, 0.5, true).with_velocity_sensitivity(true);
    let p = Params::new(1.81, -5.58);
    let mut sim = Simulator::new(
        &Scene::paper(Material::steel(), 15, 1.2),
        SimSettings::default(),
    )
    .unwrap();
    assert_eq!(sim.impact_velocity(), 1.2);
    sim.set_impact_velocity(1.7).unwrap();
    assert_eq!(sim.impact_velocity(), 1.7);
    let a = sim.run(p, &req).unwrap();
    let b = simulate(
        &Scene::paper(Material::steel(), 15, 1.7),
        p,
        &req,
        SimSettings::default(),
    )
    .unwrap();
    assert_eq!(a.force, b.force);
    assert_eq!(a.dforce_dvelocity, b.dforce_dvelocity);
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let e = sim.set_impact_velocity(bad).unwrap_err();
        assert!(
            matches!(
                e,
                SimError::Scene(granfit::chain::scene::SceneError::BadVelocity(_))
            ),
            "{e:?}"
        );
        assert!(e.to_string().contains("impact velocity"), "{e}");
        assert_eq!(sim.impact_velocity(), 1.7);
    }
}

/// The global error of the adaptive solve tracks the tolerance (DOPRI5's tolerance
/// proportionality: slope ≈ 1 in log–log between 1e-7 and 1e-10).
#[test]
fn error_falls_with_tolerance() {
    let scene = Scene::paper(Material::steel(), 70, 1.55);
    let req = Request::grid(PAPER_SENSORS.to_vec(), 560.0, 0.2, false);
    let p = Params::new(1.74, -4.9);
    let reference = simulate(&scene, p, &req, SimSettings::reference()).unwrap();
    let err = |rtol: f64| {
        let s = simulate(
            &scene,
            p,
            &req,
            SimSettings {
                rtol,
                ..Default::default()
            },
        )
        .unwrap();
        s.relative_error(&reference)
    };
    let (e7, e10) = (err(1e-7), err(1e-10));
    let slope = (e7 / e10).log10() / 3.0;
    assert!(slope > 0.7 && slope < 1.3, "slope {slope}: {e7:e} {e10:e}");
    // The default tolerance meets the 1e-6 accuracy target on this scene.
    let e_default = err(SimSettings::default().rtol);
    assert!(e_default < 1e-6, "default error {e_default:e}");
}

fn check_finite_or_typed(scene: &Scene, p: Params, until: f64) {
    let sensors: Vec<usize> = [1, scene.n_beads() / 2, scene.n_beads()]
        .into_iter()
        .filter(|&b| b >= 1)
        .collect();
    let req = Request::grid(sensors, until, 1.0, true).with_velocity_sensitivity(true);
    let settings = SimSettings {
        rtol: 1e-6,
        max_steps: 200_000,
        ..Default::default()
    };
    match simulate(scene, p, &req, settings) {
        Ok(sim) => {
            assert!(sim.force.iter().all(|x| x.is_finite()));
            assert!(sim
                .dforce_d(LawParam::Alpha)
                .unwrap()
                .iter()
                .all(|x| x.is_finite()));
            assert!(sim
                .dforce_d(LawParam::Gamma)
                .unwrap()
                .iter()
                .all(|x| x.is_finite()));
            assert!(sim.dforce_dvelocity.unwrap().iter().all(|x| x.is_finite()));
        }
        Err(SimError::Integration { t_us, .. }) => assert!(t_us.is_finite()),
        Err(e) => panic!("unexpected error {e}"),
    }
}

#[test]
fn stress_parameters_and_scenes() {
    let steel = Material::steel();
    for &n in &[1usize, 2] {
        for &v in &[0.01, 10.0] {
            for &(a, g) in &[
                (0.5, -100.0),
                (3.0, -100.0),
                (0.5, 0.0),
                (1.0, -1e-3),
                (3.0, 0.0),
            ] {
                let scene = Scene::paper(steel.clone(), n, v);
                check_finite_or_typed(&scene, Params::new(a, g), 300.0);
            }
        }
    }
    let ptfe = Scene::paper(Material::ptfe(), 40, 1.0);
    for &(a, g) in &[(0.5, -100.0), (1.68, -1.56), (3.0, -100.0)] {
        check_finite_or_typed(&ptfe, Params::new(a, g), 800.0);
    }
    let steel_bead = Bead {
        material: steel.clone(),
        radius_mm: 2.38,
    };
    let ptfe_bead = Bead {
        material: Material::ptfe(),
        radius_mm: 2.38,
    };
    let dimer = Scene::periodic(steel_bead.clone(), &[steel_bead, ptfe_bead], 40, true, 1.0);
    for &(a, g) in &[(0.5, -100.0), (1.8, -5.0), (3.0, -50.0)] {
        check_finite_or_typed(&dimer, Params::new(a, g), 500.0);
    }
    let long = Scene::paper(steel, 1000, 10.0);
    check_finite_or_typed(&long, Params::new(1.8, -100.0), 100.0);
    check_finite_or_typed(&long, Params::new(0.5, -100.0), 100.0);
}

#[test]
fn bad_values_are_named_errors() {
    let scene = Scene::paper(Material::steel(), 10, 1.0);
    let req = Request::grid(vec![3], 50.0, 1.0, false);
    let e = simulate(&scene, Params::new(0.0, -1.0), &req, SimSettings::default()).unwrap_err();
    assert!(e.to_string().contains("alpha = 0"), "{e}");
    let e = simulate(
        &scene,
        Params::new(f64::NAN, -1.0),
        &req,
        SimSettings::default(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("alpha = NaN"), "{e}");
    let e = simulate(
        &scene,
        Params::new(1.0, f64::INFINITY),
        &req,
        SimSettings::default(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("gamma = inf"), "{e}");
    let bad = Request::grid(vec![11], 50.0, 1.0, false);
    let e = simulate(&scene, Params::new(1.0, -1.0), &bad, SimSettings::default()).unwrap_err();
    assert!(e.to_string().contains("sensor bead 11"), "{e}");
    let fast = Scene::paper(Material::steel(), 10, f64::NAN);
    let e = simulate(&fast, Params::new(1.0, -1.0), &req, SimSettings::default()).unwrap_err();
    assert!(e.to_string().contains("NaN"), "{e}");
    let unsorted = Request {
        times_us: vec![1.0, 3.0, 2.0],
        ..req.clone()
    };
    let e = simulate(
        &scene,
        Params::new(1.0, -1.0),
        &unsorted,
        SimSettings::default(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("2 µs"), "{e}");
    // Anti-dissipative γ > 0 is a valid parameter (`Params::validate` accepts any finite γ), but
    // the energy it feeds in blows the chain up: the integration fails with a typed error that
    // names its time and bead, not with NaN forces.
    let req = Request::grid(vec![3], 5000.0, 1.0, false);
    Params::new(1.0, 1e4).validate().unwrap();
    match simulate(
        &scene,
        Params::new(1.0, 1e4),
        &req,
        SimSettings {
            max_steps: 100_000,
            ..Default::default()
        },
    ) {
        Err(SimError::Integration { t_us, bead, .. }) => {
            assert!(t_us.is_finite() && t_us > 0.0 && t_us < 5000.0, "{t_us}");
            assert!(bead <= scene.n_beads(), "{bead}");
        }
        other => panic!("expected an integration error, got {other:?}"),
    }
}

/// A sensor's RC high-pass on a simulation: every column (force and sensitivities) filtered from
/// t = 0 exactly as `signal::highpass` filters it; a request that starts late is filtered from 0
/// through a lead-in grid, and agrees with the full grid's filter.
#[test]
fn run_through_rc_filters_force_and_sensitivities_from_zero() {
    let scene = Scene::paper(Material::steel(), 20, 1.5);
    let p = Params::new(1.81, -5.58);
    let tau = 800.0;
    let req = Request::grid(vec![4, 12], 200.0, 0.2, true).with_velocity_sensitivity(true);
    let mut sim = Simulator::new(&scene, SimSettings::default()).unwrap();
    let plain = sim.run(p, &req).unwrap();
    let rc = sim.run_through_rc(p, &req, tau).unwrap();
    for (raw, filtered) in [
        (&plain.force, &rc.force),
        (
            plain.dforce_d(LawParam::Alpha).unwrap(),
            rc.dforce_d(LawParam::Alpha).unwrap(),
        ),
        (
            plain.dforce_d(LawParam::Gamma).unwrap(),
            rc.dforce_d(LawParam::Gamma).unwrap(),
        ),
        (
            plain.dforce_dvelocity.as_ref().unwrap(),
            rc.dforce_dvelocity.as_ref().unwrap(),
        ),
    ] {
        for j in 0..raw.ncols() {
            let mut y: Vec<f64> = raw.column(j).iter().copied().collect();
            granfit::signal::highpass::filter_in_place(&req.times_us, tau, &mut y);
            let got: Vec<f64> = filtered.column(j).iter().copied().collect();
            assert_eq!(got, y);
        }
    }
    // The pulse's tail is negative after it passed bead 4.
    let last = rc.force[(rc.times_us.len() - 1, 0)];
    assert!(last < 0.0, "tail {last}");
    // Starting late (and with samples before impact): filtered from 0 all the same.
    let late_times: Vec<f64> = std::iter::once(-3.0)
        .chain((0..=500).map(|i| 100.0 + 0.2 * i as f64))
        .collect();
    let late = Request {
        times_us: late_times.clone(),
        ..req.clone()
    };
    let l = sim.run_through_rc(p, &late, tau).unwrap();
    assert_eq!(l.times_us, late_times);
    assert_eq!(
        l.force.row(0).iter().copied().collect::<Vec<_>>(),
        vec![0.0, 0.0]
    );
    for (k, &t) in late_times.iter().enumerate().skip(1) {
        let i = (t / 0.2).round() as usize;
        for j in 0..2 {
            assert!(
                (l.force[(k, j)] - rc.force[(i, j)]).abs() < 1e-9,
                "t {t}: {} vs {}",
                l.force[(k, j)],
                rc.force[(i, j)]
            );
        }
    }
    for bad in [0.0, -1.0, f64::NAN] {
        assert!(matches!(
            sim.run_through_rc(p, &req, bad),
            Err(SimError::Settings(_))
        ));
    }
}

fn granfit_cli(args: &[&str]) -> (i32, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_granfit"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// `granfit simulate --sensitivities` writes ∂F/∂α, ∂F/∂γ and ∂F/∂v columns named after the
/// beads; `--rc-us` reads them through the sensors' RC; a bad RC is exit 2 naming the flag.
#[test]
fn cli_simulate_writes_velocity_sensitivities_and_applies_rc() {
    let manifest = concat!(env!("CARGO_MANIFEST_DIR"), "/data/paper/steel-01.toml");
    let base = [
        "simulate",
        manifest,
        "--alpha",
        "1.81",
        "--gamma",
        "-5.58",
        "--sensors",
        "9,16",
        "--until-us",
        "120",
        "--sensitivities",
    ];
    let parse = |text: &str| -> (Vec<String>, Vec<Vec<f64>>) {
        let mut lines = text.lines();
        let header = lines
            .next()
            .unwrap()
            .split(',')
            .map(str::to_string)
            .collect();
        let rows = lines
            .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
            .collect();
        (header, rows)
    };
    let scene = Scene::paper(Material::steel(), 70, 1.77);
    let req = Request::grid(vec![9, 16], 120.0, 0.2, true).with_velocity_sensitivity(true);
    let p = Params::new(1.81, -5.58);
    let mut sim = Simulator::new(&scene, SimSettings::default()).unwrap();
    for rc in [None, Some("1000")] {
        let args: Vec<&str> = match rc {
            Some(t) => [&base[..], &["--rc-us", t]].concat(),
            None => base.to_vec(),
        };
        let (code, out, err) = granfit_cli(&args);
        assert_eq!(code, 0, "{err}");
        let (header, rows) = parse(&out);
        assert_eq!(
            header,
            [
                "time_us",
                "bead_9",
                "bead_16",
                "dalpha_bead_9",
                "dalpha_bead_16",
                "dgamma_bead_9",
                "dgamma_bead_16",
                "dvelocity_bead_9",
                "dvelocity_bead_16"
            ]
        );
        let lib = match rc {
            Some(_) => sim.run_through_rc(p, &req, 1000.0).unwrap(),
            None => sim.run(p, &req).unwrap(),
        };
        let dv = lib.dforce_dvelocity.unwrap();
        assert_eq!(rows.len(), lib.times_us.len());
        for (i, row) in rows.iter().enumerate() {
            assert_eq!(row[1], lib.force[(i, 0)]);
            assert_eq!(row[7], dv[(i, 0)]);
            assert_eq!(row[8], dv[(i, 1)]);
        }
    }
    for bad in ["0", "-5", "nan"] {
        let (code, _, err) = granfit_cli(&[&base[..], &["--rc-us", bad]].concat());
        assert_eq!(code, 2, "{err}");
        let shown = bad.parse::<f64>().unwrap(); // "nan" shows as NaN
        assert!(err.contains(&format!("--rc-us {shown}")), "{err}");
    }
}

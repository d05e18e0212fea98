//! The stiff regime α < 1 (the model document, `docs/model.md`, "Stiff regime"): the
//! Rosenbrock–W path against tight references, the stress cases of issue 12, sensitivities
//! against finite differences, and energy. No timing asserts (speed lives in
//! `benches/simulate.rs`, group `stiff`).

use granfit::chain::law::Law;
use granfit::chain::material::Material;
use granfit::chain::model::Chain;
use granfit::ode::StiffSolver;
use granfit::*;

fn bench_scene() -> (Scene, Request) {
    let scene = Scene::paper(Material::steel(), 70, 1.55);
    let req = Request::grid(vec![9, 16, 24, 31, 40, 50, 56, 63], 560.0, 0.2, false);
    (scene, req)
}

fn stiff_rtol(r: f64) -> SimSettings {
    SimSettings {
        stiff_rtol: Some(r),
        ..Default::default()
    }
}

/// The benchmark scene at (0.5, −100), default settings (the Rosenbrock–W path engages by
/// itself), against a rtol 1e-11 Rosenbrock–W reference without skipping, cross-checked with
/// DOPRI5 at rtol 1e-10 (also without skipping). Target ≤ 1e-5 of the peak; measured 8.6e-6
/// (2.2e-6 with the tangent slopes in the stage matrix, which fail on long chains:
/// `long_chain_matches_tight_reference`).
#[test]
fn benchmark_scene_matches_tight_references() {
    let (scene, req) = bench_scene();
    let p = Params::new(0.5, -100.0);
    let full = |s: SimSettings| SimSettings {
        skip_inactive: false,
        ..s
    };
    let reference = simulate(&scene, p, &req, full(stiff_rtol(1e-11))).unwrap();
    let explicit = SimSettings {
        stiff: StiffSolver::Never,
        rtol: 1e-10,
        ..Default::default()
    };
    let dopri = simulate(&scene, p, &req, full(explicit)).unwrap();
    // Two methods of different kind agree: the reference is good to well below the target.
    let cross = dopri.relative_error(&reference);
    assert!(cross < 2e-6, "DOPRI5 1e-10 vs ROS34PW2 1e-11: {cross:e}");
    let sim = simulate(&scene, p, &req, SimSettings::default()).unwrap();
    let err = sim.relative_error(&reference);
    assert!(err < 1e-5, "default settings: {err:e}");
    // The stiff path takes thousands of steps, where DOPRI5 took hundreds of thousands.
    assert!(sim.stats.accepted < 20_000, "{:?}", sim.stats);
    assert!(dopri.stats.accepted > 100 * sim.stats.accepted);
}

/// A long chain whose tail relaxes onto L = 0 behind the pulse: 1000 steel beads struck at
/// 5 m/s, (0.5, −100), sensors 10, 500, 999 until 3000 µs every 5 µs (the issue-12 stress case),
/// default settings against a rtol 1e-10 reference. Target ≤ 1e-5 of the peak; measured
/// 5.9e-6. With the tangent slopes in the stage matrix (before the secant) the default was
/// 1.1e-4 off, and its own rtol 1e-11 solve agrees with this reference to 4e-8 (two stage
/// matrices, one limit).
#[test]
fn long_chain_matches_tight_reference() {
    let scene = Scene::paper(Material::steel(), 1000, 5.0);
    let req = Request::grid(vec![10, 500, 999], 3000.0, 5.0, false);
    let p = Params::new(0.5, -100.0);
    let reference = simulate(&scene, p, &req, stiff_rtol(1e-10)).unwrap();
    let sim = simulate(&scene, p, &req, SimSettings::default()).unwrap();
    let err = sim.relative_error(&reference);
    assert!(err < 1e-5, "default settings: {err:e}");
    assert!(sim.stats.accepted < 5_000, "{:?}", sim.stats);
}

/// Steps of the stiff path at default settings (no timing: the step count bounds the work).
fn completes(scene: &Scene, p: Params, req: &Request) -> Simulation {
    let sim = simulate(scene, p, req, SimSettings::default()).unwrap();
    assert!(sim.force.iter().all(|x| x.is_finite()));
    assert!(sim.force.max() > 0.0);
    sim
}

/// The stress cases complete: 1000 beads at 5 m/s at (0.5, −100) and (0.3, −5), 5
/// beads at 0.01 m/s at (0.5, −100) (which stopped at 5 000 000 explicit steps).
#[test]
fn stress_cases_complete() {
    let long = Scene::paper(Material::steel(), 1000, 5.0);
    let req = Request::grid(vec![10, 500, 999], 3000.0, 5.0, false);
    for (a, g) in [(0.5, -100.0), (0.3, -5.0)] {
        let sim = completes(&long, Params::new(a, g), &req);
        assert!(sim.stats.accepted < 200_000, "({a}, {g}): {:?}", sim.stats);
    }
    let slow = Scene::paper(Material::steel(), 5, 0.01);
    let req = Request::grid(vec![1, 3, 5], 3000.0, 1.0, false);
    let sim = completes(&slow, Params::new(0.5, -100.0), &req);
    assert!(sim.stats.accepted < 200_000, "{:?}", sim.stats);
}

/// ∂F/∂θ (α, γ) and ∂F/∂v_imp of the stiff path against central differences of its own
/// forward solves, for both power laws, at rtol 1e-10.
///
/// Why the tolerances: the difference step (1e-4 relative) moves the step sequence, so each
/// forward solve carries its own error, ≈ 1e-9 of the peak here, i.e. ≈ 2e-5 of the
/// derivative's scale in the difference; the O(h²) truncation is far below. The forward
/// sensitivities themselves are the larger error: their equation's coefficient
/// `∂B/∂L = −γ α |L|^{α−1}` (`∂g/∂δ̇` for `contact`) is singular — integrably — at every zero
/// crossing of L (of δ̇), and a stage that lands near one samples the spike. Measured: laplacian
/// 8e-5 (α), 4e-6 (γ), 2e-5 (v); contact, whose every contact's rate crosses 0 at its peak
/// compression, 4.4e-3, 1.6e-4, 4.3e-3 — and it does not shrink with rtol. The bounds are 3×
/// those. This is why the fit keeps its finite-difference Jacobian below α = 1
/// (`estimate::problem::FD_BELOW_ALPHA`).
#[test]
fn sensitivities_match_finite_differences() {
    let scene = Scene::paper(Material::steel(), 20, 1.0);
    let req = Request::grid(vec![5, 12, 20], 220.0, 0.5, true).with_velocity_sensitivity(true);
    let fwd = Request {
        sensitivities: false,
        ..req.clone()
    };
    let settings = stiff_rtol(1e-10);
    for (law, theta, bounds) in [
        (Law::Laplacian, [0.5, -100.0], [3e-4, 2e-5, 1e-4]),
        (Law::Contact, [0.6, -20.0], [1.5e-2, 5e-4, 1.5e-2]),
    ] {
        let p = Params::of_law(law, &theta).unwrap();
        let sim = simulate(&scene, p, &req, settings).unwrap();
        let peak = sim.force.max();
        let at = |t: [f64; 2], v: f64| {
            let mut s = Simulator::new(&scene, settings).unwrap();
            s.set_impact_velocity(v).unwrap();
            s.run(p.with_theta(&t), &fwd).unwrap().force
        };
        for (q, bound) in bounds.into_iter().enumerate() {
            let h = 1e-4 * if q < 2 { theta[q].abs() } else { 1.0 };
            let shifted = |s: f64| {
                let mut t = theta;
                match q {
                    0 | 1 => {
                        t[q] += s;
                        at(t, 1.0)
                    }
                    _ => at(t, 1.0 + s),
                }
            };
            let fd = (shifted(h) - shifted(-h)) / (2.0 * h);
            let exact = match q {
                0 | 1 => &sim.dforce_dtheta[q],
                _ => sim.dforce_dvelocity.as_ref().unwrap(),
            };
            let scale = exact.abs().max().max(peak);
            let err = (&fd - exact).abs().max() / scale;
            assert!(err < bound, "{law} slot {q}: {err:e}");
        }
    }
}

/// γ < 0 dissipates: with both power laws at α < 1 the chain's energy (kinetic + Hertz) at the
/// end is below the striker's, and the γ = 0 chain on the same path keeps it (1e-7).
#[test]
fn energy_decreases_and_is_kept_without_damping() {
    let scene = Scene::paper(Material::steel(), 15, 1.0);
    let chain = Chain::new(&scene).unwrap();
    let req = Request::grid(vec![5], 150.0, 1.0, false);
    let e0 = 0.5 * chain.mass[0] * 1.0;
    let always = SimSettings {
        stiff: StiffSolver::Always,
        skip_inactive: false,
        ..Default::default()
    };
    let conserved = simulate(
        &scene,
        Params::new(0.5, 0.0),
        &req,
        SimSettings {
            stiff_rtol: Some(1e-11),
            ..always
        },
    )
    .unwrap();
    let e = chain.energy(&conserved.final_state, 2);
    assert!((e - e0).abs() < 1e-7 * e0, "γ = 0: {e} vs {e0}");
    for law in [Law::Laplacian, Law::Contact] {
        let p = Params::of_law(law, &[0.5, -20.0]).unwrap();
        let sim = simulate(&scene, p, &req, SimSettings::default()).unwrap();
        let e = chain.energy(&sim.final_state, 2);
        assert!(e < 0.9 * e0 && e > 0.0, "{law}: {e} vs {e0}");
    }
}

/// The explicit path for α ≥ 1 is untouched: `Auto` and `Never` give bit-identical traces.
#[test]
fn alpha_at_least_one_stays_explicit() {
    let (scene, req) = bench_scene();
    let never = SimSettings {
        stiff: StiffSolver::Never,
        ..Default::default()
    };
    for p in [Params::new(1.74, -4.9), Params::new(1.0, -5.0)] {
        let a = simulate(&scene, p, &req, SimSettings::default()).unwrap();
        let b = simulate(&scene, p, &req, never).unwrap();
        assert_eq!(a.force, b.force);
        assert_eq!(a.stats, b.stats);
    }
}

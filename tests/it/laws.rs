//! The four dissipation laws in the simulator (the model document, `docs/model.md`,
//! "Dissipation laws"): exact sensitivities against finite differences through contact
//! switches, the three laws that coincide at α = 1, energy and momentum, the reference decay
//! shapes of an independent solver, and bad parameters.

use crate::reference;

use granfit::chain::law::{Law, ParamsError};
use granfit::chain::material::Material;
use granfit::chain::model::Chain;
use granfit::chain::simulate::SimError;
use granfit::*;
use nalgebra::DMatrix;
use reference::*;

/// One law at one θ.
fn law(law: Law, theta: &[f64]) -> Params {
    Params::of_law(law, theta).unwrap()
}

/// A scene where contacts open and close: 20 steel beads with a wall, through the reflection.
fn switching_scene(v: f64) -> (Scene, Request) {
    let scene = Scene::paper(Material::steel(), 20, v);
    let mut req =
        Request::grid(vec![3, 8, 15, 20], 220.0, 0.2, true).with_velocity_sensitivity(true);
    req.contacts = (1..=21).collect();
    (scene, req)
}

/// Contacts that opened during the record (a contact force back to 0 after a pulse).
fn openings(sim: &Simulation) -> usize {
    let cf = &sim.contact_force;
    (0..cf.ncols())
        .map(|j| {
            (1..cf.nrows())
                .filter(|&i| cf[(i - 1, j)] > 0.0 && cf[(i, j)] == 0.0)
                .count()
        })
        .sum()
}

/// ∂F/∂θ_q (each of the law's parameters) and ∂F/∂v_imp from the sensitivity equations with
/// their switch jumps, against the 4-point central difference (truncation O(h⁴)) of forward
/// solves, through contact openings and closings and the reflection at the wall: max |error|
/// ≤ 1e-5 of each derivative's peak.
///
/// The sensitivities' run is rtol 1e-12 with the sensitivities in the error test; the finite
/// differences' solves are rtol 1e-13; both exact (no freezing of quiet beads, whose on/off
/// decisions would put steps into the differences). Steps: h = 1e-3 |θ_q| — the solver's
/// step-sequence noise (~1e-9 of F) over h stays ~1e-7 of the derivative, the truncation far
/// below — and h = 3e-4 v for the velocity: where a switch time moves with v inside the stencil
/// a sample is only C¹ in v (the damping jumps there), the truncation O(h) (measured with the
/// laplacian: 8e-6 of the peak at 1e-3 v, 5e-7 at 3e-4 v). Measured maxima: ≤ 2.3e-6.
#[test]
fn sensitivities_of_every_law_match_finite_differences() {
    let v = 1.6;
    let (scene, req) = switching_scene(v);
    let fwd = Request {
        sensitivities: false,
        ..req.clone()
    };
    let (settings, exact) = reference::fd_settings();
    let mut fd_sim = Simulator::new(&scene, exact).unwrap();
    for (l, theta) in [
        (Law::Laplacian, vec![1.81, -5.58]),
        (Law::Contact, vec![1.5, -9.0]),
        (Law::Contact, vec![0.8, -3.0]),
        (Law::Dashpot, vec![-5.0]),
        (Law::KuwabaraKono, vec![0.18]),
        (Law::KuwabaraKono, vec![1.0]),
    ] {
        let p = law(l, &theta);
        let sim = simulate(&scene, p, &req, settings).unwrap();
        assert!(openings(&sim) > 0, "{l} {theta:?}: no contact opened");
        assert_eq!(sim.dforce_dtheta.len(), l.n_params());
        for q in 0..=l.n_params() {
            let (analytic, h) = if q < l.n_params() {
                (&sim.dforce_dtheta[q], 1e-3 * theta[q].abs())
            } else {
                (sim.dforce_dvelocity.as_ref().unwrap(), 3e-4 * v)
            };
            let mut at = |d: f64| -> DMatrix<f64> {
                if q < l.n_params() {
                    let mut t = theta.clone();
                    t[q] += d;
                    fd_sim.set_impact_velocity(v).unwrap();
                    fd_sim.run(law(l, &t), &fwd).unwrap().force
                } else {
                    fd_sim.set_impact_velocity(v + d).unwrap();
                    fd_sim.run(p, &fwd).unwrap().force
                }
            };
            let fd = ((at(h) - at(-h)) * 8.0 - (at(2.0 * h) - at(-2.0 * h))) / (12.0 * h);
            let peak = analytic.abs().max();
            assert!(peak > 0.0, "{l} {theta:?} slot {q}: zero derivative");
            let rel = (&fd - analytic).abs().max() / peak;
            let name = l.param_names().get(q).copied().unwrap_or("v_imp");
            eprintln!("{l} {theta:?} ∂F/∂{name}: max error / peak = {rel:.2e}");
            assert!(
                rel < 1e-5,
                "{l} {theta:?} ∂F/∂{name}: relative error {rel:e}"
            );
        }
    }
}

/// The slot layout: named derivatives where the law has the parameter, slot 1 of a
/// one-parameter law identically zero (its equation has no source), and the dashpot's γ in
/// `dforce_d(LawParam::Gamma)`.
#[test]
fn sensitivity_slots_follow_the_law() {
    let (scene, req) = switching_scene(1.6);
    for (l, theta) in [
        (Law::Laplacian, vec![1.81, -5.58]),
        (Law::Contact, vec![1.5, -9.0]),
        (Law::Dashpot, vec![-5.0]),
        (Law::KuwabaraKono, vec![0.18]),
    ] {
        let sim = simulate(&scene, law(l, &theta), &req, SimSettings::default()).unwrap();
        assert_eq!(sim.law, l);
        for (q, name) in l.param_names().iter().enumerate() {
            assert_eq!(sim.dforce_dparam(name), Some(&sim.dforce_dtheta[q]));
        }
        assert_eq!(sim.dforce_d(LawParam::Alpha), sim.dforce_dparam("alpha"));
        assert_eq!(sim.dforce_d(LawParam::Gamma), sim.dforce_dparam("gamma"));
        assert!(sim.dforce_dparam("beta").is_none());
        match l {
            Law::Laplacian | Law::Contact => assert!(sim.dforce_d(LawParam::Alpha).is_some()),
            Law::Dashpot => assert!(
                sim.dforce_d(LawParam::Alpha).is_none() && sim.dforce_d(LawParam::Gamma).is_some()
            ),
            Law::KuwabaraKono => {
                assert!(
                    sim.dforce_d(LawParam::Alpha).is_none()
                        && sim.dforce_d(LawParam::Gamma).is_none()
                );
                assert!(sim.dforce_dparam("tau_us").is_some());
            }
        }
    }
    let fwd = Request {
        sensitivities: false,
        ..req
    };
    let sim = simulate(
        &scene,
        law(Law::Dashpot, &[-5.0]),
        &fwd,
        SimSettings::default(),
    )
    .unwrap();
    assert!(sim.dforce_dtheta.is_empty() && sim.dforce_d(LawParam::Gamma).is_none());
}

/// `contact` at α = 1, `laplacian` at α = 1 and `dashpot` are one model: forces, ∂F/∂γ and
/// ∂F/∂v_imp agree to rounding (≤ 1e-9 of each peak). The laws round differently (|x|^1 as
/// exp(ln|x|) or x; `B(l − r)` or `g(l) − g(r)`), so the adaptive step sequences differ and
/// the runs agree to their integration error: the reference rtol 1e-13, and the exact model
/// (no freezing of quiet beads, whose threshold decisions flip with rounding). Measured: ≤ 2.3e-10
/// of the peak (forces ≤ 2e-11); at rtol 1e-12 the three step sequences differ by a few steps and
/// ∂F/∂γ by up to 1.6e-9.
#[test]
fn contact_laplacian_and_dashpot_agree_at_alpha_one() {
    let (scene, req) = switching_scene(1.6);
    let tight = SimSettings {
        quiet_force_rel: 0.0,
        ..SimSettings::reference()
    };
    let g = -5.0;
    let sims: Vec<Simulation> = [
        law(Law::Laplacian, &[1.0, g]),
        law(Law::Contact, &[1.0, g]),
        law(Law::Dashpot, &[g]),
    ]
    .into_iter()
    .map(|p| simulate(&scene, p, &req, tight).unwrap())
    .collect();
    assert!(openings(&sims[0]) > 0);
    // (∂F/∂α is not compared: the laws' α-derivatives differ even at α = 1.)
    let pick = |s: &Simulation| {
        [
            s.force.clone(),
            s.dforce_d(LawParam::Gamma).unwrap().clone(),
            s.dforce_dvelocity.clone().unwrap(),
        ]
    };
    let base = pick(&sims[0]);
    for other in &sims[1..] {
        for (k, (a, b)) in base.iter().zip(pick(other)).enumerate() {
            let rel = (a - &b).abs().max() / a.abs().max();
            eprintln!("{} vs laplacian, column set {k}: {rel:.2e}", other.law);
            assert!(rel < 1e-9, "{} vs laplacian, set {k}: {rel:e}", other.law);
        }
    }
}

/// dE/dt of the chain at a state, by the chain rule on its right-hand side:
/// `Σ m v a + Σ k δ^{3/2} δ̇` (the Hertz potential's rate), and the sum of the terms' sizes
/// (the scale of its rounding).
fn power(c: &Chain, p: &Params, z: &[f64]) -> (f64, f64) {
    let mut dz = vec![0.0; z.len()];
    c.rhs(p, z, &mut dz);
    let kinetic = (0..=c.n).map(|i| c.mass[i] * z[2 * i + 1] * dz[2 * i + 1]);
    let potential = (1..=c.n + 1).map(|k| {
        let d = c.compression(z, 2, k);
        if d > 0.0 {
            c.k[k] * d.powf(1.5) * c.contacts().across(k, |b| z[2 * b + 1])
        } else {
            0.0
        }
    });
    kinetic
        .chain(potential)
        .fold((0.0, 0.0), |(s, g), x| (s + x, g + x.abs()))
}

/// The dissipation each law should produce at a state (independent of the simulator's
/// kernel): `contact`, identical beads: `m γ Σ |δ̇|^{α+1}`; Kuwabara–Kono:
/// `−Σ (f_c − k δ^{3/2}) δ̇_c` with `f_c = max(0, k(δ^{3/2} + 1.5 τ √δ δ̇))`.
fn expected_power(c: &Chain, p: &Params, z: &[f64]) -> f64 {
    (1..=c.contacts().last())
        .map(|k| {
            let d = c.compression(z, 2, k);
            if d <= 0.0 {
                return 0.0;
            }
            let r = c.contacts().across(k, |b| z[2 * b + 1]);
            match p.law() {
                Law::Contact => {
                    c.mass[0]
                        * p.value(LawParam::Gamma)
                        * r.abs().powf(p.value(LawParam::Alpha) + 1.0)
                }
                Law::KuwabaraKono => {
                    let e = c.k[k] * d.powf(1.5);
                    let f =
                        (e + 1.5 * c.k[k] * p.value(LawParam::Tau) * 1e-3 * d.sqrt() * r).max(0.0);
                    -(f - e) * r
                }
                _ => unreachable!(),
            }
        })
        .sum()
}

/// Energy: in a wall-free chain of identical beads, the `contact` law (α = 1 and α = 1.5) and
/// Kuwabara–Kono dissipate. The energy of the simulated states never increases (to the
/// integration's rounding) and falls in total, and at every state the rate dE/dt from the
/// right-hand side equals the law's dissipation computed independently (≤ 0).
#[test]
fn contact_law_and_kuwabara_kono_dissipate() {
    let scene = Scene::uniform(Material::steel(), 20, 2.38, false, 1.5);
    let chain = Chain::new(&scene).unwrap();
    let tight = SimSettings {
        rtol: 1e-12,
        ..Default::default()
    };
    for p in [
        law(Law::Contact, &[1.0, -5.0]),
        law(Law::Contact, &[1.5, -9.0]),
        law(Law::KuwabaraKono, &[0.18]),
        law(Law::KuwabaraKono, &[1.0]),
    ] {
        let mut sim = Simulator::new(&scene, tight).unwrap();
        let e0 = chain.energy(&chain.initial_state(2), 2);
        let mut last = e0;
        let mut rates = 0;
        for i in 1..=40 {
            let req = Request::grid(vec![1], 5.0 * i as f64, 5.0, false);
            let z = sim.run(p, &req).unwrap().final_state;
            let e = chain.energy(&z, 2);
            assert!(
                e <= last * (1.0 + 1e-10),
                "{p:?} at {} µs: {e} > {last}",
                5 * i
            );
            last = e;
            let ((got, gross), want) = (power(&chain, &p, &z), expected_power(&chain, &p, &z));
            let tol = 1e-9 * want.abs() + 1e-13 * gross;
            assert!((got - want).abs() <= tol, "{p:?}: dE/dt {got} vs {want}");
            assert!(want <= 0.0 && got <= tol, "{p:?}: dE/dt = {got} > 0");
            rates += usize::from(want < 0.0);
        }
        assert!(rates > 5, "{p:?}: no dissipation seen");
        assert!(last < 0.99 * e0, "{p:?}: energy {e0} → {last}");
    }
}

/// Momentum: without a wall, identical beads, the `contact` law's damping is equal and
/// opposite on a contact's two beads — momentum is conserved at any α (to rounding); the
/// `laplacian` at α ≠ 1 does not conserve it (the check can fail).
#[test]
fn contact_law_conserves_momentum() {
    let scene = Scene::uniform(Material::steel(), 20, 2.38, false, 1.5);
    let chain = Chain::new(&scene).unwrap();
    let req = Request::grid(vec![1], 150.0, 5.0, false);
    let p0 = chain.momentum(&chain.initial_state(2), 2);
    let drift = |p: Params| {
        let z = simulate(&scene, p, &req, SimSettings::default())
            .unwrap()
            .final_state;
        (chain.momentum(&z, 2) - p0).abs() / p0
    };
    for theta in [[1.0, -5.0], [1.5, -9.0], [0.8, -3.0], [2.2, -40.0]] {
        let d = drift(law(Law::Contact, &theta));
        assert!(d < 1e-12, "contact {theta:?}: momentum drift {d:e}");
    }
    let d = drift(law(Law::Laplacian, &[1.5, -9.0]));
    assert!(d > 1e-4, "laplacian (1.5, −9): drift {d:e}");
}

/// The grid maximum of a column.
fn grid_max(col: &[f64]) -> f64 {
    col.iter().copied().fold(f64::MIN, f64::max)
}

/// Peak value by a parabola through the largest sample and its neighbours.
fn refined_max(col: &[f64]) -> f64 {
    let i = (0..col.len()).fold(0, |a, i| if col[i] > col[a] { i } else { a });
    let (a, b, c) = (col[i - 1], col[i], col[i + 1]);
    let off = 0.5 * (a - c) / (a - 2.0 * b + c);
    b - 0.25 * (a - c) * off
}

/// The decay shapes of an independent solver (scipy DOP853, rtol 1e-8), read as the maxima
/// of the 0.2 µs grid from the impact and printed to 0.01 N: each grid maximum within 0.006 N
/// (the printing's 0.005 N and the solvers' ~1e-4 N; measured ≤ 0.0044 N), and the true peak
/// (a parabola through the top three samples) within 0.01 N (the grid maximum falls below it by
/// up to ½|F''|(0.1 µs)² ≈ 0.005 N).
#[test]
fn reference_decay_shapes() {
    let scene = Scene::paper(Material::steel(), 70, LAW_IMPACT_VELOCITY_M_S);
    let req = Request::grid(LAW_SENSORS.to_vec(), 560.0, 0.2, false);
    for (p, peaks) in [
        (law(Law::Laplacian, &[1.74, -4.9]), LAPLACIAN_PEAKS_N),
        (law(Law::Contact, &[1.5, -9.0]), CONTACT_PEAKS_N),
        (law(Law::KuwabaraKono, &[0.18]), KUWABARA_KONO_PEAKS_N),
    ] {
        let sim = simulate(&scene, p, &req, SimSettings::default()).unwrap();
        for (j, &b) in LAW_SENSORS.iter().enumerate() {
            let col = sim.column(b).unwrap();
            let (m, r) = (grid_max(&col), refined_max(&col));
            eprintln!(
                "{}: bead {b}: grid max {m:.4}, peak {r:.4}, reference {}",
                p.law(),
                peaks[j]
            );
            assert!((m - peaks[j]).abs() < 0.006, "{} bead {b}: {m}", p.law());
            assert!((r - peaks[j]).abs() < 0.01, "{} bead {b}: {r}", p.law());
        }
    }
}

/// Parameters a law cannot use are refused with `SimError::Params`, before any work.
#[test]
fn bad_parameters_are_refused() {
    let (scene, req) = switching_scene(1.6);
    let bad = |p: Params| simulate(&scene, p, &req, SimSettings::default()).unwrap_err();
    for tau in [-0.1, f64::NAN, f64::INFINITY] {
        let e = bad(law(Law::KuwabaraKono, &[tau]));
        assert!(
            matches!(
                e,
                SimError::Params(ParamsError::Value {
                    param: LawParam::Tau,
                    ..
                })
            ),
            "τ = {tau}: {e:?}"
        );
    }
    for (l, theta) in [
        (Law::Contact, vec![f64::NAN, -5.0]),
        (Law::Contact, vec![-1.0, -5.0]),
        (Law::Contact, vec![1.5, f64::NAN]),
        (Law::Dashpot, vec![f64::INFINITY]),
    ] {
        let e = bad(law(l, &theta));
        assert!(matches!(e, SimError::Params(_)), "{l} {theta:?}: {e:?}");
    }
    // τ = 0 is the Hamiltonian chain.
    let p = law(Law::KuwabaraKono, &[0.0]);
    assert!(simulate(&scene, p, &req, SimSettings::default()).is_ok());
}

/// Extreme parameters of every law: the run either succeeds with finite forces and
/// sensitivities or fails with a typed integration error, never a panic or NaN output (below
/// α = 1 the sensitivities of the power laws need not exist: `α|x|^{α−1}` is unbounded where a
/// rate crosses 0).
#[test]
fn extreme_parameters_are_finite_or_typed_errors() {
    let scene = Scene::paper(Material::steel(), 40, 1.55);
    let req = Request::grid(vec![5, 20, 40], 400.0, 0.5, true).with_velocity_sensitivity(true);
    for (l, theta) in [
        (Law::KuwabaraKono, vec![0.0]),
        (Law::KuwabaraKono, vec![100.0]),
        (Law::Contact, vec![0.3, -2.0]),
        (Law::Contact, vec![3.0, -100.0]),
        (Law::Contact, vec![1.5, 2.0]),
        (Law::Dashpot, vec![-50.0]),
        (Law::Dashpot, vec![0.0]),
    ] {
        match simulate(&scene, law(l, &theta), &req, SimSettings::default()) {
            Ok(sim) => {
                let all = std::iter::once(&sim.force)
                    .chain(&sim.dforce_dtheta)
                    .chain(sim.dforce_dvelocity.as_ref());
                for m in all {
                    assert!(m.iter().all(|x| x.is_finite()), "{l} {theta:?}: not finite");
                }
            }
            Err(e) => assert!(
                matches!(e, SimError::Integration { .. }),
                "{l} {theta:?}: {e:?}"
            ),
        }
    }
}

/// Skipping beads at rest and freezing beads in free flight (for these laws, exact free flight
/// only: both contacts open) changes every law's forces and sensitivities by no more than the
/// front threshold and the integration (measured: forces ≤ 4.3e-9, sensitivities ≤ 7e-8; with
/// the paper law's quiet-contact freezing the sensitivities erred by up to 1.9e-4), and saves
/// work: 55–59 % of the bead evaluations of the full integration (measured).
#[test]
fn skipping_matches_full_integration_for_every_law() {
    let scene = Scene::paper(Material::steel(), 70, 1.55);
    let req = Request::grid(LAW_SENSORS.to_vec(), 560.0, 0.2, true);
    let skip = SimSettings {
        rtol: 1e-12,
        sensitivities_in_error_control: true,
        ..Default::default()
    };
    let full = SimSettings {
        skip_inactive: false,
        ..skip
    };
    for p in [
        law(Law::Contact, &[1.5, -9.0]),
        law(Law::Dashpot, &[-5.0]),
        law(Law::KuwabaraKono, &[0.18]),
    ] {
        let a = simulate(&scene, p, &req, skip).unwrap();
        let b = simulate(&scene, p, &req, full).unwrap();
        let rel = a.relative_error(&b);
        assert!(rel < 1e-8, "{}: forces {rel:e}", p.law());
        for (x, y) in a.dforce_dtheta.iter().zip(&b.dforce_dtheta) {
            let rel = (x - y).norm() / y.norm();
            assert!(rel < 1e-6, "{}: sensitivities {rel:e}", p.law());
        }
        assert!(
            (a.stats.bead_evals as f64) < 0.65 * b.stats.bead_evals as f64,
            "{}: {:?} vs {:?}",
            p.law(),
            a.stats,
            b.stats
        );
    }
}

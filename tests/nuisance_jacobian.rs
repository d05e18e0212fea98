//! The nuisances' Jacobian columns against central finite differences of the residuals (gain
//! ∂r/∂g, RC ∂r/∂τ, impact velocity ∂r/∂v, and α, γ through the velocity scaling), and the
//! chain's scaling law against a direct simulation at another impact velocity.

mod fit_support;

use fit_support::lab::Lab;
use granfit::estimate::objective::{ObjectiveSettings, Target};
use granfit::estimate::parameters::{ParameterKind, ParameterLayout, Stated};
use granfit::estimate::problem::{simulate_at_velocity, FitProblem, Member};
use granfit::estimate::FitSettings;
use granfit::{Params, Request, SimSettings, Simulator};
use nalgebra::DVector;

/// A problem over α, γ, t₀, velocity, 8 gains and τ of a lab recording.
fn problem() -> (FitProblem, DVector<f64>) {
    let lab = Lab {
        velocity_error: 0.01,
        velocity_sd_rel: Some(0.02),
        gain_sd: 0.03,
        gain_sd_stated: Some(0.03),
        rc_true_us: Some(800.0),
        rc_stated_us: Some(1000.0),
        rc_sd_us: Some(200.0),
        noise_frac: 0.0,
        ..Lab::steel()
    };
    let (e, _) = lab.clean();
    let target = Target::new(&e, None, &ObjectiveSettings::default()).unwrap();
    let settings = FitSettings {
        fit_trigger: true,
        ..Default::default()
    };
    let stated = Stated::of(&e, &target.request.sensors);
    let layout = ParameterLayout::for_members(&settings, &[stated]).unwrap();
    assert_eq!(layout.len(), 2 + 1 + 1 + 8 + 1);
    let sim = Simulator::new(&e.scene(), SimSettings::default()).unwrap();
    let mut x = layout.vector(Params::new(1.8, -5.5), &[0.2]);
    // Off the nominal values, so that nothing is exactly 1 or stated.
    for (i, p) in layout.iter().enumerate() {
        match p.kind {
            ParameterKind::Velocity { .. } => x[i] *= 1.013,
            ParameterKind::Gain { bead, .. } => x[i] = 1.0 + 0.001 * bead as f64,
            ParameterKind::Rc { .. } => x[i] = 850.0,
            _ => {}
        }
    }
    let members = vec![Member {
        target,
        evaluator: Box::new(sim),
    }];
    (FitProblem::new(members, layout), x)
}

#[test]
fn nuisance_columns_match_finite_differences() {
    let (problem, x) = problem();
    let rtol = 1e-11;
    let j = problem.point(&x, rtol).unwrap().jacobian.clone();
    let layout = problem.layout().clone();
    for (i, p) in layout.iter().enumerate() {
        let h = match p.kind {
            ParameterKind::Alpha => 1e-4,
            ParameterKind::Gamma => 1e-4 * x[i].abs(),
            ParameterKind::TriggerOffset { .. } => 1e-3,
            ParameterKind::Velocity { .. } => 1e-5 * x[i],
            ParameterKind::Gain { .. } => 1e-4,
            ParameterKind::Rc { .. } => 1e-3 * x[i],
        };
        let (mut xp, mut xm) = (x.clone(), x.clone());
        xp[i] += h;
        xm[i] -= h;
        let rp = problem.point(&xp, rtol).unwrap().residuals.clone();
        let rm = problem.point(&xm, rtol).unwrap().residuals.clone();
        let fd = (rp - rm) / (2.0 * h);
        let col = j.column(i);
        let scale = fd.amax();
        let err = (&fd - col).amax() / scale;
        println!(
            "{:>16}: |col| {scale:.3e}, relative error {err:.2e}",
            p.name
        );
        assert!(scale > 0.0, "{}: zero column", p.name);
        // Gains and τ are exact up to rounding and the integrator (rtol 1e-11): 1e-6. The velocity
        // column carries the node rate's stencil error and the integrator's: 1e-4. For α, γ and
        // t₀ the residuals' finite differences also see the peak parabola re-centred on another
        // sample (the analytic columns use the envelope theorem) and the 4-point stencil's
        // time derivative: 2e-3 (measured 4e-4, 1e-4, 2e-4).
        let tol = match p.kind {
            ParameterKind::Gain { .. } | ParameterKind::Rc { .. } => 1e-6,
            ParameterKind::Velocity { .. } => 1e-4,
            _ => 2e-3,
        };
        assert!(err < tol, "{}: relative error {err:.2e}", p.name);
    }
}

/// F(t; v) = λ^{3/2} F(λ^{1/4} t; v₀, γ λ^{5α/4 − 3/2}), λ = (v/v₀)^{4/5}: the scaled simulation
/// equals a direct one at v, forces and sensitivities.
#[test]
fn scaling_law_matches_a_direct_simulation() {
    let lab = Lab::steel();
    let (e, _) = lab.clean();
    let p = Params::new(1.74, -4.9);
    let req = Request::grid(vec![9, 31, 63], 500.0, 0.5, true);
    let rtol = 1e-11;
    let settings = SimSettings {
        rtol,
        sensitivities_in_error_control: true,
        ..SimSettings::default()
    };
    let mut base = Simulator::new(&e.scene(), settings).unwrap();
    for ratio in [0.93, 1.05] {
        let scaled = simulate_at_velocity(&mut base, p, &req, rtol, ratio).unwrap();
        let mut e2 = e.clone();
        e2.chain.impact_velocity_m_s *= ratio;
        let direct = Simulator::new(&e2.scene(), settings)
            .unwrap()
            .run(p, &req)
            .unwrap();
        let rel =
            |a: &nalgebra::DMatrix<f64>, b: &nalgebra::DMatrix<f64>| (a - b).amax() / b.amax();
        let ef = rel(&scaled.force, &direct.force);
        let ea = rel(
            scaled.dforce_dalpha.as_ref().unwrap(),
            direct.dforce_dalpha.as_ref().unwrap(),
        );
        let eg = rel(
            scaled.dforce_dgamma.as_ref().unwrap(),
            direct.dforce_dgamma.as_ref().unwrap(),
        );
        println!("ratio {ratio}: force {ef:.2e}, dF/dalpha {ea:.2e}, dF/dgamma {eg:.2e}");
        // Two integrations at rtol 1e-11 on their own step sequences: forces agree to ≈ 1e-9,
        // sensitivities to 1e-7 … 1e-4 (measured; ∂F/∂α's switch jumps late in the record
        // accumulate the most). A wrong law would be off by O(ln λ) ≈ 4e-2.
        assert!(ef < 1e-7 && ea < 3e-4 && eg < 3e-4, "{ef} {ea} {eg}");
    }
}

//! The nuisances' Jacobian columns against central finite differences of the residuals (gain
//! ∂r/∂g, RC ∂r/∂τ, impact velocity ∂r/∂v, α, γ and t₀), and the simulator's velocity
//! sensitivity and `set_impact_velocity` against the chain's exact scaling law.

use crate::fit_support;

use fit_support::lab::Lab;
use granfit::estimate::fit::problem::{FitProblem, Member};
use granfit::estimate::objective::Stated;
use granfit::estimate::objective::{ObjectiveSettings, Target};
use granfit::estimate::parameters::{ParameterKind, ParameterLayout};
use granfit::estimate::FitSettings;
use granfit::estimate::ParameterSettings;
use granfit::LawParam;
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
    let target = Target::new(&e, &ObjectiveSettings::default()).unwrap();
    let settings = FitSettings {
        parameters: ParameterSettings {
            fit_trigger: true,
            ..Default::default()
        },
        ..Default::default()
    };
    let stated = Stated::of(&e, &target.request.sensors);
    let layout = ParameterLayout::for_members(&settings.parameters, &[stated]).unwrap();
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
    let j = problem.point(&x, rtol).unwrap().jacobian.to_dense();
    let layout = problem.layout().clone();
    for (i, p) in layout.iter().enumerate() {
        let h = match p.kind {
            ParameterKind::Law(LawParam::Alpha) => 1e-4,
            ParameterKind::Law(LawParam::Gamma) => 1e-4 * x[i].abs(),
            ParameterKind::Law(LawParam::Tau) => 1e-4 * x[i].abs().max(1e-2),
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
        // column (the simulator's sensitivity, outside its error control) sees the integrator's
        // error of the sensitivity and the peak parabola's re-centring: 1e-4. For α, γ and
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

/// The model (Hertz contacts, damping of velocity differences, a rigid wall, no static force)
/// has an exact scaling symmetry: `F(t; v, α, γ) = λ^{3/2} F(λ^{1/4} t; v₀, α, γ λ^{5α/4 − 3/2})`
/// with `λ = (v/v₀)^{4/5}`. A simulator moved to v by `set_impact_velocity` must reproduce the
/// scaled solve at v₀, and its velocity sensitivity the law's derivative
/// `∂F/∂v = (1/v) [(6/5) F + (t/5) ∂F/∂t + (α − 6/5) γ ∂F/∂γ]` (∂F/∂t by central differences
/// on a 0.02 µs grid).
#[test]
fn velocity_sensitivity_follows_the_scaling_law() {
    let lab = Lab::steel();
    let (e, _) = lab.clean();
    let p = Params::new(1.74, -4.9);
    let rtol = 1e-11;
    let settings = SimSettings {
        rtol,
        sensitivities_in_error_control: true,
        ..SimSettings::default()
    };
    let v0 = e.chain.impact_velocity_m_s;
    let h = 0.02;
    let req = Request::grid(vec![9, 31, 63], 500.0, h, true).with_velocity_sensitivity(true);
    let rel = |a: &nalgebra::DMatrix<f64>, b: &nalgebra::DMatrix<f64>| (a - b).amax() / b.amax();
    for ratio in [0.93, 1.05] {
        let v = ratio * v0;
        let mut moved = Simulator::new(&e.scene(), settings).unwrap();
        moved.set_impact_velocity(v).unwrap();
        let sim = moved.run(p, &req).unwrap();
        // The scaled solve at v0.
        let lambda: f64 = ratio.powf(0.8);
        let inner = Params::new(
            p.value(LawParam::Alpha),
            p.value(LawParam::Gamma) * lambda.powf(1.25 * p.value(LawParam::Alpha) - 1.5),
        );
        let scaled_req = Request {
            times_us: req.times_us.iter().map(|t| t * lambda.powf(0.25)).collect(),
            ..req.clone()
        };
        let scaled = Simulator::new(&e.scene(), settings)
            .unwrap()
            .run(inner, &scaled_req)
            .unwrap();
        let ef = rel(&(scaled.force.clone() * lambda.powf(1.5)), &sim.force);
        // The law's derivative from the moved solve itself (interior samples).
        let f = &sim.force;
        let dg = sim.dforce_d(LawParam::Gamma).unwrap();
        let dv = sim.dforce_dvelocity.as_ref().unwrap();
        let mut worst: f64 = 0.0;
        for c in 0..f.ncols() {
            for i in 1..f.nrows() - 1 {
                let rate = (f[(i + 1, c)] - f[(i - 1, c)]) / (2.0 * h);
                let law = (1.2 * f[(i, c)]
                    + sim.times_us[i] / 5.0 * rate
                    + (p.value(LawParam::Alpha) - 1.2) * p.value(LawParam::Gamma) * dg[(i, c)])
                    / v;
                worst = worst.max((law - dv[(i, c)]).abs());
            }
        }
        let ev = worst / dv.amax();
        println!("ratio {ratio}: force {ef:.2e}, dF/dv against the law {ev:.2e}");
        // Forces: two rtol 1e-11 integrations on their own step sequences, about 1e-9 (a wrong
        // velocity would be off by 6/5 |ratio - 1|, at least 6e-2). dF/dv: the central
        // difference's h^2/6 F''' is about (h/rise time)^2/6, 3e-6 of the pulse (rise time
        // about 5 us), and the sensitivity's integration error about as much: bound 1e-4. A
        // sensitivity with the wrong initial condition or without the switch jumps is off by
        // 1e-2 or more.
        assert!(ef < 1e-7, "force {ef}");
        assert!(ev < 1e-4, "dF/dv {ev}");
    }
}

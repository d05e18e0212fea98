//! The prediction of a design (`docs/model.md` §14): the fit's own target, parameters and
//! Jacobian on the noise-free recording, the sandwich with the noise model's meat, the budget
//! and the identifiability.

use super::shot::{sensors_of, Precomputed, Shot};
use super::types::{
    DesignSettings, Identifiability, PredictedBudget, PredictedParameter, Prediction,
};
use crate::chain::simulate::{SimSettings, Simulator};
use crate::estimate::fit::{Evaluator, FitError, FitProblem, FitSettings, Member};
use crate::estimate::inference::expected::{expected_sandwich, expected_subset, SensorNoise};
use crate::estimate::inference::influence;
use crate::estimate::objective::{Stated, Target};
use crate::estimate::parameters::{NuisanceGroup, ParameterKind, ParameterLayout};
use crate::io::Experiment;
use crate::signal::noise::NoiseEstimate;
use nalgebra::{DMatrix, DVector, SymmetricEigen};

/// Predicts the design `d` of `scene` fitted with `settings` (see the module docs).
pub fn predict(
    scene: &Experiment,
    settings: &FitSettings,
    d: &DesignSettings,
) -> Result<Prediction, FitError> {
    predict_with(&d.stated(scene), settings, d, &sensors_of(scene, d), &[])
}

/// [`predict`] at the sensors `sensors`, from the precomputed `shots` where they have the
/// velocity (simulating the others).
pub(super) fn predict_with(
    scene: &Experiment,
    settings: &FitSettings,
    d: &DesignSettings,
    sensors: &[usize],
    shots: &[Shot],
) -> Result<Prediction, FitError> {
    predict_parts(scene, settings, d, sensors, shots, true)
}

/// [`predict_with`]; with `full` false only the sds and correlations (no budget, no
/// identifiability: what a sensor search compares).
pub(super) fn predict_parts(
    scene: &Experiment,
    settings: &FitSettings,
    d: &DesignSettings,
    sensors: &[usize],
    shots: &[Shot],
    full: bool,
) -> Result<Prediction, FitError> {
    settings.validate()?;
    d.validate()?;
    // The recording holds exactly the design's sensors: the fit takes them all.
    let mut settings = settings.clone();
    settings.objective.sensors = None;
    let settings = &settings;
    let velocities = d.velocities_of(scene);
    let own: Vec<Shot>;
    let shots = if shots.is_empty() {
        own = Shot::all(scene, settings, d, sensors)?;
        &own
    } else {
        shots
    };
    let Members {
        mut members,
        noise,
        stated,
        sds,
    } = members_of(settings, d, sensors, shots, &velocities)?;
    let layout = ParameterLayout::for_members(&settings.parameters, &stated)?;
    if layout.has_priors() {
        let long_run = NoiseEstimate {
            sd_n: 1.0,
            rho: d.noise.rho,
            samples: 0,
            source: crate::signal::noise::NoiseSource::PrePulse,
        }
        .long_run_sd();
        for (m, &sd) in members.iter_mut().zip(&sds) {
            let n = m.target.sensors.len();
            m.target.scale_to_noise(&vec![sd * long_run; n]);
        }
    }
    let x = layout.vector(d.params, &vec![0.0; members.len()]);
    let problem =
        FitProblem::new(members, layout.clone()).with_structure(settings.solver.structure);
    let point = problem
        .point(&x, settings.solver.final_rtol)
        .map_err(|e| FitError::Solver(format!("the design's scene cannot be simulated: {e}")))?;
    let targets = problem.targets();
    let influences: Vec<Vec<DMatrix<f64>>> = targets
        .iter()
        .zip(&point.members)
        .zip(&point.jacobian.blocks)
        .map(|((t, (sim, ev)), j)| influence(t, sim, ev, j).into_iter().map(|b| b.1).collect())
        .collect();
    let singular = || FitError::Solver("the design does not determine the parameters".into());
    let cov = expected_sandwich(&point.jacobian, &influences, &noise).ok_or_else(singular)?;
    let dense = cov.to_dense();
    let std: Vec<f64> = (0..layout.len()).map(|i| dense[(i, i)].sqrt()).collect();
    if std.iter().any(|v| !v.is_finite()) {
        return Err(singular());
    }
    let budget = budget_of(full, &layout, &point.jacobian, &influences, &noise, &std);
    let parameters = parameters_of(&layout, &x, &std);
    let correlation = correlation_of(&dense, &std);
    let warnings = warnings(&layout, &std, d);
    Ok(Prediction {
        sensors: sensors.to_vec(),
        velocities,
        shots: d.shots,
        noise_sd_n: sds,
        parameters,
        budget,
        correlation,
        identifiability: if full {
            identifiability(&layout, &x, &dense)
        } else {
            Identifiability::default()
        },
        warnings,
    })
}

/// The law parameters' budgets ([`budgets`]), or with `full` false their totals only (a
/// sensor search reads the sds).
fn budget_of(
    full: bool,
    layout: &ParameterLayout,
    jac: &crate::estimate::arrow::ArrowJacobian,
    influences: &[Vec<DMatrix<f64>>],
    noise: &[Vec<SensorNoise>],
    std: &[f64],
) -> Vec<(String, PredictedBudget)> {
    if full {
        return budgets(layout, jac, influences, noise, std);
    }
    layout
        .fitted_law()
        .map(|(_, e)| {
            let b = PredictedBudget {
                total: std[e],
                ..Default::default()
            };
            (layout[e].name.clone(), b)
        })
        .collect()
}

/// Each parameter's name, value and predicted sd.
fn parameters_of(
    layout: &ParameterLayout,
    x: &DVector<f64>,
    std: &[f64],
) -> Vec<PredictedParameter> {
    layout
        .iter()
        .zip(x.iter())
        .zip(std)
        .map(|((p, &v), &s)| PredictedParameter {
            name: p.name.clone(),
            value: v,
            predicted_std: s,
        })
        .collect()
}

/// The correlation matrix of the covariance `cov` with standard deviations `std`.
fn correlation_of(cov: &DMatrix<f64>, std: &[f64]) -> Vec<Vec<f64>> {
    (0..std.len())
        .map(|i| {
            (0..std.len())
                .map(|j| cov[(i, j)] / (std[i] * std[j]))
                .collect()
        })
        .collect()
}

/// The members of a design's problem (each velocity `shots` times, from its shot), their
/// sensors' noise, stated nuisances and noise sd.
struct Members {
    members: Vec<Member>,
    noise: Vec<Vec<SensorNoise>>,
    stated: Vec<Stated>,
    sds: Vec<f64>,
}

/// [`Members`] of the design `d` at `sensors`, from `shots`.
fn members_of(
    settings: &FitSettings,
    d: &DesignSettings,
    sensors: &[usize],
    shots: &[Shot],
    velocities: &[f64],
) -> Result<Members, FitError> {
    let mut members = Vec::new();
    let mut noise = Vec::new();
    let mut stated = Vec::new();
    let mut sds = Vec::new();
    for &v in velocities {
        let s = shots
            .iter()
            .find(|s| s.v == v)
            .ok_or_else(|| FitError::Solver(format!("no simulation of the design at {v} m/s")))?;
        let rec = s.recording_of(sensors);
        let peak = s.peak(Some(sensors));
        let sd = d.noise.sd_n.unwrap_or(d.noise.frac * peak);
        let target = Target::new(&rec, &settings.objective)?;
        for _ in 0..d.shots {
            let sim =
                Simulator::new(&rec.scene(), SimSettings::default()).map_err(FitError::Scene)?;
            let evaluator: Box<dyn Evaluator> = Box::new(Precomputed {
                full: s.full.clone(),
                params: d.params,
                v,
                at_v: true,
                simulator: sim,
            });
            stated.push(Stated::of(&rec, &target.request.sensors));
            noise.push(vec![
                SensorNoise {
                    sd_n: sd,
                    rho: d.noise.rho
                };
                target.sensors.len()
            ]);
            sds.push(sd);
            members.push(Member {
                target: target.clone(),
                evaluator,
            });
        }
    }
    Ok(Members {
        members,
        noise,
        stated,
        sds,
    })
}

/// The warnings of a prediction: a law parameter whose predicted sd `std` exceeds its range or
/// the design's stated tolerance.
fn warnings(layout: &ParameterLayout, std: &[f64], d: &DesignSettings) -> Vec<String> {
    let mut warnings: Vec<String> = layout
        .iter()
        .zip(std)
        .filter(|(p, s)| p.kind.is_law() && **s > p.bounds.1 - p.bounds.0)
        .map(|(p, s)| {
            format!(
                "{} is practically unidentifiable: its predicted sd {s:.3e} exceeds its range [{}, {}]",
                p.name, p.bounds.0, p.bounds.1
            )
        })
        .collect();
    for (q, tol) in &d.tolerances {
        if let Some(e) = layout.index_of(ParameterKind::Law(*q)) {
            if std[e] > *tol {
                warnings.push(format!(
                    "{} is not determined to the stated tolerance: its predicted sd {:.3e} \
                     exceeds {tol}",
                    q.name(),
                    std[e]
                ));
            }
        }
    }
    warnings
}

/// The law parameters' predicted budgets (see [`PredictedBudget`]).
fn budgets(
    layout: &ParameterLayout,
    jac: &crate::estimate::arrow::ArrowJacobian,
    influences: &[Vec<DMatrix<f64>>],
    noise: &[Vec<SensorNoise>],
    total: &[f64],
) -> Vec<(String, PredictedBudget)> {
    let law: Vec<(usize, usize)> = layout.fitted_law().collect();
    let law_cols: Vec<usize> = law.iter().map(|&(_, e)| e).collect();
    let sd_with = |extra: &[usize]| -> Option<Vec<f64>> {
        let mut cols = law_cols.clone();
        cols.extend_from_slice(extra);
        let c = expected_subset(jac, influences, noise, &cols)?;
        let d = c.diagonal();
        Some((0..law_cols.len()).map(|k| d[k].sqrt()).collect())
    };
    let stat = sd_with(&[]);
    let growth = |g: NuisanceGroup| -> Option<Vec<f64>> {
        let idx = layout.group(g);
        if idx.is_empty() {
            return None;
        }
        let (s, w) = (stat.as_ref()?, sd_with(&idx)?);
        Some(
            s.iter()
                .zip(&w)
                .map(|(s, w)| (w * w - s * s).max(0.0).sqrt())
                .collect(),
        )
    };
    let groups = [
        growth(NuisanceGroup::Velocity),
        growth(NuisanceGroup::Gains),
        growth(NuisanceGroup::Rc),
        growth(NuisanceGroup::Trigger),
    ];
    law.iter()
        .enumerate()
        .map(|(k, &(_, e))| {
            let at = |g: &Option<Vec<f64>>| g.as_ref().map(|v| v[k]);
            (
                layout[e].name.clone(),
                PredictedBudget {
                    statistical: stat.as_ref().map_or(f64::NAN, |s| s[k]),
                    velocity: at(&groups[0]),
                    gains: at(&groups[1]),
                    rc: at(&groups[2]),
                    trigger: at(&groups[3]),
                    total: total[e],
                },
            )
        })
        .collect()
}

/// The information matrix's eigen-decomposition in relative parameters (see
/// [`Identifiability`]).
fn identifiability(
    layout: &ParameterLayout,
    x: &DVector<f64>,
    cov: &DMatrix<f64>,
) -> Identifiability {
    let n = layout.len();
    let scale: Vec<f64> = layout
        .iter()
        .zip(x.iter())
        .map(|(p, &v)| match p.kind {
            ParameterKind::TriggerOffset { .. } => 1.0,
            _ if v != 0.0 => v.abs(),
            _ => 1.0,
        })
        .collect();
    let rel = DMatrix::from_fn(n, n, |i, j| cov[(i, j)] / (scale[i] * scale[j]));
    let names: Vec<String> = layout.iter().map(|p| p.name.clone()).collect();
    let info = rel
        .clone()
        .try_inverse()
        .unwrap_or_else(|| DMatrix::zeros(n, n));
    let eig = SymmetricEigen::new(info);
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let eigenvalues: Vec<f64> = order.iter().map(|&k| eig.eigenvalues[k]).collect();
    let eigenvectors: Vec<Vec<f64>> = order
        .iter()
        .map(|&k| eig.eigenvectors.column(k).iter().copied().collect())
        .collect();
    let weakest = match (
        eigenvalues.first(),
        eigenvalues.last(),
        eigenvectors.first(),
    ) {
        (Some(&lo), Some(&hi), Some(v)) if lo > 0.0 => {
            let mut terms: Vec<(f64, &str)> = v
                .iter()
                .zip(&names)
                .map(|(c, n)| (*c, n.as_str()))
                .collect();
            terms.sort_by(|a, b| b.0.abs().total_cmp(&a.0.abs()));
            let shown: Vec<String> = terms
                .iter()
                .take(3)
                .filter(|t| t.0.abs() >= 0.1)
                .map(|(c, n)| format!("{c:+.2} {n}"))
                .collect();
            format!(
                "the combination {} (relative units) is determined to ±{:.2e}, {:.0}× less well than the best-determined one",
                shown.join(" "),
                1.0 / lo.sqrt(),
                (hi / lo).sqrt()
            )
        }
        _ => "the parameters are not all determined".to_string(),
    };
    Identifiability {
        names,
        eigenvalues,
        eigenvectors,
        weakest,
    }
}

/// The predictions of each velocity of `d` alone (with its shots), when it has several.
pub fn per_velocity(
    scene: &Experiment,
    settings: &FitSettings,
    d: &DesignSettings,
    sensors: &[usize],
) -> Result<Vec<Prediction>, FitError> {
    use rayon::prelude::*;
    let Some(vs) = d.velocities.as_ref().filter(|v| v.len() > 1) else {
        return Ok(Vec::new());
    };
    let scene = &d.stated(scene);
    vs.par_iter()
        .map(|&v| {
            let one = DesignSettings {
                velocities: Some(vec![v]),
                ..d.clone()
            };
            predict_with(scene, settings, &one, sensors, &[])
        })
        .collect()
}

/// The sensors `d` records on `scene` (given, the recording's, or the paper's).
pub fn design_sensors(scene: &Experiment, d: &DesignSettings) -> Vec<usize> {
    sensors_of(scene, d)
}

/// [`predict`] at the sensors `sensors`.
pub fn predict_at(
    scene: &Experiment,
    settings: &FitSettings,
    d: &DesignSettings,
    sensors: &[usize],
) -> Result<Prediction, FitError> {
    predict_with(&d.stated(scene), settings, d, sensors, &[])
}

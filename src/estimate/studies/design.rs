//! Planning an experiment (`docs/model.md` §14): the standard deviations `granfit fit` would
//! report on a recording of a scene that does not exist yet ([`predict`]), the
//! identifiability of the parameters, the sensors that make a chosen estimate most precise
//! ([`choose_sensors`]) and the precision of a campaign of several velocities and repeats.
//!
//! A prediction simulates the scene once without noise at the assumed law parameters and
//! velocity (recorded at the design's sensors and times, the manifest's stated nuisances kept),
//! builds the fit's own target, parameters and Jacobian there (the same windows, weights, priors
//! and trigger offset as `granfit fit` with the same settings) and evaluates the sandwich with
//! the meat of the noise model ([`crate::estimate::inference::expected`]). A campaign's shots
//! (each velocity `shots` times) are the members of one pooled problem (block-arrow,
//! [`crate::estimate::arrow`]), each with its own nuisances.

use crate::chain::law::{LawParam, Params};
use crate::chain::simulate::{Request, SimError, SimSettings, Simulation, Simulator};
use crate::estimate::fit::{Evaluator, FitError, FitProblem, FitSettings, Member};
use crate::estimate::inference::expected::{expected_sandwich, expected_subset, SensorNoise};
use crate::estimate::inference::influence;
use crate::estimate::objective::{Stated, Target};
use crate::estimate::parameters::{NuisanceGroup, ParameterKind, ParameterLayout};
use crate::io::synth::{synthesize_crystal, SynthSettings, SynthSpec, PAPER_SENSORS};
use crate::io::{Experiment, Traces};
use crate::settings::SettingsError;
use crate::signal::noise::NoiseEstimate;
use nalgebra::{DMatrix, DVector, SymmetricEigen};
use serde::Serialize;

/// The recording's noise: AR(1) per sensor, independent between sensors.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct NoiseModel {
    /// Marginal sd of every sample (N); `None`: `frac` of the largest clean peak.
    pub sd_n: Option<f64>,
    /// The sd as a fraction of the largest clean peak over the sensors (default 0.01), when
    /// `sd_n` is not given.
    pub frac: f64,
    /// Lag-1 correlation of successive samples (default 0: white noise).
    pub rho: f64,
}

impl Default for NoiseModel {
    fn default() -> Self {
        NoiseModel {
            sd_n: None,
            frac: 0.01,
            rho: 0.0,
        }
    }
}

/// What a design is judged by.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DesignTarget {
    /// The predicted sd of α (default).
    #[default]
    Alpha,
    /// The predicted sd of γ.
    Gamma,
    /// The determinant of the law parameters' predicted covariance (D-optimality).
    Det,
}

/// A design to predict; see each field for its default.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DesignSettings {
    /// The law's parameters assumed (their truth for the prediction).
    pub params: Params,
    /// The noise model (default 1 % of the peak, white).
    pub noise: NoiseModel,
    /// Sensor beads (default: the scene's recorded sensors, else 9,16,24,31,40,50,56,63).
    pub sensors: Option<Vec<usize>>,
    /// Last recorded time (µs; default: the recording's, else the farthest sensor's peak +
    /// 100 µs).
    pub until_us: Option<f64>,
    /// Sampling interval (µs; default 0.2).
    pub step_us: f64,
    /// Impact velocities of a campaign (m/s; default: the manifest's alone).
    pub velocities: Option<Vec<f64>>,
    /// Shots per velocity (default 1).
    pub shots: usize,
    /// The stated sd of the impact velocity (m/s; default: the manifest's
    /// `impact_velocity_sd_m_s`), scaled with the velocity for a campaign's others.
    pub velocity_sd_m_s: Option<f64>,
    /// The stated sd of the sensor gains (default: the manifest's `[sensors]` `gain_sd`).
    pub gain_sd: Option<f64>,
    /// Largest acceptable sd per law parameter: a prediction above it is warned of (default
    /// none).
    pub tolerances: Vec<(LawParam, f64)>,
}

impl DesignSettings {
    /// The default design at the law parameters `params`.
    pub fn at(params: Params) -> Self {
        DesignSettings {
            params,
            noise: NoiseModel::default(),
            sensors: None,
            until_us: None,
            step_us: 0.2,
            velocities: None,
            shots: 1,
            velocity_sd_m_s: None,
            gain_sd: None,
            tolerances: Vec::new(),
        }
    }

    /// `scene` with the stated uncertainties this design overrides.
    fn stated(&self, scene: &Experiment) -> Experiment {
        let mut e = scene.clone();
        if let Some(sd) = self.velocity_sd_m_s {
            e.impact_velocity_sd_m_s = Some(sd);
        }
        if let Some(sd) = self.gain_sd {
            e.calibration.gain_sd = Some(sd);
        }
        e
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<(), SettingsError> {
        use crate::settings::require;
        let n = &self.noise;
        if let Some(sd) = n.sd_n {
            require(sd.is_finite() && sd > 0.0, "noise_n", sd, "> 0")?;
        }
        require(
            n.frac.is_finite() && n.frac > 0.0,
            "noise_frac",
            n.frac,
            "> 0",
        )?;
        require(n.rho.abs() < 1.0, "noise_rho", n.rho, "in (-1, 1)")?;
        require(self.shots >= 1, "shots", self.shots, ">= 1")?;
        let s = self.step_us;
        require(s.is_finite() && s > 0.0, "step_us", s, "> 0")?;
        if let Some(sd) = self.velocity_sd_m_s {
            require(sd.is_finite() && sd > 0.0, "velocity_sd_m_s", sd, "> 0")?;
        }
        if let Some(sd) = self.gain_sd {
            require(sd > 0.0 && sd < 0.5, "gain_sd", sd, "in (0, 0.5)")?;
        }
        for (q, t) in &self.tolerances {
            require(
                t.is_finite() && *t > 0.0,
                "tolerance",
                format!("{}={t}", q.name()),
                "> 0",
            )?;
        }
        if let Some(v) = &self.velocities {
            let ok = !v.is_empty() && v.iter().all(|v| v.is_finite() && *v > 0.0);
            require(ok, "velocities", format!("{v:?}"), "positive velocities")?;
        }
        Ok(())
    }
}

/// One parameter's prediction.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PredictedParameter {
    /// Its name (as the fit's report names it).
    pub name: String,
    /// Its assumed value.
    pub value: f64,
    /// The standard deviation the fit would report.
    pub predicted_std: f64,
}

/// How a law parameter's predicted sd splits (as the fit's uncertainty budget): with every
/// nuisance held, and the growth when each group is fitted too.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct PredictedBudget {
    /// Every nuisance held at its value.
    pub statistical: f64,
    /// Growth from the velocities.
    pub velocity: Option<f64>,
    /// Growth from the gains.
    pub gains: Option<f64>,
    /// Growth from the RC constants.
    pub rc: Option<f64>,
    /// Growth from the trigger offsets.
    pub trigger: Option<f64>,
    /// The full prediction.
    pub total: f64,
}

/// The eigen-decomposition of the information matrix `Cov⁻¹` in relative parameters (each
/// divided by its magnitude; trigger offsets per µs), weakest first.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Identifiability {
    /// The parameters, in the eigenvectors' order.
    pub names: Vec<String>,
    /// The eigenvalues, ascending (1/relative variance along each eigenvector).
    pub eigenvalues: Vec<f64>,
    /// The eigenvectors, one per eigenvalue.
    pub eigenvectors: Vec<Vec<f64>>,
    /// The weakest combination in words.
    pub weakest: String,
}

/// A predicted design.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Prediction {
    /// The sensors.
    pub sensors: Vec<usize>,
    /// The impact velocities (m/s).
    pub velocities: Vec<f64>,
    /// Shots per velocity.
    pub shots: usize,
    /// The noise sd used per shot (N).
    pub noise_sd_n: Vec<f64>,
    /// Every fitted parameter (the law's, then each shot's nuisances).
    pub parameters: Vec<PredictedParameter>,
    /// The law parameters' budgets, in slot order.
    pub budget: Vec<(String, PredictedBudget)>,
    /// Correlation matrix of the parameters.
    pub correlation: Vec<Vec<f64>>,
    /// Identifiability.
    pub identifiability: Identifiability,
    /// Parameters whose predicted sd exceeds their range (practically unidentifiable).
    pub warnings: Vec<String>,
}

impl Prediction {
    /// The predicted sd of the law parameter `q`.
    pub fn std_of(&self, q: LawParam) -> Option<f64> {
        self.parameters
            .iter()
            .find(|p| p.name == q.name())
            .map(|p| p.predicted_std)
    }

    /// The value of `target` (smaller is better): an sd, or the determinant of the law
    /// parameters' covariance (from their sds and correlation).
    pub fn merit(&self, target: DesignTarget) -> f64 {
        // A one-parameter law's only parameter stands for either.
        let first = self.parameters.first().map(|p| p.predicted_std);
        let sd = |q| self.std_of(q).or(first).unwrap_or(f64::INFINITY);
        match target {
            DesignTarget::Alpha => sd(LawParam::Alpha),
            DesignTarget::Gamma => sd(LawParam::Gamma),
            DesignTarget::Det => {
                let (a, g) = (sd(LawParam::Alpha), sd(LawParam::Gamma));
                let r = self.correlation.first().and_then(|c| c.get(1)).copied();
                a * a * g * g * (1.0 - r.unwrap_or(0.0).powi(2))
            }
        }
    }
}

/// The noise-free recording of `scene` at `v` (m/s), as the design records it, with the
/// manifest's stated nuisances, and its largest peak (N).
fn clean_recording(
    scene: &Experiment,
    d: &DesignSettings,
    sensors: &[usize],
    v: f64,
) -> Result<(Experiment, f64), FitError> {
    let mut spec = SynthSpec::from_experiment(scene, &scene.name, sensors.to_vec());
    spec.chain.impact_velocity_m_s = v;
    let until = d.until_us.or_else(|| {
        scene
            .traces
            .as_ref()
            .and_then(|t| t.time_us.last().copied())
    });
    let s = SynthSettings {
        step_us: d.step_us,
        record_us: until,
        noise_frac: 0.0,
        resolution_n: 0.0,
        rtol: 1e-9,
        ..SynthSettings::default()
    };
    let (mut e, truth) = synthesize_crystal(&spec, &scene.crystal, d.params, &s)
        .map_err(|e| FitError::Solver(format!("the design's scene: {e}")))?;
    let v0 = scene.chain.impact_velocity_m_s;
    e.impact_velocity_sd_m_s = scene.impact_velocity_sd_m_s.map(|sd| sd * v / v0);
    e.calibration = scene.calibration.clone();
    Ok((e, truth.clean_peak_n))
}

/// One velocity's noise-free recording of every candidate bead and its simulation with
/// sensitivities at every recorded time: any sensor subset's recording and simulation are
/// their rows and columns ([`Precomputed`]), so that choosing sensors simulates once.
struct Shot {
    v: f64,
    /// The recording's experiment without its traces (cloned per layout).
    bare: Experiment,
    /// Every candidate's noise-free trace.
    traces: Traces,
    full: std::sync::Arc<Simulation>,
}

impl Shot {
    /// The shot at `v` of the beads `candidates`: one simulation with sensitivities at the
    /// design's times (`until_us`, else the recording's last time, every `step_us`); without
    /// either, the recording's length comes from a noise-free synthesis first.
    fn new(
        scene: &Experiment,
        settings: &FitSettings,
        d: &DesignSettings,
        candidates: &[usize],
        v: f64,
    ) -> Result<Shot, FitError> {
        let until = d.until_us.or_else(|| {
            scene
                .traces
                .as_ref()
                .and_then(|t| t.time_us.last().copied())
        });
        let recording = match until {
            Some(until) => {
                let n = (until / d.step_us + 1e-9).floor() as usize;
                let mut e = scene.clone();
                e.chain.impact_velocity_m_s = v;
                let v0 = scene.chain.impact_velocity_m_s;
                e.impact_velocity_sd_m_s = scene.impact_velocity_sd_m_s.map(|sd| sd * v / v0);
                e.traces = Some(Traces {
                    time_us: (0..=n).map(|k| k as f64 * d.step_us).collect(),
                    beads: candidates.to_vec(),
                    forces: Vec::new(),
                });
                e
            }
            None => clean_recording(scene, d, candidates, v)?.0,
        };
        let times = recording
            .traces
            .as_ref()
            .expect("a recording")
            .time_us
            .clone();
        let req = Request {
            sensors: candidates.to_vec(),
            times_us: times,
            sensitivities: true,
            velocity_sensitivity: true,
            contacts: vec![],
        };
        let mut sim =
            Simulator::new(&recording.scene(), SimSettings::default()).map_err(FitError::Scene)?;
        sim.settings.rtol = settings.solver.final_rtol;
        let full = sim
            .run(d.params, &req)
            .map_err(|e| FitError::Solver(format!("the design's scene: {e}")))?;
        let mut bare = recording;
        let mut traces = bare.traces.take().expect("a recording");
        traces.beads = candidates.to_vec();
        traces.forces = (0..candidates.len())
            .map(|c| full.force.column(c).iter().copied().collect())
            .collect();
        Ok(Shot {
            v,
            bare,
            traces,
            full: std::sync::Arc::new(full),
        })
    }

    /// The recording of the beads `sensors` only.
    fn recording_of(&self, sensors: &[usize]) -> Experiment {
        let t = &self.traces;
        let forces = sensors
            .iter()
            .map(|b| {
                let c = t.beads.iter().position(|c| c == b).expect("a candidate");
                t.forces[c].clone()
            })
            .collect();
        let mut e = self.bare.clone();
        e.traces = Some(Traces {
            time_us: t.time_us.clone(),
            beads: sensors.to_vec(),
            forces,
        });
        e
    }
}

/// An evaluator that answers from a [`Shot`]'s simulation (the rows and columns of the request)
/// at the design's parameters and velocity, and simulates anything else.
struct Precomputed {
    full: std::sync::Arc<Simulation>,
    params: Params,
    v: f64,
    at_v: bool,
    simulator: Simulator,
}

impl Evaluator for Precomputed {
    fn simulate(&mut self, p: Params, req: &Request, rtol: f64) -> Result<Simulation, SimError> {
        let f = &self.full;
        let rows: Option<Vec<usize>> = req
            .times_us
            .iter()
            .map(|t| f.times_us.binary_search_by(|x| x.total_cmp(t)).ok())
            .collect();
        let cols: Option<Vec<usize>> = req
            .sensors
            .iter()
            .map(|b| f.sensors.iter().position(|c| c == b))
            .collect();
        match (rows, cols) {
            (Some(rows), Some(cols))
                if p == self.params && self.at_v && req.contacts.is_empty() =>
            {
                let pick = |m: &DMatrix<f64>| {
                    DMatrix::from_fn(rows.len(), cols.len(), |i, j| m[(rows[i], cols[j])])
                };
                Ok(Simulation {
                    times_us: req.times_us.clone(),
                    sensors: req.sensors.clone(),
                    law: f.law,
                    force: pick(&f.force),
                    dforce_dtheta: if req.sensitivities {
                        f.dforce_dtheta.iter().map(pick).collect()
                    } else {
                        Vec::new()
                    },
                    dforce_dvelocity: f
                        .dforce_dvelocity
                        .as_ref()
                        .filter(|_| req.sensitivities && req.velocity_sensitivity)
                        .map(pick),
                    contact_force: DMatrix::zeros(rows.len(), 0),
                    final_state: f.final_state.clone(),
                    stats: f.stats,
                })
            }
            _ => self.simulator.simulate(p, req, rtol),
        }
    }

    fn set_impact_velocity(&mut self, v_m_s: f64) -> Result<(), SimError> {
        self.at_v = v_m_s == self.v;
        Evaluator::set_impact_velocity(&mut self.simulator, v_m_s)
    }
}

/// The design's sensors: given, the recording's, or the paper's.
fn sensors_of(scene: &Experiment, d: &DesignSettings) -> Vec<usize> {
    d.sensors.clone().unwrap_or_else(|| {
        scene
            .traces
            .as_ref()
            .map(|t| t.beads.clone())
            .unwrap_or_else(|| PAPER_SENSORS.to_vec())
    })
}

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
fn predict_with(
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
fn predict_parts(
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
    let velocities = d
        .velocities
        .clone()
        .unwrap_or_else(|| vec![scene.chain.impact_velocity_m_s]);
    let own: Vec<Shot>;
    let shots = if shots.is_empty() {
        use rayon::prelude::*;
        own = velocities
            .par_iter()
            .map(|&v| Shot::new(scene, settings, d, sensors, v))
            .collect::<Result<_, _>>()?;
        &own
    } else {
        shots
    };
    let mut members = Vec::new();
    let mut noise = Vec::new();
    let mut stated = Vec::new();
    let mut sds = Vec::new();
    for &v in &velocities {
        let s = shots
            .iter()
            .find(|s| s.v == v)
            .ok_or_else(|| FitError::Solver(format!("no simulation of the design at {v} m/s")))?;
        let rec = s.recording_of(sensors);
        let peak = rec.traces.as_ref().map_or(0.0, |t| {
            t.forces.iter().flatten().fold(0.0, |m: f64, f| m.max(*f))
        });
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
    let budget = if full {
        budgets(&layout, &point.jacobian, &influences, &noise, &std)
    } else {
        // The law's totals only (a sensor search reads the sds).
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
    };
    let parameters = layout
        .iter()
        .zip(x.iter())
        .zip(&std)
        .map(|((p, &v), &s)| PredictedParameter {
            name: p.name.clone(),
            value: v,
            predicted_std: s,
        })
        .collect();
    let correlation = (0..layout.len())
        .map(|i| {
            (0..layout.len())
                .map(|j| dense[(i, j)] / (std[i] * std[j]))
                .collect()
        })
        .collect();
    let mut warnings: Vec<String> = layout
        .iter()
        .zip(&std)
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
            Identifiability {
                names: Vec::new(),
                eigenvalues: Vec::new(),
                eigenvectors: Vec::new(),
                weakest: String::new(),
            }
        },
        warnings,
    })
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

/// A sensor layout chosen for a target.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SensorChoice {
    /// The chosen beads, ascending.
    pub sensors: Vec<usize>,
    /// The target's value at them.
    pub merit: f64,
    /// Designs evaluated.
    pub evaluations: usize,
    /// The prediction at the chosen sensors.
    pub prediction: Prediction,
}

/// The `k` sensor beads among `candidates` that minimise `target`: greedy forward selection
/// (from the best single sensor, or the best pair when no single one determines the
/// parameters), then exchanges of one chosen bead for one other until none improves. Every
/// candidate is simulated once per velocity (one simulation with sensitivities, from which
/// each layout is sliced); the noise sd is `noise_frac` of the largest peak over all the
/// candidates, whichever are chosen.
pub fn choose_sensors(
    scene: &Experiment,
    settings: &FitSettings,
    d: &DesignSettings,
    k: usize,
    candidates: &[usize],
    target: DesignTarget,
) -> Result<SensorChoice, FitError> {
    use rayon::prelude::*;
    let scene = &d.stated(scene);
    if k < 2 || k > candidates.len() {
        let expected = format!("2 to {} (the candidates)", candidates.len());
        return Err(SettingsError::value("choose_sensors", k, &expected).into());
    }
    let velocities = d
        .velocities
        .clone()
        .unwrap_or_else(|| vec![scene.chain.impact_velocity_m_s]);
    let shots: Vec<Shot> = velocities
        .par_iter()
        .map(|&v| Shot::new(scene, settings, d, candidates, v))
        .collect::<Result<_, _>>()?;
    // The noise is the instrument's: a fraction of the largest peak over every candidate,
    // whichever sensors are chosen.
    let mut d = d.clone();
    if d.noise.sd_n.is_none() {
        let peak = shots
            .iter()
            .flat_map(|s| s.traces.forces.iter().flatten())
            .fold(0.0, |m: f64, f| m.max(*f));
        d.noise.sd_n = Some(d.noise.frac * peak);
    }
    let d = &d;
    let evaluations = std::sync::atomic::AtomicUsize::new(0);
    let merit = |set: &[usize]| -> f64 {
        evaluations.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let mut s = set.to_vec();
        s.sort_unstable();
        predict_parts(scene, settings, d, &s, &shots, false)
            .map_or(f64::INFINITY, |p| p.merit(target))
    };
    let best_of = |sets: Vec<Vec<usize>>| -> Option<(f64, Vec<usize>)> {
        sets.into_par_iter()
            .map(|s| (merit(&s), s))
            .min_by(|a, b| a.0.total_cmp(&b.0))
    };
    // From the best single sensor when one determines the parameters, else the best pair.
    let singles: Vec<Vec<usize>> = candidates.iter().map(|&c| vec![c]).collect();
    let (mut value, mut chosen) = match best_of(singles) {
        Some((v, s)) if v.is_finite() => (v, s),
        _ => {
            let pairs: Vec<Vec<usize>> = (0..candidates.len())
                .flat_map(|i| {
                    (i + 1..candidates.len()).map(move |j| vec![candidates[i], candidates[j]])
                })
                .collect();
            best_of(pairs).expect("at least two candidates")
        }
    };
    while chosen.len() < k {
        let sets = candidates
            .iter()
            .filter(|c| !chosen.contains(c))
            .map(|&c| [chosen.clone(), vec![c]].concat())
            .collect();
        (value, chosen) = best_of(sets).expect("a candidate left");
    }
    loop {
        let mut swaps = Vec::new();
        for i in 0..chosen.len() {
            for &c in candidates.iter().filter(|c| !chosen.contains(c)) {
                let mut s = chosen.clone();
                s[i] = c;
                swaps.push(s);
            }
        }
        match best_of(swaps) {
            Some((v, s)) if v < value * (1.0 - 1e-9) => (value, chosen) = (v, s),
            _ => break,
        }
    }
    chosen.sort_unstable();
    let prediction = predict_with(scene, settings, d, &chosen, &shots)?;
    Ok(SensorChoice {
        sensors: chosen,
        merit: value,
        evaluations: evaluations.into_inner() + 1,
        prediction,
    })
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

/// The `granfit design --json` document: `parameters[{name, value, predicted_std, budget}]`
/// (a budget for the law's parameters), `correlation`, `identifiability{names, eigenvalues,
/// eigenvectors, weakest}`, `design{sensors, velocities, shots, noise_sd_n}`, `warnings`, with
/// several velocities `per_velocity[{velocity, parameters}]`, and when choosing sensors the
/// `candidates` (beads) and `choice{candidates, chosen, target, merit, evaluations}`.
pub fn design_document(
    p: &Prediction,
    per_velocity: &[Prediction],
    choice: Option<(&SensorChoice, &[usize], DesignTarget)>,
) -> serde_json::Value {
    use serde_json::{json, Value};
    let num = |v: f64| if v.is_finite() { json!(v) } else { Value::Null };
    let params = |p: &Prediction| -> Vec<Value> {
        p.parameters
            .iter()
            .map(|q| {
                let mut o = json!({
                    "name": q.name,
                    "value": num(q.value),
                    "predicted_std": num(q.predicted_std),
                });
                if let Some((_, b)) = p.budget.iter().find(|(n, _)| *n == q.name) {
                    o["budget"] = serde_json::to_value(b).unwrap_or(Value::Null);
                }
                o
            })
            .collect()
    };
    let mut doc = json!({
        "parameters": params(p),
        "correlation": p.correlation.iter().map(|r| r.iter().map(|v| num(*v)).collect::<Vec<_>>()).collect::<Vec<_>>(),
        "identifiability": {
            "names": p.identifiability.names,
            "eigenvalues": p.identifiability.eigenvalues.iter().map(|v| num(*v)).collect::<Vec<_>>(),
            "eigenvectors": p.identifiability.eigenvectors,
            "weakest": p.identifiability.weakest,
        },
        "design": {
            "sensors": p.sensors,
            "velocities": p.velocities,
            "shots": p.shots,
            "noise_sd_n": p.noise_sd_n,
        },
        "warnings": p.warnings,
    });
    if !per_velocity.is_empty() {
        doc["per_velocity"] = per_velocity
            .iter()
            .map(|q| json!({"velocity": q.velocities[0], "parameters": params(q)}))
            .collect();
    }
    if let Some((c, candidates, target)) = choice {
        doc["candidates"] = json!(candidates);
        doc["choice"] = json!({
            "candidates": candidates,
            "chosen": c.sensors,
            "target": target,
            "merit": num(c.merit),
            "evaluations": c.evaluations,
        });
    }
    doc
}

/// The predicted sd of the law's parameters (slot order) when one more sensor is put at each
/// bead of `beads` not among `sensors`: `(bead, sds)` per bead, from one simulation of every
/// bead per velocity. A bead whose design fails has infinite sds.
pub fn sensor_sweep(
    scene: &Experiment,
    settings: &FitSettings,
    d: &DesignSettings,
    sensors: &[usize],
    beads: &[usize],
) -> Result<Vec<(usize, Vec<f64>)>, FitError> {
    use rayon::prelude::*;
    settings.validate()?;
    d.validate()?;
    let scene = &d.stated(scene);
    let mut all: Vec<usize> = sensors.iter().chain(beads).copied().collect();
    all.sort_unstable();
    all.dedup();
    let velocities = d
        .velocities
        .clone()
        .unwrap_or_else(|| vec![scene.chain.impact_velocity_m_s]);
    let shots: Vec<Shot> = velocities
        .par_iter()
        .map(|&v| Shot::new(scene, settings, d, &all, v))
        .collect::<Result<_, _>>()?;
    // The noise of the given design, whichever sensor is added.
    let base = predict_with(scene, settings, d, sensors, &shots)?;
    let fixed = DesignSettings {
        noise: NoiseModel {
            sd_n: Some(base.noise_sd_n[0]),
            ..d.noise
        },
        ..d.clone()
    };
    let n_law = base.budget.len();
    Ok(beads
        .par_iter()
        .filter(|b| !sensors.contains(b))
        .map(|&b| {
            let mut s = sensors.to_vec();
            s.push(b);
            s.sort_unstable();
            let sds = predict_parts(scene, settings, &fixed, &s, &shots, false).map_or_else(
                |_| vec![f64::INFINITY; n_law],
                |p| {
                    p.parameters[..n_law]
                        .iter()
                        .map(|q| q.predicted_std)
                        .collect()
                },
            );
            (b, sds)
        })
        .collect())
}

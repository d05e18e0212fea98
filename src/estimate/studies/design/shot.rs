//! One velocity's noise-free recording of a design's beads and its simulation with
//! sensitivities at every recorded time ([`Shot`]), from which any sensor layout's recording and
//! simulation are sliced ([`Precomputed`]), so that a sensor search simulates once.

use super::types::DesignSettings;
use crate::chain::law::Params;
use crate::chain::simulate::{Request, SimError, SimSettings, Simulation, Simulator};
use crate::estimate::fit::{Evaluator, FitError, FitSettings};
use crate::io::synth::{synthesize_crystal, SynthSettings, SynthSpec, PAPER_SENSORS};
use crate::io::{Experiment, Traces};
use nalgebra::DMatrix;

/// The noise-free recording of `scene` at `v` (m/s), as the design records it, with the
/// manifest's stated nuisances, and its largest peak (N).
pub(super) fn clean_recording(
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
pub(super) struct Shot {
    /// The impact velocity (m/s).
    pub(super) v: f64,
    /// The recording's experiment without its traces (cloned per layout).
    bare: Experiment,
    /// Every candidate's noise-free trace.
    pub(super) traces: Traces,
    /// The simulation of every candidate at every recorded time, with sensitivities.
    pub(super) full: std::sync::Arc<Simulation>,
}

impl Shot {
    /// The shot at `v` of the beads `candidates`: one simulation with sensitivities at the
    /// design's times (`until_us`, else the recording's last time, every `step_us`); without
    /// either, the recording's length comes from a noise-free synthesis first.
    pub(super) fn new(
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

    /// One shot of `beads` per velocity of the design, simulated in parallel.
    pub(super) fn all(
        scene: &Experiment,
        settings: &FitSettings,
        d: &DesignSettings,
        beads: &[usize],
    ) -> Result<Vec<Shot>, FitError> {
        use rayon::prelude::*;
        d.velocities_of(scene)
            .par_iter()
            .map(|&v| Shot::new(scene, settings, d, beads, v))
            .collect()
    }

    /// The largest noise-free force over the beads `sensors` (all the shot's when `None`), N.
    pub(super) fn peak(&self, sensors: Option<&[usize]>) -> f64 {
        self.traces
            .beads
            .iter()
            .zip(&self.traces.forces)
            .filter(|(b, _)| sensors.is_none_or(|s| s.contains(b)))
            .flat_map(|(_, f)| f)
            .fold(0.0, |m: f64, f| m.max(*f))
    }

    /// The recording of the beads `sensors` only.
    pub(super) fn recording_of(&self, sensors: &[usize]) -> Experiment {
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
pub(super) struct Precomputed {
    /// The shot's simulation.
    pub(super) full: std::sync::Arc<Simulation>,
    /// The law's parameters it was simulated at.
    pub(super) params: Params,
    /// The impact velocity it was simulated at (m/s).
    pub(super) v: f64,
    /// Whether the evaluator is at that velocity now.
    pub(super) at_v: bool,
    /// What simulates anything else.
    pub(super) simulator: Simulator,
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
pub(super) fn sensors_of(scene: &Experiment, d: &DesignSettings) -> Vec<usize> {
    d.sensors.clone().unwrap_or_else(|| {
        scene
            .traces
            .as_ref()
            .map(|t| t.beads.clone())
            .unwrap_or_else(|| PAPER_SENSORS.to_vec())
    })
}

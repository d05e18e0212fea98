//! Sensor layouts: the `k` beads that minimise a design's target ([`choose_sensors`]) and the
//! predicted sd with one more sensor at each bead ([`sensor_sweep`]), each from one simulation of
//! every candidate per velocity.

use super::predict::{predict_parts, predict_with};
use super::shot::Shot;
use super::types::{DesignSettings, DesignTarget, NoiseModel, Prediction};
use crate::estimate::fit::{FitError, FitSettings};
use crate::io::Experiment;
use crate::settings::SettingsError;
use serde::Serialize;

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
    let shots = Shot::all(scene, settings, d, candidates)?;
    // The noise is the instrument's: a fraction of the largest peak over every candidate,
    // whichever sensors are chosen.
    let mut d = d.clone();
    if d.noise.sd_n.is_none() {
        let peak = shots.iter().map(|s| s.peak(None)).fold(0.0, f64::max);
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
    let shots = Shot::all(scene, settings, d, &all)?;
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

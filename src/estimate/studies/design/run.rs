//! A whole design request, as `granfit design` and `granfit.design` make it ([`run_design`]):
//! the prediction at the given sensors or at the ones a search chooses, and each velocity of a
//! campaign alone.

use super::predict::{design_sensors, per_velocity, predict_at};
use super::search::{choose_sensors, SensorChoice};
use super::types::{DesignSettings, DesignTarget, Prediction};
use crate::estimate::fit::{FitError, FitSettings};
use crate::io::Experiment;

/// A sensor search: the `k` beads among `candidates` that minimise `target`.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorSearch {
    /// How many beads to choose.
    pub k: usize,
    /// The beads to choose from (default `None`: every bead of the chain).
    pub candidates: Option<Vec<usize>>,
    /// What the choice minimises (default [`DesignTarget::Alpha`]).
    pub target: DesignTarget,
}

/// What a design request found.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignRun {
    /// The prediction (at the chosen sensors when a search was asked for).
    pub prediction: Prediction,
    /// Each velocity of a campaign alone (empty for one velocity).
    pub per_velocity: Vec<Prediction>,
    /// The search's choice, the beads it chose from and its target, when one was asked for.
    pub choice: Option<(SensorChoice, Vec<usize>, DesignTarget)>,
}

/// Predicts `d` on `scene` fitted with `settings`: at the sensors `search` chooses, or at the
/// design's own; and each velocity alone.
pub fn run_design(
    scene: &Experiment,
    settings: &FitSettings,
    d: &DesignSettings,
    search: Option<&SensorSearch>,
) -> Result<DesignRun, FitError> {
    let (prediction, choice) = match search {
        Some(s) => {
            let candidates = s
                .candidates
                .clone()
                .unwrap_or_else(|| (1..=scene.chain.beads).collect());
            let ch = choose_sensors(scene, settings, d, s.k, &candidates, s.target)?;
            (ch.prediction.clone(), Some((ch, candidates, s.target)))
        }
        None => (
            predict_at(scene, settings, d, &design_sensors(scene, d))?,
            None,
        ),
    };
    let per_velocity = per_velocity(scene, settings, d, &prediction.sensors)?;
    Ok(DesignRun {
        prediction,
        per_velocity,
        choice,
    })
}

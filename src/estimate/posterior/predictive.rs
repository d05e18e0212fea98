//! Posterior-predictive bands on the recorded traces: at evenly thinned draws, each sensor's
//! model reading at its window samples (a forward solve per draw), with and without a draw of
//! the sensor's noise; their 5, 50 and 95 % quantiles per sample beside the recording
//! ([`PredictiveBand`]).

use super::diagnostics::quantile;
use super::run::{members_of, simulators};
use super::run::{SampleError, SampleReport};
use crate::estimate::fit::FitProblem;
use crate::io::Experiment;
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;

/// One sensor's bands.
#[derive(Debug, Clone, PartialEq)]
pub struct PredictiveBand {
    /// The experiment's index (in a pooled posterior).
    pub member: usize,
    /// The sensor bead.
    pub bead: usize,
    /// The window's sample times (µs, the file's axis).
    pub times_us: Vec<f64>,
    /// The recorded samples there (N, baseline removed).
    pub recorded: Vec<f64>,
    /// 5, 50 and 95 % of the model reading over the draws (N).
    pub reading: [Vec<f64>; 3],
    /// 5 and 95 % of the reading plus the sensor's noise (N): where a new recording's samples
    /// fall.
    pub predictive: [Vec<f64>; 2],
}

/// The bands of `sensors` (indices into each target's sensors) of every experiment of `exps`
/// (those `r` was sampled from), at `draws` draws thinned evenly over all chains.
pub fn predictive_bands(
    r: &SampleReport,
    exps: &[&Experiment],
    sensors: &[usize],
    draws: usize,
) -> Result<Vec<PredictiveBand>, SampleError> {
    let fail = SampleError::Predictive;
    let scenes: Vec<_> = exps.iter().map(|e| e.scene()).collect();
    let make = simulators(&scenes);
    let members = members_of(&r.targets, &make).map_err(fail)?;
    let problem = FitProblem::new(members, r.parameters.clone());
    let all: Vec<&nalgebra::DVector<f64>> = r.chains.iter().flat_map(|c| &c.draws).collect();
    let step = (all.len() / draws.max(1)).max(1);
    // readings[draw][member][sensor] at the window samples.
    let mut readings = Vec::new();
    for x in all.iter().step_by(step) {
        let evs = problem
            .forward(x, r.rtol)
            .map_err(|e| fail(e.to_string()))?;
        readings.push(evs.into_iter().map(|ev| ev.readings).collect::<Vec<_>>());
    }
    let mut rng = rand::rngs::StdRng::seed_from_u64(r.settings.seed);
    let mut out = Vec::new();
    for (e, t) in r.targets.iter().enumerate() {
        for &n in sensors.iter().filter(|&&n| n < t.sensors.len()) {
            let s = &t.sensors[n];
            let sd = r.fit.noise[e][n].sd_n;
            let k_len = s.times_us.len();
            let mut reading: [Vec<f64>; 3] = Default::default();
            let mut predictive: [Vec<f64>; 2] = Default::default();
            for k in 0..k_len {
                let at: Vec<f64> = readings.iter().map(|d| d[e][n][k]).collect();
                let noisy: Vec<f64> = at
                    .iter()
                    .map(|v| v + sd * rng.sample::<f64, _>(StandardNormal))
                    .collect();
                for (q, p) in [0.05, 0.5, 0.95].iter().enumerate() {
                    reading[q].push(quantile(&at, *p));
                }
                predictive[0].push(quantile(&noisy, 0.05));
                predictive[1].push(quantile(&noisy, 0.95));
            }
            out.push(PredictiveBand {
                member: e,
                bead: s.bead,
                times_us: s.times_us.clone(),
                recorded: s.force.clone(),
                reading,
                predictive,
            });
        }
    }
    Ok(out)
}

//! What an experiment states about its nuisances — the stated impact velocity, sensor gains and
//! RC time constant with their uncertainties ([`Stated`]) — and what its sensors read at one
//! parameter vector ([`Reading`]: `g_n · HP_τ(F_n)` at an impact velocity; `docs/model.md` §8).

use serde::Serialize;

/// What an experiment states about its nuisances (from its manifest; see
/// [`crate::io::Experiment`]): the fit's parameters are made from it.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct Stated {
    /// The stated impact velocity (m/s; the manifest's `impact_velocity_m_s`).
    pub velocity_m_s: f64,
    /// Its standard uncertainty (m/s; `impact_velocity_sd_m_s`, `None` when not stated).
    pub velocity_sd_m_s: Option<f64>,
    /// Per fitted sensor (the target's order): its bead, stated gain and gain sd.
    pub gains: Vec<(usize, f64, Option<f64>)>,
    /// The stated RC time constant of the sensors (µs; `None`: ideal sensors, no high-pass).
    pub rc_us: Option<f64>,
    /// Its standard uncertainty (µs; `None` when not stated).
    pub rc_sd_us: Option<f64>,
}

impl Stated {
    /// What `exp` states, for the sensor beads `beads` (the target's).
    pub fn of(exp: &crate::io::Experiment, beads: &[usize]) -> Self {
        let c = &exp.calibration;
        Stated {
            velocity_m_s: exp.chain.impact_velocity_m_s,
            velocity_sd_m_s: exp.impact_velocity_sd_m_s,
            gains: beads
                .iter()
                .map(|&b| {
                    let (m, sd) = c.gain_prior(b);
                    (b, m, sd)
                })
                .collect(),
            rc_us: c.rc_us,
            rc_sd_us: c.rc_sd_us,
        }
    }
}

/// The reading of one member at a parameter vector (see `ParameterLayout::reading`,
/// `estimate::parameters`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Reading {
    /// The impact velocity to simulate at (m/s; `None`: the scene's).
    pub velocity_m_s: Option<f64>,
    /// Per sensor: its gain (empty: all 1).
    pub gains: Vec<f64>,
    /// The RC time constant (µs; `None`: no filter).
    pub tau_us: Option<f64>,
}

impl Reading {
    /// Gain of sensor `n` (1 without gains).
    pub fn gain(&self, n: usize) -> f64 {
        self.gains.get(n).copied().unwrap_or(1.0)
    }
}

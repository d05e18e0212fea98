//! The fitted model as the sensors read it (`docs/model.md` §8): sensor n reads
//! `g_n · HP_τ(F_n(t + t₀))`, its gain times the RC high-pass of the force simulated at the
//! impact velocity, at file time t plus the trigger offset t₀ — with the fitted values where
//! the fit estimated them and the stated ones elsewhere ([`Readout`]). Figures and anything else
//! that draws the model over a recording read it through here, so that they show what the fit
//! compared ([`FitReport::windows`] holds the fit's own reading of each sensor's window).

use super::report::FitReport;
pub use super::report::SensorWindow;
use crate::chain::law::Params;
use crate::chain::simulate::{Request, SimError, SimSettings, Simulator};
use crate::estimate::parameters::Estimate;
use crate::io::Experiment;
use crate::signal::highpass::filter_in_place;
use nalgebra::DMatrix;

/// Integrator tolerance of a readout's simulations (the fit's final tolerance's default).
pub const READOUT_RTOL: f64 = 1e-7;

/// One nuisance of a readout: its value, and its estimate when the fit estimated it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Nuisance {
    /// The value the model is read at (fitted, else stated).
    pub value: f64,
    /// The stated value (the manifest's).
    pub stated: f64,
    /// The fit's estimate, when the fit estimated it (`None`: held at the stated value).
    pub fitted: Option<Estimate>,
}

impl Nuisance {
    /// A value held at what the manifest states.
    pub fn stated(v: f64) -> Self {
        Nuisance {
            value: v,
            stated: v,
            fitted: None,
        }
    }

    /// Its standard error (0 when held or without one).
    pub fn std(&self) -> f64 {
        self.fitted.and_then(|e| e.std).unwrap_or(0.0)
    }
}

/// How one experiment's sensors read the model: the law's parameters, the impact velocity, the
/// trigger offset, the RC constant and each sensor's gain.
#[derive(Debug, Clone, PartialEq)]
pub struct Readout {
    /// The law and its parameters.
    pub params: Params,
    /// The impact velocity (m/s).
    pub velocity_m_s: Nuisance,
    /// The trigger offset t₀ (µs; model time = file time + t₀), when fitted.
    pub trigger_us: Option<Estimate>,
    /// The RC time constant (µs), when the sensors have one.
    pub rc_us: Option<Nuisance>,
    /// Per recorded sensor: its bead and gain.
    pub gains: Vec<(usize, Nuisance)>,
}

impl Readout {
    /// The model at `params` as `exp`'s manifest states its sensors and impact velocity (no
    /// trigger offset).
    pub fn stated(exp: &Experiment, params: Params) -> Self {
        let c = &exp.calibration;
        Readout {
            params,
            velocity_m_s: Nuisance::stated(exp.chain.impact_velocity_m_s),
            trigger_us: None,
            rc_us: c.rc_us.map(Nuisance::stated),
            gains: exp
                .sensors()
                .iter()
                .map(|&b| (b, Nuisance::stated(c.gain_prior(b).0)))
                .collect(),
        }
    }

    /// The model of `report`'s fit of `exp` (its first experiment, for a pooled fit): the fitted
    /// law's parameters and every nuisance at its estimate (held ones at the stated value).
    pub fn of_fit(report: &FitReport, exp: &Experiment) -> Self {
        let mut r = Readout::stated(exp, report.params());
        r.trigger_us = report.trigger_offset().copied();
        let layout = &report.parameters;
        let Some(n) = report.nuisances.first() else {
            return r;
        };
        let member = layout.member(0);
        r.velocity_m_s = Nuisance {
            value: n.velocity_m_s.value,
            stated: r.velocity_m_s.stated,
            fitted: layout.velocity(0).map(|_| n.velocity_m_s),
        };
        if let (Some(rc), Some(stated)) = (n.rc_us, r.rc_us) {
            r.rc_us = Some(Nuisance {
                value: rc.value,
                stated: stated.stated,
                fitted: member.rc.and_then(|e| e.parameter()).map(|_| rc),
            });
        }
        for (k, (bead, g)) in n.gains.iter().enumerate() {
            let fitted = member.gains.get(k).and_then(|e| e.parameter()).map(|_| *g);
            if let Some((_, slot)) = r.gains.iter_mut().find(|(b, _)| b == bead) {
                *slot = Nuisance {
                    value: g.value,
                    stated: slot.stated,
                    fitted,
                };
            }
        }
        r
    }

    /// The same readout at other law parameters (a comparison model with the same nuisances).
    pub fn at(&self, params: Params) -> Self {
        Readout {
            params,
            ..self.clone()
        }
    }

    /// Sensor `bead`'s gain (1 for a bead that is not a recorded sensor).
    pub fn gain(&self, bead: usize) -> f64 {
        self.gains
            .iter()
            .find(|(b, _)| *b == bead)
            .map_or(1.0, |(_, g)| g.value)
    }

    /// The trigger offset (µs; 0 when not fitted).
    pub fn t0_us(&self) -> f64 {
        self.trigger_us.map_or(0.0, |e| e.value)
    }

    /// Whether any nuisance was fitted.
    pub fn any_fitted(&self) -> bool {
        self.velocity_m_s.fitted.is_some()
            || self.trigger_us.is_some()
            || self.rc_us.is_some_and(|r| r.fitted.is_some())
            || self.gains.iter().any(|(_, g)| g.fitted.is_some())
    }

    /// The simulator of `exp`'s scene at this readout's impact velocity.
    pub fn simulator(&self, exp: &Experiment) -> Result<Simulator, SimError> {
        let settings = SimSettings {
            rtol: READOUT_RTOL,
            ..Default::default()
        };
        let mut sim = Simulator::new(&exp.scene(), settings)?;
        sim.set_impact_velocity(self.velocity_m_s.value)?;
        Ok(sim)
    }

    /// What the sensors at `beads` read at model times `times_us` (µs after impact, strictly
    /// increasing; the first before the pulse reaches them), one column per bead:
    /// `g_n · HP_τ(F_n)`. `gains`: multiply by each bead's gain (else gain 1: the force as a
    /// calibrated sensor reads it).
    pub fn read(
        &self,
        sim: &mut Simulator,
        beads: &[usize],
        times_us: &[f64],
        gains: bool,
    ) -> Result<DMatrix<f64>, SimError> {
        let req = Request {
            sensors: beads.to_vec(),
            times_us: times_us.to_vec(),
            sensitivities: false,
            velocity_sensitivity: false,
            contacts: vec![],
        };
        sim.set_impact_velocity(self.velocity_m_s.value)?;
        let mut f = sim.run(self.params, &req)?.force;
        for (j, &b) in beads.iter().enumerate() {
            let mut col = f.column_mut(j);
            if let Some(rc) = self.rc_us {
                filter_in_place(times_us, rc.value, col.as_mut_slice());
            }
            if gains {
                col *= self.gain(b);
            }
        }
        Ok(f)
    }

    /// What the figures' titles say of the nuisances: each fitted one with its value (and the
    /// stated value beside the velocity), e.g. `v 1.316 m/s fitted (1.30 stated), 8 gains
    /// 0.90–1.05 fitted, t₀ 0.50 µs fitted`; the stated velocity alone when none was fitted.
    pub fn describe(&self) -> String {
        let v = &self.velocity_m_s;
        let mut parts = vec![match v.fitted {
            Some(_) => format!("v {:.3} m/s fitted ({} stated)", v.value, v.stated),
            None => format!("v {} m/s", v.value),
        }];
        let fitted: Vec<f64> = self
            .gains
            .iter()
            .filter(|(_, g)| g.fitted.is_some())
            .map(|(_, g)| g.value)
            .collect();
        if !fitted.is_empty() {
            let (lo, hi) = fitted
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), g| {
                    (a.min(*g), b.max(*g))
                });
            parts.push(if fitted.len() == 1 {
                format!("gain {lo:.3} fitted")
            } else {
                format!("{} gains {lo:.2}–{hi:.2} fitted", fitted.len())
            });
        }
        if let Some(rc) = self.rc_us {
            parts.push(match rc.fitted {
                Some(_) => format!("RC {:.0} µs fitted", rc.value),
                None => format!("RC {} µs", rc.value),
            });
        }
        if let Some(t0) = self.trigger_us {
            parts.push(format!("t₀ {:.2} µs fitted", t0.value));
        }
        parts.join(", ")
    }
}

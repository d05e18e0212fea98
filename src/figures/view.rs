//! What the validation figures of one experiment draw ([`View`]): the recording as the fit read
//! it (baselines removed, time moved by the fitted trigger offset), the model as its sensors
//! read it ([`Readout`]: gain × RC high-pass of the force at the fitted impact velocity;
//! `docs/model.md` §8), and the fit they come from; and the model's peaks along the chain with
//! their ±1 sd band from the fit's full covariance ([`model_peaks`], [`peak_band`]).

use crate::chain::law::Params;
use crate::chain::simulate::SimError;
use crate::chain::simulate::{Request, Simulator};
use crate::estimate::fit::{FitReport, Readout};
use crate::estimate::parameters::ParameterKind;
use crate::io::{Experiment, Traces};

/// Why a figure could not be built.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    /// The experiment has no traces.
    #[error("{name}: the experiment has no recordings")]
    NoTraces {
        /// The experiment's name.
        name: String,
    },
    /// A sensor asked for is not recorded.
    #[error("{name}: sensor bead {bead} is not recorded")]
    NoSensor {
        /// The experiment's name.
        name: String,
        /// The bead asked for.
        bead: usize,
    },
    /// A sensor's first pulse could not be located.
    #[error("{name}, bead {bead}: {message}")]
    Pulse {
        /// The experiment's name.
        name: String,
        /// The sensor bead.
        bead: usize,
        /// The pulse locator's message.
        message: String,
    },
    /// The scene could not be simulated.
    #[error("{name}: {source}")]
    Simulation {
        /// The experiment's name.
        name: String,
        /// Why.
        #[source]
        source: SimError,
    },
}

pub(super) fn traces(exp: &Experiment) -> Result<&Traces, FigureError> {
    exp.traces.as_ref().ok_or_else(|| FigureError::NoTraces {
        name: exp.name.clone(),
    })
}

/// The recording, the model as its sensors read it, and the fit behind them.
#[derive(Debug, Clone)]
pub struct View<'a> {
    /// The recording as the fit read it ([`FitReport::corrected`]; as recorded without a fit):
    /// its time axis is model time, µs after impact.
    pub exp: Experiment,
    /// The model as the sensors read it.
    pub readout: Readout,
    /// The fit the readout comes from (`None`: the model at given parameters and the stated
    /// nuisances).
    pub fit: Option<&'a FitReport>,
}

impl<'a> View<'a> {
    /// The view of `fit`, a fit of `exp`.
    pub fn of_fit(exp: &Experiment, fit: &'a FitReport) -> Self {
        View {
            exp: fit.corrected(exp),
            readout: Readout::of_fit(fit, exp),
            fit: Some(fit),
        }
    }

    /// The model at `params` with the nuisances `exp`'s manifest states, over the recording.
    pub fn stated(exp: &Experiment, params: Params) -> Self {
        View {
            exp: exp.clone(),
            readout: Readout::stated(exp, params),
            fit: None,
        }
    }

    /// The simulator of the experiment's scene at the readout's impact velocity.
    pub fn simulator(&self) -> Result<Simulator, FigureError> {
        self.readout
            .simulator(&self.exp)
            .map_err(|source| self.simulation_error(source))
    }

    /// A failed simulation of this view's experiment.
    pub fn simulation_error(&self, source: crate::chain::simulate::SimError) -> FigureError {
        FigureError::Simulation {
            name: self.exp.name.clone(),
            source,
        }
    }

    /// What the sensors at `beads` read of `readout` at the recording's times `times_us` (model
    /// time), with their gains.
    pub fn read(
        &self,
        sim: &mut Simulator,
        readout: &Readout,
        beads: &[usize],
        times_us: &[f64],
    ) -> Result<nalgebra::DMatrix<f64>, FigureError> {
        readout
            .read(sim, beads, times_us, true)
            .map_err(|source| self.simulation_error(source))
    }
}

/// Step of the model-peak grid (µs).
const PEAK_GRID_US: f64 = 0.2;

/// Peak of what a calibrated sensor (gain 1, the RC high-pass if any) reads of `readout` at
/// every bead 1..=N, over the recording's time span stretched so that the pulse reaches the
/// last bead too (by the ratio of N to the farthest recorded sensor).
pub fn model_peaks(
    view: &View,
    sim: &mut Simulator,
    readout: &Readout,
) -> Result<Vec<(f64, f64)>, FigureError> {
    let exp = &view.exp;
    let tr = traces(exp)?;
    let n = exp.chain.beads;
    let last = tr.beads.iter().copied().max().unwrap_or(n).max(1);
    let until = tr.time_us.last().copied().unwrap_or(0.0) * (n as f64 / last as f64).max(1.0);
    let req = Request::grid((1..=n).collect(), until, PEAK_GRID_US, false);
    let out = readout
        .read(sim, &req.sensors, &req.times_us, false)
        .map_err(|source| view.simulation_error(source))?;
    Ok((0..n)
        .map(|j| ((j + 1) as f64, out.column(j).max()))
        .collect())
}

/// Central-difference step, in standard errors, of the band's derivatives.
const BAND_STEP_SD: f64 = 0.1;

/// The ±1 sd half-width of the model's peaks along the chain (one per bead, as
/// [`model_peaks`]): the fit's full covariance of the parameters the calibrated model depends
/// on — the law's, the impact velocity, the RC constant; the gains enter the recorded peaks'
/// error bars instead — propagated linearly, `sd_n² = Σ_ab J_na C_ab J_nb`, with `J` by central
/// differences of ±0.1 sd. `None` without standard errors.
pub fn peak_band(view: &View, sim: &mut Simulator) -> Result<Option<Vec<f64>>, FigureError> {
    let Some(fit) = view.fit else {
        return Ok(None);
    };
    let Some(u) = fit.uncertainty.as_ref() else {
        return Ok(None);
    };
    let layout = &fit.parameters;
    let mut columns: Vec<(usize, Vec<f64>)> = Vec::new();
    for (i, p) in layout.iter().enumerate() {
        let sd = u.full_std.get(i).copied().unwrap_or(0.0);
        if !(sd.is_finite() && sd > 0.0) {
            continue;
        }
        let h = BAND_STEP_SD * sd;
        let moved = |d: f64| -> Option<Readout> {
            let mut r = view.readout.clone();
            match p.kind {
                ParameterKind::Law(q) => {
                    let params = r.params.with(q, r.params.value(q) + d);
                    params.validate().ok()?;
                    r.params = params;
                }
                ParameterKind::Velocity { experiment: 0 } => r.velocity_m_s.value += d,
                ParameterKind::Rc { .. } => r.rc_us.as_mut()?.value += d,
                _ => return None,
            }
            Some(r)
        };
        let (Some(up), Some(down)) = (moved(h), moved(-h)) else {
            continue;
        };
        let hi = model_peaks(view, sim, &up)?;
        let lo = model_peaks(view, sim, &down)?;
        let d = hi.iter().zip(&lo).map(|(a, b)| (a.1 - b.1) / (2.0 * h));
        columns.push((i, d.collect()));
    }
    if columns.is_empty() {
        return Ok(None);
    }
    let c = &u.full_covariance;
    let beads = columns[0].1.len();
    let sd = (0..beads)
        .map(|n| {
            let mut v = 0.0;
            for (a, ja) in &columns {
                for (b, jb) in &columns {
                    v += ja[n] * c[*a][*b] * jb[n];
                }
            }
            v.max(0.0).sqrt()
        })
        .collect();
    Ok(Some(sd))
}

/// The factor a band of half-widths `sd` is drawn exaggerated by so that it is visible on an
/// axis up to `top`: the smallest of 1, 2, 5, 10, 20, … that makes its median width at least
/// 2 % of `top`.
pub fn band_factor(sd: &[f64], top: f64) -> f64 {
    let mut w: Vec<f64> = sd
        .iter()
        .map(|s| 2.0 * s)
        .filter(|s| s.is_finite())
        .collect();
    if w.is_empty() {
        return 1.0;
    }
    w.sort_by(f64::total_cmp);
    let median = w[w.len() / 2];
    let want = 0.02 * top;
    let mut f = 1.0;
    for k in 0..19 {
        f = [1.0, 2.0, 5.0][k % 3] * 10f64.powi((k / 3) as i32);
        if f * median >= want {
            break;
        }
    }
    f
}

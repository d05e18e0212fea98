//! Lossless binary forms (CBOR) of what a fit, a comparison and a profile return — a
//! [`FitReport`] with every field (its windows' samples as byte strings), the paper's protocol,
//! one experiment's comparison of laws, its profiles — so that a result read back in another run or process
//! ([`super::results`], Python's pickle) is exactly the one computed.

use super::compare::{ExperimentComparison, LawFit};
use super::profile::{ParameterProfile, ProfileReport};
use super::protocol::PaperProtocol;
use crate::chain::law::{Law, LawParam, Params};
use crate::estimate::fit::{FitError, FitReport, FitStatus, SensorWindow, SolverKind};
use crate::estimate::inference::{Budget, GoodnessOfFit, NuisanceEstimates, Uncertainty};
use crate::estimate::objective::PaperMetrics;
use crate::estimate::parameters::{Estimate, ParameterLayout};
use crate::signal::baseline::Baseline;
use crate::signal::noise::NoiseEstimate;
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// The lossless form of a [`FitReport`]: every field, as it is.
#[derive(Serialize, Deserialize)]
#[serde(remote = "FitReport")]
struct FitReportDef {
    name: String,
    material: String,
    sensors: Vec<usize>,
    law: Law,
    law_estimates: Vec<(LawParam, Estimate)>,
    correlation: f64,
    uncertainty: Option<Uncertainty>,
    metrics: Vec<PaperMetrics>,
    cost: f64,
    status: FitStatus,
    converged: bool,
    solver: SolverKind,
    iterations: u64,
    simulations: usize,
    failed_simulations: usize,
    seconds: f64,
    start: Params,
    samples: usize,
    starts: usize,
    noise_floor: f64,
    cost_ratio: f64,
    trigger_offsets: Vec<Estimate>,
    trigger_start_us: Vec<f64>,
    baselines: Vec<Vec<Baseline>>,
    parameters: ParameterLayout,
    normal_equations: Option<(DMatrix<f64>, DVector<f64>)>,
    nuisances: Vec<NuisanceEstimates>,
    budget: Option<Budget>,
    goodness_of_fit: Option<GoodnessOfFit>,
    noise: Vec<Vec<NoiseEstimate>>,
    x: DVector<f64>,
    #[serde(with = "windows")]
    windows: Vec<Vec<SensorWindow>>,
    noise_units: bool,
}

/// Numbers as one byte string (little-endian `f64`s): a window's samples, fast to write.
struct F64s(Vec<f64>);

impl Serialize for F64s {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let bytes: Vec<u8> = self.0.iter().flat_map(|x| x.to_le_bytes()).collect();
        s.serialize_bytes(&bytes)
    }
}

impl<'de> Deserialize<'de> for F64s {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Bytes;
        impl serde::de::Visitor<'_> for Bytes {
            type Value = F64s;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("little-endian f64 bytes")
            }
            fn visit_bytes<E: serde::de::Error>(self, b: &[u8]) -> Result<F64s, E> {
                if !b.len().is_multiple_of(8) {
                    return Err(E::custom("not a whole number of f64"));
                }
                let mut out = Vec::with_capacity(b.len() / 8);
                for c in b.chunks_exact(8) {
                    let mut w = [0u8; 8];
                    w.copy_from_slice(c);
                    out.push(f64::from_le_bytes(w));
                }
                Ok(F64s(out))
            }
        }
        d.deserialize_bytes(Bytes)
    }
}

/// [`SensorWindow`]s with their samples as byte strings.
mod windows {
    use super::{F64s, SensorWindow};
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    #[derive(Serialize, Deserialize)]
    struct Window {
        bead: usize,
        times_us: F64s,
        recorded: F64s,
        model: F64s,
    }

    pub fn serialize<S: Serializer>(w: &[Vec<SensorWindow>], s: S) -> Result<S::Ok, S::Error> {
        let out: Vec<Vec<Window>> = w
            .iter()
            .map(|e| {
                e.iter()
                    .map(|w| Window {
                        bead: w.bead,
                        times_us: F64s(w.times_us.clone()),
                        recorded: F64s(w.recorded.clone()),
                        model: F64s(w.model.clone()),
                    })
                    .collect()
            })
            .collect();
        out.serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(
        d: D,
    ) -> Result<Vec<Vec<SensorWindow>>, D::Error> {
        let w: Vec<Vec<Window>> = Vec::deserialize(d)?;
        Ok(w.into_iter()
            .map(|e| {
                e.into_iter()
                    .map(|w| SensorWindow {
                        bead: w.bead,
                        times_us: w.times_us.0,
                        recorded: w.recorded.0,
                        model: w.model.0,
                    })
                    .collect()
            })
            .collect())
    }
}

/// A report in its lossless form.
#[derive(Serialize, Deserialize)]
struct Report(#[serde(with = "FitReportDef")] FitReport);

/// The lossless form of a [`PaperProtocol`].
#[derive(Serialize, Deserialize)]
struct Paper {
    name: String,
    sensors: Vec<usize>,
    fits: Vec<Report>,
    alpha: f64,
    alpha_std: f64,
    gamma: f64,
    gamma_std: f64,
    seconds: f64,
}

/// What a result file's `record` holds.
#[derive(Serialize, Deserialize)]
struct Record {
    report: Report,
    paper: Option<Paper>,
}

/// A report (and the paper's protocol, when it was run) in its lossless binary form (CBOR):
/// what a result file's `record` holds, and what Python pickles.
pub fn encode_report(report: &FitReport, paper: Option<&PaperProtocol>) -> Result<Vec<u8>, String> {
    let record = Record {
        report: Report(report.clone()),
        paper: paper.map(|p| Paper {
            name: p.name.clone(),
            sensors: p.sensors.clone(),
            fits: p.fits.iter().cloned().map(Report).collect(),
            alpha: p.alpha,
            alpha_std: p.alpha_std,
            gamma: p.gamma,
            gamma_std: p.gamma_std,
            seconds: p.seconds,
        }),
    };
    let mut cbor = Vec::new();
    ciborium::into_writer(&record, &mut cbor).map_err(|e| e.to_string())?;
    Ok(cbor)
}

/// The report (and paper protocol) [`encode_report`] wrote, exactly.
pub fn decode_report(bytes: &[u8]) -> Result<(FitReport, Option<PaperProtocol>), String> {
    let record: Record = ciborium::from_reader(bytes).map_err(|e| e.to_string())?;
    let paper = record.paper.map(|p| PaperProtocol {
        name: p.name,
        sensors: p.sensors,
        fits: p.fits.into_iter().map(|r| r.0).collect(),
        alpha: p.alpha,
        alpha_std: p.alpha_std,
        gamma: p.gamma,
        gamma_std: p.gamma_std,
        seconds: p.seconds,
    });
    Ok((record.report.0, paper))
}

/// The lossless form of a law's fit in a comparison (a failed fit as its message).
#[derive(Serialize, Deserialize)]
struct LawFitRecord {
    law: Law,
    fit: Result<Report, String>,
    k: usize,
    minus_two_log_l: f64,
    aic: f64,
    bic: f64,
    akaike_weight: f64,
    delta_bic: f64,
}

/// The lossless form of one experiment's comparison.
#[derive(Serialize, Deserialize)]
struct ComparisonRecord {
    name: String,
    samples: usize,
    n_eff: f64,
    rho: f64,
    laws: Vec<LawFitRecord>,
    best: Option<Law>,
}

/// One experiment's comparison of laws in a lossless binary form (CBOR; a failed fit keeps
/// its message): what a comparison done in another process sends back.
pub fn encode_comparison(c: &ExperimentComparison) -> Result<Vec<u8>, String> {
    let record = ComparisonRecord {
        name: c.name.clone(),
        samples: c.samples,
        n_eff: c.n_eff,
        rho: c.rho,
        laws: c
            .laws
            .iter()
            .map(|l| LawFitRecord {
                law: l.law,
                fit: match &l.fit {
                    Ok(r) => Ok(Report(r.clone())),
                    Err(e) => Err(e.to_string()),
                },
                k: l.k,
                minus_two_log_l: l.minus_two_log_l,
                aic: l.aic,
                bic: l.bic,
                akaike_weight: l.akaike_weight,
                delta_bic: l.delta_bic,
            })
            .collect(),
        best: c.best,
    };
    let mut cbor = Vec::new();
    ciborium::into_writer(&record, &mut cbor).map_err(|e| e.to_string())?;
    Ok(cbor)
}

/// The comparison [`encode_comparison`] wrote (a failed fit as [`FitError::Elsewhere`]).
pub fn decode_comparison(bytes: &[u8]) -> Result<ExperimentComparison, String> {
    let r: ComparisonRecord = ciborium::from_reader(bytes).map_err(|e| e.to_string())?;
    Ok(ExperimentComparison {
        name: r.name,
        samples: r.samples,
        n_eff: r.n_eff,
        rho: r.rho,
        laws: r
            .laws
            .into_iter()
            .map(|l| LawFit {
                law: l.law,
                fit: l.fit.map(|r| r.0).map_err(FitError::Elsewhere),
                k: l.k,
                minus_two_log_l: l.minus_two_log_l,
                aic: l.aic,
                bic: l.bic,
                akaike_weight: l.akaike_weight,
                delta_bic: l.delta_bic,
            })
            .collect(),
        best: r.best,
    })
}

/// The lossless form of a [`ProfileReport`] (each profile's name is read back from its
/// parameter).
#[derive(Serialize, Deserialize)]
struct ProfileRecord {
    fit: Report,
    parameters: Vec<ParameterProfile>,
}

/// One experiment's profiles in a lossless binary form (CBOR): what `granfit profile
/// --results` stores.
pub fn encode_profile(r: &ProfileReport) -> Result<Vec<u8>, String> {
    let record = ProfileRecord {
        fit: Report(r.fit.clone()),
        parameters: r.parameters.clone(),
    };
    let mut cbor = Vec::new();
    ciborium::into_writer(&record, &mut cbor).map_err(|e| e.to_string())?;
    Ok(cbor)
}

/// The profiles [`encode_profile`] wrote.
pub fn decode_profile(bytes: &[u8]) -> Result<ProfileReport, String> {
    let r: ProfileRecord = ciborium::from_reader(bytes).map_err(|e| e.to_string())?;
    let mut parameters = r.parameters;
    for p in &mut parameters {
        p.name = p.param.name();
    }
    Ok(ProfileReport {
        fit: r.fit.0,
        parameters,
    })
}

//! Standard errors of (α̂, γ̂): a sandwich estimator with a Newey–West (HAC) covariance of the
//! recording's errors (`docs/model.md` §7, "Uncertainty"; priors: §8).
//!
//! # Method
//! Linearise the fit around θ̂: a perturbation δy of the recorded samples moves the
//! Gauss–Newton solution by `δθ = −H⁻¹ Σ_k g_k δy_k`, with `H = JᵀJ` and `g_k = Jᵀ ∂r/∂y_k`
//! ([`mod@super::influence`]; it includes the recorded peak's dependence on the samples near
//! the top). So
//!
//! ```text
//! Cov(θ̂) = H⁻¹ S H⁻¹,   S = Var(Σ_k g_k ε_k),   ε = the recording's errors (noise and model error)
//! ```
//!
//! estimated from the data residuals `e_k = F^exp(t_k) − F(t_k; θ̂)` of each sensor's window
//! (sensors, and experiments, independent of each other) by a *prewhitened* Newey–West
//! estimator (Andrews & Monahan 1992, applied to the residual series):
//!
//! 1. ρ = lag-1 autocorrelation of the residuals, pooled over the sensors; φ = clamp(ρ, 0, 0.97);
//! 2. whiten, `u_k = e_k − φ e_{k−1}` (`u_0 = e_0`), and recolour the influences,
//!    `h_m = g_m + φ h_{m+1}`, so that `Σ_k g_k e_k = Σ_m h_m u_m` exactly;
//! 3. `S = c Σ_sensors [ Σ_m s_m s_mᵀ + Σ_{j ≥ 1} w_j Σ_m (s_m s_{m+j}ᵀ + s_{m+j} s_mᵀ) ]`,
//!    `s_m = h_m u_m`, Bartlett weights `w_j = max(0, 1 − j/b)` (Newey & West 1987), b from
//!    Andrews' (1991) AR(1) plug-in rule on the whitened residuals,
//!    `b = 1.1447 (a n)^{1/3}`, `a = 4ρ_u²/((1−ρ_u)²(1+ρ_u)²)`, n the mean window length in
//!    samples; `c = M/(M−P)` for P fitted parameters and M recorded samples.
//!
//! * **White noise.** ρ ≈ 0: no whitening, b ≈ 1 sample, and `S ≈ σ² Σ g gᵀ`, the classical
//!   (heteroscedasticity-robust) result, valid for any objective weights. Measured: 200 noise
//!   replicates cover the truth within ±1 sd in 72 % and ±2 sd in 97.5 % (`tests/it/fit_calibration.rs`).
//! * **Correlated errors** (model error on densely sampled traces, where a naive s²(JᵀJ)⁻¹ is
//!   overconfident by a large factor): the AR(1) part is removed exactly and what remains is
//!   picked up by the Bartlett sum. For AR(1) errors with ρ = 0.9 per 0.2 µs sample the
//!   white-noise errors cover the truth within ±2 sd in only ~35–40 % of replicates, these in
//!   ~95 %. [`Uncertainty::inflation`] reports the ratio of the HAC standard errors to the
//!   white-noise ones.
//!
//! * **More parameters.** With trigger offsets or nuisances θ has more entries than (α, γ)
//!   and everything above is the same with `P × P` matrices; the reported pair (the `pair`
//!   entries of [`sandwich_with_priors`], α and γ) has the marginal standard errors and correlation from
//!   the full covariance (the other parameters' uncertainty included). This module knows
//!   nothing of what the parameters are.
//! * **Baselines.** A sensor whose baseline was estimated (the mean of its pre-pulse samples)
//!   contributes those samples too ([`mod@super::influence`]).
//!
//! * **Priors.** A parameter with a Gaussian prior has one more residual row `(θ − μ)/σ`
//!   (below the data rows of the Jacobian; [`sandwich_with_priors`]). It enters the sandwich
//!   as an independent observation of unit variance: `H = J_dᵀJ_d + J_pᵀJ_p` and
//!   `S = S_HAC(data) + J_pᵀJ_p` (the data rows are then in noise units,
//!   [`Target::scale_to_noise`]). A nuisance known to ±σ therefore widens (α̂, γ̂)'s errors by
//!   what the data cannot tell it apart from them.
//!
//! A parameter that ends on a bound keeps its standard error (from the same formula, as if the
//! bound were not there), and the report flags it as one-sided.
//!
//! [`Target::scale_to_noise`]: crate::estimate::objective::Target::scale_to_noise

use crate::estimate::arrow::{ArrowJacobian, Sandwich};
use crate::settings::{require, SettingsError};
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use serde::Serialize;

/// How the residual covariance is estimated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum CovarianceMethod {
    /// Newey–West with Andrews' bandwidth (default).
    #[default]
    Hac,
    /// Independent samples (heteroscedasticity-robust sandwich): right for white noise only.
    White,
}

/// Settings of the uncertainty estimate; see each field for its default.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct UncertaintySettings {
    /// Residual covariance (default [`CovarianceMethod::Hac`]).
    pub method: CovarianceMethod,
    /// Fixed Bartlett bandwidth in samples instead of Andrews' rule (default `None`: the rule).
    pub bandwidth_samples: Option<f64>,
    /// When to report the numerical part of the uncertainty budget: the optimum re-solved (one
    /// Gauss–Newton step from it) at a 10× tighter integrator tolerance, and how far α̂, γ̂ move
    /// (default [`NumericalBudget::Auto`]: in fits with velocity, gain or RC parameters; it costs
    /// one simulation at `final_rtol / 10`, as much as the rest of a plain fit for PTFE).
    pub numerical_budget: NumericalBudget,
    /// Fewest pre-pulse samples the per-sensor noise (sd and lag-1 autocorrelation) is
    /// estimated from (default 50); with fewer, and priors in the fit, from the residuals of a
    /// preliminary fit without priors ([`crate::signal::noise`]).
    pub min_noise_samples: usize,
}

impl Default for UncertaintySettings {
    fn default() -> Self {
        UncertaintySettings {
            method: CovarianceMethod::Hac,
            bandwidth_samples: None,
            numerical_budget: NumericalBudget::Auto,
            min_noise_samples: 50,
        }
    }
}

impl UncertaintySettings {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), SettingsError> {
        let n = self.min_noise_samples;
        require(n >= 10, "min_noise_samples", n, ">= 10")?;
        if let Some(b) = self.bandwidth_samples {
            require(b.is_finite() && b >= 1.0, "bandwidth_samples", b, ">= 1")?;
        }
        Ok(())
    }
}

/// When the numerical part of the uncertainty budget is computed
/// ([`UncertaintySettings::numerical_budget`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum NumericalBudget {
    /// In fits with velocity, gain or RC parameters (the default), where the budget matters
    /// most; plain (α, γ[, t₀]) fits keep their speed.
    #[default]
    Auto,
    /// In every fit.
    Always,
    /// Never (the budget's `numerical` is then null).
    Never,
}

impl NumericalBudget {
    /// Whether a fit with (`true`) or without velocity, gain or RC parameters computes it.
    pub fn applies(self, has_nuisances: bool) -> bool {
        match self {
            NumericalBudget::Auto => has_nuisances,
            NumericalBudget::Always => true,
            NumericalBudget::Never => false,
        }
    }
}

/// The uncertainty of a fit. The 2 × 2 fields are those of the reported pair (α̂, γ̂).
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct Uncertainty {
    /// Covariance of (α̂, γ̂).
    pub covariance: [[f64; 2]; 2],
    /// Standard errors of α̂ and γ̂.
    pub std: [f64; 2],
    /// Correlation of α̂ and γ̂.
    pub correlation: f64,
    /// Standard errors of α̂ and γ̂ under independent samples (the white-noise sandwich).
    pub white_std: [f64; 2],
    /// `std / white_std`: how much the residuals' autocorrelation widens the errors.
    pub inflation: [f64; 2],
    /// Lag-1 autocorrelation of the residuals, pooled over sensors.
    pub rho: f64,
    /// AR(1) coefficient the residuals were prewhitened with (0 for white noise).
    pub prewhitening: f64,
    /// Bartlett bandwidth used on the prewhitened residuals (samples).
    pub bandwidth_samples: f64,
    /// How the residual covariance was estimated.
    pub method: CovarianceMethod,
    /// Covariance of all fitted parameters, in the order of the Jacobian's columns (the fit's
    /// [`ParameterLayout`](crate::estimate::parameters::ParameterLayout)).
    pub full_covariance: Vec<Vec<f64>>,
    /// Standard errors of all fitted parameters, in the same order.
    pub full_std: Vec<f64>,
}

/// One sensor's data residuals `e` and influences `g` (w × n) over its series: `w` the columns
/// of its experiment's block of the Jacobian ([`ArrowJacobian::blocks`]).
pub type Block = (Vec<f64>, DMatrix<f64>);

/// Pooled lag-1 autocorrelation of the residual series.
fn lag1<'a>(series: impl Iterator<Item = &'a [f64]>) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for e in series {
        for k in 1..e.len() {
            num += e[k] * e[k - 1];
        }
        den += e.iter().map(|v| v * v).sum::<f64>();
    }
    if den > 0.0 {
        num / den
    } else {
        0.0
    }
}

/// Andrews' (1991) AR(1) plug-in bandwidth for the Bartlett kernel, n samples.
fn andrews_bandwidth(rho: f64, n: f64) -> f64 {
    let rho = rho.clamp(-0.99, 0.99);
    let a = 4.0 * rho * rho / ((1.0 - rho).powi(2) * (1.0 + rho).powi(2));
    (1.1447 * (a * n).cbrt()).clamp(1.0, (n / 2.0).max(1.0))
}

/// Largest AR(1) coefficient the residuals are prewhitened with (Andrews & Monahan's cap).
pub const MAX_PREWHITEN_RHO: f64 = 0.97;

/// Newey–West sum `Σ_k s_k s_kᵀ + Σ_j w_j Σ_k (s_k s_{k+j}ᵀ + s_{k+j} s_kᵀ)` of one series of
/// P-vectors (`s` is n × P, row-major), Bartlett weights of bandwidth `b`.
fn newey_west(s: &[f64], p: usize, b: f64) -> DMatrix<f64> {
    let n = s.len() / p;
    let mut out = DMatrix::zeros(p, p);
    let mut acc = vec![0.0; p * p];
    for k in 0..n {
        let sk = &s[k * p..(k + 1) * p];
        for a in 0..p {
            for c in 0..p {
                acc[a * p + c] += sk[a] * sk[c];
            }
        }
    }
    for a in 0..p {
        for c in 0..p {
            out[(a, c)] = acc[a * p + c];
        }
    }
    let max_lag = (b.ceil() as usize).min(n.saturating_sub(1));
    for j in 1..=max_lag {
        let w = 1.0 - j as f64 / b;
        if w <= 0.0 {
            break;
        }
        acc.iter_mut().for_each(|v| *v = 0.0);
        for k in 0..n - j {
            let (sk, sj) = (&s[k * p..(k + 1) * p], &s[(k + j) * p..(k + j + 1) * p]);
            for a in 0..p {
                for c in 0..p {
                    acc[a * p + c] += sk[a] * sj[c];
                }
            }
        }
        for a in 0..p {
            for c in 0..p {
                out[(a, c)] += w * (acc[a * p + c] + acc[c * p + a]);
            }
        }
    }
    out
}

/// The white-noise meat `Σ_blocks NW_1(g_k e_k)` of one experiment's `blocks` (`np` columns)
/// and per block the prewhitened residuals `u_k = e_k − φ e_{k−1}` (`u_0 = e_0`) with their
/// recoloured influences `h_k = g_k + φ h_{k+1}` (`np` per sample, flattened), so that
/// `Σ g_k e_k = Σ h_k u_k`.
#[allow(clippy::type_complexity)]
fn prewhiten(
    blocks: &[Block],
    np: usize,
    phi: f64,
) -> (DMatrix<f64>, Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let mut whitened = Vec::with_capacity(blocks.len());
    let mut recoloured = Vec::with_capacity(blocks.len());
    let mut s_white = DMatrix::zeros(np, np);
    for (e, g) in blocks {
        let n = e.len();
        debug_assert_eq!(g.nrows(), np);
        let s: Vec<f64> = (0..n)
            .flat_map(|k| (0..np).map(move |a| g[(a, k)] * e[k]))
            .collect();
        s_white += newey_west(&s, np, 1.0);
        let u: Vec<f64> = (0..n)
            .map(|k| if k == 0 { e[0] } else { e[k] - phi * e[k - 1] })
            .collect();
        let mut hcol = vec![0.0; n * np];
        for k in (0..n).rev() {
            for a in 0..np {
                let next = if k + 1 < n {
                    hcol[(k + 1) * np + a]
                } else {
                    0.0
                };
                hcol[k * np + a] = g[(a, k)] + phi * next;
            }
        }
        whitened.push(u);
        recoloured.push(hcol);
    }
    (s_white, whitened, recoloured)
}

/// One experiment's prewhitened series: its white-noise meat, whitened residuals and
/// recoloured influences ([`prewhiten`]).
type Whitened = (DMatrix<f64>, Vec<Vec<f64>>, Vec<Vec<f64>>);

/// The covariances of a fit in block-arrow parts: the estimate's (HAC or white, as `settings`
/// say) and the white-noise one, with the residuals' lag-1 autocorrelation, the prewhitening
/// coefficient and the bandwidth.
struct Covariances {
    cov: Sandwich,
    white: Sandwich,
    rho: f64,
    phi: f64,
    b: f64,
}

/// The sandwich's parts (see the module docs): experiments' meats in parallel when there are
/// several; the meat in noise units plus the prior rows' `J_pᵀJ_p`.
fn covariances(
    jacobian: &ArrowJacobian,
    blocks: &[Vec<Block>],
    settings: &UncertaintySettings,
) -> Option<Covariances> {
    let part = &jacobian.partition;
    assert_eq!(
        blocks.len(),
        part.members(),
        "one list of blocks per experiment"
    );
    let parallel = part.members() > 1;
    let np = jacobian.ncols();
    let inv = jacobian.normal(parallel).inverse()?;
    let all = || blocks.iter().flatten();
    let rho = lag1(all().map(|(e, _)| e.as_slice()));
    let m: usize = all().map(|(e, _)| e.len()).sum();
    let n_blocks = all().count();
    let mean_n = m as f64 / n_blocks.max(1) as f64;
    let dof = m as f64 / (m as f64 - np as f64).max(1.0);
    // Prewhitening: e_k = φ e_{k−1} + u_k (u_0 = e_0) turns Σ g_k e_k into Σ h_m u_m with
    // h_m = g_m + φ h_{m+1}; the whitened u are nearly independent.
    let phi = match settings.method {
        CovarianceMethod::White => 0.0,
        CovarianceMethod::Hac => rho.clamp(0.0, MAX_PREWHITEN_RHO),
    };
    let white_of = |(e, b): (usize, &Vec<Block>)| prewhiten(b, part.width(e), phi);
    let whitened: Vec<Whitened> = if parallel {
        blocks.par_iter().enumerate().map(white_of).collect()
    } else {
        blocks.iter().enumerate().map(white_of).collect()
    };
    let b = match settings.method {
        CovarianceMethod::White => 1.0,
        CovarianceMethod::Hac => settings
            .bandwidth_samples
            .unwrap_or_else(|| {
                let series = whitened.iter().flat_map(|w| w.1.iter().map(Vec::as_slice));
                andrews_bandwidth(lag1(series), mean_n)
            })
            .max(1.0),
    };
    let hac_of = |(e, (_, us, hs)): (usize, &Whitened)| {
        let w = part.width(e);
        let mut out = DMatrix::zeros(w, w);
        for (u, hcol) in us.iter().zip(hs) {
            let s: Vec<f64> = (0..u.len())
                .flat_map(|k| (0..w).map(move |a| hcol[k * w + a] * u[k]))
                .collect();
            out += newey_west(&s, w, b);
        }
        out
    };
    let s_prior = jacobian.prior_normal();
    let meat = |parts: &mut dyn Iterator<Item = (usize, &DMatrix<f64>)>| {
        let mut s = s_prior.clone();
        for (e, m) in parts {
            s.add_block(e, &(m * dof));
        }
        s
    };
    let white = inv.sandwich(&meat(&mut whitened.iter().map(|w| &w.0).enumerate()));
    let cov = match settings.method {
        CovarianceMethod::White => white.clone(),
        CovarianceMethod::Hac => {
            let hac: Vec<DMatrix<f64>> = if parallel {
                whitened.par_iter().enumerate().map(hac_of).collect()
            } else {
                whitened.iter().enumerate().map(hac_of).collect()
            };
            inv.sandwich(&meat(&mut hac.iter().enumerate()))
        }
    };
    Some(Covariances {
        cov,
        white,
        rho,
        phi,
        b,
    })
}

/// The standard errors of the columns `pair` from the covariances `c`, and the white-noise
/// ones; `None` unless every column's standard error and the pair's white ones are finite and
/// positive.
fn pair_std(c: &Covariances, pair: [usize; 2]) -> Option<(DVector<f64>, [f64; 2], [f64; 2])> {
    let full_var = c.cov.diagonal();
    let full_std = full_var.map(f64::sqrt);
    let [a, g] = pair;
    let std = [full_std[a], full_std[g]];
    let white_std = [
        c.white.shared_entry(a, a).sqrt(),
        c.white.shared_entry(g, g).sqrt(),
    ];
    let ok = full_std
        .iter()
        .chain(&white_std)
        .all(|v| v.is_finite() && *v > 0.0);
    ok.then_some((full_std, std, white_std))
}

/// `H⁻¹ S H⁻¹` for `H = JᵀJ` (see the module docs), with the 2 × 2 fields for the columns
/// `pair` (α and γ; shared columns). `blocks[e]` are experiment e's sensors; the Jacobian's prior
/// rows (`(θ − μ)/σ`, [`ArrowJacobian::priors`]) enter as independent observations of unit
/// variance. `None` when H is singular or the result is not finite.
pub fn sandwich_with_priors(
    jacobian: &ArrowJacobian,
    blocks: &[Vec<Block>],
    settings: &UncertaintySettings,
    pair: [usize; 2],
) -> Option<Uncertainty> {
    let c = covariances(jacobian, blocks, settings)?;
    let (full_std, std, white_std) = pair_std(&c, pair)?;
    let [a, g] = pair;
    let cov = c.cov.to_dense();
    let np = cov.nrows();
    Some(Uncertainty {
        covariance: [[cov[(a, a)], cov[(a, g)]], [cov[(g, a)], cov[(g, g)]]],
        std,
        correlation: cov[(a, g)] / (std[0] * std[1]),
        white_std,
        inflation: [std[0] / white_std[0], std[1] / white_std[1]],
        rho: c.rho,
        prewhitening: c.phi,
        bandwidth_samples: c.b,
        method: settings.method,
        full_covariance: (0..np)
            .map(|i| (0..np).map(|j| cov[(i, j)]).collect())
            .collect(),
        full_std: full_std.iter().copied().collect(),
    })
}

/// The standard errors of the pair over the parameter columns `cols` only (the others held at
/// their estimates): the Jacobian's columns and the influences' rows `cols`, `pair` given as
/// positions in `cols` (shared columns). `None` as [`sandwich_with_priors`].
pub fn sandwich_subset(
    jacobian: &ArrowJacobian,
    blocks: &[Vec<Block>],
    settings: &UncertaintySettings,
    cols: &[usize],
    pair: [usize; 2],
) -> Option<[f64; 2]> {
    let (j, keep) = jacobian.select_columns(cols);
    let b: Vec<Vec<Block>> = blocks
        .iter()
        .zip(&keep)
        .map(|(bs, k)| {
            bs.iter()
                .map(|(e, g)| (e.clone(), g.select_rows(k)))
                .collect()
        })
        .collect();
    let c = covariances(&j, &b, settings)?;
    pair_std(&c, pair).map(|(_, std, _)| std)
}

//! Standard errors of (α̂, γ̂): a sandwich estimator with a Newey–West (HAC) covariance of the
//! recording's errors.
//!
//! # Method
//! Linearise the fit around θ̂: a perturbation δy of the recorded samples moves the
//! Gauss–Newton solution by `δθ = −H⁻¹ Σ_k g_k δy_k`, with `H = JᵀJ` and `g_k = Jᵀ ∂r/∂y_k`
//! ([`crate::objective::Target::influence`]; it includes the recorded peak's dependence on
//! the samples near the top). So
//!
//! ```text
//! Cov(θ̂) = H⁻¹ S H⁻¹,   S = Var(Σ_k g_k ε_k),   ε = the recording's errors (noise and model error)
//! ```
//!
//! estimated with the data residuals `e_k = F^exp(t_k) − F(t_k; θ̂)` of each sensor's window
//! (sensors, and experiments, independent of each other):
//!
//! ```text
//! S = c Σ_sensors [ Σ_k s_k s_kᵀ + Σ_{j ≥ 1} w_j Σ_k (s_k s_{k+j}ᵀ + s_{k+j} s_kᵀ) ],  s_k = g_k e_k
//! ```
//!
//! with Bartlett weights `w_j = max(0, 1 − j/b)` (Newey & West 1987) and the bandwidth `b`
//! from Andrews' (1991) AR(1) plug-in rule, `b = 1.1447 (a n)^{1/3}`,
//! `a = 4ρ²/((1−ρ)²(1+ρ)²)`, ρ the lag-1 autocorrelation of the residuals pooled over the
//! sensors (clamped to ±0.99), n the mean window length in samples; `c = M/(M−2)` for the two
//! fitted parameters (M recorded samples).
//!
//! * **White noise.** ρ ≈ 0, so b ≈ 1–2 samples and `S ≈ σ² Σ g gᵀ`: the classical
//!   (heteroscedasticity-robust) result, valid for any objective weights.
//! * **Correlated errors** (model error on densely sampled traces; a naive s²(JᵀJ)⁻¹ is then
//!   overconfident by a large factor): ρ → 1 widens b to tens of µs and S picks up the
//!   cross-products between neighbouring samples. [`Uncertainty::inflation`] reports the ratio
//!   of the HAC standard errors to the white-noise ones.
//!
//! A parameter that ends on a bound keeps its standard error (from the same formula, as if the
//! bound were not there), and the report flags it as one-sided.

use nalgebra::{DMatrix, Matrix2};
use serde::Serialize;

/// How the residual covariance is estimated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum CovarianceMethod {
    /// Newey–West with Andrews' bandwidth (default).
    #[default]
    Hac,
    /// Independent samples (heteroscedasticity-robust sandwich): right for white noise only.
    White,
}

/// Settings of the uncertainty estimate; see each field for its default.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct UncertaintySettings {
    /// Residual covariance (default [`CovarianceMethod::Hac`]).
    pub method: CovarianceMethod,
    /// Fixed Bartlett bandwidth in samples instead of Andrews' rule (default `None`: the rule).
    pub bandwidth_samples: Option<f64>,
}

/// The uncertainty of a fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Uncertainty {
    /// Covariance of (α̂, γ̂).
    pub covariance: [[f64; 2]; 2],
    /// Standard errors of α̂ and γ̂.
    pub std: [f64; 2],
    pub correlation: f64,
    /// Standard errors under independent samples (the white-noise sandwich).
    pub white_std: [f64; 2],
    /// `std / white_std`: how much the residuals' autocorrelation widens the errors.
    pub inflation: [f64; 2],
    /// Lag-1 autocorrelation of the residuals, pooled over sensors.
    pub rho: f64,
    /// Bartlett bandwidth used (samples).
    pub bandwidth_samples: f64,
    pub method: CovarianceMethod,
}

/// One sensor's data residuals `e` and influences `g` (2 × n) over its window.
pub type Block = (Vec<f64>, DMatrix<f64>);

fn andrews_bandwidth(blocks: &[Block]) -> (f64, f64) {
    let (mut num, mut den, mut n) = (0.0, 0.0, 0usize);
    for (e, _) in blocks {
        for k in 1..e.len() {
            num += e[k] * e[k - 1];
        }
        den += e.iter().map(|v| v * v).sum::<f64>();
        n += e.len();
    }
    let rho = if den > 0.0 {
        (num / den).clamp(-0.99, 0.99)
    } else {
        0.0
    };
    let mean_n = n as f64 / blocks.len().max(1) as f64;
    let a = 4.0 * rho * rho / ((1.0 - rho).powi(2) * (1.0 + rho).powi(2));
    let b = 1.1447 * (a * mean_n).cbrt();
    (rho, b.clamp(1.0, (mean_n / 2.0).max(1.0)))
}

/// `H⁻¹ S H⁻¹` for `H = JᵀJ` (see the module docs). `None` when H is singular or the result
/// is not finite.
pub fn sandwich(
    jacobian: &DMatrix<f64>,
    blocks: &[Block],
    settings: &UncertaintySettings,
) -> Option<Uncertainty> {
    let jtj = jacobian.tr_mul(jacobian);
    let h = Matrix2::new(jtj[(0, 0)], jtj[(0, 1)], jtj[(1, 0)], jtj[(1, 1)]);
    let hinv = h.try_inverse()?;
    let (rho, auto_b) = andrews_bandwidth(blocks);
    let b = match settings.method {
        CovarianceMethod::White => 1.0,
        CovarianceMethod::Hac => settings.bandwidth_samples.unwrap_or(auto_b).max(1.0),
    };
    let m: usize = blocks.iter().map(|(e, _)| e.len()).sum();
    let dof = m as f64 / (m as f64 - 2.0).max(1.0);
    let mut s_white = Matrix2::zeros();
    let mut s_hac = Matrix2::zeros();
    for (e, g) in blocks {
        let n = e.len();
        let s: Vec<[f64; 2]> = (0..n)
            .map(|k| [g[(0, k)] * e[k], g[(1, k)] * e[k]])
            .collect();
        let mut lag0 = Matrix2::zeros();
        for sk in &s {
            lag0 += Matrix2::new(sk[0] * sk[0], sk[0] * sk[1], sk[1] * sk[0], sk[1] * sk[1]);
        }
        s_white += lag0;
        s_hac += lag0;
        let max_lag = (b.ceil() as usize).min(n.saturating_sub(1));
        for j in 1..=max_lag {
            let w = 1.0 - j as f64 / b;
            if w <= 0.0 {
                break;
            }
            let mut c = Matrix2::zeros();
            for k in 0..n - j {
                let (a, d) = (s[k], s[k + j]);
                c += Matrix2::new(a[0] * d[0], a[0] * d[1], a[1] * d[0], a[1] * d[1]);
            }
            s_hac += (c + c.transpose()) * w;
        }
    }
    let cov_w = hinv * s_white * hinv * dof;
    let cov = match settings.method {
        CovarianceMethod::White => cov_w,
        CovarianceMethod::Hac => hinv * s_hac * hinv * dof,
    };
    let std = [cov[(0, 0)].sqrt(), cov[(1, 1)].sqrt()];
    let white_std = [cov_w[(0, 0)].sqrt(), cov_w[(1, 1)].sqrt()];
    if !(std
        .iter()
        .chain(&white_std)
        .all(|v| v.is_finite() && *v > 0.0))
    {
        return None;
    }
    Some(Uncertainty {
        covariance: [[cov[(0, 0)], cov[(0, 1)]], [cov[(1, 0)], cov[(1, 1)]]],
        std,
        correlation: cov[(0, 1)] / (std[0] * std[1]),
        white_std,
        inflation: [std[0] / white_std[0], std[1] / white_std[1]],
        rho,
        bandwidth_samples: b,
        method: settings.method,
    })
}

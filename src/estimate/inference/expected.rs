//! The covariance a fit would report before there is a recording (`docs/model.md` §14,
//! "Planning an experiment"): the sandwich `H⁻¹ S H⁻¹` of [`super::uncertainty`] with the meat
//! computed from a noise model instead of from residuals.
//!
//! At the assumed parameters the residuals of a noise-free recording are zero, so `H = JᵀJ` is
//! the fit's. The recording's errors ε move `Jᵀr` by `Σ_k g_k ε_k` ([`mod@super::influence`]), so
//! for AR(1) noise of marginal sd σ and lag-1 correlation ρ per sensor (independent sensors)
//!
//! ```text
//! S = Σ_sensors σ² Σ_k Σ_l ρ^|k−l| g_k g_lᵀ = σ² Σ_k (g_k a_kᵀ + a_k g_kᵀ − g_k g_kᵀ),
//! a_k = ρ a_{k−1} + g_k
//! ```
//!
//! (one pass over the samples), plus `J_pᵀJ_p` for the prior rows, as the fit adds them. This is
//! what the fit's HAC estimate of S estimates; the fit's `M/(M−P)` factor undoes the residuals'
//! loss of P degrees of freedom, so the prediction has neither.

use crate::estimate::arrow::{ArrowJacobian, Sandwich};
use nalgebra::{DMatrix, DVector};

/// AR(1) noise of one sensor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorNoise {
    /// σ, the marginal sd (N).
    pub sd_n: f64,
    /// ρ, the lag-1 correlation of successive samples (0: white noise), in (−1, 1).
    pub rho: f64,
}

/// `σ² Σ_k Σ_l ρ^|k−l| g_k g_lᵀ` of one sensor's influences `g` (w × n, a column per sample).
pub fn ar1_meat(g: &DMatrix<f64>, noise: SensorNoise) -> DMatrix<f64> {
    let (w, n) = g.shape();
    let mut a = DVector::zeros(w);
    let mut cross = DMatrix::zeros(w, w);
    let mut diag = DMatrix::zeros(w, w);
    for k in 0..n {
        let gk = g.column(k);
        a *= noise.rho;
        a += gk;
        cross.ger(1.0, &gk, &a, 1.0);
        diag.ger(1.0, &gk, &gk, 1.0);
    }
    (&cross + cross.transpose() - diag) * (noise.sd_n * noise.sd_n)
}

/// The covariance a fit would report (see the module docs): `influences[e]` are member e's
/// sensors' influences over its block of `jacobian`, `noise[e]` their noise. `None` when `JᵀJ`
/// is singular.
pub fn expected_sandwich(
    jacobian: &ArrowJacobian,
    influences: &[Vec<DMatrix<f64>>],
    noise: &[Vec<SensorNoise>],
) -> Option<Sandwich> {
    let part = &jacobian.partition;
    let inv = jacobian.normal(part.members() > 1).inverse()?;
    let mut meat = jacobian.prior_normal();
    for (e, (gs, ns)) in influences.iter().zip(noise).enumerate() {
        for (g, n) in gs.iter().zip(ns) {
            meat.add_block(e, &ar1_meat(g, *n));
        }
    }
    Some(inv.sandwich(&meat))
}

/// [`expected_sandwich`] of the columns `cols` only (the others held at their values).
pub fn expected_subset(
    jacobian: &ArrowJacobian,
    influences: &[Vec<DMatrix<f64>>],
    noise: &[Vec<SensorNoise>],
    cols: &[usize],
) -> Option<Sandwich> {
    let (j, keep) = jacobian.select_columns(cols);
    let g: Vec<Vec<DMatrix<f64>>> = influences
        .iter()
        .zip(&keep)
        .map(|(gs, k)| gs.iter().map(|g| g.select_rows(k)).collect())
        .collect();
    expected_sandwich(&j, &g, noise)
}

/// The meat's white-noise part alone for a sanity check: `σ² Σ_k g_k g_kᵀ` of one sensor.
#[cfg(test)]
fn white_meat(g: &DMatrix<f64>, sd: f64) -> DMatrix<f64> {
    g * g.transpose() * (sd * sd)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ar1_meat_is_the_double_sum() {
        let g = DMatrix::from_fn(3, 40, |i, k| ((i * 7 + k * 3) % 11) as f64 - 5.0);
        let noise = SensorNoise {
            sd_n: 0.3,
            rho: 0.8,
        };
        let mut direct = DMatrix::zeros(3, 3);
        for k in 0..40 {
            for l in 0..40 {
                let w = noise.rho.powi((k as i32 - l as i32).abs());
                direct += g.column(k) * g.column(l).transpose() * w;
            }
        }
        direct *= noise.sd_n * noise.sd_n;
        let m = ar1_meat(&g, noise);
        assert!(
            (&m - &direct).amax() <= 1e-12 * direct.amax(),
            "{m} vs {direct}"
        );
        let white = ar1_meat(
            &g,
            SensorNoise {
                sd_n: 0.3,
                rho: 0.0,
            },
        );
        assert!((&white - white_meat(&g, 0.3)).amax() <= 1e-12 * white.amax());
    }
}

//! How each recorded sample moves the fit: the influence functions the sandwich covariance of
//! [`super::uncertainty`] needs (`docs/model.md` §7, "Uncertainty"), computed from the
//! objective's residual layout. This module
//! depends on the objective and feeds the uncertainty code; neither of those depends on it.
//!
//! For a Jacobian `J` of the residuals (one column per fitted parameter), a perturbation `δy`
//! of the recording moves the Gauss–Newton solution by `δθ = −(JᵀJ)⁻¹ Σ_k g_k δy_k` with
//! `g_k = Jᵀ ∂r/∂y_k`. The recorded samples enter the residuals directly (the shape rows), through
//! the recorded peak `F̂_m(n)` (a linear function of the samples near the top, [`PeakFit`]'s
//! weights) and through the mean peak `F̄_m`; a sensor whose baseline was estimated (the mean of
//! its first `n_b` samples, subtracted from all) adds those samples, each by `−(1/n_b) Σ_k g_k`.
//!
//! [`PeakFit`]: crate::signal::pulse::PeakFit

use super::uncertainty::Block;
use crate::chain::simulate::Simulation;
use crate::estimate::objective::{BaselineStatus, Evaluation, Target};
use nalgebra::DMatrix;

/// Per sensor of `target`: the data residuals `e_k = F^exp(t_k) − F(t_k; θ)` (N) over its
/// series and the influences `g_k` (P × n for the P columns of `jac`, rows as
/// [`Evaluation::residuals`]); the model is the reading `g_n HP_τ(F)` of
/// [`Evaluation::readings`]. The series is the window, or, when the sensor's baseline was
/// estimated, the recording from its first sample (`e` = the corrected samples before the
/// window, where the model is zero), so that the HAC sum sees one contiguous series.
pub fn influence(
    target: &Target,
    _sim: &Simulation,
    ev: &Evaluation,
    jac: &DMatrix<f64>,
) -> Vec<Block> {
    let np = jac.ncols();
    let ns = target.sensors.len() as f64;
    let fbar = target.mean_peak;
    let layout = &target.residuals.sensors;
    // ∂r_D(n')/∂F̂(n) = c_D [−δ_{nn'} / F̄ − (F_m(n') − F̂(n')) / (F̄² N_s)]
    // Σ_{n'} J_D(n')ᵀ (second term) is common to all n.
    let mut common = vec![0.0; np];
    for ((s, rows), (sim_peak, _)) in target.sensors.iter().zip(layout).zip(&ev.sim_peaks) {
        let diff = sim_peak.value - s.peak.value;
        for (a, c) in common.iter_mut().enumerate() {
            *c -= jac[(rows.peak, a)] * rows.peak_weight * diff / (fbar * fbar * ns);
        }
    }
    let mut out = Vec::with_capacity(target.sensors.len());
    for ((s, rows), f) in target.sensors.iter().zip(layout).zip(&ev.readings) {
        let fe = s.peak.value;
        let len = s.times_us.len();
        let off = s.pre_force.len();
        let mut g = DMatrix::zeros(np, off + len);
        // Through F̂(n): shape residuals r = c (u_num − y/F̂) → ∂r/∂F̂ = c y / F̂².
        let mut via_peak = common.clone();
        for (a, v) in via_peak.iter_mut().enumerate() {
            *v -= jac[(rows.peak, a)] * rows.peak_weight / fbar;
        }
        for (k, (i, c)) in rows.shapes.clone().zip(&rows.shape_weights).enumerate() {
            for (a, v) in via_peak.iter_mut().enumerate() {
                let jk = jac[(i, a)];
                *v += jk * c * s.force[k] / (fe * fe);
                g[(a, off + k)] = -jk * c / fe;
            }
        }
        for (j, wt) in s.peak.weights.iter().enumerate() {
            for (a, v) in via_peak.iter().enumerate() {
                g[(a, off + s.peak.first + j)] += wt * v;
            }
        }
        let mut e: Vec<f64> = s.pre_force.clone();
        e.extend((0..len).map(|k| s.force[k] - f[k]));
        if s.baseline.status == BaselineStatus::Estimated && off > 0 {
            // The baseline is the mean of the first n_b samples (n_b ≤ off + len).
            let nb = s.baseline.samples.min(off + len);
            let total: Vec<f64> = (0..np)
                .map(|a| (off..off + len).map(|k| g[(a, k)]).sum::<f64>())
                .collect();
            for k in 0..nb {
                for (a, t) in total.iter().enumerate() {
                    g[(a, k)] -= t / nb as f64;
                }
            }
        }
        out.push((e, g));
    }
    out
}

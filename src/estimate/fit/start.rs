//! The deterministic initial guess, and the fallback starts (`docs/model.md` §7, "Optimiser").
//!
//! The objective has a long curved valley (the paper's D valley: many (α, γ) give the same
//! peak decay; Fig. 2a) crossed by the shape term's valley. Gauss–Newton converges from any
//! point near the D valley, whichever part of it (the shape term pulls it along), so the start
//! only has to find the valley: at `α₀ = 1.75` (the paper's common exponent) the objective is
//! scanned with forward-only simulations over γ = −0.25·2^k, k = 0…7 (−0.25 … −32, those
//! inside the bounds; or 8 points spread over the γ bounds if fewer than 3 are inside), and the
//! start is the vertex of a parabola in log|γ| through the best point and its neighbours.
//! Eight forward simulations: about a third of a fit's cost.
//!
//! With trigger offsets (`fit_trigger`) each scan point is simulated at t₀ = 0 and its cost is
//! the minimum over t₀ of the linearised objective: per experiment `δ = −cᵀr / cᵀc` (c the
//! residuals' t₀ column, [`crate::estimate::objective::Target::evaluate_with`]; clipped to the trigger
//! bounds) — one Gauss–Newton step in t₀ alone, at no extra simulation. The best scan point's δ
//! is the start of the trigger offsets; with a given start (α, γ), [`trigger_estimate`] does
//! the same there (one forward simulation per experiment).
//!
//! Should the fit from there end on a bound, not converge, or leave residuals far above the
//! recording's noise floor ([`crate::estimate::objective::Target::noise_floor`]), [`fallback_starts`]
//! gives two more starts along the valley (α = 1.2 and α = 2.5 at the scan's γ) and the next
//! best scan point; the fit with the lowest objective wins.

use super::outcome::FitError;
use super::problem::FitProblem;
use super::settings::FitSettings;
use crate::chain::law::{LawParam, Params, ScanGrid};
use crate::estimate::objective::Evaluation;
use crate::estimate::parameters::{describe, Bounds, ParameterLayout};
use crate::signal::stats::parabola_vertex;

/// The exponent the scan holds fixed (clipped to the bounds): α's typical value.
pub const SCAN_ALPHA: f64 = LawParam::Alpha.spec().typical;

/// What the scan found.
#[derive(Debug, Clone, PartialEq)]
pub struct StartScan {
    /// The start.
    pub start: Params,
    /// Scanned points and their objective (failed simulations left out), best first.
    pub ranked: Vec<(Params, f64)>,
    /// Start of the trigger offsets, one per experiment (empty without `fit_trigger`).
    pub trigger_us: Vec<f64>,
}

/// The objective of forward evaluations at t₀ = 0, minimised over each experiment's t₀ to first
/// order (clipped to `bounds`), and those t₀ (see the module docs); without trigger columns the
/// plain objective.
pub fn profile_trigger(evals: &[Evaluation], bounds: (f64, f64)) -> (f64, Vec<f64>) {
    let mut cost = 0.0;
    let mut t0 = Vec::new();
    for ev in evals {
        let rr = ev.residuals.norm_squared();
        match &ev.trigger_column {
            Some(c) => {
                let (cr, cc) = (c.dot(&ev.residuals), c.norm_squared());
                let d = if cc > 0.0 {
                    (-cr / cc).clamp(bounds.0, bounds.1)
                } else {
                    0.0f64.clamp(bounds.0, bounds.1)
                };
                cost += 0.5 * rr + d * cr + 0.5 * d * d * cc;
                t0.push(d);
            }
            None => cost += 0.5 * rr,
        }
    }
    (cost, t0)
}

/// The trigger offsets' start at a given (α, γ): one t₀-only Gauss–Newton step from 0.
pub fn trigger_estimate(
    problem: &FitProblem,
    p: Params,
    settings: &FitSettings,
) -> Result<Vec<f64>, FitError> {
    let x = problem.layout().vector(p, &[]);
    let evals = problem
        .forward(&x, settings.solver.rtol)
        .map_err(|e| FitError::Start(e.to_string()))?;
    Ok(profile_trigger(&evals, settings.parameters.trigger_bounds_us).1)
}

/// The values the scan tries for `param` within `(lo, hi)`: its table's grid
/// ([`ScanGrid`]): `first · 2^k`, k = 0…7, those inside the bounds (γ: −0.25 … −32; τ: 0.02 …
/// 2.56 µs) when at least three are, else evenly over bounds of the other sign, else eight
/// points spread over them ([`ScanGrid::Spread`], α's grid).
pub fn scan_values(param: LawParam, (lo, hi): (f64, f64)) -> Vec<f64> {
    if let ScanGrid::Doubling { first } = param.spec().scan {
        let inside: Vec<f64> = (0..8)
            .map(|k| first * 2f64.powi(k))
            .filter(|v| *v >= lo && *v <= hi)
            .collect();
        if inside.len() >= 3 {
            return inside;
        }
        if (first < 0.0 && lo > 0.0) || (first > 0.0 && hi < 0.0) {
            // Bounds of the other sign (γ > 0 feeds energy in): evenly.
            return (0..8).map(|k| lo + (hi - lo) * k as f64 / 7.0).collect();
        }
    }
    spread(lo, hi)
}

/// Eight points over [lo, hi]: geometric when both have one sign, else even.
fn spread(lo: f64, hi: f64) -> Vec<f64> {
    if hi < 0.0 || lo > 0.0 {
        let s = hi.signum();
        let (a, b) = ((s * hi).ln(), (s * lo).ln());
        (0..8)
            .map(|k| s * (a + (b - a) * k as f64 / 7.0).exp())
            .collect()
    } else {
        (0..8).map(|k| lo + (hi - lo) * k as f64 / 7.0).collect()
    }
}

/// What the start scan varies: the law's scale (γ; τ for Kuwabara–Kono), or α when γ is held;
/// `None` when every law parameter is held.
fn scanned(layout: &ParameterLayout) -> Option<LawParam> {
    let last = layout.fitted_law().last();
    last.map(|(q, _)| layout.law().params()[q])
}

/// The law's parameters at scan value `v`: the scanned one at `v`, the other fitted ones at
/// their typical values ([`crate::chain::law::LawParamSpec::typical`]: α = 1.75, the paper's common exponent)
/// clipped to their bounds, the held ones at their values.
fn scan_point(layout: &ParameterLayout, bounds: &Bounds, param: LawParam, v: f64) -> Params {
    let mut p = layout.base();
    for (q, _) in layout.fitted_law() {
        let other = layout.law().params()[q];
        let (lo, hi) = bounds.of(other);
        p = p.with(other, other.spec().typical.clamp(lo, hi));
    }
    p.with(param, v)
}

/// Scans the objective (see the module docs) and returns the start.
pub fn scan(problem: &FitProblem, settings: &FitSettings) -> Result<StartScan, FitError> {
    let bounds = &settings.parameters.bounds;
    let layout = problem.layout();
    let Some(param) = scanned(layout) else {
        // Every law parameter held: nothing to scan, the start is the held values.
        let trigger_us = if settings.parameters.fit_trigger {
            trigger_estimate(problem, layout.base(), settings)?
        } else {
            Vec::new()
        };
        return Ok(StartScan {
            start: layout.base(),
            ranked: Vec::new(),
            trigger_us,
        });
    };
    let values = scan_values(param, bounds.of(param));
    let at = |v: f64| scan_point(layout, bounds, param, v);
    let evals: Vec<Option<(f64, Vec<f64>)>> = values
        .iter()
        .map(|&v| {
            let x = layout.vector(at(v), &[]);
            problem
                .forward(&x, settings.solver.rtol)
                .ok()
                .map(|ev| profile_trigger(&ev, settings.parameters.trigger_bounds_us))
        })
        .collect();
    let costs: Vec<Option<f64>> = evals.iter().map(|e| e.as_ref().map(|e| e.0)).collect();
    let best = (0..values.len())
        .filter(|&i| costs[i].is_some())
        .min_by(|&i, &j| costs[i].unwrap().total_cmp(&costs[j].unwrap()))
        .ok_or_else(|| {
            FitError::Start(format!(
                "every simulation of the start scan failed ({}, {param:?} over {values:?})",
                describe(&at(values[0]))
            ))
        })?;
    let mut value = values[best];
    // The vertex of a parabola in log|v| when the scan is one-signed and geometric.
    let sign = param.spec().sign;
    let log_scan = param.spec().log_scan && values.iter().all(|v| v * sign > 0.0);
    if best > 0 && best + 1 < values.len() && log_scan {
        if let (Some(c0), Some(c1), Some(c2)) = (costs[best - 1], costs[best], costs[best + 1]) {
            let u = |g: f64| (sign * g).ln();
            let us = [u(values[best - 1]), u(values[best]), u(values[best + 1])];
            if let Some((uv, _)) = parabola_vertex(us, [c0, c1, c2]) {
                value = sign * uv.exp();
            }
        }
    }
    let mut ranked: Vec<(Params, f64)> = values
        .iter()
        .zip(&costs)
        .filter_map(|(&v, c)| c.map(|c| (at(v), c)))
        .collect();
    ranked.sort_by(|a, b| a.1.total_cmp(&b.1));
    Ok(StartScan {
        start: bounds.clip(at(value)),
        ranked,
        trigger_us: evals[best]
            .as_ref()
            .map(|e| e.1.clone())
            .unwrap_or_default(),
    })
}

/// Further starts for a fit that went wrong (see the module docs): along the valley in α
/// when α is fitted (`alpha_fitted`), and the next best scan point.
pub fn fallback_starts(scan: &StartScan, bounds: &Bounds, alpha_fitted: bool) -> Vec<Params> {
    let mut out = Vec::new();
    if alpha_fitted {
        for a in [1.2, 2.5] {
            out.push(bounds.clip(scan.start.with(LawParam::Alpha, a)));
        }
    }
    if let Some((p, _)) = scan.ranked.get(1) {
        out.push(*p);
    }
    out.dedup();
    out
}

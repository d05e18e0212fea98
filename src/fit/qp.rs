//! The bound-constrained Gauss–Newton step as a small QP, solved with Clarabel:
//!
//! ```text
//! minimise ½ ‖J p + r‖² = ½ pᵀ (JᵀJ) p + (Jᵀr)ᵀ p + const   subject to   lb ≤ θ + p ≤ ub
//! ```
//!
//! The variables are Jacobi-scaled (`p = D z`, `D = diag(JᵀJ)^{-1/2}`) so that the QP is well
//! conditioned whatever the units of α and γ. Clarabel's interior-point solution lies ~1e-9
//! inside an active bound; it is clipped to the box. Should Clarabel not return a solution, the
//! two-variable QP is solved exactly by enumerating its active sets.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
};
use nalgebra::{Matrix2, Vector2};

/// Which QP solver produced a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QpSource {
    Clarabel,
    ActiveSet,
}

/// Minimises `½ pᵀ h p + gᵀ p` over `lo ≤ p ≤ hi` (`lo ≤ 0 ≤ hi`).
pub fn box_qp(
    h: &Matrix2<f64>,
    g: &Vector2<f64>,
    lo: [f64; 2],
    hi: [f64; 2],
) -> (Vector2<f64>, QpSource) {
    let d = Vector2::new(scale(h[(0, 0)]), scale(h[(1, 1)]));
    let hs = Matrix2::new(
        h[(0, 0)] * d[0] * d[0],
        h[(0, 1)] * d[0] * d[1],
        h[(1, 0)] * d[1] * d[0],
        h[(1, 1)] * d[1] * d[1],
    );
    // A tiny ridge keeps the QP strictly convex when JᵀJ is (nearly) singular.
    let ridge = 1e-12 * (hs[(0, 0)] + hs[(1, 1)]).max(1e-300);
    let hs = hs + Matrix2::identity() * ridge;
    let gs = Vector2::new(g[0] * d[0], g[1] * d[1]);
    let los = [lo[0] / d[0], lo[1] / d[1]];
    let his = [hi[0] / d[0], hi[1] / d[1]];
    let (z, source) = clarabel_qp(&hs, &gs, los, his)
        .map(|z| (z, QpSource::Clarabel))
        .unwrap_or_else(|| (active_set_qp(&hs, &gs, los, his), QpSource::ActiveSet));
    let p = Vector2::new(
        (z[0] * d[0]).clamp(lo[0], hi[0]),
        (z[1] * d[1]).clamp(lo[1], hi[1]),
    );
    (p, source)
}

fn scale(hii: f64) -> f64 {
    if hii.is_finite() && hii > 0.0 {
        1.0 / hii.sqrt()
    } else {
        1.0
    }
}

fn clarabel_qp(
    h: &Matrix2<f64>,
    g: &Vector2<f64>,
    lo: [f64; 2],
    hi: [f64; 2],
) -> Option<Vector2<f64>> {
    if !(h.iter().all(|v| v.is_finite()) && g.iter().all(|v| v.is_finite())) {
        return None;
    }
    // Upper triangle of P, column-compressed: (0,0), (0,1), (1,1).
    let p = CscMatrix::new(
        2,
        2,
        vec![0, 1, 3],
        vec![0, 0, 1],
        vec![h[(0, 0)], h[(0, 1)], h[(1, 1)]],
    );
    let q = [g[0], g[1]];
    // A p + s = b, s ≥ 0:  p_i ≤ hi_i  and  −p_i ≤ −lo_i.
    let a = CscMatrix::new(
        4,
        2,
        vec![0, 2, 4],
        vec![0, 2, 1, 3],
        vec![1.0, -1.0, 1.0, -1.0],
    );
    let b = [hi[0], -lo[0], hi[1], -lo[1]];
    let cones = [NonnegativeConeT(4)];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .max_iter(100)
        .build()
        .ok()?;
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).ok()?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {
            let x = &solver.solution.x;
            (x[0].is_finite() && x[1].is_finite()).then(|| Vector2::new(x[0], x[1]))
        }
        _ => None,
    }
}

/// Exact solution of the 2-variable box QP: the best of the unconstrained minimiser (if
/// feasible), the minimisers along each of the four edges and the four corners.
pub fn active_set_qp(
    h: &Matrix2<f64>,
    g: &Vector2<f64>,
    lo: [f64; 2],
    hi: [f64; 2],
) -> Vector2<f64> {
    let f = |p: &Vector2<f64>| 0.5 * p.dot(&(h * p)) + g.dot(p);
    let inside = |p: &Vector2<f64>| (0..2).all(|i| p[i] >= lo[i] - 1e-15 && p[i] <= hi[i] + 1e-15);
    let mut cands = vec![Vector2::zeros()];
    if let Some(inv) = h.try_inverse() {
        let p = -(inv * g);
        if inside(&p) {
            cands.push(p);
        }
    }
    for i in 0..2 {
        let j = 1 - i;
        for &fix in &[lo[i], hi[i]] {
            // p_i = fix; minimise over p_j: h_jj p_j + h_ji fix + g_j = 0.
            let pj = if h[(j, j)] > 0.0 {
                (-(h[(j, i)] * fix + g[j]) / h[(j, j)]).clamp(lo[j], hi[j])
            } else {
                0.0
            };
            let mut p = Vector2::zeros();
            p[i] = fix;
            p[j] = pj;
            cands.push(p);
        }
    }
    for &a in &[lo[0], hi[0]] {
        for &b in &[lo[1], hi[1]] {
            cands.push(Vector2::new(a, b));
        }
    }
    cands
        .into_iter()
        .filter(|p| p.iter().all(|v| v.is_finite()))
        .min_by(|a, b| f(a).total_cmp(&f(b)))
        .unwrap_or_else(Vector2::zeros)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clarabel_matches_active_set() {
        let h = Matrix2::new(4.0, 1.9, 1.9, 1.0);
        let g = Vector2::new(-3.0, 2.0);
        for (lo, hi) in [
            ([-10.0, -10.0], [10.0, 10.0]),
            ([-0.1, -10.0], [0.2, 10.0]),
            ([-1.0, -0.5], [0.0, 0.0]),
        ] {
            let (p, src) = box_qp(&h, &g, lo, hi);
            assert_eq!(src, QpSource::Clarabel);
            let q = active_set_qp(&h, &g, lo, hi);
            assert!((p - q).norm() < 1e-6, "{p} vs {q}");
        }
    }
}

//! The bound-constrained Gauss–Newton step (`docs/model.md` §7, "Optimiser") as a small QP,
//! solved with Clarabel:
//!
//! ```text
//! minimise ½ ‖J p + r‖² = ½ pᵀ (JᵀJ) p + (Jᵀr)ᵀ p + const   subject to   lb ≤ θ + p ≤ ub
//! ```
//!
//! for any number of parameters (the law's, the trigger offsets and the nuisances). The
//! variables are Jacobi-scaled (`p = D z`, `D = diag(JᵀJ)^{-1/2}`) so that the QP is well
//! conditioned whatever the parameters' units (α, γ, µs, m/s). Clarabel's interior-point
//! solution lies ~1e-9 inside an active bound; it is clipped to the box.
//!
//! Clarabel is the only solver, with no fallback: it solves every step of every fit of the fit
//! and scan tests, robustness cases with failed simulations included. When it does fail
//! (non-finite input, no convergence) [`box_qp`] says so and the caller treats the step as
//! impossible.

use crate::estimate::arrow::SymArrow;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
};
use nalgebra::DVector;

/// Minimises `½ pᵀ h p + gᵀ p` over `lo ≤ p ≤ hi` (`lo ≤ 0 ≤ hi`); `None` when Clarabel
/// finds no solution. `h` is passed to Clarabel with its block-arrow sparsity (a pooled fit's
/// experiments' own parameters do not couple), so the step's cost grows linearly with them.
pub fn box_qp(h: &SymArrow, g: &DVector<f64>, lo: &[f64], hi: &[f64]) -> Option<DVector<f64>> {
    let n = g.len();
    assert!(h.partition.n == n && lo.len() == n && hi.len() == n);
    let diag = h.diagonal();
    let d = DVector::from_iterator(n, diag.iter().map(|&hii| scale(hii)));
    let mut entries: Vec<(usize, usize, f64)> = h
        .upper_entries()
        .into_iter()
        .map(|(i, j, v)| (i, j, v * d[i] * d[j]))
        .collect();
    // A tiny ridge keeps the QP strictly convex when JᵀJ is (nearly) singular.
    let trace: f64 = entries.iter().filter(|e| e.0 == e.1).map(|e| e.2).sum();
    let ridge = 1e-12 * trace.max(1e-300);
    for e in entries.iter_mut().filter(|e| e.0 == e.1) {
        e.2 += ridge;
    }
    let gs = g.component_mul(&d);
    let los: Vec<f64> = (0..n).map(|i| lo[i] / d[i]).collect();
    let his: Vec<f64> = (0..n).map(|i| hi[i] / d[i]).collect();
    let z = clarabel_qp(n, entries, &gs, &los, &his)?;
    Some(DVector::from_iterator(
        n,
        (0..n).map(|i| (z[i] * d[i]).clamp(lo[i], hi[i])),
    ))
}

fn scale(hii: f64) -> f64 {
    if hii.is_finite() && hii > 0.0 {
        1.0 / hii.sqrt()
    } else {
        1.0
    }
}

/// Clarabel on the QP of the upper-triangle `entries` `(row, column, value)` of P (each once).
fn clarabel_qp(
    n: usize,
    mut entries: Vec<(usize, usize, f64)>,
    g: &DVector<f64>,
    lo: &[f64],
    hi: &[f64],
) -> Option<DVector<f64>> {
    if !(entries.iter().all(|e| e.2.is_finite()) && g.iter().all(|v| v.is_finite())) {
        return None;
    }
    // Column-compressed: by column, rows ascending within each.
    entries.sort_unstable_by_key(|&(i, j, _)| (j, i));
    let mut colptr = Vec::with_capacity(n + 1);
    let (mut rowval, mut nzval) = (Vec::with_capacity(entries.len()), Vec::new());
    let mut k = 0;
    for j in 0..n {
        colptr.push(rowval.len());
        while k < entries.len() && entries[k].1 == j {
            rowval.push(entries[k].0);
            nzval.push(entries[k].2);
            k += 1;
        }
    }
    colptr.push(rowval.len());
    let p = CscMatrix::new(n, n, colptr, rowval, nzval);
    let q: Vec<f64> = g.iter().copied().collect();
    // A p + s = b, s ≥ 0:  p_i ≤ hi_i  and  −p_i ≤ −lo_i (rows 2i and 2i + 1).
    let a = CscMatrix::new(
        2 * n,
        n,
        (0..=n).map(|j| 2 * j).collect(),
        (0..2 * n).collect(),
        (0..2 * n)
            .map(|k| if k % 2 == 0 { 1.0 } else { -1.0 })
            .collect(),
    );
    let b: Vec<f64> = (0..n).flat_map(|i| [hi[i], -lo[i]]).collect();
    let cones = [NonnegativeConeT(2 * n)];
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
            x.iter()
                .all(|v| v.is_finite())
                .then(|| DVector::from_column_slice(x))
        }
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    fn qp_value(h: &DMatrix<f64>, g: &DVector<f64>, p: &DVector<f64>) -> f64 {
        0.5 * p.dot(&(h * p)) + g.dot(p)
    }

    /// The reference solution: the best feasible candidate over all 3ⁿ active sets (each variable
    /// free, at its lower or at its upper bound; the free ones from the reduced normal equations) —
    /// the exact optimum, since the optimum's active set is one of them.
    fn active_set_qp(h: &DMatrix<f64>, g: &DVector<f64>, lo: &[f64], hi: &[f64]) -> DVector<f64> {
        let n = g.len();
        let mut best = DVector::zeros(n);
        let mut best_f = 0.0; // p = 0 is feasible (lo ≤ 0 ≤ hi)
        let mut state = vec![0u8; n]; // 0 free, 1 lower, 2 upper
        loop {
            let free: Vec<usize> = (0..n).filter(|&i| state[i] == 0).collect();
            let mut p = DVector::zeros(n);
            for i in 0..n {
                p[i] = match state[i] {
                    1 => lo[i],
                    2 => hi[i],
                    _ => 0.0,
                };
            }
            let mut ok = true;
            if !free.is_empty() {
                // h_FF p_F = −(g_F + h_FB p_B)
                let hff = DMatrix::from_fn(free.len(), free.len(), |a, b| h[(free[a], free[b])]);
                let rhs = DVector::from_iterator(
                    free.len(),
                    free.iter().map(|&i| {
                        -(g[i]
                            + (0..n)
                                .filter(|&j| state[j] != 0)
                                .map(|j| h[(i, j)] * p[j])
                                .sum::<f64>())
                    }),
                );
                match hff.cholesky() {
                    Some(c) => {
                        let pf = c.solve(&rhs);
                        for (a, &i) in free.iter().enumerate() {
                            p[i] = pf[a];
                            if !(pf[a] >= lo[i] - 1e-15 && pf[a] <= hi[i] + 1e-15) {
                                ok = false;
                            }
                        }
                    }
                    None => ok = false,
                }
            }
            if ok && p.iter().all(|v| v.is_finite()) {
                let f = qp_value(h, g, &p);
                if f < best_f {
                    best_f = f;
                    best = p;
                }
            }
            // Next active set (base-3 counter).
            let mut k = 0;
            while k < n && state[k] == 2 {
                state[k] = 0;
                k += 1;
            }
            if k == n {
                break;
            }
            state[k] += 1;
        }
        best
    }

    fn m2(a: f64, b: f64, d: f64) -> DMatrix<f64> {
        DMatrix::from_row_slice(2, 2, &[a, b, b, d])
    }

    #[test]
    fn clarabel_matches_the_enumeration() {
        let h = m2(4.0, 1.9, 1.0);
        let g = DVector::from_vec(vec![-3.0, 2.0]);
        for (lo, hi) in [
            ([-10.0, -10.0], [10.0, 10.0]),
            ([-0.1, -10.0], [0.2, 10.0]),
            ([-1.0, -0.5], [0.0, 0.0]),
        ] {
            let p =
                box_qp(&SymArrow::from_dense(h.clone()), &g, &lo, &hi).expect("Clarabel solves it");
            let q = active_set_qp(&h, &g, &lo, &hi);
            assert!((&p - &q).norm() < 1e-6, "{p} vs {q}");
        }
    }

    #[test]
    fn each_bound_constrains_its_own_variable() {
        // Regression: the constraint rows once paired p₁ with −lo₀ and −p₀ with hi₁, so that
        // with γ on its upper bound (hi₁ = 0) α could only increase.
        let h = m2(1.0, 0.0, 1.0);
        let g = DVector::from_vec(vec![1.0, -1.0]);
        let (lo, hi) = ([-0.5, -10.0], [10.0, 0.0]);
        let p = box_qp(&SymArrow::from_dense(h.clone()), &g, &lo, &hi).expect("Clarabel solves it");
        assert!((p[0] + 0.5).abs() < 1e-6 && p[1].abs() < 1e-6, "{p}");
        let q = active_set_qp(&h, &g, &lo, &hi);
        assert!((&p - &q).norm() < 1e-6, "{p} vs {q}");
    }

    #[test]
    fn three_variables_and_many() {
        // A correlated 3-variable problem (α, γ, t₀-like) in several boxes: Clarabel and the
        // exact enumeration agree.
        let h = DMatrix::from_row_slice(3, 3, &[4.0, 1.9, -1.2, 1.9, 1.0, -0.5, -1.2, -0.5, 2.0]);
        let g = DVector::from_vec(vec![-3.0, 2.0, 1.0]);
        for (lo, hi) in [
            ([-10.0; 3], [10.0; 3]),
            ([-0.1, -10.0, -0.2], [0.2, 10.0, 0.1]),
            ([-1.0, -0.5, 0.0], [0.0, 0.0, 0.3]),
        ] {
            let p =
                box_qp(&SymArrow::from_dense(h.clone()), &g, &lo, &hi).expect("Clarabel solves it");
            let q = active_set_qp(&h, &g, &lo, &hi);
            assert!((&p - &q).norm() < 1e-6, "{p} vs {q}");
        }
        // 8 variables (a pooled fit of 6 experiments with trigger offsets).
        let n = 8;
        let a = DMatrix::from_fn(n + 3, n, |i, j| ((i * 7 + j * 3) % 11) as f64 - 5.0);
        let h = a.tr_mul(&a);
        let g = DVector::from_fn(n, |i, _| (i as f64) - 3.5);
        let lo = vec![-0.05; n];
        let hi = vec![0.1; n];
        let p = box_qp(&SymArrow::from_dense(h.clone()), &g, &lo, &hi).expect("Clarabel solves it");
        let q = active_set_qp(&h, &g, &lo, &hi);
        assert!((&p - &q).norm() < 1e-6, "{p} vs {q}");
    }
}

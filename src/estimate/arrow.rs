//! Block-arrow linear algebra of a fit whose experiments share some parameters (`docs/model.md`
//! §7, "Pooled fits"): the Jacobian as per-experiment blocks ([`ArrowJacobian`]), the normal
//! matrix `JᵀJ` and the sandwich's meat as symmetric block-arrow matrices ([`SymArrow`]), the
//! inverse by a Schur complement on the shared block ([`ArrowInverse`], as bundle adjustment
//! does) and the covariance `H⁻¹ S H⁻¹` from the same structure ([`ArrowInverse::sandwich`]).
//!
//! A [`Partition`] splits the P columns into *shared* ones (the law's parameters, a gain or RC
//! shared by every experiment: any experiment's rows may depend on them) and, per experiment,
//! its *own* ones (its trigger offset, velocity, gains, RC: only its rows depend on them). Each
//! experiment's Jacobian block holds its rows and its columns only, shared first. With every
//! column shared ([`Partition::dense`]) everything below is the ordinary dense computation.
//!
//! With H partitioned into the shared block `A` (s × s), the couplings `B_e` (s × l_e) and the
//! experiments' blocks `D_e` (l_e × l_e):
//!
//! ```text
//! H⁻¹ = K + W C Wᵀ,   K = diag(0, D_e⁻¹),   W = [I; W_e],   W_e = −D_e⁻¹ B_eᵀ,
//! C = (A + Σ_e B_e W_e)⁻¹   (the inverse of the Schur complement)
//! ```
//!
//! so the work and the memory grow linearly with the number of experiments, except the dense
//! P × P covariance the report carries ([`Sandwich::to_dense`]). Nothing here knows what the
//! parameters are.

use nalgebra::{DMatrix, DVector};

/// Which columns are shared and which are each experiment's own (see the module docs).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Partition {
    /// Number of columns P.
    pub n: usize,
    /// The shared columns, in the order of each block's first columns.
    pub shared: Vec<usize>,
    /// Per experiment, its own columns (in the order of its block's columns after the shared).
    pub locals: Vec<Vec<usize>>,
}

impl Partition {
    /// Every one of `n` columns shared by `members` experiments: the dense computation.
    pub fn dense(n: usize, members: usize) -> Self {
        Partition {
            n,
            shared: (0..n).collect(),
            locals: vec![Vec::new(); members],
        }
    }

    /// Number of experiments (row blocks).
    pub fn members(&self) -> usize {
        self.locals.len()
    }

    /// Number of shared columns s.
    pub fn s(&self) -> usize {
        self.shared.len()
    }

    /// The columns of experiment `e`'s block: the shared ones, then its own.
    pub fn columns(&self, e: usize) -> impl Iterator<Item = usize> + '_ {
        self.shared.iter().chain(&self.locals[e]).copied()
    }

    /// Number of columns of experiment `e`'s block.
    pub fn width(&self, e: usize) -> usize {
        self.shared.len() + self.locals[e].len()
    }

    /// The diagonal, by column, of a symmetric matrix of this partition with shared block
    /// `shared` and the experiments' own blocks `own`.
    fn diagonal(&self, shared: &DMatrix<f64>, own: &[DMatrix<f64>]) -> DVector<f64> {
        let mut d = DVector::zeros(self.n);
        for (k, &c) in self.shared.iter().enumerate() {
            d[c] = shared[(k, k)];
        }
        for (l, block) in self.locals.iter().zip(own) {
            for (k, &c) in l.iter().enumerate() {
                d[c] = block[(k, k)];
            }
        }
        d
    }

    /// Where column `c` is: `Ok(k)` the k-th shared column, `Err((e, k))` the k-th own column of
    /// experiment e. Panics if no block has it.
    fn locate(&self, c: usize) -> Result<usize, (usize, usize)> {
        if let Some(k) = self.shared.iter().position(|&v| v == c) {
            return Ok(k);
        }
        for (e, l) in self.locals.iter().enumerate() {
            if let Some(k) = l.iter().position(|&v| v == c) {
                return Err((e, k));
            }
        }
        panic!("column {c} is in no block of the partition");
    }

    /// The partition of the columns `cols` only, renumbered by their position in `cols`, and per
    /// experiment the positions (in its block) of the columns kept.
    fn select(&self, cols: &[usize]) -> (Partition, Vec<Vec<usize>>) {
        let pos = |c: usize| cols.iter().position(|&v| v == c);
        let shared_kept: Vec<(usize, usize)> = self
            .shared
            .iter()
            .enumerate()
            .filter_map(|(k, &c)| pos(c).map(|p| (k, p)))
            .collect();
        let mut keep = Vec::with_capacity(self.members());
        let mut locals = Vec::with_capacity(self.members());
        for l in &self.locals {
            let mut k: Vec<usize> = shared_kept.iter().map(|&(k, _)| k).collect();
            let mut own = Vec::new();
            for (j, &c) in l.iter().enumerate() {
                if let Some(p) = pos(c) {
                    k.push(self.shared.len() + j);
                    own.push(p);
                }
            }
            keep.push(k);
            locals.push(own);
        }
        let part = Partition {
            n: cols.len(),
            shared: shared_kept.iter().map(|&(_, p)| p).collect(),
            locals,
        };
        (part, keep)
    }
}

/// A Jacobian by experiments (see the module docs): rows of experiment 0, 1, …, then the prior
/// rows, each of which depends on one column.
#[derive(Debug, Clone, PartialEq)]
pub struct ArrowJacobian {
    /// The columns' partition.
    pub partition: Partition,
    /// Per experiment: its rows × its block's columns ([`Partition::columns`]).
    pub blocks: Vec<DMatrix<f64>>,
    /// The prior rows: each one's column and its derivative there.
    pub priors: Vec<(usize, f64)>,
}

impl ArrowJacobian {
    /// Number of rows (the experiments' and the priors').
    pub fn nrows(&self) -> usize {
        self.blocks.iter().map(|b| b.nrows()).sum::<usize>() + self.priors.len()
    }

    /// Number of columns P.
    pub fn ncols(&self) -> usize {
        self.partition.n
    }

    /// `Jᵀ r` for residuals `r` stacked as the rows.
    pub fn gradient(&self, r: &DVector<f64>) -> DVector<f64> {
        assert_eq!(r.len(), self.nrows(), "residuals of the wrong length");
        let mut g = DVector::zeros(self.ncols());
        let mut first = 0;
        for (e, b) in self.blocks.iter().enumerate() {
            let n = b.nrows();
            let ge = b.tr_mul(&r.rows(first, n));
            for (k, c) in self.partition.columns(e).enumerate() {
                g[c] += ge[k];
            }
            first += n;
        }
        for (k, &(c, d)) in self.priors.iter().enumerate() {
            g[c] += d * r[first + k];
        }
        g
    }

    /// `JᵀJ`, prior rows included; the experiments' products in parallel when `parallel`.
    pub fn normal(&self, parallel: bool) -> SymArrow {
        let products: Vec<DMatrix<f64>> = if parallel {
            use rayon::prelude::*;
            self.blocks.par_iter().map(|b| b.tr_mul(b)).collect()
        } else {
            self.blocks.iter().map(|b| b.tr_mul(b)).collect()
        };
        let mut h = SymArrow::zeros(self.partition.clone());
        for (e, p) in products.iter().enumerate() {
            h.add_block(e, p);
        }
        for &(c, d) in &self.priors {
            h.add_diagonal(c, d * d);
        }
        h
    }

    /// The prior rows' part of `JᵀJ` (what they add to the meat of the sandwich).
    pub fn prior_normal(&self) -> SymArrow {
        let mut s = SymArrow::zeros(self.partition.clone());
        for &(c, d) in &self.priors {
            s.add_diagonal(c, d * d);
        }
        s
    }

    /// The Jacobian as one dense matrix.
    pub fn to_dense(&self) -> DMatrix<f64> {
        let mut j = DMatrix::zeros(self.nrows(), self.ncols());
        let mut first = 0;
        for (e, b) in self.blocks.iter().enumerate() {
            for (k, c) in self.partition.columns(e).enumerate() {
                j.view_mut((first, c), (b.nrows(), 1))
                    .copy_from(&b.column(k));
            }
            first += b.nrows();
        }
        for (k, &(c, d)) in self.priors.iter().enumerate() {
            j[(first + k, c)] = d;
        }
        j
    }

    /// The Jacobian of the columns `cols` only (renumbered by their position in `cols`; prior
    /// rows of the other columns become zero rows, so the rows stay the same), and per
    /// experiment the positions of the kept columns in its block (to select the same rows of
    /// its influences).
    pub fn select_columns(&self, cols: &[usize]) -> (ArrowJacobian, Vec<Vec<usize>>) {
        let (partition, keep) = self.partition.select(cols);
        let blocks = self
            .blocks
            .iter()
            .zip(&keep)
            .map(|(b, k)| b.select_columns(k))
            .collect();
        let priors = self
            .priors
            .iter()
            .map(|&(c, d)| match cols.iter().position(|&v| v == c) {
                Some(p) => (p, d),
                None => (0, 0.0),
            })
            .collect();
        let j = ArrowJacobian {
            partition,
            blocks,
            priors,
        };
        (j, keep)
    }
}

/// A symmetric matrix with the block-arrow structure of a [`Partition`] (see the module docs):
/// the shared block, each experiment's coupling to it and its own block; zero between two
/// experiments' own columns.
#[derive(Debug, Clone, PartialEq)]
pub struct SymArrow {
    /// The columns' partition.
    pub partition: Partition,
    /// The shared block A (s × s).
    pub ss: DMatrix<f64>,
    /// Per experiment, its coupling B_e (s × l_e).
    pub sl: Vec<DMatrix<f64>>,
    /// Per experiment, its own block D_e (l_e × l_e).
    pub ll: Vec<DMatrix<f64>>,
}

impl SymArrow {
    /// Zero, with the blocks of `partition`.
    pub fn zeros(partition: Partition) -> Self {
        let s = partition.s();
        SymArrow {
            ss: DMatrix::zeros(s, s),
            sl: partition
                .locals
                .iter()
                .map(|l| DMatrix::zeros(s, l.len()))
                .collect(),
            ll: partition
                .locals
                .iter()
                .map(|l| DMatrix::zeros(l.len(), l.len()))
                .collect(),
            partition,
        }
    }

    /// A dense symmetric matrix as a [`SymArrow`] of one experiment with every column shared.
    pub fn from_dense(h: DMatrix<f64>) -> Self {
        assert_eq!(h.nrows(), h.ncols(), "a square matrix");
        let partition = Partition::dense(h.nrows(), 1);
        SymArrow {
            sl: vec![DMatrix::zeros(h.nrows(), 0)],
            ll: vec![DMatrix::zeros(0, 0)],
            ss: h,
            partition,
        }
    }

    /// Adds `m`, a matrix over experiment `e`'s block columns ([`Partition::columns`]).
    pub fn add_block(&mut self, e: usize, m: &DMatrix<f64>) {
        let s = self.partition.s();
        let l = self.partition.locals[e].len();
        assert!(
            m.nrows() == s + l && m.ncols() == s + l,
            "a block of the wrong size"
        );
        self.ss += m.view((0, 0), (s, s));
        self.sl[e] += m.view((0, s), (s, l));
        self.ll[e] += m.view((s, s), (l, l));
    }

    /// Adds `v` to the diagonal entry of column `c`.
    pub fn add_diagonal(&mut self, c: usize, v: f64) {
        match self.partition.locate(c) {
            Ok(k) => self.ss[(k, k)] += v,
            Err((e, k)) => self.ll[e][(k, k)] += v,
        }
    }

    /// The diagonal, by column.
    pub fn diagonal(&self) -> DVector<f64> {
        self.partition.diagonal(&self.ss, &self.ll)
    }

    /// `H x`.
    pub fn mul(&self, x: &DVector<f64>) -> DVector<f64> {
        let p = &self.partition;
        let xs = DVector::from_iterator(p.s(), p.shared.iter().map(|&c| x[c]));
        let mut ys = &self.ss * &xs;
        let mut y = DVector::zeros(p.n);
        for (e, l) in p.locals.iter().enumerate() {
            let xl = DVector::from_iterator(l.len(), l.iter().map(|&c| x[c]));
            ys += &self.sl[e] * &xl;
            let yl = self.sl[e].tr_mul(&xs) + &self.ll[e] * &xl;
            for (k, &c) in l.iter().enumerate() {
                y[c] = yl[k];
            }
        }
        for (k, &c) in p.shared.iter().enumerate() {
            y[c] = ys[k];
        }
        y
    }

    /// The nonzero structure's entries `(row, column, value)` with row ≤ column (the upper
    /// triangle, by column), for a sparse solver.
    pub fn upper_entries(&self) -> Vec<(usize, usize, f64)> {
        let p = &self.partition;
        let mut out = Vec::new();
        let s = p.s();
        for a in 0..s {
            for b in 0..s {
                let (i, j) = (p.shared[a], p.shared[b]);
                if i <= j {
                    out.push((i, j, self.ss[(a, b)]));
                }
            }
        }
        for (e, l) in p.locals.iter().enumerate() {
            for (kb, &j) in l.iter().enumerate() {
                for a in 0..s {
                    let i = p.shared[a];
                    let v = self.sl[e][(a, kb)];
                    out.push(if i <= j { (i, j, v) } else { (j, i, v) });
                }
                for (ka, &i) in l.iter().enumerate() {
                    if i <= j {
                        out.push((i, j, self.ll[e][(ka, kb)]));
                    }
                }
            }
        }
        out
    }

    /// The matrix as one dense matrix.
    pub fn to_dense(&self) -> DMatrix<f64> {
        let mut h = DMatrix::zeros(self.partition.n, self.partition.n);
        for (i, j, v) in self.upper_entries() {
            h[(i, j)] = v;
            h[(j, i)] = v;
        }
        h
    }

    /// The inverse's parts (see the module docs); `None` when an experiment's block or the
    /// Schur complement is singular or the result is not finite.
    pub fn inverse(&self) -> Option<ArrowInverse> {
        let mut sc = self.ss.clone();
        let mut dinv = Vec::with_capacity(self.ll.len());
        let mut w = Vec::with_capacity(self.ll.len());
        for (b, d) in self.sl.iter().zip(&self.ll) {
            let di = if d.is_empty() {
                d.clone()
            } else {
                d.clone().try_inverse()?
            };
            let we = -(&di * b.transpose());
            sc += b * &we;
            dinv.push(di);
            w.push(we);
        }
        let c = sc.try_inverse()?;
        let finite = c.iter().chain(w.iter().flatten()).all(|v| v.is_finite());
        finite.then(|| ArrowInverse {
            partition: self.partition.clone(),
            c,
            dinv,
            w,
        })
    }
}

/// The parts of `H⁻¹ = K + W C Wᵀ` (see the module docs).
#[derive(Debug, Clone)]
pub struct ArrowInverse {
    /// The columns' partition.
    pub partition: Partition,
    /// C, the inverse of the Schur complement (s × s): the shared block of H⁻¹.
    pub c: DMatrix<f64>,
    /// Per experiment, `D_e⁻¹`.
    pub dinv: Vec<DMatrix<f64>>,
    /// Per experiment, `W_e = −D_e⁻¹ B_eᵀ` (l_e × s).
    pub w: Vec<DMatrix<f64>>,
}

impl ArrowInverse {
    /// `H⁻¹ S H⁻¹` for a symmetric meat `S` of the same partition (see the module docs):
    /// with `T_e = B_eᵀ(S) + S_ee W_e`, `Q_e = D_e⁻¹ T_e`, `M = C (S_ss + Σ_e (S_se W_e +
    /// W_eᵀ T_e)) C`, `X_e = Q_e C`, `Y_e = W_e M`, the blocks are `M` (shared),
    /// `(X_e + Y_e)ᵀ` (shared × e), `D_e⁻¹ S_ee D_e⁻¹ + (X_e + Y_e) W_eᵀ + W_e X_eᵀ` (e × e) and
    /// `(X_e + Y_e) W_fᵀ + W_e X_fᵀ` (e × f).
    pub fn sandwich(&self, s: &SymArrow) -> Sandwich {
        assert_eq!(self.partition, s.partition, "a meat of another partition");
        let mut wsw = s.ss.clone();
        let mut t = Vec::with_capacity(self.w.len());
        for (e, we) in self.w.iter().enumerate() {
            let se = &s.sl[e];
            let te = se.transpose() + &s.ll[e] * we;
            wsw += se * we + we.tr_mul(&te);
            t.push(te);
        }
        let m = &self.c * wsw * &self.c;
        let mut xy = Vec::with_capacity(t.len());
        let mut x = Vec::with_capacity(t.len());
        let mut own = Vec::with_capacity(t.len());
        for (e, te) in t.iter().enumerate() {
            let (di, we) = (&self.dinv[e], &self.w[e]);
            let xe = di * te * &self.c;
            let ye = we * &m;
            let sum = &xe + ye;
            own.push(di * &s.ll[e] * di + &sum * we.transpose() + we * xe.transpose());
            xy.push(sum);
            x.push(xe);
        }
        Sandwich {
            partition: self.partition.clone(),
            shared: m,
            xy,
            x,
            w: self.w.clone(),
            own,
        }
    }
}

/// A covariance `H⁻¹ S H⁻¹` in the parts [`ArrowInverse::sandwich`] computes.
#[derive(Debug, Clone)]
pub struct Sandwich {
    /// The columns' partition.
    pub partition: Partition,
    /// The shared block M (s × s).
    pub shared: DMatrix<f64>,
    /// Per experiment, `X_e + Y_e` (l_e × s): the transpose of its shared × own block.
    xy: Vec<DMatrix<f64>>,
    /// Per experiment, `X_e`.
    x: Vec<DMatrix<f64>>,
    /// Per experiment, `W_e`.
    w: Vec<DMatrix<f64>>,
    /// Per experiment, its own block.
    own: Vec<DMatrix<f64>>,
}

impl Sandwich {
    /// The diagonal, by column.
    pub fn diagonal(&self) -> DVector<f64> {
        self.partition.diagonal(&self.shared, &self.own)
    }

    /// The entry of the columns `i` and `j`, both shared.
    pub fn shared_entry(&self, i: usize, j: usize) -> f64 {
        let p = &self.partition;
        let (a, b) = (p.locate(i), p.locate(j));
        match (a, b) {
            (Ok(a), Ok(b)) => self.shared[(a, b)],
            _ => panic!("columns {i} and {j} are not both shared"),
        }
    }

    /// The whole covariance as a dense P × P matrix.
    pub fn to_dense(&self) -> DMatrix<f64> {
        let p = &self.partition;
        let mut cov = DMatrix::zeros(p.n, p.n);
        for (a, &i) in p.shared.iter().enumerate() {
            for (b, &j) in p.shared.iter().enumerate() {
                cov[(i, j)] = self.shared[(a, b)];
            }
        }
        for (e, le) in p.locals.iter().enumerate() {
            for (k, &i) in le.iter().enumerate() {
                for (a, &j) in p.shared.iter().enumerate() {
                    cov[(i, j)] = self.xy[e][(k, a)];
                    cov[(j, i)] = self.xy[e][(k, a)];
                }
                for (k2, &j) in le.iter().enumerate() {
                    cov[(i, j)] = self.own[e][(k, k2)];
                }
            }
            for (f, lf) in p.locals.iter().enumerate().skip(e + 1) {
                if le.is_empty() || lf.is_empty() {
                    continue;
                }
                let ef = &self.xy[e] * self.w[f].transpose() + &self.w[e] * self.x[f].transpose();
                for (k, &i) in le.iter().enumerate() {
                    for (k2, &j) in lf.iter().enumerate() {
                        cov[(i, j)] = ef[(k, k2)];
                        cov[(j, i)] = ef[(k, k2)];
                    }
                }
            }
        }
        cov
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pooled-like Jacobian: 3 experiments, 2 shared columns, own columns 2, 0 and 3 (some
    /// columns interleaved), plus prior rows on a shared and an own column.
    fn example() -> ArrowJacobian {
        let partition = Partition {
            n: 7,
            shared: vec![0, 4],
            locals: vec![vec![1, 2], vec![], vec![3, 5, 6]],
        };
        let rows = [9, 6, 11];
        let blocks = rows
            .iter()
            .enumerate()
            .map(|(e, &n)| {
                let w = partition.width(e);
                DMatrix::from_fn(n, w, |i, j| {
                    (((i * 31 + j * 17 + e * 7) % 13) as f64 - 6.0) / 3.0 + (i == j) as u8 as f64
                })
            })
            .collect();
        ArrowJacobian {
            partition,
            blocks,
            priors: vec![(4, 0.5), (5, 2.0)],
        }
    }

    fn close(a: &DMatrix<f64>, b: &DMatrix<f64>, tol: f64) {
        let scale = b.amax().max(1e-300);
        assert!((a - b).amax() <= tol * scale, "{a} vs {b}");
    }

    #[test]
    fn normal_equations_are_the_dense_ones() {
        let j = example();
        let d = j.to_dense();
        let h = j.normal(false);
        close(&h.to_dense(), &d.tr_mul(&d), 1e-14);
        let r = DVector::from_fn(d.nrows(), |i, _| (i as f64 * 0.37).sin());
        let g = j.gradient(&r);
        assert!((&g - d.tr_mul(&r)).amax() < 1e-12);
        let x = DVector::from_fn(7, |i, _| i as f64 - 2.5);
        assert!((h.mul(&x) - d.tr_mul(&d) * &x).amax() < 1e-12);
        assert!((h.diagonal() - d.tr_mul(&d).diagonal()).amax() < 1e-12);
        assert_eq!(h, j.normal(true));
    }

    #[test]
    fn the_sandwich_is_the_dense_one() {
        let j = example();
        let d = j.to_dense();
        let h = j.normal(false);
        // A meat of the same structure: the normal matrix of other numbers in the same blocks.
        let mut other = j.clone();
        for b in &mut other.blocks {
            b.iter_mut()
                .enumerate()
                .for_each(|(k, v)| *v += (k as f64).cos());
        }
        let s = other.normal(false);
        let hinv = d.tr_mul(&d).try_inverse().unwrap();
        let dense = &hinv * s.to_dense() * &hinv;
        let inv = h.inverse().expect("invertible");
        let sw = inv.sandwich(&s);
        close(&sw.to_dense(), &dense, 1e-10);
        assert!((sw.diagonal() - dense.diagonal()).amax() <= 1e-10 * dense.amax());
        assert!((sw.shared_entry(0, 4) - dense[(0, 4)]).abs() <= 1e-10 * dense.amax());
        // The shared block of H⁻¹ itself is C.
        assert!((inv.c[(1, 1)] - hinv[(4, 4)]).abs() <= 1e-10 * hinv.amax());
    }

    #[test]
    fn a_subset_of_columns_is_the_dense_subset() {
        let j = example();
        let cols = [4, 0, 5, 2];
        let (sub, keep) = j.select_columns(&cols);
        let d = j.to_dense().select_columns(&cols);
        close(&sub.to_dense(), &d, 0.0);
        assert_eq!(keep[1], vec![0, 1]);
        close(&sub.normal(false).to_dense(), &d.tr_mul(&d), 1e-14);
    }

    #[test]
    fn the_upper_entries_cover_the_upper_triangle_once() {
        let h = example().normal(false);
        let mut seen = std::collections::HashSet::new();
        for (i, j, _) in h.upper_entries() {
            assert!(i <= j && seen.insert((i, j)), "({i}, {j})");
        }
        let dense = h.to_dense();
        let nonzero = (0..7)
            .flat_map(|j| (0..=j).map(move |i| (i, j)))
            .filter(|&(i, j)| dense[(i, j)] != 0.0)
            .count();
        assert!(seen.len() >= nonzero);
    }

    #[test]
    fn a_dense_partition_is_the_plain_inverse() {
        let j = example();
        let d = j.to_dense();
        let dense = ArrowJacobian {
            partition: Partition::dense(7, 1),
            blocks: vec![d.rows(0, d.nrows() - 2).into_owned()],
            priors: j.priors.clone(),
        };
        let h = dense.normal(false);
        close(&h.to_dense(), &d.tr_mul(&d), 1e-14);
        let inv = h.inverse().unwrap();
        close(&inv.c, &d.tr_mul(&d).try_inverse().unwrap(), 1e-12);
    }
}

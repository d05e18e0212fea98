//! Sensors: the force a sensor bead reads, and its recording at requested times.
//!
//! A sensor bead n reads the mean of its two contact forces (MODEL.md, Sensors):
//! `F_n = (k_n δ_n^{3/2} + k_{n+1} δ_{n+1}^{3/2}) / 2`, and with sensitivities
//! `∂F_n/∂θ = (3/4) (k_n δ_n^{1/2} ∂δ_n/∂θ + k_{n+1} δ_{n+1}^{1/2} ∂δ_{n+1}/∂θ)`.
//! Only the requested beads (and their neighbours) are ever interpolated.

use crate::model::Chain;
use nalgebra::DMatrix;

/// The sensors of one run, with the coefficients they need.
#[derive(Debug, Clone)]
pub struct SensorSet {
    pub beads: Vec<usize>,
    /// (k_left, k_right) per sensor; k_right = 0 for bead N without a wall.
    k: Vec<(f64, f64)>,
    /// Stiffness of every contact (index 0 unused, N+1 the wall).
    kc: Vec<f64>,
    n: usize,
}

impl SensorSet {
    /// Beads must lie in 1..=N (checked by the caller).
    pub fn new(chain: &Chain, beads: &[usize]) -> Self {
        let k = beads
            .iter()
            .map(|&b| (chain.k[b], chain.k[b + 1]))
            .collect();
        SensorSet {
            beads: beads.to_vec(),
            k,
            kc: chain.k.clone(),
            n: chain.n,
        }
    }

    /// Stiffness of contact c (1..=N+1).
    pub fn k_contact(&self, c: usize) -> f64 {
        self.kc[c]
    }

    /// Reading of sensor j given the positions `y(i, off)` (`off` 0: y, 2: ∂y/∂α, 4: ∂y/∂γ);
    /// returns (F, ∂F/∂α, ∂F/∂γ) — the derivatives only when `sens`.
    #[inline]
    pub fn read(&self, j: usize, sens: bool, y: &dyn Fn(usize, usize) -> f64) -> (f64, f64, f64) {
        let b = self.beads[j];
        let (kl, kr) = self.k[j];
        let yb = y(b, 0);
        let dl = y(b - 1, 0) - yb;
        // Bead beyond N is the wall (position 0); kr = 0 without a wall.
        let yr = if b < self.n { y(b + 1, 0) } else { 0.0 };
        let dr = yb - yr;
        let mut f = 0.0;
        let (mut fa, mut fg) = (0.0, 0.0);
        if dl > 0.0 {
            let sq = dl.sqrt();
            f += kl * dl * sq;
            if sens {
                fa += kl * sq * (y(b - 1, 2) - y(b, 2));
                fg += kl * sq * (y(b - 1, 4) - y(b, 4));
            }
        }
        if dr > 0.0 && kr > 0.0 {
            let sq = dr.sqrt();
            f += kr * dr * sq;
            if sens {
                let (ra, rg) = if b < self.n {
                    (y(b + 1, 2), y(b + 1, 4))
                } else {
                    (0.0, 0.0)
                };
                fa += kr * sq * (y(b, 2) - ra);
                fg += kr * sq * (y(b, 4) - rg);
            }
        }
        (0.5 * f, 0.75 * fa, 0.75 * fg)
    }
}

/// Accumulates sensor readings at the requested times, step by step.
pub struct SensorRecorder {
    set: SensorSet,
    /// Recorded contacts and their stiffness.
    contacts: Vec<(usize, f64)>,
    contact_force: DMatrix<f64>,
    times_ms: Vec<f64>,
    next: usize,
    sens: bool,
    force: DMatrix<f64>,
    da: DMatrix<f64>,
    dg: DMatrix<f64>,
}

impl SensorRecorder {
    pub fn new(set: SensorSet, contacts: &[usize], times_us: &[f64], sens: bool) -> Self {
        let (nt, ns) = (times_us.len(), set.beads.len());
        let sz = if sens { (nt, ns) } else { (0, 0) };
        let times_ms: Vec<f64> = times_us.iter().map(|t| t * 1e-3).collect();
        // Samples at or before the impact read zero.
        let next = times_ms.iter().take_while(|&&t| t <= 0.0).count();
        let contacts: Vec<(usize, f64)> = contacts.iter().map(|&c| (c, set.k_contact(c))).collect();
        SensorRecorder {
            contact_force: DMatrix::zeros(nt, contacts.len()),
            contacts,
            set,
            times_ms,
            next,
            sens,
            force: DMatrix::zeros(nt, ns),
            da: DMatrix::zeros(sz.0, sz.1),
            dg: DMatrix::zeros(sz.0, sz.1),
        }
    }

    /// Time (ms) of the next sample still to record.
    pub fn next_time_ms(&self) -> Option<f64> {
        self.times_ms.get(self.next).copied()
    }

    /// Records every sample not yet recorded up to `t1` from `value(bead, off, t)`.
    pub fn record_step(&mut self, t1: f64, value: &dyn Fn(usize, usize, f64) -> f64) {
        let tol = 1e-12 * t1.abs();
        while self.next < self.times_ms.len() && self.times_ms[self.next] <= t1 + tol {
            let i = self.next;
            let t = self.times_ms[i].min(t1);
            for j in 0..self.set.beads.len() {
                let (f, fa, fg) = self.set.read(j, self.sens, &|b, off| value(b, off, t));
                self.force[(i, j)] = f;
                if self.sens {
                    self.da[(i, j)] = fa;
                    self.dg[(i, j)] = fg;
                }
            }
            for (j, &(c, k)) in self.contacts.iter().enumerate() {
                let right = if c <= self.set.n { value(c, 0, t) } else { 0.0 };
                let d = value(c - 1, 0, t) - right;
                self.contact_force[(i, j)] = if d > 0.0 { k * d * d.sqrt() } else { 0.0 };
            }
            self.next += 1;
        }
    }

    /// Forces, (if recorded) the α and γ derivatives, and the contact forces.
    #[allow(clippy::type_complexity)]
    pub fn finish(
        self,
    ) -> (
        DMatrix<f64>,
        Option<DMatrix<f64>>,
        Option<DMatrix<f64>>,
        DMatrix<f64>,
    ) {
        if self.sens {
            (self.force, Some(self.da), Some(self.dg), self.contact_force)
        } else {
            (self.force, None, None, self.contact_force)
        }
    }
}

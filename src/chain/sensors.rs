//! Sensors: the force a sensor bead reads, and its recording at requested times.
//!
//! A sensor bead n reads the mean of its two contact forces (the model document,
//! `docs/model.md`, "Sensors"): `F_n = (k_n δ_n^{3/2} + k_{n+1} δ_{n+1}^{3/2}) / 2`, and with
//! sensitivities `∂F_n/∂θ = (3/4) (k_n δ_n^{1/2} ∂δ_n/∂θ + k_{n+1} δ_{n+1}^{1/2} ∂δ_{n+1}/∂θ)`.
//! This is the *elastic* Hertz force for every dissipation law — Kuwabara–Kono's viscous part
//! of the contact force is not read (`docs/model.md`, "Dissipation laws"), so the reading and
//! its derivative need only the compressions and their sensitivities, whatever the law.
//! Only the requested beads (and their neighbours) are ever interpolated.

use super::model::{Chain, Contacts, MAX_SENS};
use nalgebra::DMatrix;

/// The sensors of one run, with the coefficients they need.
#[derive(Debug, Clone)]
pub struct SensorSet {
    /// The sensor beads (1..=N), in column order.
    pub beads: Vec<usize>,
    /// (k_left, k_right) per sensor; k_right = 0 for bead N without a wall.
    k: Vec<(f64, f64)>,
    /// Stiffness of every contact (index 0 unused, N+1 the wall).
    kc: Vec<f64>,
    contacts: Contacts,
}

impl SensorSet {
    /// Beads must lie in 1..=N (checked by the caller).
    pub fn new(chain: &Chain, beads: &[usize]) -> Self {
        let k = beads
            .iter()
            .map(|&b| {
                (
                    chain.k[Contacts::left_of(b)],
                    chain.k[Contacts::right_of(b)],
                )
            })
            .collect();
        SensorSet {
            beads: beads.to_vec(),
            k,
            kc: chain.k.clone(),
            contacts: chain.contacts(),
        }
    }

    /// Stiffness of contact c (1..=N+1).
    pub fn k_contact(&self, c: usize) -> f64 {
        self.kc[c]
    }

    /// Reading of sensor j given the bead values `y(i, off)` (`off` 0: y, `2 + 2p`: ∂y/∂θ_p);
    /// returns F and ∂F/∂θ_p for the first `NS` parameters (the rest 0).
    #[inline]
    pub fn read<const NS: usize, Y: Fn(usize, usize) -> f64 + ?Sized>(
        &self,
        j: usize,
        y: &Y,
    ) -> (f64, [f64; MAX_SENS]) {
        let b = self.beads[j];
        let (kl, kr) = self.k[j];
        let (left, right) = (Contacts::left_of(b), Contacts::right_of(b));
        let yb = y(b, 0);
        let position = |i: usize| if i == b { yb } else { y(i, 0) };
        let dl = self.contacts.across(left, position);
        // kr = 0 at bead N without a wall.
        let dr = self.contacts.across(right, position);
        let mut f = 0.0;
        let mut df = [0.0; MAX_SENS];
        for (c, d, k) in [(left, dl, kl), (right, dr, kr)] {
            if d > 0.0 && k > 0.0 {
                let sq = d.sqrt();
                f += k * d * sq;
                for (q, df) in df.iter_mut().enumerate().take(NS) {
                    *df += k * sq * self.contacts.across(c, |i| y(i, 2 + 2 * q));
                }
            }
        }
        (0.5 * f, df.map(|x| 0.75 * x))
    }
}

/// What a [`SensorRecorder`] recorded.
pub struct Recording {
    /// Sensor forces (N), times × sensors.
    pub force: DMatrix<f64>,
    /// ∂F/∂θ_p, times × sensors, for each slot (θ_0, θ_1 and, if asked for, v_imp), if
    /// sensitivities were asked for.
    pub dforce: Option<Vec<DMatrix<f64>>>,
    /// Contact forces (N), times × contacts.
    pub contact_force: DMatrix<f64>,
}

/// Accumulates sensor readings at the requested times, step by step.
pub struct SensorRecorder {
    set: SensorSet,
    /// Recorded contacts and their stiffness.
    contacts: Vec<(usize, f64)>,
    times_ms: Vec<f64>,
    next: usize,
    n_sens: usize,
    out: Recording,
}

impl SensorRecorder {
    /// Records the forces and their derivatives to `n_sens` parameters (0: none).
    pub fn new(set: SensorSet, contacts: &[usize], times_us: &[f64], n_sens: usize) -> Self {
        let (nt, ns) = (times_us.len(), set.beads.len());
        let times_ms: Vec<f64> = times_us.iter().map(|t| t * 1e-3).collect();
        // Samples at or before the impact read zero.
        let next = times_ms.iter().take_while(|&&t| t <= 0.0).count();
        let contacts: Vec<(usize, f64)> = contacts.iter().map(|&c| (c, set.k_contact(c))).collect();
        SensorRecorder {
            out: Recording {
                force: DMatrix::zeros(nt, ns),
                dforce: (n_sens > 0).then(|| (0..n_sens).map(|_| DMatrix::zeros(nt, ns)).collect()),
                contact_force: DMatrix::zeros(nt, contacts.len()),
            },
            contacts,
            set,
            times_ms,
            next,
            n_sens,
        }
    }

    /// Time (ms) of the next sample still to record.
    pub fn next_time_ms(&self) -> Option<f64> {
        self.times_ms.get(self.next).copied()
    }

    /// Records every sample not yet recorded up to `t_end` from `value(bead, off, t)`, with
    /// the derivatives to `NS` parameters (the recorder's own count).
    pub fn record_step<const NS: usize, V: Fn(usize, usize, f64) -> f64 + ?Sized>(
        &mut self,
        t_end: f64,
        value: &V,
    ) {
        debug_assert_eq!(NS, self.n_sens);
        let tol = 1e-12 * t_end.abs();
        let contacts = self.set.contacts;
        while self.next < self.times_ms.len() && self.times_ms[self.next] <= t_end + tol {
            let i = self.next;
            let t = self.times_ms[i].min(t_end);
            for j in 0..self.set.beads.len() {
                let (f, df) = self.set.read::<NS, _>(j, &|b, off| value(b, off, t));
                self.out.force[(i, j)] = f;
                if NS > 0 {
                    if let Some(dforce) = self.out.dforce.as_deref_mut() {
                        for (m, x) in dforce.iter_mut().zip(df).take(NS) {
                            m[(i, j)] = x;
                        }
                    }
                }
            }
            for (j, &(c, k)) in self.contacts.iter().enumerate() {
                let d = contacts.across(c, |b| value(b, 0, t));
                self.out.contact_force[(i, j)] = if d > 0.0 { k * d * d.sqrt() } else { 0.0 };
            }
            self.next += 1;
        }
    }

    /// Records the samples at or before the impact (t ≤ 0) from the state at rest
    /// `value(bead, off)` (a chain under a static load reads its static forces there; without
    /// this they read 0).
    pub fn record_at_rest<const NS: usize>(&mut self, value: &dyn Fn(usize, usize) -> f64) {
        let next = self.next;
        self.next = 0;
        self.record_step::<NS, _>(0.0, &|b, off, _| value(b, off));
        self.next = next.max(self.next);
    }

    /// The forces, (if recorded) their parameter derivatives, and the contact forces.
    pub fn finish(self) -> Recording {
        self.out
    }
}

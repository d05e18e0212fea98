//! Contact switches and the jumps of the sensitivities there (the model document,
//! `docs/model.md`, "Switch jumps of the sensitivities").
//!
//! Where a contact opens or closes at time τ(θ), the damping term of its two beads switches
//! between two expressions, so the velocity sensitivities jump by `Δs = (f⁻ − f⁺) dτ/dθ` with
//! `dτ/dθ = −(∂δ/∂θ) / δ̇`. Each accepted step is searched for sign changes of the compressions
//! at its exact end points; τ is located on the dense output with [`crate::ode::root`].

use super::model::{damping, Contacts, N_SENS};
use super::system::{bead_value, ChainSystem, Jump};
use crate::ode::{root, DenseStep};

impl<const SENS: bool> ChainSystem<'_, SENS> {
    /// Contacts that opened or closed during the step: locates each switch time τ on the dense
    /// output and records the jump of the velocity sensitivities of the two beads whose damping
    /// term switches.
    pub(super) fn find_switches(&mut self, step: &DenseStep) {
        let (lo, hi) = (step.window.start, step.window.end - 1);
        let contacts = self.chain.contacts();
        let bs = Self::BS;
        let last_contact = contacts.last_in_window(hi);
        let tf = &self.t_frozen;
        let value = |i: usize, off: usize, t: f64| bead_value(step, tf, i, off, t);
        let delta = |c: usize, t: f64| contacts.across(c, |i| value(i, 0, t));
        let rate = |c: usize, t: f64| contacts.across(c, |i| value(i, 1, t));
        for c in lo + 1..=last_contact {
            // Signs from the exact end points (the dense output at s = 1 can differ by rounding).
            let ends = |z: &[f64]| contacts.across(c, |i| z[bs * i]);
            let (d0, d1) = (ends(step.start()), ends(step.end()));
            if (d0 > 0.0) == (d1 > 0.0) {
                continue;
            }
            let tol = f64::EPSILON * step.t_end().abs();
            let tau = root::illinois(|t| delta(c, t), (step.t, step.t_end()), (d0, d1), tol);
            let r = rate(c, tau);
            if r == 0.0 {
                continue;
            }
            let dtau: [f64; N_SENS] =
                std::array::from_fn(|q| -contacts.across(c, |i| value(i, 2 + 2 * q, tau)) / r);
            // The rate of contact k at τ, with contact c open or closed as asked.
            let rate_k = |k: usize, closed_c: bool| -> f64 {
                if k == 0 || k > last_contact.max(c) {
                    return 0.0;
                }
                let closed = if k == c {
                    closed_c
                } else {
                    delta(k, tau) > 0.0
                };
                if closed {
                    rate(k, tau)
                } else {
                    0.0
                }
            };
            let closing = d1 > 0.0;
            let (left, right) = contacts.beads(c);
            for bead in std::iter::once(left).chain(right) {
                if bead < lo {
                    continue;
                }
                let l = |closed_c: bool| {
                    rate_k(Contacts::left_of(bead), closed_c)
                        - rate_k(Contacts::right_of(bead), closed_c)
                };
                let df = damping(&self.p, l(!closing)).d - damping(&self.p, l(closing)).d;
                self.jumps.push(Jump {
                    bead,
                    dv: dtau.map(|d| df * d),
                    tau,
                });
            }
        }
    }
}

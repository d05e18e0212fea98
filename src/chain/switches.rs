//! Contact switches and the jumps of the sensitivities there (the model document,
//! `docs/model.md`, "Switch jumps of the sensitivities" and "Dissipation laws").
//!
//! Where a contact opens or closes at time τ(θ), the rate-dependent damping of its two beads
//! (the law's [`Dissipation::damping_of_rates`]: the per-bead term of `laplacian` and
//! `dashpot`, the contact's own term of `contact`) switches between two expressions, so the
//! velocity sensitivities jump by `Δs = (f⁻ − f⁺) dτ/dθ` with `dτ/dθ = −(∂δ/∂θ) / δ̇`, for every
//! sensitivity parameter alike: θ and the impact velocity (whose `∂f/∂v = 0` does not enter the
//! jump). Kuwabara–Kono's force is continuous at δ = 0: nothing jumps, and no switch is sought.
//! Each accepted step is searched for sign changes of the compressions at its exact end points;
//! τ is located on the dense output with [`crate::ode::root`].

use super::model::{Chain, Contacts, Dissipation, MAX_SENS};
use super::system::{bead_value, ChainSystem, Jump};
use crate::ode::{root, DenseStep};
use std::ops::Range;

impl<const NS: usize, D: Dissipation> ChainSystem<'_, NS, D> {
    /// The contacts of a window of beads whose compression changes sign between the states
    /// `z0` and `z1` (signs from these exact end points: the dense output at s = 1 can differ
    /// by rounding). Contacts with a frozen bead are not watched (they are quiet).
    pub(super) fn switches_between<'s>(
        chain: &Chain,
        z0: &'s [f64],
        z1: &'s [f64],
        window: Range<usize>,
    ) -> impl Iterator<Item = (usize, f64, f64)> + 's {
        let contacts = chain.contacts();
        let bs = Self::BS;
        let (lo, hi) = (window.start, window.end - 1);
        (lo + 1..=contacts.last_in_window(hi)).filter_map(move |c| {
            let ends = |z: &[f64]| contacts.across(c, |i| z[bs * i]);
            let (d0, d1) = (ends(z0), ends(z1));
            ((d0 > 0.0) != (d1 > 0.0)).then_some((c, d0, d1))
        })
    }

    /// Contacts that opened or closed during the step: locates each switch time τ on the dense
    /// output and records the jump of the velocity sensitivities of the two beads whose damping
    /// term switches.
    pub(super) fn find_switches(&mut self, step: &DenseStep) {
        if !Self::RATE_DAMPING {
            // Only a rate-dependent damping term jumps (Kuwabara–Kono's force is continuous).
            return;
        }
        let (lo, hi) = (step.window.start, step.window.end - 1);
        let contacts = self.chain.contacts();
        let last_contact = contacts.last_in_window(hi);
        let tf = &self.t_frozen;
        let value = |i: usize, off: usize, t: f64| bead_value(step, tf, i, off, t);
        let delta = |c: usize, t: f64| contacts.across(c, |i| value(i, 0, t));
        let rate = |c: usize, t: f64| contacts.across(c, |i| value(i, 1, t));
        let chain = self.chain;
        for (c, d0, d1) in
            Self::switches_between(chain, step.start(), step.end(), step.window.clone())
        {
            let tol = f64::EPSILON * step.t_end().abs();
            let tau = root::illinois(|t| delta(c, t), (step.t, step.t_end()), (d0, d1), tol);
            let r = rate(c, tau);
            if r == 0.0 {
                continue;
            }
            // The same condition for every parameter, the impact velocity included.
            let dtau: [f64; MAX_SENS] = std::array::from_fn(|q| {
                if q < NS {
                    -contacts.across(c, |i| value(i, 2 + 2 * q, tau)) / r
                } else {
                    0.0
                }
            });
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
                let damp = |closed_c: bool| {
                    self.law.damping_of_rates(
                        rate_k(Contacts::left_of(bead), closed_c),
                        rate_k(Contacts::right_of(bead), closed_c),
                    )
                };
                let df = damp(!closing) - damp(closing);
                self.jumps.push(Jump {
                    bead,
                    dv: dtau.map(|d| df * d),
                    tau,
                });
            }
        }
    }
}

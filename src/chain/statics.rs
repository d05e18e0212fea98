//! The static load of a chain and its static equilibrium (the model document, `docs/model.md`,
//! "Crystals: patterns, strikers, walls, static load").
//!
//! A force F0 pushes bead 1 toward the wall and, on a guide tilted by θ toward it, every bead
//! (the striker too) feels gravity's share `g sin θ` along the chain (g = [`G_MM_MS2`]). These
//! act at all times, as constant accelerations `a_n = g sin θ + [n = 1] F0 / m_1`. Before the
//! impact the chain rests against the wall: contact c (2..=N+1, the wall's last) carries
//!
//! ```text
//! F_c = F0 + g sin θ · Σ_{j=1}^{c−1} m_j,        δ_c = (F_c / k_c)^{2/3}
//! ```
//!
//! and the positions follow from the wall back, `y_N = δ_{N+1}`, `y_{c−1} = y_c + δ_c`; the
//! striker touches bead 1 without overlap (`y_0 = y_1`, F_1 = 0). Positions are displacements
//! from the unloaded, touching chain, the wall at 0, as everywhere in `chain::model`.

/// Gravity (mm/ms²): 9.81 m/s².
pub const G_MM_MS2: f64 = 9.81e-3;

/// A chain's static load and the equilibrium it holds before the impact.
#[derive(Debug, Clone, PartialEq)]
pub struct Statics {
    /// Constant acceleration (mm/ms²) of each bead 0..=N from the static forces.
    pub accel: Vec<f64>,
    /// Static force (N) of each contact 0..=N+1 (index 0 unused and 0; contact 1, the
    /// striker's, 0).
    pub force: Vec<f64>,
    /// Static compression (mm) of each contact, indexed as `force`.
    pub compression: Vec<f64>,
    /// Static position (mm) of each bead 0..=N.
    pub position: Vec<f64>,
}

impl Statics {
    /// The load F0 = `precompression_n` and tilt `tilt_deg` on beads of masses `mass` (0..=N)
    /// whose contacts have stiffnesses `k` (0..=N+1, the wall's last and > 0).
    pub fn new(mass: &[f64], k: &[f64], precompression_n: f64, tilt_deg: f64) -> Self {
        let n = mass.len() - 1;
        let g = G_MM_MS2 * tilt_deg.to_radians().sin();
        let mut accel = vec![g; n + 1];
        accel[1] += precompression_n / mass[1];
        let mut force = vec![0.0; n + 2];
        let mut compression = vec![0.0; n + 2];
        let mut carried = precompression_n;
        for c in 2..=n + 1 {
            carried += mass[c - 1] * g;
            force[c] = carried;
            compression[c] = (carried / k[c]).powf(2.0 / 3.0);
        }
        let mut position = vec![0.0; n + 1];
        position[n] = compression[n + 1];
        for c in (2..=n).rev() {
            position[c - 1] = position[c] + compression[c];
        }
        position[0] = position[1];
        Statics {
            accel,
            force,
            compression,
            position,
        }
    }

    /// The largest static compression (mm).
    pub fn max_compression(&self) -> f64 {
        self.compression.iter().copied().fold(0.0, f64::max)
    }

    /// The largest static contact force (N).
    pub fn max_force(&self) -> f64 {
        self.force.iter().copied().fold(0.0, f64::max)
    }

    /// Potential energy (units of `Chain::energy`, `chain::model`) of the static forces in
    /// positions `y` (beads 0..=N): `−Σ m_n a_n y_n`, so that kinetic + Hertz + this is
    /// conserved without dissipation.
    pub fn potential(&self, mass: &[f64], y: impl Fn(usize) -> f64) -> f64 {
        -(0..self.accel.len())
            .map(|i| mass[i] * self.accel[i] * y(i))
            .sum::<f64>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every bead of the chain is balanced: left contact + static force = right contact.
    #[test]
    fn equilibrium_balances_every_bead() {
        let mass = [0.5, 0.45, 0.48, 0.45, 0.48];
        let k = [0.0, 1.0e4, 1.2e4, 1.2e4, 1.2e4, 1.7e4];
        let s = Statics::new(&mass, &k, 2.0, 4.0);
        for (n, m) in mass.iter().enumerate().skip(1) {
            let (left, right) = (s.force[n], s.force[n + 1]);
            let net = left - right + m * s.accel[n];
            assert!(net.abs() < 1e-14 * right, "bead {n}: {net}");
        }
        for (c, kc) in k.iter().enumerate().skip(2) {
            let f = kc * s.compression[c].powf(1.5);
            assert!((f / s.force[c] - 1.0).abs() < 1e-14);
        }
        // Positions from the wall back: each contact's compression is the difference.
        assert_eq!(s.position[4], s.compression[5]);
        assert!((s.position[1] - s.position[2] - s.compression[2]).abs() < 1e-18);
        assert_eq!(s.position[0], s.position[1]);
    }
}

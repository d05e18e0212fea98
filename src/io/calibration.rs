//! What a manifest states about its sensors (the `[sensors]` table): each sensor's gain and its
//! calibration uncertainty, and the piezo's RC time constant (docs/model.md, §8). A sensor bead n
//! reads `g_n · HP_τ(F_n)`: its gain times the high-pass-filtered force. Stated uncertainties make
//! the fit estimate these nuisances with Gaussian priors; without them they are held fixed.

use std::collections::BTreeMap;

/// Per-sensor calibration (`[sensors.bead_<n>]`).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BeadCalibration {
    /// Stated gain of this sensor (`gain`; default 1: the file is calibrated).
    pub gain: Option<f64>,
    /// Standard uncertainty of that gain (`gain_sd`; default: the table's `gain_sd`).
    pub gain_sd: Option<f64>,
}

/// The `[sensors]` table of a manifest; the default (no table) is ideal sensors of known gain 1.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SensorCalibration {
    /// Calibration uncertainty of every sensor's gain (`gain_sd`; default none: gains fixed).
    pub gain_sd: Option<f64>,
    /// RC time constant of the sensors' first-order high-pass (`rc_us`, µs; default none: ideal
    /// sensors).
    pub rc_us: Option<f64>,
    /// Standard uncertainty of `rc_us` (`rc_sd_us`, µs; default none: RC fixed at `rc_us`).
    pub rc_sd_us: Option<f64>,
    /// Per-sensor calibrations, by bead.
    pub per_bead: BTreeMap<usize, BeadCalibration>,
}

impl SensorCalibration {
    /// The prior of sensor `bead`'s gain: its mean (the stated per-bead gain, else 1) and its
    /// standard deviation (the per-bead `gain_sd`, else the table's, else `None`: fixed).
    pub fn gain_prior(&self, bead: usize) -> (f64, Option<f64>) {
        let b = self.per_bead.get(&bead).copied().unwrap_or_default();
        (b.gain.unwrap_or(1.0), b.gain_sd.or(self.gain_sd))
    }

    /// Whether the table states nothing (ideal sensors of gain 1).
    pub fn is_ideal(&self) -> bool {
        *self == SensorCalibration::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn per_bead_values_override_the_table() {
        let mut c = SensorCalibration {
            gain_sd: Some(0.03),
            ..Default::default()
        };
        assert!(!c.is_ideal());
        c.per_bead.insert(
            9,
            BeadCalibration {
                gain: Some(1.02),
                gain_sd: Some(0.01),
            },
        );
        c.per_bead.insert(
            16,
            BeadCalibration {
                gain: Some(0.98),
                gain_sd: None,
            },
        );
        assert_eq!(c.gain_prior(9), (1.02, Some(0.01)));
        assert_eq!(c.gain_prior(16), (0.98, Some(0.03)));
        assert_eq!(c.gain_prior(24), (1.0, Some(0.03)));
        assert_eq!(SensorCalibration::default().gain_prior(9), (1.0, None));
    }
}

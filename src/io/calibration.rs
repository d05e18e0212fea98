//! What a manifest states about its sensors (the `[sensors]` table): each sensor's gain and its
//! calibration uncertainty, and the piezo's RC time constant (docs/model.md, §8). A sensor bead n
//! reads `g_n · HP_τ(F_n)`: its gain times the high-pass-filtered force. Stated uncertainties make
//! the fit estimate these nuisances with Gaussian priors; without them they are held fixed.
//!
//! ```toml
//! [sensors]
//! gain_sd = 0.03     # calibration uncertainty of every sensor's gain: prior N(1, gain_sd);
//!                    #   0 < gain_sd < 0.5; default: none (gains fixed at 1)
//! rc_us = 1000       # RC time constant of the sensors' first-order high-pass (µs), > 0;
//!                    #   default: none (ideal sensors)
//! rc_sd_us = 200     # standard uncertainty of rc_us (µs): RC fitted with this prior;
//!                    #   0 < rc_sd_us < rc_us, only with rc_us; default: none (RC fixed)
//!
//! [sensors.bead_9]   # one sensor's own calibration (n a sensor bead, 1..=N, and recorded)
//! gain = 1.02        # its stated gain, > 0; default 1
//! gain_sd = 0.01     # its gain's uncertainty, 0 < gain_sd < 0.5; default: the table's gain_sd
//! ```
//! Every key is optional; a manifest without `[sensors]` states ideal sensors of gain 1
//! ([`SensorCalibration::default`]). Unknown keys and sub-tables not named `bead_<n>` are errors.
//! When the traces are loaded, a `[sensors.bead_<n>]` table must name a recorded bead.

use super::error::{LoadError, LoadErrorKind};
use super::fields::parse_bead_name;
use super::table::Table;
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

/// Keys allowed in `[sensors]` (besides the `[sensors.bead_<n>]` tables).
pub const SENSOR_KEYS: &[&str] = &["gain_sd", "rc_us", "rc_sd_us"];
/// What `[sensors]` may hold, for messages.
const SENSOR_KEYS_SHOWN: &[&str] = &["gain_sd", "rc_us", "rc_sd_us", "[sensors.bead_<n>]"];
/// Keys allowed in a `[sensors.bead_<n>]` table.
pub const BEAD_KEYS: &[&str] = &["gain", "gain_sd"];

const GAIN_SD_EXPECTED: &str = "a relative standard uncertainty 0 < gain_sd < 0.5";

/// A gain sd: finite, in (0, 0.5).
fn gain_sd(t: &Table, key: &str) -> Result<Option<f64>, LoadError> {
    let v = t.number(key, "a number (the gain's standard uncertainty, e.g. 0.03)")?;
    if let Some(x) = v {
        if !(x.is_finite() && x > 0.0 && x < 0.5) {
            return Err(t.not_physical(key, x.to_string(), GAIN_SD_EXPECTED));
        }
    }
    Ok(v)
}

/// Reads the `[sensors]` table of a manifest for a chain of `n_beads` beads.
pub(super) fn sensors_table(t: &Table, n_beads: usize) -> Result<SensorCalibration, LoadError> {
    let mut c = SensorCalibration::default();
    let mut first_key: BTreeMap<usize, String> = BTreeMap::new();
    for (key, value) in t.entries() {
        if SENSOR_KEYS.contains(&key.as_str()) {
            continue;
        }
        let qualified = t.qualified(key);
        let Some(bead) = parse_bead_name(key) else {
            if key.starts_with("bead") || matches!(value, toml::Value::Table(_)) {
                let kind = LoadErrorKind::BadSensorTable {
                    key: qualified,
                    n_beads,
                };
                return Err(match value {
                    toml::Value::Table(b) => t.nested(key, b).header_error(kind),
                    _ => t.error(key, kind),
                });
            }
            return Err(t.unknown_key(key, SENSOR_KEYS, SENSOR_KEYS_SHOWN, false));
        };
        let toml::Value::Table(b) = value else {
            return Err(t.wrong_type(
                key,
                value,
                "a table [sensors.bead_<n>] with `gain` and/or `gain_sd`",
            ));
        };
        let b = t.nested(key, b);
        if bead == 0 || bead > n_beads {
            return Err(b.header_error(LoadErrorKind::BeadOutOfRange {
                key: qualified,
                bead: i64::try_from(bead).unwrap_or(i64::MAX),
                n_beads,
            }));
        }
        if let Some(first) = first_key.get(&bead) {
            return Err(b.header_error(LoadErrorKind::DuplicateSensorTable {
                key: qualified,
                first: first.clone(),
                bead,
            }));
        }
        first_key.insert(bead, qualified);
        b.check_keys(BEAD_KEYS, &[])?;
        let gain = b.number("gain", "a number (the sensor's gain, e.g. 1.02)")?;
        if let Some(g) = gain {
            if !(g.is_finite() && g > 0.0) {
                return Err(b.not_physical("gain", g.to_string(), "a finite gain > 0"));
            }
        }
        let sd = gain_sd(&b, "gain_sd")?;
        c.per_bead
            .insert(bead, BeadCalibration { gain, gain_sd: sd });
    }
    c.gain_sd = gain_sd(t, "gain_sd")?;
    c.rc_us = t.number("rc_us", "a number (the RC time constant, µs)")?;
    if let Some(rc) = c.rc_us {
        if !(rc.is_finite() && rc > 0.0) {
            return Err(t.not_physical("rc_us", rc.to_string(), "a finite time constant > 0 µs"));
        }
    }
    c.rc_sd_us = t.number("rc_sd_us", "a number (the RC's standard uncertainty, µs)")?;
    if let Some(sd) = c.rc_sd_us {
        let Some(rc) = c.rc_us else {
            return Err(t.error(
                "rc_sd_us",
                LoadErrorKind::InvalidValue {
                    key: t.qualified("rc_sd_us"),
                    value: sd.to_string(),
                    expected: "given with `rc_us`, the RC time constant it is the uncertainty of",
                },
            ));
        };
        if !(sd.is_finite() && sd > 0.0 && sd < rc) {
            return Err(t.not_physical(
                "rc_sd_us",
                sd.to_string(),
                "a finite standard uncertainty > 0 µs and smaller than rc_us",
            ));
        }
    }
    Ok(c)
}

impl SensorCalibration {
    /// The `[sensors]` table (and its `[sensors.bead_<n>]` tables) as TOML text: empty for ideal
    /// sensors; floats written so that they parse back to the same `f64`.
    pub fn to_toml_string(&self) -> String {
        if self.is_ideal() {
            return String::new();
        }
        let f = |v: f64| toml::Value::Float(v).to_string();
        let mut out = String::from("\n[sensors]\n");
        for (key, v) in [
            ("gain_sd", self.gain_sd),
            ("rc_us", self.rc_us),
            ("rc_sd_us", self.rc_sd_us),
        ] {
            if let Some(v) = v {
                out.push_str(&format!("{key} = {}\n", f(v)));
            }
        }
        for (bead, b) in &self.per_bead {
            out.push_str(&format!("\n[sensors.bead_{bead}]\n"));
            if let Some(g) = b.gain {
                out.push_str(&format!("gain = {}\n", f(g)));
            }
            if let Some(sd) = b.gain_sd {
                out.push_str(&format!("gain_sd = {}\n", f(sd)));
            }
        }
        out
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

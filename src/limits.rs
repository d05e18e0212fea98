//! The limits on what a request may ask for, in one place: every size that comes from input is
//! checked against them before anything is allocated or any work starts, so that an oversized or
//! degenerate request fails at once with a [`LimitError`] (the command line: exit code 2) instead
//! of aborting on an allocation, panicking or running for hours.
//!
//! | What | Limit | Why |
//! |------|-------|-----|
//! | values of one simulation or recording (samples × columns) | [`MAX_VALUES`] = 1e8 | 800 MB of `f64` per matrix; the paper's recordings hold 2.5e4 |
//! | integrator relative tolerance | [`MIN_RTOL`] = 1e-14 ≤ rtol < 1 | below, the error test asks for less than `f64` rounding accumulates and the step size collapses (the tightest reference is 1e-13) |
//! | optimiser iterations | [`MAX_ITERATIONS`] = 1000 | a fit converges in under 30 (the default); more only spends time |
//! | scan grid points (α points × γ points) | [`MAX_SCAN_POINTS`] = 1e5 | one simulation each: about 10 minutes on 2 cores for the paper's scenes (the default grid has 1681) |
//! | synthetic sampling interval | [`MIN_STEP_US`] = 1e-3 µs | 1 GHz, beyond any force sensor; the pulse search samples at this interval up to 1e7 µs |
//! | chain length | [`MAX_BEADS`] = 1e6 | manifests allow no more (a simulation holds a few hundred bytes per bead and takes ~0.4 ms per bead) |
//!
//! The checks are functions of this module ([`check_values`], [`check_rtol`],
//! [`check_iterations`], [`check_scan_points`], [`check_step_us`], [`check_beads`]), called by
//! the library's validation: `chain::simulate::Request::try_grid` and
//! `chain::simulate::Simulator::check_request`, the fit's, scan's and synthesis's
//! settings. Each error names what was asked (`what`: a field, or on the command line a flag),
//! the limit and why.

/// The largest chain a manifest may describe, and any request: 1e6 beads (a guard against absurd
/// allocations; a simulation holds a few hundred bytes per bead and takes ~0.4 ms per bead).
/// The manifest reader checks `beads` against it, and [`check_beads`] every other chain length.
pub const MAX_BEADS: usize = 1_000_000;

/// Most values (samples × columns) one simulation may record, or one request may ask for:
/// 1e8, i.e. 800 MB per matrix of `f64` (a simulation with sensitivities holds four). The
/// paper's recordings hold 2800 × 8 = 22 400.
pub const MAX_VALUES: usize = 100_000_000;

/// Smallest integrator relative tolerance: 1e-14. Below it the local error test asks for less
/// than the rounding error of `f64` (2.2e-16 per operation) accumulated over a step, so the
/// step size collapses and the integration never ends. The tightest reference of the tests and
/// benchmarks is 1e-13.
pub const MIN_RTOL: f64 = 1e-14;

/// Most optimiser iterations a fit may be given: 1000. Gauss–Newton converges in under 30 (the
/// default) on every scene of the paper; each iteration costs a simulation with sensitivities
/// per experiment.
pub const MAX_ITERATIONS: u64 = 1000;

/// Most points of a scan's (α, γ) grid: 1e5, one forward simulation each (a few ms on the
/// paper's scenes: about 10 minutes on 2 cores). The default grid is 41 × 41 = 1681.
pub const MAX_SCAN_POINTS: usize = 100_000;

/// Shortest sampling interval of a synthetic recording: 1e-3 µs (1 GHz, beyond any force
/// sensor; a pulse rises in microseconds). The synthesiser's pulse search samples at
/// `min(step, 1 µs)` over horizons up to 1e7 µs.
pub const MIN_STEP_US: f64 = 1e-3;

/// A request beyond one of this module's limits.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LimitError {
    /// More than [`MAX_VALUES`] values.
    #[error(
        "{what} asks for {} samples × {columns} column{} = {} values; at most 1e8 values (800 MB) \
         are allowed: every value is held in memory as an f64",
        count(*samples), if *columns == 1 { "" } else { "s" }, count(*samples * *columns as f64)
    )]
    TooManyValues {
        /// What asked for them (a request, a grid and its step).
        what: String,
        /// Samples asked for (an `f64`: it may exceed any integer).
        samples: f64,
        /// Values per sample (sensors, times the sensitivities, and contacts).
        columns: usize,
    },
    /// A relative tolerance below [`MIN_RTOL`], at or above `max`, or NaN.
    #[error(
        "{what} {} is not allowed (expected a relative tolerance in [1e-14, {max})): below \
         1e-14 the integrator's error test asks for less than f64 rounding and the step size \
         collapses", show(*value)
    )]
    Rtol {
        /// The field (`rtol`, `stiff_rtol`), or on the command line its flag.
        what: String,
        /// The tolerance given.
        value: f64,
        /// The bound it must stay under.
        max: f64,
    },
    /// More than [`MAX_ITERATIONS`] iterations.
    #[error(
        "{what} {value} is not allowed (at most 1000): a fit converges in under 30 iterations \
         (the default); each costs a simulation with sensitivities per experiment"
    )]
    Iterations {
        /// The field (`max_iterations`), or on the command line its flag.
        what: String,
        /// The iterations given.
        value: u64,
    },
    /// More than [`MAX_SCAN_POINTS`] grid points.
    #[error(
        "{what} asks for {} grid points; at most 100000 are allowed: each point is a simulation \
         (the default grid has 41 × 41 = 1681)",
        count(*points)
    )]
    ScanPoints {
        /// What asked for the grid (its fields, or on the command line its flags).
        what: String,
        /// α points × γ points (an `f64`: it may exceed any integer).
        points: f64,
    },
    /// A sampling interval shorter than [`MIN_STEP_US`].
    #[error(
        "{what} {} is not allowed (expected a sampling interval of at least 0.001 µs, 1 GHz, \
         beyond any force sensor)", show(*value)
    )]
    Step {
        /// The field (`step_us`), or on the command line its flag.
        what: String,
        /// The sampling interval given (µs).
        value: f64,
    },
    /// More than [`MAX_BEADS`] beads.
    #[error(
        "{what} {value} is not allowed (at most {MAX_BEADS} beads, as in manifests: a simulation \
         costs about 0.4 ms per bead)"
    )]
    Beads {
        /// The field, or on the command line its flag.
        what: String,
        /// The beads given.
        value: usize,
    },
}

impl LimitError {
    /// What was asked: a field (`rtol`, `step_us`), or on the command line a flag.
    pub fn what(&self) -> &str {
        match self {
            LimitError::TooManyValues { what, .. }
            | LimitError::Rtol { what, .. }
            | LimitError::Iterations { what, .. }
            | LimitError::ScanPoints { what, .. }
            | LimitError::Step { what, .. }
            | LimitError::Beads { what, .. } => what,
        }
    }

    /// The same error about `what` (e.g. a flag instead of a field name).
    pub fn with_what(mut self, new: impl Into<String>) -> Self {
        let new = new.into();
        match &mut self {
            LimitError::TooManyValues { what, .. }
            | LimitError::Rtol { what, .. }
            | LimitError::Iterations { what, .. }
            | LimitError::ScanPoints { what, .. }
            | LimitError::Step { what, .. }
            | LimitError::Beads { what, .. } => *what = new,
        }
        self
    }

    /// The same error named by its command-line flag: `max_iterations` → `--max-iterations`
    /// (a `what` that is not a plain field name is kept).
    pub fn as_flag(self) -> Self {
        let what = self.what();
        if what.bytes().all(|b| b.is_ascii_lowercase() || b == b'_') {
            let flag = format!("--{}", what.replace('_', "-"));
            self.with_what(flag)
        } else {
            self
        }
    }
}

/// A number as the limit messages print it: `{}` between 1e-5 and 1e9, else `1e300`, `1e-9`.
pub fn show(x: f64) -> String {
    let a = x.abs();
    if a == 0.0 || !a.is_finite() || (1e-5..1e9).contains(&a) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// A count as messages print it: whole below 1e9, else `5.000e12`.
fn count(x: f64) -> String {
    if x.is_finite() && x < 1e9 {
        format!("{}", x.round())
    } else {
        format!("{x:.3e}")
    }
}

/// Number of samples of the grid `0, step, …, until` (inclusive where it falls on the grid),
/// as an `f64` (it may exceed any integer; NaN for a NaN input).
pub fn grid_samples(until_us: f64, step_us: f64) -> f64 {
    (until_us / step_us + 1e-9).floor().max(0.0) + 1.0
}

/// `samples × columns` ≤ [`MAX_VALUES`] (and `samples` a number).
pub fn check_values(
    what: impl Into<String>,
    samples: f64,
    columns: usize,
) -> Result<(), LimitError> {
    let values = samples * columns.max(1) as f64;
    if values.is_nan() || values > MAX_VALUES as f64 {
        return Err(LimitError::TooManyValues {
            what: what.into(),
            samples,
            columns,
        });
    }
    Ok(())
}

/// [`MIN_RTOL`] ≤ `value` < `max`.
pub fn check_rtol(what: impl Into<String>, value: f64, max: f64) -> Result<(), LimitError> {
    if value >= MIN_RTOL && value < max {
        Ok(())
    } else {
        Err(LimitError::Rtol {
            what: what.into(),
            value,
            max,
        })
    }
}

/// `value` ≤ [`MAX_ITERATIONS`].
pub fn check_iterations(what: impl Into<String>, value: u64) -> Result<(), LimitError> {
    if value <= MAX_ITERATIONS {
        Ok(())
    } else {
        Err(LimitError::Iterations {
            what: what.into(),
            value,
        })
    }
}

/// `n_alpha × n_gamma` ≤ [`MAX_SCAN_POINTS`].
pub fn check_scan_points(
    what: impl Into<String>,
    n_alpha: usize,
    n_gamma: usize,
) -> Result<(), LimitError> {
    let points = n_alpha as f64 * n_gamma as f64;
    if points <= MAX_SCAN_POINTS as f64 {
        Ok(())
    } else {
        Err(LimitError::ScanPoints {
            what: what.into(),
            points,
        })
    }
}

/// `value` ≥ [`MIN_STEP_US`] (NaN is refused).
pub fn check_step_us(what: impl Into<String>, value: f64) -> Result<(), LimitError> {
    if value >= MIN_STEP_US {
        Ok(())
    } else {
        Err(LimitError::Step {
            what: what.into(),
            value,
        })
    }
}

/// `value` ≤ [`MAX_BEADS`].
pub fn check_beads(what: impl Into<String>, value: usize) -> Result<(), LimitError> {
    if value <= MAX_BEADS {
        Ok(())
    } else {
        Err(LimitError::Beads {
            what: what.into(),
            value,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn at_the_limits() {
        assert!(check_values("x", 1e8, 1).is_ok());
        assert!(check_values("x", 1e8 + 1.0, 1).is_err());
        assert!(check_values("x", f64::NAN, 1).is_err());
        assert!(check_rtol("rtol", 1e-14, 1.0).is_ok());
        assert!(check_rtol("rtol", 9.9e-15, 1.0).is_err());
        assert!(check_rtol("rtol", f64::NAN, 1.0).is_err());
        assert!(check_rtol("rtol", 1.0, 1.0).is_err());
        assert!(check_iterations("n", 1000).is_ok());
        assert!(check_iterations("n", 1001).is_err());
        assert!(check_scan_points("g", 100, 1000).is_ok());
        assert!(check_scan_points("g", 101, 1000).is_err());
        assert!(check_step_us("s", 1e-3).is_ok());
        assert!(check_step_us("s", 9e-4).is_err());
        assert!(check_beads("b", MAX_BEADS).is_ok());
        assert!(check_beads("b", MAX_BEADS + 1).is_err());
        assert_eq!(grid_samples(1.0, 0.2), 6.0);
        let e = check_values("--until-us 1e12 with --step-us 0.2", 5e12, 3).unwrap_err();
        assert!(
            e.to_string().contains("5.000e12 samples × 3 columns"),
            "{e}"
        );
        let e = LimitError::Iterations {
            what: "max_iterations".into(),
            value: 5,
        }
        .as_flag();
        assert_eq!(e.what(), "--max-iterations");
    }
}

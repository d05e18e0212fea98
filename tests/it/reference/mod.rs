//! The reference figures the tests compare with, in one place: the table "Reference figures"
//! of the model document, `docs/model.md` (independent scipy DOP853 solves of the paper's
//! steel chain, printed to the figures given there). Use from a test file with
//! `mod reference;`.
#![allow(dead_code)] // each test file uses some of them

/// The paper's sensor beads.
pub const PAPER_SENSORS: [usize; 8] = [9, 16, 24, 31, 40, 50, 56, 63];

/// `A = E sqrt(2R) / (3 m (1 − ν²))` (mm^-1/2 ms^-2) of the steel, PTFE and brass presets at
/// the paper's radius, printed to 6 significant figures.
pub const A_STEEL: f64 = 342756.0;
pub const A_PTFE: f64 = 10949.2;
pub const A_BRASS: f64 = 176453.0;

/// Undamped steel chain (70 beads, wall, 1.77 m/s, γ = 0), 0.2 µs grid: the bulk contact
/// peak (N), the sensor-40 peak (N) and the wave speed (m/s, from the contact-20 and
/// contact-50 peak times).
pub const UNDAMPED_CONTACT_PEAK_N: f64 = 93.45;
pub const UNDAMPED_SENSOR_PEAK_N: f64 = 66.11;
pub const UNDAMPED_WAVE_SPEED_M_S: f64 = 733.8;

/// Dissipative steel chain (70 beads, wall, 1.77 m/s, (α, γ) = (1.81, −5.58)), 0.2 µs grid:
/// the grid maximum (N, to 0.01 N) and its time (µs, rounded to the µs) at each of
/// [`PAPER_SENSORS`].
pub const DISSIPATIVE_PEAKS_N: [f64; 8] = [51.43, 44.73, 38.53, 34.07, 29.36, 25.15, 23.03, 20.87];
pub const DISSIPATIVE_PEAK_TIMES_US: [f64; 8] =
    [63.0, 111.0, 166.0, 216.0, 281.0, 356.0, 402.0, 456.0];

/// The decay shapes of the dissipation laws (model document, "Dissipation laws"; scipy DOP853,
/// rtol 1e-8): 70 steel beads with a wall, v_imp 1.55 m/s, sensors [`LAW_SENSORS`], 0.2 µs
/// grid from the impact: the grid maximum (N, printed to 0.01 N) of each sensor.
pub const LAW_SENSORS: [usize; 4] = [9, 24, 40, 63];
pub const LAW_IMPACT_VELOCITY_M_S: f64 = 1.55;
/// `laplacian` (α, γ) = (1.74, −4.9).
pub const LAPLACIAN_PEAKS_N: [f64; 4] = [45.80, 35.71, 28.09, 20.61];
/// `contact` (α, γ) = (1.5, −9).
pub const CONTACT_PEAKS_N: [f64; 4] = [43.39, 32.34, 24.09, 16.21];
/// `kuwabara-kono` τ = 0.18 µs.
pub const KUWABARA_KONO_PEAKS_N: [f64; 4] = [46.57, 36.23, 28.01, 19.66];

/// Settings of the finite-difference checks: the sensitivities' run (rtol 1e-12, sensitivities
/// in the error control) and the finite differences' (the reference tolerance), both the exact
/// model — no approximate freezing of quiet beads, whose on/off decisions would put steps into
/// the finite differences (`skipping_matches_full_integration` covers it).
pub fn fd_settings() -> (granfit::SimSettings, granfit::SimSettings) {
    let settings = granfit::SimSettings {
        rtol: 1e-12,
        sensitivities_in_error_control: true,
        quiet_force_rel: 0.0,
        ..Default::default()
    };
    let exact = granfit::SimSettings {
        quiet_force_rel: 0.0,
        ..granfit::SimSettings::reference()
    };
    (settings, exact)
}

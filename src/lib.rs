#![warn(missing_docs)]
//! granfit: fit the dissipation parameters (α, γ) of the dissipative Hertzian chain
//! (Carretero-González et al., "Dissipative Solitary Waves in Granular Crystals") to
//! force recordings of solitary waves in granular chains.
//!
//! Data path, one module per idea: experiment files ([`io`]: manifests, traces, oscilloscope
//! files, sensor calibration, synthesis) → the chain ([`chain`]: scene → model → sensors →
//! simulate, integrated by [`ode`]) → one recording's signal processing ([`signal`]: pulses,
//! peaks, baselines, noise, the sensor RC) → the fit ([`estimate`]: objective, parameters,
//! optimiser, uncertainty, diagnostics, reports) → [`figures`]. The model is described in the
//! model document, `docs/model.md`. Units: g, mm, ms internally (forces in N, speeds in m/s);
//! files carry time in µs.

pub mod chain;
pub mod estimate;
#[cfg(feature = "figures")]
pub mod figures;
pub mod io;
pub mod limits;
pub mod ode;
pub mod options;
pub mod settings;
pub mod signal;

pub use chain::law::{Law, LawParam, Params};
pub use chain::scene::Scene;
pub use chain::simulate::{simulate, Request, SimSettings, Simulation, Simulator};

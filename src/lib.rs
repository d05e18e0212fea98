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
//! files carry time in µs. Every command's options are defined once in [`options`]; the
//! `granfit` binary and the Python package are built on them.
//!
//! Fit the paper's law to a bundled (synthetic) steel experiment, and simulate a chain with
//! the forward sensitivities:
//!
//! ```
//! use granfit::chain::material::Material;
//! use granfit::estimate::{fit_experiment, FitSettings};
//! use granfit::{simulate, LawParam, Params, Request, Scene, SimSettings};
//!
//! let exp = granfit::io::load_manifest("data/paper/steel-01.toml".as_ref())?;
//! let fit = fit_experiment(&exp, &FitSettings::default())?;
//! let alpha = fit.alpha();
//! assert!((alpha.value - 1.81).abs() < 3.0 * alpha.std.unwrap() + 0.01); // made at α = 1.81
//!
//! let scene = Scene::paper(Material::steel(), 20, 1.0); // 20 beads, a wall, 1 m/s
//! let req = Request::grid(vec![10], 150.0, 1.0, true); // bead 10, 0–150 µs, sensitivities
//! let sim = simulate(&scene, Params::new(1.81, -5.58), &req, SimSettings::default())?;
//! assert!(sim.force.max() > 0.0);
//! assert!(sim.dforce_d(LawParam::Gamma).is_some()); // ∂F/∂γ, times × sensors
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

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

//! granfit: fit the dissipation parameters (α, γ) of the dissipative Hertzian chain
//! (Carretero-González et al., "Dissipative Solitary Waves in Granular Crystals") to
//! force recordings of solitary waves in granular chains.
//!
//! Data path, one module per idea: [`scene`] → [`model`] → [`integrator`] → [`sensors`] →
//! [`simulate`]; experiment files in [`experiment`]. Units: g, mm, ms internally (forces in N,
//! speeds in m/s); files carry time in µs.

pub mod experiment;
pub mod figures;
pub mod fit;
pub mod integrator;
pub mod material;
pub mod model;
pub mod objective;
pub mod plot;
pub mod scan;
pub mod scene;
pub mod sensors;
pub mod simulate;
pub mod synth;

pub use model::Params;
pub use scene::Scene;
pub use simulate::{simulate, Request, SimSettings, Simulation, Simulator};

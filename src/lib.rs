//! granfit: fit the dissipation parameters (α, γ) of the dissipative Hertzian chain
//! (Carretero-González et al., "Dissipative Solitary Waves in Granular Crystals") to
//! force recordings of solitary waves in granular chains.
//!
//! Data path, one module per idea: [`scene`] → [`model`] → [`integrator`] → [`sensors`] →
//! [`simulate`]; experiment files in [`experiment`]. Units: g, mm, ms internally (forces in N,
//! speeds in m/s); files carry time in µs.

pub mod figures;
pub mod fit;
pub mod integrator;
pub mod io;
pub mod material;
pub mod model;
pub mod objective;
pub mod scan;
pub mod scene;
pub mod sensors;
pub mod simulate;

// Former paths of the io and figures modules (helper C, issue 8); TODO(merge): remove.
#[doc(hidden)]
pub use figures as plot;
#[doc(hidden)]
pub use io as experiment;
#[doc(hidden)]
pub use io::synth;

pub use model::Params;
pub use scene::Scene;
pub use simulate::{simulate, Request, SimSettings, Simulation, Simulator};

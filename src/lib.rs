//! granfit: fit the dissipation parameters (α, γ) of the dissipative Hertzian chain
//! (Carretero-González et al., "Dissipative Solitary Waves in Granular Crystals") to
//! force recordings of solitary waves in granular chains.
//!
//! Data path, one module per idea: [`scene`] → [`model`] → [`integrator`] → [`sensors`] →
//! [`simulate`]; experiment files in [`experiment`]. Units: g, mm, ms internally (forces in N,
//! speeds in m/s); files carry time in µs.

pub mod estimate;
pub mod figures;
pub mod integrator;
pub mod io;
pub mod material;
pub mod model;
pub mod scene;
pub mod sensors;
pub mod signal;
pub mod simulate;

// Former paths of the io and figures modules (helper C, issue 8); TODO(merge): remove.
#[doc(hidden)]
pub use figures as plot;
#[doc(hidden)]
pub use io as experiment;
#[doc(hidden)]
pub use io::synth;

// Old paths of the estimation side (issue 8), kept until the branches are merged.
#[doc(hidden)]
pub use estimate as fit;
#[doc(hidden)]
pub use estimate::objective;
#[doc(hidden)]
pub use estimate::scan;

pub use model::Params;
pub use scene::Scene;
pub use simulate::{simulate, Request, SimSettings, Simulation, Simulator};

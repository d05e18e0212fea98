//! granfit: fit the dissipation parameters (α, γ) of the dissipative Hertzian chain
//! (Carretero-González et al., "Dissipative Solitary Waves in Granular Crystals") to
//! force recordings of solitary waves in granular chains.
//!
//! Data path, one module per idea: the chain ([`chain`]: scene → model → sensors → simulate)
//! integrated by the ODE solver ([`ode`]); experiment files in [`experiment`]. The model is
//! described in the model document, `docs/model.md`. Units: g, mm, ms internally (forces in N,
//! speeds in m/s); files carry time in µs.

pub mod chain;
pub mod experiment;
pub mod figures;
pub mod fit;
pub mod objective;
pub mod ode;
pub mod plot;
pub mod scan;
pub mod synth;

// Old module paths, kept until the refactor's branches are merged.
#[doc(hidden)]
pub use chain::{material, model, scene, sensors, simulate};
#[doc(hidden)]
pub use ode as integrator;

pub use model::Params;
pub use scene::Scene;
pub use simulate::{simulate, Request, SimSettings, Simulation, Simulator};

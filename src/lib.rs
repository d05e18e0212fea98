//! granfit: fit the dissipation parameters (α, γ) of the dissipative Hertzian chain
//! (Carretero-González et al., "Dissipative Solitary Waves in Granular Crystals") to
//! force recordings of solitary waves in granular chains.
//!
//! Data path, one module per idea: the chain ([`chain`]: scene → model → sensors → simulate)
//! integrated by the ODE solver ([`ode`]); experiment files in [`experiment`]. The model is
//! described in the model document, `docs/model.md`. Units: g, mm, ms internally (forces in N,
//! speeds in m/s); files carry time in µs.

pub mod chain;
pub mod estimate;
pub mod figures;
pub mod io;
pub mod ode;
pub mod signal;

// Former module paths (issue 8); TODO(merge): remove once every branch uses the new ones.
#[doc(hidden)]
pub use chain::{material, model, scene, sensors, simulate};
#[doc(hidden)]
pub use estimate as fit;
#[doc(hidden)]
pub use estimate::objective;
#[doc(hidden)]
pub use estimate::scan;
#[doc(hidden)]
pub use figures as plot;
#[doc(hidden)]
pub use io as experiment;
#[doc(hidden)]
pub use io::synth;
#[doc(hidden)]
pub use ode as integrator;

pub use model::Params;
pub use scene::Scene;
pub use simulate::{simulate, Request, SimSettings, Simulation, Simulator};

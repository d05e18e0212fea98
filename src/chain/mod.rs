//! The granular chain: what is simulated and how (the model document, `docs/model.md`).
//!
//! One idea per module: bead materials and the Hertz stiffness ([`material`]), the scene's
//! geometry ([`scene`]), contact indexing ([`contacts`]), the dissipation laws ([`law`]), the
//! equations of motion with their Jacobian and parameter derivatives ([`model`]), the banded
//! acceleration Jacobian of the stiff regime (`jacobian`), the sensors ([`sensors`]), the static
//! load and equilibrium ([`statics`]), what a simulation records (`request`:
//! [`simulate::Request`]), how it is run (`settings`: [`simulate::SimSettings`]) and why it fails
//! (`error`: [`simulate::SimError`]), the chain as an ODE system over a moving window of beads
//! (`system`), the contact switches and the sensitivities' jumps there (`switches`), and the
//! simulation's entry points ([`simulate`]).

pub mod contacts;
mod error;
mod jacobian;
pub mod law;
pub mod material;
pub mod model;
mod request;
pub mod scene;
pub mod sensors;
mod settings;
pub mod simulate;
pub mod statics;
mod switches;
mod system;

//! Planning an experiment (`docs/model.md` §14): the standard deviations `granfit fit` would
//! report on a recording of a scene that does not exist yet ([`predict()`]), the
//! identifiability of the parameters, the sensors that make a chosen estimate most precise
//! ([`choose_sensors`]) and the precision of a campaign of several velocities and repeats.
//!
//! A prediction simulates the scene once without noise at the assumed law parameters and
//! velocity (recorded at the design's sensors and times, the manifest's stated nuisances kept),
//! builds the fit's own target, parameters and Jacobian there (the same windows, weights, priors
//! and trigger offset as `granfit fit` with the same settings) and evaluates the sandwich with
//! the meat of the noise model ([`crate::estimate::inference::expected`]). A campaign's shots
//! (each velocity `shots` times) are the members of one pooled problem (block-arrow,
//! [`crate::estimate::arrow`]), each with its own nuisances.

//!
//! The rooms: the settings and results ([`types`]), one noise-free simulation per velocity from
//! which every sensor layout is sliced (`shot`), the prediction ([`predict`](mod@predict)),
//! the sensor search and sweep ([`search`]), a whole request ([`run`]) and the JSON document
//! ([`document`]).

pub mod document;
pub mod predict;
pub mod run;
pub mod search;
mod shot;
pub mod types;

pub use document::design_document;
pub use predict::{design_sensors, per_velocity, predict, predict_at};
pub use run::{run_design, DesignRun, SensorSearch};
pub use search::{choose_sensors, sensor_sweep, SensorChoice};
pub use types::{
    DesignSettings, DesignTarget, Identifiability, NoiseModel, PredictedBudget, PredictedParameter,
    Prediction,
};

pub mod experiment;
pub mod integrator;
pub mod material;
pub mod scene;

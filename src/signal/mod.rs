//! Signal processing of one recording, knowing nothing of the model or the fit: where the
//! first pulse is and how high ([`pulse`]), the constant offset before it ([`baseline`]), the
//! white-noise level ([`noise`]), the sampling grid and interpolation stencils the objective
//! records the simulation on ([`grid`]), the piezo sensor's RC high-pass ([`highpass`]), and
//! small statistics ([`stats`]).
//!
//! The definitions (half-rise time, unbiased parabola peak, pre-pulse baseline) are those of
//! the model document, `docs/model.md` (sections "Windows", "Noise" and "Beyond the paper").

pub mod baseline;
pub mod grid;
pub mod highpass;
pub mod noise;
pub mod pulse;
pub mod stats;

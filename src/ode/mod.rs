//! The ODE solver: adaptive embedded Runge–Kutta pairs over a moving window of state blocks.
//!
//! One idea per module: the Butcher tableaux as data ([`tableau`]), the PI step-size controller
//! ([`controller`]), the continuous extension of an accepted step ([`dense`]), the time stepping
//! ([`integrator`]) with its settings and counters ([`settings`]), what the integrator asks of a system, one capability per trait
//! ([`system`]), and the root finder that locates events on the dense output ([`root`]).
//! Nothing here knows about granular chains; [`crate::chain`] supplies the system.

pub mod controller;
pub mod dense;
pub mod integrator;
pub mod root;
pub mod settings;
pub mod system;
pub mod tableau;

pub use controller::PiController;
pub use dense::DenseStep;
pub use integrator::{Integrator, IntegratorError, IntegratorSettings, IntegratorStats, Method};
pub use system::{ActiveWindow, ErrorScales, OdeSystem, Rhs, StateJumps, StepObserver};
pub use tableau::Tableau;

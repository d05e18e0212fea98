//! The ODE solver: adaptive embedded Runge–Kutta pairs over a moving window of state blocks.
//!
//! One idea per module: the Butcher tableaux as data ([`tableau`]), the PI step-size controller
//! ([`controller`]), the continuous extension of an accepted step ([`dense`]), the time stepping
//! ([`integrator`]) with its settings and counters ([`settings`]), what the integrator asks of a system, one capability per trait
//! ([`system`]), and the root finder that locates events on the dense output ([`root`]). For
//! stiff chains, a linearly implicit Rosenbrock–W method ([`rosenbrock`]) with the chain's
//! tridiagonal Jacobian and its stage solves ([`banded`]).
//! Nothing here knows about granular chains; [`crate::chain`] supplies the system.

pub mod banded;
pub mod controller;
pub mod dense;
pub mod integrator;
pub mod root;
pub mod rosenbrock;
pub mod settings;
pub mod system;
pub mod tableau;

pub use banded::{AccelerationJacobian, StageMatrix, TridiagonalJacobian};
pub use controller::PiController;
pub use dense::DenseStep;
pub use integrator::{Integrator, IntegratorError, IntegratorSettings, IntegratorStats, Method};
pub use rosenbrock::{Rosenbrock, RosenbrockTableau, ROS34PW2};
pub use settings::StiffSolver;
pub use system::{ActiveWindow, ErrorScales, OdeSystem, Rhs, StateJumps, StepObserver};
pub use tableau::Tableau;

//! The ODE solver: adaptive one-step methods over a moving window of state blocks.
//!
//! One step loop, several steppers. The loop ([`driver`]) does the adaptive logic once —
//! accept/reject with the PI controller ([`controller`]), the window, state jumps, observation,
//! counters and limits ([`settings`]) — over a [`stepper::Stepper`], which does what differs
//! between methods for one attempted step. The steppers: the explicit embedded Runge–Kutta pairs
//! ([`explicit`], their Butcher tableaux as data in [`tableau`], run by [`integrator`] with an
//! AVX2 build) and, for stiff chains, a linearly implicit Rosenbrock–W method ([`rosenbrock`])
//! with the chain's tridiagonal Jacobian and its stage solves ([`banded`]). Also: the continuous
//! extension of an accepted step ([`dense`]), what the loop asks of a system, one capability per
//! trait ([`system`]), and the root finder that locates events on the dense output ([`root`]).
//! Nothing here knows about granular chains; `chain` supplies the system.

pub mod banded;
pub mod controller;
pub mod dense;
pub mod driver;
pub mod explicit;
pub mod integrator;
pub mod root;
pub mod rosenbrock;
pub mod settings;
pub mod stepper;
pub mod system;
pub mod tableau;

pub use banded::{AccelerationJacobian, StageMatrix, TridiagonalJacobian};
pub use controller::PiController;
pub use dense::DenseStep;
pub use explicit::ExplicitRk;
pub use integrator::{Integrator, IntegratorError, IntegratorSettings, IntegratorStats, Method};
pub use rosenbrock::{Rosenbrock, RosenbrockTableau, RosenbrockW, ROS34PW2};
pub use settings::StiffSolver;
pub use stepper::{Attempt, ErrorControl, Stepper};
pub use system::{ActiveWindow, ErrorScales, OdeSystem, Rhs, StateJumps, StepObserver};
pub use tableau::Tableau;

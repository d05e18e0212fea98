//! The fit itself (`docs/model.md` §7, "Optimiser"): its settings ([`settings`]), the
//! least-squares problem the optimisers see ([`problem`]), the bounded Gauss–Newton step as a
//! box QP ([`qp`], Clarabel), the start search ([`start`]), the optimisers ([`gauss_newton`],
//! default, and [`lbfgs`]) and the runs that choose among their results ([`optimise`]), how a
//! fit ended ([`outcome`]), the model as the sensors read it ([`readout`]), and the driver ([`driver`]) that turns a finished run into a
//! [`FitReport`] ([`report`]).

pub mod driver;
pub mod gauss_newton;
pub mod lbfgs;
pub mod optimise;
pub mod outcome;
pub mod problem;
pub mod qp;
pub mod readout;
pub mod report;
pub mod settings;
pub mod start;

pub use driver::{fit_experiment, fit_experiments, fit_members};
pub use optimise::FALLBACK_COST_RATIO;
pub use outcome::{FitError, FitStatus};
pub use problem::{Evaluator, FitProblem, Member};
pub use readout::{Readout, SensorWindow};
pub use report::FitReport;
pub use settings::{FitSettings, SolverKind, SolverSettings, StartSettings, Structure};

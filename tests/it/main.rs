//! The integration tests, one crate (one link) with a module per subject.

mod common;
mod fit_support;
mod reference;

mod campaign;
mod compare;
mod crystals;
mod design;
mod figures;
mod fit_calibration;
mod fit_cli;
mod fit_objective;
mod fit_recovery;
mod fit_robustness;
mod fit_trigger;
mod lab_figures;
mod law_calibration;
mod laws;
mod limits;
mod loader;
mod loader_fuzz;
mod nuisance_calibration;
mod nuisance_goodness;
mod nuisance_jacobian;
mod nuisance_recovery;
mod options;
mod pooled;
mod posterior;
mod profile;
mod results;
mod scan;
mod scope;
mod simulator;
mod stiff;
mod synth;

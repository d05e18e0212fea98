//! L-BFGS (being written).
use super::problem::FitProblem;
use super::{FitError, FitSettings, FitStatus};
use crate::model::Params;

pub fn run(
    problem: FitProblem,
    start: Params,
    settings: &FitSettings,
) -> Result<(FitProblem, Params, FitStatus, u64), FitError> {
    let _ = (problem, start, settings);
    Err(FitError::Solver("not yet".into()))
}

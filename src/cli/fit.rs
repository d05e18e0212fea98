//! `granfit fit` (being written).

use super::{input_error, Failure};

#[derive(clap::Args)]
pub struct Args {}

pub fn run(_a: Args) -> Result<(), Failure> {
    Err(input_error("granfit fit is not implemented yet"))
}

//! The `granfit` command line: one module per subcommand in `src/cli/`, every flag made from
//! the library's option tables (`granfit::options`).

mod cli;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "granfit",
    version,
    about = "Fit the dissipation (α, γ) of granular chains"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Simulate an experiment's scene at given (α, γ) and write sensor forces as CSV.
    ///
    /// By default the sensors and sample times are those of the manifest's traces file; without
    /// one, give --sensors and --until-us (and optionally --step-us).
    Simulate(cli::simulate::Args),
    /// Write synthetic experiments (manifest + traces CSV + truth file).
    Synth(cli::synth::Args),
    /// Fit (α, γ) to one or more experiments.
    Fit(cli::fit::Args),
    /// Fit experiments and print a Table-I-style table per material.
    Table(cli::table::Args),
    /// Map D(α, γ) and Δ_n(α, γ) on a grid; valleys, their intersection, and the fit beside it.
    Scan(cli::scan::Args),
    /// Write the validation figures of one experiment (SVG and PNG).
    Plot(cli::plot::Args),
    /// Fit every dissipation law to every experiment and rank them (AIC, BIC, Akaike weights).
    Compare(cli::compare::Args),
    /// Profile likelihoods of the law's parameters with calibrated 95 % intervals.
    ///
    /// Each parameter is held on a grid around the fit while every other one (nuisances
    /// included) is re-fitted; the interval is where the profile crosses the threshold that
    /// makes it agree with the sandwich sd for a parabola. The Wald interval is printed beside.
    Profile(cli::profile::Args),
    /// Predict the standard deviations a fit would report before the experiment is recorded.
    ///
    /// At assumed law parameters and a noise model, on the manifest's scene: each parameter's
    /// predicted sd and budget, their correlation and identifiability, the best sensors for an
    /// estimate (--choose-sensors), and a campaign's precision (--velocities, --shots).
    Design(cli::design::Args),
    /// Sample the posterior of the law's parameters and the nuisances with NUTS.
    ///
    /// The likelihood of every recorded sample in the fit's windows under each sensor's AR(1)
    /// noise, the manifest's nuisance priors and the law's (--prior); chains start at the fit.
    /// Prints mean, sd, quantiles, R̂ and ESS beside the Laplace approximation and the fit.
    Sample(cli::sample::Args),
}

fn main() -> ExitCode {
    let result = match Cli::parse().cmd {
        Cmd::Simulate(a) => cli::simulate::run(a),
        Cmd::Synth(a) => cli::synth::run(a),
        Cmd::Fit(a) => cli::fit::run(a),
        Cmd::Table(a) => cli::table::run(a),
        Cmd::Scan(a) => cli::scan::run(a),
        Cmd::Plot(a) => cli::plot::run(a),
        Cmd::Compare(a) => cli::compare::run(a),
        Cmd::Profile(a) => cli::profile::run(a),
        Cmd::Design(a) => cli::design::run(a),
        Cmd::Sample(a) => cli::sample::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("granfit: {}", f.message);
            ExitCode::from(f.code)
        }
    }
}

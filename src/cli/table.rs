//! `granfit table`: fit experiments and print a Table-I-style table per material (material,
//! m, E, ν, α ± sd, γ ± sd over the experiments' joint fits, n; the pooled fit beside it;
//! with `--paper` the paper's per-sensor protocol too), and write it as CSV.
//!
//! Exit codes as `granfit fit`.

use super::fit::{report_errors, FitOptions};
use super::{failure, input_error, same_file, Failure};
use granfit::estimate::batch::BatchOptions;
use granfit::estimate::report::{table_text, write_table_csv};
use std::io::Write;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub fit: FitOptions,
    /// CSV output, in the current folder unless a path is given; never one of the inputs.
    #[arg(long, default_value = "granfit-table.csv")]
    pub csv: PathBuf,
    /// Also run the paper's per-sensor protocol (four sensors per experiment, averaged).
    #[arg(long)]
    pub paper: bool,
    /// Skip the pooled fits (one (α, γ) per material).
    #[arg(long)]
    pub no_pooled: bool,
}

pub fn run(a: Args) -> Result<(), Failure> {
    super::fit::require_alpha_gamma(a.fit.law, true, true)?;
    let settings = a.fit.settings()?;
    let loaded = granfit::io::load_paths(&a.fit.paths);
    // Refuse to overwrite an input before doing any work.
    let given = a.fit.paths.iter().any(|p| same_file(p, &a.csv));
    for (manifest, exp) in &loaded {
        let traces = exp.as_ref().ok().and_then(|e| e.traces_path.as_deref());
        let clash = same_file(manifest, &a.csv) || traces.is_some_and(|t| same_file(t, &a.csv));
        if clash || given {
            return Err(input_error(format!(
                "--csv {} is one of the inputs; granfit never overwrites its inputs",
                a.csv.display()
            )));
        }
    }
    let opts = BatchOptions {
        paper: a.paper,
        pooled: !a.no_pooled,
    };
    let result = a.fit.fit_loaded(loaded, &settings, &opts);
    let rows = result.rows();
    let mut out = table_text(&rows);
    out.push_str(&format!("(CSV: {})\n", a.csv.display()));
    std::io::stdout()
        .write_all(out.as_bytes())
        .map_err(|e| failure(format!("cannot write to stdout: {e}")))?;
    let cannot =
        |e: &dyn std::fmt::Display| failure(format!("cannot write {}: {e}", a.csv.display()));
    let file = std::fs::File::create(&a.csv).map_err(|e| cannot(&e))?;
    write_table_csv(&rows, std::io::BufWriter::new(file)).map_err(|e| cannot(&e))?;
    report_errors(&result)
}

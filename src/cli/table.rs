//! `granfit table`: fit experiments and print a Table-I-style table per material (material,
//! m, E, ν, α ± sd, γ ± sd over the experiments' joint fits, n; the pooled fit beside it;
//! with `--paper` the paper's per-sensor protocol too), and write it as CSV.
//!
//! Exit codes as `granfit fit`.

use super::fit::{fit_with_progress, report_errors};
use super::{failure, input_error, option_failure, same_file, Failure, Opts};
use granfit::estimate::studies::batch::BatchOptions;
use granfit::estimate::studies::table::{table_text, write_table_csv};
use granfit::options::fit::{TableCommand, TABLE_CSV};
use std::io::Write;
use std::path::PathBuf;

/// `granfit table`'s arguments: the manifests and the options of the library's table.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Manifests, or folders of manifests (every *.toml directly inside).
    #[arg(required = true)]
    pub paths: Vec<PathBuf>,
    #[command(flatten)]
    pub options: Opts<TableCommand>,
}

/// Runs `granfit table`.
pub fn run(a: Args) -> Result<(), Failure> {
    let c = a.options.read()?;
    c.check().map_err(option_failure)?;
    let settings = c.fit.settings().map_err(option_failure)?;
    let csv = c.csv.clone().unwrap_or_else(|| PathBuf::from(TABLE_CSV));
    let loaded = granfit::io::load_paths(&a.paths);
    // Refuse to overwrite an input before doing any work.
    let given = a.paths.iter().any(|p| same_file(p, &csv));
    for (manifest, exp) in &loaded {
        let traces = exp.as_ref().ok().and_then(|e| e.traces_path.as_deref());
        let clash = same_file(manifest, &csv) || traces.is_some_and(|t| same_file(t, &csv));
        if clash || given {
            return Err(input_error(format!(
                "--csv {} is one of the inputs; granfit never overwrites its inputs",
                csv.display()
            )));
        }
    }
    let opts = BatchOptions {
        paper: c.paper,
        pooled: !c.no_pooled,
    };
    let result = fit_with_progress(loaded, &settings, &opts, &c.results)?;
    let rows = result.rows();
    let mut out = table_text(&rows);
    out.push_str(&format!("(CSV: {})\n", csv.display()));
    std::io::stdout()
        .write_all(out.as_bytes())
        .map_err(|e| failure(format!("cannot write to stdout: {e}")))?;
    let cannot =
        |e: &dyn std::fmt::Display| failure(format!("cannot write {}: {e}", csv.display()));
    let mut bytes = Vec::new();
    write_table_csv(&rows, &mut bytes).map_err(|e| cannot(&e))?;
    granfit::io::files::write_atomic(&csv, bytes).map_err(|e| cannot(&e))?;
    report_errors(&result)
}

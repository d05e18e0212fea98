//! Subcommands of the `granfit` binary, and the failure type they share.

pub mod fit;
pub mod plot;
pub mod scan;
pub mod simulate;
pub mod synth;
pub mod table;

/// A failure with its exit code: 2 for bad input, 1 for anything else.
pub struct Failure {
    pub code: u8,
    pub message: String,
}

/// Bad input (exit code 2).
pub fn input_error(message: impl Into<String>) -> Failure {
    Failure {
        code: 2,
        message: message.into(),
    }
}

/// Any other failure (exit code 1).
pub fn failure(message: impl Into<String>) -> Failure {
    Failure {
        code: 1,
        message: message.into(),
    }
}

/// Whether two paths name the same file (so that no input is ever overwritten).
pub fn same_file(a: &std::path::Path, b: &std::path::Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}

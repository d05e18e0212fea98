//! Fit benchmarks (being written).
fn main() {}

//! The paper's set-up (Carretero-González et al.): its impact velocities, chain length, sensor
//! beads and Table I fits, which `SynthSpec::paper` and the paper programme build on.

/// The paper's impact velocities (m/s), one per experiment of a material.
pub const PAPER_VELOCITIES: [f64; 10] =
    [1.77, 1.77, 1.55, 1.55, 1.40, 1.40, 1.04, 1.04, 0.79, 0.79];
/// The paper's sensor beads.
pub const PAPER_SENSORS: [usize; 8] = [9, 16, 24, 31, 40, 50, 56, 63];
/// The paper's chain length.
pub const PAPER_BEADS: usize = 70;
/// The paper's Table I fits: (material preset, α, γ).
pub const PAPER_TABLE_I: [(&str, f64, f64); 3] = [
    ("steel", 1.81, -5.58),
    ("ptfe", 1.68, -1.56),
    ("brass", 1.85, -6.84),
];

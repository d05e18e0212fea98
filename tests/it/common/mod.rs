//! Fixtures shared by the integration tests.

/// A valid preset manifest naming `steel-01.csv` beside it.
pub const MANIFEST: &str = r#"name = "steel-01"
material = "steel"
beads = 70
radius_mm = 2.38
wall = true
impact_velocity_m_s = 1.77
traces = "steel-01.csv"
"#;

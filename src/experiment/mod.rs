//! Experiment files: manifest (TOML) + traces (CSV). (Being written.)

//! "Did you mean …?" suggestions for unknown manifest keys and preset names.

/// Levenshtein (edit) distance between two strings, counted in `char`s.
pub use strsim::levenshtein;

/// Common other names people give the keys (lower case), mapped to the key granfit expects.
const ALIASES: &[(&str, &str)] = &[
    ("v", "impact_velocity_m_s"),
    ("v_imp", "impact_velocity_m_s"),
    ("velocity", "impact_velocity_m_s"),
    ("speed", "impact_velocity_m_s"),
    ("impact_speed", "impact_velocity_m_s"),
    ("n", "beads"),
    ("n_beads", "beads"),
    ("r", "radius_mm"),
    ("radius", "radius_mm"),
    ("trace", "traces"),
    ("csv", "traces"),
    ("data", "traces"),
    ("m", "mass_g"),
    ("mass", "mass_g"),
    ("e", "young_gpa"),
    ("young", "young_gpa"),
    ("youngs_modulus", "young_gpa"),
    ("nu", "poisson"),
    ("poisson_ratio", "poisson"),
    ("velocity_sd", "impact_velocity_sd_m_s"),
    ("v_sd", "impact_velocity_sd_m_s"),
    ("sd_velocity", "impact_velocity_sd_m_s"),
    ("rc", "rc_us"),
    ("tau", "rc_us"),
    ("tau_us", "rc_us"),
    ("rc_sd", "rc_sd_us"),
    ("tau_sd_us", "rc_sd_us"),
    ("sensor", "sensors"),
    ("path", "file"),
    ("filename", "file"),
    ("skip", "skip_lines"),
    ("skiprows", "skip_lines"),
    ("skip_rows", "skip_lines"),
    ("sep", "delimiter"),
    ("separator", "delimiter"),
    ("unit", "time_unit"),
    ("time", "time_column"),
    ("channels", "columns"),
    ("calibration", "n_per_v"),
    ("scale", "n_per_v"),
];

/// The candidate closest to `unknown`, if it is close enough to be a plausible typo (or a
/// well-known alias / a prefix of it). Comparison is case-insensitive.
pub fn did_you_mean<'a>(unknown: &str, candidates: &[&'a str]) -> Option<&'a str> {
    let u = unknown.trim().to_lowercase();
    if u.is_empty() {
        return None;
    }
    if let Some((_, target)) = ALIASES.iter().find(|(alias, _)| *alias == u) {
        if let Some(c) = candidates.iter().find(|c| *c == target) {
            return Some(c);
        }
    }
    let mut best: Option<(usize, &'a str)> = None;
    for &c in candidates {
        let cl = c.to_lowercase();
        // Edit distance counting a swap of two neighbours as one edit ("gian" → "gain").
        let d = strsim::osa_distance(&u, &cl);
        let len_c = cl.chars().count();
        let len_u = u.chars().count();
        let close = d <= (len_c / 3).max(1) && d < len_u.max(1);
        let contained = len_u >= 4 && (cl.contains(&u) || u.contains(&cl));
        if (close || contained) && best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, c));
        }
    }
    best.map(|(_, c)| c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distance() {
        assert_eq!(levenshtein("", ""), 0);
        assert_eq!(levenshtein("abc", ""), 3);
        assert_eq!(levenshtein("", "abc"), 3);
        assert_eq!(levenshtein("kitten", "sitting"), 3);
        assert_eq!(levenshtein("wall", "wal"), 1);
        assert_eq!(levenshtein("µs", "us"), 1);
    }

    #[test]
    fn suggestions() {
        let keys = [
            "beads",
            "radius_mm",
            "wall",
            "impact_velocity_m_s",
            "traces",
        ];
        assert_eq!(
            did_you_mean("impact_velocity", &keys),
            Some("impact_velocity_m_s")
        );
        assert_eq!(
            did_you_mean("impact_velocty_m_s", &keys),
            Some("impact_velocity_m_s")
        );
        assert_eq!(did_you_mean("Beads", &keys), Some("beads"));
        assert_eq!(did_you_mean("radius", &keys), Some("radius_mm"));
        assert_eq!(did_you_mean("speed", &keys), Some("impact_velocity_m_s"));
        assert_eq!(did_you_mean("colour", &keys), None);
        assert_eq!(did_you_mean("", &keys), None);
        assert_eq!(did_you_mean("wlal", &keys), Some("wall"));
    }
}

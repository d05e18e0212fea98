//! Reproducible random streams: one [`StdRng`](rand::rngs::StdRng) seed per experiment,
//! random-stream tag and sensor bead, so that the same seed gives the same bytes and switching
//! on one effect (a gain error) does not change another's draws (the noise).

/// SplitMix64's output function: a bijective 64-bit mixer.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Tag of the per-sensor gain-and-baseline stream.
pub const STREAM_CALIBRATION: u64 = 1;
/// Tag of the per-sensor noise stream.
pub const STREAM_NOISE: u64 = 2;

/// The seed of random stream `tag` of sensor `bead` in an experiment seeded with `seed`.
pub fn stream_seed(seed: u64, tag: u64, bead: usize) -> u64 {
    mix(mix(mix(seed) ^ tag) ^ bead as u64)
}

/// A per-experiment seed from a base seed and the experiment's name (FNV-1a of the name,
/// mixed with the base): the paper programme's seeds. Kept below 2^53 so that any JSON reader
/// reads the truth file's seed exactly.
pub fn seed_from_name(base: u64, name: &str) -> u64 {
    let mut h: u64 = 0xCBF2_9CE4_8422_2325;
    for b in name.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01B3);
    }
    mix(h ^ mix(base)) >> 11
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_differ() {
        assert_ne!(seed_from_name(1, "steel-01"), seed_from_name(1, "steel-02"));
        assert_ne!(seed_from_name(1, "steel-01"), seed_from_name(2, "steel-01"));
        assert_ne!(
            stream_seed(1, STREAM_NOISE, 9),
            stream_seed(1, STREAM_NOISE, 16)
        );
        assert_ne!(
            stream_seed(1, STREAM_NOISE, 9),
            stream_seed(1, STREAM_CALIBRATION, 9)
        );
    }
}

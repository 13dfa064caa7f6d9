//! Seeded random number generation.
//!
//! No component of mgail draws from global or thread-local state: each gets
//! its own [`SeededRng`], made from the run's seed and a purpose, and passed
//! down explicitly. Same seed, same machine, same numbers.

use rand::SeedableRng;

/// The generator used throughout mgail: PCG-64 (XSL-RR 128/64), small,
/// fast, serialisable for checkpoints, and portable across platforms.
pub type SeededRng = rand_pcg::Pcg64;

/// A generator for `seed`.
pub fn from_seed(seed: u64) -> SeededRng {
    SeededRng::seed_from_u64(seed)
}

/// An independent generator for one purpose (a worker, a data source, an
/// evaluation environment) derived from the run's `seed`; different
/// `stream`s give unrelated sequences.
pub fn derive(seed: u64, stream: u64) -> SeededRng {
    // SplitMix64 finaliser of (seed, stream): neighbouring seeds and streams
    // land far apart in PCG's state space.
    let mut z = seed ^ stream.wrapping_mul(0x9E37_79B9_7F4A_7C15).wrapping_add(0xD1B5_4A32_D192_ED03);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    SeededRng::seed_from_u64(z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn same_seed_same_numbers_and_streams_differ() {
        let a: Vec<u64> = (0..4)
            .map({
                let mut g = from_seed(7);
                move |_| g.next_u64()
            })
            .collect();
        let b: Vec<u64> = (0..4)
            .map({
                let mut g = from_seed(7);
                move |_| g.next_u64()
            })
            .collect();
        assert_eq!(a, b);
        let s0 = derive(7, 0).next_u64();
        let s1 = derive(7, 1).next_u64();
        let t0 = derive(8, 0).next_u64();
        assert_ne!(s0, s1);
        assert_ne!(s0, t0);
    }
}

//! The optimiser's random numbers: SplitMix64 (Steele, Lea and Flood 2014), the generator the
//! sweep's Latin hypercube uses. One stream, drawn in a fixed order, so a seed gives the same run
//! on any thread count; its whole state is one `u64`, saved with each generation for `--resume`.

use serde::{Deserialize, Serialize};

/// Deterministic 64-bit generator (SplitMix64): stable across platforms and crate versions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SplitMix(pub u64);

impl SplitMix {
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1) with 53 random bits.
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform integer in [0, n) (n ≥ 1; the bias of the multiply-shift is below 2⁻³²).
    pub fn below(&mut self, n: usize) -> usize {
        (((self.next_u64() >> 32) * n as u64) >> 32) as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// SplitMix64 reference values (seed 0; Vigna's splitmix64.c).
    #[test]
    fn matches_reference_stream() {
        let mut g = SplitMix(0);
        assert_eq!(g.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(g.next_u64(), 0x6E78_9E6A_A1B9_65F4);
    }

    #[test]
    fn below_stays_in_range() {
        let mut g = SplitMix(7);
        let mut seen = [0usize; 5];
        for _ in 0..5000 {
            seen[g.below(5)] += 1;
        }
        // 1000 expected per bin; 5 sigma ≈ 140.
        assert!(seen.iter().all(|&c| (860..1140).contains(&c)), "{seen:?}");
    }
}

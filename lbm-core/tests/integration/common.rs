//! Shared helpers of the lbm-core integration tests.

#![allow(dead_code)]

use lbm_core::{Lattice, Populations, Real};

/// SplitMix64: a small deterministic generator, so failures reproduce from the proptest seed.
pub struct Rng(pub u64);

impl Rng {
    /// Uniform in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Near-equilibrium random populations: w_i (1 + amplitude * noise), all positive.
pub fn random_state<L: Lattice, T: Real>(p: &mut Populations<L, T>, seed: u64, amplitude: f64) {
    let mut rng = Rng(seed);
    let g = *p.grid();
    for z in 0..g.nz() {
        for y in 0..g.ny() {
            for x in 0..g.nx() {
                for i in 0..L::Q {
                    let v = L::W[i] * (1.0 + amplitude * (2.0 * rng.next_f64() - 1.0));
                    p.set(i, x, y, z, T::c(v));
                }
            }
        }
    }
}

/// Largest absolute difference between two population sets over the interior.
pub fn max_difference<L: Lattice, T: Real>(a: &Populations<L, T>, b: &Populations<L, T>) -> f64 {
    let g = *a.grid();
    let mut worst = 0.0f64;
    for z in 0..g.nz() {
        for y in 0..g.ny() {
            for x in 0..g.nx() {
                for i in 0..L::Q {
                    worst = worst.max((a.get(i, x, y, z).f64() - b.get(i, x, y, z).f64()).abs());
                }
            }
        }
    }
    worst
}

//! The one random generator of the tests: xorshift64* (Marsaglia's xorshift with shifts 12,
//! 25, 27 and Vigna's multiplier), small, deterministic and dependency-free, so that every
//! failure reproduces from its seed.
//!
//! This file serves two crates: the integration suite (`tests/suite/support/mod.rs`) and the
//! library's unit tests, which include it with `#[path]` from `src/testing.rs`. It therefore
//! uses nothing but `core`, and nothing from either crate.
#![allow(dead_code)]

/// xorshift64* generator. The seed must not be 0 (0 is a fixed point of the state update).
#[derive(Debug, Clone)]
pub struct Rng(pub u64);

impl Rng {
    /// The next 64-bit output.
    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// A uniform number in [0, 1) from the top 53 bits of the next output.
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// A uniform number in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// An index in 0..n (0 when n is 0).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n.max(1) as u64) as usize
    }

    /// `n` bytes, each the top byte of the next output.
    pub fn bytes(&mut self, n: usize) -> Vec<u8> {
        (0..n).map(|_| (self.next_u64() >> 56) as u8).collect()
    }
}

//! Seeded sensor noise: xorshift64* and Box–Muller.
//!
//! Our own twenty lines rather than a crate: the simulator's runs must replay bit for bit
//! across builds, and a random-number crate is free to change its stream between versions
//! (rand has done so); a generator written down here cannot change under us.

/// xorshift64* (Vigna 2016): 64-bit state, period 2⁶⁴ − 1, good enough for sensor noise.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct XorShift64Star {
    state: u64,
}

impl XorShift64Star {
    /// A generator from `seed`; seed 0 (a fixed point of xorshift) is replaced by a constant.
    pub fn new(seed: u64) -> Self {
        Self {
            state: if seed == 0 { 0x9E37_79B9_7F4A_7C15 } else { seed },
        }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let mut x = self.state;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.state = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// Uniform in (0, 1]: the top 53 bits, shifted off zero so a logarithm of it is finite.
    pub fn next_unit(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 1.0) * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal (Box–Muller; one of the pair is discarded for simplicity).
    pub fn next_gaussian(&mut self) -> f64 {
        let u1 = self.next_unit();
        let u2 = self.next_unit();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_stream_and_plausible_moments() {
        let mut a = XorShift64Star::new(7);
        let mut b = XorShift64Star::new(7);
        let mut c = XorShift64Star::new(8);
        let (mut sum, mut sum_squares, mut differs) = (0.0, 0.0, false);
        for _ in 0..20_000 {
            let x = a.next_gaussian();
            assert_eq!(x.to_bits(), b.next_gaussian().to_bits());
            differs |= x != c.next_gaussian();
            assert!(x.is_finite());
            sum += x;
            sum_squares += x * x;
        }
        let mean = sum / 20_000.0;
        let variance = sum_squares / 20_000.0 - mean * mean;
        assert!(mean.abs() < 0.05, "mean {mean}");
        assert!((variance - 1.0).abs() < 0.05, "variance {variance}");
        assert!(differs);
        assert_ne!(XorShift64Star::new(0).next_u64(), 0);
    }
}

//! Stage 6: entropy.
//!
//! Normalised Shannon entropy H = -sum p_i log p_i / log 256 of the 256-bin histogram of the
//! blurred 8-bit linear Y of the **whole** image (transparent pixels excluded), in [0, 1]:
//! 0 for a constant image, 1 for an image whose 256 levels are equally frequent. Over the
//! stencil alone it would be about 0.85 for almost every image (field measurements), which
//! would make the setup selector degenerate.

// The items the criterion benches time (`__bench`, feature `bench`) are public there only.
#![cfg_attr(not(feature = "bench"), allow(unreachable_pub))]

/// Normalised Shannon entropy of a histogram with `hist.len()` bins (0 for an empty one).
pub fn normalised_entropy(hist: &[u64]) -> f64 {
    let total: u64 = hist.iter().sum();
    if total == 0 || hist.len() < 2 {
        return 0.0;
    }
    let n = total as f64;
    let h: f64 = hist
        .iter()
        .filter(|&&c| c > 0)
        .map(|&c| {
            let p = c as f64 / n;
            -p * p.ln()
        })
        .sum();
    (h / (hist.len() as f64).ln()).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_uniform_and_two_level() {
        let mut h = [0u64; 256];
        h[77] = 1000;
        assert_eq!(normalised_entropy(&h), 0.0);
        let u = [13u64; 256];
        assert!((normalised_entropy(&u) - 1.0).abs() < 1e-12);
        // Two equal levels: 1 bit of 8.
        let mut t = [0u64; 256];
        t[10] = 50;
        t[200] = 50;
        assert!((normalised_entropy(&t) - 0.125).abs() < 1e-12);
        // Unequal (asymmetric) split: H(0.25) bits / 8.
        t[10] = 25;
        t[200] = 75;
        let bits = -(0.25f64 * 0.25f64.log2() + 0.75 * 0.75f64.log2());
        assert!((normalised_entropy(&t) - bits / 8.0).abs() < 1e-12);
        assert_eq!(normalised_entropy(&[0u64; 256]), 0.0);
    }
}

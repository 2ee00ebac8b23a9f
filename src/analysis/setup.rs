//! Stage 9: lighting setup selector and its parameters.
//!
//! The paper: cross keys when entropy > 0.65 (low contrast), three-point "otherwise, when the
//! entropy is less or equal to 0.6", with the key/fill ratio mapped linearly and inversely from
//! entropy [0, 1] to [5, 0.5]: `key_fill_ratio = 5 - 4.5 x entropy`.
//!
//! The band (0.6, 0.65] is left open by the paper. Reading: "Otherwise" covers everything that
//! is not > 0.65, so a still in the band is **three-point**; 0.6 is the lower edge of a
//! hysteresis band used by video: from three-point the selector switches to cross keys only
//! when entropy > 0.65, and from cross keys back to three-point only when entropy <= 0.6, so
//! frames whose entropy wanders inside the band do not flicker between setups.

use crate::protocol::Setup;

/// Cross keys when entropy is above this.
pub const CROSS_KEYS_ABOVE: f64 = 0.65;
/// Back from cross keys to three-point when entropy is at or below this (video hysteresis).
pub const THREE_POINT_AT_OR_BELOW: f64 = 0.6;

/// Key/fill ratio of the three-point setup: 5 - 4.5 x entropy (entropy clamped to [0, 1];
/// a non-finite entropy counts as 1, the most cautious ratio 0.5).
pub fn key_fill_ratio(entropy: f64) -> f64 {
    let e = if entropy.is_finite() {
        entropy.clamp(0.0, 1.0)
    } else {
        1.0
    };
    5.0 - 4.5 * e
}

/// Chooses the setup. `previous = None` for stills; for video, the setup chosen for the
/// previous frame of the same shot, which gives hysteresis in (0.6, 0.65].
pub fn select(entropy: f64, previous: Option<&Setup>) -> Setup {
    let cross = match previous {
        Some(Setup::CrossKeys) => entropy.is_nan() || entropy > THREE_POINT_AT_OR_BELOW,
        Some(Setup::ThreePoint { .. }) | None => entropy > CROSS_KEYS_ABOVE,
    };
    if cross {
        Setup::CrossKeys
    } else {
        Setup::ThreePoint {
            key_fill_ratio: key_fill_ratio(entropy),
        }
    }
}

#[cfg(test)]
#[path = "setup_tests.rs"]
mod setup_tests;

#[cfg(test)]
mod tests {
    use super::*;

    fn is_cross(s: Setup) -> bool {
        matches!(s, Setup::CrossKeys)
    }

    #[test]
    fn ratio_maps_zero_to_five_and_one_to_half() {
        assert_eq!(key_fill_ratio(0.0), 5.0);
        assert_eq!(key_fill_ratio(1.0), 0.5);
        assert!((key_fill_ratio(0.2) - 4.1).abs() < 1e-12);
        assert_eq!(key_fill_ratio(-3.0), 5.0);
        assert_eq!(key_fill_ratio(7.0), 0.5);
        assert_eq!(key_fill_ratio(f64::NAN), 0.5);
    }

    #[test]
    fn stills_use_the_upper_edge() {
        assert!(!is_cross(select(0.3, None)));
        assert_eq!(
            select(0.3, None),
            Setup::ThreePoint {
                key_fill_ratio: 5.0 - 4.5 * 0.3
            }
        );
        assert!(!is_cross(select(0.6, None)));
        assert!(!is_cross(select(0.62, None)));
        assert!(!is_cross(select(0.65, None)));
        assert!(is_cross(select(0.6501, None)));
        assert!(is_cross(select(0.9, None)));
    }

    #[test]
    fn video_hysteresis_in_the_band() {
        let tp = Setup::ThreePoint {
            key_fill_ratio: 2.0,
        };
        let ck = Setup::CrossKeys;
        // From three-point: stay until above 0.65.
        assert!(!is_cross(select(0.63, Some(&tp))));
        assert!(!is_cross(select(0.65, Some(&tp))));
        assert!(is_cross(select(0.66, Some(&tp))));
        // From cross keys: stay in the band, leave at or below 0.6.
        assert!(is_cross(select(0.63, Some(&ck))));
        assert!(is_cross(select(0.6001, Some(&ck))));
        assert!(!is_cross(select(0.6, Some(&ck))));
        assert!(!is_cross(select(0.2, Some(&ck))));
        // A trajectory through the band switches once each way.
        let mut prev = tp;
        let mut switches = 0;
        for e in [
            0.55, 0.62, 0.64, 0.66, 0.63, 0.61, 0.62, 0.64, 0.6, 0.62, 0.64,
        ] {
            let s = select(e, Some(&prev));
            if is_cross(s) != is_cross(prev) {
                switches += 1;
            }
            prev = s;
        }
        assert_eq!(switches, 2);
        assert!(!is_cross(prev));
    }
}

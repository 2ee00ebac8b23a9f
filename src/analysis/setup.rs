//! Stage 9: lighting setup selector and its parameters. The one place of this rule: stills
//! call [`select`] with no history, the video track ([`crate::video::track`]) with the
//! previous frame's setup.
//!
//! The paper: cross keys when entropy > 0.65 (low contrast), three-point "otherwise, when the
//! entropy is less or equal to 0.6", with the key/fill ratio mapped linearly and inversely from
//! entropy [0, 1] to [5, 0.5]: `key_fill_ratio = 5 - 4.5 x entropy`.
//!
//! The band (0.6, 0.65] is left open by the paper. Reading:
//! - **No history** (a still, or the first frame of a shot): "Otherwise" covers everything
//!   that is not > 0.65, so the band is **three-point**.
//! - **With history** (the frames of a shot, in time order), the band is a hysteresis band:
//!   the previous setup is **held** inside it. From three-point the selector switches to
//!   cross keys only when entropy > 0.65, and from cross keys back to three-point only when
//!   entropy <= 0.6, so frames whose entropy wanders inside the band do not flicker between
//!   setups. A held three-point setup takes the ratio of the current entropy.
//!
//! A non-finite entropy is no evidence of contrast: it holds cross keys, and is otherwise
//! three-point with the most cautious ratio, 0.5.

use crate::protocol::Setup;

/// Cross keys when entropy is above this.
pub(crate) const CROSS_KEYS_ABOVE: f64 = 0.65;
/// Back from cross keys to three-point when entropy is at or below this (the lower edge of
/// the hysteresis band).
pub(crate) const THREE_POINT_AT_OR_BELOW: f64 = 0.6;

/// Key/fill ratio of the three-point setup: 5 - 4.5 x entropy (entropy clamped to [0, 1];
/// a non-finite entropy counts as 1, the most cautious ratio 0.5).
pub(crate) fn key_fill_ratio(entropy: f64) -> f64 {
    let e = if entropy.is_finite() {
        entropy.clamp(0.0, 1.0)
    } else {
        1.0
    };
    5.0 - 4.5 * e
}

/// Chooses the setup for `entropy`. `previous = None` for stills (and the first frame of a
/// shot): three-point up to 0.65. For the frames of a shot, `previous` is the setup chosen
/// for the frame before, which is held inside the band (0.6, 0.65].
pub(crate) fn select(entropy: f64, previous: Option<&Setup>) -> Setup {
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

    /// The setups of a sequence of entropies, each frame selected with the one before.
    fn track(entropies: &[f64]) -> Vec<bool> {
        let mut previous: Option<Setup> = None;
        entropies
            .iter()
            .map(|&e| {
                let s = select(e, previous.as_ref());
                previous = Some(s);
                is_cross(s)
            })
            .collect()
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
    fn a_still_in_the_band_is_three_point() {
        assert_eq!(
            select(0.3, None),
            Setup::ThreePoint {
                key_fill_ratio: 5.0 - 4.5 * 0.3
            }
        );
        assert!(!is_cross(select(0.6, None)));
        // Inside the band: three-point, with the ratio of its entropy.
        for e in [0.6001, 0.62, 0.64, 0.65] {
            assert_eq!(
                select(e, None),
                Setup::ThreePoint {
                    key_fill_ratio: 5.0 - 4.5 * e
                },
                "{e}"
            );
        }
        assert!(is_cross(select(0.6501, None)));
        assert!(is_cross(select(0.9, None)));
        assert!(!is_cross(select(f64::NAN, None)));
    }

    #[test]
    fn the_band_holds_the_previous_setup() {
        let tp = Setup::ThreePoint {
            key_fill_ratio: 2.0,
        };
        let ck = Setup::CrossKeys;
        // From three-point: held in the band (with the current entropy's ratio), left above
        // 0.65.
        assert_eq!(
            select(0.63, Some(&tp)),
            Setup::ThreePoint {
                key_fill_ratio: 5.0 - 4.5 * 0.63
            }
        );
        assert!(!is_cross(select(0.65, Some(&tp))));
        assert!(is_cross(select(0.66, Some(&tp))));
        // From cross keys: held in the band, left at or below 0.6.
        assert!(is_cross(select(0.63, Some(&ck))));
        assert!(is_cross(select(0.6001, Some(&ck))));
        assert!(!is_cross(select(0.6, Some(&ck))));
        assert!(!is_cross(select(0.2, Some(&ck))));
        assert!(is_cross(select(f64::NAN, Some(&ck))));
    }

    #[test]
    fn a_track_entering_the_band_from_below_stays_three_point() {
        let kinds = track(&[0.4, 0.55, 0.61, 0.64, 0.62, 0.65, 0.63]);
        assert!(kinds.iter().all(|c| !c), "{kinds:?}");
    }

    #[test]
    fn a_track_entering_the_band_from_above_stays_cross_keys() {
        let kinds = track(&[0.9, 0.7, 0.64, 0.61, 0.63, 0.6001, 0.62]);
        assert!(kinds.iter().all(|c| *c), "{kinds:?}");
        // The same entropies as a first frame (no history) would be three-point.
        assert!(!is_cross(select(0.64, None)));
    }

    #[test]
    fn a_track_crossing_the_band_switches_once_each_way() {
        let entropies = [
            0.55, 0.62, 0.64, 0.66, 0.63, 0.61, 0.62, 0.64, 0.6, 0.62, 0.64,
        ];
        let kinds = track(&entropies);
        assert_eq!(
            kinds,
            [false, false, false, true, true, true, true, true, false, false, false]
        );
        // Straight across in one step, both ways.
        assert_eq!(track(&[0.5, 0.7, 0.5]), [false, true, false]);
    }
}

//! Storyboard values derived from the geometry when a scene does not state them
//! (documented with tables in `docs/scene.md`).
//!
//! * **Camera distance** (0 = extreme long shot ... 100 = extreme close-up): the frame
//!   height at the character, `H = 2 d tan(yfov / 2)` with `d` the camera-to-character
//!   distance along the view axis, is divided by the character's height `h`. The ratio
//!   `r = H / h` is mapped through [`SHOT_SIZES`]: each shot size has a typical ratio at the
//!   centre of its term (the seven terms sit at 0, 16.7, ..., 100), and the value is
//!   interpolated linearly in `ln r` between neighbouring centres, clamped at both ends.
//! * **Point of view** (0 = bird view ... 100 = worm view): the camera's pitch `p` (the
//!   angle of its view direction above the horizontal, −90° looking straight down, +90°
//!   straight up) maps linearly: `pov = (p + 90) / 180 × 100`. Eye level (horizontal) is 50,
//!   high angle (45° down) 25, low angle (45° up) 75.

use super::{Body, Camera};

/// A shot size of the decision FIS's camera-distance input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShotSize {
    /// Name as the scene XML accepts it (`shotSize="medium-shot"`).
    pub name: &'static str,
    /// Value on the 0-100 camera-distance scale (centre of the term).
    pub value: f64,
    /// Typical frame height divided by the character's height.
    pub frame_ratio: f64,
}

/// The seven shot sizes, from extreme long shot (0) to extreme close-up (100).
/// Frame ratios: a standing figure fills about a quarter of an extreme long shot (4 heights
/// of frame), the whole body with room in a long shot (1.5), knees up in a medium long
/// shot (0.7), waist up in a medium shot (0.42), head and shoulders in a close-up (0.23),
/// the face in a big close-up (0.13), a detail such as the eyes in an extreme close-up
/// (0.07, below 0.1 of the figure).
pub const SHOT_SIZES: [ShotSize; 7] = [
    ShotSize {
        name: "extreme-long-shot",
        value: 0.0,
        frame_ratio: 4.0,
    },
    ShotSize {
        name: "long-shot",
        value: 100.0 / 6.0,
        frame_ratio: 1.5,
    },
    ShotSize {
        name: "medium-long-shot",
        value: 200.0 / 6.0,
        frame_ratio: 0.7,
    },
    ShotSize {
        name: "medium-shot",
        value: 50.0,
        frame_ratio: 0.42,
    },
    ShotSize {
        name: "close-up",
        value: 400.0 / 6.0,
        frame_ratio: 0.23,
    },
    ShotSize {
        name: "big-close-up",
        value: 500.0 / 6.0,
        frame_ratio: 0.13,
    },
    ShotSize {
        name: "extreme-close-up",
        value: 100.0,
        frame_ratio: 0.07,
    },
];

/// The value of a shot size name (`"close-up"`, case-insensitive, `_` or `-` or space).
pub fn shot_size_value(name: &str) -> Option<f64> {
    let norm: String = name
        .trim()
        .chars()
        .map(|c| match c {
            '_' | ' ' => '-',
            c => c.to_ascii_lowercase(),
        })
        .collect();
    SHOT_SIZES.iter().find(|s| s.name == norm).map(|s| s.value)
}

/// The nearest shot size's name for a camera-distance value.
pub fn shot_size_name(value: f64) -> &'static str {
    let mut best = SHOT_SIZES[0];
    for s in SHOT_SIZES {
        if (s.value - value).abs() < (best.value - value).abs() {
            best = s;
        }
    }
    best.name
}

/// Camera distance (0-100) for a frame ratio `r` = frame height at the subject / subject
/// height.
pub fn camera_distance_from_ratio(r: f64) -> f64 {
    let first = SHOT_SIZES[0];
    let last = SHOT_SIZES[SHOT_SIZES.len() - 1];
    if r.is_nan() || r >= first.frame_ratio {
        return first.value;
    }
    if r <= last.frame_ratio {
        return last.value;
    }
    let lr = r.ln();
    for pair in SHOT_SIZES.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        if r <= a.frame_ratio && r >= b.frame_ratio {
            let (la, lb) = (a.frame_ratio.ln(), b.frame_ratio.ln());
            let t = (la - lr) / (la - lb);
            return a.value + t * (b.value - a.value);
        }
    }
    last.value
}

/// Camera distance (0-100) of `character` seen through `camera` (see the module doc).
/// The distance is measured along the camera's view axis; a character behind the camera,
/// or at it, counts as filling the frame (extreme close-up).
pub fn camera_distance_from_geometry(camera: &Camera, character: &Body) -> f64 {
    let along = (character.position - camera.position).dot(camera.rotation.forward());
    let height = character.bounds().size().y;
    if height <= 0.0 {
        // A flat character has no height to compare with: use the distance in metres
        // against a 1.7 m figure.
        return camera_distance_from_ratio(frame_height(camera, along) / 1.7);
    }
    camera_distance_from_ratio(frame_height(camera, along) / height)
}

fn frame_height(camera: &Camera, along: f64) -> f64 {
    2.0 * along.max(0.0) * (camera.yfov.to_radians() * 0.5).tan()
}

/// Point of view (0-100) from the camera's pitch (see the module doc).
pub fn point_of_view_from_pitch(camera: &Camera) -> f64 {
    let f = camera.rotation.forward().normalized();
    let pitch = f.y.clamp(-1.0, 1.0).asin().to_degrees();
    ((pitch + 90.0) / 180.0 * 100.0).clamp(0.0, 100.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::common::geometry::{Quat, Vec3};
    use crate::scene::ObjectKind;

    fn camera(position: Vec3, forward: Vec3, yfov: f64) -> Camera {
        Camera {
            name: "cam_test".into(),
            position,
            rotation: Quat::look_rotation(forward, Vec3::Y),
            yfov,
            active: true,
        }
    }

    fn figure(position: Vec3, height: f64) -> Body {
        Body {
            name: "char_test".into(),
            kind: ObjectKind::Character,
            position,
            rotation: Quat::IDENTITY,
            dimension: Vec3::new(0.5, height, 0.3),
            surface: None,
            emotion: None,
        }
    }

    #[test]
    fn shot_size_anchors_are_hit_exactly() {
        for s in SHOT_SIZES {
            assert!((camera_distance_from_ratio(s.frame_ratio) - s.value).abs() < 1e-9);
            assert_eq!(shot_size_value(s.name), Some(s.value));
            assert_eq!(shot_size_name(s.value), s.name);
        }
        assert_eq!(shot_size_value("Close Up"), Some(400.0 / 6.0));
        assert_eq!(shot_size_value("wide"), None);
        assert_eq!(camera_distance_from_ratio(0.01), 100.0);
        assert_eq!(camera_distance_from_ratio(50.0), 0.0);
    }

    #[test]
    fn medium_shot_from_geometry() {
        // yfov 60: H = 2 d tan 30 = 1.1547 d. A 1.8 m figure in a medium shot (r = 0.42)
        // needs H = 0.756 m, so d = 0.6547 m.
        let h = 1.8;
        let d = 0.42 * h / (2.0 * (30f64).to_radians().tan());
        let ch = figure(Vec3::new(1.0, 0.9, -2.0), h);
        // Camera at distance d in front of the character, looking along -X.
        let cam = camera(
            ch.position + Vec3::new(d, 0.0, 0.0),
            Vec3::new(-1.0, 0.0, 0.0),
            60.0,
        );
        assert!((camera_distance_from_geometry(&cam, &ch) - 50.0).abs() < 1e-9);
    }

    #[test]
    fn camera_distance_falls_as_the_camera_backs_off() {
        let ch = figure(Vec3::new(0.0, 0.85, 0.0), 1.7);
        let mut last = f64::INFINITY;
        for d in [0.2, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0] {
            let cam = camera(Vec3::new(0.0, 0.85, d), -Vec3::Z, 45.0);
            let v = camera_distance_from_geometry(&cam, &ch);
            assert!(v < last, "d = {d}: {v} !< {last}");
            last = v;
        }
        assert_eq!(last, 0.0);
        // Behind the camera: fills the frame.
        let cam = camera(Vec3::new(0.0, 0.85, -1.0), -Vec3::Z, 45.0);
        assert_eq!(camera_distance_from_geometry(&cam, &ch), 100.0);
        // A wider lens at the same distance frames a longer shot.
        let narrow = camera(Vec3::new(0.0, 0.85, 3.0), -Vec3::Z, 20.0);
        let wide = camera(Vec3::new(0.0, 0.85, 3.0), -Vec3::Z, 80.0);
        assert!(
            camera_distance_from_geometry(&narrow, &ch) > camera_distance_from_geometry(&wide, &ch)
        );
    }

    #[test]
    fn point_of_view_follows_pitch() {
        let p = Vec3::new(0.0, 2.0, 5.0);
        let down = camera(p, Vec3::new(0.0, -1.0, 0.0), 60.0);
        let up = camera(p, Vec3::new(0.0, 1.0, 0.0), 60.0);
        let level = camera(p, Vec3::new(1.0, 0.0, -1.0), 60.0);
        let high = camera(p, Vec3::new(0.0, -1.0, -1.0), 60.0);
        let low = camera(p, Vec3::new(-1.0, 1.0, 0.0), 60.0);
        assert!(point_of_view_from_pitch(&down).abs() < 1e-9);
        assert!((point_of_view_from_pitch(&up) - 100.0).abs() < 1e-9);
        assert!((point_of_view_from_pitch(&level) - 50.0).abs() < 1e-9);
        assert!((point_of_view_from_pitch(&high) - 25.0).abs() < 1e-9);
        assert!((point_of_view_from_pitch(&low) - 75.0).abs() < 1e-9);
    }
}

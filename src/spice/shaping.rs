//! The reference's setup shapes the rig: ideal light directions from theta, beta and the
//! setup (three-point or cross keys), relative weights from the key/fill ratio, and light
//! colours from the analysis's average colour and hues. `docs/placement.md` has the table.
//!
//! Directions are built in the **camera frame at the target**: `c` points from the target to
//! the camera, `r` is the camera's right and `u` its up, both made orthogonal to `c`. Image
//! direction theta (0 = from the right, 90 = from the top, counter-clockwise, as the
//! analyser writes it) is `cos(theta) r + sin(theta) u`; a light "round the subject" by yaw
//! `phi` sits along `cos(phi) c + sin(phi) (cos(theta) r + sin(theta) u)`.

use crate::common::geometry::Vec3;
use crate::protocol::{Colour, Direction, Setup, SubjectLight};
use crate::rig::Role;
use crate::scene::Camera;
use palette::{FromColor, Hsv, Srgb};

/// Smallest key yaw (degrees): beta 0 puts the key this far round from the camera axis, so it
/// does not stand in front of the lens and theta still chooses its side.
pub(crate) const MIN_KEY_YAW: f64 = 15.0;
/// Key used when the reference has no dominant direction: 45 degrees round to camera-left...
pub(crate) const DEFAULT_KEY_YAW: f64 = 45.0;
/// ... and 30 degrees up.
pub(crate) const DEFAULT_KEY_ELEVATION: f64 = 30.0;
/// The back light's level as a fraction of the key's (Blender's Tri-Lighting add-on uses
/// 50 %). Kept out of the frame, a back light often sits high above the character, where
/// at the key's level it would light the top of the visible surface like a second key
/// (docs/placement.md, "The back light").
pub const BACK_WEIGHT: f64 = 0.5;
/// Elevation of the back light above the target (degrees).
pub(crate) const BACK_ELEVATION: f64 = 35.0;
/// Cross keys: yaw of each key from the camera axis (front diagonal; the other is 180 degrees
/// round) and their elevation (degrees).
pub(crate) const CROSS_YAW: f64 = 45.0;
pub(crate) const CROSS_ELEVATION: f64 = 30.0;
/// Saturation of the light colours made from hues (HSV, value 1).
pub(crate) const HUE_SATURATION: f64 = 0.4;
/// Hue (degrees) of the cool fill used when the reference has fewer than two hues.
pub(crate) const COOL_FILL_HUE: f64 = 210.0;
/// Saturation of that cool fill.
pub(crate) const COOL_FILL_SATURATION: f64 = 0.2;

/// The camera frame at a target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct CameraFrame {
    /// Unit vector from the target to the camera.
    pub towards_camera: Vec3,
    /// Camera right, orthogonal to `towards_camera`.
    pub right: Vec3,
    /// Camera up, orthogonal to both.
    pub up: Vec3,
}

impl CameraFrame {
    pub(crate) fn new(camera: &Camera, target: Vec3) -> CameraFrame {
        let mut c = (camera.position - target).normalized();
        if c == Vec3::ZERO {
            c = -camera.rotation.forward();
        }
        let cam_right = camera.rotation.rotate(Vec3::X);
        let mut right = cam_right - c * cam_right.dot(c);
        if right.length() < 1e-9 {
            right = camera.rotation.rotate(Vec3::Y).cross(c);
        }
        let right = right.normalized();
        let up = c.cross(right).normalized();
        CameraFrame {
            towards_camera: c,
            right,
            up,
        }
    }

    /// Unit direction from the target for image direction `theta` at yaw `phi` (degrees).
    pub(crate) fn image_direction(&self, theta: f64, phi: f64) -> Vec3 {
        let (st, ct) = theta.to_radians().sin_cos();
        let (sp, cp) = phi.to_radians().sin_cos();
        (self.towards_camera * cp + (self.right * ct + self.up * st) * sp).normalized()
    }

    /// Horizontal (world XZ) part of `towards_camera`, or of the camera's back when the
    /// camera looks straight down or up.
    fn horizontal_towards_camera(&self) -> Vec3 {
        let h = Vec3::new(self.towards_camera.x, 0.0, self.towards_camera.z);
        if h.length() > 1e-6 {
            h.normalized()
        } else {
            let u = Vec3::new(self.up.x, 0.0, self.up.z);
            (-u).normalized()
        }
    }
}

/// One light the setup asks for, before the candidate search.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct IdealLight {
    /// Node name: `key`, `fill`, `back`, `cross_key_1`, ...
    pub name: String,
    pub role: Role,
    /// Unit direction from the target towards the ideal position.
    pub direction: Vec3,
    /// Multiplier of the target's needed intensity (fill: 1 / keyFillRatio).
    pub weight: f64,
    /// Linear RGB, brightest channel 1.
    pub colour: [f64; 3],
}

/// Key yaw (degrees) from beta: `asin(beta)` (the analyser's beta is about sin of the light's
/// yaw), negatives treated as 0, at least [`MIN_KEY_YAW`].
pub(crate) fn key_yaw(beta: f64) -> f64 {
    let b = if beta.is_finite() {
        beta.clamp(0.0, 1.0)
    } else {
        0.0
    };
    b.asin().to_degrees().max(MIN_KEY_YAW)
}

/// The key's direction from theta and beta, or the default key when there is no dominant
/// direction.
pub(crate) fn key_direction(frame: &CameraFrame, direction: &Direction) -> Vec3 {
    if direction.dominant && direction.theta.is_finite() {
        frame.image_direction(direction.theta, key_yaw(direction.beta))
    } else {
        default_key_direction(frame)
    }
}

/// Below this ratio confidence the light's key/fill ratio gives way to the setup's.
pub(crate) const MIN_RATIO_CONFIDENCE: f64 = 0.2;

/// The key's direction from the light read on the subject: its camera coordinates (x right,
/// y up, z towards the camera) on the camera frame at the target, turned away from the
/// camera axis to at least [`MIN_KEY_YAW`] so that the key does not stand before the lens.
pub(crate) fn key_from_light(frame: &CameraFrame, light: &SubjectLight) -> Vec3 {
    let [x, y, z] = light.direction;
    let image = (x * x + y * y).sqrt();
    let off_axis = image.atan2(z).to_degrees();
    let theta = if image > 1e-9 {
        y.atan2(x).to_degrees()
    } else {
        90.0
    };
    frame.image_direction(theta, off_axis.max(MIN_KEY_YAW))
}

/// 45 degrees round to camera-left, 30 degrees up.
pub(crate) fn default_key_direction(frame: &CameraFrame) -> Vec3 {
    let (sy, cy) = DEFAULT_KEY_YAW.to_radians().sin_cos();
    let (se, ce) = DEFAULT_KEY_ELEVATION.to_radians().sin_cos();
    ((frame.towards_camera * cy - frame.right * sy) * ce + frame.up * se).normalized()
}

/// The lights a setup asks for. `ratio` of a three-point setup below 1 is raised to 1 (the
/// fill is never brighter than the key).
///
/// With the light read on the subject (`light`), the key's direction is the light's, the
/// key/fill ratio the light's when its confidence is at least [`MIN_RATIO_CONFIDENCE`], and the
/// key's colour the light's illuminant; the setup (three-point or cross keys) stays the
/// paper's choice.
pub(crate) fn ideal_lights(
    setup: &Setup,
    direction: &Direction,
    colour: &Colour,
    light: Option<&SubjectLight>,
    frame: &CameraFrame,
) -> Vec<IdealLight> {
    let mut palette = Palette::from_analysis(colour);
    if let Some(l) = light {
        palette.key = normalise(l.rgb);
    }
    let key_dir = |frame: &CameraFrame| match light {
        Some(l) => key_from_light(frame, l),
        None => key_direction(frame, direction),
    };
    match *setup {
        Setup::ThreePoint { key_fill_ratio } => {
            let key_fill_ratio = match light {
                Some(l) if l.confidence.key_fill_ratio >= MIN_RATIO_CONFIDENCE => l.key_fill_ratio,
                _ => key_fill_ratio,
            };
            let ratio = if key_fill_ratio.is_finite() {
                key_fill_ratio.max(1.0)
            } else {
                1.0
            };
            let key = key_dir(frame);
            // The fill mirrors the key through the camera axis: the other side.
            let c = frame.towards_camera;
            let along = c * key.dot(c);
            let fill = (along - (key - along)).normalized();
            let (se, ce) = BACK_ELEVATION.to_radians().sin_cos();
            let back = (-frame.horizontal_towards_camera() * ce + Vec3::Y * se).normalized();
            vec![
                IdealLight {
                    name: "key".into(),
                    role: Role::Key,
                    direction: key,
                    weight: 1.0,
                    colour: palette.key,
                },
                IdealLight {
                    name: "fill".into(),
                    role: Role::Fill,
                    direction: fill,
                    weight: 1.0 / ratio,
                    colour: palette.fill,
                },
                IdealLight {
                    name: "back".into(),
                    role: Role::Back,
                    direction: back,
                    weight: BACK_WEIGHT,
                    colour: palette.back,
                },
            ]
        }
        Setup::CrossKeys => {
            // With the light read on the subject, the first key comes from the light's
            // direction (as a three-point key does); without it, from the front diagonal on
            // theta's side (right when cos theta >= 0; default left).
            let first = match light {
                Some(l) => key_from_light(frame, l),
                None => {
                    let side = if direction.dominant && direction.theta.is_finite() {
                        if direction.theta.to_radians().cos() >= 0.0 {
                            1.0
                        } else {
                            -1.0
                        }
                    } else {
                        -1.0
                    };
                    let h = frame.horizontal_towards_camera();
                    let right_h = Vec3::Y.cross(h).normalized();
                    let (sy, cy) = CROSS_YAW.to_radians().sin_cos();
                    let (se, ce) = CROSS_ELEVATION.to_radians().sin_cos();
                    ((h * cy + right_h * (side * sy)) * ce + Vec3::Y * se).normalized()
                }
            };
            // Opposite diagonal: the horizontal part reflected through the subject.
            let second = Vec3::new(-first.x, first.y, -first.z);
            vec![
                IdealLight {
                    name: "cross_key_1".into(),
                    role: Role::CrossKey,
                    direction: first,
                    weight: 1.0,
                    colour: palette.key,
                },
                IdealLight {
                    name: "cross_key_2".into(),
                    role: Role::CrossKey,
                    direction: second,
                    weight: 1.0,
                    colour: palette.back,
                },
            ]
        }
    }
}

/// Light colours for a rig (linear RGB, brightest channel 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Palette {
    /// The average colour (white when the reference has no chromatic pixels).
    pub key: [f64; 3],
    /// The second hue, else a cool tint.
    pub fill: [f64; 3],
    /// The dominant hue, else the key colour.
    pub back: [f64; 3],
}

impl Palette {
    pub(crate) fn from_analysis(colour: &Colour) -> Palette {
        let key = colour
            .average
            .map(crate::common::colour::rgb8_to_linear)
            .map(normalise)
            .unwrap_or([1.0; 3]);
        let fill = colour
            .hues
            .get(1)
            .map(|h| hue_light(h.degrees, HUE_SATURATION))
            .unwrap_or_else(|| hue_light(COOL_FILL_HUE, COOL_FILL_SATURATION));
        let back = colour
            .hues
            .first()
            .map(|h| hue_light(h.degrees, HUE_SATURATION))
            .unwrap_or(key);
        Palette { key, fill, back }
    }
}

/// Scale so the brightest channel is 1 (black becomes white: a light's brightness is its
/// intensity, not its colour).
pub(crate) fn normalise(c: [f64; 3]) -> [f64; 3] {
    let m = c.iter().copied().fold(0.0, f64::max);
    if m > 0.0 && m.is_finite() {
        c.map(|v| (v / m).clamp(0.0, 1.0))
    } else {
        [1.0; 3]
    }
}

/// A light colour from an HSV hue (degrees, the analyser's sRGB-based HSV) at a saturation,
/// value 1, as linear RGB.
pub(crate) fn hue_light(hue: f64, saturation: f64) -> [f64; 3] {
    let hsv: Hsv<palette::encoding::Srgb, f64> = Hsv::new(hue, saturation.clamp(0.0, 1.0), 1.0);
    let encoded: Srgb<f64> = Srgb::from_color(hsv);
    normalise(
        [encoded.red, encoded.green, encoded.blue].map(crate::common::colour::srgb_to_linear_f64),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::common::geometry::Quat;
    use crate::protocol::Hue;

    fn camera() -> Camera {
        // At +Z looking down -Z at the origin: right = +X, up = +Y.
        Camera {
            name: "cam".into(),
            position: Vec3::new(0.0, 0.0, 5.0),
            rotation: Quat::IDENTITY,
            yfov: 50.0,
            active: true,
        }
    }

    fn dir(theta: f64, beta: f64) -> Direction {
        Direction {
            theta,
            beta,
            confidence: 1.0,
            dominant: true,
        }
    }

    #[test]
    fn frame_axes() {
        let f = CameraFrame::new(&camera(), Vec3::ZERO);
        assert!((f.towards_camera - Vec3::Z).length() < 1e-12);
        assert!((f.right - Vec3::X).length() < 1e-12);
        assert!((f.up - Vec3::Y).length() < 1e-12);
    }

    #[test]
    fn theta_picks_the_side_in_camera_frame() {
        let f = CameraFrame::new(&camera(), Vec3::ZERO);
        let k0 = key_direction(&f, &dir(0.0, 1.0));
        assert!((k0 - Vec3::X).length() < 1e-12, "{k0:?}");
        let k90 = key_direction(&f, &dir(90.0, 1.0));
        assert!((k90 - Vec3::Y).length() < 1e-12);
        let k180 = key_direction(&f, &dir(180.0, 0.5));
        assert!(k180.x < -0.4 && k180.z > 0.8);
        let k270 = key_direction(&f, &dir(270.0, 0.5));
        assert!(k270.y < -0.4 && k270.x.abs() < 1e-9);
        // Beta 0 stays near the camera axis but still on theta's side.
        let k = key_direction(&f, &dir(0.0, 0.0));
        assert!(k.x > 0.0 && k.z > 0.9);
        // Negative beta counts as 0.
        assert_eq!(key_yaw(-0.7), MIN_KEY_YAW);
        assert!((key_yaw(0.5) - 30.0).abs() < 1e-9);
    }

    #[test]
    fn default_key_is_upper_camera_left() {
        let f = CameraFrame::new(&camera(), Vec3::ZERO);
        let mut d = dir(0.0, 1.0);
        d.dominant = false;
        let k = key_direction(&f, &d);
        assert!(k.x < 0.0 && k.y > 0.0 && k.z > 0.0);
        assert!((k.y - 0.5).abs() < 1e-9);
    }

    #[test]
    fn three_point_fill_mirrors_key_and_back_is_behind() {
        let f = CameraFrame::new(&camera(), Vec3::ZERO);
        let colour = Colour {
            average: None,
            chromatic: 0.0,
            hues: vec![],
        };
        let lights = ideal_lights(
            &Setup::ThreePoint {
                key_fill_ratio: 4.0,
            },
            &dir(30.0, 0.8),
            &colour,
            None,
            &f,
        );
        let (key, fill, back) = (&lights[0], &lights[1], &lights[2]);
        assert!(key.direction.x > 0.0 && fill.direction.x < 0.0);
        assert!((key.direction.z - fill.direction.z).abs() < 1e-12);
        assert_eq!(fill.weight, 0.25);
        assert!(back.direction.z < 0.0 && back.direction.y > 0.0);
    }

    #[test]
    fn cross_keys_on_opposite_diagonals() {
        let f = CameraFrame::new(&camera(), Vec3::ZERO);
        let colour = Colour {
            average: Some([200, 100, 50]),
            chromatic: 0.5,
            hues: vec![Hue {
                degrees: 200.0,
                weight: 1.0,
            }],
        };
        let l = ideal_lights(&Setup::CrossKeys, &dir(0.0, 0.5), &colour, None, &f);
        assert_eq!(l.len(), 2);
        let (a, b) = (l[0].direction, l[1].direction);
        assert!(a.x > 0.0 && a.z > 0.0, "first key front-right: {a:?}");
        assert!(b.x < 0.0 && b.z < 0.0, "second key back-left: {b:?}");
        assert!((a.y - b.y).abs() < 1e-12 && a.y > 0.0);
    }

    #[test]
    fn srgb_to_linear_is_the_transfer_function() {
        // Asymmetric: each channel differs. 0.5 encoded → 0.21404; 10/255 is in the linear toe.
        let c = crate::common::colour::rgb8_to_linear([255, 128, 10]);
        assert!((c[0] - 1.0).abs() < 1e-9);
        let expect_g = ((128.0 / 255.0 + 0.055) / 1.055f64).powf(2.4);
        assert!((c[1] - expect_g).abs() < 1e-6, "{}", c[1]);
        assert!((c[2] - 10.0 / 255.0 / 12.92).abs() < 1e-6, "{}", c[2]);
        assert_eq!(
            crate::common::colour::rgb8_to_linear([0, 0, 0]),
            [0.0, 0.0, 0.0]
        );
    }

    #[test]
    fn palette_from_analysis() {
        let colour = Colour {
            average: Some([128, 64, 255]),
            chromatic: 0.5,
            hues: vec![
                Hue {
                    degrees: 0.0,
                    weight: 0.6,
                },
                Hue {
                    degrees: 240.0,
                    weight: 0.4,
                },
            ],
        };
        let p = Palette::from_analysis(&colour);
        // Key: normalised linear average, blue brightest, red > green.
        assert_eq!(p.key[2], 1.0);
        assert!(p.key[0] > p.key[1]);
        let expect_r = ((128.0 / 255.0 + 0.055) / 1.055f64).powf(2.4);
        assert!((p.key[0] - expect_r).abs() < 1e-6);
        // Back = dominant hue 0 (red); fill = second hue 240 (blue).
        assert_eq!(p.back[0], 1.0);
        assert!(p.back[1] < 1.0 && (p.back[1] - p.back[2]).abs() < 1e-9);
        assert_eq!(p.fill[2], 1.0);
        assert!(p.fill[0] < 1.0 && (p.fill[0] - p.fill[1]).abs() < 1e-9);
        // HSV(0, 0.4, 1) = sRGB (1, 0.6, 0.6) → linear 0.6 → 0.318.
        let lin06 = ((0.6 + 0.055) / 1.055f64).powf(2.4);
        assert!((p.back[1] - lin06).abs() < 1e-6);
    }
}

//! Small 3-D vector and quaternion types shared by the scene, placement and rig stages, and
//! the arithmetic of angles in degrees (wrapping, differences the short way round) shared by
//! the analysis and the video track.
//!
//! Internal convention (everything in the library after import): **right-handed, +Y up,
//! metres**, the same frame as glTF 2.0. A light or camera with identity rotation looks down
//! its local **-Z**. Unity's left-handed frame (the SPICE paper's numbers and the native scene
//! XML) is converted on import and export by negating Z; see `docs/coordinates.md`.

use serde::{Deserialize, Serialize};
use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub};

/// A point or direction in the internal right-handed, Y-up frame (metres).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Vec3 {
    /// Right, metres.
    pub x: f64,
    /// Up, metres.
    pub y: f64,
    /// Towards the viewer of a default camera (right-handed: a camera with identity rotation looks
    /// down -Z), metres.
    pub z: f64,
}

impl Vec3 {
    /// The origin, or the zero direction.
    pub const ZERO: Vec3 = Vec3::new(0.0, 0.0, 0.0);
    /// The unit +X axis (right).
    pub const X: Vec3 = Vec3::new(1.0, 0.0, 0.0);
    /// The unit +Y axis (up).
    pub const Y: Vec3 = Vec3::new(0.0, 1.0, 0.0);
    /// The unit +Z axis (out of an identity camera's view, towards it).
    pub const Z: Vec3 = Vec3::new(0.0, 0.0, 1.0);

    /// A vector from its three components.
    pub const fn new(x: f64, y: f64, z: f64) -> Self {
        Vec3 { x, y, z }
    }
    /// Dot product.
    pub fn dot(self, o: Vec3) -> f64 {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    /// Cross product, right-handed: `X.cross(Y) == Z`.
    pub fn cross(self, o: Vec3) -> Vec3 {
        Vec3::new(
            self.y * o.z - self.z * o.y,
            self.z * o.x - self.x * o.z,
            self.x * o.y - self.y * o.x,
        )
    }
    /// Euclidean length.
    pub fn length(self) -> f64 {
        self.dot(self).sqrt()
    }
    /// Euclidean distance to `o`.
    pub fn distance(self, o: Vec3) -> f64 {
        (self - o).length()
    }
    /// Unit vector in the same direction; the zero vector stays zero.
    pub fn normalized(self) -> Vec3 {
        let l = self.length();
        if l > 0.0 {
            self / l
        } else {
            Vec3::ZERO
        }
    }
    /// True when no component is NaN or infinite.
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.z.is_finite()
    }
    /// Component-wise minimum.
    pub fn min(self, o: Vec3) -> Vec3 {
        Vec3::new(self.x.min(o.x), self.y.min(o.y), self.z.min(o.z))
    }
    /// Component-wise maximum.
    pub fn max(self, o: Vec3) -> Vec3 {
        Vec3::new(self.x.max(o.x), self.y.max(o.y), self.z.max(o.z))
    }
    /// The components as `[x, y, z]`.
    pub fn to_array(self) -> [f64; 3] {
        [self.x, self.y, self.z]
    }
    /// A vector from `[x, y, z]`.
    pub fn from_array(a: [f64; 3]) -> Vec3 {
        Vec3::new(a[0], a[1], a[2])
    }
    /// Linear interpolation: `self` at `t = 0`, `o` at `t = 1` (not clamped).
    pub fn lerp(self, o: Vec3, t: f64) -> Vec3 {
        self + (o - self) * t
    }
}

impl Add for Vec3 {
    type Output = Vec3;
    fn add(self, o: Vec3) -> Vec3 {
        Vec3::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}
impl AddAssign for Vec3 {
    fn add_assign(&mut self, o: Vec3) {
        *self = *self + o;
    }
}
impl Sub for Vec3 {
    type Output = Vec3;
    fn sub(self, o: Vec3) -> Vec3 {
        Vec3::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}
impl Mul<f64> for Vec3 {
    type Output = Vec3;
    fn mul(self, s: f64) -> Vec3 {
        Vec3::new(self.x * s, self.y * s, self.z * s)
    }
}
impl Div<f64> for Vec3 {
    type Output = Vec3;
    fn div(self, s: f64) -> Vec3 {
        Vec3::new(self.x / s, self.y / s, self.z / s)
    }
}
impl Neg for Vec3 {
    type Output = Vec3;
    fn neg(self) -> Vec3 {
        Vec3::new(-self.x, -self.y, -self.z)
    }
}

/// A unit rotation quaternion (x, y, z, w) in the internal right-handed frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quat {
    /// Vector part, x (`sin(angle / 2)` times the axis's x).
    pub x: f64,
    /// Vector part, y.
    pub y: f64,
    /// Vector part, z.
    pub z: f64,
    /// Scalar part (`cos(angle / 2)`).
    pub w: f64,
}

impl Mul for Quat {
    type Output = Quat;
    fn mul(self, o: Quat) -> Quat {
        Quat::mul(self, o)
    }
}

impl Default for Quat {
    fn default() -> Self {
        Quat::IDENTITY
    }
}

impl Quat {
    /// No rotation.
    pub const IDENTITY: Quat = Quat {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 1.0,
    };

    /// Rotation of `angle` radians about `axis` (right-hand rule).
    pub fn from_axis_angle(axis: Vec3, angle: f64) -> Quat {
        let a = axis.normalized();
        let (s, c) = (angle * 0.5).sin_cos();
        Quat {
            x: a.x * s,
            y: a.y * s,
            z: a.z * s,
            w: c,
        }
    }

    /// Hamilton product: `self * o` applies `o` first, then `self`.
    #[allow(clippy::should_implement_trait)]
    pub fn mul(self, o: Quat) -> Quat {
        Quat {
            w: self.w * o.w - self.x * o.x - self.y * o.y - self.z * o.z,
            x: self.w * o.x + self.x * o.w + self.y * o.z - self.z * o.y,
            y: self.w * o.y - self.x * o.z + self.y * o.w + self.z * o.x,
            z: self.w * o.z + self.x * o.y - self.y * o.x + self.z * o.w,
        }
    }

    /// Scaled to unit length; the zero quaternion becomes the identity.
    pub fn normalized(self) -> Quat {
        let n = (self.x * self.x + self.y * self.y + self.z * self.z + self.w * self.w).sqrt();
        if n > 0.0 {
            Quat {
                x: self.x / n,
                y: self.y / n,
                z: self.z / n,
                w: self.w / n,
            }
        } else {
            Quat::IDENTITY
        }
    }

    /// The conjugate: the inverse rotation of a unit quaternion.
    pub fn conjugate(self) -> Quat {
        Quat {
            x: -self.x,
            y: -self.y,
            z: -self.z,
            w: self.w,
        }
    }

    /// Rotate a vector by this (unit) quaternion.
    pub fn rotate(self, v: Vec3) -> Vec3 {
        let q = Vec3::new(self.x, self.y, self.z);
        let t = q.cross(v) * 2.0;
        v + t * self.w + q.cross(t)
    }

    /// The rotation that makes a node's local -Z point along `forward` with its local +Y as
    /// close to `up` as possible (what glTF lights and cameras need to aim at a target).
    pub fn look_rotation(forward: Vec3, up: Vec3) -> Quat {
        let f = forward.normalized();
        if f == Vec3::ZERO {
            return Quat::IDENTITY;
        }
        // Local axes in world space: z_axis = -forward.
        let z_axis = -f;
        let mut x_axis = up.cross(z_axis);
        if x_axis.length() < 1e-9 {
            // forward parallel to up: pick any perpendicular
            let alt = if z_axis.x.abs() < 0.9 {
                Vec3::X
            } else {
                Vec3::Z
            };
            x_axis = alt.cross(z_axis);
        }
        let x_axis = x_axis.normalized();
        let y_axis = z_axis.cross(x_axis);
        Quat::from_basis(x_axis, y_axis, z_axis)
    }

    /// Quaternion from an orthonormal right-handed basis (the columns of a rotation matrix).
    pub fn from_basis(x: Vec3, y: Vec3, z: Vec3) -> Quat {
        let (m00, m01, m02) = (x.x, y.x, z.x);
        let (m10, m11, m12) = (x.y, y.y, z.y);
        let (m20, m21, m22) = (x.z, y.z, z.z);
        let tr = m00 + m11 + m22;
        let q = if tr > 0.0 {
            let s = (tr + 1.0).sqrt() * 2.0;
            Quat {
                w: 0.25 * s,
                x: (m21 - m12) / s,
                y: (m02 - m20) / s,
                z: (m10 - m01) / s,
            }
        } else if m00 > m11 && m00 > m22 {
            let s = (1.0 + m00 - m11 - m22).sqrt() * 2.0;
            Quat {
                w: (m21 - m12) / s,
                x: 0.25 * s,
                y: (m01 + m10) / s,
                z: (m02 + m20) / s,
            }
        } else if m11 > m22 {
            let s = (1.0 + m11 - m00 - m22).sqrt() * 2.0;
            Quat {
                w: (m02 - m20) / s,
                x: (m01 + m10) / s,
                y: 0.25 * s,
                z: (m12 + m21) / s,
            }
        } else {
            let s = (1.0 + m22 - m00 - m11).sqrt() * 2.0;
            Quat {
                w: (m10 - m01) / s,
                x: (m02 + m20) / s,
                y: (m12 + m21) / s,
                z: 0.25 * s,
            }
        };
        q.normalized()
    }

    /// The direction a light or camera with this rotation looks along (its local -Z).
    pub fn forward(self) -> Vec3 {
        self.rotate(-Vec3::Z)
    }

    /// The components as `[x, y, z, w]` (glTF's order).
    pub fn to_array(self) -> [f64; 4] {
        [self.x, self.y, self.z, self.w]
    }

    /// True when no component is NaN or infinite.
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.z.is_finite() && self.w.is_finite()
    }
}

/// Axis-aligned box in the internal frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Aabb {
    /// Corner with the smallest coordinates.
    pub min: Vec3,
    /// Corner with the largest coordinates.
    pub max: Vec3,
}

impl Aabb {
    /// The box of `size` (full extents) centred on `center`.
    pub fn from_center_size(center: Vec3, size: Vec3) -> Aabb {
        let h = size * 0.5;
        Aabb {
            min: center - h,
            max: center + h,
        }
    }
    /// True when `p` is inside or on the boundary.
    pub fn contains(&self, p: Vec3) -> bool {
        p.x >= self.min.x
            && p.x <= self.max.x
            && p.y >= self.min.y
            && p.y <= self.max.y
            && p.z >= self.min.z
            && p.z <= self.max.z
    }
    /// The box's centre.
    pub fn center(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }
    /// Full extents along X, Y and Z.
    pub fn size(&self) -> Vec3 {
        self.max - self.min
    }
    /// The smallest box holding both.
    pub fn union(&self, o: &Aabb) -> Aabb {
        Aabb {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
        }
    }
}

/// An angle in degrees wrapped into [0, 360). Not-a-number stays not-a-number.
///
/// `rem_euclid` alone can return 360 itself for a tiny negative angle (-1e-17 rounds up to
/// 360): that case is 0 here.
pub fn wrap_degrees(a: f64) -> f64 {
    let w = a.rem_euclid(360.0);
    if w >= 360.0 {
        0.0
    } else {
        w
    }
}

/// `a - b` taken the short way round, in degrees, in (-180, 180]: the signed turn that takes
/// `b` to `a` (positive counter-clockwise when angles grow counter-clockwise). Opposite
/// angles give +180. Not-a-number in, not-a-number out.
pub fn angle_difference_deg(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    if d > 180.0 {
        d - 360.0
    } else {
        d
    }
}

/// The angle between the directions `a` and `b` in degrees, in [0, 180]:
/// `|angle_difference_deg(a, b)|`.
pub fn angular_distance_deg(a: f64, b: f64) -> f64 {
    angle_difference_deg(a, b).abs()
}

/// Unwraps a sequence of angles in degrees: each step is taken the short way round, so
/// `[350, 10]` becomes `[350, 370]` (the first angle is kept as it is).
pub fn unwrap_degrees(angles: &[f64]) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::with_capacity(angles.len());
    for &a in angles {
        let next = match out.last() {
            Some(&prev) => prev + angle_difference_deg(a, prev),
            None => a,
        };
        out.push(next);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angle_differences_take_the_short_way_round() {
        // Asymmetric pairs: the sign says which way, across the seam too.
        assert_eq!(angle_difference_deg(10.0, 350.0), 20.0);
        assert_eq!(angle_difference_deg(350.0, 10.0), -20.0);
        assert_eq!(angle_difference_deg(100.0, 30.0), 70.0);
        assert_eq!(angle_difference_deg(30.0, 100.0), -70.0);
        assert_eq!(angle_difference_deg(725.0, -10.0), 15.0);
        assert_eq!(angle_difference_deg(0.0, 0.0), 0.0);
        // Opposite directions: +180 from either side, never -180.
        assert_eq!(angle_difference_deg(180.0, 0.0), 180.0);
        assert_eq!(angle_difference_deg(0.0, 180.0), 180.0);
        assert_eq!(angle_difference_deg(90.0, 270.0), 180.0);
        assert!(angle_difference_deg(f64::NAN, 1.0).is_nan());
        // The difference added back gives the first angle (mod 360), and stays in range.
        for i in 0..720 {
            let a = i as f64 * 1.37 - 300.0;
            let b = i as f64 * -2.11 + 45.0;
            let d = angle_difference_deg(a, b);
            assert!(d > -180.0 && d <= 180.0, "{a} {b}: {d}");
            let back = wrap_degrees(b + d);
            assert!(angular_distance_deg(back, a) < 1e-9, "{a} {b}: {back}");
            assert!((angular_distance_deg(a, b) - angular_distance_deg(b, a)).abs() < 1e-9);
        }
        assert_eq!(angular_distance_deg(10.0, 350.0), 20.0);
        assert_eq!(angular_distance_deg(350.0, 10.0), 20.0);
    }

    #[test]
    fn wrapping_lands_in_zero_to_360() {
        assert_eq!(wrap_degrees(370.0), 10.0);
        assert_eq!(wrap_degrees(-30.0), 330.0);
        assert_eq!(wrap_degrees(360.0), 0.0);
        assert_eq!(wrap_degrees(-1e-17), 0.0);
        assert_eq!(wrap_degrees(359.5), 359.5);
        assert!(wrap_degrees(f64::NAN).is_nan());
    }

    #[test]
    fn unwrapping_follows_the_short_way() {
        assert_eq!(
            unwrap_degrees(&[340.0, 355.0, 5.0, 20.0, 10.0]),
            vec![340.0, 355.0, 365.0, 380.0, 370.0]
        );
        assert_eq!(unwrap_degrees(&[10.0, 350.0]), vec![10.0, -10.0]);
        assert_eq!(unwrap_degrees(&[]), Vec::<f64>::new());
    }

    fn close(a: Vec3, b: Vec3) -> bool {
        (a - b).length() < 1e-9
    }

    #[test]
    fn look_rotation_aims_minus_z_at_target() {
        for dir in [
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.3, -0.5, 0.8),
            Vec3::new(0.0, -1.0, 0.0),
            Vec3::new(-2.0, 1.0, -3.0),
        ] {
            let q = Quat::look_rotation(dir, Vec3::Y);
            assert!(
                close(q.forward(), dir.normalized()),
                "{dir:?} -> {:?}",
                q.forward()
            );
        }
    }

    #[test]
    fn axis_angle_is_right_handed() {
        // +90 degrees about +Y turns +Z into +X in a right-handed frame.
        let q = Quat::from_axis_angle(Vec3::Y, std::f64::consts::FRAC_PI_2);
        assert!(close(q.rotate(Vec3::Z), Vec3::X));
        assert!(close(
            q.mul(q.conjugate()).rotate(Vec3::new(1.0, 2.0, 3.0)),
            Vec3::new(1.0, 2.0, 3.0)
        ));
    }
}

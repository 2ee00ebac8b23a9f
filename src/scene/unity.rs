//! Conversions between Unity's convention (the SPICE paper's numbers, the native scene XML
//! and the rig XML) and the internal frame.
//!
//! * Unity: **left-handed**, +Y up, +Z forward, metres. `Transform.eulerAngles` are degrees,
//!   applied Z first, then X, then Y (`Quaternion.Euler`), each a left-hand-rule rotation.
//!   Cameras and lights look down their local **+Z**.
//! * Internal (and glTF): **right-handed**, +Y up, metres; cameras and lights look down
//!   their local **-Z**.
//!
//! The map between the frames is the mirror `M = diag(1, 1, -1)`:
//! position `(x, y, z)` becomes `(x, y, -z)`; a rotation `R` becomes `M R M`, which for a
//! quaternion `(x, y, z, w)` is `(-x, -y, z, w)`. Unity's local +Z (forward) maps to the
//! internal local -Z, so a camera or light keeps pointing at the same thing. The mirror is
//! its own inverse, so the same functions convert back. See `docs/coordinates.md`.

use crate::common::geometry::{Quat, Vec3};

/// Unity position or direction to the internal frame (and back: the map is an involution).
pub fn position_from_unity(p: Vec3) -> Vec3 {
    Vec3::new(p.x, p.y, -p.z)
}

/// Internal position or direction to Unity's frame.
pub fn position_to_unity(p: Vec3) -> Vec3 {
    position_from_unity(p)
}

/// Unity quaternion to the internal frame: `(x, y, z, w)` becomes `(-x, -y, z, w)`.
pub fn rotation_from_unity(q: Quat) -> Quat {
    Quat {
        x: -q.x,
        y: -q.y,
        z: q.z,
        w: q.w,
    }
}

/// Internal quaternion to Unity's frame (the same mirror).
pub fn rotation_to_unity(q: Quat) -> Quat {
    rotation_from_unity(q)
}

/// Unity's `Quaternion.Euler(x, y, z)` (degrees), as a quaternion in Unity's own frame:
/// `q = qy * qx * qz`, so Z is applied first, then X, then Y.
pub fn euler_to_unity_quat(euler_deg: Vec3) -> Quat {
    let qx = Quat::from_axis_angle(Vec3::X, euler_deg.x.to_radians());
    let qy = Quat::from_axis_angle(Vec3::Y, euler_deg.y.to_radians());
    let qz = Quat::from_axis_angle(Vec3::Z, euler_deg.z.to_radians());
    qy.mul(qx).mul(qz).normalized()
}

/// Unity Euler angles (degrees) of a quaternion in Unity's frame, as `Transform.eulerAngles`
/// reports them: each angle in [0, 360), X in [0, 90] or [270, 360), rounded to 1e-9
/// degrees. At gimbal lock (X = ±90°) Z is set to 0.
pub fn unity_quat_to_euler(q: Quat) -> Vec3 {
    let q = q.normalized();
    // Columns of the rotation matrix.
    let cx = q.rotate(Vec3::X);
    let cy = q.rotate(Vec3::Y);
    let cz = q.rotate(Vec3::Z);
    // R = Ry(b) Rx(a) Rz(c): m12 = -sin a, m02 = sin b cos a, m22 = cos b cos a,
    // m10 = cos a sin c, m11 = cos a cos c.
    let m12 = cz.y;
    let sin_a = (-m12).clamp(-1.0, 1.0);
    let a = sin_a.asin();
    let (b, c) = if sin_a.abs() < 1.0 - 1e-12 {
        (cz.x.atan2(cz.z), cx.y.atan2(cy.y))
    } else {
        // cos a = 0: only b + c (or b - c) is defined; put it all in b.
        ((-cx.z).atan2(cx.x), 0.0)
    };
    let wrap = |d: f64| {
        // Rounded to 1e-9 degrees so that files stay readable (exact angles such as 90
        // come back as 90, not 89.99999999999999); 360 wraps to 0.
        let d = (d.to_degrees().rem_euclid(360.0) * 1e9).round() / 1e9;
        if d >= 360.0 || d == 0.0 {
            0.0
        } else {
            d
        }
    };
    Vec3::new(wrap(a), wrap(b), wrap(c))
}

/// Unity Euler angles (degrees) to an internal-frame quaternion.
pub fn rotation_from_unity_euler(euler_deg: Vec3) -> Quat {
    rotation_from_unity(euler_to_unity_quat(euler_deg))
}

/// Internal-frame quaternion to Unity Euler angles (degrees).
pub fn rotation_to_unity_euler(q: Quat) -> Vec3 {
    unity_quat_to_euler(rotation_to_unity(q))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Vec3, b: Vec3, tol: f64) -> bool {
        (a - b).length() < tol
    }

    #[test]
    fn unity_yaw_turns_forward_towards_plus_x() {
        // In Unity, eulerAngles (0, 90, 0) turns forward (+Z) to +X.
        let q = euler_to_unity_quat(Vec3::new(0.0, 90.0, 0.0));
        assert!(close(q.rotate(Vec3::Z), Vec3::X, 1e-12));
        // Pitch +30 (X) tips forward downwards in Unity (positive X looks down).
        let q = euler_to_unity_quat(Vec3::new(30.0, 0.0, 0.0));
        let f = q.rotate(Vec3::Z);
        assert!(f.y < -0.49 && f.y > -0.51, "{f:?}");
    }

    #[test]
    fn internal_forward_is_mirrored_unity_forward() {
        for e in [
            Vec3::new(10.0, 20.0, 30.0),
            Vec3::new(-35.0, 140.0, 5.0),
            Vec3::new(80.0, -60.0, 170.0),
        ] {
            let qu = euler_to_unity_quat(e);
            let unity_forward = qu.rotate(Vec3::Z);
            let unity_up = qu.rotate(Vec3::Y);
            let qi = rotation_from_unity_euler(e);
            assert!(close(
                qi.forward(),
                position_from_unity(unity_forward),
                1e-12
            ));
            assert!(close(
                qi.rotate(Vec3::Y),
                position_from_unity(unity_up),
                1e-12
            ));
        }
    }

    #[test]
    fn euler_round_trip() {
        for e in [
            Vec3::new(10.0, 20.0, 30.0),
            Vec3::new(300.0, 140.0, 5.0),
            Vec3::new(45.0, 359.0, 181.0),
            Vec3::new(0.0, 0.0, 0.0),
        ] {
            let back = rotation_to_unity_euler(rotation_from_unity_euler(e));
            assert!(close(back, e, 1e-9), "{e:?} -> {back:?}");
        }
        // Gimbal lock: the rotation survives even though the angles change.
        let e = Vec3::new(90.0, 30.0, 20.0);
        let q = rotation_from_unity_euler(e);
        let q2 = rotation_from_unity_euler(rotation_to_unity_euler(q));
        for v in [Vec3::X, Vec3::Y, Vec3::Z] {
            assert!(close(q.rotate(v), q2.rotate(v), 1e-9));
        }
    }
}

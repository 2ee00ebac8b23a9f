//! Cameras: glTF perspective and orthographic projections, in world space.
//!
//! A camera looks down its local −Z with +Y up and +X to the right of the picture (glTF).
//! The aspect ratio is always the output image's (`width / height`): a glTF
//! `aspectRatio` is ignored, `yfov` (or `ymag`) fixes the vertical extent. Rays start at
//! the near plane (`znear`, measured along the view axis). Pixel (0, 0) is the top-left
//! corner of the picture; continuous pixel coordinates run from 0 to `width`, `height`.

use super::math::{Ray, V3};

/// How a camera projects.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Projection {
    /// Vertical field of view, radians (full angle).
    Perspective {
        /// Full vertical angle, radians.
        yfov: f32,
    },
    /// Half the height of the view, metres (glTF `ymag`).
    Orthographic {
        /// Half the view's height, metres.
        ymag: f32,
    },
}

/// A camera in world space.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    /// The camera's name (the glTF node's or camera's), as `--camera` asks for it.
    pub name: String,
    /// World position, metres.
    pub position: [f32; 3],
    /// Unit world directions of the picture's right (+X), up (+Y) and the view (−Z).
    pub right: [f32; 3],
    /// Unit world direction of the picture's up (+Y).
    pub up: [f32; 3],
    /// Unit world direction the camera looks along (its local −Z).
    pub forward: [f32; 3],
    /// How it projects: perspective or orthographic.
    pub projection: Projection,
    /// Near plane distance along the view axis, metres.
    pub znear: f32,
}

impl Camera {
    /// A perspective camera at `eye` looking at `target`, rolled so `up` is up.
    pub fn look_at(name: &str, eye: [f32; 3], target: [f32; 3], up: [f32; 3], yfov: f32) -> Self {
        let f = (V3::from_array(target) - V3::from_array(eye)).normalized();
        let mut r = f.cross(V3::from_array(up)).normalized();
        if r == V3::ZERO {
            // Looking along `up`: any right vector will do.
            r = f.cross(V3::new(1.0, 0.0, 0.0)).normalized();
            if r == V3::ZERO {
                r = f.cross(V3::new(0.0, 0.0, 1.0)).normalized();
            }
        }
        let u = r.cross(f);
        Camera {
            name: name.to_string(),
            position: eye,
            right: r.to_array(),
            up: u.to_array(),
            forward: f.to_array(),
            projection: Projection::Perspective { yfov },
            znear: 0.01,
        }
    }

    /// A view of the box `min`–`max` from its +Z side looking towards −Z (glTF's front),
    /// far enough back that the box's bounding sphere fits a `yfov` frame of the given
    /// aspect. Used when a scene has no camera.
    pub fn framing(min: [f32; 3], max: [f32; 3], yfov: f32, aspect: f32) -> Self {
        let (lo, hi) = (V3::from_array(min), V3::from_array(max));
        let centre = (lo + hi) * 0.5;
        let half = (hi - lo) * 0.5;
        let radius = half.length().max(1e-3);
        let half_v = (yfov * 0.5).tan();
        let half_h = half_v * aspect.max(1e-3);
        let dist = radius / half_v.min(half_h) + half.z;
        let eye = centre + V3::new(0.0, 0.0, dist.max(radius * 1.5));
        Camera::look_at(
            "framing",
            eye.to_array(),
            centre.to_array(),
            [0.0, 1.0, 0.0],
            yfov,
        )
    }

    /// The ray through the continuous pixel position (`px`, `py`) of a `width` × `height`
    /// picture.
    #[cfg(test)]
    pub(crate) fn ray(&self, px: f32, py: f32, width: u32, height: u32) -> Ray {
        RayGen::new(self, width, height).ray(px, py)
    }

    /// Where a world point lands in a `width` × `height` picture (continuous pixel
    /// coordinates), or `None` behind the camera.
    pub fn project(&self, p: [f32; 3], width: u32, height: u32) -> Option<(f32, f32)> {
        let aspect = width as f32 / height as f32;
        let d = V3::from_array(p) - V3::from_array(self.position);
        let (x, y, z) = (
            d.dot(V3::from_array(self.right)),
            d.dot(V3::from_array(self.up)),
            d.dot(V3::from_array(self.forward)),
        );
        let (sx, sy) = match self.projection {
            Projection::Perspective { yfov } => {
                if z <= 0.0 {
                    return None;
                }
                let t = (yfov * 0.5).tan();
                (x / (z * t * aspect), y / (z * t))
            }
            Projection::Orthographic { ymag } => (x / (ymag * aspect), y / ymag),
        };
        Some((
            (sx + 1.0) * 0.5 * width as f32,
            (1.0 - sy) * 0.5 * height as f32,
        ))
    }
}

/// A camera prepared for one picture size: the per-ray work is a few multiply-adds.
#[derive(Debug, Clone, Copy)]
pub(crate) struct RayGen {
    origin: V3,
    forward: V3,
    /// World step per unit of continuous pixel x and y (right and down).
    dx: V3,
    dy: V3,
    /// The view direction (perspective) or origin (orthographic) at pixel (0, 0).
    corner: V3,
    znear: f32,
    ortho: bool,
}

impl RayGen {
    pub(crate) fn new(cam: &Camera, width: u32, height: u32) -> Self {
        let aspect = width as f32 / height as f32;
        let (r, u, f) = (
            V3::from_array(cam.right),
            V3::from_array(cam.up),
            V3::from_array(cam.forward),
        );
        let o = V3::from_array(cam.position);
        // Half extents of the view at unit distance (perspective) or in metres (ortho).
        let (half_y, ortho) = match cam.projection {
            Projection::Perspective { yfov } => ((yfov * 0.5).tan(), false),
            Projection::Orthographic { ymag } => (ymag, true),
        };
        let half_x = half_y * aspect;
        let dx = r * (2.0 * half_x / width as f32);
        let dy = u * (-2.0 * half_y / height as f32);
        let top_left = r * (-half_x) + u * half_y;
        RayGen {
            origin: o,
            forward: f,
            dx,
            dy,
            corner: if ortho { o + top_left } else { f + top_left },
            znear: cam.znear,
            ortho,
        }
    }

    #[inline]
    pub(crate) fn ray(&self, px: f32, py: f32) -> Ray {
        let v = self.corner + self.dx * px + self.dy * py;
        if self.ortho {
            Ray {
                origin: v,
                dir: self.forward,
                t_min: self.znear,
                t_max: f32::INFINITY,
            }
        } else {
            let d = v.normalized();
            Ray {
                origin: self.origin,
                dir: d,
                t_min: self.znear / d.dot(self.forward).max(1e-6),
                t_max: f32::INFINITY,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rays_and_projection_agree() {
        let cam = Camera::look_at("c", [1.0, 2.0, 5.0], [0.0, 1.0, 0.0], [0.0, 1.0, 0.0], 0.8);
        let (w, h) = (64, 48);
        for (px, py) in [(0.5, 0.5), (32.0, 24.0), (63.5, 10.25), (3.0, 47.0)] {
            let ray = cam.ray(px, py, w, h);
            let p = ray.origin + ray.dir * 3.7;
            let (qx, qy) = cam.project(p.to_array(), w, h).expect("in front");
            assert!((qx - px).abs() < 1e-3 && (qy - py).abs() < 1e-3);
        }
        // The centre pixel looks at the target; the right half of the picture is +right.
        let c = cam.ray(32.0, 24.0, w, h);
        let to_target = (V3::new(0.0, 1.0, 0.0) - V3::new(1.0, 2.0, 5.0)).normalized();
        assert!(c.dir.dot(to_target) > 0.99999);
        let right = cam.ray(60.0, 24.0, w, h);
        assert!(right.dir.dot(V3::from_array(cam.right)) > 0.0);
        let top = cam.ray(32.0, 1.0, w, h);
        assert!(top.dir.dot(V3::from_array(cam.up)) > 0.0);
    }

    #[test]
    fn framing_sees_the_whole_box() {
        let cam = Camera::framing([-2.0, 0.0, -1.0], [2.0, 3.0, 1.0], 0.7, 16.0 / 9.0);
        for x in [-2.0, 2.0] {
            for y in [0.0, 3.0] {
                for z in [-1.0, 1.0] {
                    let (px, py) = cam.project([x, y, z], 160, 90).expect("in front");
                    assert!((0.0..=160.0).contains(&px) && (0.0..=90.0).contains(&py));
                }
            }
        }
    }
}

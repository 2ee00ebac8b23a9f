//! Small single-precision vector maths for the renderer, and the f64 affine matrices the
//! glTF node hierarchy is composed with (composed in f64, stored in f32).

use std::ops::{Add, AddAssign, Div, Index, Mul, Neg, Sub};

/// A point, direction or RGB triple in single precision.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct V3 {
    pub x: f32,
    pub y: f32,
    pub z: f32,
}

impl V3 {
    pub(crate) const ZERO: V3 = V3::new(0.0, 0.0, 0.0);
    pub(crate) const ONE: V3 = V3::new(1.0, 1.0, 1.0);

    pub(crate) const fn new(x: f32, y: f32, z: f32) -> Self {
        V3 { x, y, z }
    }
    pub(crate) const fn splat(v: f32) -> Self {
        V3 { x: v, y: v, z: v }
    }
    pub(crate) fn from_array(a: [f32; 3]) -> Self {
        V3::new(a[0], a[1], a[2])
    }
    pub(crate) fn to_array(self) -> [f32; 3] {
        [self.x, self.y, self.z]
    }
    pub(crate) fn dot(self, o: V3) -> f32 {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    pub(crate) fn cross(self, o: V3) -> V3 {
        V3::new(
            self.y * o.z - self.z * o.y,
            self.z * o.x - self.x * o.z,
            self.x * o.y - self.y * o.x,
        )
    }
    pub(crate) fn length(self) -> f32 {
        self.dot(self).sqrt()
    }
    /// Unit vector; the zero vector stays zero.
    pub(crate) fn normalized(self) -> V3 {
        let l = self.length();
        if l > 0.0 {
            self * (1.0 / l)
        } else {
            V3::ZERO
        }
    }
    pub(crate) fn mul_elem(self, o: V3) -> V3 {
        V3::new(self.x * o.x, self.y * o.y, self.z * o.z)
    }
    pub(crate) fn min(self, o: V3) -> V3 {
        V3::new(self.x.min(o.x), self.y.min(o.y), self.z.min(o.z))
    }
    pub(crate) fn max(self, o: V3) -> V3 {
        V3::new(self.x.max(o.x), self.y.max(o.y), self.z.max(o.z))
    }
    pub(crate) fn max_elem(self) -> f32 {
        self.x.max(self.y).max(self.z)
    }
    pub(crate) fn max_abs(self) -> f32 {
        self.x.abs().max(self.y.abs()).max(self.z.abs())
    }
    pub(crate) fn lerp(self, o: V3, t: f32) -> V3 {
        self + (o - self) * t
    }
}

impl Index<usize> for V3 {
    type Output = f32;
    fn index(&self, i: usize) -> &f32 {
        match i {
            0 => &self.x,
            1 => &self.y,
            _ => &self.z,
        }
    }
}

impl Add for V3 {
    type Output = V3;
    fn add(self, o: V3) -> V3 {
        V3::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}
impl AddAssign for V3 {
    fn add_assign(&mut self, o: V3) {
        *self = *self + o;
    }
}
impl Sub for V3 {
    type Output = V3;
    fn sub(self, o: V3) -> V3 {
        V3::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}
impl Mul<f32> for V3 {
    type Output = V3;
    fn mul(self, s: f32) -> V3 {
        V3::new(self.x * s, self.y * s, self.z * s)
    }
}
impl Div<f32> for V3 {
    type Output = V3;
    fn div(self, s: f32) -> V3 {
        V3::new(self.x / s, self.y / s, self.z / s)
    }
}
impl Neg for V3 {
    type Output = V3;
    fn neg(self) -> V3 {
        V3::new(-self.x, -self.y, -self.z)
    }
}

/// A column-major 4×4 affine matrix in double precision: `m[col][row]`, as glTF stores it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Mat4(pub [[f64; 4]; 4]);

impl Mat4 {
    pub(super) const IDENTITY: Mat4 = Mat4([
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ]);

    pub(super) fn from_f32(m: [[f32; 4]; 4]) -> Mat4 {
        let mut r = [[0.0; 4]; 4];
        for c in 0..4 {
            for row in 0..4 {
                r[c][row] = f64::from(m[c][row]);
            }
        }
        Mat4(r)
    }

    /// `self · o`.
    pub(super) fn mul(&self, o: &Mat4) -> Mat4 {
        let mut r = [[0.0; 4]; 4];
        for (c, col) in r.iter_mut().enumerate() {
            for (row, v) in col.iter_mut().enumerate() {
                *v = (0..4).map(|k| self.0[k][row] * o.0[c][k]).sum();
            }
        }
        Mat4(r)
    }

    pub(super) fn is_finite(&self) -> bool {
        self.0.iter().flatten().all(|v| v.is_finite())
    }

    pub(super) fn point(&self, p: [f64; 3]) -> [f64; 3] {
        let m = &self.0;
        [
            m[0][0] * p[0] + m[1][0] * p[1] + m[2][0] * p[2] + m[3][0],
            m[0][1] * p[0] + m[1][1] * p[1] + m[2][1] * p[2] + m[3][1],
            m[0][2] * p[0] + m[1][2] * p[1] + m[2][2] * p[2] + m[3][2],
        ]
    }

    #[cfg(test)]
    pub(super) fn vector(&self, v: [f64; 3]) -> [f64; 3] {
        let m = &self.0;
        [
            m[0][0] * v[0] + m[1][0] * v[1] + m[2][0] * v[2],
            m[0][1] * v[0] + m[1][1] * v[1] + m[2][1] * v[2],
            m[0][2] * v[0] + m[1][2] * v[1] + m[2][2] * v[2],
        ]
    }

    /// Column `c` of the upper 3×3.
    pub(super) fn axis(&self, c: usize) -> [f64; 3] {
        [self.0[c][0], self.0[c][1], self.0[c][2]]
    }

    pub(super) fn translation(&self) -> [f64; 3] {
        self.axis(3)
    }

    /// Determinant of the upper 3×3.
    pub(super) fn det3(&self) -> f64 {
        let (a, b, c) = (self.axis(0), self.axis(1), self.axis(2));
        dot(a, cross(b, c))
    }

    /// The matrix that carries normals: the cofactor matrix of the upper 3×3
    /// (`det · M⁻ᵀ`), sign-corrected for mirroring transforms. Unlike the inverse transpose
    /// it exists for singular matrices, such as a box scaled to zero thickness (a plane):
    /// its faces across the flat axis keep their normal, the collapsed side faces get zero.
    pub(super) fn normal_matrix(&self) -> [[f64; 3]; 3] {
        let (a, b, c) = (self.axis(0), self.axis(1), self.axis(2));
        // Columns of cof(M): the cross products of the other two columns.
        let s = if self.det3() < 0.0 { -1.0 } else { 1.0 };
        let k = |v: [f64; 3]| [v[0] * s, v[1] * s, v[2] * s];
        [k(cross(b, c)), k(cross(c, a)), k(cross(a, b))]
    }
}

pub(super) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub(super) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

pub(super) fn normalize(a: [f64; 3]) -> [f64; 3] {
    let l = dot(a, a).sqrt();
    if l > 0.0 {
        [a[0] / l, a[1] / l, a[2] / l]
    } else {
        [0.0; 3]
    }
}

/// Columns times vector for a 3×3 stored as columns.
pub(super) fn mul3(m: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [
        m[0][0] * v[0] + m[1][0] * v[1] + m[2][0] * v[2],
        m[0][1] * v[0] + m[1][1] * v[1] + m[2][1] * v[2],
        m[0][2] * v[0] + m[1][2] * v[1] + m[2][2] * v[2],
    ]
}

pub(super) fn v3(a: [f64; 3]) -> V3 {
    V3::new(a[0] as f32, a[1] as f32, a[2] as f32)
}

/// A ray: origin, unit direction, and the parametric interval searched.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Ray {
    pub origin: V3,
    pub dir: V3,
    pub t_min: f32,
    pub t_max: f32,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_matrix_of_a_flat_scale_keeps_the_face_normal() {
        let mut m = Mat4::IDENTITY;
        m.0[0][0] = 4.0;
        m.0[1][1] = 0.0;
        m.0[2][2] = 4.0;
        let n = normalize(mul3(&m.normal_matrix(), [0.0, 1.0, 0.0]));
        assert_eq!(n, [0.0, 1.0, 0.0]);
        let side = mul3(&m.normal_matrix(), [1.0, 0.0, 0.0]);
        assert_eq!(side, [0.0, 0.0, 0.0]);
    }

    #[test]
    fn normal_matrix_is_the_inverse_transpose_up_to_scale() {
        // Shear + non-uniform scale: a tangent t on the surface stays orthogonal to n.
        let mut m = Mat4::IDENTITY;
        m.0[0] = [2.0, 0.5, 0.0, 0.0];
        m.0[1] = [0.0, 1.0, 0.3, 0.0];
        m.0[2] = [0.1, 0.0, 3.0, 0.0];
        let n = [0.0, 0.0, 1.0];
        let t = [1.0, 1.0, 0.0];
        let n2 = mul3(&m.normal_matrix(), n);
        let t2 = m.vector(t);
        assert!(dot(n2, t2).abs() < 1e-12);
        // Mirroring keeps the outward side.
        let mut mirror = Mat4::IDENTITY;
        mirror.0[0][0] = -1.0;
        let nm = mul3(&mirror.normal_matrix(), [1.0, 0.0, 0.0]);
        assert_eq!(nm, [-1.0, 0.0, 0.0]);
    }
}

//! Membership functions: piecewise-linear point lists (the IEC 61131-7 FCL form), built by
//! the usual shapes: triangle, trapezoid, left and right shoulder.
//!
//! A membership function is a list of points `(x, mu)` with strictly increasing `x` and
//! `mu` in `[0, 1]`. Between points it is linear; left of the first point and right of the
//! last it keeps the end value (so a left shoulder `(a, 1) (b, 0)` is 1 everywhere left of
//! `a`). This is how IEC 61131-7, jFuzzyLogic and fuzzylite read a point list.

use super::FuzzyError;

/// A piecewise-linear membership function (see the module docs for the semantics).
#[derive(Debug, Clone, PartialEq)]
pub struct Membership {
    points: Vec<(f64, f64)>,
}

/// The classic shape a point list has, used by the MATLAB `.fis` writer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// `(a,0) (b,1) (c,0)`.
    Triangle {
        /// Left foot, where the membership rises from 0.
        a: f64,
        /// Peak, membership 1.
        b: f64,
        /// Right foot, where it is 0 again.
        c: f64,
    },
    /// `(a,0) (b,1) (c,1) (d,0)`.
    Trapezoid {
        /// Left foot, where the membership rises from 0.
        a: f64,
        /// Start of the plateau at 1.
        b: f64,
        /// End of the plateau at 1.
        c: f64,
        /// Right foot, where it is 0 again.
        d: f64,
    },
    /// `(a,1) (b,0)`: 1 left of `a`, falling to 0 at `b`.
    LeftShoulder {
        /// End of the plateau at 1.
        a: f64,
        /// Where the membership reaches 0.
        b: f64,
    },
    /// `(a,0) (b,1)`: 0 left of `a`, rising to 1 at `b`.
    RightShoulder {
        /// Where the membership leaves 0.
        a: f64,
        /// Start of the plateau at 1.
        b: f64,
    },
    /// Any other point list.
    Other,
}

impl Membership {
    /// A point list; `x` must increase strictly, `mu` lie in `[0, 1]`, all values finite.
    pub fn from_points(points: Vec<(f64, f64)>) -> Result<Self, FuzzyError> {
        if points.is_empty() {
            return Err(FuzzyError::BadPoints(
                "a membership function needs at least one point".into(),
            ));
        }
        for (i, &(x, y)) in points.iter().enumerate() {
            if !x.is_finite() || !y.is_finite() {
                return Err(FuzzyError::BadPoints(format!(
                    "point {} ({x}, {y}) is not finite",
                    i + 1
                )));
            }
            if !(0.0..=1.0).contains(&y) {
                return Err(FuzzyError::BadPoints(format!(
                    "membership {y} at x = {x} is outside [0, 1]"
                )));
            }
            if i > 0 && x <= points[i - 1].0 {
                return Err(FuzzyError::BadPoints(format!(
                    "x must increase strictly: {x} follows {}",
                    points[i - 1].0
                )));
            }
        }
        Ok(Self { points })
    }

    /// Triangle with feet `a`, `c` and peak `b` (`a < b < c`).
    pub fn triangle(a: f64, b: f64, c: f64) -> Result<Self, FuzzyError> {
        Self::from_points(vec![(a, 0.0), (b, 1.0), (c, 0.0)])
    }

    /// Trapezoid with feet `a`, `d` and plateau `b..c` (`a < b < c < d`).
    pub fn trapezoid(a: f64, b: f64, c: f64, d: f64) -> Result<Self, FuzzyError> {
        Self::from_points(vec![(a, 0.0), (b, 1.0), (c, 1.0), (d, 0.0)])
    }

    /// 1 up to `a`, linear down to 0 at `b` (`a < b`).
    pub fn left_shoulder(a: f64, b: f64) -> Result<Self, FuzzyError> {
        Self::from_points(vec![(a, 1.0), (b, 0.0)])
    }

    /// 0 up to `a`, linear up to 1 at `b` (`a < b`).
    pub fn right_shoulder(a: f64, b: f64) -> Result<Self, FuzzyError> {
        Self::from_points(vec![(a, 0.0), (b, 1.0)])
    }

    /// The defining points.
    pub fn points(&self) -> &[(f64, f64)] {
        &self.points
    }

    /// The membership degree at `x`.
    #[inline]
    pub fn degree(&self, x: f64) -> f64 {
        let p = &self.points;
        let (first, last) = match (p.first(), p.last()) {
            (Some(f), Some(l)) => (*f, *l),
            _ => return 0.0,
        };
        if x <= first.0 {
            return first.1;
        }
        if x >= last.0 {
            return last.1;
        }
        for w in p.windows(2) {
            let (x0, y0) = w[0];
            let (x1, y1) = w[1];
            if x <= x1 {
                return y0 + (y1 - y0) * (x - x0) / (x1 - x0);
            }
        }
        last.1
    }

    /// The classic shape of this point list, if it has one.
    pub fn shape(&self) -> Shape {
        match self.points.as_slice() {
            [(a, 0.0), (b, 1.0), (c, 0.0)] => Shape::Triangle {
                a: *a,
                b: *b,
                c: *c,
            },
            [(a, 0.0), (b, 1.0), (c, 1.0), (d, 0.0)] => Shape::Trapezoid {
                a: *a,
                b: *b,
                c: *c,
                d: *d,
            },
            [(a, 1.0), (b, 0.0)] => Shape::LeftShoulder { a: *a, b: *b },
            [(a, 0.0), (b, 1.0)] => Shape::RightShoulder { a: *a, b: *b },
            _ => Shape::Other,
        }
    }
}

/// `labels.len()` uniformly spaced, overlapping terms over `[lo, hi]`: a left shoulder,
/// triangles, a right shoulder. Neighbouring terms cross at 0.5 and the degrees sum to 1
/// everywhere (a Ruspini partition). Needs at least two labels and `lo < hi`.
pub fn uniform_partition(lo: f64, hi: f64, n: usize) -> Result<Vec<Membership>, FuzzyError> {
    if n < 2 || lo >= hi || !lo.is_finite() || !hi.is_finite() {
        return Err(FuzzyError::Invalid(format!(
            "a uniform partition needs at least two terms and a finite range lo < hi (got {n} terms over {lo} .. {hi})"
        )));
    }
    let step = (hi - lo) / (n - 1) as f64;
    let centre = |i: usize| if i == n - 1 { hi } else { lo + step * i as f64 };
    (0..n)
        .map(|i| {
            if i == 0 {
                Membership::left_shoulder(lo, centre(1))
            } else if i == n - 1 {
                Membership::right_shoulder(centre(n - 2), hi)
            } else {
                Membership::triangle(centre(i - 1), centre(i), centre(i + 1))
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn triangle_degrees() {
        let t = Membership::triangle(0.0, 10.0, 40.0).unwrap();
        assert_eq!(t.degree(-5.0), 0.0);
        assert_eq!(t.degree(5.0), 0.5);
        assert_eq!(t.degree(10.0), 1.0);
        assert_eq!(t.degree(25.0), 0.5);
        assert_eq!(t.degree(45.0), 0.0);
    }

    #[test]
    fn shoulders_hold_their_end_values() {
        let l = Membership::left_shoulder(10.0, 20.0).unwrap();
        assert_eq!(l.degree(0.0), 1.0);
        assert_eq!(l.degree(12.5), 0.75);
        assert_eq!(l.degree(30.0), 0.0);
        let r = Membership::right_shoulder(10.0, 20.0).unwrap();
        assert_eq!(r.degree(0.0), 0.0);
        assert_eq!(r.degree(12.5), 0.25);
        assert_eq!(r.degree(30.0), 1.0);
    }

    #[test]
    fn bad_points_are_rejected() {
        assert!(Membership::from_points(vec![(0.0, 0.0), (0.0, 1.0)]).is_err());
        assert!(Membership::from_points(vec![(0.0, 0.0), (1.0, 1.5)]).is_err());
        assert!(Membership::from_points(vec![(0.0, -0.1)]).is_err());
        assert!(Membership::from_points(vec![(f64::NAN, 0.0)]).is_err());
        assert!(Membership::from_points(vec![]).is_err());
    }

    #[test]
    fn uniform_partition_sums_to_one() {
        let p = uniform_partition(0.0, 255.0, 5).unwrap();
        for k in 0..=510 {
            let x = k as f64 * 0.5;
            let s: f64 = p.iter().map(|m| m.degree(x)).sum();
            assert!((s - 1.0).abs() < 1e-12, "sum {s} at {x}");
        }
        assert_eq!(p[0].shape(), Shape::LeftShoulder { a: 0.0, b: 63.75 });
        assert_eq!(
            p[2].shape(),
            Shape::Triangle {
                a: 63.75,
                b: 127.5,
                c: 191.25
            }
        );
        assert_eq!(
            p[4].shape(),
            Shape::RightShoulder {
                a: 191.25,
                b: 255.0
            }
        );
    }
}

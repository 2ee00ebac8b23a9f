//! Exact centre of gravity of a Mamdani aggregated output set.
//!
//! With min implication each consequent term is clipped at its activation `alpha`
//! (`min(mu(z), alpha)`), and with max aggregation the output set is the pointwise maximum
//! of the clipped terms. Every clipped term is piecewise linear, so their maximum is too.
//! Its breakpoints are: the terms' own vertices, the points where a term crosses its clip
//! level, and the points where two clipped terms cross each other. Between consecutive
//! breakpoints the set is one straight segment, whose area and first moment are exact
//! trapezoid sums:
//!
//! - area   `= (x1 - x0) (y0 + y1) / 2`
//! - moment `= (x1 - x0) (y0 (2 x0 + x1) + y1 (x0 + 2 x1)) / 6`
//!
//! and the centroid is `moment / area` (SPICE Eq. 19). No sampling is involved.

use super::Membership;

/// One clipped consequent set: a term's membership function and its activation.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Clipped<'a> {
    pub membership: &'a Membership,
    pub alpha: f64,
}

/// Area and first moment of the aggregated set over `[lo, hi]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct AreaMoment {
    pub area: f64,
    pub moment: f64,
}

impl AreaMoment {
    /// `moment / area`, or `None` when the set is empty (zero area).
    pub(crate) fn centroid(&self) -> Option<f64> {
        (self.area > 0.0).then(|| self.moment / self.area)
    }
}

/// Runs `f` on a scratch slice of `n` default values: on the stack when `n` is small, so
/// the evaluation hot path does not allocate.
#[inline]
pub(crate) fn with_scratch<T: Copy + Default, R>(n: usize, f: impl FnOnce(&mut [T]) -> R) -> R {
    const STACK: usize = 48;
    if n <= STACK {
        let mut a = [T::default(); STACK];
        f(&mut a[..n])
    } else {
        let mut v = vec![T::default(); n];
        f(&mut v)
    }
}

/// The value at `x` of the point list `p` (held constant beyond its ends), for `x` that
/// never decrease between calls: `cur` is the index of the last point at or left of `x`.
#[inline]
fn value_at(p: &[(f64, f64)], cur: &mut usize, x: f64) -> f64 {
    while *cur + 1 < p.len() && p[*cur + 1].0 <= x {
        *cur += 1;
    }
    let Some(&(x0, y0)) = p.get(*cur) else {
        return 0.0;
    };
    if x <= x0 {
        return y0;
    }
    match p.get(*cur + 1) {
        Some(&(x1, y1)) => y0 + (y1 - y0) * (x - x0) / (x1 - x0),
        None => y0,
    }
}

/// Adds the exact area and moment of `max_k (v0[k] + (v1[k] - v0[k]) t)` over `[x0, x1]`
/// (`t` from 0 to 1): every set is linear there, so the maximum changes slope only where
/// two of them cross. `ts` is scratch for the crossings (at least `2 + n (n - 1) / 2`).
#[inline]
fn integrate_segment(
    x0: f64,
    x1: f64,
    v0: &[f64],
    v1: &[f64],
    ts: &mut [f64],
    out: &mut AreaMoment,
) {
    let n = v0.len();
    ts[0] = 0.0;
    let mut m = 1;
    for a in 0..n {
        for b in a + 1..n {
            let d0 = v0[a] - v0[b];
            let d1 = v1[a] - v1[b];
            if d0 * d1 < 0.0 {
                ts[m] = d0 / (d0 - d1);
                m += 1;
            }
        }
    }
    ts[m] = 1.0;
    m += 1;
    let ts = &mut ts[..m];
    if m > 3 {
        ts.sort_unstable_by(f64::total_cmp);
    }
    let max_at = |t: f64| {
        let mut y = 0.0f64;
        for k in 0..n {
            y = y.max(v0[k] + (v1[k] - v0[k]) * t);
        }
        y
    };
    let dx = x1 - x0;
    let mut ta = ts[0];
    let mut ya = max_at(ta);
    for &tb in ts[1..].iter() {
        let yb = max_at(tb);
        let xa = x0 + dx * ta;
        let xb = x0 + dx * tb;
        let h = xb - xa;
        out.area += h * (ya + yb) * 0.5;
        out.moment += h * (ya * (2.0 * xa + xb) + yb * (xa + 2.0 * xb)) / 6.0;
        ta = tb;
        ya = yb;
    }
}

#[cfg(test)]
/// Exact area and moment of the max-aggregated clipped sets over `[lo, hi]`.
/// Sets with `alpha <= 0` contribute nothing and are skipped.
pub(crate) fn area_moment(lo: f64, hi: f64, sets: &[Clipped<'_>]) -> AreaMoment {
    let active: Vec<Clipped<'_>> = sets.iter().copied().filter(|c| c.alpha > 0.0).collect();
    area_moment_of(lo, hi, active.len(), |k| active[k])
}

/// As [`area_moment`] for the `n` sets `set(0) .. set(n - 1)`, all with `alpha > 0`.
pub(crate) fn area_moment_of<'a>(
    lo: f64,
    hi: f64,
    n: usize,
    set: impl Fn(usize) -> Clipped<'a>,
) -> AreaMoment {
    let mut out = AreaMoment {
        area: 0.0,
        moment: 0.0,
    };
    if n == 0 || lo.partial_cmp(&hi) != Some(std::cmp::Ordering::Less) {
        return out;
    }
    let cap = 2
        + (0..n)
            .map(|k| 2 * set(k).membership.points().len())
            .sum::<usize>();
    with_scratch(cap, |xs: &mut [f64]| {
        // Breakpoints of every clipped set: vertices and clip crossings.
        xs[0] = lo;
        xs[1] = hi;
        let mut len = 2;
        for k in 0..n {
            let c = set(k);
            let p = c.membership.points();
            for (i, &(x0, y0)) in p.iter().enumerate() {
                if x0 > lo && x0 < hi {
                    xs[len] = x0;
                    len += 1;
                }
                if let Some(&(x1, y1)) = p.get(i + 1) {
                    if (y0 - c.alpha) * (y1 - c.alpha) < 0.0 {
                        let x = x0 + (c.alpha - y0) * (x1 - x0) / (y1 - y0);
                        if x > lo && x < hi {
                            xs[len] = x;
                            len += 1;
                        }
                    }
                }
            }
        }
        let xs = &mut xs[..len];
        xs.sort_unstable_by(f64::total_cmp);
        let pairs = n * (n - 1) / 2;
        with_scratch(n, |pts: &mut [&[(f64, f64)]]| {
            with_scratch(n, |cur: &mut [usize]| {
                with_scratch(3 * n + 2 + pairs, |buf: &mut [f64]| {
                    let (alpha, rest) = buf.split_at_mut(n);
                    let (v0, rest) = rest.split_at_mut(n);
                    let (v1, ts) = rest.split_at_mut(n);
                    for k in 0..n {
                        let c = set(k);
                        pts[k] = c.membership.points();
                        alpha[k] = c.alpha;
                        v0[k] = value_at(pts[k], &mut cur[k], xs[0]).min(alpha[k]);
                    }
                    let mut x0 = xs[0];
                    for &x1 in xs[1..].iter() {
                        if x1 <= x0 {
                            continue;
                        }
                        for k in 0..n {
                            v1[k] = value_at(pts[k], &mut cur[k], x1).min(alpha[k]);
                        }
                        if v0.iter().chain(v1.iter()).any(|v| *v > 0.0) {
                            integrate_segment(x0, x1, v0, v1, ts, &mut out);
                        }
                        v0.copy_from_slice(v1);
                        x0 = x1;
                    }
                })
            })
        });
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn full_triangle_centroid_is_its_mean() {
        let t = Membership::triangle(0.0, 10.0, 40.0).unwrap();
        let am = area_moment(
            0.0,
            100.0,
            &[Clipped {
                membership: &t,
                alpha: 1.0,
            }],
        );
        assert!((am.area - 20.0).abs() < 1e-12);
        assert!((am.centroid().unwrap() - 50.0 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn clipped_symmetric_triangle_keeps_its_centre() {
        let t = Membership::triangle(20.0, 50.0, 80.0).unwrap();
        let am = area_moment(
            0.0,
            100.0,
            &[Clipped {
                membership: &t,
                alpha: 0.5,
            }],
        );
        // Trapezoid with base 60, top 30, height 0.5.
        assert!((am.area - 0.5 * (60.0 + 30.0) / 2.0).abs() < 1e-12);
        assert!((am.centroid().unwrap() - 50.0).abs() < 1e-12);
    }

    #[test]
    fn crossing_sets_are_split_at_the_crossing() {
        // Two equal-height triangles overlapping: max is an "M"; by symmetry centroid 50.
        let a = Membership::triangle(0.0, 30.0, 60.0).unwrap();
        let b = Membership::triangle(40.0, 70.0, 100.0).unwrap();
        let sets = [
            Clipped {
                membership: &a,
                alpha: 1.0,
            },
            Clipped {
                membership: &b,
                alpha: 1.0,
            },
        ];
        let am = area_moment(0.0, 100.0, &sets);
        // Each triangle has area 30; the overlap triangle (40..60, peak 1/3 at 50) is counted once.
        let overlap = 20.0 * (1.0 / 3.0) / 2.0;
        assert!((am.area - (60.0 - overlap)).abs() < 1e-12, "{}", am.area);
        assert!((am.centroid().unwrap() - 50.0).abs() < 1e-12);
    }

    #[test]
    fn empty_set_has_no_centroid() {
        let t = Membership::triangle(0.0, 1.0, 2.0).unwrap();
        let am = area_moment(
            0.0,
            10.0,
            &[Clipped {
                membership: &t,
                alpha: 0.0,
            }],
        );
        assert_eq!(am.centroid(), None);
    }
}

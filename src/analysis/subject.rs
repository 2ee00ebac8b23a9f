//! Stage 10: the subject, the lit figure or object the frame is about.
//!
//! The light is read on the subject (stages 11-12), not on the floor or the sky. The user can
//! name it ([`SubjectSpec::Box`], [`SubjectSpec::Mask`]); otherwise it is found:
//!
//! 1. **Saliency**, frequency-tuned (Achanta, Hemami, Estrada & Süsstrunk 2009,
//!    "Frequency-tuned salient region detection"): on a reduced copy of the working image
//!    (longest side [`GRID_SIDE`]) in CIELAB, blurred a little, each cell's distance from the
//!    image's mean colour.
//! 2. A **centre prior** (a Gaussian a third of the frame wide, centred a little above the
//!    middle, where framing puts subjects) and a **lit prior** (the subject is lit: the cube
//!    root of its lightness), multiplied in.
//! 3. Achanta's adaptive threshold (twice the map's mean), 4-connected regions, and the region
//!    with the largest saliency mass; its holes are filled.
//!
//! Its **confidence** is the contrast of the map inside against outside the region, lowered
//! when the region is tiny or fills most of the frame. A user's box is searched the same way
//! with the prior centred on the box, and falls back to the whole box; a user's mask is taken
//! as it is.

use super::luminance::Y_WEIGHTS;

/// Longest side of the grid the saliency is computed on.
pub const GRID_SIDE: usize = 96;
/// Below this confidence the frame is taken to have no subject.
pub const MIN_SUBJECT_CONFIDENCE: f64 = 0.2;

/// Where the subject is, as the user gave it. Coordinates are input-image pixels (after EXIF
/// orientation), x to the right and y down from the top-left corner.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum SubjectSpec {
    /// Found automatically.
    #[default]
    Auto,
    /// A box: `x, y` its top-left corner, `w, h` its size.
    Box {
        /// Left edge, input pixels.
        x: u32,
        /// Top edge, input pixels (y down).
        y: u32,
        /// Width, input pixels.
        w: u32,
        /// Height, input pixels.
        h: u32,
    },
    /// A mask the size of the image: `true` where the subject is.
    Mask {
        /// Mask width, pixels; must equal the image's.
        width: u32,
        /// Mask height, pixels; must equal the image's.
        height: u32,
        /// One flag per pixel, row by row from the top-left.
        pixels: std::sync::Arc<Vec<bool>>,
    },
}

/// A subject the user named that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SubjectError {
    /// The `--subject` box is empty or reaches past the image's edges.
    #[error("subject: the box {x},{y},{w},{h} is not inside the {width}x{height} image")]
    BoxOutside {
        /// The box's left edge, input pixels.
        x: u32,
        /// The box's top edge, input pixels.
        y: u32,
        /// The box's width, input pixels.
        w: u32,
        /// The box's height, input pixels.
        h: u32,
        /// The image's width, pixels.
        width: u32,
        /// The image's height, pixels.
        height: u32,
    },
    /// The `--subject-mask` is not the size of the image.
    #[error("subject-mask: the mask is {mw}x{mh} pixels, the image {width}x{height}")]
    MaskSize {
        /// The mask's width, pixels.
        mw: u32,
        /// The mask's height, pixels.
        mh: u32,
        /// The image's width, pixels.
        width: u32,
        /// The image's height, pixels.
        height: u32,
    },
    /// The `--subject-mask` sets no pixel.
    #[error("subject-mask: the mask is empty (no pixel is set)")]
    MaskEmpty,
}

impl SubjectSpec {
    /// Refuses a box outside (or empty in) a `width` x `height` image, a mask of another
    /// size, an empty mask.
    pub fn check(&self, width: u32, height: u32) -> Result<(), SubjectError> {
        match self {
            SubjectSpec::Auto => Ok(()),
            &SubjectSpec::Box { x, y, w, h } => {
                let inside = w > 0
                    && h > 0
                    && u64::from(x) + u64::from(w) <= u64::from(width)
                    && u64::from(y) + u64::from(h) <= u64::from(height);
                if inside {
                    Ok(())
                } else {
                    Err(SubjectError::BoxOutside {
                        x,
                        y,
                        w,
                        h,
                        width,
                        height,
                    })
                }
            }
            SubjectSpec::Mask {
                width: mw,
                height: mh,
                pixels,
            } => {
                if (*mw, *mh) != (width, height) {
                    Err(SubjectError::MaskSize {
                        mw: *mw,
                        mh: *mh,
                        width,
                        height,
                    })
                } else if !pixels.iter().any(|&p| p) {
                    Err(SubjectError::MaskEmpty)
                } else {
                    Ok(())
                }
            }
        }
    }
}

/// How the subject was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SubjectSource {
    /// Found by saliency with the centre and lit priors.
    Auto,
    /// Searched inside the user's box (or the whole box when the search found nothing).
    Box,
    /// The user's mask, as given.
    Mask,
}

/// The subject on the working image.
#[derive(Debug, Clone, PartialEq)]
pub struct Subject {
    /// Working-image pixels that belong to it.
    pub mask: Vec<bool>,
    /// Its bounding box on the working image: `[x0, y0, x1, y1)`.
    pub bbox: [usize; 4],
    /// Whether it was found or given.
    pub source: SubjectSource,
    /// [0, 1]: found subjects, the saliency contrast inside against outside the region,
    /// lowered for a tiny or frame-filling region (0 when none was found, the whole frame
    /// then standing in); a user's box or mask, 1.
    pub confidence: f64,
}

/// CIELAB (D65) of a linear sRGB colour.
fn lab(rgb: [f32; 3]) -> [f32; 3] {
    let [r, g, b] = rgb.map(|c| c.max(0.0));
    let x = (0.412_456_4 * r + 0.357_576_1 * g + 0.180_437_5 * b) / 0.950_47;
    let y = Y_WEIGHTS[0] * r + Y_WEIGHTS[1] * g + Y_WEIGHTS[2] * b;
    let z = (0.019_333_9 * r + 0.119_192 * g + 0.950_304_1 * b) / 1.088_83;
    let f = |t: f32| {
        if t > 0.008_856 {
            t.cbrt()
        } else {
            7.787 * t + 16.0 / 116.0
        }
    };
    let (fx, fy, fz) = (f(x), f(y), f(z));
    [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}

/// A reduced copy of an interleaved RGB image: cells of `f` x `f` pixels averaged.
struct Grid {
    w: usize,
    h: usize,
    f: usize,
    lab: Vec<[f32; 3]>,
    usable: Vec<bool>,
}

fn grid(rgb: &[f32], w: usize, h: usize, opaque: Option<&[bool]>) -> Grid {
    let f = w.max(h).div_ceil(GRID_SIDE).max(1);
    let (gw, gh) = (w.div_ceil(f), h.div_ceil(f));
    let mut sum = vec![[0.0f32; 4]; gw * gh];
    for r in 0..h {
        for c in 0..w {
            let i = r * w + c;
            if opaque.is_some_and(|o| !o[i]) {
                continue;
            }
            let s = &mut sum[(r / f) * gw + c / f];
            for ch in 0..3 {
                s[ch] += rgb[3 * i + ch];
            }
            s[3] += 1.0;
        }
    }
    let usable = sum.iter().map(|s| s[3] > 0.0).collect();
    let lab = sum
        .iter()
        .map(|s| {
            let n = s[3].max(1.0);
            lab([s[0] / n, s[1] / n, s[2] / n])
        })
        .collect();
    Grid {
        w: gw,
        h: gh,
        f,
        lab,
        usable,
    }
}

/// A separable 1-2-1 blur, twice (about sigma 1 cell), of a 3-channel grid.
fn smooth(v: &[[f32; 3]], w: usize, h: usize) -> Vec<[f32; 3]> {
    let mut a = v.to_vec();
    for _ in 0..2 {
        let mut b = a.clone();
        for r in 0..h {
            for c in 0..w {
                let l = a[r * w + c.saturating_sub(1)];
                let m = a[r * w + c];
                let rr = a[r * w + (c + 1).min(w - 1)];
                for ch in 0..3 {
                    b[r * w + c][ch] = 0.25 * l[ch] + 0.5 * m[ch] + 0.25 * rr[ch];
                }
            }
        }
        for r in 0..h {
            for c in 0..w {
                let u = b[r.saturating_sub(1) * w + c];
                let m = b[r * w + c];
                let d = b[(r + 1).min(h - 1) * w + c];
                for ch in 0..3 {
                    a[r * w + c][ch] = 0.25 * u[ch] + 0.5 * m[ch] + 0.25 * d[ch];
                }
            }
        }
    }
    a
}

/// Labels of 4-connected `true` cells; returns the labels (0 = none) and the count.
fn components(on: &[bool], w: usize, h: usize) -> (Vec<u32>, u32) {
    let mut label = vec![0u32; on.len()];
    let mut next = 0u32;
    let mut stack = Vec::new();
    for start in 0..on.len() {
        if !on[start] || label[start] != 0 {
            continue;
        }
        next += 1;
        label[start] = next;
        stack.push(start);
        while let Some(i) = stack.pop() {
            let (r, c) = (i / w, i % w);
            let mut visit = |j: usize| {
                if on[j] && label[j] == 0 {
                    label[j] = next;
                    stack.push(j);
                }
            };
            if c > 0 {
                visit(i - 1);
            }
            if c + 1 < w {
                visit(i + 1);
            }
            if r > 0 {
                visit(i - w);
            }
            if r + 1 < h {
                visit(i + w);
            }
        }
    }
    (label, next)
}

/// `region` with the holes (off cells not connected to the border) filled.
fn fill_holes(region: &[bool], w: usize, h: usize) -> Vec<bool> {
    let off: Vec<bool> = region.iter().map(|&r| !r).collect();
    let (label, n) = components(&off, w, h);
    let mut touches = vec![false; n as usize + 1];
    for r in 0..h {
        for c in 0..w {
            if r == 0 || c == 0 || r + 1 == h || c + 1 == w {
                touches[label[r * w + c] as usize] = true;
            }
        }
    }
    region
        .iter()
        .zip(&label)
        .map(|(&on, &l)| on || !touches[l as usize])
        .collect()
}

/// The cells inside the convex hull of the `region` cells' centres (Andrew's monotone
/// chain): the found region made solid, its ragged, shadowed edge closed.
fn convex_fill(region: &[bool], w: usize, h: usize) -> Vec<bool> {
    let mut pts: Vec<(f64, f64)> = Vec::new();
    for r in 0..h {
        for c in 0..w {
            if region[r * w + c] {
                pts.push((c as f64, r as f64));
            }
        }
    }
    if pts.len() < 3 {
        return region.to_vec();
    }
    pts.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut hull: Vec<(f64, f64)> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &(f64, f64)>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for &p in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    if hull.len() < 3 {
        return region.to_vec();
    }
    let inside = |p: (f64, f64)| {
        (0..hull.len()).all(|i| cross(hull[i], hull[(i + 1) % hull.len()], p) >= -1e-9)
    };
    (0..w * h)
        .map(|i| region[i] || inside(((i % w) as f64, (i / w) as f64)))
        .collect()
}

/// The most salient lit region inside `window` (grid cells `[x0, y0, x1, y1)`), with its
/// confidence; `None` when the map is flat.
fn salient_region(g: &Grid, window: [usize; 4]) -> Option<(Vec<bool>, f64)> {
    let [x0, y0, x1, y1] = window;
    let smoothed = smooth(&g.lab, g.w, g.h);
    let mut mean = [0.0f64; 3];
    let mut n = 0.0;
    for (i, l) in g.lab.iter().enumerate() {
        if g.usable[i] {
            for ch in 0..3 {
                mean[ch] += l[ch] as f64;
            }
            n += 1.0;
        }
    }
    if n == 0.0 {
        return None;
    }
    let mean = mean.map(|m| (m / n) as f32);
    let (cx, cy) = ((x0 + x1) as f32 / 2.0, y0 as f32 + 0.45 * (y1 - y0) as f32);
    let (sx, sy) = (
        ((x1 - x0) as f32 / 3.0).max(1.0),
        ((y1 - y0) as f32 / 3.0).max(1.0),
    );
    let mut map = vec![0.0f32; g.w * g.h];
    for r in y0..y1 {
        for c in x0..x1 {
            let i = r * g.w + c;
            if !g.usable[i] {
                continue;
            }
            let s = smoothed[i];
            let d =
                ((s[0] - mean[0]).powi(2) + (s[1] - mean[1]).powi(2) + (s[2] - mean[2]).powi(2))
                    .sqrt();
            let (dx, dy) = ((c as f32 + 0.5 - cx) / sx, (r as f32 + 0.5 - cy) / sy);
            let centre = (-0.5 * (dx * dx + dy * dy)).exp();
            let lit = (s[0].max(0.0) / 100.0).cbrt();
            map[i] = d * centre * lit;
        }
    }
    let cells = ((x1 - x0) * (y1 - y0)) as f32;
    let total: f32 = map.iter().sum();
    let peak = map.iter().cloned().fold(0.0f32, f32::max);
    if peak <= 1e-6 || cells == 0.0 {
        return None;
    }
    let threshold = (2.0 * total / cells).min(0.5 * peak);
    let on: Vec<bool> = map.iter().map(|&m| m > threshold).collect();
    let (label, count) = components(&on, g.w, g.h);
    let mut mass = vec![0.0f32; count as usize + 1];
    for (i, &l) in label.iter().enumerate() {
        mass[l as usize] += map[i];
    }
    let best = (1..=count as usize).max_by(|&a, &b| mass[a].total_cmp(&mass[b]))?;
    let region = convex_fill(
        &fill_holes(
            &label
                .iter()
                .map(|&l| l as usize == best)
                .collect::<Vec<_>>(),
            g.w,
            g.h,
        ),
        g.w,
        g.h,
    );
    let (mut m_in, mut n_in, mut m_out, mut n_out) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for r in y0..y1 {
        for c in x0..x1 {
            let i = r * g.w + c;
            if region[i] {
                m_in += map[i] as f64;
                n_in += 1.0;
            } else {
                m_out += map[i] as f64;
                n_out += 1.0;
            }
        }
    }
    let m_in = m_in / n_in.max(1.0);
    let m_out = m_out / n_out.max(1.0);
    let share = n_in / cells as f64;
    let contrast = ((m_in - m_out) / m_in.max(1e-12)).clamp(0.0, 1.0);
    let size = if share < 0.01 {
        share / 0.01
    } else if share > 0.8 {
        ((1.0 - share) / 0.2).max(0.0)
    } else {
        1.0
    };
    Some((region, contrast * size))
}

/// The grid region back on the working image, with its bounding box.
fn to_working(g: &Grid, region: &[bool], w: usize, h: usize) -> (Vec<bool>, [usize; 4]) {
    let mut mask = vec![false; w * h];
    let mut bbox = [w, h, 0, 0];
    for r in 0..h {
        for c in 0..w {
            if region[(r / g.f) * g.w + c / g.f] {
                mask[r * w + c] = true;
                bbox = [
                    bbox[0].min(c),
                    bbox[1].min(r),
                    bbox[2].max(c + 1),
                    bbox[3].max(r + 1),
                ];
            }
        }
    }
    if bbox[2] <= bbox[0] {
        bbox = [0, 0, w, h];
    }
    (mask, bbox)
}

/// The subject of a working image (`w` x `h`, interleaved linear RGB), as `spec` says. A box
/// or mask is in input pixels; `scale` is input pixels per working pixel. The spec must have
/// passed [`SubjectSpec::check`] against the input's size.
pub fn find(
    rgb: &[f32],
    w: usize,
    h: usize,
    opaque: Option<&[bool]>,
    spec: &SubjectSpec,
    scale: f64,
) -> Subject {
    let g = grid(rgb, w, h, opaque);
    let whole = [0, 0, g.w, g.h];
    match spec {
        SubjectSpec::Auto => match salient_region(&g, whole) {
            Some((region, confidence)) => {
                let (mask, bbox) = to_working(&g, &region, w, h);
                Subject {
                    mask,
                    bbox,
                    source: SubjectSource::Auto,
                    confidence,
                }
            }
            None => Subject {
                mask: vec![true; w * h],
                bbox: [0, 0, w, h],
                source: SubjectSource::Auto,
                confidence: 0.0,
            },
        },
        &SubjectSpec::Box { x, y, w: bw, h: bh } => {
            let to_w = |v: u32, n: usize| ((v as f64 / scale) as usize).min(n);
            let (x0, y0) = (to_w(x, w), to_w(y, h));
            let x1 = (((x + bw) as f64 / scale).ceil() as usize).clamp(x0 + 1, w);
            let y1 = (((y + bh) as f64 / scale).ceil() as usize).clamp(y0 + 1, h);
            let mut mask = vec![false; w * h];
            for r in y0..y1 {
                mask[r * w + x0..r * w + x1].fill(true);
            }
            // The salient region within the box, when it is clear; else the whole box.
            let window = [x0 / g.f, y0 / g.f, x1.div_ceil(g.f), y1.div_ceil(g.f)];
            if let Some((region, confidence)) = salient_region(&g, window) {
                if confidence >= MIN_SUBJECT_CONFIDENCE {
                    let (inner, _) = to_working(&g, &region, w, h);
                    let both: Vec<bool> = inner.iter().zip(&mask).map(|(a, b)| *a && *b).collect();
                    if both.iter().filter(|&&b| b).count() * 10 >= (x1 - x0) * (y1 - y0) {
                        mask = both;
                    }
                }
            }
            Subject {
                mask,
                bbox: [x0, y0, x1, y1],
                source: SubjectSource::Box,
                confidence: 1.0,
            }
        }
        SubjectSpec::Mask {
            width: mw, pixels, ..
        } => {
            let mw = *mw as usize;
            let mut mask = vec![false; w * h];
            let mut bbox = [w, h, 0, 0];
            for (i, _) in pixels.iter().enumerate().filter(|(_, &p)| p) {
                let (c, r) = (
                    ((i % mw) as f64 / scale) as usize,
                    ((i / mw) as f64 / scale) as usize,
                );
                let (c, r) = (c.min(w - 1), r.min(h - 1));
                mask[r * w + c] = true;
                bbox = [
                    bbox[0].min(c),
                    bbox[1].min(r),
                    bbox[2].max(c + 1),
                    bbox[3].max(r + 1),
                ];
            }
            Subject {
                mask,
                bbox,
                source: SubjectSource::Mask,
                confidence: 1.0,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A lit, warm disc at (cx, cy) radius r on a dim grey textured background.
    fn disc(w: usize, h: usize, cx: f32, cy: f32, rad: f32) -> Vec<f32> {
        let mut v = Vec::with_capacity(w * h * 3);
        for r in 0..h {
            for c in 0..w {
                let d = ((c as f32 - cx).powi(2) + (r as f32 - cy).powi(2)).sqrt();
                let px = if d < rad {
                    [0.6, 0.4, 0.3]
                } else {
                    let t = 0.02 * ((r * 5 + c * 3) % 4) as f32;
                    [0.05 + t, 0.05 + t, 0.06 + t]
                };
                v.extend_from_slice(&px);
            }
        }
        v
    }

    #[test]
    fn a_lit_disc_is_found_where_it_is() {
        let (w, h) = (200, 150);
        for (cx, cy) in [(100.0, 70.0), (70.0, 60.0), (130.0, 90.0)] {
            let s = find(
                &disc(w, h, cx, cy, 30.0),
                w,
                h,
                None,
                &SubjectSpec::Auto,
                1.0,
            );
            let [x0, y0, x1, y1] = s.bbox;
            let mid = ((x0 + x1) as f32 / 2.0, (y0 + y1) as f32 / 2.0);
            assert!(
                (mid.0 - cx).abs() < 6.0 && (mid.1 - cy).abs() < 6.0,
                "{:?}",
                s.bbox
            );
            assert!(
                (x1 - x0) as f32 > 50.0 && ((x1 - x0) as f32) < 72.0,
                "{:?}",
                s.bbox
            );
            assert!(s.confidence > 0.5, "{}", s.confidence);
        }
    }

    #[test]
    fn a_flat_frame_has_no_confident_subject() {
        let flat = vec![0.3f32; 120 * 90 * 3];
        let s = find(&flat, 120, 90, None, &SubjectSpec::Auto, 1.0);
        assert!(s.confidence < MIN_SUBJECT_CONFIDENCE, "{}", s.confidence);
    }

    #[test]
    fn user_boxes_and_masks_are_checked_and_scaled() {
        let spec = SubjectSpec::Box {
            x: 10,
            y: 20,
            w: 100,
            h: 50,
        };
        assert!(spec.check(110, 70).is_ok());
        assert!(matches!(
            spec.check(109, 70),
            Err(SubjectError::BoxOutside { .. })
        ));
        let zero = SubjectSpec::Box {
            x: 0,
            y: 0,
            w: 0,
            h: 5,
        };
        assert!(zero.check(10, 10).is_err());
        let img = vec![0.2f32; 60 * 40 * 3];
        let s = find(&img, 60, 40, None, &spec, 2.0);
        assert_eq!(s.bbox, [5, 10, 55, 35]);
        let pixels = std::sync::Arc::new((0..100 * 80).map(|i| i % 100 >= 50).collect());
        let mask = SubjectSpec::Mask {
            width: 100,
            height: 80,
            pixels,
        };
        assert!(mask.check(100, 80).is_ok());
        assert!(matches!(
            mask.check(80, 100),
            Err(SubjectError::MaskSize { .. })
        ));
        let empty = SubjectSpec::Mask {
            width: 2,
            height: 2,
            pixels: std::sync::Arc::new(vec![false; 4]),
        };
        assert_eq!(empty.check(2, 2), Err(SubjectError::MaskEmpty));
        let s = find(&vec![0.2f32; 50 * 40 * 3], 50, 40, None, &mask, 2.0);
        assert_eq!(s.bbox, [25, 0, 50, 40]);
    }
}

//! Stage 10: the subject, the lit figure or object the frame is about.
//!
//! The light is read on the subject (stages 11-12), not on the floor or the sky. The user can
//! name it ([`SubjectSpec::Box`], [`SubjectSpec::Mask`]); otherwise it is found:
//!
//! 1. **Saliency**, two cues that must agree (their geometric mean, each scaled to its
//!    largest value), on a reduced copy of the working image (longest side [`GRID_SIDE`]) in
//!    CIELAB, blurred a little:
//!    - the **minimum barrier distance** from the frame's border (Zhang, Sclaroff, Lin, Shen,
//!      Price & Mech 2015, "Minimum Barrier Salient Object Detection at 80 FPS"): the least,
//!      over all paths to the border, of the path's range of values, summed over L, a and b.
//!      The background is what reaches the border without crossing an edge. The border is
//!      the top, left and right sides: a figure is cut by the bottom of the frame far more
//!      often than by its top (head room), and with the bottom as a seed it would join the
//!      background;
//!    - the distance from the image's mean colour (frequency-tuned saliency, Achanta,
//!      Hemami, Estrada & Süsstrunk 2009). Alone it was pulled to whatever is most colourful
//!      (a blue poster, a green plant) rather than to the grey figure in front; alone, the
//!      barrier distance takes in everything enclosed beside the figure (a bookcase).
//! 2. A **centre prior** (a Gaussian a third of the frame wide, centred a little above the
//!    middle, where framing puts subjects) and a **lit prior** (the subject is lit: the cube
//!    root of its lightness), multiplied in.
//! 3. Achanta's adaptive threshold (twice the map's mean), 4-connected regions, and the region
//!    with the largest saliency mass; its holes are filled. That region is the subject's
//!    [`Subject::core`]; its convex hull, which closes the shadow side a figure's saliency
//!    leaves out, is the [`Subject::mask`].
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
    /// The pixels that were salient themselves, before the convex hull closed the found
    /// region's shadow side and concavities (which takes in the background between a head
    /// and its shoulders): where the subject's own edges are read (its hardness). The mask
    /// itself for a subject the user gave.
    pub core: Vec<bool>,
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

/// Raster passes of the fast minimum barrier distance transform (Zhang et al. 2015, FastMBD):
/// three forward and backward pairs, enough on a grid this size.
const BARRIER_PASSES: usize = 3;

/// Each usable cell's minimum barrier distance, summed over the three channels, from the
/// seeds inside `window` (grid cells `[x0, y0, x1, y1)`): the window's top row and its left
/// and right columns, and every cell next to an unusable (transparent) one. A path's barrier
/// is the range (largest minus smallest) of the values along it; a cell's distance is the
/// least barrier of any 4-connected path from a seed, found by raster scans that keep each
/// cell's path's running minimum and maximum (the scans approximate the exact transform
/// closely: Zhang et al.'s error bound). Cells out of the window or unusable get 0.
fn barrier_distance(v: &[[f32; 3]], usable: &[bool], w: usize, window: [usize; 4]) -> Vec<f32> {
    let [x0, y0, x1, y1] = window;
    let mut total = vec![0.0f32; v.len()];
    if x1 <= x0 || y1 <= y0 {
        return total;
    }
    let seed = |r: usize, c: usize| {
        let i = r * w + c;
        r == y0
            || c == x0
            || c + 1 == x1
            || (c > x0 && !usable[i - 1])
            || (c + 1 < x1 && !usable[i + 1])
            || (r > y0 && !usable[i - w])
            || (r + 1 < y1 && !usable[i + w])
    };
    let mut dist = vec![f32::INFINITY; v.len()];
    let mut hi = vec![0.0f32; v.len()];
    let mut lo = vec![0.0f32; v.len()];
    for ch in 0..3 {
        let plane: Vec<f32> = v.iter().map(|p| p[ch]).collect();
        for r in y0..y1 {
            for c in x0..x1 {
                let i = r * w + c;
                let x = plane[i];
                hi[i] = x;
                lo[i] = x;
                dist[i] = if usable[i] && seed(r, c) {
                    0.0
                } else {
                    f32::INFINITY
                };
            }
        }
        // One step of the scan: cell i takes the path through its neighbour j when that
        // path's barrier is lower.
        let relax = |i: usize, j: usize, dist: &mut [f32], hi: &mut [f32], lo: &mut [f32]| {
            if !usable[i] || !dist[j].is_finite() {
                return;
            }
            let x = plane[i];
            let (h, l) = (hi[j].max(x), lo[j].min(x));
            if h - l < dist[i] {
                dist[i] = h - l;
                hi[i] = h;
                lo[i] = l;
            }
        };
        for _ in 0..BARRIER_PASSES {
            for r in y0..y1 {
                for c in x0..x1 {
                    let i = r * w + c;
                    if r > y0 {
                        relax(i, i - w, &mut dist, &mut hi, &mut lo);
                    }
                    if c > x0 {
                        relax(i, i - 1, &mut dist, &mut hi, &mut lo);
                    }
                }
            }
            for r in (y0..y1).rev() {
                for c in (x0..x1).rev() {
                    let i = r * w + c;
                    if r + 1 < y1 {
                        relax(i, i + w, &mut dist, &mut hi, &mut lo);
                    }
                    if c + 1 < x1 {
                        relax(i, i + 1, &mut dist, &mut hi, &mut lo);
                    }
                }
            }
        }
        for r in y0..y1 {
            for c in x0..x1 {
                let i = r * w + c;
                if dist[i].is_finite() {
                    total[i] += dist[i];
                }
            }
        }
    }
    total
}

/// The most salient lit region inside `window` (grid cells `[x0, y0, x1, y1)`) made solid
/// by its convex hull, the region itself before the hull (holes filled), and its
/// confidence; `None` when the map is flat.
///
/// The map is the geometric mean of the barrier distance and the mean-colour distance, each
/// over its largest value in the window, times the centre and lit priors.
fn salient_region(g: &Grid, window: [usize; 4]) -> Option<(Vec<bool>, Vec<bool>, f64)> {
    let [x0, y0, x1, y1] = window;
    let smoothed = smooth(&g.lab, g.w, g.h);
    let barrier = barrier_distance(&smoothed, &g.usable, g.w, window);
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
    let contrast: Vec<f32> = smoothed
        .iter()
        .map(|s| {
            ((s[0] - mean[0]).powi(2) + (s[1] - mean[1]).powi(2) + (s[2] - mean[2]).powi(2)).sqrt()
        })
        .collect();
    let top = |v: &[f32]| {
        let mut m = 0.0f32;
        for r in y0..y1 {
            for c in x0..x1 {
                if g.usable[r * g.w + c] {
                    m = m.max(v[r * g.w + c]);
                }
            }
        }
        m.max(1e-6)
    };
    let (top_barrier, top_contrast) = (top(&barrier), top(&contrast));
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
            let d = (barrier[i] / top_barrier * contrast[i] / top_contrast).sqrt();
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
    let core = fill_holes(
        &label
            .iter()
            .map(|&l| l as usize == best)
            .collect::<Vec<_>>(),
        g.w,
        g.h,
    );
    let region = convex_fill(&core, g.w, g.h);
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
    Some((region, core, contrast * size))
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
            Some((region, core, confidence)) => {
                let (mask, bbox) = to_working(&g, &region, w, h);
                Subject {
                    mask,
                    core: to_working(&g, &core, w, h).0,
                    bbox,
                    source: SubjectSource::Auto,
                    confidence,
                }
            }
            None => Subject {
                mask: vec![true; w * h],
                core: vec![true; w * h],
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
            let mut core = mask.clone();
            if let Some((region, salient, confidence)) = salient_region(&g, window) {
                if confidence >= MIN_SUBJECT_CONFIDENCE {
                    let within = |cells: &[bool]| -> Vec<bool> {
                        let (inner, _) = to_working(&g, cells, w, h);
                        inner.iter().zip(&mask).map(|(a, b)| *a && *b).collect()
                    };
                    let both = within(&region);
                    if both.iter().filter(|&&b| b).count() * 10 >= (x1 - x0) * (y1 - y0) {
                        core = within(&salient);
                        mask = both;
                    }
                }
            }
            Subject {
                mask,
                core,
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
                core: mask.clone(),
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

    /// The barrier of a path is its range of values: a cell inside a closed ring of 10 on a
    /// field of 0 is 10 from the border whatever the path, a cell outside it 0; the bottom
    /// row is no seed, so a ring open at the bottom still encloses; open at the top it does
    /// not (the inside, 3, is then 3 away).
    #[test]
    fn the_barrier_distance_is_the_range_along_the_least_path() {
        let (w, h) = (9usize, 7usize);
        let field = |open_top: bool, open_bottom: bool| {
            let mut v = vec![[0.0f32; 3]; w * h];
            for r in 1..h - 1 {
                for c in 2..w - 2 {
                    let ring = r == 1 || r == h - 2 || c == 2 || c == w - 3;
                    let gap = c == w / 2 && ((open_top && r == 1) || (open_bottom && r == h - 2));
                    v[r * w + c][0] = if gap {
                        0.0
                    } else if ring {
                        10.0
                    } else {
                        3.0
                    };
                }
            }
            // The ring reaches the bottom row when open there, so the gap meets the bottom.
            if open_bottom {
                for c in 2..w - 2 {
                    v[(h - 1) * w + c][0] = if c == w / 2 { 0.0 } else { 10.0 };
                }
            }
            v
        };
        let usable = vec![true; w * h];
        let centre = 3 * w + w / 2;
        let closed = barrier_distance(&field(false, false), &usable, w, [0, 0, w, h]);
        assert_eq!(closed[centre], 10.0);
        assert_eq!(closed[w / 2], 0.0, "the border is a seed");
        assert_eq!(closed[2 * w + 3], 10.0);
        let bottom = barrier_distance(&field(false, true), &usable, w, [0, 0, w, h]);
        assert_eq!(bottom[centre], 10.0, "the bottom row is no seed");
        let top = barrier_distance(&field(true, false), &usable, w, [0, 0, w, h]);
        assert_eq!(
            top[centre], 3.0,
            "open at the top, the inside joins the border"
        );
        // A transparent cell is background: its neighbours are seeds.
        let mut holed = usable.clone();
        holed[centre - w] = false;
        let t = barrier_distance(&field(false, false), &holed, w, [0, 0, w, h]);
        assert_eq!(t[centre], 0.0);
    }

    /// A grey figure cut by the bottom of the frame, on a warm textured wall, beside a
    /// saturated green plant near the left edge: the figure is the subject. The mean-colour
    /// distance alone (frequency-tuned saliency) picks the plant.
    #[test]
    fn a_grey_figure_is_found_beside_a_colourful_prop() {
        let (w, h) = (192usize, 144usize);
        let mut v = Vec::with_capacity(w * h * 3);
        for r in 0..h {
            for c in 0..w {
                let (x, y) = (c as f32 / 2.0, r as f32 / 2.0);
                let t = 0.03 * ((r / 2 * 5 + c / 2 * 3) % 4) as f32;
                let figure = ((34.0..62.0).contains(&x) && y >= 36.0)
                    || (x - 48.0).powi(2) + (y - 25.0).powi(2) < 81.0;
                let plant = (4.0..20.0).contains(&x) && (20.0..40.0).contains(&y);
                let px = if figure {
                    [0.30, 0.30, 0.32]
                } else if plant {
                    [0.04, 0.45, 0.05]
                } else {
                    [0.20 + t, 0.10 + 0.5 * t, 0.07 + 0.3 * t]
                };
                v.extend_from_slice(&px);
            }
        }
        let s = find(&v, w, h, None, &SubjectSpec::Auto, 1.0);
        let [x0, y0, x1, y1] = s.bbox;
        assert!(x0 >= 60 && x1 <= 132, "{:?}", s.bbox);
        assert!(y1 > 120 && y0 < 90, "{:?}", s.bbox);
        assert!(s.confidence >= MIN_SUBJECT_CONFIDENCE, "{}", s.confidence);
        // What was salient lies inside the hull-closed mask.
        assert!(s.core.iter().any(|&c| c));
        assert!(s.core.iter().zip(&s.mask).all(|(c, m)| !c || *m));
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
        assert_eq!(s.core, s.mask, "a user's mask is its own core");
    }
}

//! Stage 12: the key light read on the subject: direction, key/fill ratio, level, hardness.
//!
//! **The key's direction** is SAIL's own reading (stage 5: theta from 3x3 centres of mass,
//! beta from intensity runs along theta's axis, Pentland 1982's tilt in another form) taken on
//! the **subject alone** instead of the whole frame's threshold stencil, on the blurred linear
//! Y with clipped pixels left out. On realistic frames the whole-frame stencil holds the floor,
//! walls and props, so theta follows where the frame is bright; on the subject it follows the
//! shading. The unit vector in camera coordinates (x right, y up, z towards the camera) is
//! `(sin a cos theta, sin a sin theta, cos a)` with `a` the angle off the camera axis, read
//! from where the subject's shading turns along theta's axis on a diffuse sphere's scale
//! (`lit_extent`; `asin(beta)` where the profile is too flat: beta's calibration makes a
//! diffuse sphere lit at `a` give `beta = sin a`, but on a figure its runs stop at the first
//! shadow and read keys well round as nearly frontal). Its
//! confidence is SAIL's (the mean window vector's length), scaled down for small subjects and
//! by the subject's own confidence. (A robust Lambertian fit on normals inflated from the
//! silhouette, after Johnson & Farid 2005 and Lopez-Moreno et al. 2010, was tried: exact on
//! spheres, it read 20-40° worse than this on the benchmark's found subjects, whose
//! silhouettes are too rough to give normals. `docs/analysis.md` has the figures.)
//!
//! **The key/fill ratio** is the lit side against the shadow side: along theta's image axis,
//! the brighter half of the subject's quarter nearest the light over the median of its
//! quarter farthest from it: the contrast a gaffer meters across a face.
//!
//! **The level**, in exposure values against middle grey (0.18 linear): `key_level_ev` of the
//! subject's lit side, `frame_level_ev` of the whole frame's mean linear Y. A low-key frame
//! is a negative number.
//!
//! **Hardness** is read from the width of the edges around the subject (its own shading and
//! the shadows it casts nearby): on `log Y`, a sharp step's largest gradient grows as the
//! derivative scale shrinks, a soft transition's does not. At the edge peaks (non-maximum
//! suppression), the strongest fifth's gradient at [`FINE_SIGMA`] over that at
//! [`COARSE_SIGMA`] maps to [0, 1]: 1 a point-like source, 0 a very large soft one.

use super::blur;
use super::subject::Subject;

/// Linear Y at or above this is clipped and left out.
pub const CLIPPED_Y: f32 = 0.95;
/// Derivative scales for the hardness, working pixels.
pub const FINE_SIGMA: f64 = 1.0;
/// See [`FINE_SIGMA`].
pub const COARSE_SIGMA: f64 = 3.0;
/// Pixels the subject is shrunk by before its edges are read for the hardness: its
/// silhouette against the background is always sharp, whatever the light.
const HARDNESS_ERODE: usize = 6;
/// Middle grey, linear: 0 EV.
pub const MIDDLE_GREY: f64 = 0.18;

/// What the subject's shading says about the key.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeyReading {
    /// Unit vector towards the key, camera coordinates (x right, y up, z towards camera).
    pub direction: [f64; 3],
    /// [0, 1]: how far `direction` can be trusted.
    pub direction_confidence: f64,
    /// Lit side over shadow side, >= 1.
    pub key_fill_ratio: f64,
    /// [0, 1]: how far `key_fill_ratio` can be trusted.
    pub ratio_confidence: f64,
    /// log2(lit side's linear Y / 0.18).
    pub key_level_ev: f64,
    /// log2(frame's mean linear Y / 0.18).
    pub frame_level_ev: f64,
    /// [0, 1]: how far `key_level_ev` can be trusted.
    pub level_confidence: f64,
    /// [0, 1]: 1 hard (point-like source), 0 very soft.
    pub hardness: f64,
    /// [0, 1]: how far `hardness` can be trusted.
    pub hardness_confidence: f64,
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mid = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(mid, f64::total_cmp);
    *m
}

/// `mask` shrunk by `r` pixels (a square structuring element): the pixels whose every
/// neighbour within `r` is in the mask.
fn eroded(mask: &[bool], w: usize, h: usize, r: usize) -> Vec<bool> {
    // One pass per axis: a pixel stays when the run of 2r + 1 pixels centred on it lies
    // wholly inside the image and the mask (a prefix count of each line).
    let pass = |m: &[bool], lines: usize, len: usize, at: &dyn Fn(usize, usize) -> usize| {
        let mut out = vec![false; w * h];
        let mut count = vec![0usize; len + 1];
        for line in 0..lines {
            for k in 0..len {
                count[k + 1] = count[k] + usize::from(m[at(line, k)]);
            }
            for k in r..len.saturating_sub(r) {
                out[at(line, k)] = count[k + r + 1] - count[k - r] == 2 * r + 1;
            }
        }
        out
    };
    let across = pass(mask, h, w, &|row, col| row * w + col);
    pass(&across, w, h, &|col, row| row * w + col)
}

/// [`hardness_on`] at every edge peak of the window (the tests' reading of a whole frame).
#[cfg(test)]
fn hardness(y: &[f32], w: usize, h: usize, window: [usize; 4]) -> (f64, f64) {
    hardness_on(y, w, h, window, None)
}

/// The gradient energy of `log Y` at two scales over a window, at the edge peaks inside
/// `inside` only (every peak of the window without it); the hardness in [0, 1] and a
/// confidence.
fn hardness_on(
    y: &[f32],
    w: usize,
    h: usize,
    window: [usize; 4],
    inside: Option<&[bool]>,
) -> (f64, f64) {
    let logy: Vec<f32> = y.iter().map(|&v| (v.max(0.0) + 0.01).ln()).collect();
    let fine = blur::gaussian_blur(&logy, w, h, 1, FINE_SIGMA);
    let coarse = blur::gaussian_blur(&logy, w, h, 1, COARSE_SIGMA);
    let [x0, y0, x1, y1] = window;
    let grad = |p: &[f32], r: usize, c: usize| -> f64 {
        let dx = (p[r * w + c + 1] - p[r * w + c - 1]) as f64 / 2.0;
        let dy = (p[(r + 1) * w + c] - p[(r - 1) * w + c]) as f64 / 2.0;
        (dx * dx + dy * dy).sqrt()
    };
    // Edge peaks: pixels whose fine-scale gradient is a maximum across the edge (non-maximum
    // suppression along the gradient, quantised to 4 directions).
    let mut peaks = Vec::new();
    for r in y0.max(2)..y1.min(h.saturating_sub(2)) {
        for c in x0.max(2)..x1.min(w.saturating_sub(2)) {
            if inside.is_some_and(|m| !m[r * w + c]) {
                continue;
            }
            let g = grad(&fine, r, c);
            if g < 1e-4 {
                continue;
            }
            let dx = (fine[r * w + c + 1] - fine[r * w + c - 1]) as f64;
            let dy = (fine[(r + 1) * w + c] - fine[(r - 1) * w + c]) as f64;
            let a = dy.atan2(dx).to_degrees().rem_euclid(180.0);
            let (or, oc): (isize, isize) = if !(22.5..157.5).contains(&a) {
                (0, 1)
            } else if a < 67.5 {
                (1, 1)
            } else if a < 112.5 {
                (1, 0)
            } else {
                (1, -1)
            };
            let at = |dr: isize, dc: isize| {
                grad(
                    &fine,
                    (r as isize + dr) as usize,
                    (c as isize + dc) as usize,
                )
            };
            if g >= at(or, oc) && g >= at(-or, -oc) {
                peaks.push((g, grad(&coarse, r, c)));
            }
        }
    }
    if peaks.len() < 10 {
        return (0.5, 0.0);
    }
    // The strongest fifth of the edge peaks.
    peaks.sort_by(|a, b| b.0.total_cmp(&a.0));
    let top = &peaks[..(peaks.len() / 5).max(10)];
    let f: f64 = top.iter().map(|p| p.0).sum();
    let c: f64 = top.iter().map(|p| p.1).sum();
    if c <= 1e-9 {
        return (0.5, 0.0);
    }
    // A step gives COARSE/FINE (3), a wide ramp 1.
    let ratio = f / c;
    let top_ratio = COARSE_SIGMA / FINE_SIGMA;
    let hard = ((ratio - 1.0) / (top_ratio - 1.0)).clamp(0.0, 1.0);
    // Edges weaker than a 10 % step say little.
    let strength = (top.iter().map(|p| p.0).sum::<f64>() / top.len() as f64 / 0.05).min(1.0);
    (hard, strength)
}

/// Bins of the shading profile along theta's axis.
const PROFILE_BINS: usize = 24;
/// Subject pixels a profile bin needs to count.
const PROFILE_MIN_PIXELS: usize = 4;
/// The lit end of a profile must be at least this many times its dark end.
const PROFILE_MIN_CONTRAST: f64 = 1.3;

/// The lit share of the subject's extent along the light's image axis (`theta`, radians):
/// the subject's pixels projected on the axis (2nd to 98th percentile, in
/// [`PROFILE_BINS`] bins), each bin's median Y, and the share of bins brighter than halfway
/// between the darkest and the brightest. On a diffuse sphere lit from `a` off the view
/// axis the shading turns at `-cos a` of the radius, so the share falls from about 0.85
/// (frontal) to 0.25 (from the side) and below (from behind). `None` for a profile too flat
/// or too short to say.
fn lit_extent(y: &[f32], w: usize, h: usize, mask: &[bool], theta: f64) -> Option<f64> {
    let (ct, st) = (theta.cos(), theta.sin());
    let mut along: Vec<(f64, f32)> = Vec::new();
    for r in 0..h {
        for c in 0..w {
            let i = r * w + c;
            if mask[i] {
                along.push((c as f64 * ct - r as f64 * st, y[i]));
            }
        }
    }
    if along.len() < PROFILE_BINS * PROFILE_MIN_PIXELS * 2 {
        return None;
    }
    along.sort_by(|a, b| a.0.total_cmp(&b.0));
    let n = along.len();
    let (lo, hi) = (along[n / 50].0, along[n - 1 - n / 50].0);
    if hi - lo < PROFILE_BINS as f64 / 2.0 {
        return None;
    }
    let mut bins: Vec<Vec<f64>> = vec![Vec::new(); PROFILE_BINS];
    for &(u, v) in &along {
        if (lo..=hi).contains(&u) {
            let b = (((u - lo) / (hi - lo)) * PROFILE_BINS as f64) as usize;
            bins[b.min(PROFILE_BINS - 1)].push(f64::from(v));
        }
    }
    let profile: Vec<f64> = bins
        .iter_mut()
        .filter(|b| b.len() >= PROFILE_MIN_PIXELS)
        .map(|b| median(b))
        .collect();
    if profile.len() < PROFILE_BINS / 2 {
        return None;
    }
    let top = profile.iter().cloned().fold(f64::MIN, f64::max);
    let bottom = profile.iter().cloned().fold(f64::MAX, f64::min);
    if top < PROFILE_MIN_CONTRAST * bottom.max(1e-6) {
        return None;
    }
    // Each bin counts as lit by how far it lies between a quarter and three quarters of
    // the way from the darkest to the brightest: a count above halfway, made continuous.
    let lit = |v: f64| (((v - bottom) / (top - bottom) - 0.25) / 0.5).clamp(0.0, 1.0);
    Some(profile.iter().map(|&v| lit(v)).sum::<f64>() / profile.len() as f64)
}

/// The off-axis angle (degrees) of a key whose lit share ([`lit_extent`]) is `share`, on
/// the scale of a diffuse sphere: the share of spheres lit from 0 to 150 degrees off the
/// axis, computed once by the same reading, inverted by linear interpolation.
fn off_axis_of_extent(share: f64) -> f64 {
    static TABLE: std::sync::OnceLock<Vec<(f64, f64)>> = std::sync::OnceLock::new();
    let table = TABLE.get_or_init(|| {
        let (w, h, rad) = (120usize, 120usize, 50.0);
        let mut out: Vec<(f64, f64)> = Vec::new();
        for step in 0..=30 {
            let a = f64::from(step) * 5.0;
            let l = [a.to_radians().sin(), 0.0, a.to_radians().cos()];
            let mut y = vec![0.0f32; w * h];
            let mut mask = vec![false; w * h];
            for r in 0..h {
                for c in 0..w {
                    let dx = (c as f64 + 0.5 - w as f64 / 2.0) / rad;
                    let dy = -(r as f64 + 0.5 - h as f64 / 2.0) / rad;
                    let q = dx * dx + dy * dy;
                    if q < 1.0 {
                        let d = dx * l[0] + dy * l[1] + (1.0 - q).sqrt() * l[2];
                        y[r * w + c] = (0.8 * d.max(0.0) + 0.05) as f32;
                        mask[r * w + c] = true;
                    }
                }
            }
            if let Some(share) = lit_extent(&y, w, h, &mask, 0.0) {
                out.push((a, share));
            }
        }
        // From the angle of the largest share on (near-frontal keys shade both limbs alike),
        // kept non-increasing so that the inverse is a function.
        let top = (0..out.len())
            .max_by(|&i, &j| out[i].1.total_cmp(&out[j].1))
            .unwrap_or(0);
        let mut lowest = f64::MAX;
        out.split_off(top)
            .into_iter()
            .map(|(a, share)| {
                lowest = lowest.min(share);
                (a, lowest)
            })
            .collect()
    });
    let Some(&(first_a, first_s)) = table.first() else {
        return 45.0;
    };
    if share >= first_s {
        return first_a;
    }
    for pair in table.windows(2) {
        let ((a0, s0), (a1, s1)) = (pair[0], pair[1]);
        if share <= s0 && share >= s1 {
            return if s0 - s1 > 1e-9 {
                a0 + (a1 - a0) * (s0 - share) / (s0 - s1)
            } else {
                a0
            };
        }
    }
    table.last().map_or(90.0, |&(a, _)| a)
}

/// Reads the key on `subject` in a working image's linear Y plane (`w` x `h`).
/// `frame_mean_y` is the whole frame's mean linear Y.
pub fn read(y: &[f32], w: usize, h: usize, subject: &Subject, frame_mean_y: f64) -> KeyReading {
    read_with_colour(y, None, w, h, subject, frame_mean_y)
}

/// How far (in r and g chromaticity) a subject pixel may lie from the brightest pixels'
/// chromaticity and still count as their material in the profile of [`lit_extent`].
const SAME_MATERIAL: f32 = 0.06;

/// The subject's pixels of the material its brightest part is made of (chromaticity within
/// [`SAME_MATERIAL`] of the brightest tenth's median), so that a darker material beside it
/// (a blue coat under a face, the wall a found subject's outline takes in) does not read as
/// shadow. The whole mask where that leaves too few pixels for the profile of
/// [`lit_extent`] (its bins' minimum), or without colour. However small a share of the
/// subject the material is, it is the material the key is read on: a head is a fifth of a
/// bust's outline.
fn lit_material(y: &[f32], rgb: Option<&[f32]>, mask: &[bool]) -> Vec<bool> {
    let Some(rgb) = rgb else {
        return mask.to_vec();
    };
    let chroma = |i: usize| {
        let (r, g, b) = (rgb[3 * i], rgb[3 * i + 1], rgb[3 * i + 2]);
        let s = (r + g + b).max(1e-6);
        [r / s, g / s]
    };
    let mut lit: Vec<(f32, usize)> = (0..mask.len())
        .filter(|&i| mask[i] && y[i] < CLIPPED_Y && y[i] > 0.0)
        .map(|i| (y[i], i))
        .collect();
    if lit.len() < 100 {
        return mask.to_vec();
    }
    lit.sort_by(|a, b| b.0.total_cmp(&a.0));
    let top = &lit[..lit.len() / 10];
    let mut rs: Vec<f64> = top.iter().map(|&(_, i)| f64::from(chroma(i)[0])).collect();
    let mut gs: Vec<f64> = top.iter().map(|&(_, i)| f64::from(chroma(i)[1])).collect();
    let c0 = [median(&mut rs) as f32, median(&mut gs) as f32];
    let out: Vec<bool> = (0..mask.len())
        .map(|i| {
            mask[i] && {
                let c = chroma(i);
                (c[0] - c0[0]).abs() <= SAME_MATERIAL && (c[1] - c0[1]).abs() <= SAME_MATERIAL
            }
        })
        .collect();
    if out.iter().filter(|&&b| b).count() < PROFILE_BINS * PROFILE_MIN_PIXELS * 2 {
        return mask.to_vec();
    }
    out
}

/// [`read`], with the working image's linear RGB (interleaved) where there is one: the
/// key's angle off the axis is then read on the subject's lit material alone.
pub fn read_with_colour(
    y: &[f32],
    rgb: Option<&[f32]>,
    w: usize,
    h: usize,
    subject: &Subject,
    frame_mean_y: f64,
) -> KeyReading {
    let smooth = blur::gaussian_blur(y, w, h, 1, 1.0);
    // The paper's stencil within the subject: Otsu's threshold on the subject's own
    // histogram keeps its lit part, as beta's calibration assumes.
    let y8 = super::luminance::quantise_plane(&smooth);
    let threshold = super::stencil::otsu(&super::stencil::histogram(&y8, Some(&subject.mask)));
    let fg: Vec<bool> = (0..w * h)
        .map(|i| subject.mask[i] && y[i] < CLIPPED_Y && y8[i] > threshold)
        .collect();
    let frame_level_ev = (frame_mean_y.max(1e-6) / MIDDLE_GREY).log2();
    let [x0, y0, x1, y1] = subject.bbox;
    let (mw, mh) = ((x1 - x0) / 4, (y1 - y0) / 4);
    let window = [
        x0.saturating_sub(mw),
        y0.saturating_sub(mh),
        (x1 + mw).min(w),
        (y1 + mh).min(h),
    ];
    // The hardness is read inside what was salient (not the hull's background), shrunk.
    let interior = eroded(&subject.core, w, h, HARDNESS_ERODE);
    let (hard, hard_conf) = hardness_on(y, w, h, window, Some(&interior));
    // SAIL's theta and beta on the subject alone.
    let d = super::direction::analyse(&smooth, &fg, w, h);
    let t = d.theta.to_radians();
    // How far round the key is: from where the shading turns along theta's axis, read on
    // a diffuse sphere's scale; beta's own (asin beta) where the profile is too flat.
    let material = lit_material(&smooth, rgb, &subject.mask);
    let off_axis = lit_extent(&smooth, w, h, &material, t)
        .map(off_axis_of_extent)
        .unwrap_or_else(|| d.beta.clamp(0.0, 1.0).asin().to_degrees())
        .to_radians();
    let direction = [
        off_axis.sin() * t.cos(),
        off_axis.sin() * t.sin(),
        off_axis.cos(),
    ];
    let size = (d.windows as f64 / 300.0).min(1.0);
    let direction_confidence = (d.confidence * size * subject.confidence.max(0.0)).clamp(0.0, 1.0);
    // The lit side and the shadow side: the quarters of the subject nearest to and farthest
    // from the light along its image-plane axis.
    let (ct, st) = (t.cos(), t.sin());
    let mut along: Vec<(f64, f64)> = Vec::new();
    for r in 0..h {
        for c in 0..w {
            let i = r * w + c;
            if subject.mask[i] && y[i] < CLIPPED_Y && y[i] > 0.0 {
                along.push((c as f64 * ct - r as f64 * st, smooth[i] as f64));
            }
        }
    }
    if along.len() < 20 {
        let mean = along.iter().map(|p| p.1).sum::<f64>() / along.len().max(1) as f64;
        return KeyReading {
            direction: [0.0, 0.0, 1.0],
            direction_confidence: 0.0,
            key_fill_ratio: 1.0,
            ratio_confidence: 0.0,
            key_level_ev: (mean.max(1e-6) / MIDDLE_GREY).log2(),
            frame_level_ev,
            level_confidence: 0.0,
            hardness: hard,
            hardness_confidence: hard_conf * 0.5,
        };
    }
    along.sort_by(|a, b| b.0.total_cmp(&a.0));
    let q = along.len() / 4;
    let mut lit: Vec<f64> = along[..q].iter().map(|p| p.1).collect();
    let mut shadow: Vec<f64> = along[along.len() - q..].iter().map(|p| p.1).collect();
    // The lit side's bright half: the part the key reaches squarely.
    lit.sort_by(|a, b| b.total_cmp(a));
    let lit_y = lit[..lit.len().div_ceil(2)].iter().sum::<f64>() / lit.len().div_ceil(2) as f64;
    let shadow_y = median(&mut shadow).max(1e-4);
    KeyReading {
        direction,
        direction_confidence,
        key_fill_ratio: (lit_y / shadow_y).clamp(1.0, 256.0),
        ratio_confidence: direction_confidence,
        key_level_ev: (lit_y.max(1e-6) / MIDDLE_GREY).log2(),
        frame_level_ev,
        level_confidence: ((along.len() as f64) / 500.0).min(1.0) * subject.confidence.max(0.2),
        hardness: hard,
        hardness_confidence: hard_conf,
    }
}

#[cfg(test)]
mod tests {
    use super::super::subject::SubjectSource;
    use super::*;

    /// A Lambertian sphere (albedo 0.7) of radius `rad` at the centre of `w` x `h`, lit by
    /// a distant light `l` (camera coordinates) of irradiance `e` plus ambient `amb`.
    fn sphere(w: usize, h: usize, rad: f64, l: [f64; 3], e: f64, amb: f64) -> (Vec<f32>, Subject) {
        let (cx, cy) = (w as f64 / 2.0, h as f64 / 2.0);
        let mut y = vec![0.02f32; w * h];
        let mut mask = vec![false; w * h];
        for r in 0..h {
            for c in 0..w {
                let (dx, dy) = ((c as f64 + 0.5 - cx) / rad, -(r as f64 + 0.5 - cy) / rad);
                let q = dx * dx + dy * dy;
                if q < 1.0 {
                    let n = [dx, dy, (1.0 - q).sqrt()];
                    let d = (n[0] * l[0] + n[1] * l[1] + n[2] * l[2]).max(0.0);
                    y[r * w + c] = (0.7 * (e * d + amb)) as f32;
                    mask[r * w + c] = true;
                }
            }
        }
        let s = Subject {
            core: mask.clone(),
            mask,
            bbox: [0, 0, w, h],
            source: SubjectSource::Mask,
            confidence: 1.0,
        };
        (y, s)
    }

    fn unit(phi_deg: f64, alpha_deg: f64) -> [f64; 3] {
        let (p, a) = (phi_deg.to_radians(), alpha_deg.to_radians());
        [a.sin() * p.cos(), a.sin() * p.sin(), a.cos()]
    }

    fn angle(a: [f64; 3], b: [f64; 3]) -> f64 {
        (a[0] * b[0] + a[1] * b[1] + a[2] * b[2])
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees()
    }

    #[test]
    fn a_sphere_gives_its_light_in_three_dimensions() {
        for phi in (0..360).step_by(30) {
            // beta's calibration reads grazing keys (80°) about 20° too frontal: not held here.
            for alpha in [30.0, 45.0, 60.0] {
                let l = unit(phi as f64, alpha);
                let (y, s) = sphere(160, 120, 50.0, l, 0.8, 0.05);
                let k = read(&y, 160, 120, &s, 0.1);
                let tilt = k.direction[1].atan2(k.direction[0]).to_degrees();
                let dt = ((tilt - phi as f64 + 540.0) % 360.0 - 180.0).abs();
                assert!(dt < 4.0, "phi {phi} alpha {alpha}: tilt {tilt}");
                assert!(
                    angle(k.direction, l) < 20.0,
                    "phi {phi} alpha {alpha}: {:?}",
                    k.direction
                );
                assert!(k.direction_confidence > 0.2, "{}", k.direction_confidence);
            }
        }
    }

    #[test]
    fn how_far_round_the_key_is_follows_the_terminator_at_any_level_size_and_fill() {
        // Another radius, frame, ambient level and exposure than the table's spheres.
        for alpha in [30.0, 45.0, 60.0, 75.0, 90.0, 110.0] {
            for (e, amb, rad) in [(0.8, 0.05, 40.0), (0.2, 0.01, 55.0), (0.6, 0.15, 45.0)] {
                let l = unit(135.0, alpha);
                let (y, s) = sphere(150, 130, rad, l, e, amb);
                let k = read(&y, 150, 130, &s, 0.1);
                let off = k.direction[2].clamp(-1.0, 1.0).acos().to_degrees();
                assert!(
                    (off - alpha).abs() < 8.0,
                    "alpha {alpha}, light {e}, ambient {amb}, radius {rad}: read {off:.1}"
                );
            }
        }
        // The table is a function: a larger lit share is a more frontal key.
        let mut last = f64::MIN;
        for share in (1..=20).rev().map(|i| f64::from(i) / 20.0) {
            let a = off_axis_of_extent(share);
            assert!(a >= last, "share {share}: {a} after {last}");
            last = a;
        }
    }

    #[test]
    fn the_ratio_follows_the_fill_and_the_level_follows_the_light() {
        let l = unit(0.0, 70.0);
        let (y2, s) = sphere(160, 120, 50.0, l, 0.8, 0.4);
        let (y8, _) = sphere(160, 120, 50.0, l, 0.8, 0.1);
        let r2 = read(&y2, 160, 120, &s, 0.1).key_fill_ratio;
        let r8 = read(&y8, 160, 120, &s, 0.1).key_fill_ratio;
        // Lit side (0.8 n·l + amb, n·l > 0.75) over the unlit side (amb).
        assert!(r2 > 2.0 && r2 < 3.5, "{r2}");
        assert!(r8 > 6.5 && r8 < 10.0, "{r8}");
        let (dim, _) = sphere(160, 120, 50.0, l, 0.2, 0.025);
        let a = read(&y8, 160, 120, &s, 0.1).key_level_ev;
        let b = read(&dim, 160, 120, &s, 0.1).key_level_ev;
        assert!((a - b - 2.0).abs() < 0.1, "{a} {b}");
    }

    #[test]
    fn a_mirrored_image_mirrors_the_light() {
        let l = unit(40.0, 60.0);
        let (y, s) = sphere(160, 120, 50.0, l, 0.8, 0.05);
        let mirrored: Vec<f32> = (0..120 * 160)
            .map(|i| y[(i / 160) * 160 + 159 - i % 160])
            .collect();
        let a = read(&y, 160, 120, &s, 0.1).direction;
        let b = read(&mirrored, 160, 120, &s, 0.1).direction;
        assert!(
            (a[0] + b[0]).abs() < 0.02 && (a[1] - b[1]).abs() < 0.02,
            "{a:?} {b:?}"
        );
    }

    #[test]
    fn a_sharp_shadow_is_harder_than_a_soft_one() {
        let (w, h) = (120, 90);
        let edge = |width: f64| -> Vec<f32> {
            (0..w * h)
                .map(|i| {
                    let c = (i % w) as f64 - 60.0;
                    // A logistic penumbra `width` pixels wide.
                    let t = 1.0 / (1.0 + (-4.0 * c / width.max(1e-9)).exp());
                    (0.05 + 0.5 * t) as f32
                })
                .collect()
        };
        let (sharp, _) = hardness(&edge(0.5), w, h, [0, 0, w, h]);
        let (soft, _) = hardness(&edge(20.0), w, h, [0, 0, w, h]);
        assert!(sharp > 0.7 && soft < 0.2, "{sharp} {soft}");
    }

    #[test]
    fn erosion_shrinks_a_mask_by_its_radius_on_every_side() {
        let (w, h) = (20, 16);
        // A 10 x 8 block from (3, 4), and an odd pixel that erodes away.
        let mut mask: Vec<bool> = (0..w * h)
            .map(|i| (3..13).contains(&(i % w)) && (4..12).contains(&(i / w)))
            .collect();
        mask[w + 17] = true;
        let e = eroded(&mask, w, h, 2);
        let kept: Vec<(usize, usize)> = (0..w * h)
            .filter(|&i| e[i])
            .map(|i| (i % w, i / w))
            .collect();
        assert_eq!(kept.len(), 6 * 4);
        assert!(kept
            .iter()
            .all(|&(x, y)| (5..11).contains(&x) && (6..10).contains(&y)));
    }

    /// A disk of radius 45 centred at (`cx`, 60) whose inside turns from lit (right) to dark
    /// (left) through a penumbra about 25 pixels wide, on `background(x)` outside it; the
    /// picture's Y and the disk's mask.
    fn penumbra_disk(
        w: usize,
        h: usize,
        cx: f64,
        background: impl Fn(f64) -> f32,
    ) -> (Vec<f32>, Vec<bool>) {
        let inside = |i: usize| {
            let (x, y) = ((i % w) as f64 - cx, (i / w) as f64 - 60.0);
            x * x + y * y <= 45.0 * 45.0
        };
        let y = (0..w * h)
            .map(|i| {
                let x = (i % w) as f64;
                if inside(i) {
                    let t = 1.0 / (1.0 + (-4.0 * (x - cx) / 25.0).exp());
                    (0.08 + 0.6 * t) as f32
                } else {
                    background(x)
                }
            })
            .collect();
        (y, (0..w * h).map(inside).collect())
    }

    #[test]
    fn a_sharp_silhouette_round_a_softly_shaded_subject_reads_soft_inside() {
        // A disk on a dark background (its outline a step) whose inside turns from lit to
        // dark through a wide penumbra: the frame's edges read hard, the interior soft.
        let (w, h) = (160, 120);
        let (y, mask) = penumbra_disk(w, h, 80.0, |_| 0.01);
        let window = [0, 0, w, h];
        let (whole, _) = hardness(&y, w, h, window);
        let interior = eroded(&mask, w, h, HARDNESS_ERODE);
        let (inner, _) = hardness_on(&y, w, h, window, Some(&interior));
        assert!(
            whole > 0.7 && inner < 0.3,
            "whole frame {whole}, interior {inner}"
        );
    }

    /// A bright, warm head that is a fifth of its subject's pixels, above a dark blue coat
    /// and beside the wall its outline takes in: the material is the head's alone.
    #[test]
    fn the_lit_material_is_the_heads_even_as_a_fifth_of_the_subject() {
        let (w, h) = (100usize, 100usize);
        let mut rgb = vec![0.0f32; w * h * 3];
        let mut y = vec![0.0f32; w * h];
        let mask = vec![true; w * h];
        for i in 0..w * h {
            let (r, c) = (i / w, i % w);
            let px = if r < 20 {
                // The head: warm skin, brighter to the left.
                let k = 0.3 + 0.5 * (1.0 - c as f32 / w as f32);
                [0.9 * k, 0.6 * k, 0.45 * k]
            } else if c < 50 {
                [0.05, 0.07, 0.2]
            } else {
                [0.12, 0.12, 0.12]
            };
            rgb[3 * i..3 * i + 3].copy_from_slice(&px);
            y[i] = 0.2126 * px[0] + 0.7152 * px[1] + 0.0722 * px[2];
        }
        let m = lit_material(&y, Some(&rgb), &mask);
        let head = (0..w * h).filter(|&i| i / w < 20);
        assert!(head.clone().all(|i| m[i]), "the whole head is its material");
        assert!(
            (0..w * h).filter(|&i| m[i]).count() == head.count(),
            "nothing else is"
        );
    }

    /// The hull of a found subject takes in background beside it, here a sharp-edged
    /// stripe (a bookcase's side); the hardness is read inside what was salient (the core),
    /// so the softly shaded disk reads soft. Read on the hull it reads hard.
    #[test]
    fn the_hardness_is_read_on_the_salient_core_not_the_hulls_background() {
        let (w, h) = (200, 120);
        let (y, core) = penumbra_disk(w, h, 70.0, |x| {
            if (140.0..150.0).contains(&x) {
                0.6
            } else {
                0.02
            }
        });
        let hull: Vec<bool> = (0..w * h)
            .map(|i| core[i] || ((i % w) < 170 && (15..105).contains(&(i / w))))
            .collect();
        let subject = |mask: &[bool], core: &[bool]| Subject {
            mask: mask.to_vec(),
            core: core.to_vec(),
            bbox: [0, 0, w, h],
            source: SubjectSource::Auto,
            confidence: 1.0,
        };
        let on_core = read(&y, w, h, &subject(&hull, &core), 0.1).hardness;
        let on_hull = read(&y, w, h, &subject(&hull, &hull), 0.1).hardness;
        assert!(
            on_core < 0.3 && on_hull > 0.7,
            "on the core {on_core}, on the hull {on_hull}"
        );
    }
}

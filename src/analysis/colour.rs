//! Stage 7: average colour (and the pixel classification stage 8 uses).
//!
//! Works on the working image before the blur (area-averaged, linear RGB), opaque pixels
//! only. A pixel is **chromatic** when, in HSV of its sRGB encoding (the hexcone HSV of the
//! `palette` crate and OpenCV; computed inline per pixel and checked against `palette`), saturation S > [`MIN_SATURATION`] and value V > [`MIN_VALUE`]:
//! greys (low S) and blacks (low V) are left out so they cannot darken or wash out the mean.
//! The average is the mean of the chromatic pixels **in linear light** (the physically
//! meaningful mix of their light), written back as 8-bit sRGB. `chromatic` is the fraction of
//! opaque pixels that counted; with none, there is no average and no hue.

// The items the criterion benches time (`__bench`, feature `bench`) are public there only.
#![cfg_attr(not(feature = "bench"), allow(unreachable_pub))]

#[cfg(test)]
use palette::{FromColor, Hsv, Srgb};
use rayon::prelude::*;

use super::hues::{self, HUE_BINS};
#[cfg(test)]
use super::srgb::linear_to_srgb_fast;
use super::srgb::{encode_lut, encode_with, srgb8_lut, EncodeLut};
use crate::common::colour::linear_to_srgb8;
use crate::protocol::Colour;

/// Saturation cut-off: S must exceed it for a pixel to count as chromatic.
pub(crate) const MIN_SATURATION: f32 = 0.15;
/// Value cut-off: V must exceed it for a pixel to count as chromatic.
pub(crate) const MIN_VALUE: f32 = 0.1;

/// HSV (hue degrees in [0, 360), S, V in [0, 1]) of a linear RGB pixel, via its sRGB encoding.
#[cfg(test)]
pub(crate) fn hsv_of_linear(rgb: [f32; 3]) -> (f32, f32, f32) {
    let s = Srgb::new(
        linear_to_srgb_fast(rgb[0]),
        linear_to_srgb_fast(rgb[1]),
        linear_to_srgb_fast(rgb[2]),
    );
    let hsv: Hsv = Hsv::from_color(s);
    let mut h = hsv.hue.into_positive_degrees();
    if !(0.0..360.0).contains(&h) {
        h = 0.0;
    }
    (h, hsv.saturation, hsv.value)
}

/// HSV saturation and value of encoded sRGB (S = (max - min) / max, V = max, as `palette`
/// and OpenCV define them), without the hue.
#[inline]
pub(crate) fn saturation_value(e: [f32; 3]) -> (f32, f32) {
    let max = e[0].max(e[1]).max(e[2]);
    let min = e[0].min(e[1]).min(e[2]);
    let s = if max > 0.0 { (max - min) / max } else { 0.0 };
    (s, max)
}

/// HSV hue in degrees, [0, 360), of encoded sRGB: the hexcone formula `palette` and OpenCV
/// use (checked against `palette` in the tests); 0 for greys. Written with selects rather than
/// branches, so that a loop over pixels of mixed hues does not stall on mispredictions.
#[inline]
pub(crate) fn hue_degrees(e: [f32; 3]) -> f32 {
    let max = e[0].max(e[1]).max(e[2]);
    let min = e[0].min(e[1]).min(e[2]);
    let d = max - min;
    let grey = d.is_nan() || d <= 0.0;
    let d = if grey { 1.0 } else { d };
    let (num, offset) = if max == e[0] {
        (e[1] - e[2], 0.0)
    } else if max == e[1] {
        (e[2] - e[0], 2.0)
    } else {
        (e[0] - e[1], 4.0)
    };
    let h = (num / d + offset) * 60.0;
    let h = if h < 0.0 { h + 360.0 } else { h };
    if !grey && (0.0..360.0).contains(&h) {
        h
    } else {
        0.0
    }
}

#[derive(Clone)]
struct Acc {
    sum: [f64; 3],
    chromatic: u64,
    opaque: u64,
    hist: Vec<u64>,
}

impl Acc {
    fn new() -> Acc {
        Acc {
            sum: [0.0; 3],
            chromatic: 0,
            opaque: 0,
            hist: vec![0; HUE_BINS],
        }
    }
    fn merge(mut self, o: Acc) -> Acc {
        for (a, b) in self.sum.iter_mut().zip(o.sum) {
            *a += b;
        }
        self.chromatic += o.chromatic;
        self.opaque += o.opaque;
        for (a, b) in self.hist.iter_mut().zip(o.hist) {
            *a += b;
        }
        self
    }
}

/// Pixels per block of [`accumulate`]'s structure-of-arrays passes.
const BLOCK: usize = 64;

crate::common::simd::wide_fn! {
/// The sums of one run of pixels: the inner loop of [`analyse`]. Pixels go in blocks of
/// [`BLOCK`] through passes over plain arrays (encode each channel, classify, find the hue
/// bin, sum the chromatic ones), which the compiler turns into vector code with selects for
/// the branches of the per-pixel formulas; only the histogram update stays scalar. Pixels
/// that do not count land in a spare bin past the last hue. `codes`, when given, are the
/// pixels' exact 8-bit sRGB codes: then S, H and V come from them directly (no look-up).
fn accumulate(pixels: Option<&[f32]>, codes: Option<&[u8]>, opaque: Option<&[bool]>, lut: &EncodeLut) -> Acc {
    const SPARE: usize = HUE_BINS;
    let mut hist = [[0u32; HUE_BINS + 1]; 4];
    let mut sum = [0.0f64; 3];
    let mut opaque_count = 0u64;
    let n = pixels.map_or(0, |p| p.len()).max(codes.map_or(0, |c| c.len())) / 3;
    let linear = srgb8_lut();
    let mut e = [[0.0f32; BLOCK]; 3];
    let mut lin = [[0.0f32; BLOCK]; 3];
    let mut counts = [false; BLOCK];
    let mut bins = [0u16; BLOCK];
    // V's threshold on the scale of `e`: encoded values in [0, 1], or codes in [0, 255]. For
    // codes, V > 0.1 is code >= 26 either way (25.5 lies between two codes).
    let min_value = if codes.is_some() {
        MIN_VALUE * 255.0
    } else {
        MIN_VALUE
    };
    for start in (0..n).step_by(BLOCK) {
        let len = BLOCK.min(n - start);
        match (pixels, codes) {
            (Some(pixels), _) => {
                for (j, p) in pixels[start * 3..(start + len) * 3].chunks_exact(3).enumerate() {
                    for k in 0..3 {
                        lin[k][j] = p[k];
                    }
                }
            }
            (None, Some(codes)) => {
                for (j, c) in codes[start * 3..(start + len) * 3].chunks_exact(3).enumerate() {
                    for k in 0..3 {
                        lin[k][j] = linear[c[k] as usize];
                    }
                }
            }
            (None, None) => {}
        }
        match codes {
            Some(codes) => {
                // The codes themselves, 0-255: S and H are ratios of differences, the same
                // at any scale (and computed from exact integers here), and V is compared
                // with the threshold scaled by 255 (below).
                for (j, c) in codes[start * 3..(start + len) * 3].chunks_exact(3).enumerate() {
                    for k in 0..3 {
                        e[k][j] = f32::from(c[k]);
                    }
                }
            }
            None => {
                for (ek, lk) in e.iter_mut().zip(&lin) {
                    for (ej, &lj) in ek.iter_mut().zip(lk) {
                        *ej = encode_with(lut, lj);
                    }
                }
            }
        }
        for lk in lin.iter_mut() {
            for l in lk.iter_mut() {
                *l = l.clamp(0.0, 1.0);
            }
        }
        for j in 0..len {
            let px = [e[0][j], e[1][j], e[2][j]];
            let (s, v) = saturation_value(px);
            counts[j] = s > MIN_SATURATION && v > min_value;
            // hue_degrees is finite and in [0, 360); clamped to the last bin and truncated
            // (the bin is the whole degree) without a checked cast, which would not vectorise.
            let h = hue_degrees(px).max(0.0).min((HUE_BINS - 1) as f32);
            // SAFETY: `h` is finite and in [0, HUE_BINS - 1] (`max` also maps NaN to 0).
            bins[j] = unsafe { h.to_int_unchecked::<i32>() } as u16;
        }
        if let Some(op) = opaque {
            for (c, &o) in counts.iter_mut().zip(&op[start..start + len]) {
                *c &= o;
            }
            opaque_count += op[start..start + len].iter().filter(|&&o| o).count() as u64;
        } else {
            opaque_count += len as u64;
        }
        for (b, &c) in bins.iter_mut().zip(&counts) {
            *b = if c { *b } else { SPARE as u16 };
        }
        // Eight partial sums per channel (pixel j to lane j % 8): independent additions,
        // so this vectorises; a fixed order, so it is deterministic.
        for (k, lk) in lin.iter().enumerate() {
            let mut lanes = [0.0f32; 8];
            let (lk, ck) = (&lk[..len], &counts[..len]);
            for (l8, c8) in lk.chunks_exact(8).zip(ck.chunks_exact(8)) {
                for i in 0..8 {
                    lanes[i] += if c8[i] { l8[i] } else { 0.0 };
                }
            }
            let tail = len - len % 8;
            for (i, (&l, &c)) in lk[tail..].iter().zip(&ck[tail..]).enumerate() {
                lanes[i] += if c { l } else { 0.0 };
            }
            sum[k] += lanes.iter().map(|&v| v as f64).sum::<f64>();
        }
        // Four histograms take pixels in turn, so a run of equal bins (greys all land in the
        // spare one) does not wait on one counter's previous increment.
        for (j, &b) in bins[..len].iter().enumerate() {
            hist[j % 4][b as usize] += 1;
        }
    }
    let mut a = Acc::new();
    for (k, h) in a.hist.iter_mut().enumerate() {
        *h = hist.iter().map(|part| part[k] as u64).sum();
    }
    a.chromatic = a.hist.iter().sum();
    a.opaque = opaque_count;
    a.sum = sum;
    a
}
}

// The whole-buffer entry the tests and the benches (`__bench`) call.
#[cfg_attr(not(any(test, feature = "bench")), allow(dead_code))]
/// Average colour, chromatic fraction and dominant hues of linear RGB pixels.
pub fn analyse(rgb: &[f32], opaque: Option<&[bool]>) -> Colour {
    analyse_with_codes(rgb, None, opaque)
}

/// [`analyse`] of 8-bit sRGB pixels given by their codes alone: the same result as
/// [`analyse_with_codes`] with their linear light, which is looked up as needed instead of
/// stored.
pub(crate) fn analyse_codes(codes: &[u8], opaque: Option<&[bool]>) -> Colour {
    summarise(codes.len() / 3, |range| {
        accumulate(
            None,
            Some(&codes[range.start * 3..range.end * 3]),
            opaque.map(|o| &o[range]),
            encode_lut(),
        )
    })
}

/// [`analyse`], given also the exact 8-bit sRGB codes of the same pixels (`codes.len() ==
/// rgb.len()`), as a still or frame analysed at its own resolution has them: the codes are
/// then the HSV input, exactly, and the encoding step is skipped.
pub(crate) fn analyse_with_codes(
    rgb: &[f32],
    codes: Option<&[u8]>,
    opaque: Option<&[bool]>,
) -> Colour {
    let codes = codes.filter(|c| c.len() == rgb.len());
    summarise(rgb.len() / 3, |range| {
        accumulate(
            Some(&rgb[range.start * 3..range.end * 3]),
            codes.map(|c| &c[range.start * 3..range.end * 3]),
            opaque.map(|o| &o[range]),
            encode_lut(),
        )
    })
}

/// Runs `chunk` over the `n` pixels in chunks (in parallel), adds the sums in order (the
/// same answer on any thread count) and turns them into the colour statistics.
fn summarise(n: usize, chunk: impl Fn(std::ops::Range<usize>) -> Acc + Sync) -> Colour {
    const CHUNK: usize = 8192;
    let acc = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| chunk(c * CHUNK..((c + 1) * CHUNK).min(n)))
        .collect::<Vec<_>>()
        .into_iter()
        .fold(Acc::new(), Acc::merge);
    if acc.chromatic == 0 {
        return Colour {
            average: None,
            chromatic: 0.0,
            hues: Vec::new(),
        };
    }
    let m = acc.chromatic as f64;
    let average = [
        linear_to_srgb8((acc.sum[0] / m) as f32),
        linear_to_srgb8((acc.sum[1] / m) as f32),
        linear_to_srgb8((acc.sum[2] / m) as f32),
    ];
    Colour {
        average: Some(average),
        chromatic: acc.chromatic as f64 / acc.opaque.max(1) as f64,
        hues: hues::dominant_hues(&acc.hist),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::common::colour::srgb8_to_linear;

    fn lin(c: [u8; 3]) -> [f32; 3] {
        [
            srgb8_to_linear(c[0]),
            srgb8_to_linear(c[1]),
            srgb8_to_linear(c[2]),
        ]
    }

    #[test]
    fn hsv_matches_known_values() {
        let (h, s, v) = hsv_of_linear(lin([255, 0, 0]));
        assert!(h.abs() < 0.01 && (s - 1.0).abs() < 1e-4 && (v - 1.0).abs() < 1e-4);
        let (h, _, _) = hsv_of_linear(lin([0, 0, 255]));
        assert!((h - 240.0).abs() < 0.01);
        // Asymmetric: orange (255, 128, 0) has hue ~30.1.
        let (h, s, v) = hsv_of_linear(lin([255, 128, 0]));
        assert!((h - 30.1).abs() < 0.2, "{h}");
        assert!((s - 1.0).abs() < 1e-3 && (v - 1.0).abs() < 1e-3);
        // A pink just past 360 wraps: (255, 0, 32) is about 352.5.
        let (h, _, _) = hsv_of_linear(lin([255, 0, 32]));
        assert!((h - 352.5).abs() < 0.2, "{h}");
    }

    #[test]
    fn saturation_value_and_hue_agree_with_palette() {
        let mut rng = crate::testing::Rng(0x0123_4567_89AB_CDEF);
        for _ in 0..20_000 {
            let mut c = [0.0f32; 3];
            for v in &mut c {
                *v = (rng.next_u64() >> 40) as f32 / (1u64 << 24) as f32;
            }
            let hsv: Hsv = Hsv::from_color(Srgb::new(c[0], c[1], c[2]));
            let (s, v) = saturation_value(c);
            assert!(
                (s - hsv.saturation).abs() < 1e-5 && (v - hsv.value).abs() < 1e-6,
                "{c:?}"
            );
            if s > 1e-3 {
                let d = crate::common::geometry::angular_distance_deg(
                    f64::from(hue_degrees(c)),
                    f64::from(hsv.hue.into_positive_degrees()),
                );
                assert!(
                    d < 1e-2,
                    "{c:?}: {} vs {}",
                    hue_degrees(c),
                    hsv.hue.into_positive_degrees()
                );
            }
        }
    }

    #[test]
    fn exact_codes_give_the_same_colour_as_encoding_the_linear_values() {
        // Random 8-bit pixels away from the S and V cut-offs (where a 1e-4 encoding error
        // could flip the class): both paths classify alike and bin alike.
        let mut rng = crate::testing::Rng(0x9E37_79B9_7F4A_7C15);
        let mut codes = Vec::new();
        while codes.len() < 3 * 5000 {
            let mut c = [0u8; 3];
            for v in &mut c {
                *v = (rng.next_u64() >> 56) as u8;
            }
            let e = c.map(|v| v as f32 / 255.0);
            let (s, v) = saturation_value(e);
            let h = hue_degrees(e);
            let near_bin_edge = (h - h.round()).abs() < 0.01;
            if (s - MIN_SATURATION).abs() > 0.01 && (v - MIN_VALUE).abs() > 0.01 && !near_bin_edge {
                codes.extend_from_slice(&c);
            }
        }
        let rgb: Vec<f32> = codes.iter().map(|&c| srgb8_to_linear(c)).collect();
        let opaque: Vec<bool> = (0..codes.len() / 3).map(|i| i % 7 != 3).collect();
        for op in [None, Some(opaque.as_slice())] {
            assert_eq!(
                analyse_with_codes(&rgb, Some(&codes), op),
                analyse(&rgb, op)
            );
        }
        // Codes of the wrong length are ignored rather than misread.
        assert_eq!(
            analyse_with_codes(&rgb, Some(&codes[3..]), None),
            analyse(&rgb, None)
        );
    }

    #[test]
    fn codes_alone_give_the_same_colour_as_codes_with_their_linear_light() {
        let codes = crate::testing::Rng(0x5DEE_CE66_D1CE_4E5B).bytes(3 * 20_000);
        let rgb: Vec<f32> = codes.iter().map(|&c| srgb8_to_linear(c)).collect();
        let opaque: Vec<bool> = (0..codes.len() / 3).map(|i| i % 5 != 1).collect();
        for op in [None, Some(opaque.as_slice())] {
            let direct = analyse_codes(&codes, op);
            assert_eq!(direct, analyse_with_codes(&rgb, Some(&codes), op));
            assert!(direct.chromatic > 0.3 && !direct.hues.is_empty());
        }
    }

    #[test]
    fn value_threshold_falls_between_codes_25_and_26_on_both_paths() {
        // V > 0.1: 25/255 = 0.098 is too dark, 26/255 = 0.102 counts; the code path compares
        // codes with 25.5, the linear path encoded values with 0.1.
        for (code, counts) in [(25u8, false), (26, true)] {
            let c = [code, 0, code / 2];
            let rgb = lin(c);
            let with_codes = analyse_with_codes(&rgb, Some(&c), None);
            assert_eq!(with_codes, analyse(&rgb, None), "code {code}");
            assert_eq!(with_codes.chromatic > 0.0, counts, "code {code}");
        }
    }

    #[test]
    fn greys_and_blacks_do_not_count() {
        let mut rgb = Vec::new();
        for c in [[128u8, 128, 128], [10, 0, 0], [255, 255, 255], [0, 0, 0]] {
            rgb.extend_from_slice(&lin(c));
        }
        let col = analyse(&rgb, None);
        assert_eq!(col.average, None);
        assert_eq!(col.chromatic, 0.0);
        assert!(col.hues.is_empty());
    }

    #[test]
    fn average_ignores_grey_and_mixes_in_linear_light() {
        let mut rgb = Vec::new();
        // Two chromatic pixels (pure red, pure blue), two greys, one transparent green.
        for c in [
            [255u8, 0, 0],
            [0, 0, 255],
            [90, 90, 90],
            [20, 20, 20],
            [0, 255, 0],
        ] {
            rgb.extend_from_slice(&lin(c));
        }
        let opaque = [true, true, true, true, false];
        let col = analyse(&rgb, Some(&opaque));
        // Linear mean (0.5, 0, 0.5) encodes to 188.
        assert_eq!(col.average, Some([188, 0, 188]));
        assert!((col.chromatic - 0.5).abs() < 1e-12);
    }
}

//! Area reduction of 8-bit Y′CbCr frames and their conversion to 8-bit R′G′B′, in Rust.
//!
//! The analyser wants each sampled frame as 8-bit sRGB at its working size (224 px for
//! clips). Decoders deliver planar Y′CbCr at full size; swscale's area scaler did this job
//! before, and on a 720p frame it cost about half as much CPU as the whole analysis after it.
//! This module does the same job in one pass per plane, with the exact area weights of
//! [`crate::analysis::resample`], in vector code.
//!
//! Method, for an output of `w x h`:
//! 1. **Planes separately.** Y′ is reduced from its full size, each chroma plane (Cb and Cr,
//!    or NV12's interleaved CbCr) from its own subsampled size, to `w x h`, by exact area
//!    averaging: each output value is the coverage-weighted mean of the samples under it,
//!    fractional samples included; vertically first, then horizontally, in `f32`.
//! 2. **Chroma siting.** A chroma sample is taken to cover the block of luma samples it
//!    subsamples (2x2 for 4:2:0, 2x1 for 4:2:2): centre siting. MPEG's "left" siting is half a
//!    luma sample off that, which at the clip working size (a factor of 5.7 at 720p) is under a
//!    tenth of an output pixel, and is ignored.
//! 3. **Matrix and range.** Each output pixel's mean Y′CbCr is converted with the frame's
//!    matrix ([`Matrix`]) and range (limited: Y′ 16–235, Cb/Cr 16–240; full: 0–255 both), clipped
//!    to [0, 1] per channel and rounded to the nearest 8-bit code.
//!
//! The averaging is in the encoded (gamma) domain, as swscale's is: a clip's working pixels
//! are the mean of the encoded values under them, where a still's are the mean in linear light
//! (`analysis::resample`). On natural frames the two differ by a fraction of a code; at hard
//! edges (a white/black boundary inside one output pixel) the encoded mean is darker. The
//! clip-against-still test in `tests/suite/video/clips.rs`
//! (`frames_reduced_while_converting_match_the_still_analysis_of_the_full_frame`) bounds the
//! effect on θ, β and entropy.

// The items the criterion benches time (`__bench`, feature `bench`) are public there only.
#![cfg_attr(not(feature = "bench"), allow(unreachable_pub))]

use crate::analysis::resample::{area_weights, reduce_row, FixedTaps};
use crate::analysis::srgb::clip_unit;

#[cfg(target_arch = "x86_64")]
use std::arch::x86_64 as arch;

/// The Y′CbCr ↔ R′G′B′ matrix, by its luma coefficients `Kr`, `Kb` (ITU-R and SMPTE values).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Matrix {
    /// ITU-R BT.601 (SD): Kr 0.299, Kb 0.114.
    Bt601,
    /// ITU-R BT.709 (HD): Kr 0.2126, Kb 0.0722.
    Bt709,
    /// ITU-R BT.2020 non-constant luminance: Kr 0.2627, Kb 0.0593.
    Bt2020,
    /// SMPTE 240M: Kr 0.212, Kb 0.087.
    Smpte240m,
}

impl Matrix {
    /// `(Kr, Kb)`.
    pub fn coefficients(self) -> (f32, f32) {
        match self {
            Matrix::Bt601 => (0.299, 0.114),
            Matrix::Bt709 => (0.2126, 0.0722),
            Matrix::Bt2020 => (0.2627, 0.0593),
            Matrix::Smpte240m => (0.212, 0.087),
        }
    }
}

/// The conversion of one 8-bit Y′CbCr triple to R′G′B′ in [0, 1] (before clipping):
/// `y = (Y − y0)·ys`, `cb = (Cb − 128)·cs`, `cr = (Cr − 128)·cs`, then `R = y + rv·cr`,
/// `G = y − gu·cb − gv·cr`, `B = y + bu·cb`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct YuvToRgb {
    y0: f32,
    ys: f32,
    cs: f32,
    rv: f32,
    gu: f32,
    gv: f32,
    bu: f32,
}

impl YuvToRgb {
    /// The conversion for a matrix and a range (`full`: 0–255; otherwise limited, 16–235/240).
    pub fn new(matrix: Matrix, full: bool) -> YuvToRgb {
        let (kr, kb) = matrix.coefficients();
        let kg = 1.0 - kr - kb;
        let (y0, ys, cs) = if full {
            (0.0, 1.0 / 255.0, 1.0 / 255.0)
        } else {
            (16.0, 1.0 / 219.0, 1.0 / 224.0)
        };
        YuvToRgb {
            y0,
            ys,
            cs,
            rv: 2.0 * (1.0 - kr),
            gu: 2.0 * kb * (1.0 - kb) / kg,
            gv: 2.0 * kr * (1.0 - kr) / kg,
            bu: 2.0 * (1.0 - kb),
        }
    }

    /// R′G′B′ in [0, 1], unclipped, of (possibly averaged) 8-bit-scale Y′, Cb, Cr.
    #[inline(always)]
    pub fn rgb(&self, y: f32, cb: f32, cr: f32) -> [f32; 3] {
        let y = (y - self.y0) * self.ys;
        let cb = (cb - 128.0) * self.cs;
        let cr = (cr - 128.0) * self.cs;
        [
            y + self.rv * cr,
            y - self.gu * cb - self.gv * cr,
            y + self.bu * cb,
        ]
    }
}

/// The nearest 8-bit code of a value clipped to [0, 1].
#[inline(always)]
fn code(v: f32) -> u8 {
    // Adding 1.5 x 2^23 rounds a value in [0, 255] to the nearest integer (ties to even) and
    // leaves it in the low mantissa bits: plain vector arithmetic, where the compiler turns
    // a saturating float-to-integer cast into scalar code. NaN clips to 0.
    const ROUND: f32 = 12_582_912.0;
    ((clip_unit(v) * 255.0 + ROUND).to_bits() & 0xFF) as u8
}

/// One plane of 8-bit samples: `width` samples of `channels` bytes per row (2 for NV12's
/// interleaved CbCr), rows `stride` bytes apart.
#[derive(Debug, Clone, Copy)]
pub struct Plane<'a> {
    /// The plane's bytes, row after row.
    pub data: &'a [u8],
    /// Bytes from the start of one row to the start of the next (at least `width` times
    /// the bytes per sample; more with padding).
    pub stride: usize,
    /// Samples per row.
    pub width: usize,
    /// Rows.
    pub height: usize,
}

impl<'a> Plane<'a> {
    #[cfg(test)]
    /// A plane whose rows follow each other without padding (`stride` = `width` x
    /// `bytes_per_sample`).
    pub fn packed(data: &'a [u8], width: usize, height: usize, bytes_per_sample: usize) -> Self {
        Plane {
            data,
            stride: width * bytes_per_sample,
            width,
            height,
        }
    }

    /// Whether `data` holds every row this plane claims, with `bytes_per_sample` per sample.
    fn is_complete(&self, bytes_per_sample: usize) -> bool {
        let row = self.width * bytes_per_sample;
        self.width > 0
            && self.height > 0
            && self.stride >= row
            && (self.height - 1)
                .checked_mul(self.stride)
                .and_then(|v| v.checked_add(row))
                .is_some_and(|need| need <= self.data.len())
    }
}

/// The chroma of a frame.
#[derive(Debug, Clone, Copy)]
pub enum Chroma<'a> {
    /// Separate Cb and Cr planes of the same size (YUV420P, YUV422P, YUV444P, ...).
    Planar {
        /// The blue-difference plane.
        cb: Plane<'a>,
        /// The red-difference plane.
        cr: Plane<'a>,
    },
    /// One plane of interleaved pairs: Cb first (NV12) or Cr first (NV21, `cr_first`).
    Interleaved {
        /// The plane of (Cb, Cr) or (Cr, Cb) byte pairs, two bytes per sample.
        pairs: Plane<'a>,
        /// Cr comes first in each pair (NV21).
        cr_first: bool,
    },
}

/// An 8-bit Y′CbCr picture, borrowed from a decoded frame.
#[derive(Debug, Clone, Copy)]
pub struct YuvImage<'a> {
    /// The luma (Y′) plane, full size.
    pub luma: Plane<'a>,
    /// The chroma planes, full size or subsampled.
    pub chroma: Chroma<'a>,
}

impl YuvImage<'_> {
    /// Width and height of the chroma planes, in samples (pairs for NV12/NV21).
    pub fn chroma_size(&self) -> (usize, usize) {
        match self.chroma {
            Chroma::Planar { cb, .. } => (cb.width, cb.height),
            Chroma::Interleaved { pairs, .. } => (pairs.width, pairs.height),
        }
    }
}

/// The area weights of one plane's reduction to the output size.
struct PlaneWeights {
    /// Input size (samples).
    input: (usize, usize),
    columns: FixedTaps,
    /// The same column weights, tap-major, for [`reduce_columns`].
    tap_major: TapMajor,
    rows: Vec<(usize, Vec<f32>)>,
}

impl PlaneWeights {
    fn new(input: (usize, usize), output: (usize, usize)) -> PlaneWeights {
        let columns = FixedTaps::new(input.0, output.0);
        PlaneWeights {
            input,
            tap_major: TapMajor::new(&columns, input.0),
            columns,
            rows: area_weights(input.1, output.1),
        }
    }
}

/// Fixed-tap weights laid out tap by tap (`weights[k * n_out + o]`), so that eight outputs
/// at a time take their k-th tap with one gather.
struct TapMajor {
    taps: usize,
    /// First input index per output, as the gather's 32-bit offsets.
    first: Vec<i32>,
    weights: Vec<f32>,
    /// Input samples per row (every `first + taps` is at most this).
    n_in: usize,
}

impl TapMajor {
    fn new(fixed: &FixedTaps, n_in: usize) -> TapMajor {
        let taps = fixed.taps();
        let n_out = fixed.first().len();
        let mut weights = vec![0.0f32; taps * n_out];
        for (o, w) in fixed.weights().chunks_exact(taps).enumerate() {
            for (k, &x) in w.iter().enumerate() {
                weights[k * n_out + o] = x;
            }
        }
        TapMajor {
            taps,
            first: fixed.first().iter().map(|&f| f as i32).collect(),
            weights,
            n_in,
        }
    }
}

/// The horizontal half of a plane's reduction: one row of column sums to `out`. Every output
/// sums its taps in order, `acc = 0; acc += w_k * v_k`, in both copies, so the AVX2 copy
/// (eight outputs per gather) and the scalar one agree bit for bit.
fn reduce_columns(src: &[f32], t: &TapMajor, out: &mut [f32]) {
    assert!(src.len() >= t.n_in && out.len() == t.first.len() && t.n_in <= i32::MAX as usize);
    #[cfg(target_arch = "x86_64")]
    if crate::common::simd::wide_vectors() && !crate::common::simd::baseline_forced() {
        // SAFETY: AVX2 was detected; every index read is `first[o] + k < n_in <= src.len()`
        // (FixedTaps keeps each window inside the input), as asserted above.
        unsafe { reduce_columns_avx2(src, t, out) };
        return;
    }
    reduce_columns_scalar(src, t, out, 0);
}

/// Outputs `from..` of [`reduce_columns`], one at a time.
fn reduce_columns_scalar(src: &[f32], t: &TapMajor, out: &mut [f32], from: usize) {
    let n = out.len();
    for (o, value) in out.iter_mut().enumerate().skip(from) {
        let first = t.first[o] as usize;
        let mut acc = 0.0f32;
        for k in 0..t.taps {
            acc += t.weights[k * n + o] * src[first + k];
        }
        *value = acc;
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn reduce_columns_avx2(src: &[f32], t: &TapMajor, out: &mut [f32]) {
    let n = out.len();
    let blocks = n / 8;
    let one = arch::_mm256_set1_epi32(1);
    // Two blocks of eight outputs at a time: two independent chains of gathers and sums.
    let mut b = 0;
    while b + 2 <= blocks {
        let (o0, o1) = (b * 8, b * 8 + 8);
        // SAFETY (all loads and stores): o1 + 8 <= n = first.len() = out.len(); weights has
        // taps * n entries; gather indices are in bounds as `reduce_columns` asserts.
        let mut i0 = arch::_mm256_loadu_si256(t.first.as_ptr().add(o0).cast());
        let mut i1 = arch::_mm256_loadu_si256(t.first.as_ptr().add(o1).cast());
        let mut a0 = arch::_mm256_setzero_ps();
        let mut a1 = arch::_mm256_setzero_ps();
        for k in 0..t.taps {
            let w0 = arch::_mm256_loadu_ps(t.weights.as_ptr().add(k * n + o0));
            let w1 = arch::_mm256_loadu_ps(t.weights.as_ptr().add(k * n + o1));
            let v0 = arch::_mm256_i32gather_ps::<4>(src.as_ptr(), i0);
            let v1 = arch::_mm256_i32gather_ps::<4>(src.as_ptr(), i1);
            a0 = arch::_mm256_add_ps(a0, arch::_mm256_mul_ps(w0, v0));
            a1 = arch::_mm256_add_ps(a1, arch::_mm256_mul_ps(w1, v1));
            i0 = arch::_mm256_add_epi32(i0, one);
            i1 = arch::_mm256_add_epi32(i1, one);
        }
        arch::_mm256_storeu_ps(out.as_mut_ptr().add(o0), a0);
        arch::_mm256_storeu_ps(out.as_mut_ptr().add(o1), a1);
        b += 2;
    }
    while b < blocks {
        let o = b * 8;
        // SAFETY: as above, for one block.
        let mut index = arch::_mm256_loadu_si256(t.first.as_ptr().add(o).cast());
        let mut acc = arch::_mm256_setzero_ps();
        for k in 0..t.taps {
            let w = arch::_mm256_loadu_ps(t.weights.as_ptr().add(k * n + o));
            let v = arch::_mm256_i32gather_ps::<4>(src.as_ptr(), index);
            acc = arch::_mm256_add_ps(acc, arch::_mm256_mul_ps(w, v));
            index = arch::_mm256_add_epi32(index, one);
        }
        arch::_mm256_storeu_ps(out.as_mut_ptr().add(o), acc);
        b += 1;
    }
    reduce_columns_scalar(src, t, out, blocks * 8);
}

crate::common::simd::wide_fn! {
/// `acc += weight x row`, 8-bit samples to `f32`.
fn add_weighted_u8(acc: &mut [f32], row: &[u8], weight: f32) -> () {
    for (a, &p) in acc.iter_mut().zip(row) {
        *a += weight * f32::from(p);
    }
}
}

crate::common::simd::wide_fn! {
/// `sums += row`, 8-bit samples into 16-bit sums (exact while fewer than 257 rows are added).
fn add_u8_to_u16(sums: &mut [u16], row: &[u8]) -> () {
    for (s, &p) in sums.iter_mut().zip(row) {
        *s += u16::from(p);
    }
}
}

crate::common::simd::wide_fn! {
/// `out = w_first x first + w_last x last + w_middle x middle`: an output row's column sums
/// from its two boundary rows (fractionally covered) and the integer sum of the rows between
/// (all fully covered, so all of one weight).
fn combine_rows_u8(out: &mut [f32], first: &[u8], w_first: f32, last: &[u8], w_last: f32, middle: &[u16], w_middle: f32) -> () {
    for (((o, &a), &b), &m) in out.iter_mut().zip(first).zip(last).zip(middle) {
        *o = w_first * f32::from(a) + w_last * f32::from(b) + w_middle * f32::from(m);
    }
}
}

crate::common::simd::wide_fn! {
/// Mean Y′, Cb and Cr to 8-bit R′, G′ and B′ planes.
fn convert_planes(luma: &[f32], cb: &[f32], cr: &[f32], matrix: &YuvToRgb, r: &mut [u8], g: &mut [u8], b: &mut [u8]) -> () {
    let n = luma.len().min(cb.len()).min(cr.len()).min(r.len()).min(g.len()).min(b.len());
    for i in 0..n {
        let [vr, vg, vb] = matrix.rgb(luma[i], cb[i], cr[i]);
        r[i] = code(vr);
        g[i] = code(vg);
        b[i] = code(vb);
    }
}
}

/// Reduces Y′CbCr frames of one layout to one output size; the weights are computed once
/// and reused for every frame of the same sizes.
pub struct Reducer {
    output: (usize, usize),
    luma: PlaneWeights,
    chroma: PlaneWeights,
    /// Vertical accumulators, one input row wide.
    sums: RowSums,
    /// R′, G′ and B′ planes before interleaving, `w x h` each.
    planes: Vec<u8>,
    /// Reduced planes: Y′, then Cb, then Cr, `w x h` each.
    reduced: Vec<f32>,
    /// Reduced interleaved chroma (NV12), `2 w x h`.
    pairs: Vec<f32>,
}

impl Reducer {
    /// A reducer from luma `luma_size` and chroma `chroma_size` (samples) to `output` pixels.
    pub fn new(
        luma_size: (usize, usize),
        chroma_size: (usize, usize),
        output: (usize, usize),
    ) -> Reducer {
        Reducer {
            output,
            luma: PlaneWeights::new(luma_size, output),
            chroma: PlaneWeights::new(chroma_size, output),
            sums: RowSums::default(),
            planes: vec![0; output.0 * output.1 * 3],
            reduced: vec![0.0; output.0 * output.1 * 3],
            pairs: Vec::new(),
        }
    }

    /// Whether this reducer was made for these plane sizes and this output size.
    pub fn fits(&self, image: &YuvImage, output: (usize, usize)) -> bool {
        self.output == output
            && self.luma.input == (image.luma.width, image.luma.height)
            && self.chroma.input == image.chroma_size()
    }

    /// The picture at the output size as interleaved 8-bit R′G′B′ (`3 w h` bytes), or `None`
    /// when a plane is smaller than it claims or does not fit this reducer.
    // `&mut self`: the reducer reuses its scratch rows; the name says what comes out.
    #[allow(clippy::wrong_self_convention)]
    pub fn to_rgb(&mut self, image: &YuvImage, matrix: &YuvToRgb) -> Option<Vec<u8>> {
        if !self.fits(image, self.output) || !image.luma.is_complete(1) {
            return None;
        }
        let (w, h) = self.output;
        let n = w * h;
        let (luma_out, chroma_out) = self.reduced.split_at_mut(n);
        reduce_plane::<1>(&image.luma, &self.luma, &mut self.sums, w, luma_out);
        let (cb_out, cr_out) = chroma_out.split_at_mut(n);
        match image.chroma {
            Chroma::Planar { cb, cr } => {
                if !cb.is_complete(1) || !cr.is_complete(1) {
                    return None;
                }
                reduce_plane::<1>(&cb, &self.chroma, &mut self.sums, w, cb_out);
                reduce_plane::<1>(&cr, &self.chroma, &mut self.sums, w, cr_out);
            }
            Chroma::Interleaved { pairs, cr_first } => {
                if !pairs.is_complete(2) {
                    return None;
                }
                self.pairs.resize(2 * n, 0.0);
                reduce_plane::<2>(&pairs, &self.chroma, &mut self.sums, w, &mut self.pairs);
                let (first, second) = if cr_first {
                    (&mut *cr_out, &mut *cb_out)
                } else {
                    (&mut *cb_out, &mut *cr_out)
                };
                for ((p, a), b) in self.pairs.chunks_exact(2).zip(first).zip(second) {
                    *a = p[0];
                    *b = p[1];
                }
            }
        }
        let (r, gb) = self.planes.split_at_mut(n);
        let (g, b) = gb.split_at_mut(n);
        convert_planes(luma_out, cb_out, cr_out, matrix, r, g, b);
        let mut rgb = vec![0u8; 3 * n];
        for (((o, &r), &g), &b) in rgb.chunks_exact_mut(3).zip(&*r).zip(&*g).zip(&*b) {
            o[0] = r;
            o[1] = g;
            o[2] = b;
        }
        Some(rgb)
    }
}

/// The vertical pass's buffers: the column sums of one output row (`f32`) and the integer
/// sum of its middle rows.
#[derive(Default)]
struct RowSums {
    columns: Vec<f32>,
    middle: Vec<u16>,
}

/// Middle rows added in 16 bits before they are flushed into the `f32` sums: 255 x 257 is
/// the most a `u16` holds.
const MAX_MIDDLE_ROWS: usize = 257;

/// Reduces one plane of `CH`-byte samples to `out` (`CH x w` values per row): each output row
/// is the weighted sum of its input rows (vectorised: the middle rows, which all have the same
/// weight, are summed as integers), then reduced along the row.
fn reduce_plane<const CH: usize>(
    plane: &Plane,
    weights: &PlaneWeights,
    sums: &mut RowSums,
    w: usize,
    out: &mut [f32],
) {
    let row_len = plane.width * CH;
    let row = |y: usize| &plane.data[y * plane.stride..y * plane.stride + row_len];
    sums.columns.resize(row_len, 0.0);
    sums.middle.resize(row_len, 0);
    for ((first, ws), out_row) in weights.rows.iter().zip(out.chunks_exact_mut(w * CH)) {
        let n = ws.len();
        if n == 1 {
            sums.columns.fill(0.0);
            add_weighted_u8(&mut sums.columns, row(*first), ws[0]);
        } else {
            // Area weights: the boundary rows are covered in part, the ones between in full,
            // so they all carry the same weight ws[1].
            sums.middle.fill(0);
            let middle = first + 1..first + n - 1;
            let mut flushed = vec![];
            for (count, y) in middle.enumerate() {
                if count > 0 && count % MAX_MIDDLE_ROWS == 0 {
                    flushed.push(std::mem::take(&mut sums.middle));
                    sums.middle.resize(row_len, 0);
                }
                add_u8_to_u16(&mut sums.middle, row(y));
            }
            combine_rows_u8(
                &mut sums.columns,
                row(*first),
                ws[0],
                row(first + n - 1),
                ws[n - 1],
                &sums.middle,
                ws.get(1).copied().filter(|_| n > 2).unwrap_or(0.0),
            );
            for part in flushed {
                for (c, &m) in sums.columns.iter_mut().zip(&part) {
                    *c += ws[1] * f32::from(m);
                }
            }
        }
        if CH == 1 {
            reduce_columns(&sums.columns, &weights.tap_major, out_row);
        } else {
            reduce_row::<CH>(&weights.columns, &sums.columns, out_row);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Full-range BT.601 (JPEG) Y′CbCr of 8-bit R′G′B′, rounded: the JFIF equations.
    fn jfif(rgb: [u8; 3]) -> [u8; 3] {
        let [r, g, b] = rgb.map(f32::from);
        let y = 0.299 * r + 0.587 * g + 0.114 * b;
        let cb = 128.0 - 0.168_736 * r - 0.331_264 * g + 0.5 * b;
        let cr = 128.0 + 0.5 * r - 0.418_688 * g - 0.081_312 * b;
        [y, cb, cr].map(|v| v.round().clamp(0.0, 255.0) as u8)
    }

    /// Limited-range BT.709 Y′CbCr of 8-bit R′G′B′ (ITU-R BT.709-6 equations), rounded.
    fn bt709_limited(rgb: [u8; 3]) -> [u8; 3] {
        let [r, g, b] = rgb.map(|v| f32::from(v) / 255.0);
        let y = 0.2126 * r + 0.7152 * g + 0.0722 * b;
        let cb = (b - y) / 1.8556;
        let cr = (r - y) / 1.5748;
        [16.0 + 219.0 * y, 128.0 + 224.0 * cb, 128.0 + 224.0 * cr].map(|v| v.round() as u8)
    }

    fn planar<'a>(
        y: &'a [u8],
        (w, h): (usize, usize),
        cb: &'a [u8],
        cr: &'a [u8],
        (cw, ch): (usize, usize),
    ) -> YuvImage<'a> {
        YuvImage {
            luma: Plane::packed(y, w, h, 1),
            chroma: Chroma::Planar {
                cb: Plane::packed(cb, cw, ch, 1),
                cr: Plane::packed(cr, cw, ch, 1),
            },
        }
    }

    #[test]
    fn known_colours_convert_back_in_both_matrices_and_ranges() {
        // Asymmetric colours (no two channels equal): a swapped or mis-signed coefficient
        // moves at least one channel by far more than the rounding tolerance.
        for rgb in [
            [200u8, 40, 90],
            [30, 180, 60],
            [20, 60, 220],
            [250, 170, 10],
            [128, 128, 128],
        ] {
            for (matrix, full, yuv) in [
                (Matrix::Bt601, true, jfif(rgb)),
                (Matrix::Bt709, false, bt709_limited(rgb)),
            ] {
                let c = YuvToRgb::new(matrix, full);
                let back = c.rgb(yuv[0].into(), yuv[1].into(), yuv[2].into()).map(code);
                for k in 0..3 {
                    assert!(
                        (i32::from(back[k]) - i32::from(rgb[k])).abs() <= 2,
                        "{matrix:?} full={full}: {rgb:?} -> {yuv:?} -> {back:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn the_wrong_matrix_gives_a_visibly_different_colour() {
        // Guards the test above: BT.601 coefficients on BT.709 data shift a saturated red.
        let yuv = bt709_limited([200, 40, 90]);
        let right = YuvToRgb::new(Matrix::Bt709, false)
            .rgb(yuv[0].into(), yuv[1].into(), yuv[2].into())
            .map(code);
        let wrong = YuvToRgb::new(Matrix::Bt601, false)
            .rgb(yuv[0].into(), yuv[1].into(), yuv[2].into())
            .map(code);
        assert!((i32::from(right[1]) - i32::from(wrong[1])).abs() >= 10);
    }

    #[test]
    fn reduction_is_the_exact_area_mean_of_each_plane() {
        // 9x6 luma -> 3x2: each output is the mean of a 3x3 block; 4:2:0 chroma is 5x3
        // (rounded up), reduced by 5/3 horizontally and 3/2 vertically.
        let (w, h) = (9usize, 6usize);
        let y: Vec<u8> = (0..w * h).map(|i| (i * 4) as u8).collect();
        let (cw, ch) = (5usize, 3usize);
        let cb: Vec<u8> = (0..cw * ch).map(|i| 100 + i as u8).collect();
        let cr: Vec<u8> = (0..cw * ch).map(|i| 150 - 2 * i as u8).collect();
        let image = planar(&y, (w, h), &cb, &cr, (cw, ch));
        let mut r = Reducer::new((w, h), (cw, ch), (3, 2));
        let c = YuvToRgb::new(Matrix::Bt601, true);
        let rgb = r.to_rgb(&image, &c).expect("complete planes");
        // Output pixel (1, 1): luma rows 3-5, columns 3-5.
        let luma: f32 = [3, 4, 5]
            .iter()
            .flat_map(|&row| [3, 4, 5].map(|col| f32::from(y[row * w + col])))
            .sum::<f32>()
            / 9.0;
        // Chroma: columns 5/3..10/3 (weights 1/3, 1, 1/3 of columns 1, 2, 3 over 5/3) and
        // rows 1.5..3 (weights 0.5, 1 of rows 1, 2 over 1.5).
        let mean = |p: &[u8]| -> f32 {
            let mut s = 0.0;
            for (row, wy) in [(1usize, 0.5f32), (2, 1.0)] {
                for (col, wx) in [(1usize, 1.0f32 / 3.0), (2, 1.0), (3, 1.0 / 3.0)] {
                    s += wy * wx * f32::from(p[row * cw + col]);
                }
            }
            s / (1.5 * 5.0 / 3.0)
        };
        let want = c.rgb(luma, mean(&cb), mean(&cr)).map(code);
        assert_eq!(rgb[(3 + 1) * 3..(3 + 1) * 3 + 3], want);
    }

    #[test]
    fn nv12_and_nv21_equal_the_planar_layout() {
        let (w, h) = (16usize, 10usize);
        let (cw, ch) = (8usize, 5usize);
        let y: Vec<u8> = (0..w * h).map(|i| (i * 7 % 251) as u8).collect();
        let cb: Vec<u8> = (0..cw * ch).map(|i| (60 + i * 3) as u8).collect();
        let cr: Vec<u8> = (0..cw * ch).map(|i| (200 - i * 2) as u8).collect();
        let c = YuvToRgb::new(Matrix::Bt709, false);
        let mut r = Reducer::new((w, h), (cw, ch), (7, 4));
        let want = r.to_rgb(&planar(&y, (w, h), &cb, &cr, (cw, ch)), &c);
        for cr_first in [false, true] {
            // Interleaved with a padded stride of 20 bytes.
            let stride = 20;
            let mut pairs = vec![0u8; stride * ch];
            for row in 0..ch {
                for col in 0..cw {
                    let (a, b) = (cb[row * cw + col], cr[row * cw + col]);
                    let (a, b) = if cr_first { (b, a) } else { (a, b) };
                    pairs[row * stride + 2 * col] = a;
                    pairs[row * stride + 2 * col + 1] = b;
                }
            }
            let image = YuvImage {
                luma: Plane {
                    data: &y,
                    stride: w,
                    width: w,
                    height: h,
                },
                chroma: Chroma::Interleaved {
                    pairs: Plane {
                        data: &pairs,
                        stride,
                        width: cw,
                        height: ch,
                    },
                    cr_first,
                },
            };
            assert_eq!(r.to_rgb(&image, &c), want, "cr_first={cr_first}");
        }
    }

    #[test]
    fn padded_rows_are_skipped_and_short_planes_refused() {
        let (w, h) = (6usize, 4usize);
        let stride = 8;
        // Padding bytes are 255: they must not leak into the result.
        let mut y = vec![255u8; stride * h];
        for row in 0..h {
            for col in 0..w {
                y[row * stride + col] = (row * 10 + col) as u8;
            }
        }
        let chroma = vec![128u8; 3 * 2];
        let c = Plane {
            data: &chroma,
            stride: 3,
            width: 3,
            height: 2,
        };
        fn image<'a>(
            luma: &'a [u8],
            c: Plane<'a>,
            stride: usize,
            (w, h): (usize, usize),
        ) -> YuvImage<'a> {
            let luma = Plane {
                data: luma,
                stride,
                width: w,
                height: h,
            };
            YuvImage {
                luma,
                chroma: Chroma::Planar { cb: c, cr: c },
            }
        }
        let img = image(&y, c, stride, (w, h));
        let conv = YuvToRgb::new(Matrix::Bt601, true);
        let mut r = Reducer::new((w, h), (3, 2), (3, 2));
        let rgb = r.to_rgb(&img, &conv).expect("complete");
        // Output (2, 0): luma rows 0-1, columns 4-5: (4 + 5 + 14 + 15) / 4 = 9.5 -> grey 10.
        assert_eq!(rgb[6..9], [10, 10, 10]);
        // A luma plane one byte short of its last row is refused, not read past.
        let short = &y[..stride * (h - 1) + w - 1];
        let img = image(short, c, stride, (w, h));
        assert_eq!(r.to_rgb(&img, &conv), None);
    }
}

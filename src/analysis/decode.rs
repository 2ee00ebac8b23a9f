//! Stage 1: decoding.
//!
//! Every format the `image` crate is built with here (PNG, JPEG, WebP, TIFF, BMP, GIF first
//! frame, TGA, ICO, PNM, QOI, OpenEXR, Radiance HDR, farbfeld, DDS), 8/16-bit integer or float,
//! grey or colour. The header is read first and the still refused before any pixel buffer is
//! allocated when width x height exceeds [`DecodeLimits::max_pixels`]. EXIF orientation is
//! applied, so `width` and `height` are the displayed size.
//!
//! Colour of [`Decoded`]: **linear-light** RGB in `f32`, stored compactly. 8-bit sources keep
//! their exact 8-bit sRGB codes ([`Pixels::Srgb8`]) and are linearised through a 256-entry
//! `f32` table (E-Lumination Eq. 3) wherever they are read, which is exact and a quarter of the
//! memory traffic; 16-bit sources are linearised to `f32` at decode ([`Pixels::Linear`]);
//! float formats (EXR, HDR, float TIFF) are already linear and kept (negative and non-finite
//! values become 0, values above 1 are kept; the analysis clips them and warns).
//! Alpha: a pixel with alpha < 50 % is background (transparent) for every stage.

use std::io::{Cursor, ErrorKind};
use std::path::Path;

use image::metadata::Orientation;
use image::{DynamicImage, ImageDecoder, ImageError, ImageFormat, ImageReader, Limits};
use rayon::prelude::*;

use super::srgb::{srgb16_lut, srgb8_lut};
use super::AnalysisError;
use crate::common::colour;

/// Decoding limits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DecodeLimits {
    /// Largest accepted width x height, checked on the header before decoding.
    pub max_pixels: u64,
}

impl Default for DecodeLimits {
    fn default() -> Self {
        DecodeLimits {
            max_pixels: 100_000_000,
        }
    }
}

/// A decoded still.
#[derive(Debug, Clone)]
pub struct Decoded {
    /// Displayed width in pixels (after EXIF orientation).
    pub width: u32,
    /// Displayed height in pixels (after EXIF orientation).
    pub height: u32,
    /// The colour, row-major, top row first, 3 interleaved samples per pixel.
    pub pixels: Pixels,
    /// Per pixel: `true` when transparent (alpha < 50 %), i.e. always background.
    /// `None` when the still has no alpha channel or every pixel is opaque.
    pub transparent: Option<Vec<bool>>,
    /// Fraction of pixels with a channel above 1.0 (float formats only; 0 otherwise).
    pub clipped_fraction: f64,
    /// The container format, when decoded from a file or bytes.
    pub format: Option<ImageFormat>,
    /// The still's displayed size (after EXIF orientation) when its pixels were decoded
    /// reduced: a JPEG decoded by DCT scaling for the analysis ([`decode_file_for_analysis`]),
    /// whose `width` x `height` are then the reduced pixels' size. `None` when the pixels are
    /// at the displayed size. [`Decoded::input_size`] gives the displayed size either way.
    pub reduced_from: Option<(u32, u32)>,
}

/// Pixel storage of a [`Decoded`] still.
#[derive(Debug, Clone, PartialEq)]
pub enum Pixels {
    /// 8-bit sRGB code values (exact; linear light is `colour::srgb8_to_linear(code)`).
    Srgb8(Vec<u8>),
    /// Linear-light `f32`.
    Linear(Vec<f32>),
}

impl Pixels {
    /// Number of samples (3 per pixel).
    pub fn len(&self) -> usize {
        match self {
            Pixels::Srgb8(v) => v.len(),
            Pixels::Linear(v) => v.len(),
        }
    }

    /// True when the buffer holds no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Sample `i` as linear light.
    #[inline]
    pub fn linear(&self, i: usize) -> f32 {
        match self {
            Pixels::Srgb8(v) => srgb8_lut()[v[i] as usize],
            Pixels::Linear(v) => v[i],
        }
    }

    /// Samples `range` as linear light, written into `out` (same length).
    pub fn linear_into(&self, range: std::ops::Range<usize>, out: &mut [f32]) {
        match self {
            Pixels::Srgb8(v) => linearise_srgb8(&v[range], out, srgb8_lut()),
            Pixels::Linear(v) => out.copy_from_slice(&v[range]),
        }
    }

    /// Sample `i` as an 8-bit sRGB code (exact for 8-bit sources).
    #[inline]
    pub fn srgb8(&self, i: usize) -> u8 {
        match self {
            Pixels::Srgb8(v) => v[i],
            Pixels::Linear(v) => colour::linear_to_srgb8(v[i]),
        }
    }

    /// All samples as linear light.
    pub fn to_linear(&self) -> Vec<f32> {
        match self {
            Pixels::Srgb8(v) => {
                let lut = srgb8_lut();
                flat_map(v, |c| lut[c as usize])
            }
            Pixels::Linear(v) => v.clone(),
        }
    }
}

impl Decoded {
    /// Number of pixels.
    pub fn pixel_count(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// The still's displayed size in input pixels: `width` x `height`, or the size the
    /// pixels were reduced from ([`Decoded::reduced_from`]). Subject boxes and masks, sigma
    /// and the analysis's reported size are in these pixels.
    pub fn input_size(&self) -> (u32, u32) {
        self.reduced_from.unwrap_or((self.width, self.height))
    }

    /// The colour of pixel (x, y) as linear RGB, or `None` outside the image.
    pub fn linear_rgb(&self, x: u32, y: u32) -> Option<[f32; 3]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let i = (y as usize * self.width as usize + x as usize) * 3;
        if i + 3 > self.pixels.len() {
            return None;
        }
        Some([
            self.pixels.linear(i),
            self.pixels.linear(i + 1),
            self.pixels.linear(i + 2),
        ])
    }

    /// Whether pixel (x, y) is transparent (always background).
    pub fn is_transparent(&self, x: u32, y: u32) -> bool {
        match &self.transparent {
            None => false,
            Some(t) => t
                .get(y as usize * self.width as usize + x as usize)
                .copied()
                .unwrap_or(true),
        }
    }

    /// Builds a `Decoded` from linear RGB and an optional transparency mask (`true` =
    /// transparent). Negative and non-finite values become 0.
    pub fn from_linear(
        width: u32,
        height: u32,
        mut rgb: Vec<f32>,
        transparent: Option<Vec<bool>>,
    ) -> Result<Decoded, AnalysisError> {
        check_size(width, height, u64::MAX)?;
        let n = width as usize * height as usize;
        if rgb.len() != n * 3 || transparent.as_ref().is_some_and(|t| t.len() != n) {
            return Err(AnalysisError::BufferSize { width, height });
        }
        rgb.par_iter_mut().for_each(|v| {
            if !v.is_finite() || *v < 0.0 {
                *v = 0.0;
            }
        });
        let clipped = rgb
            .par_chunks(3)
            .filter(|p| p.iter().any(|&c| c > 1.0))
            .count();
        Ok(Decoded {
            width,
            height,
            pixels: Pixels::Linear(rgb),
            transparent: transparent.filter(|t| t.iter().any(|&b| b)),
            clipped_fraction: clipped as f64 / n as f64,
            format: None,
            reduced_from: None,
        })
    }
}

fn format_name(format: Option<ImageFormat>) -> &'static str {
    match format {
        Some(ImageFormat::Png) => "PNG",
        Some(ImageFormat::Jpeg) => "JPEG",
        Some(ImageFormat::Gif) => "GIF",
        Some(ImageFormat::WebP) => "WebP",
        Some(ImageFormat::Pnm) => "PNM",
        Some(ImageFormat::Tiff) => "TIFF",
        Some(ImageFormat::Tga) => "TGA",
        Some(ImageFormat::Dds) => "DDS",
        Some(ImageFormat::Bmp) => "BMP",
        Some(ImageFormat::Ico) => "ICO",
        Some(ImageFormat::Hdr) => "Radiance HDR",
        Some(ImageFormat::OpenExr) => "OpenEXR",
        Some(ImageFormat::Farbfeld) => "farbfeld",
        Some(ImageFormat::Avif) => "AVIF",
        Some(ImageFormat::Qoi) => "QOI",
        _ => "image",
    }
}

fn check_size(width: u32, height: u32, max_pixels: u64) -> Result<(), AnalysisError> {
    if width == 0 || height == 0 {
        return Err(AnalysisError::ZeroSized { width, height });
    }
    if width as u64 * height as u64 > max_pixels {
        return Err(AnalysisError::TooLarge {
            width,
            height,
            max_pixels,
        });
    }
    if width < 3 || height < 3 {
        return Err(AnalysisError::TooSmall { width, height });
    }
    Ok(())
}

fn map_image_error(
    err: ImageError,
    format: Option<ImageFormat>,
    limits: &DecodeLimits,
) -> AnalysisError {
    let name = format_name(format);
    match err {
        ImageError::IoError(e) if e.kind() == ErrorKind::UnexpectedEof => {
            AnalysisError::Truncated { format: name }
        }
        ImageError::IoError(e) => AnalysisError::Corrupt {
            format: name,
            message: one_line(&e.to_string()),
        },
        ImageError::Decoding(e) => {
            let message = one_line(&e.to_string());
            let lower = message.to_ascii_lowercase();
            if lower.contains("eof")
                || lower.contains("end of file")
                || lower.contains("truncat")
                || lower.contains("unexpected end")
                || lower.contains("not enough data")
                || lower.contains("not enough bytes")
                || lower.contains("no more data")
                || lower.contains("insufficient")
            {
                AnalysisError::Truncated { format: name }
            } else {
                AnalysisError::Corrupt {
                    format: name,
                    message,
                }
            }
        }
        ImageError::Limits(e) => AnalysisError::MemoryLimit(format!(
            "{e}; the limit follows max_pixels = {}",
            limits.max_pixels
        )),
        ImageError::Unsupported(e) => AnalysisError::Unsupported {
            format: name,
            message: one_line(&e.to_string()),
        },
        other => AnalysisError::Corrupt {
            format: name,
            message: one_line(&other.to_string()),
        },
    }
}

/// A decoder's message as one line (some end theirs with a newline or span several): an
/// error is one line, `elum: FILE: cause`.
fn one_line(message: &str) -> String {
    let lines: Vec<&str> = message
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect();
    lines.join("; ")
}

/// Formats that have no signature, so content sniffing cannot find them: only these are
/// decoded on the word of the file name's extension.
fn has_no_signature(format: ImageFormat) -> bool {
    matches!(format, ImageFormat::Tga)
}

/// Decodes a still file. Distinguishes a missing file, a directory, an empty file, data that
/// is no image, truncated and corrupt data.
pub fn decode_file(path: &Path, limits: &DecodeLimits) -> Result<Decoded, AnalysisError> {
    decode_file_sized(path, limits, None)
}

/// Decodes a still file for an analysis whose working image has at most `working_side`
/// pixels on its longest side ([`super::Params::working_side`]): as [`decode_file`], but a
/// JPEG larger than twice that is decoded by DCT scaling at 1/2, 1/4 or 1/8 of its size, the
/// largest reduction that still leaves at least the working size on both sides (so the
/// area-average resampling still only reduces). The result then reports its displayed size
/// in [`Decoded::reduced_from`], and the analysis reads subject boxes, masks, sigma and its
/// reported size in the displayed pixels. Other formats, CMYK and 12-bit or lossless JPEGs,
/// and `None` (the analysis at the input's own size) decode at full size.
pub fn decode_file_for_analysis(
    path: &Path,
    limits: &DecodeLimits,
    working_side: Option<u32>,
) -> Result<Decoded, AnalysisError> {
    decode_file_sized(path, limits, Some(working_side))
}

fn decode_file_sized(
    path: &Path,
    limits: &DecodeLimits,
    reduce: Option<Option<u32>>,
) -> Result<Decoded, AnalysisError> {
    let meta = std::fs::metadata(path).map_err(io_error)?;
    if meta.is_dir() {
        return Err(AnalysisError::IsDirectory);
    }
    let bytes = std::fs::read(path).map_err(io_error)?;
    let hint = ImageFormat::from_path(path).ok();
    decode_with_hint(&bytes, hint, limits, reduce.flatten())
}

fn io_error(e: std::io::Error) -> AnalysisError {
    match e.kind() {
        ErrorKind::NotFound => AnalysisError::NotFound,
        ErrorKind::PermissionDenied => AnalysisError::PermissionDenied,
        ErrorKind::IsADirectory => AnalysisError::IsDirectory,
        _ => AnalysisError::Io(e.to_string()),
    }
}

/// Decodes a still held in memory; the format is found from the content.
pub fn decode_bytes(bytes: &[u8], limits: &DecodeLimits) -> Result<Decoded, AnalysisError> {
    decode_with_hint(bytes, None, limits, None)
}

/// [`decode_file_for_analysis`] for a still held in memory.
pub fn decode_bytes_for_analysis(
    bytes: &[u8],
    limits: &DecodeLimits,
    working_side: Option<u32>,
) -> Result<Decoded, AnalysisError> {
    decode_with_hint(bytes, None, limits, working_side)
}

/// `reduce`: decode a JPEG no larger than a working image of that longest side needs.
fn decode_with_hint(
    bytes: &[u8],
    hint: Option<ImageFormat>,
    limits: &DecodeLimits,
    reduce: Option<u32>,
) -> Result<Decoded, AnalysisError> {
    if bytes.is_empty() {
        return Err(AnalysisError::Empty);
    }
    let reader = ImageReader::new(Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| AnalysisError::Io(e.to_string()))?;
    let format = match (reader.format(), hint) {
        (Some(f), _) => f,
        (None, Some(h)) if has_no_signature(h) => h,
        (None, h) => {
            return Err(AnalysisError::UnrecognisedFormat {
                expected: h.map(|f| format_name(Some(f))),
            })
        }
    };
    if format == ImageFormat::Bmp {
        // The BMP decoder refuses a zero width or height as a size "too large" to decode.
        if let Some((width, height)) = bmp_dimensions(bytes).filter(|&(w, h)| w == 0 || h == 0) {
            return Err(AnalysisError::ZeroSized { width, height });
        }
    }
    let mut reader = ImageReader::with_format(Cursor::new(bytes), format);
    let mut decoder_limits = Limits::no_limits();
    // Bound the decoders' own allocations too: 16 bytes per pixel (RGBA f32) plus slack.
    let max_alloc = limits
        .max_pixels
        .saturating_mul(16)
        .saturating_add(64 << 20);
    decoder_limits.max_alloc = Some(max_alloc);
    reader.limits(decoder_limits);
    let fmt = Some(format);
    let mut decoder = reader
        .into_decoder()
        .map_err(|e| map_image_error(e, fmt, limits))?;
    let (w, h) = decoder.dimensions();
    check_size(w, h, limits.max_pixels)?;
    if format == ImageFormat::Jpeg && !jpeg_is_complete(bytes) {
        // The JPEG decoder pads a cut-off scan with grey instead of failing.
        return Err(AnalysisError::Truncated { format: "JPEG" });
    }
    // A broken EXIF block must not stop decoding: fall back to no rotation.
    let orientation = decoder.orientation().unwrap_or(Orientation::NoTransforms);
    let quarter_turn = matches!(
        orientation,
        Orientation::Rotate90
            | Orientation::Rotate270
            | Orientation::Rotate90FlipH
            | Orientation::Rotate270FlipH
    );
    let displayed = if quarter_turn { (h, w) } else { (w, h) };
    let scaled = match reduce {
        Some(side) if format == ImageFormat::Jpeg => jpeg_idct_scale(displayed, side)
            .and_then(|eighths| decode_jpeg_scaled(bytes, (w, h), eighths, max_alloc)),
        _ => None,
    };
    let reduced = scaled.is_some();
    let mut image = match scaled {
        Some(image) => image,
        None => DynamicImage::from_decoder(decoder).map_err(|e| map_image_error(e, fmt, limits))?,
    };
    image.apply_orientation(orientation);
    let mut decoded = from_dynamic(image)?;
    decoded.format = fmt;
    if reduced {
        decoded.reduced_from = Some(displayed);
    }
    Ok(decoded)
}

/// The size of a JPEG of `size` pixels decoded at `eighths` / 8 (the DCT-scaled output:
/// rounded up, as the decoder does).
fn jpeg_scaled_size(size: (u32, u32), eighths: u32) -> (u32, u32) {
    let s = |v: u32| (v * eighths).div_ceil(8);
    (s(size.0), s(size.1))
}

/// The DCT scale (in eighths: 1, 2 or 4) for an analysis with working side `side` of a
/// still displayed at `displayed`: the largest reduction whose output is at least the
/// working size on both sides, or `None` when only the full size is (the working image is
/// more than half the still's size). Each axis scales alone, so an EXIF quarter turn
/// commutes with the scaling.
fn jpeg_idct_scale(displayed: (u32, u32), side: u32) -> Option<u32> {
    let (ww, wh, _) = super::resample::working_size(displayed.0, displayed.1, Some(side));
    [1, 2, 4].into_iter().find(|&eighths| {
        let (sw, sh) = jpeg_scaled_size(displayed, eighths);
        sw as usize >= ww && sh as usize >= wh
    })
}

/// A JPEG of coded size `size` decoded at `eighths` / 8 by DCT scaling (`jpeg-decoder`), as
/// 8-bit RGB or grey. `None` when this decoder cannot: a CMYK, 12-bit or lossless JPEG, a
/// stream it refuses, or an output not of the expected size; the full-size decoder then
/// decodes the still (and gives its errors).
fn decode_jpeg_scaled(
    bytes: &[u8],
    size: (u32, u32),
    eighths: u32,
    max_alloc: u64,
) -> Option<DynamicImage> {
    let mut decoder = jpeg_decoder::Decoder::new(bytes);
    decoder.set_max_decoding_buffer_size(usize::try_from(max_alloc).unwrap_or(usize::MAX));
    decoder.read_info().ok()?;
    let info = decoder.info()?;
    let rgb = match info.pixel_format {
        jpeg_decoder::PixelFormat::RGB24 => true,
        jpeg_decoder::PixelFormat::L8 => false,
        jpeg_decoder::PixelFormat::CMYK32 | jpeg_decoder::PixelFormat::L16 => return None,
    };
    if (u32::from(info.width), u32::from(info.height)) != size {
        return None;
    }
    let expected = jpeg_scaled_size(size, eighths);
    let requested = (
        u16::try_from(expected.0).ok()?,
        u16::try_from(expected.1).ok()?,
    );
    let got = decoder.scale(requested.0, requested.1).ok()?;
    if (u32::from(got.0), u32::from(got.1)) != expected {
        return None;
    }
    let pixels = decoder.decode().ok()?;
    let (sw, sh) = expected;
    if rgb {
        image::RgbImage::from_raw(sw, sh, pixels).map(DynamicImage::ImageRgb8)
    } else {
        image::GrayImage::from_raw(sw, sh, pixels).map(DynamicImage::ImageLuma8)
    }
}

/// The width and height a BMP file's header states (an OS/2 core header or a Windows info
/// header; a negative height is a top-down image), or `None` when the header is cut short.
fn bmp_dimensions(bytes: &[u8]) -> Option<(u32, u32)> {
    let u16_at = |i: usize| Some(u16::from_le_bytes(bytes.get(i..i + 2)?.try_into().ok()?));
    let i32_at = |i: usize| Some(i32::from_le_bytes(bytes.get(i..i + 4)?.try_into().ok()?));
    if i32_at(14)? == 12 {
        Some((u32::from(u16_at(18)?), u32::from(u16_at(20)?)))
    } else {
        Some((i32_at(18)?.unsigned_abs(), i32_at(22)?.unsigned_abs()))
    }
}

/// Whether a JPEG stream has an end-of-image marker after its last start-of-scan marker.
/// Inside entropy-coded data a 0xFF byte is always followed by 0x00 or a restart marker, so
/// neither marker can appear there by accident; an embedded EXIF thumbnail ends before the
/// main image's scans begin.
pub(crate) fn jpeg_is_complete(bytes: &[u8]) -> bool {
    let last_sos = bytes.windows(2).rposition(|w| w == [0xFF, 0xDA]);
    match last_sos {
        None => false,
        Some(i) => bytes[i..].windows(2).any(|w| w == [0xFF, 0xD9]),
    }
}

/// Converts an RGB8 frame (e.g. a decoded video frame, sRGB-encoded) without alpha.
pub fn from_rgb8(img: &image::RgbImage) -> Result<Decoded, AnalysisError> {
    let (w, h) = img.dimensions();
    check_size(w, h, u64::MAX)?;
    Ok(Decoded {
        width: w,
        height: h,
        pixels: Pixels::Srgb8(img.as_raw().clone()),
        transparent: None,
        clipped_fraction: 0.0,
        format: None,
        reduced_from: None,
    })
}

/// Maps every sample (interleaved RGB without alpha) in parallel.
fn flat_map<T: Copy + Sync>(samples: &[T], f: impl Fn(T) -> f32 + Sync) -> Vec<f32> {
    let mut out = vec![0.0f32; samples.len()];
    out.par_chunks_mut(1 << 15)
        .zip(samples.par_chunks(1 << 15))
        .for_each(|(o, s)| {
            for (o, &v) in o.iter_mut().zip(s) {
                *o = f(v);
            }
        });
    out
}

crate::common::simd::wide_fn! {
/// `out[i] = lut[codes[i]]` (with AVX2, eight look-ups per gather instruction).
fn linearise_srgb8(codes: &[u8], out: &mut [f32], lut: &[f32; 256]) -> () {
    for (o, &c) in out.iter_mut().zip(codes) {
        *o = lut[c as usize];
    }
}
}

/// Per-pixel conversion of one row-chunk of `channels`-interleaved samples into linear RGB and
/// a transparency flag. `alpha_of` gives the alpha in [0, 1] of a pixel's samples.
fn convert<T: Copy + Sync>(
    samples: &[T],
    channels: usize,
    grey: bool,
    has_alpha: bool,
    to_linear: impl Fn(T) -> f32 + Sync,
    to_alpha: impl Fn(T) -> f32 + Sync,
) -> (Vec<f32>, Option<Vec<bool>>) {
    let n = samples.len() / channels;
    let mut rgb = vec![0.0f32; n * 3];
    let mut transparent = if has_alpha {
        vec![false; n]
    } else {
        Vec::new()
    };
    const CHUNK: usize = 1 << 14;
    if has_alpha {
        rgb.par_chunks_mut(CHUNK * 3)
            .zip(transparent.par_chunks_mut(CHUNK))
            .zip(samples.par_chunks(CHUNK * channels))
            .for_each(|((out, tr), inp)| {
                for ((o, t), p) in out
                    .chunks_exact_mut(3)
                    .zip(tr)
                    .zip(inp.chunks_exact(channels))
                {
                    fill(o, p, grey, &to_linear);
                    *t = to_alpha(p[channels - 1]) < 0.5;
                }
            });
    } else {
        rgb.par_chunks_mut(CHUNK * 3)
            .zip(samples.par_chunks(CHUNK * channels))
            .for_each(|(out, inp)| {
                for (o, p) in out.chunks_exact_mut(3).zip(inp.chunks_exact(channels)) {
                    fill(o, p, grey, &to_linear);
                }
            });
    }
    let transparent = if has_alpha && transparent.iter().any(|&t| t) {
        Some(transparent)
    } else {
        None
    };
    (rgb, transparent)
}

fn fill<T: Copy>(o: &mut [f32], p: &[T], grey: bool, to_linear: &impl Fn(T) -> f32) {
    if grey {
        let v = to_linear(p[0]);
        o[0] = v;
        o[1] = v;
        o[2] = v;
    } else {
        o[0] = to_linear(p[0]);
        o[1] = to_linear(p[1]);
        o[2] = to_linear(p[2]);
    }
}

/// 8-bit samples with `channels` per pixel to 8-bit RGB and a transparency flag.
fn convert8(
    samples: &[u8],
    channels: usize,
    grey: bool,
    has_alpha: bool,
) -> (Vec<u8>, Option<Vec<bool>>) {
    let n = samples.len() / channels;
    let mut rgb = vec![0u8; n * 3];
    let mut transparent = vec![false; if has_alpha { n } else { 0 }];
    const CHUNK: usize = 1 << 14;
    let body = |out: &mut [u8], tr: &mut [bool], inp: &[u8]| {
        for (k, (o, p)) in out
            .chunks_exact_mut(3)
            .zip(inp.chunks_exact(channels))
            .enumerate()
        {
            if grey {
                o.fill(p[0]);
            } else {
                o.copy_from_slice(&p[..3]);
            }
            if has_alpha {
                // alpha < 50 %: below 127.5 of 255.
                tr[k] = p[channels - 1] < 128;
            }
        }
    };
    if has_alpha {
        rgb.par_chunks_mut(CHUNK * 3)
            .zip(transparent.par_chunks_mut(CHUNK))
            .zip(samples.par_chunks(CHUNK * channels))
            .for_each(|((o, t), i)| body(o, t, i));
    } else {
        rgb.par_chunks_mut(CHUNK * 3)
            .zip(samples.par_chunks(CHUNK * channels))
            .for_each(|(o, i)| body(o, &mut [], i));
    }
    let transparent = if has_alpha && transparent.iter().any(|&t| t) {
        Some(transparent)
    } else {
        None
    };
    (rgb, transparent)
}

/// Converts any decoded `DynamicImage` into a [`Decoded`] (8-bit RGB without alpha is moved,
/// not copied).
pub(crate) fn from_dynamic(image: DynamicImage) -> Result<Decoded, AnalysisError> {
    let (w, h) = (image.width(), image.height());
    check_size(w, h, u64::MAX)?;
    // A 16-bit image whose every sample is an 8-bit value times 257 (an 8-bit image stored
    // as 16-bit, as farbfeld always is) holds 8-bit codes: read it as the 8-bit image it is,
    // so it gets exactly the 8-bit analysis (and a quarter of the memory).
    let eight = |samples: &[u16]| samples.par_iter().all(|&v| v % 257 == 0);
    let image = match image {
        DynamicImage::ImageLuma16(ref i) if eight(i.as_raw()) => {
            DynamicImage::ImageLuma8(image.to_luma8())
        }
        DynamicImage::ImageLumaA16(ref i) if eight(i.as_raw()) => {
            DynamicImage::ImageLumaA8(image.to_luma_alpha8())
        }
        DynamicImage::ImageRgb16(ref i) if eight(i.as_raw()) => {
            DynamicImage::ImageRgb8(image.to_rgb8())
        }
        DynamicImage::ImageRgba16(ref i) if eight(i.as_raw()) => {
            DynamicImage::ImageRgba8(image.to_rgba8())
        }
        other => other,
    };
    let l16 = srgb16_lut();
    let a16 = |v: u16| v as f32 / 65535.0;
    let lf = |v: f32| if v.is_finite() { v.max(0.0) } else { 0.0 };
    let af = |v: f32| v;
    let l16f = |v: u16| l16[v as usize];
    let (pixels, transparent, float) = match image {
        DynamicImage::ImageRgb8(i) => (Pixels::Srgb8(i.into_raw()), None, false),
        DynamicImage::ImageLuma8(i) => {
            let (r, t) = convert8(i.as_raw(), 1, true, false);
            (Pixels::Srgb8(r), t, false)
        }
        DynamicImage::ImageLumaA8(i) => {
            let (r, t) = convert8(i.as_raw(), 2, true, true);
            (Pixels::Srgb8(r), t, false)
        }
        DynamicImage::ImageRgba8(i) => {
            let (r, t) = convert8(i.as_raw(), 4, false, true);
            (Pixels::Srgb8(r), t, false)
        }
        DynamicImage::ImageLuma16(i) => {
            let (r, t) = convert(i.as_raw(), 1, true, false, l16f, a16);
            (Pixels::Linear(r), t, false)
        }
        DynamicImage::ImageLumaA16(i) => {
            let (r, t) = convert(i.as_raw(), 2, true, true, l16f, a16);
            (Pixels::Linear(r), t, false)
        }
        DynamicImage::ImageRgb16(i) => (Pixels::Linear(flat_map(i.as_raw(), l16f)), None, false),
        DynamicImage::ImageRgba16(i) => {
            let (r, t) = convert(i.as_raw(), 4, false, true, l16f, a16);
            (Pixels::Linear(r), t, false)
        }
        DynamicImage::ImageRgb32F(i) => (Pixels::Linear(flat_map(i.as_raw(), lf)), None, true),
        DynamicImage::ImageRgba32F(i) => {
            let (r, t) = convert(i.as_raw(), 4, false, true, lf, af);
            (Pixels::Linear(r), t, true)
        }
        other => {
            // Future pixel layouts: go through RGBA f32 (sRGB-encoded for integer sources).
            let i = other.to_rgba32f();
            let (r, t) = convert(
                i.as_raw(),
                4,
                false,
                true,
                |v: f32| colour::srgb_to_linear(v.clamp(0.0, 1.0)),
                af,
            );
            (Pixels::Linear(r), t, false)
        }
    };
    let clipped_fraction = match (&pixels, float) {
        (Pixels::Linear(rgb), true) => {
            let clipped = rgb
                .par_chunks(3)
                .filter(|p| p.iter().any(|&c| c > 1.0))
                .count();
            clipped as f64 / (w as f64 * h as f64)
        }
        _ => 0.0,
    };
    Ok(Decoded {
        width: w,
        height: h,
        pixels,
        transparent,
        clipped_fraction,
        format: None,
        reduced_from: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sixteen_bit_images_of_eight_bit_values_are_read_as_eight_bit() {
        let eight = image::RgbImage::from_fn(5, 4, |x, y| image::Rgb([x as u8 * 50, y as u8, 7]));
        let wide = DynamicImage::ImageRgb8(eight.clone()).to_rgb16();
        let d = from_dynamic(DynamicImage::ImageRgb16(wide.clone())).expect("decodes");
        assert_eq!(d.pixels, Pixels::Srgb8(eight.into_raw()));
        // One sample that is not a multiple of 257: genuine 16-bit, kept in linear light.
        let mut genuine = wide;
        genuine.get_pixel_mut(2, 1).0[1] = 1000;
        let d = from_dynamic(DynamicImage::ImageRgb16(genuine)).expect("decodes");
        assert!(matches!(d.pixels, Pixels::Linear(_)));
        assert!((d.pixels.linear(3 * (5 + 2) + 1) - colour::srgb16_to_linear(1000)).abs() < 1e-7);
    }

    #[test]
    fn the_dct_scale_is_the_largest_reduction_above_the_working_size() {
        // (displayed size, working side, eighths)
        for (size, side, eighths) in [
            ((1920, 1080), 512, Some(4)), // 1/4: 480x270 < 512x288
            ((3840, 2160), 512, Some(2)), // 1/8: 480x270 < 512x288
            ((7680, 4320), 512, Some(1)),
            ((1080, 1920), 512, Some(4)),
            ((1024, 768), 512, Some(4)), // 512x384, exactly the working size
            ((1023, 768), 512, Some(4)), // 1/2 rounds 511.5 up to 512: still the working 512x384
            ((1000, 600), 512, None),
            ((4100, 1030), 512, Some(1)), // 513x129 (rounded up) >= 512x129
            ((3840, 2160), 224, Some(1)),
            ((3840, 2160), 1024, Some(4)),
            ((3840, 2160), 2048, None),
        ] {
            let got = jpeg_idct_scale(size, side);
            assert_eq!(got, eighths, "{size:?} at {side}");
            if let Some(e) = got {
                let (ww, wh, _) = super::super::resample::working_size(size.0, size.1, Some(side));
                let (sw, sh) = jpeg_scaled_size(size, e);
                assert!(sw as usize >= ww && sh as usize >= wh, "{size:?}");
            }
        }
    }

    #[test]
    fn size_checks_are_distinct() {
        assert!(matches!(
            check_size(0, 5, 100),
            Err(AnalysisError::ZeroSized { .. })
        ));
        assert!(matches!(
            check_size(1, 1, 100),
            Err(AnalysisError::TooSmall { .. })
        ));
        assert!(matches!(
            check_size(2, 50, 100),
            Err(AnalysisError::TooSmall { .. })
        ));
        assert!(matches!(
            check_size(11, 10, 100),
            Err(AnalysisError::TooLarge { .. })
        ));
        assert!(check_size(10, 10, 100).is_ok());
        assert!(check_size(3, 3, 100).is_ok());
    }

    #[test]
    fn rgb8_is_linearised() {
        let img = image::RgbImage::from_fn(3, 3, |x, _| {
            image::Rgb([0, 255, if x == 0 { 188 } else { 0 }])
        });
        let d = from_rgb8(&img).unwrap();
        assert_eq!(d.linear_rgb(1, 1), Some([0.0, 1.0, 0.0]));
        let b = d.linear_rgb(0, 2).unwrap()[2];
        // sRGB 188 is linear ~0.5029.
        assert!((b - 0.5029).abs() < 1e-3, "{b}");
        assert_eq!(d.linear_rgb(3, 0), None);
    }

    #[test]
    fn alpha_below_half_is_transparent() {
        let img = image::RgbaImage::from_fn(4, 3, |x, _| {
            image::Rgba([200, 100, 50, [0, 127, 128, 255][x as usize]])
        });
        let d = from_dynamic(DynamicImage::ImageRgba8(img)).unwrap();
        assert!(d.is_transparent(0, 0));
        assert!(d.is_transparent(1, 0));
        assert!(!d.is_transparent(2, 0));
        assert!(!d.is_transparent(3, 2));
    }
}

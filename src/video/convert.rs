//! Conversion of decoded frames: to 8-bit RGB for the analyser, and to the cut detector's
//! luma signature.
//!
//! Only frames that are analysed are converted to 8-bit RGB, at the size the analyser asks
//! for. Reductions of 8-bit planar Y′CbCr and NV12/NV21 frames (what nearly every decoder
//! delivers) go through [`super::yuv`]: exact area averaging of each plane, then the matrix.
//! A frame at its own size, and other formats (RGB, palette, high bit depth, ...), go through
//! swscale: area averaging when smaller, bilinear otherwise. Both use the BT.709 matrix when
//! the stream says so or is at least 720 lines high and unspecified, BT.2020 or SMPTE 240M
//! when the stream says so, BT.601 otherwise, and full or limited range as the frame says.
//! Rows are read with the frame's stride, so padded rows are handled.

use ffmpeg::format::Pixel;
use ffmpeg::software::scaling;
use ffmpeg::util::frame::video::Video as VideoFrame;
use ffmpeg_next as ffmpeg;

use super::cuts::Signature;
use super::yuv::{self, Chroma, Matrix, Plane, YuvImage, YuvToRgb};
use super::{RgbFrame, VideoError};

/// The pixel formats whose plane 0 is 8-bit luma.
fn has_luma_plane(format: Pixel) -> bool {
    matches!(
        format,
        Pixel::YUV420P
            | Pixel::YUVJ420P
            | Pixel::YUV422P
            | Pixel::YUVJ422P
            | Pixel::YUV444P
            | Pixel::YUVJ444P
            | Pixel::YUV440P
            | Pixel::YUVJ440P
            | Pixel::YUV411P
            | Pixel::YUV410P
            | Pixel::YUVA420P
            | Pixel::NV12
            | Pixel::NV21
            | Pixel::GRAY8
    )
}

/// Converts decoded frames. Holds the (non-`Send`) swscale contexts, rebuilt when the frame
/// size or format changes: the decoding thread keeps one for the cut signatures, and every
/// analysis worker one for the RGB conversion of the frames it analyses.
pub(crate) struct Converter {
    yuv: Option<yuv::Reducer>,
    rgb: Option<scaling::Context>,
    grey: Option<scaling::Context>,
    rgb_out: VideoFrame,
    grey_out: VideoFrame,
}

const GREY_W: u32 = 64;
const GREY_H: u32 = 36;

fn same_input(ctx: &scaling::Context, frame: &VideoFrame) -> bool {
    let i = ctx.input();
    i.format == frame.format() && i.width == frame.width() && i.height == frame.height()
}

impl Converter {
    pub(crate) fn new() -> Self {
        Converter {
            yuv: None,
            rgb: None,
            grey: None,
            rgb_out: VideoFrame::empty(),
            grey_out: VideoFrame::empty(),
        }
    }

    /// The cut-detection signature of a frame: straight from the luma plane when there is one,
    /// otherwise from a small grey conversion.
    pub(crate) fn signature(
        &mut self,
        frame: &VideoFrame,
    ) -> Result<Option<Signature>, VideoError> {
        let (w, h) = (frame.width() as usize, frame.height() as usize);
        if has_luma_plane(frame.format()) {
            return Ok(Signature::from_luma(frame.data(0), w, h, frame.stride(0)));
        }
        if !self.grey.as_ref().is_some_and(|c| same_input(c, frame)) {
            self.grey = Some(
                scaling::Context::get(
                    frame.format(),
                    frame.width(),
                    frame.height(),
                    Pixel::GRAY8,
                    GREY_W,
                    GREY_H,
                    scaling::Flags::AREA,
                )
                .map_err(|e| {
                    VideoError::Ffmpeg(format!("cannot convert {:?} frames: {e}", frame.format()))
                })?,
            );
        }
        let Some(ctx) = self.grey.as_mut() else {
            return Ok(None);
        };
        ctx.run(frame, &mut self.grey_out)
            .map_err(|e| VideoError::Ffmpeg(e.to_string()))?;
        Ok(Signature::from_luma(
            self.grey_out.data(0),
            GREY_W as usize,
            GREY_H as usize,
            self.grey_out.stride(0),
        ))
    }

    /// Converts a decoded frame to an owned, unpadded RGB image of `size` (the frame's own
    /// size, or smaller: reduced by area averaging).
    pub(crate) fn rgb(
        &mut self,
        frame: &VideoFrame,
        size: (u32, u32),
    ) -> Result<RgbFrame, VideoError> {
        let (w, h) = size;
        if w == 0 || h == 0 || frame.width() == 0 || frame.height() == 0 {
            return Err(VideoError::Ffmpeg("decoded frame has no pixels".into()));
        }
        // Reductions (the clip working size) in Rust; a frame at its own size, or of another
        // format, through swscale, whose unscaled Y′CbCr converter is the faster one there.
        if (w, h) != (frame.width(), frame.height()) {
            if let Some(rgb) = self.rgb_area(frame, size) {
                return rgb;
            }
        }
        self.rgb_swscale(frame, size)
    }

    /// [`Converter::rgb`] through [`yuv`] (area reduction and conversion in Rust), for 8-bit
    /// planar Y′CbCr and NV12/NV21 frames; `None` for other formats.
    fn rgb_area(
        &mut self,
        frame: &VideoFrame,
        (w, h): (u32, u32),
    ) -> Option<Result<RgbFrame, VideoError>> {
        let image = yuv_image(frame)?;
        let out = (w as usize, h as usize);
        let reducer = match self.yuv.take() {
            Some(r) if r.fits(&image, out) => self.yuv.insert(r),
            _ => {
                let luma = (image.luma.width, image.luma.height);
                self.yuv
                    .insert(yuv::Reducer::new(luma, image.chroma_size(), out))
            }
        };
        let (matrix, full) = colour_matrix(frame);
        let Some(pixels) = reducer.to_rgb(&image, &YuvToRgb::new(matrix, full)) else {
            return Some(Err(VideoError::Ffmpeg(
                "decoded frame is shorter than its size".into(),
            )));
        };
        Some(
            RgbFrame::from_raw(w, h, pixels)
                .ok_or_else(|| VideoError::Internal("RGB buffer size mismatch".into())),
        )
    }

    /// [`Converter::rgb`] through swscale, for the formats [`yuv`] does not handle.
    fn rgb_swscale(
        &mut self,
        frame: &VideoFrame,
        size: (u32, u32),
    ) -> Result<RgbFrame, VideoError> {
        let (w, h) = size;
        let reusable = self.rgb.as_ref().is_some_and(|c| {
            same_input(c, frame) && c.output().width == w && c.output().height == h
        });
        if !reusable {
            let flags = if (w, h) == (frame.width(), frame.height()) {
                scaling::Flags::BILINEAR
            } else {
                scaling::Flags::AREA
            };
            let mut ctx = scaling::Context::get(
                frame.format(),
                frame.width(),
                frame.height(),
                Pixel::RGB24,
                w,
                h,
                flags,
            )
            .map_err(|e| {
                VideoError::Ffmpeg(format!("cannot convert {:?} frames: {e}", frame.format()))
            })?;
            set_colourspace(&mut ctx, frame);
            self.rgb = Some(ctx);
            // A new output size needs a new output frame (swscale refuses a changed one).
            self.rgb_out = VideoFrame::empty();
        }
        let Some(ctx) = self.rgb.as_mut() else {
            return Err(VideoError::Internal("no scaling context".into()));
        };
        ctx.run(frame, &mut self.rgb_out)
            .map_err(|e| VideoError::Ffmpeg(e.to_string()))?;
        let stride = self.rgb_out.stride(0);
        let data = self.rgb_out.data(0);
        let row = w as usize * 3;
        let mut pixels = Vec::with_capacity(row * h as usize);
        for y in 0..h as usize {
            let line = data.get(y * stride..y * stride + row).ok_or_else(|| {
                VideoError::Ffmpeg("converted frame is shorter than its size".into())
            })?;
            pixels.extend_from_slice(line);
        }
        RgbFrame::from_raw(w, h, pixels)
            .ok_or_else(|| VideoError::Internal("RGB buffer size mismatch".into()))
    }
}

/// The Y′CbCr matrix and range (`true`: full) of a frame: what the stream says; when it says
/// nothing, BT.709 from 720 lines up and BT.601 below (what players assume). Full range when
/// the frame says so or has a JPEG ("J") pixel format.
pub(crate) fn colour_matrix(frame: &VideoFrame) -> (Matrix, bool) {
    use ffmpeg::color::{Range, Space};
    let matrix = match frame.color_space() {
        Space::BT709 => Matrix::Bt709,
        Space::Unspecified if frame.height() >= 720 => Matrix::Bt709,
        Space::BT2020NCL | Space::BT2020CL => Matrix::Bt2020,
        Space::SMPTE240M => Matrix::Smpte240m,
        _ => Matrix::Bt601,
    };
    let full = frame.color_range() == Range::JPEG
        || matches!(
            frame.format(),
            Pixel::YUVJ420P | Pixel::YUVJ422P | Pixel::YUVJ444P | Pixel::YUVJ440P
        );
    (matrix, full)
}

/// The planes of an 8-bit planar Y′CbCr or NV12/NV21 frame, for [`yuv::Reducer`]; `None` for
/// any other format, or rows stored bottom-up (negative strides).
fn yuv_image(frame: &VideoFrame) -> Option<YuvImage<'_>> {
    // (log2 of the chroma subsampling horizontally, vertically; interleaved; Cr first)
    let (sx, sy, interleaved, cr_first) = match frame.format() {
        Pixel::YUV420P | Pixel::YUVJ420P => (1, 1, false, false),
        Pixel::YUV422P | Pixel::YUVJ422P => (1, 0, false, false),
        Pixel::YUV444P | Pixel::YUVJ444P => (0, 0, false, false),
        Pixel::YUV440P | Pixel::YUVJ440P => (0, 1, false, false),
        Pixel::YUV411P => (2, 0, false, false),
        Pixel::YUV410P => (2, 2, false, false),
        Pixel::NV12 => (1, 1, true, false),
        Pixel::NV21 => (1, 1, true, true),
        _ => return None,
    };
    let planes = if interleaved { 2 } else { 3 };
    // SAFETY: the pointer is the frame's own AVFrame, valid while `frame` is borrowed.
    let linesize = unsafe { (*frame.as_ptr()).linesize };
    if frame.planes() < planes || linesize[..planes].iter().any(|&l| l <= 0) {
        return None;
    }
    let (w, h) = (frame.width() as usize, frame.height() as usize);
    // Chroma sizes round up (AV_CEIL_RSHIFT), as the decoders allocate them.
    let (cw, ch) = ((w + (1 << sx) - 1) >> sx, (h + (1 << sy) - 1) >> sy);
    let plane = |index: usize, width, height| Plane {
        data: frame.data(index),
        stride: frame.stride(index),
        width,
        height,
    };
    let chroma = if interleaved {
        Chroma::Interleaved {
            pairs: plane(1, cw, ch),
            cr_first,
        }
    } else {
        Chroma::Planar {
            cb: plane(1, cw, ch),
            cr: plane(2, cw, ch),
        }
    };
    Some(YuvImage {
        luma: plane(0, w, h),
        chroma,
    })
}

/// Tells swscale which YUV matrix and range the frame uses (it assumes BT.601 limited range
/// otherwise). RGB output is always full range.
fn set_colourspace(ctx: &mut scaling::Context, frame: &VideoFrame) {
    use ffmpeg::ffi;
    let yuv = frame
        .format()
        .descriptor()
        .is_some_and(|d| d.name().starts_with("yuv") || d.name().starts_with("nv"));
    if !yuv {
        return;
    }
    let (matrix, full) = colour_matrix(frame);
    let matrix = match matrix {
        Matrix::Bt709 => ffi::SWS_CS_ITU709,
        Matrix::Bt2020 => ffi::SWS_CS_BT2020,
        Matrix::Smpte240m => ffi::SWS_CS_SMPTE240M,
        Matrix::Bt601 => ffi::SWS_CS_ITU601,
    };
    // SAFETY: the context pointer is valid for the lifetime of `ctx`; the coefficient tables
    // are static data owned by libswscale.
    unsafe {
        let table = ffi::sws_getCoefficients(matrix);
        let rgb_table = ffi::sws_getCoefficients(ffi::SWS_CS_DEFAULT);
        ffi::sws_setColorspaceDetails(
            ctx.as_mut_ptr(),
            table,
            i32::from(full),
            rgb_table,
            1,
            0,
            1 << 16,
            1 << 16,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::video::probe::init;
    use ffmpeg::color::{Range, Space};

    /// A 4:2:0 or NV12 frame of smooth, asymmetric content: luma rises to the right and
    /// down, Cb along x, Cr against y, with no hard edges (where the two filters differ).
    fn frame(format: Pixel, (w, h): (u32, u32), space: Space, range: Range) -> VideoFrame {
        init();
        let mut f = VideoFrame::new(format, w, h);
        f.set_color_space(space);
        f.set_color_range(range);
        let (w, h) = (w as usize, h as usize);
        let stride = f.stride(0);
        for (y, row) in f.data_mut(0).chunks_mut(stride).take(h).enumerate() {
            for (x, v) in row[..w].iter_mut().enumerate() {
                *v = (30 + 150 * x / w + 40 * y / h) as u8;
            }
        }
        let (cw, ch) = (w.div_ceil(2), h.div_ceil(2));
        let cb = |x: usize, _y: usize| (70 + 120 * x / cw) as u8;
        let cr = |_x: usize, y: usize| (190 - 110 * y / ch) as u8;
        if format == Pixel::NV12 {
            let stride = f.stride(1);
            for (y, row) in f.data_mut(1).chunks_mut(stride).take(ch).enumerate() {
                for x in 0..cw {
                    row[2 * x] = cb(x, y);
                    row[2 * x + 1] = cr(x, y);
                }
            }
        } else {
            for (plane, value) in [(1usize, &cb as &dyn Fn(usize, usize) -> u8), (2, &cr)] {
                let stride = f.stride(plane);
                for (y, row) in f.data_mut(plane).chunks_mut(stride).take(ch).enumerate() {
                    for (x, v) in row[..cw].iter_mut().enumerate() {
                        *v = value(x, y);
                    }
                }
            }
        }
        f
    }

    fn differences(a: &RgbFrame, b: &RgbFrame) -> (f64, u8) {
        assert_eq!(a.dimensions(), b.dimensions());
        let mut sum = 0u64;
        let mut max = 0u8;
        for (p, q) in a.as_raw().iter().zip(b.as_raw()) {
            let d = p.abs_diff(*q);
            sum += u64::from(d);
            max = max.max(d);
        }
        (sum as f64 / a.as_raw().len() as f64, max)
    }

    /// The exact R′G′B′ codes of one Y′CbCr triple, from the standards' equations in f64:
    /// `E′R = Y + 2(1 − Kr)·Cr`, `E′B = Y + 2(1 − Kb)·Cb`, `E′G = (Y − Kr·E′R − Kb·E′B)/Kg`.
    fn exact(matrix: Matrix, full: bool, yuv: [u8; 3]) -> [u8; 3] {
        let (kr, kb) = match matrix {
            Matrix::Bt601 => (0.299, 0.114),
            Matrix::Bt709 => (0.2126, 0.0722),
            Matrix::Bt2020 => (0.2627, 0.0593),
            Matrix::Smpte240m => (0.212, 0.087),
        };
        let [y, cb, cr] = yuv.map(f64::from);
        let (y, cb, cr) = if full {
            (y / 255.0, (cb - 128.0) / 255.0, (cr - 128.0) / 255.0)
        } else {
            (
                (y - 16.0) / 219.0,
                (cb - 128.0) / 224.0,
                (cr - 128.0) / 224.0,
            )
        };
        let r = y + 2.0 * (1.0 - kr) * cr;
        let b = y + 2.0 * (1.0 - kb) * cb;
        let g = (y - kr * r - kb * b) / (1.0 - kr - kb);
        [r, g, b].map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
    }

    #[test]
    fn constant_frames_give_the_exact_colour_in_every_matrix_and_range() {
        // An asymmetric colour (all channels apart), in each matrix and range the frame can
        // declare; swscale, reading the same frame, is the independent check that the frame's
        // metadata picked the same matrix and range (within its fixed-point rounding).
        for (space, matrix) in [
            (Space::BT709, Matrix::Bt709),
            (Space::BT470BG, Matrix::Bt601),
            (Space::BT2020NCL, Matrix::Bt2020),
            (Space::SMPTE240M, Matrix::Smpte240m),
        ] {
            for (range, full) in [(Range::MPEG, false), (Range::JPEG, true)] {
                for yuv in [[120u8, 90, 200], [60, 170, 100]] {
                    init();
                    let mut f = VideoFrame::new(Pixel::YUV420P, 96, 54);
                    f.set_color_space(space);
                    f.set_color_range(range);
                    for (plane, v) in yuv.iter().enumerate() {
                        f.data_mut(plane).fill(*v);
                    }
                    let mut c = Converter::new();
                    let want = exact(matrix, full, yuv);
                    for size in [(96, 54), (48, 27), (17, 10)] {
                        let ours = c.rgb_area(&f, size).expect("Y′CbCr").expect("rust path");
                        assert!(
                            ours.pixels().all(|p| p.0 == want),
                            "{space:?} {range:?} {yuv:?}: {:?} != {want:?}",
                            ours.get_pixel(0, 0)
                        );
                    }
                    let theirs = c.rgb_swscale(&f, (96, 54)).expect("swscale");
                    let p = theirs.get_pixel(5, 5).0;
                    for k in 0..3 {
                        assert!(
                            p[k].abs_diff(want[k]) <= 2,
                            "{space:?} {range:?} {yuv:?}: swscale {p:?}, exact {want:?}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn rust_reduction_agrees_with_swscale_on_a_smooth_frame() {
        // The same frame through both paths, at the clip working size (both area-average in
        // Y′CbCr) and at full size (conversion only, chroma upsampled). swscale's fixed-point
        // area filter loses about 1 % of the level in limited range (235 comes out as 253, not
        // 255; see the test above for the exact values), hence the wider bound when reducing.
        for range in [Range::MPEG, Range::JPEG] {
            let f = frame(Pixel::YUV420P, (1280, 720), Space::BT709, range);
            for (size, mean_bound, max_bound) in [((224, 126), 2.0, 6), ((1280, 720), 1.1, 3)] {
                let mut c = Converter::new();
                let ours = c.rgb_area(&f, size).expect("Y′CbCr").expect("rust path");
                let theirs = c.rgb_swscale(&f, size).expect("swscale path");
                let (mean, max) = differences(&ours, &theirs);
                assert!(
                    mean < mean_bound && max <= max_bound,
                    "{range:?} {size:?}: mean {mean:.3}, max {max}"
                );
            }
        }
    }

    #[test]
    fn reductions_go_through_rust_and_full_size_through_swscale() {
        let f = frame(Pixel::YUV420P, (320, 180), Space::BT709, Range::MPEG);
        let mut c = Converter::new();
        let reduced = c.rgb(&f, (224, 126)).expect("reduced");
        let rust = c.rgb_area(&f, (224, 126)).expect("Y′CbCr").expect("rust");
        assert_eq!(reduced, rust);
        let full = c.rgb(&f, (320, 180)).expect("full size");
        assert_eq!(full, c.rgb_swscale(&f, (320, 180)).expect("swscale"));
        // The two paths really differ (swscale's rounding), so the checks above can fail.
        assert_ne!(
            full,
            c.rgb_area(&f, (320, 180)).expect("Y′CbCr").expect("rust")
        );
    }

    #[test]
    fn nv12_frames_convert_like_planar_ones() {
        let planar = frame(Pixel::YUV420P, (333, 187), Space::BT709, Range::MPEG);
        let nv12 = frame(Pixel::NV12, (333, 187), Space::BT709, Range::MPEG);
        let mut c = Converter::new();
        let a = c.rgb(&planar, (97, 55)).expect("planar");
        let b = c.rgb(&nv12, (97, 55)).expect("nv12");
        assert_eq!(a, b);
        let theirs = c.rgb_swscale(&nv12, (97, 55)).expect("swscale");
        let (mean, max) = differences(&b, &theirs);
        assert!(mean < 2.0 && max <= 6, "mean {mean:.3}, max {max}");
    }

    #[test]
    fn matrix_follows_the_stream_then_the_frame_height() {
        let f = frame(Pixel::YUV420P, (64, 48), Space::Unspecified, Range::MPEG);
        assert_eq!(colour_matrix(&f), (Matrix::Bt601, false));
        let f = frame(Pixel::YUV420P, (1280, 720), Space::Unspecified, Range::JPEG);
        assert_eq!(colour_matrix(&f), (Matrix::Bt709, true));
        let f = frame(Pixel::YUV420P, (64, 48), Space::BT2020NCL, Range::MPEG);
        assert_eq!(colour_matrix(&f), (Matrix::Bt2020, false));
        let f = frame(Pixel::YUVJ420P, (64, 48), Space::BT709, Range::Unspecified);
        assert_eq!(colour_matrix(&f), (Matrix::Bt709, true));
    }
}

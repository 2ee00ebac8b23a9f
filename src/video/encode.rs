//! Encoding RGB frames to a video file with FFmpeg (`ffmpeg-next`): H.264 through libx264
//! when the system's libavcodec has it (Debian 12's has), otherwise MPEG-4 Part 2; 4:2:0
//! (`yuv420p`), so the width and height must be even. The container follows the file
//! name's extension (`.mp4`, `.mkv`, `.mov`, ...).
//!
//! Colour: the RGB frames are 8-bit sRGB; swscale converts them to limited-range BT.601
//! Y′CbCr, and the stream is tagged so (`bt470bg`, `tv`), which is what players assume for
//! untagged SD video and what the decoder side ([`super::yuv`]) reads back.

use std::path::{Path, PathBuf};

use ffmpeg::format::Pixel;
use ffmpeg::software::scaling;
use ffmpeg::util::frame::video::Video as VideoFrame;
use ffmpeg::{codec, encoder, Dictionary, Packet, Rational};
use ffmpeg_next as ffmpeg;

use super::VideoError;

/// The encoder chosen for a movie.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VideoCodec {
    /// H.264 through libx264 (`preset veryfast`, `crf 18`).
    H264,
    /// MPEG-4 Part 2 (libavcodec's own `mpeg4`), at a bit rate of 0.25 bit per pixel.
    Mpeg4,
}

impl VideoCodec {
    /// FFmpeg's codec name, as ffprobe reports it (`h264`, `mpeg4`).
    pub fn name(self) -> &'static str {
        match self {
            VideoCodec::H264 => "h264",
            VideoCodec::Mpeg4 => "mpeg4",
        }
    }
}

/// The first encoder this libavcodec opens: H.264 when it has libx264, else MPEG-4 Part 2.
pub fn available_codec() -> VideoCodec {
    super::probe::init();
    if encoder::find_by_name("libx264").is_some() {
        VideoCodec::H264
    } else {
        VideoCodec::Mpeg4
    }
}

/// A video file being written, one RGB frame at a time.
pub struct MovieWriter {
    output: ffmpeg::format::context::Output,
    encoder: encoder::Video,
    scaler: scaling::Context,
    rgb: VideoFrame,
    yuv: VideoFrame,
    time_base: Rational,
    stream_time_base: Rational,
    next_pts: i64,
    width: u32,
    height: u32,
    codec: VideoCodec,
    path: PathBuf,
    finished: bool,
}

fn ff(context: &str) -> impl Fn(ffmpeg::Error) -> VideoError + '_ {
    move |e| VideoError::Ffmpeg(format!("{context}: {e}"))
}

impl MovieWriter {
    /// Creates `path` for `width` × `height` frames (both even, at least 2) at `fps` frames
    /// per second.
    pub fn create(path: &Path, width: u32, height: u32, fps: f64) -> Result<Self, VideoError> {
        super::probe::init();
        if width < 2 || height < 2 || width % 2 == 1 || height % 2 == 1 {
            return Err(VideoError::InvalidOption {
                name: "size",
                message: format!(
                    "a movie needs an even width and height of at least 2 (4:2:0), not \
                     {width}x{height}"
                ),
            });
        }
        if !(fps.is_finite() && (0.1..=1000.0).contains(&fps)) {
            return Err(VideoError::InvalidOption {
                name: "fps",
                message: format!("must be 0.1 to 1000 frames per second, not {fps}"),
            });
        }
        let mut output = ffmpeg::format::output(path).map_err(|e| match e {
            ffmpeg::Error::Other { errno } if errno != 0 => {
                VideoError::Io(std::io::Error::from_raw_os_error(errno).to_string())
            }
            e => VideoError::Ffmpeg(format!("cannot create the video file: {e}")),
        })?;
        let global_header = output
            .format()
            .flags()
            .contains(ffmpeg::format::Flags::GLOBAL_HEADER);
        // av_d2q: 25 -> 25/1, 29.97 -> 2997/100.
        let rate = Rational::from(fps).reduce();
        let time_base = rate.invert();
        let mut chosen = None;
        let mut last_error = String::from("no MPEG-4 encoder in this FFmpeg build");
        for codec in [available_codec(), VideoCodec::Mpeg4] {
            let found = match codec {
                VideoCodec::H264 => encoder::find_by_name("libx264"),
                VideoCodec::Mpeg4 => encoder::find(codec::Id::MPEG4),
            };
            let Some(found) = found else { continue };
            let mut enc = codec::context::Context::new_with_codec(found)
                .encoder()
                .video()
                .map_err(ff("cannot make the encoder"))?;
            enc.set_width(width);
            enc.set_height(height);
            enc.set_format(Pixel::YUV420P);
            enc.set_time_base(time_base);
            enc.set_frame_rate(Some(rate));
            enc.set_colorspace(ffmpeg::color::Space::BT470BG);
            enc.set_color_range(ffmpeg::color::Range::MPEG);
            enc.set_gop(((fps * 2.0).round() as u32).max(1));
            if global_header {
                enc.set_flags(codec::Flags::GLOBAL_HEADER);
            }
            let mut options = Dictionary::new();
            match codec {
                VideoCodec::H264 => {
                    options.set("preset", "veryfast");
                    options.set("crf", "18");
                }
                VideoCodec::Mpeg4 => {
                    let bits = (f64::from(width) * f64::from(height) * fps * 0.25) as usize;
                    enc.set_bit_rate(bits.max(200_000));
                    enc.set_max_b_frames(0);
                }
            }
            match enc.open_with(options) {
                Ok(opened) => {
                    chosen = Some((codec, found, opened));
                    break;
                }
                Err(e) => last_error = format!("cannot open the {} encoder: {e}", codec.name()),
            }
        }
        let Some((codec, found, encoder)) = chosen else {
            return Err(VideoError::Ffmpeg(last_error));
        };
        {
            let mut stream = output
                .add_stream(found)
                .map_err(ff("cannot add the video stream"))?;
            stream.set_parameters(&encoder);
            stream.set_time_base(time_base);
        }
        output
            .write_header()
            .map_err(ff("cannot write the file header"))?;
        let stream_time_base = output.stream(0).map(|s| s.time_base()).unwrap_or(time_base);
        let scaler = scaling::Context::get(
            Pixel::RGB24,
            width,
            height,
            Pixel::YUV420P,
            width,
            height,
            scaling::Flags::BILINEAR,
        )
        .map_err(ff("cannot convert RGB to yuv420p"))?;
        Ok(MovieWriter {
            output,
            encoder,
            scaler,
            rgb: VideoFrame::new(Pixel::RGB24, width, height),
            yuv: VideoFrame::empty(),
            time_base,
            stream_time_base,
            next_pts: 0,
            width,
            height,
            codec,
            path: path.to_path_buf(),
            finished: false,
        })
    }

    /// The encoder in use.
    pub fn codec(&self) -> VideoCodec {
        self.codec
    }

    /// Appends one frame (of the size given to [`MovieWriter::create`]).
    pub fn push(&mut self, image: &image::RgbImage) -> Result<(), VideoError> {
        if image.dimensions() != (self.width, self.height) {
            return Err(VideoError::Internal(format!(
                "a {}x{} frame for a {}x{} movie",
                image.width(),
                image.height(),
                self.width,
                self.height
            )));
        }
        let row = self.width as usize * 3;
        let stride = self.rgb.stride(0);
        let data = self.rgb.data_mut(0);
        for (y, src) in image.as_raw().chunks_exact(row).enumerate() {
            data[y * stride..y * stride + row].copy_from_slice(src);
        }
        self.scaler
            .run(&self.rgb, &mut self.yuv)
            .map_err(ff("cannot convert a frame to yuv420p"))?;
        self.yuv.set_pts(Some(self.next_pts));
        self.next_pts += 1;
        self.encoder
            .send_frame(&self.yuv)
            .map_err(ff("cannot encode a frame"))?;
        self.drain()
    }

    fn drain(&mut self) -> Result<(), VideoError> {
        let mut packet = Packet::empty();
        while self.encoder.receive_packet(&mut packet).is_ok() {
            packet.set_stream(0);
            packet.rescale_ts(self.time_base, self.stream_time_base);
            packet
                .write_interleaved(&mut self.output)
                .map_err(ff("cannot write a packet"))?;
        }
        Ok(())
    }

    /// Flushes the encoder and writes the container's trailer.
    pub fn finish(mut self) -> Result<(), VideoError> {
        self.encoder
            .send_eof()
            .map_err(ff("cannot flush the encoder"))?;
        self.drain()?;
        self.output
            .write_trailer()
            .map_err(ff("cannot finish the video file"))?;
        self.finished = true;
        Ok(())
    }

    /// Frames pushed so far.
    pub fn frames(&self) -> u64 {
        self.next_pts as u64
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for MovieWriter {
    /// A movie that was not finished (an error part-way) is removed, not left truncated.
    fn drop(&mut self) {
        if !self.finished {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

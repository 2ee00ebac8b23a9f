//! Probing: is a file a still or a video (judged by its content), and opening a clip: its
//! container, its best video stream and that stream's decoder, and what the container says
//! about it ([`VideoInfo`]).

use std::path::Path;
use std::sync::Once;

use ffmpeg::codec::threading;
use ffmpeg_next as ffmpeg;

use super::VideoError;

/// What a file is, judged by its content.
#[derive(Debug, Clone, PartialEq)]
pub enum MediaKind {
    /// An image the `image` crate recognises by its magic bytes (`format` is its name).
    Still {
        /// The image format's name (`Jpeg`, `Png`, ...).
        format: String,
    },
    /// Something libavformat opens with at least one video stream.
    Video(VideoInfo),
}

/// What the container says about the video stream.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct VideoInfo {
    /// libavformat's short name of the container, e.g. `mov,mp4,m4a,3gp,3g2,mj2`.
    pub container: String,
    /// Codec name, e.g. `h264`.
    pub codec: String,
    /// Frame width, pixels.
    pub width: u32,
    /// Frame height, pixels.
    pub height: u32,
    /// Seconds, when known.
    pub duration: Option<f64>,
    /// Frame count: from the container, or duration x average frame rate.
    pub frames: Option<u64>,
    /// Average frame rate, frames per second, when known.
    pub frame_rate: Option<f64>,
}

pub(crate) fn init() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // Registration cannot fail on FFmpeg >= 4; errors are reported per file anyway.
        let _ = ffmpeg::init();
        // The library reports problems as typed errors and warnings, not as log lines.
        ffmpeg::util::log::set_level(ffmpeg::util::log::Level::Quiet);
    });
}

/// Tells a still image from a video by looking at the file's content, never its name.
///
/// First the `image` crate's magic-byte guess; otherwise libavformat's probe. A single image
/// inside a video container is a [`MediaKind::Video`] with one frame.
pub fn probe(path: &Path) -> Result<MediaKind, VideoError> {
    use std::io::Read;
    let mut head = [0u8; 64];
    let mut file = std::fs::File::open(path).map_err(|e| VideoError::Io(e.to_string()))?;
    let mut n = 0;
    while n < head.len() {
        match file.read(&mut head[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(VideoError::Io(e.to_string())),
        }
    }
    if n == 0 {
        return Err(VideoError::NotMedia("the file is empty".into()));
    }
    if let Ok(format) = image::guess_format(&head[..n]) {
        return Ok(MediaKind::Still {
            format: format!("{format:?}"),
        });
    }
    Ok(MediaKind::Video(open(path, 0)?.info))
}

fn seconds(r: ffmpeg::Rational) -> Option<f64> {
    if r.numerator() > 0 && r.denominator() > 0 {
        Some(f64::from(r.numerator()) / f64::from(r.denominator()))
    } else {
        None
    }
}

/// A clip opened for decoding: demuxer, chosen video stream and its multithreaded decoder.
pub(crate) struct Opened {
    pub input: ffmpeg::format::context::Input,
    pub stream_index: usize,
    pub decoder: ffmpeg::decoder::Video,
    /// Seconds per timestamp tick.
    pub time_base: f64,
    /// Stream start time in ticks (0 when unknown).
    pub start_ticks: i64,
    pub info: VideoInfo,
}

/// Opens the file, its best video stream and a decoder for it with `threads` decoder threads
/// (0 = automatic). Errors: unreadable file, not a container libavformat opens, no video
/// stream, no decoder for its codec, no time base, a decoder that does not open.
pub(crate) fn open(path: &Path, threads: usize) -> Result<Opened, VideoError> {
    init();
    std::fs::metadata(path).map_err(|e| VideoError::Io(e.to_string()))?;
    let input = ffmpeg::format::input(path).map_err(|e| {
        VideoError::NotMedia(match e {
            ffmpeg::Error::Eof => "the file ends inside its header: truncated?".to_string(),
            e => e.to_string(),
        })
    })?;
    let stream = input
        .streams()
        .best(ffmpeg::media::Type::Video)
        .ok_or(VideoError::NoVideoStream)?;
    let stream_index = stream.index();
    let parameters = stream.parameters();
    let id = parameters.id();
    if ffmpeg::codec::decoder::find(id).is_none() {
        let name = match id.name() {
            "" => format!("{id:?}"),
            name => name.to_string(),
        };
        return Err(VideoError::UnsupportedCodec(name));
    }
    let timing = StreamTiming::of(&input, &stream)?;
    let decoder = open_decoder(parameters, threads)?;
    let info = VideoInfo {
        container: input.format().name().to_string(),
        codec: id.name().to_string(),
        width: decoder.width(),
        height: decoder.height(),
        duration: timing.duration,
        frames: timing.frames,
        frame_rate: timing.frame_rate,
    };
    Ok(Opened {
        input,
        stream_index,
        decoder,
        time_base: timing.time_base,
        start_ticks: timing.start_ticks,
        info,
    })
}

/// The clock of a video stream, and its length as the container tells it.
struct StreamTiming {
    time_base: f64,
    start_ticks: i64,
    frame_rate: Option<f64>,
    duration: Option<f64>,
    frames: Option<u64>,
}

impl StreamTiming {
    /// Time base and start time of the stream; its average frame rate (else its base rate);
    /// its duration (else the container's); its frame count (else duration x frame rate).
    fn of(
        input: &ffmpeg::format::context::Input,
        stream: &ffmpeg::format::stream::Stream,
    ) -> Result<StreamTiming, VideoError> {
        let time_base = seconds(stream.time_base())
            .ok_or_else(|| VideoError::NotMedia("the video stream has no time base".into()))?;
        let start_ticks = match stream.start_time() {
            t if t == ffmpeg::ffi::AV_NOPTS_VALUE => 0,
            t => t,
        };
        let frame_rate = seconds(stream.avg_frame_rate()).or_else(|| seconds(stream.rate()));
        let duration = if stream.duration() > 0 {
            Some(stream.duration() as f64 * time_base)
        } else if input.duration() > 0 {
            Some(input.duration() as f64 / f64::from(ffmpeg::ffi::AV_TIME_BASE))
        } else {
            None
        };
        let frames = if stream.frames() > 0 {
            Some(stream.frames() as u64)
        } else {
            match (duration, frame_rate) {
                (Some(d), Some(r)) => Some((d * r).round().max(1.0) as u64),
                _ => None,
            }
        };
        Ok(StreamTiming {
            time_base,
            start_ticks,
            frame_rate,
            duration,
            frames,
        })
    }
}

/// The stream's decoder, with frame threading set before it is opened.
fn open_decoder(
    parameters: ffmpeg::codec::Parameters,
    threads: usize,
) -> Result<ffmpeg::decoder::Video, VideoError> {
    let mut context = ffmpeg::codec::Context::from_parameters(parameters)
        .map_err(|e| VideoError::Decoder(e.to_string()))?;
    context.set_threading(threading::Config {
        kind: threading::Type::Frame,
        count: threads,
        ..Default::default()
    });
    context
        .decoder()
        .video()
        .map_err(|e| VideoError::Decoder(e.to_string()))
}

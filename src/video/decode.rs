//! Probing, demuxing, decoding and conversion with FFmpeg (`ffmpeg-next`).
//!
//! - Times: a frame's time is its best-effort timestamp (or pts) times the stream's time
//!   base, minus the stream's start time, in seconds. Frames without a timestamp get the
//!   previous time plus one frame interval; a timestamp that goes backwards is moved just
//!   after the previous one (with a warning).
//! - Frame index: counted from the first frame of the stream, decoded or skipped (see
//!   `docs/video.md`, "Skipping frames"). After a seek (for `start`) the
//!   index of the first decoded frame is estimated as `round(time x average frame rate)` and
//!   counted on from there.
//! - Conversion: only frames that are analysed are converted to 8-bit RGB, at the size the
//!   analyser asks for. Reductions of 8-bit planar Y′CbCr and NV12/NV21 frames (what nearly
//!   every decoder delivers) go through [`super::yuv`]: exact area averaging of each plane,
//!   then the matrix. A frame at its own size, and other formats (RGB, palette, high bit
//!   depth, ...), go through swscale: area averaging when smaller, bilinear otherwise. Both use the BT.709 matrix when the stream
//!   says so or is at least 720 lines high and unspecified, BT.2020 or SMPTE 240M when the
//!   stream says so, BT.601 otherwise, and full or limited range as the frame says. Rows are
//!   read with the frame's stride, so padded rows are handled.

use std::collections::{BTreeMap, VecDeque};
use std::ops::ControlFlow;
use std::path::Path;
use std::sync::Once;

use ffmpeg::codec::threading;
use ffmpeg::format::Pixel;
use ffmpeg::software::scaling;
use ffmpeg::util::frame::video::Video as VideoFrame;
use ffmpeg::Discard;
use ffmpeg_next as ffmpeg;

use super::cuts::Signature;
use super::yuv::{self, Chroma, Matrix, Plane, YuvImage, YuvToRgb};
use super::{RgbFrame, VideoError};

/// What a file is, judged by its content.
#[derive(Debug, Clone, PartialEq)]
pub enum MediaKind {
    /// An image the `image` crate recognises by its magic bytes (`format` is its name).
    Still { format: String },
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
    pub width: u32,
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
    Ok(MediaKind::Video(Clip::open(path, 0)?.info))
}

fn seconds(r: ffmpeg::Rational) -> Option<f64> {
    if r.numerator() > 0 && r.denominator() > 0 {
        Some(f64::from(r.numerator()) / f64::from(r.denominator()))
    } else {
        None
    }
}

/// An opened clip: demuxer, chosen video stream and its multithreaded decoder.
pub(crate) struct Clip {
    input: ffmpeg::format::context::Input,
    stream_index: usize,
    decoder: ffmpeg::decoder::Video,
    /// Seconds per timestamp tick.
    time_base: f64,
    /// Stream start time in ticks (0 when unknown).
    start_ticks: i64,
    /// The decoder's current `skip_frame`.
    discard: Discard,
    pub info: VideoInfo,
}

/// One event of the decoding loop.
pub(crate) enum DecodeEvent<'a> {
    /// A decoded frame and its presentation time in seconds.
    Frame {
        frame: &'a VideoFrame,
        time: f64,
        index: u64,
    },
    /// A frame the decoder skipped (an unneeded non-reference frame), at its place in
    /// presentation order, with its time from its packet.
    Skipped { time: f64 },
    /// A frame reported [`DecodeEvent::Skipped`] that came out decoded after all (broken
    /// timestamps), with the time it was reported at: it is not to be counted twice. Its own
    /// [`DecodeEvent::Frame`] follows.
    Unskipped { time: f64 },
    /// A packet or frame the decoder rejected, a demuxer read error, a timestamp problem.
    Error {
        time: Option<f64>,
        message: String,
        counts: bool,
    },
}

impl Clip {
    /// Opens the file and its best video stream; `threads` decoder threads (0 = automatic).
    pub fn open(path: &Path, threads: usize) -> Result<Clip, VideoError> {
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
        let mut context = ffmpeg::codec::Context::from_parameters(parameters)
            .map_err(|e| VideoError::Decoder(e.to_string()))?;
        context.set_threading(threading::Config {
            kind: threading::Type::Frame,
            count: threads,
            ..Default::default()
        });
        let decoder = context
            .decoder()
            .video()
            .map_err(|e| VideoError::Decoder(e.to_string()))?;
        let info = VideoInfo {
            container: input.format().name().to_string(),
            codec: id.name().to_string(),
            width: decoder.width(),
            height: decoder.height(),
            duration,
            frames,
            frame_rate,
        };
        Ok(Clip {
            input,
            stream_index,
            decoder,
            time_base,
            start_ticks,
            discard: Discard::Default,
            info,
        })
    }

    /// Seeks to the keyframe at or before `time` seconds. Returns false when the demuxer
    /// cannot seek (decoding then starts from the beginning, which is still correct).
    pub fn seek(&mut self, time: f64) -> bool {
        let us = (time + self.start_ticks as f64 * self.time_base)
            * f64::from(ffmpeg::ffi::AV_TIME_BASE);
        let target = us.floor() as i64;
        let ok = self.input.seek(target, ..target).is_ok();
        self.decoder.flush();
        ok
    }

    fn time_of(&self, ticks: i64) -> f64 {
        (ticks - self.start_ticks) as f64 * self.time_base
    }

    /// Demuxes and decodes to the end (or until `on` breaks), giving every decoded frame in
    /// presentation order. `estimate_index` is true after a seek.
    ///
    /// With `needed`, packets are read [`LOOKAHEAD`] ahead of the decoder, so that each
    /// packet's predecessor in presentation order is known, and a packet for which
    /// `needed(predecessor time, time)` is false is sent with `skip_frame = NONREF`: the
    /// decoder drops it when no other frame refers to it. Its frame then comes out as a
    /// [`DecodeEvent::Skipped`] at its place in presentation order, and still counts for the
    /// frame index. Skipping stops for good at the first timestamp the bookkeeping cannot
    /// follow (a packet or frame without one, times going backwards) or the first counted
    /// error.
    pub fn run(
        &mut self,
        estimate_index: bool,
        needed: Option<&dyn Fn(Option<f64>, f64) -> bool>,
        on: &mut dyn FnMut(DecodeEvent) -> ControlFlow<()>,
    ) {
        let interval = self.info.frame_rate.map_or(1.0 / 25.0, |r| 1.0 / r);
        let mut state = FrameState {
            last_time: None,
            next_index: None,
            estimate_index,
            interval,
            frame_rate: self.info.frame_rate,
            warned_backwards: false,
            skipping: needed.is_some(),
            candidates: VecDeque::new(),
            declared: VecDeque::new(),
            last_pts: None,
            warned_order: false,
        };
        let mut ahead = Lookahead::default();
        let mut frame = VideoFrame::empty();
        let mut invalid_in_a_row = 0usize;
        loop {
            let mut packet = ffmpeg::Packet::empty();
            match packet.read(&mut self.input) {
                Ok(()) => {
                    invalid_in_a_row = 0;
                    if packet.stream() != self.stream_index {
                        continue;
                    }
                    if needed.is_none() {
                        if self
                            .decode(&packet, false, &mut frame, &mut state, on)
                            .is_break()
                        {
                            return;
                        }
                        continue;
                    }
                    ahead.push(packet);
                    if ahead.packets.len() > LOOKAHEAD
                        && self
                            .decode_next(&mut ahead, needed, &mut frame, &mut state, on)
                            .is_break()
                    {
                        return;
                    }
                }
                Err(ffmpeg::Error::Eof) => break,
                Err(ffmpeg::Error::InvalidData) => {
                    invalid_in_a_row += 1;
                    state.skipping = false;
                    let flow = on(DecodeEvent::Error {
                        time: state.last_time,
                        message: "invalid data in the container skipped".into(),
                        counts: true,
                    });
                    if flow.is_break() || invalid_in_a_row > 1000 {
                        return;
                    }
                }
                Err(e) => {
                    let flow = on(DecodeEvent::Error {
                        time: state.last_time,
                        message: format!("the stream ends early (truncated?): {e}"),
                        counts: true,
                    });
                    if flow.is_break() {
                        return;
                    }
                    break;
                }
            }
        }
        while !ahead.packets.is_empty() {
            if self
                .decode_next(&mut ahead, needed, &mut frame, &mut state, on)
                .is_break()
            {
                return;
            }
        }
        // End of stream: flush the frames the decoder still holds, then report the skipped
        // frames after the last decoded one.
        if self.decoder.send_eof().is_ok() && self.drain(&mut frame, &mut state, on).is_break() {
            return;
        }
        let _ = state.skipped_before(None, on);
    }

    /// Sends the oldest look-ahead packet, skippable or not.
    fn decode_next(
        &mut self,
        ahead: &mut Lookahead,
        needed: Option<&dyn Fn(Option<f64>, f64) -> bool>,
        frame: &mut VideoFrame,
        state: &mut FrameState,
        on: &mut dyn FnMut(DecodeEvent) -> ControlFlow<()>,
    ) -> ControlFlow<()> {
        let Some(packet) = ahead.packets.pop_front() else {
            return ControlFlow::Continue(());
        };
        let skippable = match (needed, packet.pts()) {
            (Some(needed), Some(pts)) if state.skipping => {
                let after = ahead.predecessor(pts).map(|t| self.time_of(t));
                !needed(after, self.time_of(pts))
            }
            _ => false,
        };
        self.decode(&packet, skippable, frame, state, on)
    }

    /// Sends one packet (with `skip_frame = NONREF` when `skippable`) and passes on the
    /// frames that come out.
    fn decode(
        &mut self,
        packet: &ffmpeg::Packet,
        skippable: bool,
        frame: &mut VideoFrame,
        state: &mut FrameState,
        on: &mut dyn FnMut(DecodeEvent) -> ControlFlow<()>,
    ) -> ControlFlow<()> {
        let packet_time = packet.pts().or(packet.dts()).map(|t| self.time_of(t));
        if state.skipping {
            match packet.pts() {
                // Its frame would come out after one with a later time: broken timestamps.
                Some(pts) if state.last_pts.is_some_and(|last| pts <= last) => {
                    state.skipping = false;
                }
                Some(pts) if skippable => state.candidates.push_back((pts, self.time_of(pts))),
                Some(_) => {}
                None => state.skipping = false,
            }
        }
        let discard = if skippable && state.skipping {
            Discard::NonReference
        } else {
            Discard::Default
        };
        if self.discard != discard {
            self.decoder.skip_frame(discard);
            self.discard = discard;
        }
        if let Err(e) = self.decoder.send_packet(packet) {
            state.skipping = false;
            on(DecodeEvent::Error {
                time: packet_time,
                message: format!("corrupt packet skipped: {e}"),
                counts: true,
            })?;
        }
        self.drain(frame, state, on)
    }

    fn drain(
        &mut self,
        frame: &mut VideoFrame,
        state: &mut FrameState,
        on: &mut dyn FnMut(DecodeEvent) -> ControlFlow<()>,
    ) -> ControlFlow<()> {
        loop {
            match self.decoder.receive_frame(frame) {
                Ok(()) => {}
                Err(ffmpeg::Error::Eof) => return ControlFlow::Continue(()),
                Err(ffmpeg::Error::Other { errno }) if errno == ffmpeg::util::error::EAGAIN => {
                    return ControlFlow::Continue(())
                }
                Err(e) => {
                    state.skipping = false;
                    return on(DecodeEvent::Error {
                        time: state.last_time,
                        message: format!("decoding error: {e}"),
                        counts: true,
                    });
                }
            }
            let stamped = frame.timestamp().or(frame.pts()).map(|t| self.time_of(t));
            match frame.pts() {
                Some(pts) => state.came_out(pts, self.time_of(pts), on)?,
                None => state.skipping = false,
            }
            let (time, note) = state.place(stamped);
            if let Some(message) = note {
                on(DecodeEvent::Error {
                    time: Some(time),
                    message,
                    counts: false,
                })?;
            }
            if frame.is_corrupt() || frame.has_decode_errors() {
                state.skipping = false;
                on(DecodeEvent::Error {
                    time: Some(time),
                    message: "frame decoded with errors, not analysed".into(),
                    counts: true,
                })?;
                continue;
            }
            let index = state.index_of(time);
            on(DecodeEvent::Frame { frame, time, index })?;
        }
    }
}

/// Packets read ahead of the decoder when frames may be skipped: more than the deepest
/// reordering of the common codecs (H.264 and HEVC allow 16 frames, encoders use 1-4).
pub const LOOKAHEAD: usize = 16;

/// Timestamps of recent packets kept to find predecessors.
const RECENT: usize = 4 * LOOKAHEAD;

/// The packets read ahead and the timestamps of recent ones.
#[derive(Default)]
struct Lookahead {
    packets: VecDeque<ffmpeg::Packet>,
    /// Timestamps (ticks) of the last [`RECENT`] packets that have one, in reading order,
    /// and counted by value.
    order: VecDeque<i64>,
    sorted: BTreeMap<i64, u32>,
}

impl Lookahead {
    fn push(&mut self, packet: ffmpeg::Packet) {
        if let Some(pts) = packet.pts() {
            self.order.push_back(pts);
            *self.sorted.entry(pts).or_default() += 1;
            if self.order.len() > RECENT {
                if let Some(old) = self.order.pop_front() {
                    if let Some(n) = self.sorted.get_mut(&old) {
                        *n -= 1;
                        if *n == 0 {
                            self.sorted.remove(&old);
                        }
                    }
                }
            }
        }
        self.packets.push_back(packet);
    }

    /// The latest known timestamp before `pts`: the frame's predecessor in presentation
    /// order when the reordering is shallower than the look-ahead, an earlier frame (a
    /// looser bound) otherwise.
    fn predecessor(&self, pts: i64) -> Option<i64> {
        self.sorted.range(..pts).next_back().map(|(&t, _)| t)
    }
}

/// A gap between two frame times longer than this many nominal intervals is reported.
const GAP_FACTOR: f64 = 2.5;

/// A packet sent skippable: its pts (ticks) and time (seconds).
type Candidate = (i64, f64);

struct FrameState {
    last_time: Option<f64>,
    next_index: Option<u64>,
    estimate_index: bool,
    interval: f64,
    frame_rate: Option<f64>,
    warned_backwards: bool,
    /// Whether packets may still be sent skippable.
    skipping: bool,
    /// The packets sent skippable whose frames have not come out yet.
    candidates: VecDeque<Candidate>,
    /// The pts of the last [`RECENT`] candidates reported skipped, and the times they were
    /// reported at.
    declared: VecDeque<(i64, f64)>,
    /// The highest pts of the frames out of the decoder so far.
    last_pts: Option<i64>,
    warned_order: bool,
}

impl FrameState {
    /// A decoded frame with this pts (its packet's, ticks) came out: its own candidate is
    /// resolved, and when it is the latest so far (frames come out in presentation order),
    /// the candidates before it are skipped frames. A frame earlier than one already out
    /// has a broken timestamp: it resolves its own candidate only, and skipping stops.
    fn came_out(
        &mut self,
        pts: i64,
        time: f64,
        on: &mut dyn FnMut(DecodeEvent) -> ControlFlow<()>,
    ) -> ControlFlow<()> {
        let latest = self.last_pts.is_none_or(|last| pts > last);
        if latest {
            self.last_pts = Some(pts);
        } else {
            self.skipping = false;
        }
        if let Some(i) = self.declared.iter().position(|&(c, _)| c == pts) {
            // Reported skipped, and decoded after all: the timestamps are out of order. The
            // number it took goes back, so that later frames are numbered as when decoded.
            let reported = self.declared.remove(i).map_or(time, |(_, t)| t);
            self.skipping = false;
            self.next_index = self.next_index.map(|n| n.saturating_sub(1));
            on(DecodeEvent::Unskipped { time: reported })?;
            if !self.warned_order {
                self.warned_order = true;
                on(DecodeEvent::Error {
                    time: Some(time),
                    message: "frame timestamps out of order: the frame numbers near here may be \
                              off by a few (decoding every frame numbers them as decoded)"
                        .into(),
                    counts: false,
                })?;
            }
        }
        // A candidate with this very pts was decoded after all (a reference frame).
        if let Some(i) = self.candidates.iter().position(|&(c, _)| c == pts) {
            self.candidates.remove(i);
        }
        if latest {
            self.skipped_before(Some(pts), on)
        } else {
            ControlFlow::Continue(())
        }
    }

    /// Reports the skipped frames before the latest decoded frame, with this pts (`None`:
    /// the end of the stream): the candidates with lower pts (all that are left at the end),
    /// in pts order.
    fn skipped_before(
        &mut self,
        pts: Option<i64>,
        on: &mut dyn FnMut(DecodeEvent) -> ControlFlow<()>,
    ) -> ControlFlow<()> {
        if self.candidates.is_empty() {
            return ControlFlow::Continue(());
        }
        let (mut skipped, kept): (Vec<Candidate>, Vec<Candidate>) = self
            .candidates
            .drain(..)
            .partition(|&(c, _)| pts.is_none_or(|p| c < p));
        self.candidates = kept.into();
        skipped.sort_by_key(|&(c, _)| c);
        for (c, t) in skipped {
            let (t, note) = self.place(Some(t));
            self.declared.push_back((c, t));
            if self.declared.len() > RECENT {
                self.declared.pop_front();
            }
            if let Some(message) = note {
                on(DecodeEvent::Error {
                    time: Some(t),
                    message,
                    counts: false,
                })?;
            }
            // A skipped frame keeps its number: later frames are numbered as when decoded.
            self.index_of(t);
            on(DecodeEvent::Skipped { time: t })?;
        }
        ControlFlow::Continue(())
    }

    /// The frame's time, repaired when missing or going backwards, and a note about it.
    fn place(&mut self, stamped: Option<f64>) -> (f64, Option<String>) {
        let (time, note) = match (stamped, self.last_time) {
            (Some(t), Some(last)) if t <= last => {
                let note = (!self.warned_backwards).then(|| {
                    format!("timestamps go backwards ({t:.3} s after {last:.3} s); frames kept in decoding order")
                });
                self.warned_backwards = true;
                // Frames are no longer matched to their packets by time: decode them all.
                self.skipping = false;
                (last + 1e-3, note)
            }
            (Some(t), Some(last)) if t - last > GAP_FACTOR * self.interval => (
                t,
                Some(format!(
                    "no frames between {last:.3} s and {t:.3} s (about {} frames missing at the nominal rate: dropped or corrupt data?)",
                    ((t - last) / self.interval).round() as u64 - 1
                )),
            ),
            (Some(t), _) => (t, None),
            (None, Some(last)) => (last + self.interval, None),
            (None, None) => (0.0, None),
        };
        self.last_time = Some(time);
        (time, note)
    }

    fn index_of(&mut self, time: f64) -> u64 {
        let index = match self.next_index {
            Some(i) => i,
            None if self.estimate_index => {
                let rate = self.frame_rate.unwrap_or(1.0 / self.interval);
                (time * rate).round().max(0.0) as u64
            }
            None => 0,
        };
        self.next_index = Some(index + 1);
        index
    }
}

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

/// A new reference to a decoded frame's picture (`av_frame_ref`: the buffers are shared and
/// reference-counted, not copied), so the frame can travel to a worker while the decoder
/// goes on with the next one.
pub(crate) fn share(frame: &VideoFrame) -> Result<VideoFrame, VideoError> {
    let mut shared = VideoFrame::empty();
    // SAFETY: both pointers are valid AVFrames owned by their wrappers; av_frame_ref only
    // adds references to `frame`'s buffers and copies its properties into the empty frame.
    let status = unsafe { ffmpeg::ffi::av_frame_ref(shared.as_mut_ptr(), frame.as_ptr()) };
    if status < 0 {
        return Err(VideoError::Ffmpeg(format!(
            "cannot reference a decoded frame: {}",
            ffmpeg::Error::from(status)
        )));
    }
    Ok(shared)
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
    pub fn new() -> Self {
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
    pub fn signature(&mut self, frame: &VideoFrame) -> Result<Option<Signature>, VideoError> {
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
    pub fn rgb(&mut self, frame: &VideoFrame, size: (u32, u32)) -> Result<RgbFrame, VideoError> {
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

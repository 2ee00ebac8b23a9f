//! Demuxing and decoding with FFmpeg (`ffmpeg-next`), in presentation order, with the
//! skipping of unneeded frames.
//!
//! - Times: a frame's time is its best-effort timestamp (or pts) times the stream's time
//!   base, minus the stream's start time, in seconds. Frames without a timestamp get the
//!   previous time plus one frame interval; a timestamp that goes backwards is moved just
//!   after the previous one (with a warning).
//! - Frame index: counted from the first frame of the stream, decoded or skipped (see
//!   `docs/video.md`, "Skipping frames"). After a seek (for `start`) the
//!   index of the first decoded frame is estimated as `round(time x average frame rate)` and
//!   counted on from there.
//! - Opening the file is [`super::probe`]'s job, converting decoded frames
//!   [`super::convert`]'s.

use std::collections::{BTreeMap, VecDeque};
use std::ops::ControlFlow;
use std::path::Path;

use ffmpeg::util::frame::video::Video as VideoFrame;
use ffmpeg::Discard;
use ffmpeg_next as ffmpeg;

use super::probe::{self, VideoInfo};
use super::VideoError;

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
    /// Opens the file, its best video stream and its decoder with `threads` decoder threads
    /// (0 = automatic): see [`probe::open`].
    pub(crate) fn open(path: &Path, threads: usize) -> Result<Clip, VideoError> {
        let opened = probe::open(path, threads)?;
        Ok(Clip {
            input: opened.input,
            stream_index: opened.stream_index,
            decoder: opened.decoder,
            time_base: opened.time_base,
            start_ticks: opened.start_ticks,
            discard: Discard::Default,
            info: opened.info,
        })
    }

    /// Seeks to the keyframe at or before `time` seconds. Returns false when the demuxer
    /// cannot seek (decoding then starts from the beginning, which is still correct).
    pub(crate) fn seek(&mut self, time: f64) -> bool {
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
    pub(crate) fn run(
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
pub(crate) const LOOKAHEAD: usize = 16;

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

//! The clip pipeline: decode thread -> bounded channel -> rayon workers -> re-ordering.
//!
//! - The **decoding thread** owns the demuxer and the decoder. For every decoded frame it
//!   computes the cut signature (cheap, straight from the luma plane) and asks the
//!   [`Sampler`] whether to analyse it. A sampled frame becomes a job holding a new
//!   reference to the decoded picture (shared buffers, no copy); unsampled frames are never
//!   converted, and unless [`VideoOptions::decode_every_frame`], the unsampled ones no other
//!   frame refers to are not even decoded ([`Sampler::may_sample`] tells them in advance).
//! - Jobs go through a **bounded channel** of [`queue_capacity`] slots, so decoding blocks
//!   when the analysers fall behind: at most `capacity + workers` sampled pictures are held
//!   at once, whatever the clip's length.
//! - **Rayon workers** (a pool of [`workers`] threads per clip) take jobs as they come
//!   (`par_bridge`), convert the picture to RGB at the analyser's working size with their
//!   own `Converter` ([`super::yuv`] for Y′CbCr frames, swscale for other formats; so
//!   conversion runs in parallel, off the decoding thread), and run the still analyser.
//! - The calling thread receives results, cuts, warnings and progress, puts analyses back in
//!   time order (a small re-ordering buffer keyed by sequence number), calls the progress
//!   callback, and finally builds the track.

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::path::Path;
use std::sync::mpsc;

use rayon::iter::{ParallelBridge, ParallelIterator};

use super::convert::Converter;
use super::cuts::CutDetector;
use super::decode::{share, Clip, DecodeEvent};
use super::sampler::{Sampler, Verdict};
use super::track::{self, Key};
use super::{source_name, ClipOutcome, FrameAnalyser, Progress, VideoError, VideoOptions};
use crate::protocol::{Cut, Lighting, Warning};
use ffmpeg_next::util::frame::video::Video as VideoFrame;

thread_local! {
    /// Each analysis worker's converter (its weights and buffers are reused frame after
    /// frame; swscale contexts cannot move between threads).
    static WORKER_CONVERTER: std::cell::RefCell<Converter> = std::cell::RefCell::new(Converter::new());
}

/// Analysis threads: one per available core.
pub(crate) fn workers() -> usize {
    std::thread::available_parallelism().map_or(2, |n| n.get())
}

/// Decoded frames between two progress reports of the decoding thread.
const PROGRESS_FRAMES: u64 = 8;

/// Slots of the frame queue between the decoder and the analysers.
pub(crate) fn queue_capacity() -> usize {
    2 * workers()
}

struct Job {
    seq: u64,
    time: f64,
    frame: u64,
    segment: u32,
    /// The decoded picture (a shared reference, see [`share`]); the worker converts it.
    picture: VideoFrame,
}

/// A frame's key and remarks, or its time and why it failed.
type Analysed = Result<(Key, Vec<String>), (f64, String)>;

enum Event {
    Decoded {
        frames: u64,
        skipped: u64,
    },
    Analysed {
        seq: u64,
        /// Boxed: an analysis (with its light on the subject) is far larger than the other
        /// events.
        key: Box<Analysed>,
    },
    Cut(Cut),
    Warning(Warning),
}

/// One distinct remark of the still analyser over the frames of a clip.
struct Remark {
    message: String,
    first: f64,
    count: usize,
}

fn note_remark(remarks: &mut Vec<Remark>, message: String, time: f64) {
    match remarks.iter_mut().find(|r| r.message == message) {
        Some(r) => {
            r.count += 1;
            r.first = r.first.min(time);
        }
        None => remarks.push(Remark {
            message,
            first: time,
            count: 1,
        }),
    }
}

/// What the decoding thread found.
#[derive(Debug, Default)]
struct Summary {
    /// Frames decoded in the whole run (including those before `start`).
    frames_seen: u64,
    /// Frames inside the range: decoded, or skipped by the decoder (see `frames_skipped`).
    frames_in_range: u64,
    /// Frames inside the range the decoder skipped (unsampled non-reference frames).
    frames_skipped: u64,
    first_seen: Option<f64>,
    last_seen: Option<f64>,
    /// Last in-range frame time and the interval before it.
    last_in_range: Option<f64>,
    last_interval: Option<f64>,
    decode_errors: usize,
    /// Time of the first frame at or after `end`, when decoding stopped there.
    stopped_at: Option<f64>,
}

impl Summary {
    /// Judges the next frame (decoded or skipped) and counts it.
    fn judge(&mut self, sampler: &mut Sampler, time: f64) -> Verdict {
        self.frames_seen += 1;
        self.first_seen.get_or_insert(time);
        self.last_seen = Some(time);
        let verdict = sampler.judge(time);
        match verdict {
            Verdict::Before => {}
            Verdict::After => self.stopped_at = Some(time),
            Verdict::Skip | Verdict::Sample => {
                self.frames_in_range += 1;
                if let Some(last) = self.last_in_range {
                    self.last_interval = Some(time - last);
                }
                self.last_in_range = Some(time);
            }
        }
        verdict
    }

    fn progress(&self) -> Event {
        Event::Decoded {
            frames: self.frames_in_range - self.frames_skipped,
            skipped: self.frames_skipped,
        }
    }
}

/// Progress every [`PROGRESS_FRAMES`] frames, not every frame: each event wakes the calling
/// thread, which would take a core from the decoder 25-60 times a second for a counter. The
/// last count is reported after decoding.
fn progress_tick(summary: &Summary, events: &mpsc::Sender<Event>) {
    if summary.frames_in_range.is_multiple_of(PROGRESS_FRAMES) {
        let _ = events.send(summary.progress());
    }
}

/// Analyses a clip with the given still analyser.
///
/// Errors: bad options, files that are not video, missing streams or decoders, clips with no
/// decodable frame, ranges with no frame, or clips where no frame could be analysed. Corrupt
/// packets in the middle are counted (`decode_errors`) and reported as warnings with their
/// times; the track of the frames that did decode is still returned.
pub fn analyse_clip_with(
    path: &Path,
    opts: &VideoOptions,
    analyser: &dyn FrameAnalyser,
    progress: &mut dyn FnMut(Progress),
) -> Result<ClipOutcome, VideoError> {
    opts.validate()?;
    let mut clip = Clip::open(path, opts.decoder_threads)?;
    let info = clip.info.clone();
    let source = source_name(path);
    let pool = analysis_pool()?;
    let (job_tx, job_rx) = mpsc::sync_channel::<Job>(queue_capacity());
    let (ev_tx, ev_rx) = mpsc::channel::<Event>();

    let mut gathered = Gathered::default();
    let mut done = Progress {
        total_frames: frames_in_range(opts, &info),
        ..Progress::default()
    };

    let summary = std::thread::scope(|scope| -> Result<Summary, VideoError> {
        let decode_events = ev_tx.clone();
        let decode_source = source.clone();
        let decoder = scope.spawn(move || {
            decode_thread(path, &mut clip, opts, &decode_source, job_tx, decode_events)
        });

        let worker_events = ev_tx.clone();
        let worker_source = source.clone();
        scope.spawn(move || analyse_jobs(&pool, job_rx, worker_events, analyser, &worker_source));
        drop(ev_tx);

        for event in ev_rx {
            gathered.receive(event, &mut done, &source);
            progress(done);
        }
        let summary = decoder
            .join()
            .map_err(|_| VideoError::Internal("the decoding thread panicked".into()))??;
        done.frames_decoded = summary.frames_in_range - summary.frames_skipped;
        done.frames_skipped = summary.frames_skipped;
        progress(done);
        Ok(summary)
    })?;

    let Gathered {
        keys,
        cuts,
        mut warnings,
        first_failure,
        remarks,
    } = gathered;
    if summary.frames_in_range == 0 {
        return Err(nothing_in_range(&summary));
    }
    if keys.is_empty() {
        return Err(VideoError::NothingAnalysed(
            first_failure.unwrap_or_else(|| "no frame was sampled".into()),
        ));
    }
    let range_end = analysed_span_end(&summary, opts, &info);
    if let Some(warning) = early_end(&info, &summary, opts, &source) {
        warnings.push(warning);
    }
    let frames_analysed = keys.len() as u64;
    push_remarks(&mut warnings, remarks, frames_analysed, &source);

    let keys: Vec<Key> = keys.into_values().collect();
    let analyses = track::build(keys, opts, range_end);
    let mut lighting = Lighting::new(analyses);
    lighting.cuts = cuts;
    lighting.warnings = warnings;
    Ok(ClipOutcome {
        lighting,
        decode_errors: summary.decode_errors,
        frames_decoded: summary.frames_in_range - summary.frames_skipped,
        frames_skipped: summary.frames_skipped,
        frames_analysed,
        info,
    })
}

/// Frames in the requested range, when the container's numbers tell.
fn frames_in_range(opts: &VideoOptions, info: &super::VideoInfo) -> Option<u64> {
    match (opts.start, opts.end, info.duration, info.frame_rate) {
        (None, None, _, _) => info.frames,
        (start, end, Some(duration), Some(rate)) => {
            let span = end.unwrap_or(duration).min(duration) - start.unwrap_or(0.0);
            Some((span * rate).ceil().max(0.0) as u64)
        }
        _ => None,
    }
}

/// The clip's analysis threads: a pool of its own, since the calling thread blocks on the
/// event channel, which would starve the global pool when it is one of its workers.
fn analysis_pool() -> Result<rayon::ThreadPool, VideoError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(workers())
        .thread_name(|i| format!("elum-video-{i}"))
        .build()
        .map_err(|e| VideoError::Internal(format!("cannot start analysis threads: {e}")))
}

/// The workers: each job as it comes, on `pool`, its result sent as an event.
fn analyse_jobs(
    pool: &rayon::ThreadPool,
    jobs: mpsc::Receiver<Job>,
    events: mpsc::Sender<Event>,
    analyser: &dyn FrameAnalyser,
    source: &str,
) {
    pool.install(|| {
        jobs.into_iter()
            .par_bridge()
            .for_each_with(events, |events, job| {
                let seq = job.seq;
                let key = analyse_job(job, analyser, source);
                // The receiver lives until every sender is gone.
                let _ = events.send(Event::Analysed {
                    seq,
                    key: Box::new(key),
                });
            });
    });
}

/// One sampled frame: converted at the analyser's working size with this worker's
/// converter (the picture is released as soon as it is converted), then analysed.
fn analyse_job(job: Job, analyser: &dyn FrameAnalyser, source: &str) -> Analysed {
    let original = (job.picture.width(), job.picture.height());
    let size = analyser.frame_size(original.0, original.1);
    WORKER_CONVERTER
        .with(|c| c.borrow_mut().rgb(&job.picture, size))
        .map_err(|e| e.to_string())
        .and_then(|image| {
            drop(job.picture);
            analyser.analyse_scaled(&image, source, original)
        })
        .map(|mut report| {
            (report.analysis.width, report.analysis.height) = original;
            let key = Key {
                time: job.time,
                frame: job.frame,
                segment: job.segment,
                analysis: report.analysis,
            };
            (key, report.remarks)
        })
        .map_err(|e| (job.time, e))
}

/// What the calling thread gathers from the events: the analyses by sequence number (so in
/// time order), the cuts, the warnings and the still analyser's remarks.
#[derive(Default)]
struct Gathered {
    keys: BTreeMap<u64, Key>,
    cuts: Vec<Cut>,
    warnings: Vec<Warning>,
    first_failure: Option<String>,
    remarks: Vec<Remark>,
}

impl Gathered {
    /// One event, counted into `done`.
    fn receive(&mut self, event: Event, done: &mut Progress, source: &str) {
        match event {
            Event::Decoded { frames, skipped } => {
                done.frames_decoded = frames;
                done.frames_skipped = skipped;
            }
            Event::Analysed { seq, key } => {
                done.frames_analysed += 1;
                match *key {
                    Ok((key, frame_remarks)) => {
                        for remark in frame_remarks {
                            note_remark(&mut self.remarks, remark, key.time);
                        }
                        self.keys.insert(seq, key);
                    }
                    Err((time, message)) => {
                        self.first_failure.get_or_insert_with(|| message.clone());
                        self.warnings.push(Warning {
                            source: source.to_string(),
                            time: Some(time),
                            message: format!("frame not analysed: {message}"),
                        });
                    }
                }
            }
            Event::Cut(cut) => self.cuts.push(cut),
            Event::Warning(w) => self.warnings.push(w),
        }
    }
}

/// Why a run that decoded no frame inside the range has no track.
fn nothing_in_range(summary: &Summary) -> VideoError {
    match (summary.frames_seen, summary.first_seen, summary.last_seen) {
        (n, Some(first), Some(last)) if n > 0 => VideoError::NothingInRange { first, last },
        _ if summary.decode_errors > 0 => VideoError::Corrupt {
            errors: summary.decode_errors,
        },
        _ => VideoError::Empty,
    }
}

/// Where the analysed span ends: where the next frame would start, or at `end`.
fn analysed_span_end(summary: &Summary, opts: &VideoOptions, info: &super::VideoInfo) -> f64 {
    match (
        summary.stopped_at,
        summary.last_in_range,
        summary.last_interval,
    ) {
        (Some(stop), _, _) => opts.end.map_or(stop, |e| e.min(stop)),
        (None, Some(last), Some(dt)) => last + dt,
        (None, Some(last), None) => last + info.frame_rate.map_or(0.0, |r| 1.0 / r),
        (None, None, _) => 0.0,
    }
}

/// The still analyser's remarks as warnings, in the order they first came up, each with its
/// count.
fn push_remarks(
    warnings: &mut Vec<Warning>,
    mut remarks: Vec<Remark>,
    frames_analysed: u64,
    source: &str,
) {
    remarks.sort_by(|a, b| a.first.total_cmp(&b.first));
    for r in remarks {
        warnings.push(Warning {
            source: source.to_string(),
            time: Some(r.first),
            message: format!(
                "{} ({} of {frames_analysed} analysed frames, the first at {:.3} s)",
                r.message, r.count, r.first
            ),
        });
    }
}

/// A warning when the stream stops well before the container's duration or frame count.
fn early_end(
    info: &super::VideoInfo,
    summary: &Summary,
    opts: &VideoOptions,
    source: &str,
) -> Option<Warning> {
    let last = summary.last_in_range?;
    if summary.stopped_at.is_some() {
        return None;
    }
    let interval = info.frame_rate.map_or(0.04, |r| 1.0 / r);
    if opts.end.is_some_and(|e| e <= last + 2.0 * interval) {
        return None;
    }
    let message = match (info.duration, info.frames) {
        (Some(duration), _) if last + 2.0 * interval + 0.5 < duration => format!(
            "the stream ends at {last:.3} s but the container says it lasts {duration:.3} s (truncated or damaged?)"
        ),
        (_, Some(frames)) if opts.start.is_none() && summary.frames_seen + 1 < frames => format!(
            "decoded {} of the {frames} frames the container announces (truncated or damaged?)",
            summary.frames_seen
        ),
        _ => return None,
    };
    Some(Warning {
        source: source.to_string(),
        time: Some(last),
        message,
    })
}

/// The decoding thread: decodes the clip (seeking for `start`), judges every frame with the
/// sampler, detects cuts, and sends the sampled frames to the workers as jobs and everything
/// else as events. Returns what it found.
fn decode_thread(
    path: &Path,
    clip: &mut Clip,
    opts: &VideoOptions,
    source: &str,
    jobs: mpsc::SyncSender<Job>,
    events: mpsc::Sender<Event>,
) -> Result<Summary, VideoError> {
    let sampler = RefCell::new(Sampler::new(opts.step_ms, opts.start, opts.end));
    // Frames the sampler can refuse before decoding: those between samples and those
    // before the start.
    let may_skip =
        !opts.decode_every_frame && (opts.step_ms.is_some() || opts.start.is_some_and(|s| s > 0.0));
    let needed = |after: Option<f64>, time: f64| sampler.borrow().may_sample(after, time);
    let needed = may_skip.then_some(&needed as &dyn Fn(Option<f64>, f64) -> bool);
    let mut decoding = Decoding {
        sampler: &sampler,
        detector: CutDetector::new(opts.cut_threshold),
        converter: Converter::new(),
        summary: Summary::default(),
        segment: 0,
        seq: 0,
        fatal: None,
        source,
        jobs,
        events,
    };
    let start = opts.start.filter(|&s| s > 0.0);
    for (attempt, target) in seek_targets(start).into_iter().enumerate() {
        let seeked = match target {
            Some(t) => clip.seek(t),
            // From the beginning: reopened, as a seek back to the start can itself land late.
            None if attempt > 0 => {
                *clip = Clip::open(path, opts.decoder_threads)?;
                false
            }
            None => false,
        };
        let overshot = decode_attempt(clip, seeked, target.is_some(), start, needed, &mut decoding);
        if !overshot {
            break;
        }
    }
    decoding.finish()
}

/// Seek targets for `start`, tried in turn. A demuxer without an index (MPEG-TS) can land
/// after the target, or on a picture the decoder cannot start from, so that the first frame
/// comes after `start`: then seek further back (2 s, 10 s), and at last decode from the
/// beginning (`None`). Without a start: from the beginning only.
fn seek_targets(start: Option<f64>) -> Vec<Option<f64>> {
    match start {
        Some(s) => [0.0, 2.0, 10.0]
            .iter()
            .map(|back| s - back)
            .filter(|&t| t > 0.0)
            .map(Some)
            .chain([None])
            .collect(),
        None => vec![None],
    }
}

/// Decodes the clip from where it stands (`seeked`: after a seek). With `verify`, the first
/// frame is checked first: when it comes after `start` the attempt stops and `true` is
/// returned, with nothing passed on (its warnings are held until the first frame is known
/// good, and then passed on).
fn decode_attempt(
    clip: &mut Clip,
    seeked: bool,
    mut verify: bool,
    start: Option<f64>,
    needed: Option<&dyn Fn(Option<f64>, f64) -> bool>,
    decoding: &mut Decoding<'_>,
) -> bool {
    let mut held: Vec<(Option<f64>, String)> = Vec::new();
    let mut overshot = false;
    let mut on_event = |event: DecodeEvent| -> ControlFlow<()> {
        match event {
            // Held until the attempt is known to be the one kept.
            DecodeEvent::Error { time, message, .. } if verify => {
                held.push((time, message));
                ControlFlow::Continue(())
            }
            DecodeEvent::Frame { time, .. } | DecodeEvent::Skipped { time }
                if verify && time > start.unwrap_or(0.0) + super::sampler::TIME_EPSILON =>
            {
                overshot = true;
                ControlFlow::Break(())
            }
            event => {
                if verify {
                    verify = false;
                    for (time, message) in held.drain(..) {
                        decoding.on_error(time, message, true);
                    }
                }
                decoding.on_event(event)
            }
        }
    };
    clip.run(seeked, needed, &mut on_event);
    overshot
}

/// The decoding thread's state: the sampler's and the cut detector's, the counts, and where
/// jobs and events go.
struct Decoding<'a> {
    /// Shared with the decoder's `needed` test, which asks it about frames ahead.
    sampler: &'a RefCell<Sampler>,
    detector: CutDetector,
    /// For the cut signatures of frames without a luma plane.
    converter: Converter,
    summary: Summary,
    segment: u32,
    /// Sequence number of the next job.
    seq: u64,
    /// The error that stopped decoding.
    fatal: Option<VideoError>,
    source: &'a str,
    jobs: mpsc::SyncSender<Job>,
    events: mpsc::Sender<Event>,
}

impl Decoding<'_> {
    fn on_event(&mut self, event: DecodeEvent) -> ControlFlow<()> {
        match event {
            DecodeEvent::Error {
                time,
                message,
                counts,
            } => {
                self.on_error(time, message, counts);
                ControlFlow::Continue(())
            }
            DecodeEvent::Skipped { time } => self.on_skipped(time),
            DecodeEvent::Unskipped { time } => {
                self.on_unskipped(time);
                ControlFlow::Continue(())
            }
            DecodeEvent::Frame { frame, time, index } => self.on_frame(frame, time, index),
        }
    }

    fn warn(&self, time: Option<f64>, message: String) {
        let _ = self.events.send(Event::Warning(Warning {
            source: self.source.to_string(),
            time,
            message,
        }));
    }

    /// A decoding problem: a warning, and when it `counts`, a decode error and a gap in the
    /// picture sequence, which the cut detector does not compare across.
    fn on_error(&mut self, time: Option<f64>, message: String, counts: bool) {
        if counts {
            self.summary.decode_errors += 1;
            self.detector.reset();
        }
        self.warn(time, message);
    }

    /// A frame the decoder skipped: counted (in the range) as skipped.
    fn on_skipped(&mut self, time: f64) -> ControlFlow<()> {
        let verdict = self.summary.judge(&mut self.sampler.borrow_mut(), time);
        match verdict {
            Verdict::After => return ControlFlow::Break(()),
            Verdict::Before => return ControlFlow::Continue(()),
            Verdict::Skip => {}
            Verdict::Sample => {
                // may_sample guarantees this cannot happen, short of a damaged stream whose
                // frames the sampler did not all see.
                self.warn(
                    Some(time),
                    "a sampled frame was skipped by the decoder (use --decode-every-frame)".into(),
                );
            }
        }
        self.summary.frames_skipped += 1;
        progress_tick(&self.summary, &self.events);
        ControlFlow::Continue(())
    }

    /// A frame counted as skipped that came out decoded after all: uncounted from the whole
    /// run, and from the range when it was in it.
    fn on_unskipped(&mut self, time: f64) {
        let summary = &mut self.summary;
        summary.frames_seen = summary.frames_seen.saturating_sub(1);
        if time >= self.sampler.borrow().start() - super::sampler::TIME_EPSILON {
            summary.frames_in_range = summary.frames_in_range.saturating_sub(1);
            summary.frames_skipped = summary.frames_skipped.saturating_sub(1);
        }
    }

    /// A decoded frame: judged, passed to the cut detector, and sent to the workers when it
    /// is sampled or starts a segment.
    fn on_frame(&mut self, frame: &VideoFrame, time: f64, index: u64) -> ControlFlow<()> {
        let mut verdict = self.summary.judge(&mut self.sampler.borrow_mut(), time);
        match verdict {
            Verdict::Before => return ControlFlow::Continue(()),
            Verdict::After => return ControlFlow::Break(()),
            Verdict::Skip | Verdict::Sample => {}
        }
        match self.starts_segment(frame, time, index) {
            // Every segment begins with an analysis of its first frame.
            Ok(true) => verdict = Verdict::Sample,
            Ok(false) => {}
            Err(e) => {
                self.fatal = Some(e);
                return ControlFlow::Break(());
            }
        }
        if verdict == Verdict::Sample {
            self.send_job(frame, time, index)?;
        }
        progress_tick(&self.summary, &self.events);
        ControlFlow::Continue(())
    }

    /// Gives the frame's signature to the cut detector; at a cut, reports it and starts the
    /// next segment (`true`).
    fn starts_segment(
        &mut self,
        frame: &VideoFrame,
        time: f64,
        index: u64,
    ) -> Result<bool, VideoError> {
        let Some(signature) = self.converter.signature(frame)? else {
            self.detector.reset();
            return Ok(false);
        };
        if self.detector.push(signature).is_none() {
            return Ok(false);
        }
        self.segment += 1;
        let _ = self.events.send(Event::Cut(Cut {
            source: self.source.to_string(),
            time,
            frame: index,
        }));
        Ok(true)
    }

    /// Sends a sampled frame (a new reference to its picture) to the workers; breaks when
    /// they are gone or the picture cannot be referenced.
    fn send_job(&mut self, frame: &VideoFrame, time: f64, index: u64) -> ControlFlow<()> {
        let picture = match share(frame) {
            Ok(picture) => picture,
            Err(e) => {
                self.fatal = Some(e);
                return ControlFlow::Break(());
            }
        };
        let job = Job {
            seq: self.seq,
            time,
            frame: index,
            segment: self.segment,
            picture,
        };
        self.seq += 1;
        if self.jobs.send(job).is_err() {
            return ControlFlow::Break(());
        }
        ControlFlow::Continue(())
    }

    /// The summary, or the error that stopped decoding. The job channel closes here.
    fn finish(self) -> Result<Summary, VideoError> {
        match self.fatal {
            Some(e) => Err(e),
            None => Ok(self.summary),
        }
    }
}

//! A clip's frames in presentation order, pulled one output time at a time
//! ([`ClipFrames::at`]): the frame shown at time t is the last frame whose presentation
//! time is at or before t (the first frame before it). The movie renderer's `--beside`
//! uses it to put the reference next to the render, frame-synchronised.
//!
//! Decoding runs on its own thread (the FFmpeg contexts stay there: swscale is not `Send`)
//! and hands owned RGB images through a bounded channel, so memory stays at a few frames
//! whatever the clip's length.

use std::path::Path;
use std::sync::mpsc::{sync_channel, Receiver};
use std::thread::JoinHandle;

use super::convert::Converter;
use super::decode::{Clip, DecodeEvent};
use super::{RgbFrame, VideoError, VideoInfo};

/// Frames decoded ahead of the consumer.
const AHEAD: usize = 4;

enum Message {
    Opened(VideoInfo),
    Frame(f64, RgbFrame),
    Failed(VideoError),
    /// The end of the stream, with the number of decoding errors met.
    End {
        errors: usize,
    },
}

/// A clip being decoded, frames taken by time.
pub struct ClipFrames {
    info: VideoInfo,
    rx: Receiver<Message>,
    current: Option<(f64, RgbFrame)>,
    pending: Option<(f64, RgbFrame)>,
    ended: bool,
    errors: usize,
    decoded: u64,
    worker: Option<JoinHandle<()>>,
}

impl ClipFrames {
    /// Opens `path` and starts decoding it. Errors: what [`super::probe`] says of a file
    /// that is not a clip FFmpeg can read.
    pub fn open(path: &Path) -> Result<ClipFrames, VideoError> {
        super::probe::init();
        let (tx, rx) = sync_channel(AHEAD);
        let path = path.to_path_buf();
        let worker = std::thread::spawn(move || {
            let mut clip = match Clip::open(&path, 0) {
                Ok(c) => c,
                Err(e) => {
                    let _ = tx.send(Message::Failed(e));
                    return;
                }
            };
            if tx.send(Message::Opened(clip.info.clone())).is_err() {
                return;
            }
            let mut converter = Converter::new();
            let mut errors = 0usize;
            clip.run(false, None, &mut |event| match event {
                DecodeEvent::Frame { frame, time, .. } => {
                    let size = (frame.width(), frame.height());
                    match converter.rgb(frame, size) {
                        Ok(rgb) => {
                            if tx.send(Message::Frame(time, rgb)).is_err() {
                                return std::ops::ControlFlow::Break(());
                            }
                        }
                        Err(_) => errors += 1,
                    }
                    std::ops::ControlFlow::Continue(())
                }
                DecodeEvent::Error { counts: true, .. } => {
                    errors += 1;
                    std::ops::ControlFlow::Continue(())
                }
                _ => std::ops::ControlFlow::Continue(()),
            });
            let _ = tx.send(Message::End { errors });
        });
        let info = match rx.recv() {
            Ok(Message::Opened(info)) => info,
            Ok(Message::Failed(e)) => return Err(e),
            _ => return Err(VideoError::Internal("the decoding thread stopped".into())),
        };
        Ok(ClipFrames {
            info,
            rx,
            current: None,
            pending: None,
            ended: false,
            errors: 0,
            decoded: 0,
            worker: Some(worker),
        })
    }

    /// What the container says about the clip.
    pub fn info(&self) -> &VideoInfo {
        &self.info
    }

    fn next(&mut self) -> Option<(f64, RgbFrame)> {
        if let Some(p) = self.pending.take() {
            return Some(p);
        }
        if self.ended {
            return None;
        }
        match self.rx.recv() {
            Ok(Message::Frame(t, img)) => {
                self.decoded += 1;
                Some((t, img))
            }
            Ok(Message::End { errors }) => {
                self.errors = errors;
                self.ended = true;
                None
            }
            _ => {
                self.ended = true;
                None
            }
        }
    }

    /// The frame shown at time `t` seconds (from the stream's start): the last frame at or
    /// before `t`, the first frame for a `t` before it, the last frame after the end.
    /// Times must not go backwards between calls. Errors: a clip none of whose frames
    /// decodes ([`VideoError::Corrupt`], [`VideoError::Empty`]).
    pub fn at(&mut self, t: f64) -> Result<&RgbFrame, VideoError> {
        if self.current.is_none() {
            self.current = self.next();
        }
        while let Some(next) = self.next() {
            if next.0 <= t + 1e-9 {
                self.current = Some(next);
            } else {
                self.pending = Some(next);
                break;
            }
        }
        match &self.current {
            Some((_, img)) => Ok(img),
            None if self.errors > 0 => Err(VideoError::Corrupt {
                errors: self.errors,
            }),
            None => Err(VideoError::Empty),
        }
    }

    /// Frames decoded so far.
    pub fn decoded(&self) -> u64 {
        self.decoded
    }
}

impl Drop for ClipFrames {
    fn drop(&mut self) {
        // Unblock the decoding thread (its next send fails), then wait for it.
        let (_, rx) = sync_channel(0);
        drop(std::mem::replace(&mut self.rx, rx));
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
    }
}

//! Movies of a light track: one rendered frame per output frame, the
//! rig sampled by [`RigTrack::at`] (linear within a shot, switched at cuts), encoded by
//! [`crate::video::MovieWriter`] (H.264, else MPEG-4 Part 2; yuv420p), optionally beside
//! the reference clip, frame-synchronised (`docs/render.md`, "Movies").
//!
//! Output frame i is at time `i / fps` seconds. The number of frames: the reference clip's
//! (its frame count, else its duration × fps), else enough to reach the track's last key
//! (`floor(last × fps) + 1`).

use std::path::Path;

use crate::render::{self, RenderOptions, RenderScene, ToneMapping};
use crate::rig::RigTrack;
use crate::video::{ClipFrames, MovieWriter, VideoCodec, VideoError};

/// How a movie is made.
#[derive(Debug, Clone, PartialEq)]
pub struct MovieOptions {
    /// Size and sampling of each frame (the movie's size; doubled in width with `beside`).
    pub render: RenderOptions,
    /// Exposure in EV (as for PNG stills).
    pub exposure_ev: f32,
    /// Frames per second; `None`: the reference clip's rate, else the track's key rate.
    pub fps: Option<f64>,
    /// Put the reference clip (left) next to the render (right).
    pub beside: bool,
}

/// The preview settings for movies: 1 sample per pixel (the centre), hard shadows.
impl Default for MovieOptions {
    fn default() -> Self {
        MovieOptions {
            render: RenderOptions {
                samples: 1,
                ..RenderOptions::default()
            },
            exposure_ev: 0.0,
            fps: None,
            beside: false,
        }
    }
}

/// What was written.
#[derive(Debug, Clone, PartialEq)]
pub struct MovieReport {
    /// Frames written.
    pub frames: u64,
    /// Frame rate of the movie, frames per second.
    pub fps: f64,
    /// Picture width, pixels (twice the render's with `beside`).
    pub width: u32,
    /// Picture height, pixels.
    pub height: u32,
    /// The codec the writer chose: H.264, else MPEG-4 Part 2.
    pub codec: VideoCodec,
}

/// What can go wrong; each names the input it concerns (the caller adds the file).
#[derive(Debug, thiserror::Error)]
pub enum MovieError {
    /// The reference clip (for its rate, length or `beside`).
    #[error("{0}")]
    Reference(VideoError),
    /// The output file.
    #[error("{0}")]
    Output(VideoError),
    /// A frame could not be rendered.
    #[error("{0}")]
    Render(#[from] render::RenderError),
    /// The track has no key to sample a rig from.
    #[error("the track holds no key")]
    EmptyTrack,
    /// A movie option that cannot be used (`beside` without a reference clip, a frame rate
    /// that is not one).
    #[error("{name}: {message}")]
    Option {
        /// The option, as its CLI flag without the dashes (`beside`, `fps`).
        name: &'static str,
        /// What is wrong with it.
        message: String,
    },
}

/// The frame rate a track's keys imply: 1 / the median spacing of successive keys (an
/// analysis of every frame keys every frame), `None` with fewer than two keys.
pub fn track_rate(track: &RigTrack) -> Option<f64> {
    let mut gaps: Vec<f64> = track
        .keys
        .windows(2)
        .map(|w| w[1].0 - w[0].0)
        .filter(|g| *g > 1e-6)
        .collect();
    if gaps.is_empty() {
        return None;
    }
    gaps.sort_by(f64::total_cmp);
    let median = gaps[gaps.len() / 2];
    // 1/0.04 = 24.999...: a rate within 0.1 % of a whole number is that number.
    let rate = 1.0 / median;
    Some(if (rate - rate.round()).abs() < 1e-3 * rate {
        rate.round()
    } else {
        rate
    })
}

/// The largest `w' × h'` with the aspect of `(sw, sh)` inside `(w, h)`.
fn fit(sw: u32, sh: u32, w: u32, h: u32) -> (u32, u32) {
    let s = (f64::from(w) / f64::from(sw)).min(f64::from(h) / f64::from(sh));
    let fw = ((f64::from(sw) * s).round() as u32).clamp(1, w);
    let fh = ((f64::from(sh) * s).round() as u32).clamp(1, h);
    (fw, fh)
}

/// `image` scaled to fit a `w × h` tile, aspect kept (Triangle filter), centred on black.
pub fn letterbox(image: &image::RgbImage, w: u32, h: u32) -> image::RgbImage {
    let mut tile = image::RgbImage::new(w, h);
    if image.width() == 0 || image.height() == 0 {
        return tile;
    }
    let (fw, fh) = fit(image.width(), image.height(), w, h);
    let scaled = if (fw, fh) == image.dimensions() {
        image.clone()
    } else {
        image::imageops::resize(image, fw, fh, image::imageops::FilterType::Triangle)
    };
    image::imageops::replace(
        &mut tile,
        &scaled,
        i64::from((w - fw) / 2),
        i64::from((h - fh) / 2),
    );
    tile
}

/// Render `track` on `scene` to the movie `output`. `reference` is the clip the track was
/// read from (its rate and length; shown with `beside`). `progress(done, total)` is called
/// after every frame.
pub fn render_movie(
    scene: &RenderScene,
    track: &RigTrack,
    reference: Option<&Path>,
    output: &Path,
    options: &MovieOptions,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<MovieReport, MovieError> {
    options.render.check()?;
    if track.keys.is_empty() {
        return Err(MovieError::EmptyTrack);
    }
    if options.beside && reference.is_none() {
        return Err(MovieError::Option {
            name: "beside",
            message: "there is no reference clip to show (render --from a clip, or a rig \
                      whose source is one)"
                .into(),
        });
    }
    let clip = match reference {
        Some(p) => Some(ClipFrames::open(p).map_err(MovieError::Reference)?),
        None => None,
    };
    let info = clip.as_ref().map(|c| c.info().clone());
    let fps = options
        .fps
        .or_else(|| info.as_ref().and_then(|i| i.frame_rate))
        .or_else(|| track_rate(track))
        .unwrap_or(25.0);
    if !(fps.is_finite() && fps > 0.0) {
        return Err(MovieError::Option {
            name: "fps",
            message: format!("{fps} is not a frame rate"),
        });
    }
    let last_key = track.keys.last().map_or(0.0, |(t, _)| *t);
    let frames = match &info {
        Some(i) => match (options.fps, i.frames, i.duration) {
            (None, Some(n), _) if n > 0 => n,
            (_, _, Some(d)) if d > 0.0 => ((d * fps).round() as u64).max(1),
            (_, Some(n), _) if n > 0 => {
                let rate = i.frame_rate.unwrap_or(fps);
                ((n as f64 / rate * fps).round() as u64).max(1)
            }
            _ => (last_key * fps + 1e-6).floor() as u64 + 1,
        },
        None => (last_key * fps + 1e-6).floor() as u64 + 1,
    };
    let (w, h) = (options.render.width, options.render.height);
    let width = if options.beside { w * 2 } else { w };
    let camera = render::choose_camera(scene, &options.render)?;
    let tone = ToneMapping {
        exposure_ev: options.exposure_ev,
        ..ToneMapping::default()
    };
    // The camera stands still: with one sample and no bounces, what each pixel sees is
    // traced once and every frame only lights it (the same pixels, bit for bit).
    let mut view = if options.render.samples == 1 && options.render.bounces == 0 {
        View::Kept(render::Surfaces::new(scene, &camera, &options.render)?)
    } else {
        View::Traced(Box::new(scene.clone()))
    };
    let beside = if options.beside { clip } else { None };
    // Rendering here; the reference's frames, the side by side and the encoder on a
    // thread of their own (the encoder's FFmpeg contexts stay there), fed in order through
    // a short queue.
    let (pictures, queue) = std::sync::mpsc::sync_channel::<image::RgbImage>(QUEUE);
    let (opened, created) = std::sync::mpsc::channel::<Result<(), VideoError>>();
    let output = output.to_path_buf();
    std::thread::scope(|threads| {
        let encoder = threads.spawn(move || -> Result<VideoCodec, MovieError> {
            let mut writer = match MovieWriter::create(&output, width, h, fps) {
                Ok(writer) => {
                    let _ = opened.send(Ok(()));
                    writer
                }
                Err(e) => {
                    let _ = opened.send(Err(e));
                    return Err(MovieError::Output(VideoError::Internal(
                        "the movie was not created".into(),
                    )));
                }
            };
            let mut clip = beside;
            for (i, picture) in queue.iter().enumerate() {
                let picture = match &mut clip {
                    Some(clip) => {
                        let t = i as f64 / fps;
                        let reference = clip.at(t).map_err(MovieError::Reference)?;
                        let mut both = image::RgbImage::new(width, h);
                        image::imageops::replace(&mut both, &letterbox(reference, w, h), 0, 0);
                        image::imageops::replace(&mut both, &picture, i64::from(w), 0);
                        both
                    }
                    None => picture,
                };
                writer.push(&picture).map_err(MovieError::Output)?;
            }
            let codec = writer.codec();
            writer.finish().map_err(MovieError::Output)?;
            Ok(codec)
        });
        let fail = |e: MovieError, encoder: std::thread::ScopedJoinHandle<'_, _>| {
            let _ = encoder.join();
            Err(e)
        };
        match created.recv() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => return fail(MovieError::Output(e), encoder),
            Err(_) => return fail(stopped(), encoder),
        }
        for i in 0..frames {
            let t = i as f64 / fps;
            let Some(rig) = track.at(t) else {
                drop(pictures);
                return fail(MovieError::EmptyTrack, encoder);
            };
            let lights = render::lights_for(&scene.lights, &rig);
            let frame = match &mut view {
                View::Kept(surfaces) => {
                    render::render_lit_on(scene, surfaces, &lights, &options.render)
                }
                View::Traced(lit) => {
                    lit.lights = lights;
                    render::render_with_camera(lit, &camera, &options.render)
                }
            };
            let frame = match frame {
                Ok(f) => f,
                Err(e) => {
                    drop(pictures);
                    return fail(e.into(), encoder);
                }
            };
            if pictures.send(frame.to_rgb8(&tone)).is_err() {
                // The encoder stopped: its error says why.
                break;
            }
            progress(i + 1, frames);
        }
        drop(pictures);
        let codec = encoder.join().unwrap_or_else(|_| Err(stopped()))?;
        Ok(MovieReport {
            frames,
            fps,
            width,
            height: h,
            codec,
        })
    })
}

/// How each frame is rendered: on the camera's surfaces traced once, or whole (several
/// samples or bounces) on one copy of the scene whose lights each frame replaces.
enum View {
    Kept(render::Surfaces),
    Traced(Box<RenderScene>),
}

/// Frames rendered ahead of the encoder.
const QUEUE: usize = 3;

/// The encoder's thread ended without a word (it panicked).
fn stopped() -> MovieError {
    MovieError::Output(VideoError::Internal("the encoding thread stopped".into()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rig::Rig;

    #[test]
    fn letterbox_keeps_the_aspect_and_centres() {
        let img = image::RgbImage::from_pixel(40, 40, image::Rgb([200, 10, 10]));
        let t = letterbox(&img, 160, 90);
        assert_eq!(t.dimensions(), (160, 90));
        assert_eq!(t.get_pixel(80, 45).0, [200, 10, 10]);
        assert_eq!(t.get_pixel(10, 45).0, [0, 0, 0], "black bars at the sides");
        assert_eq!(fit(320, 180, 160, 90), (160, 90));
    }

    #[test]
    fn the_track_rate_is_the_median_key_spacing() {
        let rig = Rig {
            setup: crate::protocol::Setup::CrossKeys,
            lights: vec![],
            score: 0.0,
            fit: None,
        };
        let keys = [0.0, 0.04, 0.08, 0.12, 1.0]
            .into_iter()
            .map(|t| (t, rig.clone()))
            .collect();
        let track = RigTrack { keys, cuts: vec![] };
        assert_eq!(track_rate(&track), Some(25.0));
    }
}

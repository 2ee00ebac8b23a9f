//! # elumination
//!
//! Light 3-D scenes by example. The data flows through these modules, in order:
//!
//! 1. [`analysis`]: the E-Lumination input analyser for stills (decode, Gaussian blur,
//!    Y luminance, threshold stencil, SAIL theta/beta direction, entropy, average colour,
//!    dominant hues, setup selector).
//! 2. [`video`]: the video processor: decodes clips with FFmpeg, samples frames, runs the
//!    still pipeline on each, detects cuts and builds a spline-interpolated light track.
//! 3. [`protocol`]: the light XML (and JSON) that carries analyses between the stages.
//! 4. [`scene`]: 3-D scenes (native scene XML and glTF 2.0) in the SPICE data model.
//! 5. [`fuzzy`]: a general Mamdani fuzzy inference engine with FCL and MATLAB .fis I/O.
//! 6. [`spice`]: the SPICE placement core: bounce FIS, decision FIS, direct and bounced light,
//!    candidate-point search, rig shaping from the analysis.
//! 7. [`rig`]: the resulting light rig and its writers (rig XML, glTF with
//!    KHR_lights_punctual).
//!
//! [`geometry`] holds the small vector types they share; `xmldom` the element tree the three XML readers share. Every module reports failures with
//! its own typed error; only the `elum` binary turns them into messages and exit codes.

pub mod analysis;
pub mod fuzzy;
pub mod geometry;
pub mod protocol;
pub mod render;
pub mod rig;
pub mod scene;
pub mod simd;
pub mod spice;
#[cfg(test)]
mod testing;
pub mod video;
pub(crate) mod xmldom;

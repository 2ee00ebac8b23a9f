//! # elumination
//!
//! Light 3-D scenes by example: read the lighting of a reference still or clip
//! (E-Lumination's input analyser) and build a matching cinematography light rig for a 3-D
//! scene (SPICE's fuzzy placement core).
//!
//! ## The front door
//!
//! Most programs need only the calls at the crate root:
//!
//! - [`analyse`] (or [`analyse_batch`]): a [`Reference`] (a still or a clip, told apart by
//!   content, or the bundled still) → a [`Lighting`] document: θ, β, entropy, colours, the
//!   setup; a clip gives a timed track with cuts.
//! - [`load_scene`]: native scene XML, glTF or GLB → a [`LoadedScene`].
//! - [`light_scene`]: scene + lighting → a [`Lit`] rig document (ranked alternatives for a
//!   still, a keyed track for a clip).
//! - writers and readers: [`write_lighting`] / [`read_lighting`] (light XML or JSON),
//!   [`write_rig`] (rig XML, glTF, GLB), [`rig_report`], [`load_fis`] / [`write_fis`].
//!
//! Every call fails with one [`Error`], whose Display is one line naming the file and the
//! cause. A reference image to a rig glTF:
//!
//! ```no_run
//! use elumination::{analyse, light_scene, load_scene, write_rig, AnalyseOptions, LightOptions,
//!                   Reference, RigFormat};
//! use std::path::Path;
//!
//! let reference = Reference::File("photo.jpg".into());
//! let lighting = analyse(&reference, &AnalyseOptions::default())?.lighting;
//! let scene = load_scene(Some(Path::new("set.gltf")))?;
//! let lit = light_scene(&scene, &lighting, &reference.name(), &LightOptions::default())?;
//! let bytes = write_rig(&lit.document, &scene, RigFormat::Gltf)?;
//! elumination::files::write_atomically(Path::new("rig.gltf"), &bytes)?;
//! # Ok::<(), elumination::Error>(())
//! ```
//!
//! ## The stages
//!
//! Behind the front door the data flows through these modules, in order; each is usable on
//! its own and reports failures with its own typed error:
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
//! [`geometry`] holds the small vector types they share and [`files`] the atomic writes.

mod error;
mod front_door;
mod io_cause;

pub mod analysis;
pub mod colour;
pub mod files;
#[cfg(feature = "render")]
pub mod fit;
#[cfg(feature = "figures")]
pub mod fonts;
pub mod fuzzy;
pub mod geometry;
pub mod kelvin;
pub mod light_kind;
#[cfg(all(feature = "render", feature = "video"))]
pub mod movie;
pub mod progress;
pub mod protocol;
#[cfg(feature = "render")]
pub mod render;
pub mod rig;
pub mod scene;
#[cfg(feature = "serving")]
pub mod serving;
#[cfg(feature = "figures")]
pub mod sheet;
pub(crate) mod simd;
pub(crate) use simd::wide_fn;
pub mod spice;
#[cfg(feature = "studio")]
pub mod studio;
#[cfg(feature = "study")]
pub mod study;
#[cfg(feature = "study")]
pub mod study_server;
#[cfg(test)]
mod testing;
pub mod tweak;
pub mod units;
#[cfg(feature = "video")]
pub mod video;
pub(crate) mod xmldom;

pub use error::{Error, Result};
pub use front_door::*;
pub use protocol::Lighting;
pub use rig::RigDocument;
pub use scene::Scene;
pub use tweak::Tweaks;
#[cfg(feature = "video")]
pub use video::frames::ClipFrames;

/// Not part of the API: the stage internals that the criterion benches in `benches/` time
/// one by one. Hidden from the documentation; no stability promise.
#[cfg(feature = "bench")]
#[doc(hidden)]
pub mod __bench {
    pub mod resample {
        pub use crate::analysis::resample::to_working;
    }
    pub mod luminance {
        pub use crate::analysis::luminance::{quantise_plane, y_plane};
    }
    pub mod blur {
        pub use crate::analysis::blur::{blur_plane, gaussian_blur};
    }
    pub mod stencil {
        pub use crate::analysis::stencil::{histogram, otsu, Stencil};
    }
    pub mod direction {
        pub use crate::analysis::direction::{beta_raw, theta};
    }
    pub mod entropy {
        pub use crate::analysis::entropy::normalised_entropy;
    }
    pub mod colour {
        pub use crate::analysis::colour::analyse;
    }
    pub mod candidates {
        pub use crate::spice::candidates::{choose, Goal, Reach};
    }
    #[cfg(feature = "video")]
    pub mod yuv {
        pub use crate::video::yuv::{Chroma, Matrix, Plane, Reducer, YuvImage, YuvToRgb};
    }
}

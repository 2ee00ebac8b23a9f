#![warn(missing_docs, unreachable_pub)]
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
//!    dominant hues, setup selector), and the light read on the subject (its box, the key's
//!    direction, the key/fill ratio, the key level, hardness, the illuminant).
//! 2. [`video`] (feature `video`): clips decoded with FFmpeg, sampled frames analysed as
//!    stills, cuts, and a spline-interpolated light track.
//! 3. [`protocol`]: the light XML (and JSON) that carries analyses between the stages.
//! 4. [`scene`]: 3-D scenes (native scene XML and glTF 2.0) in the SPICE data model.
//! 5. [`fuzzy`]: a general Mamdani fuzzy inference engine with FCL and MATLAB .fis I/O.
//! 6. [`spice`]: the SPICE placement core: bounce FIS, decision FIS, direct and bounced
//!    light, the candidate-point search, the rig shaped by the analysis; [`tweak`]: the
//!    designer's tweaks to what it aims at.
//! 7. [`rig`]: the resulting light rig and its writers (rig XML, glTF with
//!    KHR_lights_punctual, the rig kept inside the user's own glTF).
//! 8. [`render`] and [`fit`] (feature `render`): a CPU ray tracer for the rigged scene, and
//!    the fit of the rig until its render reads like the reference; [`movie`] (with
//!    `video`) renders a track; [`sheet`] (feature `figures`) draws the contact sheet.
//! 9. [`study`] (feature `study`): mood studies, from the questionnaire to Figure 4.
//!
//! ## The applications
//!
//! Above the front door, calling it: [`studio`] (feature `studio`: the live link, the page
//! and its API), [`study_server`] (feature `study`: the questionnaire over HTTP), and the
//! `elum` binary (feature `cli`, `src/cli/`).
//!
//! ## The shared leaves
//!
//! Used by all of the above and using none of them (`src/common/`): [`colour`] (sRGB and
//! `#rrggbb`), [`files`] (atomic writes, never over an input), [`geometry`] (the small
//! vector types), [`units`] (SPICE's light scale, lux and candela), [`kelvin`] (colour
//! temperature), [`progress`], and with their features `fonts` and `serving`.
//!
//! ## Features
//!
//! `default` has them all. With `default-features = false` the crate reads stills, writes
//! light XML, places rigs and writes rig XML and glTF; add `video` (clips, FFmpeg),
//! `render` (the renderer and the fit), `figures` (PNG figures and the contact sheet),
//! `study`, `studio` or `cli` as needed (`docs/library.md`, "Features").

// The stages (the crate doc above gives the order the data flows through them).
pub mod analysis;
#[cfg(feature = "render")]
pub mod fit;
pub mod fuzzy;
#[cfg(all(feature = "render", feature = "video"))]
pub mod movie;
pub mod protocol;
#[cfg(feature = "render")]
pub mod render;
pub mod rig;
pub mod scene;
#[cfg(feature = "figures")]
pub mod sheet;
pub mod spice;
#[cfg(feature = "study")]
pub mod study;
pub mod tweak;
#[cfg(feature = "usd")]
pub mod usd;
#[cfg(feature = "video")]
pub mod video;

// The front door and its one error.
mod error;
mod front_door;

// The applications above the door (the `elum` binary is the third, in src/cli/).
#[cfg(feature = "studio")]
pub mod studio;
#[cfg(feature = "study")]
pub mod study_server;

// The shared leaves.
mod common;
#[cfg(feature = "figures")]
pub use common::fonts;
#[cfg(feature = "serving")]
pub use common::serving;
pub use common::{colour, files, geometry, kelvin, progress, units};

#[cfg(test)]
mod testing;

// The README's library example runs as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;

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

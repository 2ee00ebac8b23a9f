//! The front door: the few calls that take a user from a reference still or clip to a lit
//! scene, re-exported at the crate root. The `elum` binary and the servers (the studio, the
//! study server) call these; nothing here calls the servers.
//!
//! ```text
//! Reference ──analyse──▶ Lighting ──light_scene(LoadedScene)──▶ Lit ──write_rig──▶ bytes
//!                          │ write_lighting / read_lighting (light XML or JSON)
//! ```
//!
//! By concern:
//! - `analyse.rs`: references (stills, clips, the bundled still), their analysis and the
//!   light documents;
//! - `scene.rs`: the user's scene, loaded, without an earlier rig, and prepared to render;
//! - `place.rs`: the fuzzy systems, the placement with its fit and the tweaks;
//! - `output.rs`: rig files, renders, movies, pictures and the contact sheet;
//! - `usd.rs`: USD stages and light layers of a rig (`docs/usd.md`);
//! - `study.rs`: mood studies (ratings, statistics, making a study, Figure 4).

mod analyse;
mod output;
mod place;
mod scene;
#[cfg(feature = "study")]
mod study;
#[cfg(feature = "usd")]
mod usd;

pub use analyse::{
    analyse, analyse_batch, analyse_with_progress, read_lighting, read_lighting_bytes,
    read_subject_mask, reference_kind, write_lighting, AnalyseOptions, Analysed, LightFormat,
    Progress, Reference, ReferenceKind,
};
#[cfg(feature = "video")]
pub use analyse::{clip_frame, open_clip};
#[cfg(feature = "figures")]
pub use output::contact_sheet;
#[cfg(all(feature = "render", feature = "video"))]
pub use output::render_movie;
#[cfg(feature = "figures")]
pub use output::SheetRequest;
pub use output::{
    encode_jpeg, encode_png, read_rig, rig_report, write_rig, write_rig_lights, RigFormat,
};
#[cfg(feature = "render")]
pub use output::{
    render_request, render_scene, render_scene_from, write_render, PictureFormat, RenderRequest,
    Rendered, RigSource,
};
pub use place::{
    evaluate_fis, light_scene, light_scene_with, load_fis, read_fis, recolour_rig, rig_moment,
    write_fis, FisFormat, FisRole, FitPreviews, LightOptions, Lit,
};
pub use scene::{load_scene, without_rig, write_scene_alone, LoadedScene};
#[cfg(feature = "study")]
pub use study::{
    compare_ratings, export_study, make_study, read_ratings, write_figure, FigureFormat,
    StudyRender, StudyRequest,
};
#[cfg(feature = "usd")]
pub use usd::{write_rig_usd, write_usd_files};

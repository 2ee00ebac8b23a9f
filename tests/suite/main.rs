//! The integration tests, as one binary (one link against the library and FFmpeg instead of
//! one per file). One module per area; `support` holds what they share.
//!
//! Run one area or one test by its path: `cargo test --test suite video::`,
//! `cargo test --test suite cli::rig::report_goes_to_stderr`.
//! Unit tests of internals live next to their code in `src/` (`cargo test --lib`).

mod golden;
mod support;

/// The still analyser through the library API.
mod analysis {
    mod bad_input;
    mod direction;
    mod formats;
    mod light_bench;
    mod pipeline;
    mod scaled_decode;
}

/// The `elum` binary end to end, run as a user would.
mod cli {
    mod analyze;
    mod fis;
    mod movie;
    mod render;
    mod rig;
    mod video;
}

/// The fuzzy engine, its file formats and the shipped SPICE rule bases.
mod fuzzy {
    mod engine;
    mod fcl;
    mod fis_python;
    mod rules;
}

/// Other programs elum works inside: the Blender add-on (`integrations/blender/`).
mod integrations;

/// SPICE placement: rigs on scenes built in code and on the scene fixtures.
mod placement {
    mod fixtures;
    mod rig;
    mod track;
}

/// The renderer end to end: the closed loop (render, analyse again).
mod render {
    mod blender;
    mod bounce;
    mod closed_loop;
    mod compact;
    mod fit;
    mod memory;
}

/// Rig outputs: rig XML, glTF and GLB; the rig in the user's own glTF; its exposure in
/// Blender.
mod rig {
    mod blender;
    mod formats;
    mod user_scene;
}

/// The studio: the live link, the page's HTTP API, and the page in a real browser.
mod studio {
    mod access;
    mod api;
    mod client;
    mod confine;
    mod link;
    mod page;
    mod page_token;
}

/// Mood user studies (issue 14): making one, serving it (the real binary over loopback, a
/// load test, a real browser), exporting its answers and reading other tools' ratings.
mod study {
    mod browser;
    mod hosts;
    mod load;
    mod make;
    mod serve;
    mod stats;
}

/// Scene readers and writers: native XML, glTF, handedness, robustness.
mod scene {
    mod fixtures;
    mod gltf;
    mod handedness;
    mod robustness;
    mod xml;
}

/// USD (issue 24, `docs/usd.md`): stages of glTF scenes and light layers over USD scenes,
/// checked by Pixar's own USD library (usd-core).
mod usd {
    mod inspect;
    mod scenes;
    mod stages;
}

/// The clip processor through the library API.
mod video {
    mod bad_input;
    mod clips;
    mod skipping;
    mod xml;
}

//! The renderer on the bundled Cornell box (`scene::cornell_box()`): the box rigged from the bundled
//! default still (as `elum rig` does it: analyse, `spice::plan`, the rig's glTF), read back
//! as a render scene, rendered at 960 × 540 with the default preview settings (4 samples,
//! hard shadows, adaptive antialiasing). Baselines in the same run: the same picture with
//! 4 samples in every pixel (adaptive off), with 16 in every pixel (adaptive off: the
//! camera rays per pixel of the Blender baseline below), and its bare primary visibility
//! (1 sample per pixel, no shadow rays).
//!
//! Whole process against whole process (issue 12's speed target, elum ≤ 0.15× Blender):
//! `elum render` of the same rig glTF (the release binary, PNG out) at its preview
//! settings (4 samples, adaptive) and with `--samples 16` (adaptive: 16 rays where a
//! pixel's neighbourhood shows an edge, one elsewhere), against Blender 3.4 Cycles
//! rendering it at the same size with 16 samples in every pixel (adaptive sampling off),
//! direct light only (`scripts/blender_render.py` with `direct_only`, EXR out), each
//! started fresh, so Blender's times include its start-up and the glTF import. Blender's
//! start-up alone (the same command with an empty job list: Blender, its Python and the
//! script, no import, no render) is timed too, so the render's share can be read off.
//!
//! Also writes `target/render-check.png` (exposed so the frame's log-average luminance is
//! middle grey) and `target/render-check-ev0.png` (the default exposure) to look at.
//! Run once with `cargo bench --bench render -- --warm-up-time 1 --measurement-time 5`.
//!
//! With `--features bench`, also the shadow rays of a movie's frame in the bundled room,
//! through the wide tree against the binary one (`shadow_rays`):
//! `cargo bench --features bench --bench render -- "shadow rays" --warm-up-time 1
//! --measurement-time 5`.

use criterion::{criterion_group, criterion_main, Criterion};

#[path = "../tests/suite/support/mod.rs"]
mod support;
use elumination::render::{self, RenderOptions, RenderScene, ToneMapping};
use elumination::rig::{RigContent, RigDocument};
use elumination::{analysis, scene, spice};
use std::hint::black_box;

/// `scene` rigged from the bundled still, as `elum rig --no-fit` places it.
fn rig_from_default_still(scene: &scene::Scene) -> RigDocument {
    let decoded =
        analysis::decode_bytes(analysis::DEFAULT_STILL, &analysis::DecodeLimits::default())
            .expect("the bundled still decodes");
    let report = analysis::analyse(
        &decoded,
        analysis::DEFAULT_STILL_NAME,
        &analysis::Params::default(),
    )
    .expect("the bundled still analyses");
    let systems = spice::Systems {
        bounce: spice::bounce::system(),
        decision: spice::decision::system(),
    };
    let placed = spice::plan(scene, &report.analysis, systems, spice::Options::default())
        .expect("the bundled scene rigs");
    RigDocument {
        scene: scene::DEFAULT_SCENE_NAME.into(),
        source: analysis::DEFAULT_STILL_NAME.into(),
        content: RigContent::Alternatives(placed.rigs),
    }
}

fn rigged_cornell_box() -> RenderScene {
    let scene = scene::cornell_box();
    let doc = rig_from_default_still(&scene);
    RenderScene::from_rig(&scene, &doc).expect("the rig's glTF reads back")
}

/// The shadow rays of a movie's frame (`elum render --from CLIP`: one sample a pixel, hard
/// shadows, the camera's surfaces traced once) in the bundled room with the bust (18,958
/// triangles), rigged from the bundled still: through the wide tree (`render::bvh`'s
/// `wide`, the default for a scene this small) against the binary tree alone, the same
/// rays and the same picture, in the same run.
#[cfg(feature = "bench")]
fn shadow_rays(c: &mut Criterion) {
    let (scene, file) = scene::default_scene_file();
    let doc = rig_from_default_still(&scene);
    let glb = elumination::rig::merge::merge(&file, &doc, elumination::rig::gltf::Container::Glb)
        .expect("the rig merges into the bundled room");
    let wide = RenderScene::from_gltf_slice(&glb, None).expect("the merged room reads back");
    let mut binary = wide.clone();
    binary.without_wide_shadow_tree();
    let movie = RenderOptions {
        width: 640,
        height: 360,
        samples: 1,
        ..RenderOptions::default()
    };
    let frame = |rs: &RenderScene| render::render(rs, &movie).expect("renders");
    assert_eq!(
        frame(&wide).to_rgb8(&ToneMapping::default()).as_raw(),
        frame(&binary).to_rgb8(&ToneMapping::default()).as_raw(),
        "the two trees give the same picture"
    );
    let mut g = c.benchmark_group("shadow rays, bundled room, 640x360, 1 spp");
    g.sample_size(10);
    g.bench_function("baseline: binary tree", |b| {
        b.iter(|| black_box(frame(&binary)))
    });
    g.bench_function("wide tree (four children a node)", |b| {
        b.iter(|| black_box(frame(&wide)))
    });
    g.finish();
}

#[cfg(not(feature = "bench"))]
fn shadow_rays(_: &mut Criterion) {}

fn bench(c: &mut Criterion) {
    let rs = rigged_cornell_box();
    let preview = RenderOptions::default();
    // The pictures to look at.
    let frame = render::render(&rs, &preview).expect("renders");
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("target");
    let _ = std::fs::create_dir_all(&dir);
    let ev = frame.middle_grey_ev();
    let auto = ToneMapping {
        exposure_ev: ev,
        ..ToneMapping::default()
    };
    frame
        .to_png(&dir.join("render-check.png"), &auto)
        .expect("writes the check picture");
    frame
        .to_png(&dir.join("render-check-ev0.png"), &ToneMapping::default())
        .expect("writes the check picture");
    eprintln!(
        "render-check.png: {} triangles ({} degenerate skipped), {} lights, mean luminance \
         {:.3} cd/m2, middle-grey exposure {ev:+.2} EV",
        rs.triangle_count(),
        rs.degenerate_triangles(),
        rs.lights.len(),
        frame.mean_luminance()
    );

    let mut g = c.benchmark_group("render");
    g.sample_size(10);
    g.bench_function("960x540 preview (4 spp, hard shadows)", |b| {
        b.iter(|| black_box(render::render(black_box(&rs), &preview).unwrap()))
    });
    let everywhere = RenderOptions {
        adaptive: false,
        ..RenderOptions::default()
    };
    g.bench_function("960x540 4 spp in every pixel (adaptive off)", |b| {
        b.iter(|| black_box(render::render(black_box(&rs), &everywhere).unwrap()))
    });
    let as_cycles = RenderOptions {
        samples: 16,
        adaptive: false,
        ..RenderOptions::default()
    };
    g.bench_function("960x540 16 spp in every pixel (adaptive off)", |b| {
        b.iter(|| black_box(render::render(black_box(&rs), &as_cycles).unwrap()))
    });
    let bare = RenderOptions {
        samples: 1,
        shadows: false,
        ..RenderOptions::default()
    };
    g.bench_function(
        "baseline: 960x540 primary rays only (1 spp, no shadows)",
        |b| b.iter(|| black_box(render::render(black_box(&rs), &bare).unwrap())),
    );
    g.finish();

    // Whole processes on the same rig glTF.
    let work = dir.join("bench-render");
    let _ = std::fs::create_dir_all(&work);
    let loaded = elumination::load_scene(None).expect("the bundled scene");
    let lighting = elumination::analyse(
        &elumination::Reference::Default,
        &elumination::AnalyseOptions::default(),
    )
    .expect("the bundled still")
    .lighting;
    let lit = elumination::light_scene(
        &loaded,
        &lighting,
        "builtin",
        &elumination::LightOptions::default(),
    )
    .expect("rigs");
    let glb = work.join("rig.glb");
    std::fs::write(
        &glb,
        elumination::write_rig(&lit.document, &loaded, elumination::RigFormat::Glb)
            .expect("writes"),
    )
    .expect("writes the rig");
    let jobs = work.join("jobs.json");
    std::fs::write(
        &jobs,
        format!(
            r#"[{{"input": "{}", "camera": "cam_main", "width": 960, "height": 540,
                 "samples": 16, "exr": "{}", "direct_only": true}}]"#,
            glb.display(),
            work.join("blender.exr").display()
        ),
    )
    .expect("writes the job");
    let no_jobs = work.join("no-jobs.json");
    std::fs::write(&no_jobs, "[]").expect("writes the empty job list");
    let run = |cmd: &mut std::process::Command| {
        let out = cmd.output().expect("starts");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    let mut g = c.benchmark_group("whole process, 960x540");
    g.sample_size(10);
    for (name, samples) in [
        ("elum render (preview settings: 4 spp, adaptive)", "4"),
        ("elum render --samples 16 (adaptive)", "16"),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| {
                run(std::process::Command::new(env!("CARGO_BIN_EXE_elum"))
                    .args(["render", "--samples", samples, "--scene"])
                    .arg(&glb)
                    .arg("-o")
                    .arg(work.join("elum.png")))
            })
        });
    }
    g.bench_function(
        "baseline: Blender Cycles, 16 spp in every pixel, direct light (start-up and import included)",
        |b| b.iter(|| run(&mut support::external::blender_command(&jobs))),
    );
    g.bench_function("Blender start-up alone (an empty job list)", |b| {
        b.iter(|| run(&mut support::external::blender_command(&no_jobs)))
    });
    g.finish();
}

criterion_group!(benches, bench, shadow_rays);
criterion_main!(benches);

//! `elum render` end to end: what lights the scene, the picture formats, and bad input.
//! Pictures are read back with the `image` crate.

use crate::support::{elum, fixture};
use std::path::Path;

fn run(dir: &Path, args: &[&str], out: &str) -> std::path::PathBuf {
    let path = dir.join(out);
    elum()
        .current_dir(dir)
        .arg("render")
        .args(args)
        .args(["--size", "160x90", "-o"])
        .arg(&path)
        .assert()
        .success();
    path
}

fn exr(path: &Path) -> image::Rgb32FImage {
    image::open(path).unwrap().to_rgb32f()
}

fn mean_luminance(img: &image::Rgb32FImage) -> f64 {
    img.pixels()
        .map(|p| 0.2126 * f64::from(p[0]) + 0.7152 * f64::from(p[1]) + 0.0722 * f64::from(p[2]))
        .sum::<f64>()
        / f64::from(img.width() * img.height())
}

#[test]
fn no_arguments_render_the_bundled_scene_lit_from_the_bundled_still() {
    let dir = tempfile::tempdir().unwrap();
    let png = run(dir.path(), &[], "render.png");
    let img = image::open(&png).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (160, 90));
    let mean = img.pixels().map(|p| f64::from(p[1])).sum::<f64>() / (160.0 * 90.0);
    // Physical rig levels at EV 0: a visible picture, neither black nor blown out.
    assert!((10.0..200.0).contains(&mean), "mean green {mean}");
}

#[test]
fn exr_is_linear_and_ignores_the_exposure_png_follows_it() {
    let dir = tempfile::tempdir().unwrap();
    let a = run(dir.path(), &[], "a.exr");
    let b = run(dir.path(), &["--exposure", "2"], "b.exr");
    // The same pixels (the EXR encoder writes its tiles in the order they finish, so the
    // bytes may differ).
    assert_eq!(exr(&a).as_raw(), exr(&b).as_raw());
    // Real levels: hundreds of lux on grey walls give radiances of tens of cd/m².
    let lum = mean_luminance(&exr(&a));
    assert!((0.5..500.0).contains(&lum), "{lum} cd/m²");
    let dark = run(dir.path(), &[], "dark.png");
    let bright = run(dir.path(), &["--exposure", "2"], "bright.png");
    let sum = |p: &Path| -> u64 {
        let img = image::open(p).unwrap().to_rgb8();
        img.pixels().map(|p| u64::from(p[1])).sum()
    };
    assert!(sum(&bright) > sum(&dark) + sum(&dark) / 2);
}

#[test]
fn soft_shadows_and_bounces_only_add_light_where_the_physics_says() {
    let dir = tempfile::tempdir().unwrap();
    // One sample per pixel: the same camera rays (adaptive antialiasing would refine
    // other pixels once the bounce's noise is in).
    let hard = exr(&run(dir.path(), &["--samples", "1"], "hard.exr"));
    let soft = exr(&run(
        dir.path(),
        &["--samples", "1", "--soft-shadows", "0.3"],
        "soft.exr",
    ));
    let bounced = exr(&run(
        dir.path(),
        &["--samples", "1", "--bounces", "1"],
        "bounce.exr",
    ));
    // Soft shadows move light from lit edges into shadows: the picture's mean stays
    // within a few per cent; bounces only add light, everywhere.
    let (h, s, b) = (
        mean_luminance(&hard),
        mean_luminance(&soft),
        mean_luminance(&bounced),
    );
    assert!((s / h - 1.0).abs() < 0.05, "soft {s} vs hard {h}");
    assert!(b > 1.05 * h, "bounced {b} vs direct {h}");
    let darker = hard
        .pixels()
        .zip(bounced.pixels())
        .filter(|(p, q)| q[1] + 1e-4 < p[1])
        .count();
    assert_eq!(darker, 0, "a bounce never darkens a pixel");
}

#[test]
fn a_rig_xml_renders_as_the_rig_made_on_the_fly() {
    let dir = tempfile::tempdir().unwrap();
    let rig = dir.path().join("rig.xml");
    elum().args(["rig", "-o"]).arg(&rig).assert().success();
    let from_rig = run(dir.path(), &["--rig", "rig.xml"], "rig.exr");
    let on_the_fly = run(dir.path(), &[], "fly.exr");
    let (a, b) = (exr(&from_rig), exr(&on_the_fly));
    let worst = a
        .pixels()
        .zip(b.pixels())
        .flat_map(|(p, q)| (0..3).map(move |c| (p[c] - q[c]).abs() / q[c].abs().max(1e-3)))
        .fold(0.0f32, f32::max);
    // The rig XML rounds positions to 1e-9 m: the frames agree to float precision.
    assert!(worst < 1e-3, "largest relative difference {worst}");
}

#[test]
fn a_rigged_gltf_renders_with_its_own_lights() {
    let dir = tempfile::tempdir().unwrap();
    let lit = dir.path().join("lit.glb");
    elum()
        .args(["rig", "--scene"])
        .arg(fixture("scenes/blender/room.glb"))
        .arg("-o")
        .arg(&lit)
        .assert()
        .success();
    // The rigged file with its own lights = the original rigged on the fly.
    let own = run(dir.path(), &["--scene", "lit.glb"], "own.exr");
    let room = fixture("scenes/blender/room.glb").display().to_string();
    let fly = run(dir.path(), &["--scene", &room], "fly.exr");
    let (a, b) = (exr(&own), exr(&fly));
    assert_eq!(a.as_raw(), b.as_raw());
    assert!(mean_luminance(&a) > 1.0);
    // The unlit room alone (no lighting given, no lights in it) is rigged from the
    // bundled still, so it is not black either; a lamp room rendered with its lamp only
    // differs from the same room rigged.
    let lamp = fixture("scenes/blender/room-lamp.glb")
        .display()
        .to_string();
    let alone = run(dir.path(), &["--scene", &lamp], "alone.exr");
    let rigged = run(
        dir.path(),
        &[
            "--no-fit",
            "--scene",
            &lamp,
            "--from",
            &fixture("stills/default-still.jpg").display().to_string(),
        ],
        "rigged.exr",
    );
    assert!(mean_luminance(&exr(&rigged)) > 1.2 * mean_luminance(&exr(&alone)));
}

fn fails(args: &[&str], code: i32) -> String {
    let out = elum().arg("render").args(args).assert().code(code);
    let stderr = String::from_utf8(out.get_output().stderr.clone()).unwrap();
    assert_eq!(stderr.lines().count(), 1, "one line: {stderr}");
    assert!(stderr.starts_with("elum: "), "{stderr}");
    assert!(
        !stderr.contains("os error") && !stderr.contains("panicked"),
        "{stderr}"
    );
    stderr
}

#[test]
fn bad_input_is_one_line_and_a_status() {
    let dir = tempfile::tempdir().unwrap();
    let d = |n: &str| dir.path().join(n).display().to_string();
    // A pixel limit before anything is allocated.
    let e = fails(&["--size", "100000x100000", "-o", &d("x.png")], 2);
    assert!(e.contains("--size") && e.contains("limit"), "{e}");
    // A size that does not parse is the argument parser's usage error.
    let out = elum()
        .args(["render", "--size", "12", "-o", &d("x.png")])
        .assert()
        .code(2);
    assert!(String::from_utf8_lossy(&out.get_output().stderr).contains("WIDTHxHEIGHT"));
    let e = fails(&["--camera", "nope", "-o", &d("x.png")], 2);
    assert!(e.contains("nope") && e.contains("cam_main"), "{e}");
    let e = fails(&["--bounces", "9", "-o", &d("x.png")], 2);
    assert!(e.contains("--bounces") && e.contains("0 to 8"), "{e}");
    let e = fails(&["--soft-shadows", "-0.5", "-o", &d("x.png")], 2);
    assert!(e.contains("--soft-shadows"), "{e}");
    let e = fails(&["-o", &d("x.gif")], 2);
    assert!(e.contains(".png or .exr") && e.contains(".mp4"), "{e}");
    // Not a scene, not a glTF, a truncated GLB.
    let e = fails(
        &[
            "--scene",
            &fixture("stills/default-still.jpg").display().to_string(),
            "-o",
            &d("x.png"),
        ],
        1,
    );
    assert!(e.contains("default-still.jpg"), "{e}");
    let glb = std::fs::read(fixture("scenes/blender/room.glb")).unwrap();
    std::fs::write(dir.path().join("cut.glb"), &glb[..glb.len() / 2]).unwrap();
    let e = fails(&["--scene", &d("cut.glb"), "-o", &d("x.png")], 1);
    assert!(e.contains("cut.glb"), "{e}");
    // A malformed rig XML names its file and line.
    std::fs::write(
        dir.path().join("bad.xml"),
        "<Rig version=\"1\"><Alternative>",
    )
    .unwrap();
    let e = fails(&["--rig", &d("bad.xml"), "-o", &d("x.png")], 1);
    assert!(e.contains("bad.xml") && e.contains("line"), "{e}");
    // An unwritable output, and an output naming an input.
    let e = fails(&["-o", "/nonexistent/dir/x.png"], 1);
    assert!(e.contains("/nonexistent/dir/x.png"), "{e}");
    let scene = fixture("scenes/cornell-box.xml").display().to_string();
    std::fs::copy(&scene, dir.path().join("scene.png")).unwrap();
    fails(&["--scene", &d("scene.png"), "-o", &d("scene.png")], 2);
}

/// A glTF of one mesh (`char_tri`) from raw positions (no indices), with a camera.
fn triangles_gltf(dir: &Path, name: &str, positions: &[[f32; 3]]) -> String {
    let bin: Vec<u8> = positions
        .iter()
        .flatten()
        .flat_map(|f| f.to_le_bytes())
        .collect();
    let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
    for p in positions {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let b64 = crate::support::encode_base64(&bin);
    let doc = serde_json::json!({
        "asset": {"version": "2.0"}, "scene": 0,
        "scenes": [{"nodes": [0, 1]}],
        "nodes": [{"name": "char_tri", "mesh": 0},
                  {"name": "cam_main", "camera": 0, "translation": [0.0, 0.5, 3.0]}],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.05}}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": positions.len(),
                       "type": "VEC3", "min": lo, "max": hi}],
        "bufferViews": [{"buffer": 0, "byteLength": bin.len()}],
        "buffers": [{"byteLength": bin.len(),
                     "uri": format!("data:application/octet-stream;base64,{b64}")}]
    });
    let path = dir.join(name);
    std::fs::write(&path, serde_json::to_vec(&doc).unwrap()).unwrap();
    path.display().to_string()
}

#[test]
fn degenerate_triangles_are_skipped_with_a_warning_and_a_scene_of_only_them_fails() {
    let dir = tempfile::tempdir().unwrap();
    let good = [[-0.5, 0.0, 0.0], [0.5, 0.0, 0.0], [0.0, 1.0, 0.0]];
    let flat = [[0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [2.0, 2.0, 0.0]];
    let mixed: Vec<[f32; 3]> = good.iter().chain(&flat).copied().collect();
    let some = triangles_gltf(dir.path(), "some.gltf", &mixed);
    let out = elum()
        .args(["render", "--size", "64x48", "--scene", &some, "-o"])
        .arg(dir.path().join("some.png"))
        .assert()
        .success();
    let stderr = String::from_utf8(out.get_output().stderr.clone()).unwrap();
    assert!(
        stderr.contains("warning") && stderr.contains("degenerate") && stderr.contains("some.gltf"),
        "{stderr}"
    );
    let only = triangles_gltf(dir.path(), "only.gltf", &flat);
    let e = fails(
        &[
            "--size",
            "64x48",
            "--scene",
            &only,
            "-o",
            &dir.path().join("x.png").display().to_string(),
        ],
        1,
    );
    assert!(e.contains("only.gltf") && e.contains("degenerate"), "{e}");
}

/// An output in a folder that does not exist (or under a file) is refused before any work,
/// with the folder named: the reference is not analysed, rigged and rendered first only to
/// fail at the write (the message was then the system's "no such file or directory").
#[test]
fn an_output_folder_that_does_not_exist_is_refused_first() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no/such");
    let out = missing.join("out.png");
    let e = fails(&["-o", &out.display().to_string()], 1);
    assert_eq!(
        e.trim_end(),
        format!(
            "elum: {}: no such folder: {}",
            out.display(),
            missing.display()
        )
    );
    // A file where the folder should be.
    let file = dir.path().join("plain");
    std::fs::write(&file, b"x").unwrap();
    let under = file.join("out.png");
    let e = fails(&["-o", &under.display().to_string()], 1);
    assert!(e.contains("is not a folder"), "{e}");
    // A folder as the output.
    let e = fails(&["-o", &dir.path().display().to_string()], 1);
    assert!(
        e.contains("is a directory") || e.contains("not a picture"),
        "{e}"
    );
    // Nothing was written anywhere.
    assert!(!missing.exists());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

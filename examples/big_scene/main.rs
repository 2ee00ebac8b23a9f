//! A big scene for the renderer's memory figure (issue 23, part 4; `docs/render.md`,
//! "Memory"): a UV sphere of about N triangles as a `.glb`, with normals and UVs, the
//! character `char_sphere` (radius 1, centre 1 m up) and a camera `cam_main` in front of
//! it. Positions and normals are f32, UVs f32, indices u32, all in the binary chunk.
//!
//! ```sh
//! cargo build --release --example big_scene && cargo build --release
//! target/release/examples/big_scene --triangles 1000000 -o big.glb
//! /usr/bin/time -v target/release/elum render --scene big.glb --size 960x540 -o big.png
//! ```
//!
//! Options: `--triangles N` (default 1,000,000; the sphere has 2 × rings × segments less
//! the 2 × segments pole triangles that would have no area, with segments = 2 × rings),
//! `--texture` (a 64 × 64 checker as the base colour texture, so the UVs are read),
//! `-o FILE` (default `big.glb`).

mod glb;

use std::process::ExitCode;

fn main() -> ExitCode {
    let mut triangles: u64 = 1_000_000;
    let mut texture = false;
    let mut out = std::path::PathBuf::from("big.glb");
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--triangles" => match args.next().and_then(|v| v.parse().ok()) {
                Some(n) if n >= 8 => triangles = n,
                _ => {
                    eprintln!("big_scene: --triangles wants a number of at least 8");
                    return ExitCode::from(2);
                }
            },
            "--texture" => texture = true,
            "-o" | "--output" => match args.next() {
                Some(p) => out = p.into(),
                None => {
                    eprintln!("big_scene: -o wants a file");
                    return ExitCode::from(2);
                }
            },
            other => {
                eprintln!(
                    "big_scene: unknown argument {other} (--triangles N, --texture, -o FILE)"
                );
                return ExitCode::from(2);
            }
        }
    }
    let sphere = glb::sphere_glb(triangles, texture);
    let bytes = &sphere.bytes;
    if let Err(e) = std::fs::write(&out, bytes) {
        eprintln!("big_scene: {}: {e}", out.display());
        return ExitCode::FAILURE;
    }
    println!(
        "{}: {} triangles, {} vertices ({} rings, {} segments), {} bytes{}",
        out.display(),
        sphere.triangles,
        sphere.vertices,
        sphere.rings,
        sphere.segments,
        bytes.len(),
        if texture { ", textured" } else { "" }
    );
    ExitCode::SUCCESS
}

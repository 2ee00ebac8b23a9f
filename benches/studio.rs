//! The studio's re-rig, what every slider move costs (issue 13: a change shows within
//! 100 ms). On the bundled Cornell box and on the Blender room with its lamp
//! (`fixtures/scenes/blender/room-lamp.glb`):
//!
//! - `front_door`: the baseline, the library's calls alone: `apply_tweaks` (θ set),
//!   `light_scene` (four alternatives), `rig_moment`, `write_rig_lights`;
//! - `http_replan`: `POST /api/rig` over loopback to a studio in this process, with a new
//!   θ each time (so the placement runs: what a θ or ratio slider costs);
//! - `http_cached`: the same request with a new key colour only (the placement is cached:
//!   what a colour picker or a track's playback costs).
//!
//! Run with `cargo bench --bench studio -- --warm-up-time 1 --measurement-time 5`.

use criterion::{criterion_group, criterion_main, Criterion};
use elumination::studio::{self, Config, Limits, Studio};
use elumination::{LightOptions, LoadedScene, Reference, RigFormat, Tweaks};
use std::hint::black_box;
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::Path;
use std::sync::Arc;

fn start(scene: LoadedScene) -> SocketAddr {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let config = Config {
            tcp: SocketAddr::from(([127, 0, 0, 1], 0)),
            http: SocketAddr::from(([127, 0, 0, 1], 0)),
            limits: Limits::default(),
            ..Config::default()
        };
        let studio = Studio::new(scene).expect("the studio starts");
        let _ = studio::run(&config, studio, |at| tx.send(at).unwrap(), Arc::new(|_| {}));
    });
    rx.recv().expect("the studio starts").http
}

fn post(at: SocketAddr, body: &str) -> usize {
    let mut s = TcpStream::connect(at).unwrap();
    write!(
        s,
        "POST /api/rig HTTP/1.1\r\nHost: {at}\r\nConnection: close\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    )
    .unwrap();
    let mut answer = Vec::new();
    s.read_to_end(&mut answer).unwrap();
    assert!(
        answer.starts_with(b"HTTP/1.1 200"),
        "{}",
        String::from_utf8_lossy(&answer)
    );
    answer.len()
}

fn bench(c: &mut Criterion) {
    let lighting = elumination::analyse(&Reference::Default, &Default::default())
        .expect("the bundled still")
        .lighting;
    let room = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/scenes/blender/room-lamp.glb");
    for (name, path) in [("cornell", None), ("room", Some(room.as_path()))] {
        let scene = elumination::load_scene(path).expect("the scene loads");
        let mut group = c.benchmark_group(format!("studio_rig/{name}"));
        let options = LightOptions {
            placement: elumination::spice::Options {
                alternatives: 4,
                ..Default::default()
            },
            ..Default::default()
        };
        let mut theta = 0.0;
        group.bench_function("front_door", |b| {
            b.iter(|| {
                theta = (theta + 7.0) % 360.0;
                let tweaks = Tweaks {
                    theta: Some(theta),
                    ..Tweaks::default()
                };
                let l = elumination::apply_tweaks(&lighting, &tweaks).unwrap();
                let lit = elumination::light_scene(&scene, &l, "bench", &options).unwrap();
                let one = elumination::rig_moment(&lit.document, 0, None).unwrap();
                black_box(elumination::write_rig_lights(&one, &scene, RigFormat::Gltf).unwrap())
            })
        });
        let at = start(scene.clone());
        let mut theta = 0.5;
        group.bench_function("http_replan", |b| {
            b.iter(|| {
                // A θ not asked before: the cache holds 8 rigs, this walks past them.
                theta = (theta + 7.0) % 360.0;
                post(
                    at,
                    &format!(r#"{{"document":0,"tweaks":{{"theta":{theta}}}}}"#),
                )
            })
        });
        let mut shade = 0u8;
        group.bench_function("http_cached", |b| {
            b.iter(|| {
                shade = shade.wrapping_add(1);
                post(
                    at,
                    &format!(r##"{{"document":0,"tweaks":{{"key_colour":"#ff{shade:02x}00"}}}}"##),
                )
            })
        });
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);

//! The studio's re-rig, what every slider move costs (issue 13: a change shows within
//! 100 ms). On the bundled room with a bust and on the Blender room with its lamp
//! (`fixtures/scenes/blender/room-lamp.glb`):
//!
//! - `front_door`: the baseline, the library's calls alone: `light_scene` (θ set in its
//!   options' tweaks, four alternatives), `rig_moment`, `write_rig_lights`;
//! - `http_replan`: `POST /api/rig` over loopback to a studio in this process, with a new
//!   θ each time (so the placement runs: what a θ or ratio slider costs);
//! - `http_cached`: the same request with a new key colour only (the placement is cached:
//!   what a colour picker or a track's playback costs).
//!
//! And the re-fit of a tweak (issue 19: the studio re-fits a tweak within 300 ms), on the
//! same two scenes, `studio_refit/{scene}`:
//!
//! - `placement alone (baseline)`: the same front-door calls with the fit off (`--no-fit`,
//!   the paper's placement alone), a new θ each time;
//! - `session re-rig + fit`: what the studio does when a θ tweak arrives on an applied
//!   still, in this process without HTTP: `Studio::rig` (the session's
//!   `light_scene` with the tweaks and the fit, as the studio plans, `rig_moment`, `write_rig_lights`),
//!   a new θ each time so that nothing comes from its cache;
//! - `session re-rig + draft fit`: the same with `"draft": true`, what a slider that moves
//!   asks for (`FitOptions::draft`: 128 × 72 previews, two refinement rounds).
//!
//! Run with `cargo bench --bench studio -- --warm-up-time 1 --measurement-time 5`; the
//! re-fit as `docs/performance.md` gives it with `-- --warm-up-time 1 --measurement-time 10
//! studio_refit`.

use criterion::{criterion_group, criterion_main, Criterion};
use elumination::studio::{self, session::RigRequest, Config, Limits, Studio};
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
    for (name, path) in [("default-set", None), ("room", Some(room.as_path()))] {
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
                let options = LightOptions {
                    tweaks,
                    ..options.clone()
                };
                let lit = elumination::light_scene(&scene, &lighting, "bench", &options).unwrap();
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

/// A new θ each call, never one of the last 8 (the session's cache of planned rigs).
fn next_theta(theta: &mut f64) -> f64 {
    *theta = (*theta + 7.0) % 360.0;
    *theta
}

fn refit(c: &mut Criterion) {
    let lighting = elumination::analyse(&Reference::Default, &Default::default())
        .expect("the bundled still")
        .lighting;
    let lamp_room =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/scenes/blender/room-lamp.glb");
    for (name, path) in [("default", None), ("room", Some(lamp_room.as_path()))] {
        let scene = elumination::load_scene(path).expect("the scene loads");
        let mut group = c.benchmark_group(format!("studio_refit/{name}"));
        group.sample_size(10);
        let placed_only = LightOptions {
            placement: elumination::spice::Options {
                alternatives: 4,
                ..Default::default()
            },
            fit: None,
            ..Default::default()
        };
        let mut theta = 0.25;
        group.bench_function("placement alone (baseline)", |b| {
            b.iter(|| {
                let tweaks = Tweaks {
                    theta: Some(next_theta(&mut theta)),
                    ..Tweaks::default()
                };
                let options = LightOptions {
                    tweaks,
                    ..placed_only.clone()
                };
                let lit = elumination::light_scene(&scene, &lighting, "bench", &options).unwrap();
                let one = elumination::rig_moment(&lit.document, 0, None).unwrap();
                black_box(elumination::write_rig_lights(&one, &scene, RigFormat::Gltf).unwrap())
            })
        });
        let studio = Studio::new(scene).expect("the studio starts");
        // The whole fit, then a slider's draft (`"draft": true`), each from its own θs.
        for (label, draft, start) in [
            ("session re-rig + fit", false, 0.75),
            ("session re-rig + draft fit", true, 0.6),
        ] {
            let mut theta = start;
            group.bench_function(label, |b| {
                b.iter(|| {
                    let request = RigRequest {
                        document: 0,
                        tweaks: Tweaks {
                            theta: Some(next_theta(&mut theta)),
                            ..Tweaks::default()
                        },
                        draft,
                        ..RigRequest::default()
                    };
                    let answer = studio.rig(&request).expect("the studio re-rigs");
                    assert!(
                        answer["fit"].is_object() && answer["draft"] == draft,
                        "the rig is fitted as asked: {} (draft {})",
                        answer["fit"],
                        answer["draft"]
                    );
                    black_box(answer)
                })
            });
        }
        group.finish();
    }
}

criterion_group!(benches, bench, refit);
criterion_main!(benches);

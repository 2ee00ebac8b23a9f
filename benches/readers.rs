//! The readers against the bare tokenisers they sit on, over the same bytes of a long light
//! track (15,000 analyses: 15 s of clip at `--fps 1000`, three shots):
//! - `light_xml`: `protocol::xml::from_str` against quick-xml's raw event loop
//!   (`Reader::from_str`, `read_event` to `Eof`, nothing else);
//! - `light_json`: `protocol::json::from_str` against serde_json's bare tokeniser
//!   (`from_str::<IgnoredAny>`: every token read and checked, nothing built);
//! - `light_json_dom`: the same reader against a DOM builder, `serde_json::Value` (every
//!   object and array built as a tree), a second reference, not a tokeniser;
//! - `rig_xml`: `rig::xml::read` of the rig XML SPICE makes from that track (default scene),
//!   against the raw event loop over it.
//!
//! Then, after the criterion groups, an interleaved run (the reader and its baseline take
//! turns, round after round, each summarised by its median) prints the ratios, robust to the
//! bursts of load of a shared machine. Run with
//! `cargo bench --bench readers -- --warm-up-time 1 --measurement-time 3`.
//!
//! `ELUM_READERS_WRITE_TRACK=DIR` writes the track as `DIR/track.xml` and `DIR/track.json`
//! and exits (for timing `elum rig --lighting` end to end). `ELUM_READERS_PROFILE=GROUP`
//! (`light_xml`, `light_json`, `light_json_dom` or `rig_xml`) runs only that reader, 50 times, for a profiler.

use criterion::Criterion;
use elumination::protocol::{
    self, Analysis, Colour, Cut, Direction, Hue, Lighting, RawValues, Setup, StencilInfo,
    ThresholdMethod, Timing, Warning,
};
use elumination::rig::{self, RigContent, RigDocument};
use elumination::{scene, spice};
use quick_xml::events::Event;
use std::hint::black_box;
use std::time::{Duration, Instant};

/// Analyses of the long track.
const ANALYSES: usize = 15_000;

/// A timed light track as `elum analyze clip --fps 1000` writes it: one sample per
/// millisecond, one real analysis every 100 ms (with its `Raw` values), the rest spline
/// samples; three shots (cuts at 5.55 s and 10.65 s), the middle one lit by cross keys.
pub fn long_track(n: usize) -> Lighting {
    let cut_at = [n * 37 / 100, n * 71 / 100];
    let mut analyses = Vec::with_capacity(n);
    for i in 0..n {
        let time = i as f64 * 0.001;
        let segment = cut_at.iter().filter(|&&c| i >= c).count() as u32;
        let s = f64::from(segment);
        let interpolated = i % 100 != 0;
        let theta = (40.0 + 120.0 * s + 25.0 * (time * 0.7).sin()).rem_euclid(360.0);
        let beta = 0.35 + 0.2 * (time * 1.3 + s).sin();
        let entropy = 0.55 + 0.1 * (time * 0.4).cos();
        let setup = if segment == 1 {
            Setup::CrossKeys
        } else {
            Setup::ThreePoint {
                key_fill_ratio: 2.0 + 0.6 * (time * 0.5).sin(),
            }
        };
        analyses.push(Analysis {
            source: "film/clip.mp4".into(),
            width: 224,
            height: 126,
            timing: Some(Timing {
                time,
                delta_time: 0.001,
                frame: (time * 24.0).floor() as u64,
                interpolated,
                segment,
            }),
            direction: Direction {
                theta,
                beta,
                confidence: 0.6 + 0.2 * (time * 0.9).cos(),
                dominant: true,
            },
            entropy,
            stencil: StencilInfo {
                threshold: 80 + (segment as u8) * 10,
                foreground: 0.4 + 0.05 * (time * 2.0).sin(),
                method: ThresholdMethod::Otsu,
            },
            colour: Colour {
                average: Some([190, 150 - 20 * segment as u8, 90]),
                chromatic: 0.6,
                hues: vec![
                    Hue {
                        degrees: 30.0 + 2.0 * time.sin(),
                        weight: 0.5,
                    },
                    Hue {
                        degrees: 210.0,
                        weight: 0.25,
                    },
                    Hue {
                        degrees: 350.5,
                        weight: 0.1,
                    },
                ],
            },
            setup,
            raw: (!interpolated).then_some(RawValues {
                theta: (theta + 1.5).rem_euclid(360.0),
                beta: beta - 0.02,
                entropy: entropy + 0.01,
            }),
            light: None,
        });
    }
    let mut doc = Lighting::new(analyses);
    for c in cut_at {
        let time = c as f64 * 0.001;
        doc.cuts.push(Cut {
            source: "film/clip.mp4".into(),
            time,
            frame: (time * 24.0).floor() as u64,
        });
    }
    doc.warnings.push(Warning {
        source: "film/clip.mp4".into(),
        time: Some(3.2),
        message: "1 corrupt packet skipped".into(),
    });
    doc
}

/// quick-xml's bare tokenisation: every event read, nothing kept.
fn raw_xml_events(text: &str) -> usize {
    let mut reader = quick_xml::Reader::from_str(text);
    let mut n = 0usize;
    loop {
        match reader.read_event() {
            Ok(Event::Eof) => return n,
            Ok(_) => n += 1,
            Err(e) => panic!("raw loop: {e}"),
        }
    }
}

struct Inputs {
    light_xml: String,
    light_json: String,
    rig_xml: String,
}

fn inputs() -> Inputs {
    let track = long_track(ANALYSES);
    let scene = scene::cornell_box();
    let systems = spice::Systems {
        bounce: spice::bounce::system(),
        decision: spice::decision::system(),
    };
    let placed = spice::plan_track(&scene, &track, systems, spice::Options::default())
        .expect("the long track rigs");
    let rig_xml = rig::xml::write(&RigDocument {
        scene: scene::DEFAULT_SCENE_NAME.into(),
        source: "track.xml".into(),
        content: RigContent::Track(placed.track),
    });
    Inputs {
        light_xml: protocol::xml::to_string(&track),
        light_json: protocol::json::to_string(&track),
        rig_xml,
    }
}

type Run<'a> = (&'a str, Box<dyn Fn() + 'a>);

/// The light JSON reader, compared with two baselines.
fn json_reader(i: &Inputs) -> Run<'_> {
    (
        "protocol::json::from_str",
        Box::new(|| {
            black_box(protocol::json::from_str(black_box(&i.light_json)).expect("reads"));
        }),
    )
}

/// The pairs compared: (group, reader, baseline).
fn pairs(i: &Inputs) -> Vec<(&'static str, Run<'_>, Run<'_>)> {
    vec![
        (
            "light_xml",
            (
                "protocol::xml::from_str",
                Box::new(|| {
                    black_box(protocol::xml::from_str(black_box(&i.light_xml)).expect("reads"));
                }),
            ),
            (
                "quick-xml raw events",
                Box::new(|| {
                    black_box(raw_xml_events(black_box(&i.light_xml)));
                }),
            ),
        ),
        (
            "light_json",
            json_reader(i),
            (
                "serde_json IgnoredAny",
                Box::new(|| {
                    black_box(
                        serde_json::from_str::<serde::de::IgnoredAny>(black_box(&i.light_json))
                            .expect("tokenises"),
                    );
                }),
            ),
        ),
        (
            "light_json_dom",
            json_reader(i),
            (
                "serde_json::Value (DOM)",
                Box::new(|| {
                    black_box(
                        serde_json::from_str::<serde_json::Value>(black_box(&i.light_json))
                            .expect("parses"),
                    );
                }),
            ),
        ),
        (
            "rig_xml",
            (
                "rig::xml::read",
                Box::new(|| {
                    black_box(rig::xml::read(black_box(&i.rig_xml)).expect("reads"));
                }),
            ),
            (
                "quick-xml raw events",
                Box::new(|| {
                    black_box(raw_xml_events(black_box(&i.rig_xml)));
                }),
            ),
        ),
    ]
}

fn criterion_groups(c: &mut Criterion, inputs: &Inputs) {
    for (group, (reader_name, reader), (base_name, base)) in pairs(inputs) {
        let mut g = c.benchmark_group(group);
        g.sample_size(10);
        g.bench_function(reader_name, |b| b.iter(&reader));
        g.bench_function(base_name, |b| b.iter(&base));
        g.finish();
    }
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn interleaved(inputs: &Inputs) {
    let rounds: usize = std::env::var("ELUM_READERS_ROUNDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(21);
    println!(
        "interleaved ({rounds} rounds, medians; light XML {:.1} MB, light JSON {:.1} MB, rig XML {:.1} MB):",
        inputs.light_xml.len() as f64 / 1e6,
        inputs.light_json.len() as f64 / 1e6,
        inputs.rig_xml.len() as f64 / 1e6
    );
    for (group, (reader_name, reader), (base_name, base)) in pairs(inputs) {
        let (mut r, mut b) = (Vec::new(), Vec::new());
        for _ in 0..rounds {
            let t = Instant::now();
            reader();
            r.push(t.elapsed().as_secs_f64() * 1e3);
            let t = Instant::now();
            base();
            b.push(t.elapsed().as_secs_f64() * 1e3);
        }
        let (r, b) = (median(&mut r), median(&mut b));
        println!(
            "  {group:14} {reader_name:26} {r:8.2} ms  {base_name:24} {b:8.2} ms  ratio {:.2}x",
            r / b
        );
    }
}

fn main() {
    if let Some(dir) = std::env::var_os("ELUM_READERS_WRITE_TRACK") {
        let dir = std::path::PathBuf::from(dir);
        let track = long_track(ANALYSES);
        std::fs::write(dir.join("track.xml"), protocol::xml::to_string(&track)).expect("write");
        std::fs::write(dir.join("track.json"), protocol::json::to_string(&track)).expect("write");
        return;
    }
    let inputs = inputs();
    if let Ok(group) = std::env::var("ELUM_READERS_PROFILE") {
        for (name, (_, reader), _) in pairs(&inputs) {
            if name == group {
                (0..50).for_each(|_| reader());
            }
        }
        return;
    }
    let mut c = Criterion::default()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
        .configure_from_args();
    criterion_groups(&mut c, &inputs);
    interleaved(&inputs);
    c.final_summary();
}

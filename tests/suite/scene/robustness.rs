//! Never a panic on user input: thousands of corrupted scene XML, glTF, GLB and rig XML
//! files (deterministic pseudo-random byte edits and truncations) must each give Ok or a
//! typed error.

use elumination::rig;
use elumination::scene;

use crate::support::{fixture, Rng};

const INTERESTING: &[&[u8]] = &[
    b"<", b">", b"\"", b"/>", b"NaN", b"inf", b"-1e999", b"&", b"]", b"{", b",", b"null", b"0",
    b"-", b"\xff", b"\x00",
];

fn mutate(rng: &mut Rng, input: &[u8]) -> Vec<u8> {
    let mut v = input.to_vec();
    for _ in 0..1 + rng.below(4) {
        if v.is_empty() {
            break;
        }
        let at = rng.below(v.len());
        match rng.below(5) {
            0 => v.truncate(at),
            1 => {
                let n = (1 + rng.below(16)).min(v.len() - at);
                v.drain(at..(at + n).min(v.len()));
            }
            2 => v[at] = (rng.next_u64() & 0xff) as u8,
            3 => {
                let s = INTERESTING[rng.below(INTERESTING.len())];
                v.splice(at..at, s.iter().copied());
            }
            _ => {
                // Duplicate a chunk elsewhere (repeats elements and attributes).
                let len = (1 + rng.below(40)).min(v.len() - at);
                let chunk: Vec<u8> = v[at..at + len].to_vec();
                let to = rng.below(v.len());
                v.splice(to..to, chunk);
            }
        }
    }
    v
}

fn scene_bytes(name: &str) -> Vec<u8> {
    std::fs::read(fixture("scenes").join(name)).unwrap()
}

#[test]
fn corrupted_scenes_never_panic() {
    let studio = scene::load(&fixture("scenes/studio.xml")).unwrap();
    let doc = rig::RigDocument {
        scene: "s".into(),
        source: "t".into(),
        content: rig::RigContent::Alternatives(Vec::new()),
    };
    let glb = rig::gltf::write_glb(&studio, &doc).unwrap();
    let inputs = [
        scene_bytes("cornell-box.xml"),
        scene_bytes("spice-scene2.xml"),
        scene_bytes("studio.gltf"),
        glb,
    ];
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let mut errors = 0;
    for input in &inputs {
        assert!(scene::from_bytes(input, None, "x").is_ok());
        for _ in 0..2000 {
            let bad = mutate(&mut rng, input);
            if scene::from_bytes(&bad, None, "x").is_err() {
                errors += 1;
            }
        }
    }
    // Most corruptions are caught (the rest are harmless edits such as a changed digit).
    assert!(
        errors > 4000,
        "only {errors} of 8000 corrupted inputs were rejected"
    );
}

#[test]
fn corrupted_rig_xml_never_panics() {
    let s = scene::cornell_box();
    let target = s.main_character().unwrap().position;
    let light = rig::RigLight {
        name: "key".into(),
        role: rig::Role::Key,
        kind: scene::LightKind::Spot,
        intensity: 12.0,
        range: 3.0,
        spot_angle: 50.0,
        illuminance: 430.6,
        colour: [1.0, 0.9, 0.8],
        position: target + elumination::geometry::Vec3::new(-1.0, 1.0, 1.0),
        rotation: elumination::geometry::Quat::IDENTITY,
        target,
        size: 0.0,
    };
    let rig = rig::Rig {
        setup: elumination::protocol::Setup::CrossKeys,
        lights: vec![light],
        score: 0.5,
        fit: None,
    };
    let doc = rig::RigDocument {
        scene: "s".into(),
        source: "t".into(),
        content: rig::RigContent::Track(rig::RigTrack {
            keys: vec![(0.0, rig.clone()), (1.0, rig)],
            cuts: vec![0.5],
        }),
    };
    let text = rig::xml::write(&doc).into_bytes();
    assert!(rig::xml::read(std::str::from_utf8(&text).unwrap()).is_ok());
    let mut rng = Rng(42);
    let (mut tried, mut errors) = (0, 0);
    for _ in 0..2000 {
        let bad = mutate(&mut rng, &text);
        if let Ok(s) = std::str::from_utf8(&bad) {
            tried += 1;
            if let Err(e) = rig::xml::read(s) {
                errors += 1;
                let message = e.to_string();
                assert!(
                    !message.is_empty() && !message.contains('\n'),
                    "one error line: {message:?}"
                );
            }
        }
    }
    // Most corruptions are caught (the rest are harmless edits such as a changed digit).
    assert!(tried > 1500, "only {tried} of 2000 mutants are UTF-8");
    assert!(
        errors * 2 > tried,
        "only {errors} of {tried} corrupted rig files were rejected"
    );
}

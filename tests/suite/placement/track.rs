//! Smooth light tracks inside a shot (issue 11, part 3) and alternatives a designer can
//! choose between (part 4), on scenes built in code and the scene fixtures.
//!
//! `cargo test --test suite placement::track::figures -- --ignored --nocapture` prints the
//! smoothness and alternative-distance figures `docs/placement.md` quotes.

use crate::support::fixture;
use crate::support::scenes::*;
use elumination::geometry::Vec3;
use elumination::protocol::{Analysis, Cut, Lighting, Setup};
use elumination::rig::{Rig, RigLight, RigTrack};
use elumination::scene::{self, Scene};
use elumination::spice::{self, plan_track, Options, Systems};

fn fixed() -> Systems<'static> {
    Systems {
        bounce: &fixed_bounce,
        decision: &fixed_decision,
    }
}

fn shipped() -> Systems<'static> {
    Systems {
        bounce: spice::bounce::system(),
        decision: spice::decision::system(),
    }
}

/// A deterministic stream of numbers in [0, 1).
fn stream(seed: u64) -> impl FnMut() -> f64 {
    let mut state = seed;
    move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A clip analysed every 200 ms: shot 0 with theta drifting by +2 to +4 degrees a key, beta
/// and the key/fill ratio varying; a cut; shot 1 drifting the other way from `second_start`.
/// `mirror` mirrors every theta through the image's vertical axis (180 - theta).
fn drifting_track(seed: u64, keys: [usize; 2], start: f64, second_start: f64) -> Lighting {
    let mut unit = stream(seed);
    let mut analyses = Vec::new();
    let mut time = 0.0;
    for (shot, (&n, (from, sign))) in keys
        .iter()
        .zip([(start, 1.0), (second_start, -1.0)])
        .enumerate()
    {
        let mut theta: f64 = from;
        for i in 0..n {
            let k = i as f64;
            let beta = 0.45 + 0.15 * (k * 0.3 + shot as f64).sin();
            let ratio = 2.2 + 0.8 * (k * 0.2).sin();
            let a = analysis(theta.rem_euclid(360.0), beta, three_point(ratio));
            analyses.push(timed(a, time, 0.2, shot as u32));
            theta += sign * (2.0 + 2.0 * unit());
            time += 0.2;
        }
    }
    let mut lighting = Lighting::new(analyses);
    lighting.cuts.push(Cut {
        source: "clip".into(),
        time: keys[0] as f64 * 0.2,
        frame: 0,
    });
    lighting
}

fn mirrored(lighting: &Lighting) -> Lighting {
    let mut out = lighting.clone();
    for a in &mut out.analyses {
        a.direction.theta = (180.0 - a.direction.theta).rem_euclid(360.0);
    }
    out
}

fn light<'a>(rig: &'a Rig, name: &str) -> Option<&'a RigLight> {
    rig.lights.iter().find(|l| l.name == name)
}

fn angle_deg(a: Vec3, b: Vec3) -> f64 {
    a.normalized()
        .dot(b.normalized())
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees()
}

/// Wrapped |theta step| in degrees.
fn theta_step(a: &Analysis, b: &Analysis) -> f64 {
    let d = (b.direction.theta - a.direction.theta).rem_euclid(360.0);
    d.min(360.0 - d)
}

/// One in-shot step of one light: its turn seen from its target (degrees), theta's step
/// (degrees) and how far it moved (metres).
#[derive(Debug, Clone, Copy)]
struct Step {
    turn: f64,
    theta: f64,
    moved: f64,
}

/// The in-shot steps of light `name` (both keys lit, same segment).
fn steps(lighting: &Lighting, track: &RigTrack, name: &str) -> Vec<Step> {
    let mut out = Vec::new();
    for k in 1..track.keys.len() {
        let (a, b) = (&lighting.analyses[k - 1], &lighting.analyses[k]);
        let same_shot = a.timing.map(|t| t.segment) == b.timing.map(|t| t.segment);
        let (Some(p), Some(q)) = (
            light(&track.keys[k - 1].1, name),
            light(&track.keys[k].1, name),
        ) else {
            continue;
        };
        if !same_shot || p.intensity == 0.0 || q.intensity == 0.0 {
            continue;
        }
        out.push(Step {
            turn: angle_deg(p.position - p.target, q.position - q.target),
            theta: theta_step(a, b),
            moved: p.position.distance(q.position),
        });
    }
    out
}

/// Max and 95th percentile turn, max position step, share of steps over theta step + 5.
fn figures(steps: &[Step]) -> (f64, f64, f64, f64, f64) {
    let mut turns: Vec<f64> = steps.iter().map(|s| s.turn).collect();
    turns.sort_by(f64::total_cmp);
    let p95 = turns
        .get(((turns.len() as f64 * 0.95).ceil() as usize).saturating_sub(1))
        .copied()
        .unwrap_or(0.0);
    let max = turns.last().copied().unwrap_or(0.0);
    let moved = steps.iter().map(|s| s.moved).fold(0.0, f64::max);
    let over = steps.iter().filter(|s| s.turn > s.theta + 5.0).count();
    let excess = steps
        .iter()
        .map(|s| s.turn - s.theta)
        .fold(f64::NEG_INFINITY, f64::max);
    (
        max,
        p95,
        excess,
        moved,
        100.0 * over as f64 / steps.len().max(1) as f64,
    )
}

/// The scenes the figures and the alternative tests use: the bundled Cornell box and every
/// scene fixture.
fn scenes() -> Vec<(String, Scene)> {
    let mut out = vec![("bundled Cornell box".to_string(), scene::cornell_box())];
    let mut paths: Vec<_> = std::fs::read_dir(fixture("scenes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().and_then(|e| e.to_str()) == Some("xml"))
        .collect();
    paths.sort();
    for p in paths {
        let s = scene::load(&p).unwrap();
        out.push((p.file_name().unwrap().to_string_lossy().into_owned(), s));
    }
    out
}

/// For two rigs: whether they have different setups, and the largest angle (degrees, seen
/// from the target) between lights of the same name.
fn distance(a: &Rig, b: &Rig) -> (bool, f64) {
    let other_setup = std::mem::discriminant(&a.setup) != std::mem::discriminant(&b.setup);
    let mut max = 0.0f64;
    for l in &a.lights {
        if let Some(m) = light(b, &l.name) {
            if l.target == m.target {
                max = max.max(angle_deg(l.position - l.target, m.position - m.target));
            }
        }
    }
    (other_setup, max)
}

/// The analyses the alternative tests and figures use, per scene.
fn still_analyses() -> Vec<Analysis> {
    let mut out = Vec::new();
    for (theta, beta) in [(30.0, 0.6), (150.0, 0.4), (80.0, 0.8), (300.0, 0.3)] {
        for (entropy, setup) in [
            (0.3, three_point(3.6)),
            (0.62, three_point(2.2)),
            (0.8, Setup::CrossKeys),
        ] {
            let mut a = analysis(theta, beta, setup);
            a.entropy = entropy;
            out.push(a);
        }
    }
    out
}

#[test]
#[ignore = "prints the figures docs/placement.md quotes"]
fn figures_for_the_docs() {
    println!("track smoothness (in-shot steps; turn and theta step in degrees, moves in m):");
    println!("scene | light | steps | max turn | p95 turn | max (turn - theta step) | max move | share over theta step + 5");
    for (name, s) in scenes() {
        let lighting = drifting_track(11, [30, 25], 20.0, 160.0);
        let Ok(out) = plan_track(&s, &lighting, shipped(), Options::default()) else {
            continue;
        };
        for l in ["key", "fill", "back"] {
            let st = steps(&lighting, &out.track, l);
            let (max, p95, excess, moved, share) = figures(&st);
            println!(
                "{name} | {l} | {} | {max:.1} | {p95:.1} | {excess:.1} | {moved:.2} | {share:.0}%",
                st.len()
            );
        }
    }
    println!();
    println!("alternatives = 3: min over analyses of the pairwise largest same-light angle");
    for (name, s) in scenes() {
        let options = Options {
            alternatives: 3,
            ..Options::default()
        };
        let planner = spice::Planner::new(&s, shipped(), options).unwrap();
        let mut min_same_setup = f64::INFINITY;
        let mut pairs = 0;
        for a in still_analyses() {
            let p = planner.rigs(&a).unwrap();
            for (i, x) in p.rigs.iter().enumerate() {
                for y in &p.rigs[i + 1..] {
                    let (other, angle) = distance(x, y);
                    pairs += 1;
                    if !other {
                        min_same_setup = min_same_setup.min(angle);
                    }
                }
            }
        }
        println!(
            "{name}: {pairs} pairs, min max-angle among same-setup pairs {min_same_setup:.1} deg"
        );
    }
}

/// The Cornell box built in code without its box: mirror-symmetric about the camera's
/// vertical plane.
fn symmetric_cornell() -> Scene {
    let mut s = cornell();
    s.bodies.retain(|b| b.name != "supp_box");
    s
}

fn assert_smooth(name: &str, lighting: &Lighting, track: &RigTrack, limit_over_theta: f64) {
    for l in ["key", "fill"] {
        let st = steps(lighting, track, l);
        assert!(st.len() >= 40, "{name}: {l}: {} steps", st.len());
        for (i, s) in st.iter().enumerate() {
            assert!(
                s.turn <= s.theta + limit_over_theta + 1e-6,
                "{name}: {l} step {i}: turned {:.2} deg for a theta step of {:.2}",
                s.turn,
                s.theta
            );
            // Continuous: no farther than the arc the turn sweeps at one range, plus the
            // change of distance a wall makes over such a turn.
            let arc = 3.0 * s.turn.to_radians();
            assert!(
                s.moved <= arc + 0.2,
                "{name}: {l} step {i}: moved {:.3} m for a turn of {:.2} deg",
                s.moved,
                s.turn
            );
        }
    }
}

#[test]
fn lights_follow_theta_smoothly_inside_a_shot() {
    for (name, s, systems) in [
        ("cornell", cornell(), fixed()),
        ("bundled", scene::cornell_box(), shipped()),
    ] {
        for seed in [1, 2, 3] {
            let lighting = drifting_track(seed, [30, 25], 10.0 + seed as f64 * 7.0, 250.0);
            let out = plan_track(&s, &lighting, systems, Options::default()).unwrap();
            assert_smooth(name, &lighting, &out.track, 5.0);
            // The back light stays put: its ideal direction does not depend on theta.
            for st in steps(&lighting, &out.track, "back") {
                assert!(st.moved < 1e-9, "{name}: back moved {}", st.moved);
            }
        }
    }
}

#[test]
fn lights_jump_at_the_cut_and_start_each_shot_afresh() {
    let s = cornell();
    let lighting = drifting_track(5, [30, 25], 20.0, 250.0);
    let out = plan_track(&s, &lighting, fixed(), Options::default()).unwrap();
    let at = 30;
    assert_eq!(out.track.cuts, [at as f64 * 0.2]);
    let key = |k: usize| light(&out.track.keys[k].1, "key").unwrap().clone();
    let (before, after) = (key(at - 1), key(at));
    let turn = angle_deg(
        before.position - before.target,
        after.position - after.target,
    );
    assert!(turn > 45.0, "the key turned only {turn} deg across the cut");
    // The first key of a shot owes nothing to the shot before: it is what a track of that
    // analysis alone places.
    let mut alone = Lighting::new(vec![lighting.analyses[at].clone()]);
    alone.cuts.clear();
    let single = plan_track(&s, &alone, fixed(), Options::default()).unwrap();
    let first = light(&single.track.keys[0].1, "key").unwrap();
    assert!(first.position.distance(after.position) < 1e-12);
}

#[test]
fn a_mirrored_theta_track_mirrors_the_key() {
    let s = symmetric_cornell();
    let lighting = drifting_track(9, [30, 25], 15.0, 200.0);
    let out = plan_track(&s, &lighting, fixed(), Options::default()).unwrap();
    let mirror = plan_track(&s, &mirrored(&lighting), fixed(), Options::default()).unwrap();
    let cam = s.cameras[0].clone();
    let mut sides = 0;
    for (k, ((_, a), (_, b))) in out.track.keys.iter().zip(&mirror.track.keys).enumerate() {
        for name in ["key", "fill", "back"] {
            let (p, q) = (light(a, name).unwrap(), light(b, name).unwrap());
            let reflected = Vec3::new(-p.position.x, p.position.y, p.position.z);
            // The ring search's samples mirror, but near-ties between them may not.
            assert!(
                reflected.distance(q.position) < 0.1,
                "key {k} {name}: {:?} mirrors to {:?}, got {:?}",
                p.position,
                reflected,
                q.position
            );
            if name == "key" {
                let (pr, _) = image_offset(&cam, p.target, p.position);
                let (qr, _) = image_offset(&cam, q.target, q.position);
                if pr.abs() > 0.05 {
                    assert!(pr * qr < 0.0, "key {k}: right offsets {pr} and {qr}");
                    sides += 1;
                }
            }
        }
    }
    assert!(sides > 40, "{sides}");
    assert_smooth("mirrored", &mirrored(&lighting), &mirror.track, 5.0);
}

#[test]
fn alternatives_differ_as_a_designer_would_and_rank_by_score() {
    let options = Options {
        alternatives: 3,
        ..Options::default()
    };
    for (name, s) in scenes() {
        let planner = spice::Planner::new(&s, shipped(), options).unwrap();
        let single = spice::Planner::new(&s, shipped(), Options::default()).unwrap();
        for a in still_analyses() {
            let p = planner.rigs(&a).unwrap();
            let what = format!("{name}, theta {}, entropy {}", a.direction.theta, a.entropy);
            assert_eq!(p.rigs.len(), 3, "{what}: {:?}", p.warnings);
            assert_eq!(p.rigs[0], single.rigs(&a).unwrap().rigs[0], "{what}");
            for w in p.rigs.windows(2) {
                assert!(
                    w[0].score <= w[1].score,
                    "{what}: scores {} {}",
                    w[0].score,
                    w[1].score
                );
            }
            for (i, x) in p.rigs.iter().enumerate() {
                assert_rig_invariants(&s, &planner, x);
                for (j, y) in p.rigs.iter().enumerate().skip(i + 1) {
                    let (other, angle) = distance(x, y);
                    assert!(
                        other || angle >= 15.0,
                        "{what}: #{} and #{} differ by {angle:.1} deg",
                        i + 1,
                        j + 1
                    );
                }
            }
            // The other setup is offered only near the selector's band.
            let other_setup = p
                .rigs
                .iter()
                .any(|r| std::mem::discriminant(&r.setup) != std::mem::discriminant(&a.setup));
            if (a.entropy - 0.62).abs() > 0.2 {
                assert!(!other_setup, "{what}");
            }
            if (a.entropy - 0.62).abs() < 1e-9 {
                assert!(other_setup, "{what}");
            }
            // The report names what differs from rank 1, for every alternative.
            let doc = elumination::rig::RigDocument {
                scene: name.clone(),
                source: "test".into(),
                content: elumination::rig::RigContent::Alternatives(p.rigs.clone()),
            };
            let report = elumination::rig::report::table16(&doc);
            let lines: Vec<&str> = report
                .lines()
                .filter(|l| l.contains("differs from #1:"))
                .collect();
            assert_eq!(lines.len(), 2, "{report}");
            for (line, rig) in lines.iter().zip(&p.rigs[1..]) {
                let named = [
                    "instead of",
                    "(mirrored)",
                    "higher",
                    "lower",
                    "round its target",
                ]
                .iter()
                .any(|w| line.contains(w));
                assert!(named, "{what}: {line}");
                if std::mem::discriminant(&rig.setup) != std::mem::discriminant(&a.setup) {
                    assert!(line.contains("instead of"), "{line}");
                }
            }
        }
    }
}

#[test]
fn the_mirrored_and_higher_alternatives_are_there_and_named() {
    let options = Options {
        alternatives: 4,
        ..Options::default()
    };
    let s = symmetric_cornell();
    let planner = spice::Planner::new(&s, fixed(), options).unwrap();
    let p = planner
        .rigs(&analysis(20.0, 0.6, three_point(3.0)))
        .unwrap();
    let doc = elumination::rig::RigDocument {
        scene: "cornell".into(),
        source: "test".into(),
        content: elumination::rig::RigContent::Alternatives(p.rigs.clone()),
    };
    let report = elumination::rig::report::table16(&doc);
    // Theta 20 puts the key on the camera's right; its mirror is on the left.
    assert!(
        report.contains("key on the camera's left (mirrored)"),
        "{report}"
    );
    assert!(
        report
            .lines()
            .any(|l| l.contains("differs from #1: key ") && l.contains("\u{b0} higher")),
        "{report}"
    );
    let cam = s.cameras[0].clone();
    let side = |r: &Rig| {
        let k = light(r, "key").unwrap();
        image_offset(&cam, k.target, k.position).0
    };
    assert!(side(&p.rigs[0]) > 0.1);
    assert!(p.rigs.iter().any(|r| side(r) < -0.1));
}

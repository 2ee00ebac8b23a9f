//! A clip's light track through the light XML: written, read back by the project's reader and
//! checked by an independent parser (roxmltree).

use std::path::Path;

use crate::support::clips::*;
use elumination::protocol::{xml, Analysis, Lighting, Setup};
use elumination::video::{self, VideoOptions};

/// Two shots with a cut at 0.6 s, the light crossing 0 degrees in the first.
fn clip(dir: &Path) -> std::path::PathBuf {
    let (w, h) = (96, 72);
    let frames = (0..30).map(move |i| {
        let t = i as f64 / 25.0;
        if t < 0.6 - 1e-9 {
            frame(w, h, 330.0 + 100.0 * t, 1.0, 16, [1.0, 0.9, 0.8])
        } else {
            frame(w, h, 120.0, 1.0, 170, [0.6, 0.7, 1.0])
        }
    });
    encode(dir, "two", w, h, 25, H264_MKV, frames)
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-6 * (1.0 + a.abs().max(b.abs()))
}

fn same_analysis(a: &Analysis, b: &Analysis) {
    assert_eq!(a.source, b.source);
    let (ta, tb) = (a.timing.expect("timing"), b.timing.expect("timing"));
    assert!(close(ta.time, tb.time) && close(ta.delta_time, tb.delta_time));
    assert_eq!(
        (ta.frame, ta.segment, ta.interpolated),
        (tb.frame, tb.segment, tb.interpolated)
    );
    assert!(
        close(a.direction.theta, b.direction.theta),
        "{} {}",
        a.direction.theta,
        b.direction.theta
    );
    assert!(close(a.direction.beta, b.direction.beta));
    assert!(close(a.entropy, b.entropy));
    // The ratio is written with 6 decimals: compare it within `close`, the setup exactly.
    match (&a.setup, &b.setup) {
        (Setup::ThreePoint { key_fill_ratio: ra }, Setup::ThreePoint { key_fill_ratio: rb }) => {
            assert!(close(*ra, *rb), "key/fill ratio {ra} vs {rb}")
        }
        (x, y) => assert_eq!(x, y),
    }
    match (a.raw, b.raw) {
        (None, None) => {}
        (Some(x), Some(y)) => {
            assert!(close(x.theta, y.theta) && close(x.beta, y.beta) && close(x.entropy, y.entropy))
        }
        other => panic!("raw differs: {other:?}"),
    }
}

fn same_document(a: &Lighting, b: &Lighting) {
    assert_eq!(a.analyses.len(), b.analyses.len());
    for (x, y) in a.analyses.iter().zip(&b.analyses) {
        same_analysis(x, y);
    }
    assert_eq!(a.cuts.len(), b.cuts.len());
    for (x, y) in a.cuts.iter().zip(&b.cuts) {
        assert!(close(x.time, y.time) && x.frame == y.frame && x.source == y.source);
    }
    assert_eq!(a.warnings.len(), b.warnings.len());
}

#[test]
fn a_smoothed_track_with_a_cut_round_trips() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = clip(dir.path());
    let out = video::analyse_clip_with(
        &path,
        &VideoOptions::default(),
        &centroid_analyser,
        &mut |_| {},
    )
    .expect("analysed");
    let doc = &out.lighting;
    assert_eq!(doc.cuts.len(), 1);
    assert!(doc.analyses.iter().any(|a| a.raw.is_some()));
    let text = xml::to_string(doc);
    let back = xml::from_str(&text).expect("reads back");
    same_document(doc, &back);
    // Writing what was read gives the same text.
    assert_eq!(xml::to_string(&back), text);

    // An independent reader sees the track: one Analysis per frame, in time order, with
    // DeltaTime, and the Cut at 0.6 s.
    let tree = roxmltree::Document::parse(&text).expect("well-formed XML");
    let analyses: Vec<_> = tree
        .descendants()
        .filter(|n| n.has_tag_name("Analysis"))
        .collect();
    assert_eq!(analyses.len(), 30);
    let mut last = -1.0;
    let mut sum = 0.0;
    for a in &analyses {
        let t: f64 = a.attribute("time").expect("time").parse().expect("number");
        assert!(t > last);
        last = t;
        sum += a
            .attribute("DeltaTime")
            .expect("DeltaTime")
            .parse::<f64>()
            .expect("number");
    }
    assert!((sum - 1.2).abs() < 1e-5, "{sum}");
    let cuts: Vec<_> = tree
        .descendants()
        .filter(|n| n.has_tag_name("Cut"))
        .collect();
    assert_eq!(cuts.len(), 1);
    assert_eq!(cuts[0].attribute("time"), Some("0.6"));
    assert_eq!(cuts[0].attribute("frame"), Some("15"));
}

#[test]
fn an_interpolated_track_round_trips_with_its_marks() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = clip(dir.path());
    let opts = VideoOptions {
        step_ms: Some(120.0),
        fps: Some(50.0),
        ..Default::default()
    };
    let out =
        video::analyse_clip_with(&path, &opts, &centroid_analyser, &mut |_| {}).expect("analysed");
    let doc = &out.lighting;
    let text = xml::to_string(doc);
    let back = xml::from_str(&text).expect("reads back");
    same_document(doc, &back);
    let tree = roxmltree::Document::parse(&text).expect("well-formed XML");
    let marks: Vec<&str> = tree
        .descendants()
        .filter(|n| n.has_tag_name("Analysis"))
        .filter_map(|n| n.attribute("interpolated"))
        .collect();
    assert_eq!(marks.len(), doc.analyses.len());
    assert!(marks.contains(&"true") && marks.contains(&"false"));
    // 50 per second over 1.2 s, plus the cut's own key at 0.6 s (which is on the grid).
    assert_eq!(doc.analyses.len(), 60);
}

//! The SPICE Table 16-style report: each added light's position, spot angle and intensity.
//!
//! Positions are printed in Unity's convention (left-handed, like the paper's Table 16 and
//! the rig XML), three decimals; spot angles are full angles in degrees (five decimals, as
//! the paper prints them); intensities on Unity's scale (two decimals).
//!
//! With several alternatives, each rig's score follows its rows, and every alternative
//! after the first says how it differs from rank 1: the setup, the key on the other side of
//! the camera axis, the keys' height, or any other light turned round its target. These
//! are computed from the rigs alone: the camera axis at the target is taken from the back
//! light (opposite the camera, horizontally), else from the key and fill (the fill mirrors
//! the key through the axis).

use super::{Rig, RigContent, RigDocument, RigLight, Role};
use crate::common::geometry::Vec3;
use crate::protocol::Setup;
use crate::scene::unity;
use std::fmt::Write as _;

fn rig_rows(out: &mut String, label: &str, rig: &Rig) {
    if rig.lights.is_empty() {
        let _ = writeln!(out, "{label:<10} {:<11} (no lights)", "");
    }
    for (i, l) in rig.lights.iter().enumerate() {
        let p = unity::position_to_unity(l.position);
        let pos = format!("({:.3}, {:.3}, {:.3})", p.x, p.y, p.z);
        let first = if i == 0 { label } else { "" };
        // A sized light (a disk, `--light-size`) says how wide it is after the paper's columns.
        let size = if l.size > 0.0 {
            format!("  disk {:.2} m", l.size)
        } else {
            String::new()
        };
        let _ = writeln!(
            out,
            "{first:<10} {:<11} {pos:<28} {:>10.5} {:>9.2}{size}",
            l.name, l.spot_angle, l.intensity
        );
    }
}

/// The fit's residuals in words: what the preview render reads against the reference.
pub fn fit_line(f: &super::RigFit) -> String {
    let mut parts = Vec::new();
    if let Some(d) = f.direction {
        parts.push(format!("direction {d:.1} deg"));
    }
    if let Some(a) = f.off_axis {
        parts.push(format!("off axis {a:.1} deg"));
    }
    if let Some(r) = f.ratio {
        parts.push(format!("ratio x{r:.2}"));
    }
    if let Some(e) = f.ev {
        parts.push(format!("{e:+.2} EV"));
    }
    if let Some(c) = f.colour {
        parts.push(format!("colour {c:.1} deg"));
    }
    if let Some(h) = f.hardness {
        parts.push(format!("hardness {h:+.2}"));
    }
    parts.push(format!("exposure x{:.3}", f.exposure));
    if let Some(s) = f.scene_lights {
        parts.push(format!("scene lights x{s:.3}"));
    }
    parts.push(format!("{} steps, {:.0} ms", f.steps, f.millis));
    parts.join(", ")
}

/// A plain-text table in the style of SPICE Table 16: one row per added light.
pub fn table16(doc: &RigDocument) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "Rig for {} from {}", doc.scene, doc.source);
    let _ = writeln!(
        out,
        "{:<10} {:<11} {:<28} {:>10} {:>9}",
        "Rig", "Light", "Position (Unity x, y, z)", "Spot Angle", "Intensity"
    );
    match &doc.content {
        RigContent::Alternatives(rigs) => {
            for (i, rig) in rigs.iter().enumerate() {
                rig_rows(&mut out, &format!("#{}", i + 1), rig);
                if let Some(f) = &rig.fit {
                    let _ = writeln!(out, "{:<10} fit: {}", "", fit_line(f));
                }
                if rigs.len() > 1 {
                    let _ = writeln!(out, "{:<10} score {:.3}", "", rig.score);
                }
                if let (Some(best), true) = (rigs.first(), i > 0) {
                    let _ = writeln!(
                        out,
                        "{:<10} differs from #1: {}",
                        "",
                        differences(best, rig).join("; ")
                    );
                }
            }
        }
        RigContent::Track(track) => {
            for (t, rig) in &track.keys {
                rig_rows(&mut out, &format!("t={t:.3}s"), rig);
                if let Some(f) = &rig.fit {
                    let _ = writeln!(out, "{:<10} fit: {}", "", fit_line(f));
                }
            }
            if !track.cuts.is_empty() {
                let cuts: Vec<String> = track.cuts.iter().map(|c| format!("{c:.3}")).collect();
                let _ = writeln!(out, "cuts at {} s", cuts.join(", "));
            }
        }
    }
    out
}

/// Unit direction from a light's target to the light.
fn from_target(l: &RigLight) -> Vec3 {
    (l.position - l.target).normalized()
}

/// Degrees between two unit vectors.
fn degrees(a: Vec3, b: Vec3) -> f64 {
    a.dot(b).clamp(-1.0, 1.0).acos().to_degrees()
}

/// Elevation (degrees) of a unit direction above the horizontal.
fn elevation(d: Vec3) -> f64 {
    d.y.clamp(-1.0, 1.0).asin().to_degrees()
}

/// The camera's horizontal right at a rig's main target, from its lights: the back light
/// stands opposite the camera; else the key and fill straddle the camera axis.
fn camera_right(rig: &Rig) -> Option<Vec3> {
    let role = |r: Role| rig.lights.iter().find(|l| l.role == r);
    let towards_camera = match (role(Role::Back), role(Role::Key), role(Role::Fill)) {
        (Some(back), _, _) => -from_target(back),
        (None, Some(k), Some(f)) if k.target == f.target => from_target(k) + from_target(f),
        _ => return None,
    };
    let h = Vec3::new(towards_camera.x, 0.0, towards_camera.z).normalized();
    (h != Vec3::ZERO).then(|| Vec3::Y.cross(h))
}

fn setup_name(s: &Setup) -> &'static str {
    match s {
        Setup::ThreePoint { .. } => "three-point",
        Setup::CrossKeys => "cross keys",
    }
}

/// What differs between rank 1 and an alternative, in a designer's words.
pub fn differences(best: &Rig, alt: &Rig) -> Vec<String> {
    let mut out = Vec::new();
    if std::mem::discriminant(&best.setup) != std::mem::discriminant(&alt.setup) {
        out.push(format!(
            "{} instead of {}",
            setup_name(&alt.setup),
            setup_name(&best.setup)
        ));
    } else {
        let right = camera_right(best);
        for l in &alt.lights {
            let Some(b) = best
                .lights
                .iter()
                .find(|m| m.name == l.name && m.target == l.target)
            else {
                continue;
            };
            let (d, e) = (from_target(b), from_target(l));
            let mut said = false;
            let sided = matches!(l.role, Role::Key | Role::Fill | Role::Additional);
            if let (Some(r), true) = (right, sided) {
                let (was, is) = (d.dot(r), e.dot(r));
                if was * is < 0.0 && was.abs() > 0.05 && is.abs() > 0.05 {
                    let side = if is > 0.0 { "right" } else { "left" };
                    out.push(format!("{} on the camera's {side} (mirrored)", l.name));
                    said = true;
                }
            }
            let rise = elevation(e) - elevation(d);
            if matches!(l.role, Role::Key | Role::CrossKey) && rise.abs() >= 10.0 {
                let way = if rise > 0.0 { "higher" } else { "lower" };
                out.push(format!("{} {:.0}\u{b0} {way}", l.name, rise.abs()));
                said = true;
            }
            let turn = degrees(d, e);
            if !said && turn >= 5.0 {
                out.push(format!(
                    "{} turned {turn:.0}\u{b0} round its target",
                    l.name
                ));
            }
        }
        if out.is_empty() {
            out.push("lights moved by less than 5\u{b0}".into());
        }
    }
    out.push(format!("score +{:.3}", alt.score - best.score));
    out
}

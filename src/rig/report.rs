//! The SPICE Table 16-style report: each added light's position, spot angle and intensity.
//!
//! Positions are printed in Unity's convention (left-handed, like the paper's Table 16 and
//! the rig XML), three decimals; spot angles are full angles in degrees (five decimals, as
//! the paper prints them); intensities on Unity's scale (two decimals).

use super::{Rig, RigContent, RigDocument};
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
        let _ = writeln!(
            out,
            "{first:<10} {:<11} {pos:<28} {:>10.5} {:>9.2}",
            l.name, l.spot_angle, l.intensity
        );
    }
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
            }
        }
        RigContent::Track(track) => {
            for (t, rig) in &track.keys {
                rig_rows(&mut out, &format!("t={t:.3}s"), rig);
            }
            if !track.cuts.is_empty() {
                let cuts: Vec<String> = track.cuts.iter().map(|c| format!("{c:.3}")).collect();
                let _ = writeln!(out, "cuts at {} s", cuts.join(", "));
            }
        }
    }
    out
}

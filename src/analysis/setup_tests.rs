//! The setup selector on an analysed image: moved here from the integration suite
//! (`tests/suite/analysis/pipeline.rs`, `setup_follows_entropy`), because `analysis::setup`
//! is internal.

use super::select;
use crate::analysis::{analyse, Decoded, Params};
use crate::protocol::Setup;

#[test]
fn a_smooth_ramps_entropy_selects_cross_keys() {
    // The ramp of `setup_follows_entropy`: linear Y 0..=255, one level per column, 8 rows.
    let (w, rows) = (256u32, 8u32);
    let mut rgb = Vec::new();
    for _ in 0..rows {
        for l in 0..w {
            let v = l as f32 / 255.0;
            rgb.extend_from_slice(&[v, v, v]);
        }
    }
    let d = Decoded::from_linear(w, rows, rgb, None).unwrap();
    let r = analyse(&d, "t", &Params::default()).expect("analyses");
    assert_eq!(r.analysis.setup, Setup::CrossKeys);
    assert_eq!(select(r.analysis.entropy, None), Setup::CrossKeys);
}

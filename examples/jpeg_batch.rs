//! Writes the batch of stills `scripts/bench-jpeg-batch.sh` times against libjpeg-turbo's
//! djpeg: 12 1920x1080 and 4 3840x2160 JPEGs (quality 90) of the suite's "realistic"
//! scene, each with its own light direction and grain.
//!
//! `cargo run --release --example jpeg_batch -- DIR`
#[path = "../tests/suite/support/mod.rs"]
mod support;

use rayon::prelude::*;

fn main() {
    let dir = std::path::PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "target/analysis-bench/batch".into()),
    );
    std::fs::create_dir_all(&dir).expect("the batch directory");
    let sizes: Vec<(u32, u32)> = std::iter::repeat_n((1920, 1080), 12)
        .chain(std::iter::repeat_n((3840, 2160), 4))
        .collect();
    sizes.par_iter().enumerate().for_each(|(i, &(w, h))| {
        let theta = (i as f64 * 47.0) % 360.0;
        let img = support::images::realistic(w, h, theta, 55.0, 100 + i as u64);
        let path = dir.join(format!("{:02}-{}p.jpg", i + 1, h));
        std::fs::write(&path, support::images::jpeg_bytes(&img, 90)).expect("writes");
    });
    println!("{} JPEGs in {}", sizes.len(), dir.display());
}
